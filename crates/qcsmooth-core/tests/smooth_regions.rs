//! Meshes of several regions (`BuildOptions::regions`): the facets between two regions are
//! kept like the boundary. Their vertices are fixed; with `Boundary::Slide` those on a flat
//! part of an interface slide within it (along its line where it meets a flat side of the
//! boundary), the others never move, and every region keeps its area or volume.

mod smooth_common;

use qcsmooth_core::geom::SplitMix64;
use qcsmooth_core::mesh::generate::{cube_tets, perturb, square_triangles};
use qcsmooth_core::mesh::{BuildOptions, VertexKind};
use qcsmooth_core::options::{Boundary, Method, SmoothOptions};
use qcsmooth_core::smooth::optimal::optimal;
use qcsmooth_core::smooth::SweepStats;
use qcsmooth_core::{CellKind, Mesh};
use smooth_common::optimal_checked;

/// The measure (signed area or volume) of cell c.
fn measure(m: &Mesh, c: usize) -> f64 {
    let n = m.cell(c);
    if m.dim() == 2 {
        let p: Vec<[f64; 2]> = n.iter().map(|&u| m.point::<2>(u as usize)).collect();
        0.5 * ((p[1][0] - p[0][0]) * (p[2][1] - p[0][1]) - (p[1][1] - p[0][1]) * (p[2][0] - p[0][0]))
    } else {
        let p: Vec<[f64; 3]> = n.iter().map(|&u| m.point::<3>(u as usize)).collect();
        qcsmooth_core::quality::tetra::signed_volume(&[p[0], p[1], p[2], p[3]])
    }
}

/// A unit square (d = 2, triangles) or cube (d = 3, Kuhn tetrahedra) of n cells a side, its
/// cells in region 0 where their centroid has x below 1/2 and 1 elsewhere; the vertices of the
/// interface x = 1/2 and of the boundary moved within their planes (lines), exactly, the rest
/// perturbed (n even: the interface is a grid plane). With `tagged` false, the same mesh as
/// one region.
fn two_regions(d: usize, n: usize, seed: u64, tagged: bool) -> (Mesh, Vec<u32>) {
    let (mut c, cells, kind) = if d == 2 {
        let (c, t) = square_triangles(n, n);
        (c, t, CellKind::Triangle)
    } else {
        let (c, t) = cube_tets(n);
        (c, t, CellKind::Tetra)
    };
    let k = kind.n_nodes();
    let region: Vec<u32> = cells
        .chunks(k)
        .map(|cell| {
            let x = cell.iter().map(|&u| c[d * u as usize]).sum::<f64>() / k as f64;
            (x > 0.5) as u32
        })
        .collect();
    let mut rng = SplitMix64(seed);
    let h = 1.0 / n as f64;
    for i in 0..c.len() / d {
        let p = &mut c[d * i..d * i + d];
        // the coordinates held: those on a side of the box, and x on the interface
        let held: Vec<bool> = (0..d).map(|a| p[a] == 0.0 || p[a] == 1.0 || (a == 0 && p[0] == 0.5)).collect();
        let n_held = held.iter().filter(|&&b| b).count();
        if n_held >= 1 && n_held < d {
            for a in 0..d {
                if !held[a] {
                    p[a] += rng.uniform(-0.25, 0.25) * h;
                }
            }
        }
    }
    let opts =
        BuildOptions { regions: if tagged { region.clone() } else { Vec::new() }, ..Default::default() };
    let (mut m, _) = Mesh::build(d, c, &[(kind, &cells)], &opts).unwrap();
    perturb(&mut m, 0.25, seed + 1);
    (m, region)
}

fn region_measures(m: &Mesh, region: &[u32]) -> [f64; 2] {
    let mut out = [0.0; 2];
    for c in 0..m.n_cells() {
        out[region[c] as usize] += measure(m, c);
    }
    out
}

