//! Quad and mixed triangle/quad criteria (paper, section 4): pieces against the independent
//! mesh-level badness and against finite differences, sampled convexity of the regions (and
//! the inradius conjecture), placements against dense sampling, certificates.

mod criteria_common;
use criteria_common::Rng;

use qcsmooth_core::criteria::quad::place::{place_quad_vertex, QuadSolver};
use qcsmooth_core::criteria::quad::program::{quad_badness, quad_star_program, star_badness};
use qcsmooth_core::criteria::quad::{
    for_each_triangle_piece, has_triangle_meaning, inradius, quad_piece_badness, quad_pieces,
};
use qcsmooth_core::criteria::{Criterion, PlaceOptions, PlacementStatus, Solver, Spec};
use qcsmooth_core::mesh::validity::{quad_validity, Validity};
use qcsmooth_core::mesh::BuildOptions;
use qcsmooth_core::qcp::{Family, FamilyKind};
use qcsmooth_core::{CellKind, Mesh};

fn quad_criteria() -> Vec<Criterion> {
    Criterion::ALL.into_iter().filter(|c| c.applies_to_quads()).collect()
}

/// A random strictly convex quad (x, a, c, b), counter-clockwise: four angles on a jittered
/// circle, radii jittered.
fn random_quad(rng: &mut Rng) -> [[f64; 2]; 4] {
    loop {
        let base = rng.unif(0.0, 6.3);
        let mut t = [0.0; 4];
        for (k, v) in t.iter_mut().enumerate() {
            *v = base + k as f64 * std::f64::consts::FRAC_PI_2 + rng.unif(-0.6, 0.6);
        }
        let q = t.map(|a| {
            let r = rng.unif(0.5, 1.5);
            [r * a.cos(), r * a.sin()]
        });
        if quad_validity(q) == Validity::Valid {
            return q;
        }
    }
}

#[test]
fn pieces_match_the_mesh_level_badness() {
    let mut rng = Rng(1);
    for _ in 0..2000 {
        let [x, a, c, b] = random_quad(&mut rng);
        let h = rng.unif(0.5, 2.0);
        for crit in quad_criteria() {
            let from_pieces = quad_piece_badness(crit, x, a, c, b, h);
            // The mesh-level closed form takes lengths in units of h, relative to a node.
            let q = [x, a, c, b].map(|p| [(p[0] - x[0]) / h, (p[1] - x[1]) / h]);
            let closed = quad_badness(crit, 1.0, &q);
            assert!(
                (from_pieces - closed).abs() <= 1e-9 * closed.abs().max(1.0),
                "{}: pieces {from_pieces} vs closed form {closed}",
                crit.name()
            );
        }
    }
}

/// A random counter-clockwise triangle (x, a, b) of reasonable shape.
fn random_triangle(rng: &mut Rng) -> [[f64; 2]; 3] {
    loop {
        let p = [0; 3].map(|_| [rng.unif(-1.0, 1.0), rng.unif(-1.0, 1.0)]);
        let cr = (p[1][0] - p[0][0]) * (p[2][1] - p[0][1]) - (p[1][1] - p[0][1]) * (p[2][0] - p[0][0]);
        if cr > 0.05 {
            return p;
        }
    }
}

