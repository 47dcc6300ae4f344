//! Per-vertex time of a boundary slide against an interior placement, as JSON lines:
//!
//! `cargo run --release --example bench_slide -- [REPEATS]`
//!
//! On a perturbed cube of Kuhn tetrahedra (`min-mean-ratio`): the median time of one
//! placement of an interior vertex (24 tets), of a facet vertex (12 tets, sliding in its
//! plane) and of a feature-edge vertex (6 tets, along its edge), with the median star size of
//! each; and on a perturbed square of triangles (`min-angle`), interior (6 triangles) against
//! a segment vertex (3 triangles, along its side; its buffers reused as a sweep reuses them). Certificates not re-verified (as in sweeps).
//! Last, a curved boundary vertex under a surface tolerance of 0.1 ([`qcsmooth_core::criteria::curved`])
//! on the same meshes with one side (face) bulged, against the interior vertices of that mesh
//! and against the same star's program without the bound (like for like: the same star size,
//! built and solved as an interior vertex's program is; and the same with an interior
//! placement's acceptance test after the solve: the program's value at the vertex's position
//! and every cell's badness, with exact validity, at the optimum), from the input position
//! and from where 3 optimal sweeps under the tolerance put the vertex; all with their buffers
//! reused from vertex to vertex ([`CurvedWorkspace`], the programs), as a sweep reuses them.

use std::time::Instant;

use qcsmooth_core::criteria::curved::{
    place_curved_planar_in, place_curved_spatial_in, CurvedWorkspace, SurfaceBound,
};
use qcsmooth_core::criteria::planar::place::{solve_star_hinted_into, SupportHint};
use qcsmooth_core::criteria::planar::program::{cell_badness_moved, star_program_into, StarProgram};
use qcsmooth_core::criteria::planar::slide::{slide_vertex_in, SlideWorkspace};
use qcsmooth_core::criteria::spatial::pieces::as_powquad_into;
use qcsmooth_core::criteria::spatial::place::{simplex_star_badness, solve_options};
use qcsmooth_core::criteria::spatial::program::{
    simplex_star_families_into, simplex_star_program_into, SimplexProgram,
};
use qcsmooth_core::criteria::spatial::slide::slide_simplex_vertex;
use qcsmooth_core::criteria::spatial::{place_simplex_vertex_in, simplex_cell_badness, SpatialWorkspace};
use qcsmooth_core::criteria::{place_vertex_in, star_badness, PlaceOptions, PlaceWorkspace, Spec};
use qcsmooth_core::mesh::generate::{cube_tets, perturb, perturbed_cube, perturbed_square, square_triangles};
use qcsmooth_core::mesh::surface::InputSurface;
use qcsmooth_core::mesh::{BuildOptions, VertexKind};
use qcsmooth_core::options::{Boundary, Method, SmoothOptions};
use qcsmooth_core::qcp;
use qcsmooth_core::smooth::optimal::optimal;
use qcsmooth_core::smooth::SweepStats;
use qcsmooth_core::{CellKind, Mesh};

/// The unit square (d = 2, n×n cells) or cube (d = 3) with its top side (face) bulged by 0.1
/// at its middle, the interior perturbed.
fn bulged(d: usize, n: usize) -> Mesh {
    let (mut c, t, kind) = if d == 2 {
        let (c, t) = square_triangles(n, n);
        (c, t, CellKind::Triangle)
    } else {
        let (c, t) = cube_tets(n);
        (c, t, CellKind::Tetra)
    };
    for i in 0..c.len() / d {
        let p = &mut c[d * i..d * i + d];
        let bump: f64 = p[..d - 1].iter().map(|&x| 4.0 * x * (1.0 - x)).product();
        p[d - 1] += 0.1 * bump * p[d - 1];
    }
    let (mut m, _) = Mesh::build(d, c, &[(kind, &t)], &BuildOptions::default()).unwrap();
    perturb(&mut m, 0.25, 3);
    m
}

