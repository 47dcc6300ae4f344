//! The dedicated disk/halfplane solver (`qcp::circles`) against the general LP-type driver on
//! random stars: same optimal level, certificates that verify independently, and a fallback
//! (return `false`) only rarely.
mod criteria_common;

use criteria_common::{random_star, star_mesh, Rng};
use qcsmooth_core::criteria::planar::place::solve_star_circles;
use qcsmooth_core::criteria::{star_program, Spec};
use qcsmooth_core::mesh::{BuildOptions, CellKind, Mesh};
use qcsmooth_core::qcp::{self, Status};

/// Criteria whose pieces are all circle families.
const CIRCLE_CRITERIA: [&str; 7] = [
    "min-angle",
    "max-external-angle",
    "min-area",
    "max-area",
    "max-external-altitude",
    "max-aspect-ratio",
    "min-area-length-ratio",
];

fn check(criteria: &[(String, f64)], stars: usize, seed: u64, max_fallback: f64) {
    check_on(criteria, stars, seed, max_fallback, random_star);
}

/// [`check`] on the stars `star` makes.
fn check_on(
    criteria: &[(String, f64)],
    stars: usize,
    seed: u64,
    max_fallback: f64,
    star: fn(&mut Rng) -> Mesh,
) {
    let mut rng = Rng(seed);
    let mut fallback = 0;
    let mut compared = 0;
    for _ in 0..stars {
        let m = star(&mut rng);
        let spec = Spec::parse(criteria, &m).unwrap();
        let prog = star_program(&m, 0, &spec).unwrap();
        let general = qcp::solve(&prog.pieces, &prog.kernel, [0.0, 0.0], &Default::default());
        let Some(fast) = solve_star_circles(&prog) else {
            fallback += 1;
            continue;
        };
        assert_eq!(fast.status, Status::Optimal);
        qcp::verify(&prog.pieces, &prog.kernel, &fast, qcp::CERTIFICATE_TOL)
            .unwrap_or_else(|e| panic!("{criteria:?}: {e} ({fast:?})"));
        if general.status == Status::Optimal {
            compared += 1;
            let tol = 1e-8 * (1.0 + general.t.abs());
            assert!(
                (fast.t - general.t).abs() <= tol,
                "{criteria:?}: circle solver t = {} but general t = {}",
                fast.t,
                general.t
            );
        }
    }
    let rate = fallback as f64 / stars as f64;
    assert!(rate <= max_fallback, "{criteria:?}: fallback on {fallback} of {stars} stars");
    assert!(compared > stars / 2, "{criteria:?}: only {compared} comparisons");
}

#[test]
fn agrees_with_general_driver_min_angle() {
    check(&[("min-angle".into(), 1.0)], 3000, 11, 0.02);
}

#[test]
fn agrees_with_general_driver_every_circle_criterion() {
    for (k, c) in CIRCLE_CRITERIA.iter().enumerate() {
        check(&[(c.to_string(), 1.0)], 400, 100 + k as u64, 0.2);
    }
}

#[test]
fn agrees_with_general_driver_mixtures() {
    check(&[("min-angle".into(), 1.0), ("max-aspect-ratio".into(), 0.5)], 400, 7, 0.1);
    check(&[("min-angle".into(), 1.0), ("max-area".into(), 1.0)], 400, 8, 0.2);
}

/// A star of 22 to 40 triangles (more than 64 min-angle families: the optimality scan's
/// one-pass form; smaller programs take its two-pass form).
fn large_star(rng: &mut Rng) -> Mesh {
    loop {
        let k = 22 + rng.below(19);
        let m = star_mesh(rng, k, 0.8, 0.4, 1.6, [0.0, 0.0]);
        let mut coords = m.coords().to_vec();
        coords[0] = rng.unif(-0.2, 0.2);
        coords[1] = rng.unif(-0.2, 0.2);
        let mut tris = Vec::new();
        for i in 0..k {
            tris.extend_from_slice(&[0, 1 + i as i64, 1 + ((i + 1) % k) as i64]);
        }
        if let Ok((m, _)) = Mesh::build(2, coords, &[(CellKind::Triangle, &tris)], &BuildOptions::default()) {
            if !m.is_fixed(0) {
                return m;
            }
        }
    }
}

