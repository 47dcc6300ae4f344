//! Per-vertex time of a boundary slide against an interior placement, as JSON lines:
//!
//! `cargo run --release --example bench_slide -- [REPEATS]`
//!
//! On a perturbed cube of Kuhn tetrahedra (`min-mean-ratio`): the median time of one
//! placement of an interior vertex (24 tets), of a facet vertex (12 tets, sliding in its
//! plane) and of a feature-edge vertex (6 tets, along its edge), with the median star size of
//! each; and on a perturbed square of triangles (`min-angle`), interior (6 triangles) against
//! a segment vertex (3 triangles, along its side). Certificates not re-verified (as in sweeps).

use std::time::Instant;

use qcsmooth_core::criteria::planar::slide::slide_vertex;
use qcsmooth_core::criteria::spatial::place::simplex_star_badness;
use qcsmooth_core::criteria::spatial::slide::slide_simplex_vertex;
use qcsmooth_core::criteria::spatial::{place_simplex_vertex_in, SpatialWorkspace};
use qcsmooth_core::criteria::{place_vertex_in, star_badness, PlaceOptions, PlaceWorkspace, Spec};
use qcsmooth_core::mesh::generate::{perturbed_cube, perturbed_square};
use qcsmooth_core::mesh::VertexKind;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let repeats: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(5);
    let opts = PlaceOptions::default();
    let m = perturbed_cube(1000, 0.25, 3);
    let s = Spec::parse(&[], &m).unwrap();
    let mut ws = SpatialWorkspace::<3>::default().without_certificate_checks();
    for kind in [VertexKind::Interior, VertexKind::Facet, VertexKind::FeatureEdge] {
        let (mut times, mut cells) = (Vec::new(), Vec::new());
        for v in (0..m.n_vertices()).filter(|&v| m.vertex_kind(v) == kind) {
            let tb = simplex_star_badness::<3>(&m, v, None, &s);
            let t = Instant::now();
            for _ in 0..repeats {
                if kind == VertexKind::Interior {
                    std::hint::black_box(
                        place_simplex_vertex_in::<3>(&m, v, &s, &opts, &mut ws, tb).unwrap(),
                    );
                } else {
                    std::hint::black_box(slide_simplex_vertex(&m, v, &s, &opts, tb, false).unwrap());
                }
            }
            times.push(t.elapsed().as_secs_f64() / repeats as f64);
            cells.push(m.cells_of(v).len() as f64);
        }
        println!(
            "{{\"bench\":\"slide\",\"mesh\":\"tet\",\"kind\":\"{}\",\"cells\":{:.0},\"median_us\":{:.2}}}",
            kind.name(),
            median(cells),
            median(times) * 1e6
        );
    }
    let m = perturbed_square(2500, 0.3, 3);
    let s = Spec::parse(&[], &m).unwrap();
    let mut ws = PlaceWorkspace::new().without_certificate_checks();
    for kind in [VertexKind::Interior, VertexKind::Segment] {
        let (mut times, mut cells) = (Vec::new(), Vec::new());
        for v in (0..m.n_vertices()).filter(|&v| m.vertex_kind(v) == kind) {
            let tb = star_badness(&m, v, None, &s);
            let t = Instant::now();
            for _ in 0..repeats {
                if kind == VertexKind::Interior {
                    std::hint::black_box(place_vertex_in(&m, v, &s, &opts, &mut ws, tb).unwrap());
                } else {
                    std::hint::black_box(slide_vertex(&m, v, &s, &opts, tb, false).unwrap());
                }
            }
            times.push(t.elapsed().as_secs_f64() / repeats as f64);
            cells.push(m.cells_of(v).len() as f64);
        }
        println!(
            "{{\"bench\":\"slide\",\"mesh\":\"tri\",\"kind\":\"{}\",\"cells\":{:.0},\"median_us\":{:.2}}}",
            kind.name(),
            median(cells),
            median(times) * 1e6
        );
    }
}