/// Median time and star size of interior placements and of curved placements (tolerance 0.1)
/// on a bulged mesh of dimension d, the curved ones against the same star's program without
/// the bound (built and solved as an interior vertex's is: the circle solver in 2D, the
/// dedicated solver of the volume-length programs in 3D, the general driver where it declines),
/// without and with an interior placement's acceptance test, from the input and from where 3
/// sweeps put them.
fn curved_rows(d: usize, repeats: usize, opts: &PlaceOptions) {
    let m0 = bulged(d, if d == 2 { 50 } else { 10 });
    let s = Spec::parse(&[], &m0).unwrap();
    let mut surface = InputSurface::new(&m0);
    // (The curved vertices' input facets found once, as a run finds them.)
    let curved: Vec<bool> =
        (0..m0.n_vertices()).map(|v| m0.is_boundary(v) && surface.curved(&m0, v)).collect();
    surface.cache_facets(&m0, &curved);
    let bound = SurfaceBound { surface: &surface, eps: 0.1 };
    let mut ws3 = SpatialWorkspace::<3>::default().without_certificate_checks();
    let mut ws2 = PlaceWorkspace::new().without_certificate_checks();
    let mesh_name = if d == 3 { "tet (bulged)" } else { "tri (bulged)" };
    let time = |f: &mut dyn FnMut()| {
        let t = Instant::now();
        for _ in 0..repeats {
            f();
        }
        t.elapsed().as_secs_f64() / repeats as f64
    };
    // Interior vertices.
    let (mut times, mut cells) = (Vec::new(), Vec::new());
    for v in (0..m0.n_vertices()).filter(|&v| !m0.is_boundary(v)) {
        let m = &m0;
        times.push(if d == 3 {
            let tb = simplex_star_badness::<3>(m, v, None, &s);
            time(&mut || {
                std::hint::black_box(place_simplex_vertex_in::<3>(m, v, &s, opts, &mut ws3, tb).unwrap());
            })
        } else {
            let tb = star_badness(m, v, None, &s);
            time(&mut || {
                std::hint::black_box(place_vertex_in(m, v, &s, opts, &mut ws2, tb).unwrap());
            })
        });
        cells.push(m.cells_of(v).len() as f64);
    }
    println!(
        "{{\"bench\":\"slide\",\"mesh\":\"{mesh_name}\",\"kind\":\"interior\",\"cells\":{:.0},\"median_us\":{:.2}}}",
        median(cells),
        median(times) * 1e6
    );
    // Curved vertices, from the input and from where 3 optimal sweeps under the tolerance put
    // them (most then sit on their bound).
    let mut run = m0.clone();
    let o = SmoothOptions {
        method: Method::Optimal,
        boundary: Boundary::Slide,
        surface_tolerance: Some(0.1),
        sweeps: 3,
        threads: 1,
        ..Default::default()
    };
    optimal(&mut run, &o, &mut |_: &SweepStats| true).unwrap();
    let (mut pq, mut pq_ws, mut qws) =
        (Vec::new(), qcp::powquad::PowQuadWorkspace::default(), qcp::Workspace::new());
    let mut sol = qcp::Solution::empty([0.0; 3]);
    let mut sol2 = qcp::Solution::empty([0.0; 2]);
    // (Buffers reused from vertex to vertex, as a sweep reuses them.)
    let mut cws = CurvedWorkspace::default();
    let (mut prog3, mut prog2) = (SimplexProgram::<3>::default(), StarProgram::default());
    for (state, m) in [("from the input", &m0), ("after 3 sweeps", &run)] {
        let (mut times, mut same, mut ratio, mut cells) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let (mut same_placed, mut ratio_placed) = (Vec::new(), Vec::new());
        let (mut warm, mut same_warm, mut ratio_warm) = (Vec::new(), Vec::new(), Vec::new());
        for v in (0..m.n_vertices()).filter(|&v| m.is_boundary(v) && surface.curved(m, v)) {
            let (tc, tf, ta) = if d == 3 {
                let tb = simplex_star_badness::<3>(m, v, None, &s);
                let tc = time(&mut || {
                    let p = place_curved_spatial_in(m, &bound, v, &s, opts, tb, false, &mut [0; 2], &mut cws)
                        .unwrap();
                    cws.recycle(std::hint::black_box(p).cell_badness);
                });
                // Warm-started from the support of a first placement, as a sweep's visit is
                // from the vertex's last one (here the star has not changed since).
                let mut h0 = [0u64; 2];
                let p =
                    place_curved_spatial_in(m, &bound, v, &s, opts, tb, false, &mut h0, &mut cws).unwrap();
                cws.recycle(p.cell_badness);
                let tw = time(&mut || {
                    let mut h = h0;
                    let p =
                        place_curved_spatial_in(m, &bound, v, &s, opts, tb, false, &mut h, &mut cws).unwrap();
                    cws.recycle(std::hint::black_box(p).cell_badness);
                });
                let mut unbounded = |accept: bool, hint: &[qcp::powquad::Member]| {
                    // As an interior placement of a sweep builds and solves its program: the
                    // dedicated solver of the volume-length programs (cold, or from `hint`) on
                    // families built from the star directly, the general driver on the pieces
                    // when it declines.
                    let direct = simplex_star_families_into(m, v, &s, &mut prog3, &mut pq) && !pq.is_empty();
                    if !direct {
                        simplex_star_program_into(m, v, &s, &mut prog3);
                    }
                    let x0 = [0.0; 3];
                    let dedicated = (direct || as_powquad_into(&prog3.pieces, &mut pq))
                        && qcp::powquad::solve_powquad_into(
                            &mut pq_ws,
                            &pq,
                            &prog3.kernel,
                            x0,
                            hint,
                            &mut sol,
                        );
                    if !dedicated && direct {
                        simplex_star_program_into(m, v, &s, &mut prog3);
                    }
                    let prog = &prog3;
                    if !dedicated {
                        let so = solve_options(prog, opts.seed);
                        qcp::solve_into(&mut qws, &prog.pieces, &prog.kernel, x0, &so, &mut sol);
                    }
                    if accept {
                        // An interior placement's acceptance test (as if the vertex moved).
                        let mut t = if direct && dedicated {
                            pq.iter().map(|f| qcp::Family::value(f, &x0)).fold(prog.floor, f64::max)
                        } else {
                            prog.objective(&x0)
                        };
                        let cand = prog.to_global(&sol.x);
                        for &c in m.cells_of(v) {
                            t = t.max(simplex_cell_badness::<3>(m, c as usize, &s, Some((v, cand))));
                        }
                        std::hint::black_box(t);
                    }
                    std::hint::black_box(&sol);
                    qcp::powquad::Hint::of_support(&sol.basis, &sol.active_halfspaces)
                };
                let tf = time(&mut || {
                    unbounded(false, &[]);
                });
                let ta = time(&mut || {
                    unbounded(true, &[]);
                });
                // The interior placement warm-started from its own support.
                let own = unbounded(false, &[]);
                let taw = time(&mut || {
                    unbounded(true, own.members());
                });
                warm.push(tw);
                same_warm.push(taw);
                ratio_warm.push(tw / taw);
                (tc, tf, ta)
            } else {
                let tb = star_badness(m, v, None, &s);
                let tc = time(&mut || {
                    let p = place_curved_planar_in(m, &bound, v, &s, opts, tb, false, &mut [0; 2], &mut cws)
                        .unwrap();
                    cws.recycle(std::hint::black_box(p).cell_badness);
                });
                // Warm-started from the support of a first placement, as a sweep's visit is.
                let mut h0 = [0u64; 2];
                let p = place_curved_planar_in(m, &bound, v, &s, opts, tb, false, &mut h0, &mut cws).unwrap();
                cws.recycle(p.cell_badness);
                let tw = time(&mut || {
                    let mut h = h0;
                    let p =
                        place_curved_planar_in(m, &bound, v, &s, opts, tb, false, &mut h, &mut cws).unwrap();
                    cws.recycle(std::hint::black_box(p).cell_badness);
                });
                let mut unbounded = |accept: bool, hint: &mut SupportHint| {
                    star_program_into(m, v, &s, &mut prog2).unwrap();
                    solve_star_hinted_into(&prog2, opts, hint, &mut sol2);
                    if accept {
                        // An interior placement's acceptance test (as if the vertex moved).
                        let mut t = prog2.objective(&[0.0, 0.0]);
                        let cand = prog2.to_global(&sol2.x);
                        for &c in m.cells_of(v) {
                            t = t.max(cell_badness_moved(m, c as usize, v, cand, &s));
                        }
                        std::hint::black_box(t);
                    }
                    std::hint::black_box(&sol2);
                };
                let tf = time(&mut || unbounded(false, &mut SupportHint::default()));
                let ta = time(&mut || unbounded(true, &mut SupportHint::default()));
                // The interior placement warm-started from its own support.
                let mut own = SupportHint::default();
                unbounded(false, &mut own);
                let taw = time(&mut || unbounded(true, &mut own.clone()));
                warm.push(tw);
                same_warm.push(taw);
                ratio_warm.push(tw / taw);
                (tc, tf, ta)
            };
            times.push(tc);
            same.push(tf);
            ratio.push(tc / tf);
            same_placed.push(ta);
            ratio_placed.push(tc / ta);
            cells.push(m.cells_of(v).len() as f64);
        }
        let warm_fields = if warm.is_empty() {
            String::new()
        } else {
            format!(
                ",\"warm_us\":{:.2},\"same_star_warm_placement_us\":{:.2},\"median_ratio_warm\":{:.2}",
                median(warm) * 1e6,
                median(same_warm) * 1e6,
                median(ratio_warm)
            )
        };
        println!(
            "{{\"bench\":\"slide\",\"mesh\":\"{mesh_name}\",\"kind\":\"curved, tolerance 0.1, {state}\",\"cells\":{:.0},\"median_us\":{:.2},\"same_star_unbounded_us\":{:.2},\"median_ratio\":{:.2},\"same_star_placement_us\":{:.2},\"median_ratio_placement\":{:.2}{warm_fields}}}",
            median(cells),
            median(times) * 1e6,
            median(same) * 1e6,
            median(ratio),
            median(same_placed) * 1e6,
            median(ratio_placed)
        );
    }
}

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
    let mut sws = SlideWorkspace::default();
    for kind in [VertexKind::Interior, VertexKind::Segment] {
        let (mut times, mut cells) = (Vec::new(), Vec::new());
        for v in (0..m.n_vertices()).filter(|&v| m.vertex_kind(v) == kind) {
            let tb = star_badness(&m, v, None, &s);
            let t = Instant::now();
            for _ in 0..repeats {
                if kind == VertexKind::Interior {
                    std::hint::black_box(place_vertex_in(&m, v, &s, &opts, &mut ws, tb).unwrap());
                } else {
                    std::hint::black_box(slide_vertex_in(&m, v, &s, &opts, tb, false, &mut sws).unwrap());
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
    curved_rows(3, repeats, &opts);
    curved_rows(2, repeats, &opts);
}
