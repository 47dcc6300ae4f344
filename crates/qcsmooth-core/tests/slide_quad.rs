//! Sliding the boundary vertices of quad and mixed meshes along their straight sides
//! ([`qcsmooth_core::criteria::quad::slide`]): on perturbed grids of the unit square (interior
//! vertices perturbed, boundary vertices moved along their sides), for quad criteria of every
//! kind (circle, general, inradius, lifted and local), each slide keeps the vertex on its line
//! between its boundary neighbours, the domain's area to rounding, every cell valid (quads
//! strictly convex), is never worse than staying, and is no worse than dense sampling of the
//! line (the exact optima, the lifted `max-angle` included) or than a compass search along the
//! line from the start (the local ones).

use qcsmooth_core::criteria::quad::program::{quad_star_program, star_badness};
use qcsmooth_core::criteria::quad::slide::{
    quad_boundary_neighbours, slide_quad_vertex_in, QuadSlideWorkspace,
};
use qcsmooth_core::criteria::{Criterion, PlaceOptions, PlacementStatus, Spec};
use qcsmooth_core::mesh::generate::perturbed_quad_square;
use qcsmooth_core::mesh::validity::{cell_validity, Validity};
use qcsmooth_core::mesh::VertexKind;
use qcsmooth_core::quality::quad::signed_area;
use qcsmooth_core::Mesh;

/// A perturbed n × n grid of the unit square (quads, or every third cell cut in two), its
/// side vertices moved along their sides by up to `amount` of the spacing.
fn grid(n: usize, mixed: bool, amount: f64, seed: u64) -> Mesh {
    let mut m = perturbed_quad_square(n, mixed, amount, seed);
    let mut s = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    let mut unif = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    let h = 1.0 / n as f64;
    for v in 0..m.n_vertices() {
        if m.vertex_kind(v) != VertexKind::Segment {
            continue;
        }
        let mut p: [f64; 2] = m.point(v);
        let d = unif() * amount * h;
        if p[0] == 0.0 || p[0] == 1.0 {
            p[1] += d;
        } else {
            p[0] += d;
        }
        m.set_point(v, p);
    }
    m
}

fn area(m: &Mesh) -> f64 {
    (0..m.n_cells())
        .map(|c| {
            let n = m.cell(c);
            let p: Vec<[f64; 2]> = n.iter().map(|&u| m.point(u as usize)).collect();
            match p.len() {
                3 => {
                    0.5 * ((p[1][0] - p[0][0]) * (p[2][1] - p[0][1])
                        - (p[1][1] - p[0][1]) * (p[2][0] - p[0][0]))
                }
                _ => signed_area(&[p[0], p[1], p[2], p[3]]),
            }
        })
        .sum()
}

/// Quad criteria of every solver path: circles (min-angle, min-area), squared circles
/// (max-edge), general (min-width, max-perimeter, max-containing-radius), the inradius's
/// descent, the lifted max-angle, the local ones, and a mixture.
fn criteria(mixed: bool) -> Vec<Vec<(String, f64)>> {
    let mut names: Vec<Vec<(&str, f64)>> = vec![
        vec![("min-angle", 1.0)],
        vec![("min-area", 1.0)],
        vec![("max-edge", 1.0)],
        vec![("max-perimeter", 1.0)],
        vec![("max-containing-radius", 1.0)],
        vec![("min-inradius", 1.0)],
        vec![("max-angle", 1.0)],
        vec![("min-angle", 1.0), ("max-edge", 0.5)],
    ];
    // (Quad criteria with a triangle meaning apply to mixed meshes too; the cross ratio and
    // the opposite angles have none.)
    names.extend([vec![("min-width", 1.0)], vec![("max-diameter", 1.0)], vec![("min-scaled-jacobian", 1.0)]]);
    if !mixed {
        names.extend([vec![("max-cross-ratio", 1.0)], vec![("max-opposite-angle-sum", 1.0)]]);
    }
    names.into_iter().map(|v| v.into_iter().map(|(n, w)| (n.to_string(), w)).collect()).collect()
}

