//! What the sweep tests check after every optimal run.

use qcsmooth_core::mesh::validity::{cell_validity, Validity};
use qcsmooth_core::options::SmoothOptions;
use qcsmooth_core::smooth::optimal::optimal;
use qcsmooth_core::smooth::SweepStats;
use qcsmooth_core::Mesh;

/// Runs the optimal driver on `m` with `o` and asserts the drivers' guarantees: the mesh's worst
/// never drops from one sweep to the next, and every cell is valid at the end. Returns the
/// worst after each sweep.
pub fn optimal_checked(m: &mut Mesh, o: &SmoothOptions) -> Vec<f64> {
    let mut worst = Vec::new();
    optimal(m, o, &mut |s: &SweepStats| {
        worst.push(s.worst);
        true
    })
    .unwrap();
    for w in worst.windows(2) {
        assert!(w[1] >= w[0], "worst dropped: {worst:?}");
    }
    for c in 0..m.n_cells() {
        assert_eq!(cell_validity(m, c), Validity::Valid, "cell {c}");
    }
    worst
}
