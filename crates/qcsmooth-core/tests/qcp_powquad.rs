//! The dedicated solver of volume-length programs (`qcp::powquad`) on the stars of real
//! meshes in 3, 4 and 5 dimensions: every solve it accepts carries a certificate that the
//! independent check (`qcp::verify`) accepts, reaches the general LP-type driver's optimum
//! (level and point: the optimum is unique), and it declines seldom; a hint made of a solve's
//! own support almost always settles with no pivot, always at the same optimum, and a wrong or stale hint never
//! changes the answer.

use qcsmooth_core::criteria::spatial::pieces::as_powquad_into;
use qcsmooth_core::criteria::spatial::place::solve_options;
use qcsmooth_core::criteria::spatial::program::{simplex_star_program_into, SimplexProgram};
use qcsmooth_core::criteria::Spec;
use qcsmooth_core::mesh::generate::{
    grid_boundary, icosahedral_star, kuhn_grid, perturb_points, perturbed_cube,
};
use qcsmooth_core::mesh::BuildOptions;
use qcsmooth_core::qcp::powquad::{solve_powquad_into, Hint, Member, PowQuadWorkspace};
use qcsmooth_core::qcp::{self, Solution, Status, CERTIFICATE_TOL};
use qcsmooth_core::{CellKind, Mesh};

fn grid(d: usize, n: usize, amount: f64, seed: u64) -> Mesh {
    let (mut c, t) = kuhn_grid(d, n);
    perturb_points(&mut c, d, &t, &grid_boundary(d, n), amount, seed);
    let kind = CellKind::simplex(d).unwrap();
    Mesh::build(d, c, &[(kind, &t)], &BuildOptions::default()).unwrap().0
}

#[derive(Default)]
struct Tally {
    solves: usize,
    declined: usize,
    /// Solves hinted with their own support that still pivoted (Newton from x0 on that
    /// working set did not settle).
    hint_pivoted: usize,
}

/// Checks every free vertex of `meshes` for `criterion` (see the module docs).
fn check<const D: usize>(meshes: &[Mesh], criterion: &str, tally: &mut Tally) {
    let mut prog = SimplexProgram::<D>::default();
    let mut pq = Vec::new();
    let mut ws = PowQuadWorkspace::default();
    for m in meshes {
        let spec = Spec::parse(&[(criterion.to_string(), 1.0)], m).unwrap();
        for v in (0..m.n_vertices()).filter(|&v| !m.is_fixed(v)) {
            simplex_star_program_into(m, v, &spec, &mut prog);
            assert!(as_powquad_into(&prog.pieces, &mut pq), "{criterion}: the program is of the class");
            let x0 = [0.0; D];
            let mut sol = Solution::empty(x0);
            tally.solves += 1;
            let general = qcp::solve(&prog.pieces, &prog.kernel, x0, &solve_options(&prog, 1));
            assert_eq!(general.status, Status::Optimal);
            if !solve_powquad_into(&mut ws, &pq, &prog.kernel, x0, &[], &mut sol) {
                tally.declined += 1;
                continue;
            }
            assert_eq!(sol.status, Status::Optimal);
            // The certificate, checked on the program's own pieces (not the solver's copies).
            qcp::verify(&prog.pieces, &prog.kernel, &sol, CERTIFICATE_TOL)
                .unwrap_or_else(|e| panic!("{criterion}, D = {D}, vertex {v}: {e}"));
            let rel = (sol.t - general.t).abs() / (1.0 + general.t.abs());
            assert!(rel <= 1e-9, "{criterion}, D = {D}, vertex {v}: level {} against {}", sol.t, general.t);
            let dist = (0..D).map(|i| (sol.x[i] - general.x[i]).powi(2)).sum::<f64>().sqrt();
            assert!(dist <= 1e-5, "{criterion}, D = {D}, vertex {v}: the points differ by {dist}");
            // Its own support as a hint: no pivot, the same optimum.
            let hint = Hint::of_support(&sol.basis, &sol.active_halfspaces);
            assert_eq!(Hint::from_words(hint.to_words()), hint);
            let mut again = Solution::empty(x0);
            assert!(solve_powquad_into(&mut ws, &pq, &prog.kernel, x0, hint.members(), &mut again));
            tally.hint_pivoted += (ws.stats.pivots > 0) as usize;
            assert!((again.t - sol.t).abs() <= 1e-10 * (1.0 + sol.t.abs()));
            // A wrong hint (other families, a halfspace, an index out of range) changes
            // nothing but the path.
            let n = pq.len() as u32;
            for wrong in [
                vec![
                    Member::Family((sol.basis[0] as u32 + 1) % n),
                    Member::Family((sol.basis[0] as u32 + 2) % n),
                ],
                vec![Member::Wall(0), Member::Family(0)],
                vec![Member::Family(n + 3)],
            ] {
                let mut other = Solution::empty(x0);
                if solve_powquad_into(&mut ws, &pq, &prog.kernel, x0, &wrong, &mut other) {
                    qcp::verify(&prog.pieces, &prog.kernel, &other, CERTIFICATE_TOL).unwrap();
                    assert!((other.t - sol.t).abs() <= 1e-9 * (1.0 + sol.t.abs()));
                }
            }
        }
    }
}