/// The best star badness along the line of `v` (abscissa s from a to b) over the points the
/// slide's program admits (the shrunk kernel, the ends moved in by the margin): a dense grid,
/// then a compass search on the line from the best few samples and from the start.
fn sampled_on_line(m: &Mesh, v: usize, spec: &Spec) -> (f64, f64) {
    let [a, b] = quad_boundary_neighbours(m, v).unwrap();
    let prog = quad_star_program(m, v, spec).unwrap();
    let (pa, pb) = (m.point::<2>(a), m.point::<2>(b));
    let len = (pb[0] - pa[0]).hypot(pb[1] - pa[1]);
    let margin = prog.margin * prog.h / len;
    let at = |s: f64| [pa[0] + s * (pb[0] - pa[0]), pa[1] + s * (pb[1] - pa[1])];
    let eval = |s: f64| {
        let x = at(s);
        if !(margin..=1.0 - margin).contains(&s) || prog.kernel_slack(&prog.to_local(&x)) < 0.0 {
            return f64::INFINITY;
        }
        star_badness(m, v, Some(x), spec)
    };
    let search = |mut s: f64, mut t: f64, step0: f64| {
        let mut step = step0;
        while step > 1e-12 {
            let (tp, tm) = (eval(s + step), eval(s - step));
            if tp < t && tp <= tm {
                (s, t) = (s + step, tp);
            } else if tm < t {
                (s, t) = (s - step, tm);
            } else {
                step /= 2.0;
            }
        }
        t
    };
    let n = 4000;
    let mut samples: Vec<(f64, f64)> = (1..n).map(|k| k as f64 / n as f64).map(|s| (eval(s), s)).collect();
    samples.sort_by(|p, q| p.0.total_cmp(&q.0));
    let global =
        samples.iter().take(6).map(|&(t, s)| search(s, t, 1.0 / n as f64)).fold(f64::INFINITY, f64::min);
    // The start's abscissa.
    let x0: [f64; 2] = m.point(v);
    let s0 = ((x0[0] - pa[0]) * (pb[0] - pa[0]) + (x0[1] - pa[1]) * (pb[1] - pa[1])) / (len * len);
    let from_start = search(s0, eval(s0), 1.0 / n as f64);
    (global, from_start)
}

fn check(mixed: bool, seed: u64) -> (usize, usize, usize) {
    let m = grid(5, mixed, 0.3, seed);
    let a0 = area(&m);
    let mut ws = QuadSlideWorkspace::default();
    let (mut checked, mut moved, mut exact, mut lifted) = (0, 0, 0, 0);
    for items in criteria(mixed) {
        let spec = Spec::parse(&items, &m).unwrap();
        let name = spec.name();
        for v in (0..m.n_vertices()).filter(|&v| m.can_slide(v)) {
            let t_before = star_badness(&m, v, None, &spec);
            let p = slide_quad_vertex_in(&m, v, &spec, &PlaceOptions::default(), t_before, true, &mut ws)
                .unwrap();
            assert_ne!(p.status, PlacementStatus::Fixed, "{name} vertex {v}: a segment vertex");
            assert!(p.t <= t_before, "{name} vertex {v}: {t_before} -> {}", p.t);
            checked += 1;
            let (global, from_start) = sampled_on_line(&m, v, &spec);
            let tol = 1e-7 * (1.0 + global.abs());
            if spec.lifted() {
                // Exact on the line (the lifting's level search with an interval test).
                assert!(!p.approximate, "{name} vertex {v}: the lifted slide fell back");
                lifted += 1;
            }
            if !spec.global() {
                // A local method on the line: no worse than a compass search from the start.
                assert!(p.approximate, "{name}: a local slide is marked approximate");
                assert!(
                    p.t <= from_start + 1e-6 * (1.0 + from_start.abs()),
                    "{name} vertex {v}: {} vs compass search {from_start}",
                    p.t
                );
            } else if !p.approximate {
                exact += 1;
                assert!(p.t <= global + tol, "{name} vertex {v}: slide {} vs sampled {global}", p.t);
                if p.status == PlacementStatus::Moved && !spec.lifted() {
                    assert!(p.verified, "{name} vertex {v}: certificate");
                }
            }
            if !p.status.moved() {
                continue;
            }
            moved += 1;
            // On its line, strictly between its neighbours.
            let [a, b] = quad_boundary_neighbours(&m, v).unwrap();
            let (pa, pb, x) = (m.point::<2>(a), m.point::<2>(b), p.x);
            let e = [pb[0] - pa[0], pb[1] - pa[1]];
            let len = e[0].hypot(e[1]);
            let off = (e[0] * (x[1] - pa[1]) - e[1] * (x[0] - pa[0])) / len;
            let s = (e[0] * (x[0] - pa[0]) + e[1] * (x[1] - pa[1])) / (len * len);
            assert!(off.abs() <= 1e-14, "{name} vertex {v}: {off:e} off its line");
            assert!(s > 0.0 && s < 1.0, "{name} vertex {v}: abscissa {s}");
            // The move applied: every cell valid, quads strictly convex, the area kept.
            let mut m2 = m.clone();
            m2.set_point(v, x);
            for &c in m2.cells_of(v) {
                assert_eq!(cell_validity(&m2, c as usize), Validity::Valid, "{name} vertex {v}: cell {c}");
            }
            assert!((area(&m2) - a0).abs() <= 1e-14, "{name} vertex {v}: area {a0} -> {}", area(&m2));
            // The star's badness it reports is the mesh's at the new position.
            assert_eq!(star_badness(&m2, v, None, &spec), p.t);
            assert_eq!(p.cell_badness.len(), m.cells_of(v).len());
        }
    }
    assert!(lifted > 10, "{lifted} lifted slides");
    (checked, moved, exact)
}