/// The triangle meanings of `min-width`, `max-diameter` and `min-scaled-jacobian` (mixed
/// meshes): the maximum of the pieces is the classical measure, computed here from the
/// corners' angles and the sides, normalised on the equilateral triangle of side h; and the
/// pieces' gradients match finite differences.
#[test]
fn triangle_meanings_of_quad_criteria_are_the_classical_measures() {
    let mut rng = Rng(30);
    let s60 = 3f64.sqrt() / 2.0;
    for _ in 0..2000 {
        let [x, a, b] = random_triangle(&mut rng);
        let h = rng.unif(0.5, 2.0);
        let p = [x, a, b];
        let side = |i: usize, j: usize| (p[j][0] - p[i][0]).hypot(p[j][1] - p[i][1]);
        let (lxa, lab, lbx) = (side(0, 1), side(1, 2), side(2, 0));
        let area2 = (a[0] - x[0]) * (b[1] - x[1]) - (a[1] - x[1]) * (b[0] - x[0]);
        let longest = lxa.max(lab).max(lbx);
        let sine = |i: usize| {
            let (u, v) = (p[(i + 1) % 3], p[(i + 2) % 3]);
            let (du, dv) = ([u[0] - p[i][0], u[1] - p[i][1]], [v[0] - p[i][0], v[1] - p[i][1]]);
            (du[0] * dv[1] - du[1] * dv[0]).atan2(du[0] * dv[0] + du[1] * dv[1]).sin()
        };
        let want = [
            (Criterion::MinWidth, s60 * h / (area2 / longest)),
            (Criterion::MaxDiameter, longest / h),
            (Criterion::MinScaledJacobian, s60 / sine(0).min(sine(1)).min(sine(2))),
        ];
        for (c, w) in want {
            let mut got = f64::NEG_INFINITY;
            for_each_triangle_piece(c, a, b, h, 1.0, 0, &mut |pc| {
                got = got.max(pc.value(&x));
                if !pc.is_constant() {
                    let g = pc.grad(&x);
                    for k in 0..2 {
                        let (mut xp, mut xm) = (x, x);
                        xp[k] += 1e-6;
                        xm[k] -= 1e-6;
                        let fd = (pc.value(&xp) - pc.value(&xm)) / 2e-6;
                        assert!(
                            (fd - g[k]).abs() <= 1e-5 * (1.0 + fd.abs()),
                            "{}: grad {} vs fd {fd}",
                            c.name(),
                            g[k]
                        );
                    }
                }
            });
            assert!((got - w).abs() <= 1e-9 * w, "{}: pieces {got} vs measure {w}", c.name());
        }
    }
}

/// On mixed stars, the program's objective (pieces and floor, local frame) equals the
/// mesh-level star badness (closed forms of each kind) at random points of the kernel, for
/// every criterion with both meanings.
#[test]
fn mixed_programs_match_the_mesh_level_badness() {
    let mut rng = Rng(31);
    let mut n = 0;
    for _ in 0..40 {
        let k = 3 + rng.below(6);
        let m = quad_star(&mut rng, k, true);
        for crit in quad_criteria().into_iter().filter(|&c| has_triangle_meaning(c)) {
            let spec = Spec::parse(&[(crit.name().to_string(), 1.0)], &m).unwrap();
            let prog = quad_star_program(&m, 0, &spec).unwrap();
            for _ in 0..20 {
                let y = [rng.unif(-0.5, 0.5), rng.unif(-0.5, 0.5)];
                if prog.kernel_slack(&y) <= 0.0 {
                    continue;
                }
                let (o, s) = (prog.objective(&y), star_badness(&m, 0, Some(prog.to_global(&y)), &spec));
                assert!((o - s).abs() <= 1e-9 * (1.0 + s.abs()), "{}: program {o} vs mesh {s}", crit.name());
                n += 1;
            }
        }
    }
    assert!(n > 2000, "{n}");
}

#[test]
fn one_on_the_square_of_side_h() {
    let h = 0.7;
    let sq = [[0.0, 0.0], [h, 0.0], [h, h], [0.0, h]];
    for crit in quad_criteria() {
        let [x, a, c, b] = sq;
        let t = quad_piece_badness(crit, x, a, c, b, h);
        assert!((t - 1.0).abs() < 1e-12, "{}: {t}", crit.name());
        let rep = qcsmooth_core::criteria::quad::report(crit, t);
        let back = qcsmooth_core::criteria::quad::badness_of(crit, rep);
        assert!((back - t).abs() < 1e-12, "{}: report round trip {t} -> {rep} -> {back}", crit.name());
    }
    // The angles report degrees: 90 on the square.
    assert!((qcsmooth_core::criteria::quad::report(Criterion::MinAngle, 1.0) - 90.0).abs() < 1e-12);
}

#[test]
fn gradients_match_finite_differences() {
    let mut rng = Rng(2);
    let mut checked = 0;
    for _ in 0..300 {
        let [x, a, c, b] = random_quad(&mut rng);
        for crit in quad_criteria() {
            for p in quad_pieces(crit, a, c, b, 1.1, 1.3) {
                if p.is_constant() {
                    continue;
                }
                let g = p.grad(&x);
                let eps = 1e-6;
                for k in 0..2 {
                    let (mut xp, mut xm) = (x, x);
                    xp[k] += eps;
                    xm[k] -= eps;
                    let (fp, fm) = (p.value(&xp), p.value(&xm));
                    if !(fp.is_finite() && fm.is_finite()) {
                        continue;
                    }
                    let fd = (fp - fm) / (2.0 * eps);
                    let scale = 1.0 + fd.abs() + g[k].abs();
                    // (Kinks: the inradius changes its touching triple, the containing circle
                    // its regime; a central difference across one is not a derivative.)
                    if (fd - g[k]).abs() > 1e-5 * scale {
                        let kink = matches!(crit, Criterion::MinInradius | Criterion::MaxContainingRadius);
                        assert!(kink, "{} {:?}: grad {} vs fd {fd}", crit.name(), p.role, g[k]);
                        continue;
                    }
                    checked += 1;
                }
            }
        }
    }
    assert!(checked > 5000, "{checked}");
}