#[test]
fn certified_solves_reach_the_general_drivers_optimum_on_tetrahedral_stars() {
    let mut meshes: Vec<Mesh> = (0..40).map(|s| icosahedral_star(500 + s, s % 3 == 0, s % 5 == 0)).collect();
    meshes.push(perturbed_cube(343, 0.3, 3));
    meshes.push(grid(3, 5, 0.45, 8));
    let mut tally = Tally::default();
    for c in ["min-mean-ratio", "min-volume-length"] {
        check::<3>(&meshes, c, &mut tally);
    }
    assert!(tally.solves > 300);
    assert!(tally.declined * 20 <= tally.solves, "declined {} of {}", tally.declined, tally.solves);
    eprintln!(
        "{} solves, {} declined, {} hinted ones pivoted",
        tally.solves, tally.declined, tally.hint_pivoted
    );
    assert!(tally.hint_pivoted * 20 <= tally.solves, "{} hinted solves pivoted", tally.hint_pivoted);
}

#[test]
fn certified_solves_reach_the_general_drivers_optimum_in_four_and_five_dimensions() {
    let mut tally = Tally::default();
    check::<4>(&[grid(4, 3, 0.3, 4)], "min-mean-ratio", &mut tally);
    check::<5>(&[grid(5, 2, 0.3, 5)], "min-mean-ratio", &mut tally);
    assert!(tally.solves >= 9);
    assert!(tally.declined * 10 <= tally.solves, "declined {} of {}", tally.declined, tally.solves);
    eprintln!(
        "{} solves, {} declined, {} hinted ones pivoted",
        tally.solves, tally.declined, tally.hint_pivoted
    );
    assert!(tally.hint_pivoted * 10 <= tally.solves, "{} hinted solves pivoted", tally.hint_pivoted);
}

/// The restriction of a star's program to a boundary facet's plane (K = 2) or a feature edge's
/// line (K = 1), as `--boundary slide` solves it: the restricted families are again of the
/// class, and the dedicated solve on them is certified for the restricted program (checked on
/// the restricted pieces of the star's own program) at the general driver's optimum.
fn check_restricted<const K: usize>(m: &Mesh, vertices: &[usize], basis: [[f64; 3]; K], tally: &mut Tally) {
    use qcsmooth_core::qcp::OnAffine;
    let spec = Spec::parse(&[("min-mean-ratio".to_string(), 1.0)], m).unwrap();
    let mut prog = SimplexProgram::<3>::default();
    let mut pq = Vec::new();
    let mut ws = PowQuadWorkspace::default();
    for &v in vertices {
        simplex_star_program_into(m, v, &spec, &mut prog);
        assert!(as_powquad_into(&prog.pieces, &mut pq));
        let on: Vec<_> = pq.iter().map(|f| f.on_affine(&[0.0; 3], &basis)).collect();
        if !on.iter().all(|f| f.is_valid()) {
            continue;
        }
        let fams: Vec<OnAffine<'_, _, 3, K>> =
            prog.pieces.iter().map(|p| OnAffine { family: p, p0: [0.0; 3], basis }).collect();
        let hs: Vec<_> = prog.kernel.iter().filter_map(|k| k.on_affine(&[0.0; 3], &basis)).collect();
        let x0 = [0.0; K];
        tally.solves += 1;
        let general = qcp::solve(&fams, &hs, x0, &Default::default());
        let mut sol = Solution::empty(x0);
        if !solve_powquad_into(&mut ws, &on, &hs, x0, &[], &mut sol) {
            tally.declined += 1;
            continue;
        }
        qcp::verify(&fams, &hs, &sol, CERTIFICATE_TOL).unwrap_or_else(|e| panic!("K = {K}, vertex {v}: {e}"));
        assert_eq!(general.status, Status::Optimal);
        let rel = (sol.t - general.t).abs() / (1.0 + general.t.abs());
        assert!(rel <= 1e-9, "K = {K}, vertex {v}: level {} against {}", sol.t, general.t);
    }
}

#[test]
fn restricted_to_a_facet_or_a_feature_edge_the_solves_are_certified_at_the_general_optimum() {
    let mut tally = Tally::default();
    for seed in 1..4 {
        let m = grid(3, 4, 0.3, seed);
        let p = |v: usize| -> [f64; 3] { m.point(v) };
        let inner = |c: f64| c > 1e-9 && c < 1.0 - 1e-9;
        let face: Vec<usize> =
            (0..m.n_vertices()).filter(|&v| p(v)[2] == 0.0 && inner(p(v)[0]) && inner(p(v)[1])).collect();
        let edge: Vec<usize> =
            (0..m.n_vertices()).filter(|&v| p(v)[1] == 0.0 && p(v)[2] == 0.0 && inner(p(v)[0])).collect();
        assert!(!face.is_empty() && !edge.is_empty());
        check_restricted::<2>(&m, &face, [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], &mut tally);
        check_restricted::<1>(&m, &edge, [[1.0, 0.0, 0.0]], &mut tally);
    }
    assert!(tally.solves >= 20, "{} solves", tally.solves);
    assert!(tally.declined * 10 <= tally.solves, "declined {} of {}", tally.declined, tally.solves);
}