#[test]
fn agrees_with_general_driver_on_large_stars() {
    check_on(&[("min-angle".into(), 1.0)], 200, 21, 0.05, large_star);
    check_on(&[("min-angle".into(), 1.0), ("max-aspect-ratio".into(), 0.5)], 100, 22, 0.1, large_star);
}

/// `max-edge` alone is solved on the squares of its pieces (disks about the link vertices):
/// the circle solver's optimum of the squares is the square of the general driver's optimum
/// of the pieces, and a placement through that path (the squares' solution converted back)
/// has a certificate that verifies on the pieces themselves.
#[test]
fn max_edge_on_squares_agrees_with_general_driver() {
    use qcsmooth_core::criteria::planar::place::place_vertex;
    use qcsmooth_core::criteria::{star_circles_into, StarProgram};
    let mut rng = Rng(41);
    let (mut fast, mut fams) = (StarProgram::default(), Vec::new());
    let mut ws = qcp::CircleWorkspace::new();
    let mut out = qcp::Solution::empty([0.0, 0.0]);
    let (mut compared, mut solved) = (0, 0);
    let stars = 1500;
    for _ in 0..stars {
        let m = random_star(&mut rng);
        let spec = Spec::parse(&[("max-edge".into(), 1.0)], &m).unwrap();
        let prog = star_program(&m, 0, &spec).unwrap();
        let general = qcp::solve(&prog.pieces, &prog.kernel, [0.0, 0.0], &Default::default());
        assert!(star_circles_into(&m, 0, &spec, &mut fast, &mut fams).unwrap());
        if qcp::circles::solve_circles(&fams, &fast.kernel, [0.0, 0.0], 64.0, &mut ws, &mut out) {
            solved += 1;
            assert_eq!(out.status, Status::Optimal);
            if general.status == Status::Optimal {
                compared += 1;
                let tol = 1e-8 * (1.0 + general.t.abs());
                assert!(
                    (out.t.sqrt() - general.t).abs() <= tol,
                    "squares: t = {} (√ {}) but general t = {}",
                    out.t,
                    out.t.sqrt(),
                    general.t
                );
            }
        }
        let p = place_vertex(&m, 0, &spec, 1).unwrap();
        assert!(p.verified, "max-edge placement not verified: {p:?}");
        // (The run-time check is on the squares; this one on the pieces themselves.)
        let (_, on_pieces) = criteria_common::place_and_verify_on_pieces(&m, 0, &spec);
        let r = on_pieces.expect("an optimal solution");
        assert!(r.is_ok(), "max-edge certificate fails on the pieces: {r:?}");
        if general.status == Status::Optimal {
            let want = general.t.max(prog.floor);
            assert!((p.t_opt - want).abs() <= 1e-8 * (1.0 + want.abs()), "t_opt {} against {want}", p.t_opt);
        }
    }
    assert!(solved >= stars * 95 / 100, "the circle solver declined {} of {stars} stars", stars - solved);
    assert!(compared > stars / 2, "only {compared} comparisons");
}

#[test]
fn refuses_programs_outside_its_class() {
    let mut rng = Rng(3);
    let m = random_star(&mut rng);
    for c in ["max-edge", "min-altitude", "max-perimeter", "min-inradius", "max-containing-radius"] {
        let spec = Spec::parse(&[(c.into(), 1.0)], &m).unwrap();
        let prog = star_program(&m, 0, &spec).unwrap();
        assert!(solve_star_circles(&prog).is_none(), "{c} is not a circle criterion");
    }
}

