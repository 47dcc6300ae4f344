//! `Mesh::build` and `PlaneFrame::detect` on arbitrary input: they return a mesh that passes
//! `check_invariants`, or a one-line error; they never panic.

use proptest::prelude::*;
use qcsmooth_core::mesh::frame::PlaneFrame;
use qcsmooth_core::mesh::{BuildOptions, CellKind, Mesh};

fn coord() -> impl Strategy<Value = f64> {
    prop_oneof![
        8 => -3.0f64..3.0,
        1 => Just(0.0),
        1 => Just(1.0),
        1 => prop_oneof![Just(f64::NAN), Just(f64::INFINITY), Just(-f64::INFINITY), Just(1e300), Just(-1e-300)],
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, rng_seed: proptest::test_runner::RngSeed::Fixed(7), ..ProptestConfig::default() })]

    #[test]
    fn build_never_panics_and_results_hold_invariants(
        dim in 2usize..4,
        coords in proptest::collection::vec(coord(), 0..40),
        conn in proptest::collection::vec(-2i64..14, 0..48),
        kind in 0u8..3,
        allow_inverted in any::<bool>(),
        fixed in proptest::collection::vec(0usize..20, 0..4),
    ) {
        let kind = [CellKind::Triangle, CellKind::Quad, CellKind::Tetra][kind as usize];
        let n = conn.len() / kind.n_nodes() * kind.n_nodes();
        let opts = BuildOptions { allow_inverted, fixed, ..Default::default() };
        match Mesh::build(dim, coords, &[(kind, &conn[..n])], &opts) {
            Ok((m, d)) => {
                m.check_invariants().map_err(TestCaseError::fail)?;
                prop_assert!(allow_inverted || d.inverted.is_empty());
            }
            Err(e) => {
                let msg = e.to_string();
                prop_assert!(!msg.is_empty() && !msg.contains('\n'), "not a one-line error: {msg:?}");
            }
        }
    }

    #[test]
    fn plane_detection_never_panics(coords in proptest::collection::vec(coord(), 0..30)) {
        let n = coords.len() / 3 * 3;
        if let Ok(f) = PlaneFrame::detect(&coords[..n]) {
            let p = f.to_plane(&coords[..n]);
            prop_assert_eq!(p.len(), n / 3 * 2);
            prop_assert_eq!(f.to_space(&p, &coords[..n]), coords[..n].to_vec());
        }
    }
}