/// The largest relative excess of a piece at a chord's midpoint over its ends, for chords of
/// the convex domain of the quad (x free; a, c, b fixed).
fn worst_midpoint_excess(
    p: &impl Family<2>,
    a: [f64; 2],
    c: [f64; 2],
    b: [f64; 2],
    rng: &mut Rng,
    chords: usize,
) -> f64 {
    let inside = |x: [f64; 2]| quad_validity([x, a, c, b]) == Validity::Valid;
    let mut worst: f64 = 0.0;
    let mut n = 0;
    let mut tries = 0;
    while n < chords && tries < chords * 200 {
        tries += 1;
        let x1 = [rng.unif(-3.0, 3.0), rng.unif(-3.0, 3.0)];
        let x2 = [rng.unif(-3.0, 3.0), rng.unif(-3.0, 3.0)];
        if !(inside(x1) && inside(x2)) {
            continue;
        }
        n += 1;
        let m = [(x1[0] + x2[0]) / 2.0, (x1[1] + x2[1]) / 2.0];
        let (q1, q2, qm) = (p.value(&x1), p.value(&x2), p.value(&m));
        let hi = q1.max(q2);
        worst = worst.max((qm - hi) / (1.0 + hi.abs()));
    }
    worst
}

#[test]
fn regions_are_convex_where_claimed_and_not_where_not() {
    let mut rng = Rng(3);
    let mut nonconvex_seen = std::collections::HashSet::new();
    for _ in 0..300 {
        let [_, a, c, b] = random_quad(&mut rng);
        for crit in quad_criteria() {
            for p in quad_pieces(crit, a, c, b, 1.0, 1.0) {
                if p.is_constant() {
                    continue;
                }
                let e = worst_midpoint_excess(&p, a, c, b, &mut rng, 30);
                if p.kind() == FamilyKind::NotQuasiConvex {
                    if e > 1e-6 {
                        nonconvex_seen.insert(crit.name());
                    }
                } else {
                    assert!(e <= 1e-10, "{} {:?}: midpoint above both ends by {e}", crit.name(), p.role);
                }
            }
        }
    }
    // The test can fail: it finds the non-convex regions of the criteria marked so.
    for name in ["max-angle", "min-scaled-jacobian", "max-cross-ratio", "max-opposite-angle-sum"] {
        assert!(nonconvex_seen.contains(name), "{name} not seen non-convex: {nonconvex_seen:?}");
    }
}

/// The paper's conjecture (section 4): the quad inradius has convex regions. 4000 random
/// quads, 40 chords each.
#[test]
fn inradius_conjecture_sampled() {
    let mut rng = Rng(4);
    let mut worst: f64 = 0.0;
    for _ in 0..4000 {
        let [_, a, c, b] = random_quad(&mut rng);
        let p = quad_pieces(Criterion::MinInradius, a, c, b, 1.0, 1.0)[0];
        worst = worst.max(worst_midpoint_excess(&p, a, c, b, &mut rng, 40));
    }
    assert!(worst <= 1e-12, "counterexample to the inradius conjecture: midpoint excess {worst}");
}

