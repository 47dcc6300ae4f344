//! The dedicated solver (`qcp::powquad`) on the solid angles' programs, whose pieces it takes
//! as they are (`criteria::spatial::quotient`): a piece's N, ∇N, ∇²N and L agree with its
//! value and gradient (and ∇²N with differences of ∇N); a cold solve declines (no piece has
//! a minimiser to start from); and from a hint, the support of the star's solve before its
//! vertex moved, or from the support of a short sequential LP run (`solve_powquad_seeded_into`,
//! what placements use), every solve it accepts carries a
//! certificate that the independent check accepts, at the general LP-type driver's level, and
//! it declines seldom.

use qcsmooth_core::criteria::spatial::place::solve_options;
use qcsmooth_core::criteria::spatial::program::{simplex_star_program_into, SimplexProgram};
use qcsmooth_core::criteria::spatial::quotient::{quotient_program, SEED_SLP_ITERS};
use qcsmooth_core::criteria::Spec;
use qcsmooth_core::mesh::generate::{icosahedral_star, perturbed_cube};
use qcsmooth_core::qcp::powquad::{
    decline, solve_powquad_into, solve_powquad_seeded_into, Hint, NumHess, PowQuadWorkspace, QuotFamily,
};
use qcsmooth_core::qcp::{self, Family, SlpWorkspace, Solution, Status, CERTIFICATE_TOL};
use qcsmooth_core::Mesh;

const CRITERIA: [&str; 2] = ["min-solid-angle", "min-interior-solid-angle"];

fn meshes() -> Vec<Mesh> {
    let mut m: Vec<Mesh> = (0..30).map(|s| icosahedral_star(700 + s, s % 3 == 0, s % 4 == 0)).collect();
    m.push(perturbed_cube(216, 0.3, 5));
    m
}

#[test]
fn a_pieces_parts_agree_with_its_value_gradient_and_differences() {
    let mut checked = 0;
    for m in meshes().iter().take(8) {
        for c in CRITERIA {
            let spec = Spec::parse(&[(c.to_string(), 1.0)], m).unwrap();
            let mut prog = SimplexProgram::<3>::default();
            for v in (0..m.n_vertices()).filter(|&v| !m.is_fixed(v)) {
                simplex_star_program_into(m, v, &spec, &mut prog);
                assert!(quotient_program(&prog.pieces), "{c}: the program is of the class");
                for (i, p) in prog.pieces.iter().enumerate() {
                    // points inside the kernel, about x0 = 0
                    let x = [0.013 * (i % 5) as f64, -0.011 * (i % 3) as f64, 0.007 * (i % 7) as f64];
                    if prog.kernel.iter().any(|h| h.violation(&x) > 0.0) {
                        continue;
                    }
                    let t = 0.3;
                    let (l, n, g, h) = p.parts_hess(&x, t);
                    let (q, gq) = p.value_grad(&x);
                    assert!(l > 0.0 && (l - p.lin_at(&x)).abs() <= 1e-12 * l.abs());
                    assert!((n / l - q).abs() <= 1e-10 * (1.0 + q.abs()), "{c}: N / L {} against {q}", n / l);
                    assert!((p.num_at(&x) - n).abs() <= 1e-12 * (1.0 + n.abs()));
                    let k = p.lin_grad();
                    // ∇q = (∇N − q k) / L, and g = ∇N − t k
                    for j in 0..3 {
                        let gn = g[j] + t * k[j];
                        let want = (gn - q * k[j]) / l;
                        assert!(
                            (want - gq[j]).abs() <= 1e-8 * (1.0 + gq[j].abs()),
                            "{c}: gradient {want} against {}",
                            gq[j]
                        );
                    }
                    let (_, _, g2) = p.parts(&x, t);
                    for j in 0..3 {
                        assert!((g2[j] - g[j]).abs() <= 1e-12 * (1.0 + g[j].abs()));
                    }
                    // ∇²N against central differences of ∇N
                    let e = 1e-6;
                    for j in 0..3 {
                        let (mut xp, mut xm) = (x, x);
                        xp[j] += e;
                        xm[j] -= e;
                        let (_, _, gp) = p.parts(&xp, t);
                        let (_, _, gm) = p.parts(&xm, t);
                        for r in 0..3 {
                            let fd = (gp[r] - gm[r]) / (2.0 * e);
                            let an = h.entry(r, j);
                            assert!(
                                (fd - an).abs() <= 1e-5 * (1.0 + an.abs()),
                                "{c}: Hessian {an} against {fd}"
                            );
                        }
                    }
                    checked += 1;
                }
            }
        }
    }
    assert!(checked > 300, "{checked} pieces checked");
}

