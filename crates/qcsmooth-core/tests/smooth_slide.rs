//! Boundary vertices that slide along straight sides of a planar mesh (`Boundary::Slide`):
//! they never leave their line, corners never move, the area is unchanged, nothing inverts,
//! the worst never drops, sliding beats a fixed boundary where the worst elements touch it,
//! and one slide is the optimum of its line (dense sampling).

mod smooth_common;

use qcsmooth_core::criteria::planar::slide::{boundary_neighbours, slide_vertex};
use qcsmooth_core::criteria::{cell_badness, star_badness, PlaceOptions, PlacementStatus, Spec};
use qcsmooth_core::geom::SplitMix64;
use qcsmooth_core::mesh::generate::{perturb, square_triangles};
use qcsmooth_core::mesh::{BuildOptions, VertexKind};
use qcsmooth_core::options::{Boundary, Method, SmoothOptions};
use qcsmooth_core::smooth::optimal::{combined, mesh_worst, optimal};
use qcsmooth_core::smooth::SweepStats;
use qcsmooth_core::{CellKind, Mesh};
use smooth_common::optimal_checked;

/// A unit square of n x n cells whose side vertices are moved along their sides and whose
/// interior is perturbed (nothing inverted).
fn square(n: usize, seed: u64) -> Mesh {
    let (mut c, t) = square_triangles(n, n);
    let mut rng = SplitMix64(seed);
    let h = 1.0 / n as f64;
    for i in 0..c.len() / 2 {
        let (x, y) = (c[2 * i], c[2 * i + 1]);
        let on_x_side = (y == 0.0 || y == 1.0) && x > 0.0 && x < 1.0;
        let on_y_side = (x == 0.0 || x == 1.0) && y > 0.0 && y < 1.0;
        if on_x_side {
            c[2 * i] += rng.uniform(-0.4, 0.4) * h;
        } else if on_y_side {
            c[2 * i + 1] += rng.uniform(-0.4, 0.4) * h;
        }
    }
    let (mut m, _) = Mesh::build(2, c, &[(CellKind::Triangle, &t)], &BuildOptions::default()).unwrap();
    perturb(&mut m, 0.3, seed + 1);
    m
}

fn area(m: &Mesh) -> f64 {
    (0..m.n_cells())
        .map(|c| {
            let n = m.cell(c);
            let (a, b, d) =
                (m.point::<2>(n[0] as usize), m.point::<2>(n[1] as usize), m.point::<2>(n[2] as usize));
            0.5 * ((b[0] - a[0]) * (d[1] - a[1]) - (b[1] - a[1]) * (d[0] - a[0]))
        })
        .sum()
}

fn opts(boundary: Boundary, method: Method) -> SmoothOptions {
    SmoothOptions { method, boundary, sweeps: 12, ..Default::default() }
}

#[test]
fn sliding_keeps_the_domain_and_never_loses() {
    for seed in 0..6 {
        let m0 = square(10, seed);
        let mut m = m0.clone();
        let before = mesh_worst(&m, &Spec::parse(&[], &m).unwrap());
        let worst = optimal_checked(&mut m, &opts(Boundary::Slide, Method::Optimal));
        assert!(worst[0] >= before);
        let mut slid = 0;
        for v in 0..m.n_vertices() {
            let (p, q) = (m0.point::<2>(v), m.point::<2>(v));
            match m0.vertex_kind(v) {
                VertexKind::Corner => assert_eq!(p, q, "corner {v} moved"),
                VertexKind::Segment => {
                    // On its side exactly (axis-aligned sides: the fixed coordinate is kept bit
                    // for bit), strictly inside it.
                    if p[1] == 0.0 || p[1] == 1.0 {
                        assert_eq!(q[1], p[1]);
                        assert!(q[0] > 0.0 && q[0] < 1.0);
                    } else {
                        assert_eq!(q[0], p[0]);
                        assert!(q[1] > 0.0 && q[1] < 1.0);
                    }
                    slid += (p != q) as usize;
                }
                _ => {}
            }
        }
        assert!(slid > 0, "no boundary vertex slid");
        assert!((area(&m) - 1.0).abs() < 1e-13, "area {}", area(&m));
        m.check_invariants().unwrap();
    }
}

#[test]
fn sliding_beats_a_fixed_boundary_where_the_worst_touches_it() {
    let mut better = 0;
    for seed in 10..16 {
        let m0 = square(8, seed);
        let run = |b: Boundary| {
            let mut m = m0.clone();
            optimal(&mut m, &opts(b, Method::Optimal), &mut |_: &SweepStats| true).unwrap();
            mesh_worst(&m, &Spec::parse(&[], &m).unwrap())
        };
        let (fixed, slid) = (run(Boundary::Fixed), run(Boundary::Slide));
        assert!(slid >= fixed - 1e-9, "seed {seed}: slide {slid} < fixed {fixed}");
        better += (slid > fixed + 0.5) as usize;
    }
    assert!(better >= 4, "sliding lifted the worst angle on {better} of 6 squares");
    // Combined slides too (in its optimal stage).
    let mut m = square(8, 3);
    combined(&mut m, &opts(Boundary::Slide, Method::Combined), &mut |_: &SweepStats| true).unwrap();
    assert!((area(&m) - 1.0).abs() < 1e-13);
}