#[test]
fn inradius_matches_dense_sampling() {
    let mut rng = Rng(5);
    for _ in 0..200 {
        let q = random_quad(&mut rng);
        let (r, y, _) = inradius(&q).unwrap();
        let dist = |p: [f64; 2]| {
            (0..4)
                .map(|i| {
                    let (s, e) = (q[i], q[(i + 1) % 4]);
                    let d = [e[0] - s[0], e[1] - s[1]];
                    (d[0] * (p[1] - s[1]) - d[1] * (p[0] - s[0])) / d[0].hypot(d[1])
                })
                .fold(f64::INFINITY, f64::min)
        };
        // The centre is inside and at distance r from the nearest line...
        assert!((dist(y) - r).abs() < 1e-12 * (1.0 + r), "{} vs {r}", dist(y));
        // ... and no sampled centre does better (grid, then a local refinement).
        let mut best = (f64::NEG_INFINITY, [0.0, 0.0]);
        for i in 0..=80 {
            for j in 0..=80 {
                let p = [-1.6 + 3.2 * i as f64 / 80.0, -1.6 + 3.2 * j as f64 / 80.0];
                let d = dist(p);
                if d > best.0 {
                    best = (d, p);
                }
            }
        }
        let mut step = 0.04;
        while step > 1e-10 {
            let mut improved = false;
            for (dx, dy) in [
                (1.0, 0.0),
                (-1.0, 0.0),
                (0.0, 1.0),
                (0.0, -1.0),
                (0.7, 0.7),
                (-0.7, -0.7),
                (0.7, -0.7),
                (-0.7, 0.7),
            ] {
                let p = [best.1[0] + step * dx, best.1[1] + step * dy];
                let d = dist(p);
                if d > best.0 {
                    best = (d, p);
                    improved = true;
                }
            }
            if !improved {
                step /= 2.0;
            }
        }
        // (With the centre's check above, r is attained and never beaten. A pattern search
        // stalls on the ridges of the min of four distances, so it bounds r from below only
        // loosely.)
        assert!(best.0 <= r + 1e-9, "sampled {} > inradius {r}", best.0);
        assert!(best.0 >= r - 0.03, "sampled {} far below inradius {r} (grid step 0.04)", best.0);
    }
}

/// A star of k cells around a free vertex near the origin: neighbours n_i on a jittered
/// circle, and between n_i and n_{i+1} either a quad (0, n_i, c_i, n_{i+1}) with c_i farther
/// out, or (when `mixed` picks it) a triangle (0, n_i, n_{i+1}).
fn quad_star(rng: &mut Rng, k: usize, mixed: bool) -> Mesh {
    loop {
        let mut coords = vec![rng.unif(-0.25, 0.25), rng.unif(-0.25, 0.25)];
        let step = std::f64::consts::TAU / k as f64;
        let base = rng.unif(0.0, 6.3);
        for i in 0..k {
            let t = base + step * i as f64 + rng.unif(-0.2, 0.2) * step;
            let r = rng.unif(0.7, 1.3);
            coords.extend_from_slice(&[r * t.cos(), r * t.sin()]);
        }
        let mut quads = Vec::new();
        let mut tris = Vec::new();
        for i in 0..k {
            let j = (i + 1) % k;
            if mixed && rng.below(3) == 0 {
                tris.extend_from_slice(&[0i64, 1 + i as i64, 1 + j as i64]);
                continue;
            }
            let (pi, pj) = ([coords[2 + 2 * i], coords[3 + 2 * i]], [coords[2 + 2 * j], coords[3 + 2 * j]]);
            let m = [(pi[0] + pj[0]) / 2.0, (pi[1] + pj[1]) / 2.0];
            let l = m[0].hypot(m[1]);
            let out = rng.unif(1.3, 2.2) / l.max(1e-9);
            let id = (coords.len() / 2) as i64;
            coords.extend_from_slice(&[m[0] * out + rng.unif(-0.2, 0.2), m[1] * out + rng.unif(-0.2, 0.2)]);
            quads.extend_from_slice(&[0i64, 1 + i as i64, id, 1 + j as i64]);
        }
        if mixed && (tris.is_empty() || quads.is_empty()) {
            continue;
        }
        let mut blocks: Vec<(CellKind, &[i64])> = Vec::new();
        if !tris.is_empty() {
            blocks.push((CellKind::Triangle, &tris));
        }
        if !quads.is_empty() {
            blocks.push((CellKind::Quad, &quads));
        }
        let Ok((m, d)) = Mesh::build(2, coords, &blocks, &BuildOptions::default()) else { continue };
        if d.inverted.is_empty() && d.degenerate.is_empty() && !m.is_fixed(0) && m.n_free() == 1 {
            return m;
        }
    }
}