/// Warm starts: the warm support of a solve, given back as a hint, gives the same certified
/// optimum with no pivot; a wrong hint (another star's support) still gives the optimum.
#[test]
fn warm_start_from_support() {
    use qcsmooth_core::criteria::planar::place::{solve_star_circles_from, solve_star_circles_warm};
    let mut rng = Rng(21);
    let mut zero_pivot = 0;
    let mut total = 0;
    let mut last: Option<Vec<usize>> = None;
    for _ in 0..500 {
        let m = random_star(&mut rng);
        let spec = Spec::parse(&[("min-angle".into(), 1.0)], &m).unwrap();
        let prog = star_program(&m, 0, &spec).unwrap();
        let Some((cold, ids)) = solve_star_circles_warm(&prog, &[]) else { continue };
        let warm = solve_star_circles_from(&prog, &ids).expect("the optimal support as hint");
        qcp::verify(&prog.pieces, &prog.kernel, &warm, qcp::CERTIFICATE_TOL).unwrap();
        assert!((warm.t - cold.t).abs() <= 1e-10 * (1.0 + cold.t.abs()), "{} vs {}", warm.t, cold.t);
        total += 1;
        if warm.pivots == 0 {
            zero_pivot += 1;
        }
        if let Some(wids) = last {
            // A hint from another program (ids possibly out of range or meaningless here).
            if let Some(other) = solve_star_circles_from(&prog, &wids) {
                qcp::verify(&prog.pieces, &prog.kernel, &other, qcp::CERTIFICATE_TOL).unwrap();
                assert!((other.t - cold.t).abs() <= 1e-8 * (1.0 + cold.t.abs()));
            }
        }
        last = Some(ids);
    }
    assert!(zero_pivot * 10 >= total * 9, "only {zero_pivot} of {total} warm solves took no pivot");
}

/// Warm starts as a sweep makes them: the vertex at its last optimum, then its link moved by
/// up to 3% of the star's unit length, and the last solve's support as the hint. The warm
/// solve certifies the optimum that a cold one finds; the prediction from the program
/// linearised at the vertex (see `qcp::circles`, "Start") keeps the pivots after it few:
/// here 47 in 499 solves; 54 when a failed prediction still went on to the hint (instead of
/// a cold start), 66 without the pair tried when a predicted triple fails, 117 without the
/// prediction. Told that the vertex stands where the hint's solve put it
/// ([`Start::at_hint`](qcsmooth_core::qcp::circles::Start::at_hint), as the sweeps say it),
/// the solver predicts at any distance from the hint's linearised vertex: the same optimum,
/// with as few pivots (48 here: these hints' vertices lie near x0, where the radius does not
/// apply anyway).
#[test]
fn warm_start_after_small_moves() {
    use qcsmooth_core::criteria::planar::place::{solve_star_circles_from, solve_star_circles_warm};
    use qcsmooth_core::qcp::circles::{solve_circles_from, Start};
    use qcsmooth_core::qcp::{CircleFamily, CircleWorkspace, Solution};
    let mut rng = Rng(33);
    let mut ws = CircleWorkspace::new();
    let (mut pivots, mut pivots_at, mut total) = (0, 0, 0);
    for _ in 0..500 {
        let mut m = random_star(&mut rng);
        let spec = Spec::parse(&[("min-angle".into(), 1.0)], &m).unwrap();
        let prog = star_program(&m, 0, &spec).unwrap();
        let Some((sol, ids)) = solve_star_circles_warm(&prog, &[]) else { continue };
        m.set_point(0, prog.to_global(&sol.x));
        for v in 1..m.n_vertices() {
            let p: [f64; 2] = m.point(v);
            let d = [rng.unif(-0.03, 0.03) * prog.h, rng.unif(-0.03, 0.03) * prog.h];
            m.set_point(v, [p[0] + d[0], p[1] + d[1]]);
        }
        let Ok(moved) = star_program(&m, 0, &spec) else { continue };
        let (Some(cold), Some(warm)) = (solve_star_circles(&moved), solve_star_circles_from(&moved, &ids))
        else {
            continue;
        };
        qcp::verify(&moved.pieces, &moved.kernel, &warm, qcp::CERTIFICATE_TOL).unwrap();
        assert!((warm.t - cold.t).abs() <= 1e-9 * (1.0 + cold.t.abs()), "{} vs {}", warm.t, cold.t);
        // The same hint, the vertex said to stand at its solve's point.
        let fams: Vec<CircleFamily> = moved
            .pieces
            .iter()
            .map(|p| p.circle(moved.cells.iter().position(|&c| c == p.cell).unwrap()).unwrap())
            .collect();
        let start = Start { hint: &ids, centre: Some(moved.centre), predict: true, at_hint: true };
        let mut at = Solution::empty([0.0, 0.0]);
        assert!(solve_circles_from(&fams, &moved.kernel, [0.0, 0.0], 64.0, &start, &mut ws, &mut at));
        qcp::verify(&moved.pieces, &moved.kernel, &at, qcp::CERTIFICATE_TOL).unwrap();
        assert!((at.t - cold.t).abs() <= 1e-9 * (1.0 + cold.t.abs()), "{} vs {}", at.t, cold.t);
        pivots += warm.pivots;
        pivots_at += at.pivots;
        total += 1;
    }
    assert!(total >= 400, "only {total} stars solved");
    assert!(pivots * 8 <= total, "{pivots} pivots in {total} warm solves");
    assert!(
        pivots_at * 8 <= total,
        "{pivots_at} pivots in {total} warm solves told the vertex is at the hint's point"
    );
}

