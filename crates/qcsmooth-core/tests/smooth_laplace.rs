//! Properties of the Laplacian baselines on random valid meshes of every kind.

use proptest::prelude::*;
use qcsmooth_core::mesh::generate::{cube_tets, perturb, square_mixed, square_quads, square_triangles};
use qcsmooth_core::mesh::{BuildOptions, CellKind, Mesh};
use qcsmooth_core::options::{Method, SmoothOptions};
use qcsmooth_core::quality::{cell_measure, score, Measure};
use qcsmooth_core::smooth::{smooth, SweepStats};

fn mesh_of(kind: u8, n: usize, amount: f64, seed: u64) -> Mesh {
    let o = BuildOptions::default();
    let mut m = match kind {
        0 => {
            let (c, t) = square_triangles(n, n);
            Mesh::build(2, c, &[(CellKind::Triangle, &t)], &o).unwrap().0
        }
        1 => {
            let (c, q) = square_quads(n, n);
            Mesh::build(2, c, &[(CellKind::Quad, &q)], &o).unwrap().0
        }
        2 => {
            let (c, t, q) = square_mixed(n, n);
            Mesh::build(2, c, &[(CellKind::Triangle, &t), (CellKind::Quad, &q)], &o).unwrap().0
        }
        _ => {
            let (c, t) = cube_tets(n.min(5));
            Mesh::build(3, c, &[(CellKind::Tetra, &t)], &o).unwrap().0
        }
    };
    perturb(&mut m, amount, seed);
    m.check_invariants().unwrap();
    m
}

/// Worst score (higher is better) over the judged cells.
fn worst_score(m: &Mesh, meas: Measure) -> f64 {
    (0..m.n_cells())
        .filter(|&c| !m.is_frozen_cell(c))
        .filter_map(|c| cell_measure(m, c, meas))
        .map(|v| score(meas, v))
        .fold(f64::INFINITY, f64::min)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, rng_seed: proptest::test_runner::RngSeed::Fixed(20261212), ..ProptestConfig::default() })]

    /// Smart Laplacian never creates an inverted or degenerate element, and the mesh's worst
    /// quality under the judged measure never drops from sweep to sweep.
    #[test]
    fn smart_laplace_never_inverts_and_worst_never_drops(kind in 0u8..4, n in 3usize..9, amount in 0.05f64..0.6, seed in any::<u64>()) {
        let mut m = mesh_of(kind, n, amount, seed);
        let meas = Measure::default_for_dim(m.dim());
        let before = worst_score(&m, meas);
        let opts = SmoothOptions { method: Method::SmartLaplace, sweeps: 6, tol: 0.0, ..SmoothOptions::default() };
        let mut snapshots: Vec<f64> = Vec::new();
        let mut cb = |s: &SweepStats| { snapshots.push(s.worst); true };
        smooth(&mut m, &opts, &mut cb).unwrap();
        m.check_invariants().map_err(TestCaseError::fail)?;
        let after = worst_score(&m, meas);
        prop_assert!(after >= before, "worst dropped: {} -> {}", before, after);
        for w in snapshots.windows(2) {
            let (a, b) = (score(meas, w[0]), score(meas, w[1]));
            prop_assert!(b >= a, "worst dropped between sweeps: {} -> {}", w[0], w[1]);
        }
    }

    /// Same input, same options: bit-identical output, for both baselines.
    #[test]
    fn laplace_methods_are_deterministic(kind in 0u8..4, seed in any::<u64>()) {
        for method in [Method::Laplace, Method::SmartLaplace] {
            let opts = SmoothOptions { method, sweeps: 3, ..SmoothOptions::default() };
            let mut a = mesh_of(kind, 5, 0.4, seed);
            let mut b = a.clone();
            smooth(&mut a, &opts, &mut |_| true).unwrap();
            smooth(&mut b, &opts, &mut |_| true).unwrap();
            prop_assert_eq!(a.coords(), b.coords());
        }
    }
}

#[test]
fn laplace_moves_interior_vertex_to_centroid_and_keeps_boundary() {
    let (c, t) = square_triangles(2, 2);
    let (mut m, _) =
        Mesh::build(2, c.clone(), &[(CellKind::Triangle, &t)], &BuildOptions::default()).unwrap();
    m.coords_mut()[8] = 0.3;
    m.coords_mut()[9] = 0.6;
    let opts = SmoothOptions { method: Method::Laplace, sweeps: 1, ..SmoothOptions::default() };
    smooth(&mut m, &opts, &mut |_| true).unwrap();
    // The centroid of vertex 4's edge neighbours, computed independently from the input.
    let nb = m.neighbors(4).to_vec();
    let cx: f64 = nb.iter().map(|&u| c[2 * u as usize]).sum::<f64>() / nb.len() as f64;
    let cy: f64 = nb.iter().map(|&u| c[2 * u as usize + 1]).sum::<f64>() / nb.len() as f64;
    assert!((m.coords()[8] - cx).abs() < 1e-15 && (m.coords()[9] - cy).abs() < 1e-15);
    for v in 0..9 {
        if v != 4 {
            assert_eq!(&m.coords()[2 * v..2 * v + 2], &c[2 * v..2 * v + 2]);
        }
    }
}

#[test]
fn plain_laplace_can_invert_but_smart_laplace_refuses() {
    // A fan around vertex 0 (at the origin) whose link is non-convex: the centroid of the
    // link, (0.398, -0.498), lies outside the star's kernel.
    let link = [[1.82, 0.02], [0.03, 0.25], [-0.23, 0.08], [-0.21, -1.16], [0.15, -1.88], [0.83, -0.3]];
    let mut c = vec![0.0, 0.0];
    for p in link {
        c.extend_from_slice(&p);
    }
    let mut t = Vec::new();
    for i in 0..6 {
        t.extend_from_slice(&[0, 1 + i as i64, 1 + ((i + 1) % 6) as i64]);
    }
    let (m0, _) = Mesh::build(2, c, &[(CellKind::Triangle, &t)], &BuildOptions::default()).unwrap();
    m0.check_invariants().unwrap();
    let mut lap = m0.clone();
    smooth(
        &mut lap,
        &SmoothOptions { method: Method::Laplace, sweeps: 1, ..Default::default() },
        &mut |_| true,
    )
    .unwrap();
    assert!(lap.check_invariants().is_err(), "the centroid inverts an element of this star");
    let mut smart = m0.clone();
    smooth(
        &mut smart,
        &SmoothOptions { method: Method::SmartLaplace, sweeps: 3, ..Default::default() },
        &mut |_| true,
    )
    .unwrap();
    smart.check_invariants().unwrap();
}

#[test]
fn interrupt_stops_with_error() {
    let mut m = mesh_of(0, 6, 0.3, 3);
    let opts = SmoothOptions { method: Method::SmartLaplace, sweeps: 5, ..Default::default() };
    let err = smooth(&mut m, &opts, &mut |_| false).unwrap_err();
    assert_eq!(err, qcsmooth_core::Error::Interrupted);
}