/// min over the program's (shrunk) kernel of the mesh-level star badness, by a grid over the
/// star's bounding box and a pattern-search refinement from the best few samples.
fn sampled_optimum(m: &Mesh, spec: &Spec) -> f64 {
    let prog = quad_star_program(m, 0, spec).unwrap();
    let eval = |y: [f64; 2]| {
        if prog.kernel_slack(&y) < 0.0 {
            return f64::INFINITY;
        }
        star_badness(m, 0, Some(prog.to_global(&y)), spec)
    };
    let mut samples = Vec::new();
    let n = 120;
    for i in 0..=n {
        for j in 0..=n {
            let y = [-2.0 + 4.0 * i as f64 / n as f64, -2.0 + 4.0 * j as f64 / n as f64];
            let t = eval(y);
            if t.is_finite() {
                samples.push((t, y));
            }
        }
    }
    samples.sort_by(|p, q| p.0.total_cmp(&q.0));
    let mut best = f64::INFINITY;
    for &(t0, y0) in samples.iter().take(8) {
        let (mut t, mut y) = (t0, y0);
        let mut step = 4.0 / n as f64;
        while step > 1e-9 {
            let mut improved = false;
            for (dx, dy) in [
                (1.0, 0.0),
                (-1.0, 0.0),
                (0.0, 1.0),
                (0.0, -1.0),
                (0.7, 0.7),
                (-0.7, -0.7),
                (0.7, -0.7),
                (-0.7, 0.7),
            ] {
                let z = [y[0] + step * dx, y[1] + step * dy];
                let tz = eval(z);
                if tz < t {
                    (t, y) = (tz, z);
                    improved = true;
                }
            }
            if !improved {
                step /= 2.0;
            }
        }
        best = best.min(t);
    }
    best
}

/// The best mesh-level star badness found near the start (the local frame's origin): a grid
/// over the disk of radius `r` local units about it and a compass search from the start and
/// from the best few samples, never leaving the (shrunk) kernel. What a local method that
/// descends from the start should match or beat; independent of the code's solvers.
fn sampled_near_start(m: &Mesh, spec: &Spec, r: f64) -> f64 {
    let prog = quad_star_program(m, 0, spec).unwrap();
    let eval = |y: [f64; 2]| {
        if prog.kernel_slack(&y) < 0.0 {
            return f64::INFINITY;
        }
        star_badness(m, 0, Some(prog.to_global(&y)), spec)
    };
    let n = 40;
    let mut samples = vec![(eval([0.0, 0.0]), [0.0, 0.0])];
    for i in 0..=n {
        for j in 0..=n {
            let y = [r * (2.0 * i as f64 / n as f64 - 1.0), r * (2.0 * j as f64 / n as f64 - 1.0)];
            if y[0].hypot(y[1]) <= r {
                let t = eval(y);
                if t.is_finite() {
                    samples.push((t, y));
                }
            }
        }
    }
    let start = samples[0];
    samples.sort_by(|p, q| p.0.total_cmp(&q.0));
    let mut best = f64::INFINITY;
    for &(t0, y0) in std::iter::once(&start).chain(samples.iter().take(4)) {
        let (mut t, mut y) = (t0, y0);
        let mut step = 2.0 * r / n as f64;
        while step > 1e-10 {
            let mut improved = false;
            for (dx, dy) in [
                (1.0, 0.0),
                (-1.0, 0.0),
                (0.0, 1.0),
                (0.0, -1.0),
                (0.7, 0.7),
                (-0.7, -0.7),
                (0.7, -0.7),
                (-0.7, 0.7),
            ] {
                let z = [y[0] + step * dx, y[1] + step * dy];
                let tz = eval(z);
                if tz < t {
                    (t, y) = (tz, z);
                    improved = true;
                }
            }
            if !improved {
                step /= 2.0;
            }
        }
        best = best.min(t);
    }
    best
}

/// Relative tolerance of a local placement against [`sampled_near_start`]. The descent stops
/// at an eps-stationary point of the max of its pieces ([`qcsmooth_core::qcp::DESCENT_AGREEMENT`]
/// above the optimum of its basin, 1e-7), and the sampling's compass search stops at a step of
/// 1e-10 (at a kink of the max it may stall above the bottom, which only loosens the oracle);
/// 1e-6 is ten times the descent's documented agreement and still fails a placement that
/// stops short of the bottom of its basin by more than that.
const LOCAL_TOL: f64 = 1e-6;

