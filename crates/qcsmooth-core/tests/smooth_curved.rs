//! Curved boundaries under a surface tolerance (`SmoothOptions::surface_tolerance`): no
//! boundary vertex ends farther than ε h from the input boundary surface (distances computed
//! here, independently, to every input boundary facet), nothing inverts, the worst never drops,
//! runs are deterministic, real corners stay, `slide` and `fixed` are unchanged where nothing
//! is curved; and the ellipsoid-constrained program of one star against dense sampling.

use qcsmooth_core::criteria::curved::{
    planar_solver, solve_in_ellipsoid, solve_in_ellipsoid_by, EllipsoidBuffers, PlanarSolver, SimplexSolver,
    SimplexSolverState, MIN_BOUND, SHELL, WARM_CUT,
};
use qcsmooth_core::criteria::placement::solve_with_fallbacks_walls;
use qcsmooth_core::criteria::planar::program::star_program;
use qcsmooth_core::criteria::spatial::program::simplex_star_program;
use qcsmooth_core::criteria::{PlaceOptions, Spec};
use qcsmooth_core::geom::SplitMix64;
use qcsmooth_core::mesh::generate::{bulged_cube, bulged_square, cube_tets, perturb, square_triangles};
use qcsmooth_core::mesh::surface::{InputSurface, Quadric};
use qcsmooth_core::mesh::validity::{cell_validity, Validity};
use qcsmooth_core::mesh::BuildOptions;
use qcsmooth_core::options::{Boundary, Method, SmoothOptions};
use qcsmooth_core::qcp::{verify, Family, Halfspace, Solution, CERTIFICATE_TOL};
use qcsmooth_core::smooth::optimal::{mesh_worst, optimal};
use qcsmooth_core::smooth::{SmoothReport, SweepStats};
use qcsmooth_core::{CellKind, Mesh};

fn opts(eps: Option<f64>, boundary: Boundary, _dim: usize) -> SmoothOptions {
    SmoothOptions {
        method: Method::Optimal,
        boundary,
        surface_tolerance: eps,
        sweeps: 8,
        ..Default::default()
    }
}

fn run(m: &mut Mesh, o: &SmoothOptions) -> (SmoothReport, Vec<f64>) {
    let mut worst = Vec::new();
    let rep = optimal(m, o, &mut |s: &SweepStats| {
        worst.push(s.worst);
        true
    })
    .unwrap();
    (rep, worst)
}

/// Every boundary facet of the mesh (facets used by one cell), as node ids.
fn boundary_facets(m: &Mesh) -> Vec<Vec<usize>> {
    let mut all: Vec<Vec<usize>> = Vec::new();
    for c in 0..m.n_cells() {
        let n = m.cell(c);
        for skip in 0..n.len() {
            let mut f: Vec<usize> = (0..n.len()).filter(|&i| i != skip).map(|i| n[i] as usize).collect();
            f.sort_unstable();
            all.push(f);
        }
    }
    all.sort();
    let mut out = Vec::new();
    let mut i = 0;
    while i < all.len() {
        let j = (i..all.len()).find(|&j| all[j] != all[i]).unwrap_or(all.len());
        if j - i == 1 {
            out.push(all[i].clone());
        }
        i = j;
    }
    out
}