#[test]
fn interface_vertices_are_classified_by_the_interfaces_planes() {
    let (m, _) = two_regions(3, 4, 1, true);
    let (mut facet, mut edge, mut corner) = (0, 0, 0);
    for v in 0..m.n_vertices() {
        let p = m.point::<3>(v);
        if p[0] != 0.5 {
            continue;
        }
        // (y and z on the box's sides: 0 or 1)
        let sides = (1..3).filter(|&a| p[a] == 0.0 || p[a] == 1.0).count();
        assert!(m.is_fixed(v), "interface vertex {v} is not fixed");
        let want = [VertexKind::Facet, VertexKind::FeatureEdge, VertexKind::Corner][sides];
        assert_eq!(m.vertex_kind(v), want, "vertex {v} at {p:?}");
        match sides {
            0 => facet += 1,
            1 => edge += 1,
            _ => corner += 1,
        }
        assert_eq!(m.is_held(v), sides == 2, "vertex {v} at {p:?}");
    }
    assert_eq!((facet, edge, corner), (9, 12, 4));
    // One region: the same vertices are interior, free.
    let (one, _) = two_regions(3, 4, 1, false);
    for v in 0..one.n_vertices() {
        let p = one.point::<3>(v);
        if p[0] == 0.5 && (1..3).all(|a| p[a] > 0.0 && p[a] < 1.0) {
            assert_eq!(one.vertex_kind(v), VertexKind::Interior);
            assert!(!one.is_fixed(v));
        }
    }
}

#[test]
fn interface_vertices_slide_within_the_interface_and_every_region_keeps_its_measure() {
    for (d, n) in [(2, 10), (3, 6)] {
        let mut slid_total = 0;
        for seed in 0..3 {
            let (m0, region) = two_regions(d, n, seed, true);
            let before = region_measures(&m0, &region);
            for boundary in [Boundary::Slide, Boundary::Fixed] {
                let mut m = m0.clone();
                let o = SmoothOptions { method: Method::Optimal, boundary, sweeps: 6, ..Default::default() };
                optimal_checked(&mut m, &o);
                let mut slid = 0;
                for v in 0..m.n_vertices() {
                    let (p, q): (Vec<f64>, Vec<f64>) = if d == 2 {
                        (m0.point::<2>(v).to_vec(), m.point::<2>(v).to_vec())
                    } else {
                        (m0.point::<3>(v).to_vec(), m.point::<3>(v).to_vec())
                    };
                    if p[0] != 0.5 {
                        continue;
                    }
                    // On the interface, exactly, and on the box's sides it touches.
                    assert_eq!(q[0], 0.5, "d {d} seed {seed}: interface vertex {v} left it: {p:?} -> {q:?}");
                    for a in 1..d {
                        if p[a] == 0.0 || p[a] == 1.0 {
                            assert_eq!(q[a], p[a], "vertex {v} left the boundary: {p:?} -> {q:?}");
                        }
                    }
                    if m0.is_held(v) || boundary == Boundary::Fixed {
                        assert_eq!(p, q, "vertex {v} moved");
                    }
                    slid += (p != q) as usize;
                }
                let after = region_measures(&m, &region);
                for r in 0..2 {
                    assert!(
                        (after[r] - before[r]).abs() < 1e-13,
                        "d {d} region {r}: {} -> {}",
                        before[r],
                        after[r]
                    );
                }
                if boundary == Boundary::Slide {
                    slid_total += slid;
                }
                m.check_invariants().unwrap();
            }
        }
        assert!(slid_total >= 2 * n, "d {d}: {slid_total} interface vertices slid");
    }
    // One region: the same vertices move off the plane x = 1/2 (the checks above can fail).
    let (tagged, _) = two_regions(3, 6, 0, true);
    let tets: Vec<i64> =
        (0..tagged.n_cells()).flat_map(|c| tagged.cell(c).iter().map(|&u| u as i64)).collect();
    let (m0, _) =
        Mesh::build(3, tagged.coords().to_vec(), &[(CellKind::Tetra, &tets)], &BuildOptions::default())
            .unwrap();
    let mut m = m0.clone();
    let o = SmoothOptions { method: Method::Optimal, sweeps: 6, ..Default::default() };
    optimal(&mut m, &o, &mut |_: &SweepStats| true).unwrap();
    let off =
        (0..m.n_vertices()).filter(|&v| m0.point::<3>(v)[0] == 0.5 && m.point::<3>(v)[0] != 0.5).count();
    assert!(off > 5, "{off} vertices left x = 1/2 without the regions");
}

#[test]
fn regions_of_the_wrong_length_are_refused() {
    let (c, t) = square_triangles(3, 3);
    let opts = BuildOptions { regions: vec![0; 5], ..Default::default() };
    let e = Mesh::build(2, c, &[(CellKind::Triangle, &t)], &opts).unwrap_err();
    assert!(e.to_string().contains("cell regions"), "{e}");
}