/// Radius (local units: mean incident edge lengths) of the disk sampled about the start for a
/// local placement. A local method promises the bottom of the start's basin, not the best
/// point of a wider disk: at radius 0.15 the sampling found a deeper basin than the one the
/// descent slid into on some `max-cross-ratio` stars (whose Apollonius regions make several
/// basins), which `local_criteria_against_sampling_near_the_start` counts and prints.
const NEAR: f64 = 0.05;

fn check_stars(mixed: bool, seed: u64, per_criterion: usize) {
    let mut rng = Rng(seed);
    let mut crits = quad_criteria();
    if mixed {
        crits.retain(|&c| has_triangle_meaning(c));
    }
    let mut terms: Vec<Vec<(String, f64)>> =
        crits.iter().map(|c| vec![(c.name().to_string(), 1.0)]).collect();
    terms.push(vec![("min-angle".into(), 1.0), ("max-edge".into(), 0.5)]);
    terms.push(vec![("min-area".into(), 1.0), ("min-angle".into(), 0.7)]);
    let mut inradius_uncertified = 0;
    let mut local_worst_gap = f64::NEG_INFINITY;
    for items in &terms {
        for _ in 0..per_criterion {
            // 3 to 8 cells around the vertex (valences 3 to 6 and beyond).
            let k = 3 + rng.below(6);
            let m = quad_star(&mut rng, k, mixed);
            let spec = Spec::parse(items, &m).unwrap();
            let p = place_quad_vertex(&m, 0, &spec, &PlaceOptions::default()).unwrap();
            let name = spec.name();
            // Never worse than where it was, and valid.
            assert!(p.t <= p.t_before, "{name}: {} -> {}", p.t_before, p.t);
            let after = star_badness(&m, 0, Some(p.x), &spec);
            assert!(after.is_finite() && after == p.t, "{name}: star at x {after} vs {}", p.t);
            if !spec.quasi_convex() && !spec.lifted() {
                assert!(p.local && p.solver == QuadSolver::Local, "{name}");
                // A local method: no worse than what sampling finds near the start.
                let s = sampled_near_start(&m, &spec, NEAR);
                let gap = (p.t - s) / (1.0 + s.abs());
                local_worst_gap = local_worst_gap.max(gap);
                assert!(gap <= LOCAL_TOL, "{name} (k = {k}): local {} above sampled near start {s}", p.t);
                continue;
            }
            assert!(!p.local, "{name}");
            if spec.lifted() {
                assert_eq!(p.solver, QuadSolver::Lifted, "{name}");
            }
            let s = sampled_optimum(&m, &spec);
            if items[0].0 == "min-inradius" && !p.verified {
                // The inradius optimum often sits on a kink (a tangential quad: the touching
                // triple changes there), where the general driver's smooth basis computations
                // may fail to certify: the fallback's point must still be close to the best
                // sample.
                inradius_uncertified += 1;
                assert!(p.t <= s + 1e-3 * (1.0 + s.abs()), "{name}: approximate {} vs sampled {s}", p.t);
                continue;
            }
            assert!(p.verified, "{name}: certificate not verified ({:?}, {:?})", p.status, p.solver);
            // The certified optimum is no worse than any sampled point of the kernel.
            assert!(
                p.t_opt <= s + 1e-7 * (1.0 + s.abs()),
                "{name} (k = {k}): optimum {} above sampled {s}",
                p.t_opt
            );
            // ... and the placement reaches it (or the vertex was already there).
            assert!(
                p.t <= s + 1e-6 * (1.0 + s.abs()),
                "{name}: placed at {} vs sampled {s} ({:?})",
                p.t,
                p.status
            );
        }
    }
    assert!(inradius_uncertified < per_criterion, "min-inradius never certified");
    if local_worst_gap.is_finite() {
        eprintln!("local placements: largest excess over sampling near the start {local_worst_gap:e}");
    }
}

#[test]
fn quad_stars_against_sampling() {
    check_stars(false, 6, 4);
}

#[test]
fn mixed_stars_against_sampling() {
    check_stars(true, 7, 4);
}

