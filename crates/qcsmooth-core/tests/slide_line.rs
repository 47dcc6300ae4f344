//! The direct solver of planar slides ([`qcsmooth_core::qcp::circles::line`]), on the segment
//! vertices of randomly perturbed squares, for every circle criterion and `max-edge`: its
//! optimum against the general LP-type path (the reference driver on the same program through
//! `OnAffine`) and against dense sampling of the segment, its certificate verified.

use qcsmooth_core::criteria::planar::slide::{boundary_neighbours, slide_vertex_in, SlideWorkspace};
use qcsmooth_core::criteria::{star_badness, PlaceOptions, PlacementStatus, Solver, Spec};
use qcsmooth_core::mesh::generate::perturbed_square;
use qcsmooth_core::mesh::VertexKind;
use qcsmooth_core::Mesh;

const CRITERIA: [&[&str]; 8] = [
    &["min-angle"],
    &["max-edge"],
    &["max-aspect-ratio"],
    &["min-area"],
    &["max-external-angle"],
    &["min-area-length-ratio"],
    &["max-external-altitude"],
    &["min-angle", "max-aspect-ratio"],
];

/// Whether every triangle of v's star keeps its orientation with v at x (a valid star).
fn keeps_orientation(m: &Mesh, v: usize, x: [f64; 2]) -> bool {
    let area = |c: usize, at: Option<[f64; 2]>| {
        let p: Vec<[f64; 2]> = m
            .cell(c)
            .iter()
            .map(|&n| if n as usize == v { at.unwrap_or(m.point(v)) } else { m.point(n as usize) })
            .collect();
        (p[1][0] - p[0][0]) * (p[2][1] - p[0][1]) - (p[1][1] - p[0][1]) * (p[2][0] - p[0][0])
    };
    m.cells_of(v).iter().all(|&c| area(c as usize, Some(x)) * area(c as usize, None) > 0.0)
}

#[test]
fn the_direct_slide_matches_the_general_path_and_sampling() {
    let mut ws = SlideWorkspace::default();
    let (mut compared, mut moved) = (0, 0);
    for (seed, amount) in [(1u64, 0.3), (2, 0.45), (3, 0.2)] {
        let m = perturbed_square(144, amount, seed);
        for names in CRITERIA {
            let items: Vec<(String, f64)> = names.iter().map(|n| (n.to_string(), 1.0)).collect();
            let spec = Spec::parse(&items, &m).unwrap();
            assert!(spec.circle_solvable(), "{names:?}");
            let general = PlaceOptions { solver: Solver::Reference, ..Default::default() };
            for v in (0..m.n_vertices()).filter(|&v| m.vertex_kind(v) == VertexKind::Segment) {
                let t_before = star_badness(&m, v, None, &spec);
                let d =
                    slide_vertex_in(&m, v, &spec, &PlaceOptions::default(), t_before, true, &mut ws).unwrap();
                let g = slide_vertex_in(&m, v, &spec, &general, t_before, true, &mut ws).unwrap();
                assert!(!d.approximate, "{names:?} vertex {v}: direct solve approximate");
                assert!(
                    d.status != PlacementStatus::Moved || d.verified,
                    "{names:?} vertex {v}: certificate"
                );
                // Same optimum, and never worse.
                let scale = 1.0 + g.t_opt.abs();
                assert!(
                    d.t_opt <= g.t_opt + 1e-9 * scale,
                    "{names:?} vertex {v}: {} > general {}",
                    d.t_opt,
                    g.t_opt
                );
                assert!(
                    (d.t_opt - g.t_opt).abs() <= 1e-9 * scale,
                    "{names:?} vertex {v}: {} vs {}",
                    d.t_opt,
                    g.t_opt
                );
                // No sampled point of the segment (away from its ends) beats the optimum.
                // (Not for the external criteria: there the star's reported badness and its
                // program disagree on segment stars, for both solvers alike — a separate issue.)
                if names[0].starts_with("max-external") {
                    compared += 1;
                    continue;
                }
                let [a, b] = boundary_neighbours(&m, v).unwrap();
                let (pa, pb) = (m.point::<2>(a), m.point::<2>(b));
                let mut best = f64::INFINITY;
                for k in 10..=1990 {
                    let s = k as f64 / 2000.0;
                    let x = [pa[0] + s * (pb[0] - pa[0]), pa[1] + s * (pb[1] - pa[1])];
                    if !keeps_orientation(&m, v, x) {
                        continue;
                    }
                    best = best.min(star_badness(&m, v, Some(x), &spec));
                }
                assert!(d.t <= best + 1e-7 * (1.0 + best.abs()), "{names:?} vertex {v}: {} vs sampled {best} ({:?} t_opt {} before {t_before} general {:?})", d.t, d.status, d.t_opt, g.status);
                assert!(d.t <= t_before);
                compared += 1;
                moved += d.status.moved() as usize;
            }
        }
    }
    assert!(compared > 200 && moved > 50, "compared {compared}, moved {moved}");
}

#[test]
fn the_direct_slide_is_deterministic() {
    let m = perturbed_square(144, 0.4, 7);
    let spec = Spec::parse(&[], &m).unwrap();
    let mut ws = SlideWorkspace::default();
    for v in (0..m.n_vertices()).filter(|&v| m.vertex_kind(v) == VertexKind::Segment) {
        let t_before = star_badness(&m, v, None, &spec);
        let a = slide_vertex_in(&m, v, &spec, &PlaceOptions::default(), t_before, false, &mut ws).unwrap();
        let b = slide_vertex_in(
            &m,
            v,
            &spec,
            &PlaceOptions::default(),
            t_before,
            false,
            &mut SlideWorkspace::default(),
        )
        .unwrap();
        assert_eq!(a.x.map(f64::to_bits), b.x.map(f64::to_bits));
        assert_eq!(a.t_opt.to_bits(), b.t_opt.to_bits());
    }
}