#[test]
fn held_vertices_do_not_slide() {
    let m0 = square(6, 4);
    let held: Vec<usize> =
        (0..m0.n_vertices()).filter(|&v| m0.vertex_kind(v) == VertexKind::Segment).collect();
    let (c, t) = (
        m0.coords().to_vec(),
        (0..m0.n_cells()).flat_map(|c| m0.cell(c).iter().map(|&u| u as i64)).collect::<Vec<_>>(),
    );
    let (mut m, _) = Mesh::build(
        2,
        c,
        &[(CellKind::Triangle, &t)],
        &BuildOptions { fixed: held.clone(), ..Default::default() },
    )
    .unwrap();
    optimal(&mut m, &opts(Boundary::Slide, Method::Optimal), &mut |_: &SweepStats| true).unwrap();
    for &v in &held {
        assert_eq!(m.point::<2>(v), m0.point::<2>(v));
    }
}

/// A unit cube of Kuhn tetrahedra whose boundary vertices are moved within their faces and
/// along their edges (exactly: the constant coordinates are kept), interior perturbed.
fn cube(n: usize, seed: u64) -> Mesh {
    let (mut c, t) = qcsmooth_core::mesh::generate::cube_tets(n);
    let mut rng = SplitMix64(seed);
    let h = 1.0 / n as f64;
    for i in 0..c.len() / 3 {
        let on: Vec<bool> = (0..3).map(|k| c[3 * i + k] == 0.0 || c[3 * i + k] == 1.0).collect();
        let n_on = on.iter().filter(|&&b| b).count();
        if n_on == 1 || n_on == 2 {
            for k in 0..3 {
                if !on[k] {
                    c[3 * i + k] += rng.uniform(-0.25, 0.25) * h;
                }
            }
        }
    }
    let (mut m, _) = Mesh::build(3, c, &[(CellKind::Tetra, &t)], &BuildOptions::default()).unwrap();
    perturb(&mut m, 0.25, seed + 1);
    m
}

fn volume(m: &Mesh) -> f64 {
    (0..m.n_cells())
        .map(|c| {
            let n = m.cell(c);
            let p: Vec<[f64; 3]> = n.iter().map(|&u| m.point::<3>(u as usize)).collect();
            qcsmooth_core::quality::tetra::signed_volume(&[p[0], p[1], p[2], p[3]])
        })
        .sum()
}

#[test]
fn tetrahedral_boundary_vertices_slide_within_facets_and_along_edges() {
    let mut better = 0;
    for seed in 0..4 {
        let m0 = cube(5, seed);
        let mut m = m0.clone();
        let o = SmoothOptions {
            method: Method::Optimal,
            boundary: Boundary::Slide,
            sweeps: 6,
            ..Default::default()
        };
        optimal_checked(&mut m, &o);
        let (mut facet, mut edge) = (0, 0);
        for v in 0..m.n_vertices() {
            let (p, q) = (m0.point::<3>(v), m.point::<3>(v));
            let kept = (0..3).filter(|&k| p[k] == 0.0 || p[k] == 1.0).all(|k| q[k] == p[k]);
            match m0.vertex_kind(v) {
                VertexKind::Corner => assert_eq!(p, q, "corner {v} moved"),
                VertexKind::Facet => {
                    assert!(kept, "facet vertex {v} left its face: {p:?} -> {q:?}");
                    facet += (p != q) as usize;
                }
                VertexKind::FeatureEdge => {
                    assert!(kept, "edge vertex {v} left its edge: {p:?} -> {q:?}");
                    edge += (p != q) as usize;
                }
                _ => {}
            }
        }
        assert!(facet > 0 && edge > 0, "facet {facet}, edge {edge} vertices slid");
        assert!((volume(&m) - 1.0).abs() < 1e-13, "volume {}", volume(&m));
        m.check_invariants().unwrap();
        let mut f = m0.clone();
        let of = SmoothOptions { boundary: Boundary::Fixed, ..o.clone() };
        optimal(&mut f, &of, &mut |_: &SweepStats| true).unwrap();
        let s = Spec::parse(&[], &m).unwrap();
        let (wf, ws) = (mesh_worst(&f, &s), mesh_worst(&m, &s));
        assert!(ws >= wf - 1e-9, "seed {seed}: slide {ws} < fixed {wf}");
        better += (ws > wf * 1.02) as usize;
    }
    assert!(better >= 3, "sliding lifted the worst mean ratio on {better} of 4 cubes");
}

#[test]
fn a_slide_is_the_optimum_of_its_line() {
    let m = square(8, 7);
    let spec = Spec::parse(&[], &m).unwrap();
    let mut checked = 0;
    for v in (0..m.n_vertices()).filter(|&v| m.can_slide(v)) {
        let t_before = star_badness(&m, v, None, &spec);
        let p = slide_vertex(&m, v, &spec, &PlaceOptions::default(), t_before, true).unwrap();
        if p.status == PlacementStatus::Moved {
            assert!(p.verified, "vertex {v}: certificate");
        }
        // Dense sampling of the line between the boundary neighbours.
        let [a, b] = boundary_neighbours(&m, v).unwrap();
        let (pa, pb) = (m.point::<2>(a), m.point::<2>(b));
        let mut best = f64::INFINITY;
        for k in 1..4000 {
            let s = k as f64 / 4000.0;
            let x = [pa[0] + s * (pb[0] - pa[0]), pa[1] + s * (pb[1] - pa[1])];
            best = best.min(star_badness(&m, v, Some(x), &spec));
        }
        assert!(p.t <= best + 1e-6 * (1.0 + best.abs()), "vertex {v}: slide {} vs sampled {best}", p.t);
        assert!(p.t <= t_before);
        checked += 1;
        let _ = cell_badness(&m, 0, &spec);
    }
    assert!(checked > 10);
}
