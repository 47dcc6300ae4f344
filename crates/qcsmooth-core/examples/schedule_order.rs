//! Diagnostic: worst-first, increasing-id and the drivers' sweep order (a worst-first head,
//! then by id) of optimal placement.
#[path = "../tests/criteria_common/mod.rs"]
mod criteria_common;
use criteria_common::{jittered_grid, Rng};
use qcsmooth_core::criteria::{cell_badness, place_vertex, star_badness, Spec};
use qcsmooth_core::smooth::schedule::sweep_order_of;
use qcsmooth_core::Mesh;

fn worst(m: &Mesh, s: &Spec) -> f64 {
    s.report((0..m.n_cells()).map(|c| cell_badness(m, c, s)).fold(f64::NEG_INFINITY, f64::max))
}

/// Visiting orders.
#[derive(Clone, Copy, PartialEq)]
enum Order {
    WorstFirst,
    Id,
    Sweep,
}

fn run(mut m: Mesh, s: &Spec, order_kind: Order, sweeps: usize) -> Vec<f64> {
    let mut out = Vec::new();
    for _ in 0..sweeps {
        let mut order: Vec<usize> = (0..m.n_vertices()).filter(|&v| !m.is_fixed(v)).collect();
        let sc: Vec<(usize, f64)> = order.iter().map(|&v| (v, star_badness(&m, v, None, s))).collect();
        match order_kind {
            Order::WorstFirst => {
                let mut sc = sc;
                sc.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
                order = sc.into_iter().map(|p| p.0).collect();
            }
            Order::Sweep => order = sweep_order_of(sc),
            Order::Id => {}
        }
        for v in order {
            let p = place_vertex(&m, v, s, 1).unwrap();
            if p.status.moved() {
                m.set_point(v, [p.x[0], p.x[1]]);
            }
        }
        out.push(worst(&m, s));
    }
    out
}

fn main() {
    for crit in ["min-angle", "max-aspect-ratio", "min-area-length-ratio", "max-edge"] {
        for seed in 1..5 {
            let mut rng = Rng(seed);
            let m = jittered_grid(&mut rng, 10, 0.35);
            let s = Spec::parse(&[(crit.to_string(), 1.0)], &m).unwrap();
            let a = run(m.clone(), &s, Order::WorstFirst, 20);
            let b = run(m.clone(), &s, Order::Id, 20);
            let c = run(m.clone(), &s, Order::Sweep, 20);
            println!(
                "{crit:22} seed {seed}: before {:.4}  worst-first s3 {:.4} s10 {:.4} s20 {:.4} | id-order s3 {:.4} s10 {:.4} s20 {:.4} | sweep order s3 {:.4} s10 {:.4} s20 {:.4}",
                worst(&m, &s), a[2], a[9], a[19], b[2], b[9], b[19], c[2], c[9], c[19]
            );
        }
    }
}