#[test]
fn hinted_solves_are_certified_at_the_general_drivers_level_and_cold_ones_decline() {
    let mut ws = PowQuadWorkspace::default();
    let (mut solves, mut declined) = (0usize, 0usize);
    for mut m in meshes() {
        for c in CRITERIA {
            let spec = Spec::parse(&[(c.to_string(), 1.0)], &m).unwrap();
            let mut prog = SimplexProgram::<3>::default();
            let free: Vec<usize> = (0..m.n_vertices()).filter(|&v| !m.is_fixed(v)).collect();
            for v in free {
                simplex_star_program_into(&m, v, &spec, &mut prog);
                let x0 = [0.0; 3];
                let first = qcp::solve(&prog.pieces, &prog.kernel, x0, &solve_options(&prog, 1));
                assert_eq!(first.status, Status::Optimal);
                let mut sol = Solution::empty(x0);
                assert!(!solve_powquad_into(&mut ws, &prog.pieces, &prog.kernel, x0, &[], &mut sol));
                assert_eq!(ws.stats.declined, decline::START);
                let hint = Hint::of_support(&first.basis, &first.active_halfspaces);
                // The vertex moves half way to its optimum (as a sweep moves it, with the
                // program's families and indices unchanged): the hint is then a stale support.
                let here: [f64; 3] = m.point(v);
                let opt = prog.to_global(&first.x);
                m.set_point::<3>(v, [0, 1, 2].map(|i| 0.5 * (here[i] + opt[i])));
                simplex_star_program_into(&m, v, &spec, &mut prog);
                let general = qcp::solve(&prog.pieces, &prog.kernel, x0, &solve_options(&prog, 1));
                assert_eq!(general.status, Status::Optimal);
                solves += 1;
                if !solve_powquad_into(&mut ws, &prog.pieces, &prog.kernel, x0, hint.members(), &mut sol) {
                    declined += 1;
                    m.set_point::<3>(v, here);
                    continue;
                }
                qcp::verify(&prog.pieces, &prog.kernel, &sol, CERTIFICATE_TOL)
                    .unwrap_or_else(|e| panic!("{c}, vertex {v}: {e}"));
                let rel = (sol.t - general.t).abs() / (1.0 + general.t.abs());
                assert!(rel <= 1e-8, "{c}, vertex {v}: level {} against {}", sol.t, general.t);
                m.set_point::<3>(v, here);
            }
        }
    }
    eprintln!("{solves} hinted solves, {declined} declined");
    assert!(solves > 150, "{solves} solves");
    assert!(declined * 10 <= solves, "declined {declined} of {solves}");
}

/// Cold solves of `criteria` on the free vertices of `meshes`, seeded by a short sequential LP
/// run: (solves, declined).
fn seeded<const D: usize>(meshes: &[Mesh], criteria: &[&str]) -> (usize, usize) {
    let (mut pq, mut slp) = (PowQuadWorkspace::default(), SlpWorkspace::<D>::default());
    let (mut solves, mut declined) = (0usize, 0usize);
    for m in meshes {
        for &c in criteria {
            let spec = Spec::parse(&[(c.to_string(), 1.0)], m).unwrap();
            let mut prog = SimplexProgram::<D>::default();
            for v in (0..m.n_vertices()).filter(|&v| !m.is_fixed(v)) {
                simplex_star_program_into(m, v, &spec, &mut prog);
                assert!(quotient_program(&prog.pieces), "{c}: the program is of the class");
                let x0 = [0.0; D];
                let general = qcp::solve(&prog.pieces, &prog.kernel, x0, &solve_options(&prog, 1));
                assert_eq!(general.status, Status::Optimal);
                let (mut sol, mut spare) = (Solution::empty(x0), Solution::empty(x0));
                solves += 1;
                if !solve_powquad_seeded_into(
                    &mut pq,
                    &mut slp,
                    &prog.pieces,
                    &prog.kernel,
                    x0,
                    SEED_SLP_ITERS,
                    None,
                    &mut sol,
                    &mut spare,
                ) {
                    declined += 1;
                    continue;
                }
                qcp::verify(&prog.pieces, &prog.kernel, &sol, CERTIFICATE_TOL)
                    .unwrap_or_else(|e| panic!("{c}, vertex {v}: {e}"));
                let rel = (sol.t - general.t).abs() / (1.0 + general.t.abs());
                assert!(rel <= 1e-8, "{c}, D = {D}, vertex {v}: level {} against {}", sol.t, general.t);
            }
        }
    }
    (solves, declined)
}

#[test]
fn cold_solves_seeded_by_a_short_sequential_lp_run_are_certified_at_the_general_drivers_level() {
    let (solves, declined) = seeded::<3>(&meshes(), &CRITERIA);
    eprintln!("{solves} seeded cold solves, {declined} declined");
    assert!(solves > 150, "{solves} solves");
    assert!(declined * 10 <= solves, "declined {declined} of {solves}");
}