#[test]
fn quad_slides_stay_on_their_line_keep_the_domain_and_match_sampling() {
    let (mut checked, mut moved, mut exact) = (0, 0, 0);
    for seed in [1, 2] {
        let (c, mv, ex) = check(false, seed);
        checked += c;
        moved += mv;
        exact += ex;
    }
    eprintln!("quad slides: {checked} checked, {moved} moved, {exact} certified against sampling");
    assert!(checked > 200 && moved > 100 && exact > 100, "checked {checked}, moved {moved}, exact {exact}");
}

#[test]
fn mixed_slides_stay_on_their_line_keep_the_domain_and_match_sampling() {
    let (checked, moved, exact) = check(true, 3);
    eprintln!("mixed slides: {checked} checked, {moved} moved, {exact} certified against sampling");
    assert!(checked > 80 && moved > 40 && exact > 40, "checked {checked}, moved {moved}, exact {exact}");
}

#[test]
fn held_and_corner_vertices_do_not_slide() {
    let mut m = grid(4, false, 0.3, 4);
    let spec = Spec::parse(&[(Criterion::MinAngle.name().to_string(), 1.0)], &m).unwrap();
    let mut ws = QuadSlideWorkspace::default();
    let seg = (0..m.n_vertices()).find(|&v| m.can_slide(v)).unwrap();
    m.fix_vertex(seg);
    for v in (0..m.n_vertices()).filter(|&v| m.vertex_kind(v) == VertexKind::Corner || v == seg) {
        let t = star_badness(&m, v, None, &spec);
        let p = slide_quad_vertex_in(&m, v, &spec, &PlaceOptions::default(), t, true, &mut ws).unwrap();
        assert_eq!(p.status, PlacementStatus::Fixed);
        assert_eq!(p.x, m.point::<2>(v));
    }
}

#[test]
fn quad_slides_are_deterministic() {
    let m = grid(5, true, 0.3, 5);
    let spec = Spec::parse(&[("min-angle".to_string(), 1.0)], &m).unwrap();
    let run = || {
        let mut ws = QuadSlideWorkspace::default();
        (0..m.n_vertices())
            .filter(|&v| m.can_slide(v))
            .map(|v| {
                let t = star_badness(&m, v, None, &spec);
                let p =
                    slide_quad_vertex_in(&m, v, &spec, &PlaceOptions::default(), t, false, &mut ws).unwrap();
                (p.x[0].to_bits(), p.x[1].to_bits(), p.t.to_bits())
            })
            .collect::<Vec<_>>()
    };
    assert_eq!(run(), run());
}