/// The local criteria on more stars: never worse than the start, no worse than sampling near
/// the start (see [`LOCAL_TOL`]), and they do move (the test could fail by staying put).
#[test]
fn local_criteria_against_sampling_near_the_start() {
    let mut rng = Rng(28);
    for crit in quad_criteria().into_iter().filter(|c| !c.quasi_convex() && !c.liftable()) {
        let (mut n, mut improved, mut beat, mut deeper) = (0, 0, 0, 0);
        let mut worst_gap = f64::NEG_INFINITY;
        for _ in 0..25 {
            let k = 3 + rng.below(6);
            let m = quad_star(&mut rng, k, false);
            let spec = Spec::parse(&[(crit.name().to_string(), 1.0)], &m).unwrap();
            let p = place_quad_vertex(&m, 0, &spec, &PlaceOptions::default()).unwrap();
            assert!(p.local && !p.verified, "{}", crit.name());
            assert!(p.t <= p.t_before, "{}: {} -> {}", crit.name(), p.t_before, p.t);
            let s = sampled_near_start(&m, &spec, NEAR);
            let gap = (p.t - s) / (1.0 + s.abs());
            let wide = sampled_near_start(&m, &spec, 3.0 * NEAR);
            deeper += (p.t > wide + LOCAL_TOL * (1.0 + wide.abs())) as usize;
            assert!(
                gap <= LOCAL_TOL,
                "{} (k = {k}): local {} above sampled near start {s}",
                crit.name(),
                p.t
            );
            worst_gap = worst_gap.max(gap);
            n += 1;
            improved += (p.t < p.t_before - 1e-6 * (1.0 + p.t_before)) as usize;
            beat += (gap < -1e-9) as usize;
        }
        eprintln!(
            "{}: {n} stars, {improved} improved, {beat} beat the sampling near the start, largest excess \
             {worst_gap:e}; a deeper basin within {:.2} on {deeper}",
            crit.name(),
            3.0 * NEAR
        );
        assert!(improved * 2 >= n, "{}: only {improved} of {n} placements improved", crit.name());
    }
}

/// Quad `max-angle` is solved by the lifting: its certificate verifies, and it is never worse
/// than the local descent (the cross-check) nor than dense sampling of the kernel.
#[test]
fn quad_max_angle_lifted_against_local_and_sampling() {
    let mut rng = Rng(29);
    let (mut n, mut verified, mut local_worse) = (0, 0, 0);
    for mixed in [false, true] {
        for items in [
            vec![("max-angle", 1.0)],
            vec![("max-angle", 1.0), ("min-angle", 0.5)],
            vec![("max-angle", 1.0), ("max-edge", 0.5)],
        ] {
            for _ in 0..12 {
                let k = 3 + rng.below(6);
                let m = quad_star(&mut rng, k, mixed);
                let v: Vec<(String, f64)> = items.iter().map(|(c, w)| (c.to_string(), *w)).collect();
                let spec = Spec::parse(&v, &m).unwrap();
                assert!(spec.lifted());
                let p = place_quad_vertex(&m, 0, &spec, &PlaceOptions::default()).unwrap();
                assert!(!p.local && p.solver == QuadSolver::Lifted, "{}", spec.name());
                assert!(p.t <= p.t_before);
                n += 1;
                verified += p.verified as usize;
                let opts = PlaceOptions { solver: Solver::Descent, ..PlaceOptions::default() };
                let l = place_quad_vertex(&m, 0, &spec, &opts).unwrap();
                assert!(l.local && l.solver == QuadSolver::Local);
                let tol = 1e-9 * (1.0 + p.t_opt.abs());
                assert!(
                    p.t_opt <= l.t_opt + tol,
                    "{}: lifted {} above local {}",
                    spec.name(),
                    p.t_opt,
                    l.t_opt
                );
                local_worse += (l.t_opt > p.t_opt + 1e-7 * (1.0 + p.t_opt)) as usize;
                let s = sampled_optimum(&m, &spec);
                assert!(p.t_opt <= s + tol, "{}: lifted {} above sampled {s}", spec.name(), p.t_opt);
            }
        }
    }
    eprintln!("quad max-angle: {n} placements, {verified} verified, local descent worse on {local_worse}");
    assert!(verified * 100 >= 99 * n, "{verified} of {n} certificates verified");
}