/// A cold solve started at the star's centre (the centroid of its link) finds the same optimum
/// as one started at the vertex, with certificates that verify; the centre is inside the
/// kernel of most random stars (so that path is the one exercised) and then the search needs
/// fewer support computations on average.
#[test]
fn centre_start_gives_the_same_optimum() {
    use qcsmooth_core::qcp::circles::{solve_circles_from, Start};
    use qcsmooth_core::qcp::{CircleFamily, CircleWorkspace, Solution};
    let mut rng = Rng(33);
    let mut ws = CircleWorkspace::new();
    let (mut inside, mut total) = (0, 0);
    let (mut calls_centre, mut calls_vertex) = (0, 0);
    for round in 0..400 {
        let m = random_star(&mut rng);
        let name = CIRCLE_CRITERIA[round % CIRCLE_CRITERIA.len()];
        let spec = Spec::parse(&[(name.into(), 1.0)], &m).unwrap();
        let prog = star_program(&m, 0, &spec).unwrap();
        let fams: Vec<CircleFamily> = prog
            .pieces
            .iter()
            .map(|p| p.circle(prog.cells.iter().position(|&c| c == p.cell).unwrap()).unwrap())
            .collect();
        let solve = |centre: Option<[f64; 2]>, ws: &mut CircleWorkspace| {
            let mut out = Solution::empty([0.0, 0.0]);
            solve_circles_from(
                &fams,
                &prog.kernel,
                [0.0, 0.0],
                64.0,
                &Start { hint: &[], centre, predict: false, at_hint: false },
                ws,
                &mut out,
            )
            .then_some(out)
        };
        let (Some(a), Some(b)) = (solve(None, &mut ws), solve(Some(prog.centre), &mut ws)) else { continue };
        for s in [&a, &b] {
            qcp::verify(&prog.pieces, &prog.kernel, s, qcp::CERTIFICATE_TOL)
                .unwrap_or_else(|e| panic!("{name}: {e} ({s:?})"));
        }
        assert!(
            (a.t - b.t).abs() <= 1e-9 * (1.0 + a.t.abs()),
            "{name}: {} from the vertex, {} from the centre",
            a.t,
            b.t
        );
        total += 1;
        if prog.kernel.iter().all(|h| h.a[0] * prog.centre[0] + h.a[1] * prog.centre[1] < h.b - 1e-6) {
            inside += 1;
            calls_centre += b.basis_calls;
            calls_vertex += a.basis_calls;
        }
    }
    assert!(total >= 350, "only {total} stars solved");
    assert!(inside * 2 >= total, "the centre was inside the kernel of only {inside} of {total} stars");
    assert!(
        calls_centre < calls_vertex,
        "{calls_centre} support computations from the centre, {calls_vertex} from the vertex"
    );
}

