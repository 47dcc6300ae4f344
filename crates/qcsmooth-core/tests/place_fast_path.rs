//! The sweep driver's placement path: the mesh-level badness against closed forms and the
//! criteria's pieces, `place_vertex_in` against `place_vertex` bit for bit, and the
//! optimal-placement driver against a plain Gauss-Seidel loop over `place_vertex`.

mod criteria_common;
use criteria_common::{jittered_grid, Rng};

use qcsmooth_core::criteria::planar::program::RingCell;
use qcsmooth_core::criteria::planar::triangle_badness;
use qcsmooth_core::criteria::{
    cell_badness, place_vertex, place_vertex_in, star_badness, star_program, star_program_into, Criterion,
    PlaceOptions, PlaceWorkspace, Solver, Spec, StarProgram,
};
use qcsmooth_core::mesh::BuildOptions;
use qcsmooth_core::options::{Method, SmoothOptions};
use qcsmooth_core::smooth::colour::colour_vertices;
use qcsmooth_core::smooth::optimal::optimal;
use qcsmooth_core::smooth::schedule::star_worsts;
use qcsmooth_core::smooth::SweepStats;
use qcsmooth_core::{CellKind, Mesh};

fn spec(items: &[(&str, f64)], m: &Mesh) -> Spec {
    let v: Vec<(String, f64)> = items.iter().map(|(n, w)| (n.to_string(), *w)).collect();
    Spec::parse(&v, m).unwrap()
}