#[test]
fn an_optimal_vertex_stays() {
    let mut rng = Rng(8);
    for crit in quad_criteria() {
        for _ in 0..5 {
            let k = 3 + rng.below(4);
            let mut m = quad_star(&mut rng, k, false);
            let spec = Spec::parse(&[(crit.name().to_string(), 1.0)], &m).unwrap();
            let p = place_quad_vertex(&m, 0, &spec, &PlaceOptions::default()).unwrap();
            if !p.status.moved() {
                continue;
            }
            m.set_point(0, p.x);
            let q = place_quad_vertex(&m, 0, &spec, &PlaceOptions::default()).unwrap();
            // (min-inradius: see `check_stars`; an uncertified solve may still improve.)
            if spec.global() && crit != Criterion::MinInradius {
                assert!(
                    matches!(q.status, PlacementStatus::Optimal),
                    "{}: placed again: {:?} ({} -> {})",
                    crit.name(),
                    q.status,
                    q.t_before,
                    q.t
                );
            }
            assert!(q.t <= q.t_before);
        }
    }
}

#[test]
fn criteria_without_a_quad_meaning_are_refused() {
    let mut rng = Rng(9);
    let m = quad_star(&mut rng, 4, false);
    let e = Spec::parse(&[("max-aspect-ratio".into(), 1.0)], &m).unwrap_err().to_string();
    assert!(e.contains("max-aspect-ratio") && e.contains("quad") && !e.contains('\n'), "{e}");
    let m = quad_star(&mut rng, 5, true);
    for name in ["max-cross-ratio", "max-opposite-angle-sum"] {
        let e = Spec::parse(&[(name.into(), 1.0)], &m).unwrap_err().to_string();
        assert!(e.contains(name) && e.contains("triangle") && !e.contains('\n'), "{e}");
    }
    // The quad criteria with a triangle meaning apply to mixed meshes, not to triangle ones.
    for name in ["min-width", "max-diameter", "min-scaled-jacobian"] {
        assert!(Spec::parse(&[(name.into(), 1.0)], &m).is_ok(), "{name}");
        assert!(Spec::parse(&[(name.into(), 1.0)], &quad_star(&mut rng, 4, false)).is_ok());
    }
    let (c, t) = qcsmooth_core::mesh::generate::square_triangles(3, 3);
    let tri = Mesh::build(2, c, &[(CellKind::Triangle, &t)], &BuildOptions::default()).unwrap().0;
    assert!(Spec::parse(&[("min-width".into(), 1.0)], &tri).is_err());
}

/// A star whose worst corner is one the vertex cannot change (the corner opposite it in a
/// quad): the vertex still moves to improve its other corners, and the star's worst stays
/// exactly what it was.
#[test]
fn a_vertex_improves_its_corners_when_the_worst_is_opposite_it() {
    // 2 x 2 quads around vertex 4 (free); corner 8 pulled out along the diagonal, which makes
    // the angle at 8 about 53 degrees, and vertex 4 off centre, which makes its own corners
    // worse than 90 but better than that.
    let mut coords = Vec::new();
    for j in 0..3 {
        for i in 0..3 {
            coords.extend_from_slice(&[i as f64, j as f64]);
        }
    }
    coords[16] = 2.9;
    coords[17] = 2.9;
    coords[8] = 1.15;
    coords[9] = 0.9;
    let quads: Vec<i64> = vec![0, 1, 4, 3, 1, 2, 5, 4, 3, 4, 7, 6, 4, 5, 8, 7];
    let (m, d) = Mesh::build(2, coords, &[(CellKind::Quad, &quads)], &BuildOptions::default()).unwrap();
    assert!(d.inverted.is_empty() && m.n_free() == 1 && !m.is_fixed(4));
    let spec = Spec::parse(&[("min-angle".into(), 1.0)], &m).unwrap();
    let prog = quad_star_program(&m, 4, &spec).unwrap();
    assert!(prog.floor > prog.movable(&[0.0, 0.0]), "the opposite corner must be the star's worst");
    let p = place_quad_vertex(&m, 4, &spec, &PlaceOptions::default()).unwrap();
    assert_eq!(p.status, PlacementStatus::Moved, "{p:?}");
    assert_eq!(p.t, p.t_before, "the star's worst is the fixed corner's, unchanged bit for bit");
    // Its movable corners improved: every corner but the one at 8 is now better.
    let mut moved = m.clone();
    moved.set_point(4, p.x);
    let prog_after = quad_star_program(&moved, 4, &spec).unwrap();
    assert!(
        prog_after.movable(&[0.0, 0.0]) < prog.movable(&[0.0, 0.0]) - 1e-3,
        "{} -> {}",
        prog.movable(&[0.0, 0.0]),
        prog_after.movable(&[0.0, 0.0])
    );
}