fn sub3(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn dot3(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Closest point of triangle abc to p by Voronoi regions (Ericson, Real-Time Collision
/// Detection, 5.1.5): a different construction from the library's.
fn closest_on_triangle(p: [f64; 3], a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> [f64; 3] {
    let lerp = |u: [f64; 3], w: [f64; 3], t: f64| [u[0] + t * w[0], u[1] + t * w[1], u[2] + t * w[2]];
    let (ab, ac, ap) = (sub3(b, a), sub3(c, a), sub3(p, a));
    let (d1, d2) = (dot3(ab, ap), dot3(ac, ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = sub3(p, b);
    let (d3, d4) = (dot3(ab, bp), dot3(ac, bp));
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return lerp(a, ab, d1 / (d1 - d3));
    }
    let cp = sub3(p, c);
    let (d5, d6) = (dot3(ab, cp), dot3(ac, cp));
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return lerp(a, ac, d2 / (d2 - d6));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return lerp(b, sub3(c, b), (d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    let den = 1.0 / (va + vb + vc);
    let (v, w) = (vb * den, vc * den);
    let q = lerp(a, ab, v);
    lerp(q, ac, w)
}

/// Distance from p to the input boundary (every boundary facet of `m0`).
fn surface_distance(m0: &Mesh, facets: &[Vec<usize>], p: &[f64]) -> f64 {
    let mut best = f64::INFINITY;
    for f in facets {
        let d = if m0.dim() == 2 {
            let (a, b) = (m0.point::<2>(f[0]), m0.point::<2>(f[1]));
            let e = [b[0] - a[0], b[1] - a[1]];
            let t =
                (((p[0] - a[0]) * e[0] + (p[1] - a[1]) * e[1]) / (e[0] * e[0] + e[1] * e[1])).clamp(0.0, 1.0);
            ((p[0] - a[0] - t * e[0]).powi(2) + (p[1] - a[1] - t * e[1]).powi(2)).sqrt()
        } else {
            let q = closest_on_triangle([p[0], p[1], p[2]], m0.point(f[0]), m0.point(f[1]), m0.point(f[2]));
            dot3(sub3([p[0], p[1], p[2]], q), sub3([p[0], p[1], p[2]], q)).sqrt()
        };
        best = best.min(d);
    }
    best
}

/// The properties of one run under tolerance `eps`; returns (worst with the tolerance, with
/// slide alone, curved vertices that moved).
fn check_run(m0: &Mesh, eps: f64) -> (f64, f64, usize) {
    let d = m0.dim();
    let o = opts(Some(eps), Boundary::Slide, d);
    let spec = Spec::parse(&o.criterion, m0).unwrap();
    let before = mesh_worst(m0, &spec);
    let mut m = m0.clone();
    let (rep, worst) = run(&mut m, &o);
    // The worst never drops, sweep after sweep.
    assert!(worst[0] >= before, "{worst:?} from {before}");
    for w in worst.windows(2) {
        assert!(w[1] >= w[0], "worst dropped: {worst:?}");
    }
    for c in 0..m.n_cells() {
        assert_eq!(cell_validity(&m, c), Validity::Valid, "cell {c}");
    }
    m.check_invariants().unwrap();
    // No boundary vertex farther than ε h from the input surface; real corners unmoved.
    let facets = boundary_facets(m0);
    let mut moved_off = 0;
    let mut max_rel: f64 = 0.0;
    for v in (0..m.n_vertices()).filter(|&v| m0.is_boundary(v)) {
        let (p0, p) = (&m0.coords()[v * d..v * d + d], &m.coords()[v * d..v * d + d]);
        let h = m0.mean_edge_length(v);
        let dist = surface_distance(m0, &facets, p);
        assert!(dist <= eps * h * (1.0 + 1e-12), "vertex {v}: {dist} from the surface, bound {}", eps * h);
        max_rel = max_rel.max(dist / h);
        if dist > 1e-9 * h {
            moved_off += 1;
        }
        // A vertex where the bulge meets a flat side is a ridge of about 90°, and a corner of the
        // box is a corner: they stay.
        let on_ridge = if d == 2 {
            (p0[0] == 0.0 || p0[0] == 1.0) && (p0[1] == 0.0 || p0[1] >= 1.0)
        } else {
            let sides = p0.iter().take(2).filter(|&&c| c == 0.0 || c == 1.0).count();
            sides >= 1 && p0[2] >= 1.0 || sides == 2 && p0[2] == 0.0
        };
        if on_ridge {
            assert_eq!(p0, p, "ridge vertex {v} moved");
        }
    }
    // The report's largest distance is an upper bound of the true one, itself within ε.
    let dom = rep.domain.clone().unwrap();
    assert!(dom.curved_vertices > 0);
    assert!(dom.max_surface_distance_rel <= eps * (1.0 + 1e-12));
    assert!(dom.max_surface_distance_rel >= max_rel * (1.0 - 1e-9) - 1e-15);
    // A vertex reported on the kernel's margin sits close to the facet opposite it in some
    // cell of its star (the margin is 1e-3 of its length scale), not merely on its surface
    // bound.
    for &v in &rep.on_margin {
        let slack = kernel_slack(&m, v) / m.mean_edge_length(v);
        assert!(slack < 1e-2, "vertex {v} reported on the margin with a kernel slack of {slack} h");
    }
    // Deterministic.
    let mut again = m0.clone();
    run(&mut again, &o);
    assert_eq!(again.coords(), m.coords());
    let mut slid = m0.clone();
    run(&mut slid, &opts(None, Boundary::Slide, d));
    (mesh_worst(&m, &spec), mesh_worst(&slid, &spec), moved_off)
}

/// The smallest distance from vertex `v` to the line (plane) through the other nodes of a cell
/// of its star.
fn kernel_slack(m: &Mesh, v: usize) -> f64 {
    let d = m.dim();
    let p = |u: usize| -> [f64; 3] {
        let c = &m.coords()[u * d..u * d + d];
        [c[0], c[1], if d == 3 { c[2] } else { 0.0 }]
    };
    let x = p(v);
    m.cells_of(v)
        .iter()
        .map(|&c| {
            let others: Vec<[f64; 3]> =
                m.cell(c as usize).iter().map(|&u| u as usize).filter(|&u| u != v).map(p).collect();
            if d == 2 {
                let (a, b) = (others[0], others[1]);
                let e = sub3(b, a);
                let w = sub3(x, a);
                (e[0] * w[1] - e[1] * w[0]).abs() / dot3(e, e).sqrt()
            } else {
                let (a, b, c) = (others[0], sub3(others[1], others[0]), sub3(others[2], others[0]));
                let n = [b[1] * c[2] - b[2] * c[1], b[2] * c[0] - b[0] * c[2], b[0] * c[1] - b[1] * c[0]];
                dot3(n, sub3(x, a)).abs() / dot3(n, n).sqrt()
            }
        })
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn planar_curved_sides_stay_within_the_tolerance() {
    let mut lifted = 0;
    for seed in 0..4 {
        let m0 = bulged_square(8, 0.15, seed);
        let (with, slide, off) = check_run(&m0, 0.05);
        assert!(off > 0, "seed {seed}: no vertex left the surface");
        assert!(with >= slide - 1e-9, "seed {seed}: tolerance {with} < slide {slide}");
        lifted += (with > slide + 1e-6) as usize;
    }
    assert!(lifted >= 2, "the tolerance lifted the worst angle on {lifted} of 4 meshes");
}

#[test]
fn curved_faces_of_tetrahedra_stay_within_the_tolerance() {
    let mut lifted = 0;
    for seed in 0..2 {
        let m0 = bulged_cube(4, 0.1, seed);
        let (with, slide, off) = check_run(&m0, 0.05);
        assert!(off > 0, "seed {seed}: no vertex left the surface");
        lifted += (with > slide + 1e-6) as usize;
    }
    assert!(lifted >= 1, "the tolerance lifted the worst dihedral on {lifted} of 2 meshes");
}

/// The unit square whose top side is straight for x ≤ 1/2 and bends smoothly down to the
/// parabola y = 1 − β (2x − 1)² beyond: segment vertices next to curved ones.
fn half_curved_square(n: usize, beta: f64, seed: u64) -> Mesh {
    let (mut c, t) = square_triangles(n, n);
    for i in 0..c.len() / 2 {
        let (x, y) = (c[2 * i], c[2 * i + 1]);
        let dx = (2.0 * x - 1.0).max(0.0);
        c[2 * i + 1] = y - beta * dx * dx * y;
    }
    let (mut m, _) = Mesh::build(2, c, &[(CellKind::Triangle, &t)], &BuildOptions::default()).unwrap();
    perturb(&mut m, 0.3, seed);
    m
}

#[test]
fn flat_features_next_to_curved_parts_keep_their_lines() {
    for seed in 0..3 {
        let m0 = half_curved_square(10, 0.2, 40 + seed);
        // The straight half of the top side slides, the curved half may leave the surface;
        // the vertices of the straight half stay on y = 1 exactly.
        let (with, slide, off) = check_run(&m0, 0.1);
        assert!(off > 0 && with >= slide - 1e-9);
        let mut m = m0.clone();
        run(&mut m, &opts(Some(0.1), Boundary::Slide, 2));
        for v in (0..m.n_vertices()).filter(|&v| m0.coords()[2 * v + 1] == 1.0) {
            assert_eq!(m.coords()[2 * v + 1], 1.0, "vertex {v} left the straight side");
        }
    }
}

#[test]
fn without_curved_vertices_a_tolerance_changes_nothing() {
    // A square and a cube have no curved boundary vertex: slide with and without a tolerance
    // give the same bits, and fixed stays fixed.
    let (c, t) = square_triangles(6, 6);
    let (mut sq, _) = Mesh::build(2, c, &[(CellKind::Triangle, &t)], &BuildOptions::default()).unwrap();
    perturb(&mut sq, 0.3, 5);
    let (c, t) = cube_tets(3);
    let (mut cu, _) = Mesh::build(3, c, &[(CellKind::Tetra, &t)], &BuildOptions::default()).unwrap();
    perturb(&mut cu, 0.25, 5);
    for m0 in [sq, cu] {
        let d = m0.dim();
        let (mut a, mut b) = (m0.clone(), m0.clone());
        let (ra, _) = run(&mut a, &opts(Some(0.1), Boundary::Slide, d));
        run(&mut b, &opts(None, Boundary::Slide, d));
        assert_eq!(a.coords(), b.coords());
        assert_eq!(ra.domain.unwrap().curved_vertices, 0);
    }
    // A tolerance needs the sliding boundary.
    let mut m = bulged_square(4, 0.15, 1);
    assert!(optimal(&mut m, &opts(Some(0.1), Boundary::Fixed, 2), &mut |_: &SweepStats| true).is_err());
    assert!(optimal(&mut m, &opts(Some(0.0), Boundary::Slide, 2), &mut |_: &SweepStats| true).is_err());
    assert!(optimal(&mut m, &opts(Some(f64::NAN), Boundary::Slide, 2), &mut |_: &SweepStats| true).is_err());
}

/// `x` in the frame y = (x − origin) / h.
fn local<const D: usize>(x: &[f64; D], origin: &[f64; D], h: f64) -> [f64; D] {
    std::array::from_fn(|i| (x[i] - origin[i]) / h)
}

/// A copy of `m` with boundary vertex `v` moved by a random step of about `size` times its
/// mean edge length (`None` when a cell of its star would not stay valid).
fn moved(m: &Mesh, v: usize, size: f64, rng: &mut SplitMix64) -> Option<Mesh> {
    let d = m.dim();
    let h = m.mean_edge_length(v);
    let mut out = m.clone();
    for i in 0..d {
        out.coords_mut()[v * d + i] += rng.uniform(-size, size) * h;
    }
    m.cells_of(v).iter().all(|&c| cell_validity(&out, c as usize) == Validity::Valid).then_some(out)
}

/// A solver of the polytope programs of [`solve_in_ellipsoid_by`].
type PolytopeSolver<'a, const D: usize> = &'a mut dyn FnMut(&[Halfspace<D>], &mut Solution<D>);

/// The bounded program of one star of a curved boundary vertex (pieces, kernel, quadric, the
/// input point, the bound's level), and the sampling grid that checks it (`n` samples per axis
/// over [−span, span]^D, the best within `gap`).
type BoundedStar<'a, const D: usize, F> =
    (&'a [F], &'a [Halfspace<D>], &'a Quadric<D>, [f64; D], f64, (usize, f64, f64));

/// One star of a curved boundary vertex against dense sampling: the solve is certified, its
/// point feasible for the full bound and in the kernel, no sample of the set with the shrunk
/// bound ([`SHELL`]) beats it, and the best sample comes within the grid's gap. `solve` solves
/// the polytope programs (`None`: the general driver, as [`solve_in_ellipsoid`]). Returns the
/// optimum's level.
fn check_star<const D: usize, F: Family<D>>(
    star: &BoundedStar<'_, D, F>,
    lead: Option<[f64; D]>,
    solve: Option<PolytopeSolver<'_, D>>,
    what: &str,
) -> f64 {
    let (pieces, kernel, q, centre, r2, (n, span, gap)) = *star;
    let centre = &centre;
    let po = PlaceOptions::default();
    let mut buf = EllipsoidBuffers::default();
    let sol = match solve {
        Some(s) => solve_in_ellipsoid_by(pieces, kernel, q, centre, r2, lead, &mut buf, s),
        None => solve_in_ellipsoid(pieces, kernel, q, centre, r2, lead, &po, &mut buf),
    }
    .unwrap();
    assert!(sol.optimal, "{what}: not certified ({} cuts)", sol.cuts);
    assert!(verify(pieces, &buf.halfspaces, &buf.solution, CERTIFICATE_TOL).is_ok(), "{what}: certificate");
    assert!(q.value(&sol.x) <= r2 * (1.0 + 1e-12), "{what}: outside the bound");
    assert!(kernel.iter().all(|k| k.violation(&sol.x) <= 1e-12), "{what}: outside the kernel");
    let obj = |y: &[f64; D]| pieces.iter().map(|p| p.value(y)).fold(f64::NEG_INFINITY, f64::max);
    let t_sol = obj(&sol.x);
    // The program bounds Q by the shrunk radius: samples of that set cannot beat it.
    let inner = r2 * (1.0 - SHELL).powi(2);
    let mut best = f64::INFINITY;
    let mut idx = [0usize; D];
    'grid: loop {
        let y: [f64; D] = std::array::from_fn(|i| span * (2.0 * idx[i] as f64 / n as f64 - 1.0));
        if q.value(&y) <= inner && kernel.iter().all(|k| k.violation(&y) <= 0.0) {
            best = best.min(obj(&y));
        }
        for i in 0..D {
            idx[i] += 1;
            if idx[i] <= n {
                continue 'grid;
            }
            idx[i] = 0;
        }
        break;
    }
    assert!(t_sol <= best + 1e-9 * (1.0 + best.abs()), "{what}: optimum {t_sol} > sample {best}");
    assert!(best - t_sol <= gap * (1.0 + t_sol.abs()), "{what}: sample {best} far above {t_sol}");
    t_sol
}

/// The program over kernel ∩ {Q ≤ r²} against dense sampling (see [`check_star`]), from the
/// input position (Q = 0 there) and from positions off the surface close to the bound (where
/// the solve starts with a cut, [`WARM_CUT`], and cuts radially from the input position).
#[test]
fn the_ellipsoid_constrained_optimum_matches_dense_sampling() {
    let (mut checked, mut warm) = (0, 0);
    let (mut tets, mut bounded, mut active, mut warm_started) = (0, 0, 0, 0);
    let po = PlaceOptions::default();
    // Planar stars of curved boundary vertices.
    for seed in 0..6 {
        let m0 = bulged_square(6, 0.2, 100 + seed);
        let spec = Spec::parse(&[], &m0).unwrap();
        let surf = InputSurface::new(&m0);
        let mut rng = SplitMix64(seed);
        for v in (0..m0.n_vertices()).filter(|&v| m0.is_boundary(v) && surf.curved(&m0, v)) {
            let off = moved(&m0, v, 0.05, &mut rng);
            for m in std::iter::once(&m0).chain(off.as_ref()) {
                let prog = star_program(m, v, &spec).unwrap();
                let q = Quadric::local(&surf.facets_of::<2>(m, v), &prog.origin, prog.h);
                let centre = local(&surf.input_point::<2>(v), &prog.origin, prog.h);
                // From the input position a random bound; off the surface one that the
                // current position meets at 60% to 97% of its radius.
                let c = q.value(&[0.0; 2]);
                let r2 = if c == 0.0 {
                    rng.uniform(0.02, 0.2).powi(2)
                } else {
                    c / rng.uniform(0.6, 0.97).powi(2)
                };
                warm += (c > WARM_CUT * r2) as usize;
                let what = format!("planar {seed} v {v}");
                let star: BoundedStar<'_, 2, _> =
                    (&prog.pieces, &prog.kernel, &q, centre, r2, (400, 1.2, 2e-2));
                let t_general = check_star(&star, None, None, &what);
                // The same bounded program solved as the sweeps solve it (the circle solver,
                // [`planar_solver`]; the first cut towards the link's centroid): the same
                // optimum up to the shell between E' and E (each is optimal over E' and
                // feasible in E: both lie between the two optima).
                let lead = Some(prog.centre);
                let as_sweeps = |solve: PolytopeSolver<'_, 2>, what: &str| {
                    let t = check_star(&star, lead, Some(solve), what);
                    assert!(
                        (t - t_general).abs() <= 2.0 * SHELL * (1.0 + t_general.abs()),
                        "{what}: {t} vs {t_general}"
                    );
                };
                let mut qws = Default::default();
                let mut solve = planar_solver(&prog, &spec, &po, &mut qws);
                let what = format!("{what} (circles first)");
                as_sweeps(&mut solve, &what);
                // And with its first solve started from the support a first placement found,
                // as a sweep's next visit starts (`PlanarSolver::new` with `first`).
                let support = {
                    let mut qws = Default::default();
                    let mut solver = PlanarSolver::new(&prog, &spec, &po, &mut qws, None);
                    let mut buf = EllipsoidBuffers::default();
                    let solve = |hs: &[Halfspace<2>], out: &mut Solution<2>| solver.solve(hs, out);
                    solve_in_ellipsoid_by(&prog.pieces, &prog.kernel, &q, &centre, r2, lead, &mut buf, solve);
                    solver.support()
                };
                if support.is_some() {
                    warm_started += 1;
                }
                let mut qws = Default::default();
                let mut solver = PlanarSolver::new(&prog, &spec, &po, &mut qws, support);
                let mut solve = |hs: &[Halfspace<2>], out: &mut Solution<2>| solver.solve(hs, out);
                as_sweeps(&mut solve, &format!("{what} (warm-started)"));
                checked += 1;
            }
        }
    }
    // Stars of curved boundary vertices of tetrahedra.
    for seed in 0..2 {
        let m0 = bulged_cube(3, 0.12, 200 + seed);
        let spec = Spec::parse(&[], &m0).unwrap();
        let surf = InputSurface::new(&m0);
        let mut rng = SplitMix64(seed + 7);
        for v in (0..m0.n_vertices()).filter(|&v| m0.is_boundary(v) && surf.curved(&m0, v)) {
            let off = moved(&m0, v, 0.05, &mut rng);
            for m in std::iter::once(&m0).chain(off.as_ref()) {
                let prog = simplex_star_program::<3>(m, v, &spec);
                let q = Quadric::local(&surf.facets_of::<3>(m, v), &prog.origin, prog.h);
                let centre = local(&surf.input_point::<3>(v), &prog.origin, prog.h);
                let c = q.value(&[0.0; 3]);
                let r2 = if c == 0.0 { 0.08f64.powi(2) } else { c / rng.uniform(0.6, 0.97).powi(2) };
                warm += (c > WARM_CUT * r2) as usize;
                let what = format!("tet {seed} v {v}");
                let star: BoundedStar<'_, 3, _> =
                    (&prog.pieces, &prog.kernel, &q, centre, r2, (60, 0.6, 5e-2));
                let t_plain = check_star(&star, None, None, &what);
                // With the first cut towards the link's centroid, as the sweeps solve it: the
                // same optimum up to the shell between E' and E.
                let what = format!("{what} (led by the link centroid)");
                let lead = Some(prog.centre);
                let t_led = check_star(&star, lead, None, &what);
                assert!(
                    (t_led - t_plain).abs() <= 2.0 * SHELL * (1.0 + t_plain.abs()),
                    "{what}: {t_led} vs {t_plain}"
                );
                // And solved as the sweeps solve it: the dedicated volume-length solver,
                // warm-started after each cut ([`SimplexSolver`]).
                let what = format!("{what} (dedicated solver)");
                let mut st = SimplexSolverState::default();
                let mut solver = SimplexSolver::new(&prog, &po, true, &mut st);
                let mut solve = |hs: &[Halfspace<3>], out: &mut Solution<3>| solver.solve_into(hs, out);
                let t_pq = check_star(&star, lead, Some(&mut solve), &what);
                assert!(
                    (t_pq - t_plain).abs() <= 2.0 * SHELL * (1.0 + t_plain.abs()),
                    "{what}: {t_pq} vs {t_plain}"
                );
                // And at once, the bound a member of the dedicated solver's working sets
                // (`SimplexSolver::solve_bounded`, what a curved placement tries first): its
                // certificate (the kernel and the bound's tangent halfspace) verifies, its point
                // is feasible, and its optimum is the cutting planes' up to the shell.
                let what = format!("{what} (bound in the working set)");
                let mut st = SimplexSolverState::default();
                let mut solver = SimplexSolver::new(&prog, &po, true, &mut st);
                let mut buf = EllipsoidBuffers::default();
                // (a bound below MIN_BOUND, a vertex pinned by rounding, is left to the cuts)
                tets += (r2.sqrt() >= 2.0 * MIN_BOUND) as usize;
                if let Some(sol) = solver.solve_bounded(&q, r2, &[], &mut buf) {
                    bounded += 1;
                    active += sol.cuts;
                    assert!(sol.optimal && sol.solves == 1, "{what}");
                    assert!(
                        verify(&prog.pieces, &buf.halfspaces, &buf.solution, CERTIFICATE_TOL).is_ok(),
                        "{what}: certificate"
                    );
                    assert!(q.value(&sol.x) <= r2 * (1.0 + 1e-12), "{what}: outside the bound");
                    assert!(
                        prog.kernel.iter().all(|k| k.violation(&sol.x) <= 1e-12),
                        "{what}: outside the kernel"
                    );
                    let t_b = prog.pieces.iter().map(|p| p.value(&sol.x)).fold(f64::NEG_INFINITY, f64::max);
                    assert!(
                        (t_b - t_plain).abs() <= 2.0 * SHELL * (1.0 + t_plain.abs()),
                        "{what}: {t_b} vs {t_plain}"
                    );
                }
                checked += 1;
            }
        }
    }
    assert!(checked >= 20 && warm >= 8, "{checked} stars checked, {warm} from off the surface");
    assert!(warm_started >= 8, "{warm_started} planar stars warm-started");
    assert!(
        tets >= 6 && bounded * 10 >= tets * 9 && active * 4 >= bounded,
        "{bounded} of {tets} tet stars solved at once, {active} on the bound"
    );
}

/// On the stars of curved boundary vertices of bulged tetrahedral meshes (`min-mean-ratio`, a
/// volume-length program), each polytope program of the cutting-plane loop solved as the sweeps
/// solve it ([`SimplexSolver`]: the dedicated solver, warm-started after each cut from the last
/// support and the new cut) has the optimum the general driver finds cold on the same
/// halfspaces, with a certificate that verifies on the program's own pieces; and most solves
/// are dedicated ones, most of those warm-started.
#[test]
fn warm_started_resolves_after_cuts_match_cold_general_solves() {
    let po = PlaceOptions::default();
    let (mut solves, mut warm, mut dedicated, mut general) = (0, 0, 0, 0);
    for seed in 0..3 {
        let m0 = bulged_cube(4, 0.12, 300 + seed);
        let spec = Spec::parse(&[], &m0).unwrap();
        let surf = InputSurface::new(&m0);
        let mut rng = SplitMix64(seed + 11);
        for v in (0..m0.n_vertices()).filter(|&v| m0.is_boundary(v) && surf.curved(&m0, v)) {
            let off = moved(&m0, v, 0.05, &mut rng);
            for m in std::iter::once(&m0).chain(off.as_ref()) {
                let prog = simplex_star_program::<3>(m, v, &spec);
                let q = Quadric::local(&surf.facets_of::<3>(m, v), &prog.origin, prog.h);
                let centre = local(&surf.input_point::<3>(v), &prog.origin, prog.h);
                let c = q.value(&[0.0; 3]);
                let r2 = if c == 0.0 { 0.05f64.powi(2) } else { c / rng.uniform(0.6, 0.97).powi(2) };
                let mut st = SimplexSolverState::default();
                let mut solver = SimplexSolver::new(&prog, &po, false, &mut st);
                let mut buf = EllipsoidBuffers::default();
                let sol = {
                    let mut solve = |hs: &[Halfspace<3>], out: &mut Solution<3>| {
                        let before = solver.warm;
                        solver.solve_into(hs, out);
                        let s = &*out;
                        let cold = general_optimum(&prog.pieces, hs, prog.kernel.len());
                        assert!(
                            verify(&prog.pieces, hs, s, CERTIFICATE_TOL).is_ok(),
                            "seed {seed} v {v}: certificate ({} halfspaces)",
                            hs.len()
                        );
                        assert!(
                            (s.t - cold).abs() <= 1e-9 * (1.0 + cold.abs()),
                            "seed {seed} v {v} ({}): {} vs the general driver's {cold}",
                            if solver.warm > before { "warm" } else { "cold" },
                            s.t
                        );
                        solves += 1;
                    };
                    solve_in_ellipsoid_by(
                        &prog.pieces,
                        &prog.kernel,
                        &q,
                        &centre,
                        r2,
                        Some(prog.centre),
                        &mut buf,
                        &mut solve,
                    )
                    .unwrap()
                };
                assert!(sol.optimal, "seed {seed} v {v}: not certified after {} cuts", sol.cuts);
                assert!(verify(&prog.pieces, &buf.halfspaces, &buf.solution, CERTIFICATE_TOL).is_ok());
                assert!(q.value(&sol.x) <= r2 * (1.0 + 1e-12));
                warm += solver.warm;
                dedicated += solver.dedicated;
                general += solver.general;
            }
        }
    }
    eprintln!("{solves} solves: {dedicated} dedicated ({warm} warm-started), {general} general");
    assert_eq!(dedicated + general, solves);
    // (The general driver takes the rest of a loop whose dedicated re-solve stalled, and the
    // loops that stall run the most cuts.)
    assert!(dedicated * 2 >= solves, "{dedicated} of {solves} solves by the dedicated solver");
    assert!(warm * 2 >= dedicated, "{warm} of {dedicated} dedicated solves warm-started");
}

/// The optimal level of `pieces` over `hs` by the general driver, cold, as the placements ran it
/// before the dedicated solver (its first box sized by the first `walls` halfspaces; it must be
/// certified).
fn general_optimum<const D: usize, F: Family<D>>(pieces: &[F], hs: &[Halfspace<D>], walls: usize) -> f64 {
    let s = solve_with_fallbacks_walls(pieces, hs, walls, [0.0; D], &PlaceOptions::default());
    assert_eq!(s.status, qcsmooth_core::qcp::Status::Optimal);
    assert!(verify(pieces, hs, &s, CERTIFICATE_TOL).is_ok());
    s.t
}