/// `Criterion::circle_pieces` names exactly the criteria whose pieces all convert to circle
/// families, and the circle-only program builder (`star_circles_into`, the sweeps' fast path)
/// gives, bit for bit, the conversions of the general program's pieces with the same frame,
/// kernel and floor; for the other criteria it reports that it cannot. Each family names the
/// piece it was converted from (`circle_family_role`, how placements report their basis).
/// `min-angle`'s families share their denominators by triples, as `Spec::angle_triples` tells
/// the solver.
#[test]
fn circle_only_programs_equal_the_converted_general_program() {
    use qcsmooth_core::criteria::{circle_family_role, star_circles_into, Criterion, StarProgram};
    use qcsmooth_core::qcp::circles::shares_denominators;
    let mut rng = Rng(5);
    let mut fast = StarProgram::default();
    let mut fams = Vec::new();
    for round in 0..60 {
        let m = random_star(&mut rng);
        let mut items: Vec<Vec<(String, f64)>> =
            Criterion::for_dim(2).map(|c| vec![(c.name().to_string(), 0.8)]).collect();
        items.push(vec![("min-angle".into(), 1.0), ("max-aspect-ratio".into(), 0.5)]);
        items.push(vec![("min-angle".into(), 1.0), ("max-edge".into(), 0.5)]);
        for it in items {
            let spec = Spec::parse(&it, &m).unwrap();
            let general = star_program(&m, 0, &spec).unwrap();
            let converted: Option<Vec<_>> = general
                .pieces
                .iter()
                .map(|p| {
                    let k = general.cells.iter().position(|&c| c == p.cell).unwrap();
                    p.circle_with_keys(k, general.ring[k].keys)
                })
                .collect();
            if round == 0 && it.len() == 1 {
                assert_eq!(spec.circle_pieces(), CIRCLE_CRITERIA.contains(&it[0].0.as_str()), "{it:?}");
            }
            // (`max-edge` alone is solved on the squares of its pieces.)
            let squared: Option<Vec<_>> = spec
                .squared_circles()
                .then(|| {
                    general
                        .pieces
                        .iter()
                        .map(|p| p.squared_circle(general.cells.iter().position(|&c| c == p.cell).unwrap()))
                        .collect()
                })
                .flatten();
            assert_eq!(spec.squared_circles(), it.len() == 1 && it[0].0 == "max-edge", "{it:?}");
            assert_eq!(squared.is_some(), spec.squared_circles(), "{it:?}");
            let converted = converted.or(squared);
            let complete = star_circles_into(&m, 0, &spec, &mut fast, &mut fams).unwrap();
            assert_eq!(complete, converted.is_some(), "{it:?}");
            if spec.circle_solvable() {
                assert!(complete, "{it:?}");
            }
            if round == 0 {
                assert_eq!(spec.angle_triples(), it.len() == 1 && it[0].0 == "min-angle", "{it:?}");
            }
            if spec.angle_triples() {
                // The solver's scans take this on the builder's word.
                assert!(shares_denominators(&fams), "{it:?}");
            }
            if let Some(conv) = converted {
                assert_eq!(fams, conv, "{it:?}");
                assert!(fast.pieces.is_empty());
                for (i, p) in general.pieces.iter().enumerate() {
                    let role = circle_family_role(&spec, &fast, &fams, i);
                    assert_eq!(role, Some((p.cell, p.criterion, p.role)), "{it:?} {i}");
                }
                assert_eq!(circle_family_role(&spec, &fast, &fams, fams.len()), None);
                assert_eq!(fast.kernel, general.kernel);
                assert_eq!(fast.cells, general.cells);
                assert_eq!(
                    (fast.origin, fast.h, fast.margin, fast.floor.to_bits(), fast.centre),
                    (general.origin, general.h, general.margin, general.floor.to_bits(), general.centre)
                );
            }
        }
    }
}

