//! `min-total-edge-length` (the kernel-constrained Weber problem) on meshes: the placement is
//! the optimum over the star's kernel (checked against sampling of the kernel, independent of
//! the solver), its certificate holds, and sweeps never raise the total edge length.

use qcsmooth_core::criteria::weber::{place_weber_vertex, total_edge_length, vertex_edge_sum};
use qcsmooth_core::criteria::Spec;
use qcsmooth_core::mesh::generate::{perturbed_cube, perturbed_square};
use qcsmooth_core::mesh::validity::{cell_validity, cell_validity_moved, Validity};
use qcsmooth_core::options::{Method, SmoothOptions};
use qcsmooth_core::smooth::smooth;
use qcsmooth_core::Mesh;

fn spec(m: &Mesh) -> Spec {
    Spec::parse(&[("min-total-edge-length".to_string(), 1.0)], m).unwrap()
}

/// Where the margin is far from binding, the optimum is at least as good as every sampled
/// valid position of the star whose cells keep a clearance (dense sampling about the vertex).
fn check_against_sampling<const D: usize>(m: &Mesh, seed: u64) {
    let s = spec(m);
    let mut rng = qcsmooth_core::geom::SplitMix64(seed);
    let mut checked = 0;
    for v in (0..m.n_vertices()).filter(|&v| !m.is_fixed(v) && !m.is_boundary(v)).take(25) {
        let p = place_weber_vertex(m, v, &s).unwrap();
        assert!(p.verified, "vertex {v} not certified");
        assert!(p.lower_bound <= vertex_edge_sum(m, v, &p.x_opt) + 1e-12);
        let opt = vertex_edge_sum(m, v, &p.x_opt);
        let h = m.mean_edge_length(v);
        let here: [f64; D] = m.point(v);
        for _ in 0..400 {
            let y: Vec<f64> = (0..D).map(|k| here[k] + h * rng.uniform(-0.6, 0.6)).collect();
            let valid =
                m.cells_of(v).iter().all(|&c| cell_validity_moved(m, c as usize, v, &y) == Validity::Valid);
            if valid {
                // The kernel is shrunk by 1e-3 h: a valid sample may beat the shrunk optimum
                // by at most that much per edge.
                let slack = 1e-3 * h * m.neighbors(v).len() as f64;
                assert!(vertex_edge_sum(m, v, &y) >= opt - slack, "vertex {v}");
            }
        }
        if p.moved {
            assert!(p.after < p.before);
            assert!(m
                .cells_of(v)
                .iter()
                .all(|&c| cell_validity_moved(m, c as usize, v, &p.x) == Validity::Valid));
        }
        checked += 1;
    }
    assert!(checked > 10);
}

#[test]
fn planar_placement_is_optimal_and_certified() {
    check_against_sampling::<2>(&perturbed_square(200, 0.3, 3), 11);
}

#[test]
fn tetrahedral_placement_is_optimal_and_certified() {
    check_against_sampling::<3>(&perturbed_cube(300, 0.3, 5), 12);
}

fn run(m: &mut Mesh, method: Method, sweeps: usize) -> qcsmooth_core::smooth::SmoothReport {
    let o = SmoothOptions {
        method,
        criterion: vec![("min-total-edge-length".to_string(), 1.0)],
        sweeps,
        ..Default::default()
    };
    smooth(m, &o, &mut |_| true).unwrap()
}

#[test]
fn sweeps_never_raise_the_total_edge_length_and_keep_cells_valid() {
    for mut m in [perturbed_square(300, 0.35, 7), perturbed_cube(300, 0.3, 8)] {
        let t0 = total_edge_length(&m);
        let mut last = t0;
        for _ in 0..4 {
            run(&mut m, Method::Optimal, 1);
            let t = total_edge_length(&m);
            assert!(t <= last, "{t} > {last}");
            last = t;
            assert!((0..m.n_cells()).all(|c| cell_validity(&m, c) == Validity::Valid));
        }
        assert!(last < t0);
    }
}

#[test]
fn report_is_the_total_relative_to_the_start_and_deterministic() {
    let m0 = perturbed_square(200, 0.3, 9);
    let (mut a, mut b) = (m0.clone(), m0.clone());
    let ra = run(&mut a, Method::Combined, 5);
    let rb = run(&mut b, Method::Combined, 5);
    assert_eq!(a.coords(), b.coords());
    assert_eq!(ra, rb);
    assert_eq!(ra.worst_before, 1.0);
    let last = ra.sweeps.last().unwrap().worst;
    assert!((last - total_edge_length(&a) / total_edge_length(&m0)).abs() < 1e-15);
    assert!(last < 1.0);
    assert_eq!(ra.local, 0);
}

#[test]
fn mixing_is_refused() {
    let m = perturbed_square(50, 0.2, 1);
    let e = Spec::parse(&[("min-total-edge-length".to_string(), 1.0), ("min-angle".to_string(), 1.0)], &m)
        .unwrap_err()
        .to_string();
    assert!(e.contains("cannot be mixed"), "{e}");
}

/// The entry points of the max-type programs refuse the sum instead of solving a program it
/// is not (the max of per-cell edge sums), with a message naming the Weber placement.
#[test]
fn max_type_entry_points_refuse_the_sum() {
    use qcsmooth_core::criteria::spatial::place::place_simplex_vertex;
    use qcsmooth_core::criteria::{place_vertex, PlaceOptions};
    let m2 = perturbed_square(50, 0.2, 1);
    let v2 = (0..m2.n_vertices()).find(|&v| !m2.is_boundary(v)).unwrap();
    let e = place_vertex(&m2, v2, &spec(&m2), 1).unwrap_err().to_string();
    assert!(e.contains("place_weber_vertex"), "{e}");
    let m3 = perturbed_cube(100, 0.2, 1);
    let v3 = (0..m3.n_vertices()).find(|&v| !m3.is_boundary(v)).unwrap();
    let e = place_simplex_vertex::<3>(&m3, v3, &spec(&m3), &PlaceOptions::default()).unwrap_err().to_string();
    assert!(e.contains("place_weber_vertex"), "{e}");
    // (the Weber placement itself takes both)
    assert!(place_weber_vertex(&m2, v2, &spec(&m2)).is_ok());
    assert!(place_weber_vertex(&m3, v3, &spec(&m3)).is_ok());
}