/// Every single criterion, and a three-term mixture.
fn all_items() -> Vec<Vec<(&'static str, f64)>> {
    let mut out: Vec<Vec<(&'static str, f64)>> =
        // `min-total-edge-length` is a sum, placed and swept by its own loop
        // (`criteria::weber`, tested in `criteria_weber.rs`), not by the max-type driver.
        Criterion::for_dim(2).filter(|&c| c != Criterion::MinTotalEdgeLength).map(|c| vec![(c.name(), 1.0)]).collect();
    out.push(vec![("min-angle", 1.0), ("max-edge", 0.7), ("max-aspect-ratio", 0.3)]);
    out
}

/// A random counter-clockwise triangle, not too thin.
fn random_triangle(rng: &mut Rng) -> [[f64; 2]; 3] {
    loop {
        let s = 10f64.powf(rng.unif(-3.0, 3.0));
        let o = [rng.unif(-5.0, 5.0) * s, rng.unif(-5.0, 5.0) * s];
        let p = [
            [o[0] + rng.unif(-1.0, 1.0) * s, o[1] + rng.unif(-1.0, 1.0) * s],
            [o[0] + rng.unif(-1.0, 1.0) * s, o[1] + rng.unif(-1.0, 1.0) * s],
            [o[0] + rng.unif(-1.0, 1.0) * s, o[1] + rng.unif(-1.0, 1.0) * s],
        ];
        let cross = (p[1][0] - p[0][0]) * (p[2][1] - p[0][1]) - (p[1][1] - p[0][1]) * (p[2][0] - p[0][0]);
        let l2 = |i: usize, j: usize| (p[i][0] - p[j][0]).powi(2) + (p[i][1] - p[j][1]).powi(2);
        let lmax2 = l2(0, 1).max(l2(1, 2)).max(l2(0, 2));
        if cross.abs() > 0.05 * lmax2 {
            return if cross > 0.0 { p } else { [p[0], p[2], p[1]] };
        }
    }
}

fn one_triangle(p: [[f64; 2]; 3]) -> Mesh {
    let coords = vec![p[0][0], p[0][1], p[1][0], p[1][1], p[2][0], p[2][1]];
    Mesh::build(2, coords, &[(CellKind::Triangle, &[0, 1, 2])], &BuildOptions::default()).unwrap().0
}

/// The criterion's quantity of triangle p in mesh units, from elementary geometry (angles by
/// atan2, the smallest enclosing circle by cases), with node 0 the moving vertex where the
/// criterion distinguishes it.
fn closed_form(c: Criterion, p: [[f64; 2]; 3]) -> f64 {
    let sub = |a: [f64; 2], b: [f64; 2]| [a[0] - b[0], a[1] - b[1]];
    let len = |a: [f64; 2]| a[0].hypot(a[1]);
    let angle = |i: usize| {
        let (u, w) = (sub(p[(i + 1) % 3], p[i]), sub(p[(i + 2) % 3], p[i]));
        (u[0] * w[1] - u[1] * w[0]).atan2(u[0] * w[0] + u[1] * w[1]).to_degrees()
    };
    // Side i is opposite node i.
    let side = |i: usize| len(sub(p[(i + 1) % 3], p[(i + 2) % 3]));
    let area = 0.5 * {
        let (u, w) = (sub(p[1], p[0]), sub(p[2], p[0]));
        u[0] * w[1] - u[1] * w[0]
    };
    let (l0, l1, l2) = (side(0), side(1), side(2));
    let lmax = l0.max(l1).max(l2);
    let perim = l0 + l1 + l2;
    match c {
        Criterion::MinAngle => angle(0).min(angle(1)).min(angle(2)),
        Criterion::MaxAngle => angle(0).max(angle(1)).max(angle(2)),
        Criterion::MaxExternalAngle => angle(1).max(angle(2)),
        Criterion::MinArea | Criterion::MaxArea => area,
        Criterion::MinAltitude => 2.0 * area / lmax,
        Criterion::MaxExternalAltitude => 2.0 * area / l0,
        Criterion::MaxEdge => lmax,
        Criterion::MaxAspectRatio => lmax / (2.0 * area / lmax),
        Criterion::MaxPerimeter => perim,
        Criterion::MaxContainingRadius => {
            if angle(0).max(angle(1)).max(angle(2)) >= 90.0 {
                lmax / 2.0
            } else {
                l0 * l1 * l2 / (4.0 * area)
            }
        }
        Criterion::MinInradius => 2.0 * area / perim,
        Criterion::MaxCircumradius => l0 * l1 * l2 / (4.0 * area),
        Criterion::MinAreaLengthRatio => 4.0 * 3f64.sqrt() * area / (l0 * l0 + l1 * l1 + l2 * l2),
        // Simplex criteria: not planar (the cases take `Criterion::for_dim(2)`).
        _ => unreachable!("{} is not a planar criterion", c.name()),
    }
}

#[test]
fn cell_badness_matches_closed_forms_and_the_pieces() {
    let mut rng = Rng(71);
    for _ in 0..2000 {
        let p = random_triangle(&mut rng);
        let m = one_triangle(p);
        for items in all_items() {
            let s = spec(&items, &m);
            let t = cell_badness(&m, 0, &s);
            assert!(t.is_finite(), "{}: {t}", s.name());
            // The pieces the star programs are made of, evaluated in mesh units.
            let hc = s.cell_scale(0);
            let want = s
                .terms()
                .iter()
                .map(|&(c, w)| w * triangle_badness(c, p[0], p[1], p[2], hc))
                .fold(f64::NEG_INFINITY, f64::max);
            assert!(
                (t - want).abs() <= 1e-12 * want.abs().max(1.0),
                "{}: {t} vs pieces {want} on {p:?}",
                s.name()
            );
            if let Some((c, _)) = s.single() {
                let got = if c.unit() == "rel" { s.absolute(t, 0) } else { s.report(t) };
                let want = closed_form(c, p);
                assert!(
                    (got - want).abs() <= 1e-10 * want.abs().max(1e-300),
                    "{}: {got} vs closed form {want} on {p:?}",
                    s.name()
                );
            }
        }
    }
}

#[test]
fn cell_badness_is_infinite_when_not_valid() {
    let m = one_triangle([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]);
    let mut flat = m.clone();
    flat.set_point(2, [0.5, 0.0]);
    let mut inverted = m.clone();
    inverted.set_point(2, [0.5, -0.1]);
    for items in all_items() {
        let s = spec(&items, &m);
        assert!(cell_badness(&m, 0, &s).is_finite());
        assert_eq!(cell_badness(&flat, 0, &s), f64::INFINITY, "{}", s.name());
        assert_eq!(cell_badness(&inverted, 0, &s), f64::INFINITY, "{}", s.name());
    }
}

fn same(a: f64, b: f64) -> bool {
    a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
}

/// The acceptance test's evaluation of a `min-angle` ring cell without the dispatch over
/// criteria gives the general evaluation's value bit for bit: on random triangles at scales
/// from 1e-3 to 1e3, with the vertex in each of the cell's three slots, at random points
/// (which also make inverted and, on the fixed edge's line, degenerate cells), for several
/// weights and reference lengths (one so small that its reciprocal overflows), and frozen.
#[test]
fn min_angle_ring_cells_judge_as_the_general_evaluation() {
    let mut rng = Rng(75);
    let (mut invalid, mut valid) = (0, 0);
    for n in 0..3000 {
        let p = random_triangle(&mut rng);
        let m = one_triangle(p);
        let w = [1.0, 0.7, 2.5][n % 3];
        let s = spec(&[("min-angle", w)], &m);
        let scale = match n % 7 {
            0 => 1e-310,
            1 => 3.0 * s.cell_scale(0),
            _ => s.cell_scale(0),
        };
        for slot in 0..3u8 {
            // The fixed nodes a, b follow the vertex in the cell's cyclic order.
            let (a, b) = (p[(slot as usize + 1) % 3], p[(slot as usize + 2) % 3]);
            let rc =
                RingCell { a, b, keys: [1, 2], slot, frozen: n % 11 == 0, scale, inv_scale: 1.0 / scale };
            let l = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
            let on_line = rng.unif(-1.0, 2.0);
            for x in [
                p[slot as usize],
                [
                    p[slot as usize][0] + rng.unif(-1.0, 1.0) * l,
                    p[slot as usize][1] + rng.unif(-1.0, 1.0) * l,
                ],
                [a[0] + on_line * (b[0] - a[0]), a[1] + on_line * (b[1] - a[1])],
            ] {
                let (fast, general) = (rc.min_angle_badness_with(x, w), rc.badness_with(x, &s));
                assert_eq!(fast.map(f64::to_bits), general.map(f64::to_bits), "{p:?} slot {slot} at {x:?}");
                if general.is_some() {
                    valid += 1;
                } else {
                    invalid += 1;
                }
            }
        }
    }
    assert!(valid > 10_000 && invalid > 5_000, "{valid} valid and {invalid} invalid cells");
}

#[test]
fn fast_entry_matches_place_vertex_bit_for_bit() {
    let mut rng = Rng(72);
    let opts = PlaceOptions { solver: Solver::LpType, seed: 1 };
    let mut ws = PlaceWorkspace::new();
    let mut moves = 0;
    for round in 0..3 {
        let base = jittered_grid(&mut rng, 6, 0.2 + 0.1 * round as f64);
        for items in all_items() {
            let mut m = base.clone();
            let s = spec(&items, &m);
            for v in 0..m.n_vertices() {
                let p = place_vertex(&m, v, &s, 1).unwrap();
                let t_before = star_badness(&m, v, None, &s);
                let q = place_vertex_in(&m, v, &s, &opts, &mut ws, t_before).unwrap();
                let ctx = format!("{} vertex {v}", s.name());
                assert_eq!(p.status, q.status, "{ctx}");
                assert!(same(p.t_before, q.t_before) && same(p.t, q.t) && same(p.t_opt, q.t_opt), "{ctx}");
                assert!(p.x.iter().zip(&q.x).all(|(a, b)| same(*a, *b)), "{ctx}");
                assert!(p.x_opt.iter().zip(&q.x_opt).all(|(a, b)| same(*a, *b)), "{ctx}");
                assert!(same(p.moved_by, q.moved_by), "{ctx}");
                assert_eq!(
                    (p.on_margin, p.verified, p.approximate, p.local),
                    (q.on_margin, q.verified, q.approximate, q.local),
                    "{ctx}"
                );
                if let Some(sol) = ws.solution() {
                    assert_eq!(p.basis[..], sol.basis[..], "{ctx}");
                    assert_eq!(p.pivots, sol.pivots, "{ctx}");
                } else {
                    assert!(p.basis.is_empty(), "{ctx}");
                }
                if q.status.moved() {
                    moves += 1;
                    m.set_point(v, q.x);
                    let cells = m.cells_of(v);
                    let after = ws.moved_cell_badness();
                    assert_eq!(after.len(), cells.len(), "{ctx}");
                    for (&c, &b) in cells.iter().zip(after) {
                        assert!(same(cell_badness(&m, c as usize, &s), b), "{ctx}: cell {c}");
                    }
                    let worst = after.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                    assert!(same(worst, q.t) && q.t <= q.t_before, "{ctx}");
                    assert!(same(star_badness(&m, v, None, &s), q.t), "{ctx}");
                }
            }
        }
    }
    assert!(moves > 100, "only {moves} moves: the comparison saw too few accepted placements");
}

#[test]
fn program_built_into_a_used_workspace_equals_a_fresh_one() {
    let mut rng = Rng(74);
    let mut prog = StarProgram::default();
    for _ in 0..3 {
        let m = jittered_grid(&mut rng, 5, 0.3);
        for items in all_items() {
            let s = spec(&items, &m);
            for v in (0..m.n_vertices()).filter(|&v| !m.is_fixed(v)) {
                star_program_into(&m, v, &s, &mut prog).unwrap();
                let fresh = star_program(&m, v, &s).unwrap();
                assert_eq!(
                    (prog.vertex, prog.origin, prog.h, prog.margin),
                    (fresh.vertex, fresh.origin, fresh.h, fresh.margin)
                );
                assert!(same(prog.floor, fresh.floor));
                assert_eq!(prog.pieces, fresh.pieces, "{} vertex {v}", s.name());
                assert_eq!(prog.kernel, fresh.kernel);
                assert_eq!(prog.cells, fresh.cells);
            }
        }
    }
}

/// `sweeps` sweeps of the driver's schedule written plainly: the stars ranked by
/// `star_badness` (worst first, ties by id); the worst 5% (at least one) first, then the
/// others, then three passes over the worst 2% of the same vertices, each ranked anew; each
/// part colour by colour
/// (`colour_vertices`), the colours in decreasing order of their worst star in that part
/// (ties by colour), the vertices of a colour by id; each vertex
/// placed by `place_vertex_in` from its `star_badness` through one workspace that keeps
/// per-vertex support hints (the driver's warm starts). The vertices of one colour share no
/// cell, so placing them one after the other is placing them at once. Returns the moves per
/// sweep.
fn reference_sweeps(m: &mut Mesh, s: &Spec, sweeps: usize, only_below: Option<f64>) -> Vec<usize> {
    let free: Vec<usize> =
        (0..m.n_vertices()).filter(|&v| !m.is_fixed(v) && !m.cells_of(v).is_empty()).collect();
    let colours = colour_vertices(m, None);
    let mut moved = Vec::new();
    let mut ws = PlaceWorkspace::with_hints(m.n_vertices());
    let opts = PlaceOptions { solver: Solver::LpType, seed: 1 };
    for _ in 0..sweeps {
        let mut scored: Vec<(usize, f64)> = star_worsts(m, s, &free)
            .into_iter()
            .filter(|&(_, t)| only_below.is_none_or(|thr| s.worse_than(s.report(t), thr)))
            .collect();
        scored.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
        let n_head = ((scored.len() as f64 * 0.05).ceil() as usize).clamp(scored.len().min(1), scored.len());
        // Colour by colour, the colours by their worst star (ties by colour), ids within.
        let by_colour = |part: &[(usize, f64)]| -> Vec<usize> {
            let mut groups: Vec<(u32, f64, Vec<usize>)> = Vec::new();
            for &(v, t) in part {
                let c = colours.colour[v];
                match groups.iter_mut().find(|g| g.0 == c) {
                    Some(g) => {
                        g.1 = g.1.max(t);
                        g.2.push(v);
                    }
                    None => groups.push((c, t, vec![v])),
                }
            }
            groups.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
            groups
                .into_iter()
                .flat_map(|(_, _, mut vs)| {
                    vs.sort_unstable();
                    vs
                })
                .collect()
        };
        let mut order = by_colour(&scored[..n_head]);
        order.extend(by_colour(&scored[n_head..]));
        let mut n = 0;
        let mut place = |m: &mut Mesh, v: usize| {
            let t_before = star_badness(m, v, None, s);
            let p = place_vertex_in(m, v, s, &opts, &mut ws, t_before).unwrap();
            if p.status.moved() {
                m.set_point(v, [p.x[0], p.x[1]]);
                n += 1;
            }
        };
        for &v in &order {
            place(m, v);
        }
        // Three passes over the worst 2% of the visited stars, each ranked anew.
        let n_again = ((scored.len() as f64 * 0.02).ceil() as usize).clamp(scored.len().min(1), scored.len());
        for _ in 0..3 {
            let mut again: Vec<(usize, f64)> =
                scored.iter().map(|&(v, _)| (v, star_badness(m, v, None, s))).collect();
            again.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
            for v in by_colour(&again[..n_again]) {
                place(m, v);
            }
        }
        moved.push(n);
    }
    moved
}

#[test]
fn driver_matches_a_plain_gauss_seidel_loop() {
    let mut rng = Rng(73);
    for (k, items) in all_items().into_iter().enumerate() {
        let base = jittered_grid(&mut rng, 7, 0.3);
        let s = spec(&items, &base);
        // Every third case smooths only the stars worse than the median star.
        let only_below = (k % 3 == 2).then(|| {
            let mut vals: Vec<f64> = (0..base.n_vertices())
                .filter(|&v| !base.is_fixed(v))
                .map(|v| s.report(star_badness(&base, v, None, &s)))
                .collect();
            vals.sort_by(f64::total_cmp);
            vals[vals.len() / 2]
        });
        let o = SmoothOptions {
            method: Method::Optimal,
            criterion: items.iter().map(|(n, w)| (n.to_string(), *w)).collect(),
            sweeps: 8,
            tol: 0.0,
            only_below,
            seed: 1,
            ..Default::default()
        };
        let mut fast = base.clone();
        let rep = optimal(&mut fast, &o, &mut |_: &SweepStats| true).unwrap();
        let mut plain = base.clone();
        let moved = reference_sweeps(&mut plain, &s, rep.sweeps.len(), only_below);
        let fast_moved: Vec<usize> = rep.sweeps.iter().map(|st| st.moved).collect();
        assert_eq!(fast_moved, moved, "{}", s.name());
        assert!(
            fast.coords().iter().zip(plain.coords()).all(|(a, b)| a.to_bits() == b.to_bits()),
            "{}: the driver's mesh differs from the plain loop's",
            s.name()
        );
    }
}

/// The driver's `only_below` pre-filter compares badness against `Spec::badness_threshold`:
/// away from the threshold, "badness t exceeds it" must be exactly "the reported value of t is
/// worse than the threshold", for every criterion, weighted, and for mixtures.
#[test]
fn badness_threshold_orders_like_reported_values() {
    let mut rng = Rng(74);
    let m = jittered_grid(&mut rng, 4, 0.2);
    let mut cases = all_items();
    cases.extend(Criterion::for_dim(2).map(|c| vec![(c.name(), 0.35)]));
    for items in cases {
        let s = spec(&items, &m);
        // Thresholds and badness values from real cells (both sides of each threshold).
        let values: Vec<f64> =
            (0..m.n_cells()).map(|c| cell_badness(&m, c, &s)).filter(|t| t.is_finite()).collect();
        assert!(values.len() > 10);
        for &t_thr in &values {
            let thr = s.report(t_thr);
            let tb = s.badness_threshold(thr);
            for &t in &values {
                if (t - tb).abs() <= 1e-9 * (1.0 + tb.abs()) {
                    continue;
                }
                assert_eq!(
                    t > tb,
                    s.worse_than(s.report(t), thr),
                    "{}: t {t}, threshold {thr} ({tb})",
                    s.name()
                );
            }
        }
    }
}