/// Ties: two angles at one link vertex sum to a constant, so when both are active the optimum
/// can be a whole segment of the bisector. The circle solver then answers the optimal point
/// nearest to the star's centre (the centroid of its link, when strictly inside the kernel;
/// else the current position): along the segment, a nearer point is not optimal. That holds
/// too where a third family of the support ends the segment at the answer (the solver then
/// keeps the triple without scanning along the line: the third family rises towards the
/// reference).
#[test]
fn tied_optimum_is_the_nearest_optimal_point() {
    use qcsmooth_core::qcp::Family;
    let mut rng = Rng(31);
    let (mut slid, mut kept, mut centred) = (0, 0, 0);
    for _ in 0..3000 {
        let m = random_star(&mut rng);
        let spec = Spec::parse(&[("min-angle".into(), 1.0)], &m).unwrap();
        let prog = star_program(&m, 0, &spec).unwrap();
        let Some(sol) = solve_star_circles(&prog) else { continue };
        if !(2..=3).contains(&sol.basis.len()) || !sol.active_halfspaces.is_empty() {
            continue;
        }
        // Two halfplane families (angles at fixed vertices: s = 0) with opposite, parallel
        // gradients, as a tie has.
        let halfplane = |i: usize| prog.pieces[i].circle(0).is_some_and(|f| f.s == 0.0);
        let b = &sol.basis;
        let pairs: &[(usize, usize)] = if b.len() == 2 { &[(0, 1)] } else { &[(0, 1), (0, 2), (1, 2)] };
        let tied = pairs.iter().find_map(|&(i, k)| {
            if !(halfplane(b[i]) && halfplane(b[k])) {
                return None;
            }
            let (g0, g1) = (prog.pieces[b[i]].grad(&sol.x), prog.pieces[b[k]].grad(&sol.x));
            let cross = g0[0] * g1[1] - g0[1] * g1[0];
            let n0 = g0[0].hypot(g0[1]);
            (cross.abs() <= 1e-9 * n0 * g1[0].hypot(g1[1]) && g0[0] * g1[0] + g0[1] * g1[1] < 0.0)
                .then_some([-g0[1] / n0, g0[0] / n0])
        });
        let Some(d) = tied else { continue };
        if b.len() == 2 {
            slid += 1;
        } else {
            kept += 1;
        }
        qcp::verify(&prog.pieces, &prog.kernel, &sol, qcp::CERTIFICATE_TOL).unwrap();
        let general = qcp::solve(&prog.pieces, &prog.kernel, [0.0, 0.0], &Default::default());
        assert!((sol.t - general.t).abs() <= 1e-9 * (1.0 + general.t.abs()));
        // The reference: the centre when strictly inside the kernel (the solver's box is far
        // away), else the origin (the current position).
        let c = prog.centre;
        let inside = prog.kernel.iter().all(|h| h.violation(&c) < -1e-9 * h.a[0].hypot(h.a[1]));
        let reference = if inside { c } else { [0.0, 0.0] };
        centred += inside as usize;
        // Along the segment, the direction towards the reference leaves the optimal set.
        let dist = |y: [f64; 2]| (y[0] - reference[0]).hypot(y[1] - reference[1]);
        let r = dist(sol.x);
        for eps in [1e-6, -1e-6] {
            let y = [sol.x[0] + eps * d[0], sol.x[1] + eps * d[1]];
            let optimal = prog.objective(&y) <= sol.t + 1e-12 * (1.0 + sol.t.abs())
                && prog.kernel.iter().all(|h| h.violation(&y) <= 1e-12);
            if optimal {
                assert!(dist(y) >= r - 1e-12, "a nearer optimal point: {y:?} vs {:?}", sol.x);
            }
        }
    }
    assert!(slid >= 20, "only {slid} tied optima among the stars");
    assert!(kept >= 20, "only {kept} tied pairs in triple supports among the stars");
    assert!(
        centred >= (slid + kept) / 2,
        "the centre was the reference for only {centred} of {} ties",
        slid + kept
    );
}

/// A cold start's prediction (see `qcp::circles`, "Start"): with it, a cold solve from the
/// centre finds the optimum that the search without it finds, with certificates that verify,
/// and with fewer pivots and support computations for every circle criterion.
#[test]
fn cold_start_prediction() {
    use qcsmooth_core::qcp::circles::{solve_circles_from, Start};
    use qcsmooth_core::qcp::{CircleFamily, CircleWorkspace, Solution};
    let mut ws = CircleWorkspace::new();
    for name in CIRCLE_CRITERIA {
        let mut rng = Rng(57);
        let (mut pivots_with, mut pivots_without, mut total) = (0, 0, 0);
        let (mut calls_with, mut calls_without) = (0, 0);
        for _ in 0..400 {
            let m = random_star(&mut rng);
            let spec = Spec::parse(&[(name.into(), 1.0)], &m).unwrap();
            let prog = star_program(&m, 0, &spec).unwrap();
            let fams: Vec<CircleFamily> = prog
                .pieces
                .iter()
                .map(|p| p.circle(prog.cells.iter().position(|&c| c == p.cell).unwrap()).unwrap())
                .collect();
            let solve = |predict: bool, ws: &mut CircleWorkspace| {
                let mut out = Solution::empty([0.0, 0.0]);
                solve_circles_from(
                    &fams,
                    &prog.kernel,
                    [0.0, 0.0],
                    64.0,
                    &Start { hint: &[], centre: Some(prog.centre), predict, at_hint: false },
                    ws,
                    &mut out,
                )
                .then_some(out)
            };
            let (Some(a), Some(b)) = (solve(true, &mut ws), solve(false, &mut ws)) else { continue };
            for s in [&a, &b] {
                qcp::verify(&prog.pieces, &prog.kernel, s, qcp::CERTIFICATE_TOL)
                    .unwrap_or_else(|e| panic!("{name}: {e} ({s:?})"));
            }
            assert!(
                (a.t - b.t).abs() <= 1e-9 * (1.0 + a.t.abs()),
                "{name}: {} with the prediction, {} without",
                a.t,
                b.t
            );
            total += 1;
            (pivots_with, pivots_without) = (pivots_with + a.pivots, pivots_without + b.pivots);
            (calls_with, calls_without) = (calls_with + a.basis_calls, calls_without + b.basis_calls);
        }
        assert!(total >= 350, "{name}: only {total} stars solved");
        // (Pivots with / without, support computations with / without, in 400 stars:
        // min-angle 245 / 354, 915 / 1212; max-external-altitude, the least gain, 390 / 479,
        // 1566 / 1655.)
        let msg = format!("{name}: {pivots_with} pivots with the prediction, {pivots_without} without");
        assert!(pivots_with < pivots_without, "{msg}");
        assert!(
            calls_with < calls_without,
            "{name}: {calls_with} support computations, {calls_without} without"
        );
        if name == "min-angle" {
            assert!(pivots_with * 4 <= pivots_without * 3, "{msg}");
        }
    }
}

/// The certificate check on circle families (which tests the level without dividing,
/// `Family::exceeds`) accepts the circle solver's certificates and rejects tampered ones: a
/// level above or below the optimum, a moved point; and `exceeds` agrees with the quotient's
/// comparison wherever the two are not within rounding of each other.
#[test]
fn circle_certificates_reject_tampering() {
    use qcsmooth_core::criteria::{star_circles_into, StarProgram};
    use qcsmooth_core::qcp::Family;
    let mut rng = Rng(17);
    let (mut prog, mut fams) = (StarProgram::default(), Vec::new());
    let (mut checked, mut compared) = (0, 0);
    for _ in 0..300 {
        let m = random_star(&mut rng);
        let spec = Spec::parse(&[("min-angle".into(), 1.0)], &m).unwrap();
        assert!(star_circles_into(&m, 0, &spec, &mut prog, &mut fams).unwrap());
        let mut ws = qcp::CircleWorkspace::new();
        let mut sol = qcp::Solution::empty([0.0, 0.0]);
        if !qcp::solve_circles(&fams, &prog.kernel, [0.0, 0.0], 64.0, &mut ws, &mut sol) {
            continue;
        }
        let tol = qcp::CERTIFICATE_TOL;
        qcp::verify(&fams, &prog.kernel, &sol, tol).unwrap();
        checked += 1;
        let scale = 1.0 + sol.t.abs();
        for dt in [-1e-6, 1e-6] {
            let mut bad = sol.clone();
            bad.t += dt * scale;
            assert!(qcp::verify(&fams, &prog.kernel, &bad, tol).is_err(), "t {dt:+e} accepted");
        }
        let mut bad = sol.clone();
        bad.x[0] += 1e-4;
        assert!(qcp::verify(&fams, &prog.kernel, &bad, tol).is_err(), "moved x accepted");
        // `exceeds` against the quotient, at random points and levels near each value.
        for _ in 0..20 {
            let x = [rng.unif(-1.5, 1.5), rng.unif(-1.5, 1.5)];
            for f in &fams {
                let q = f.value(&x);
                let level = if q.is_finite() { q + rng.unif(-1e-3, 1e-3) * (1.0 + q.abs()) } else { 1.0 };
                if (q - level).abs() > 1e-12 * (1.0 + level.abs()) {
                    compared += 1;
                    assert_eq!(f.exceeds(&x, level), !(q <= level), "q = {q}, level = {level}");
                }
            }
        }
    }
    assert!(checked > 250 && compared > 50_000, "{checked} certificates, {compared} comparisons");
}
