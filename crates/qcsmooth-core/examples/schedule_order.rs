//! Diagnostic: worst-first versus increasing-id visiting order of optimal placement.
#[path = "../tests/criteria_common/mod.rs"]
mod criteria_common;
use criteria_common::{jittered_grid, Rng};
use qcsmooth_core::criteria::{cell_badness, place_vertex, star_badness, Spec};
use qcsmooth_core::Mesh;

fn worst(m: &Mesh, s: &Spec) -> f64 {
    s.report((0..m.n_cells()).map(|c| cell_badness(m, c, s)).fold(f64::NEG_INFINITY, f64::max))
}

fn run(mut m: Mesh, s: &Spec, worst_first: bool, sweeps: usize) -> Vec<f64> {
    let mut out = Vec::new();
    for _ in 0..sweeps {
        let mut order: Vec<usize> = (0..m.n_vertices()).filter(|&v| !m.is_fixed(v)).collect();
        if worst_first {
            let mut sc: Vec<(usize, f64)> =
                order.iter().map(|&v| (v, star_badness(&m, v, None, s))).collect();
            sc.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
            order = sc.into_iter().map(|p| p.0).collect();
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
            let a = run(m.clone(), &s, true, 20);
            let b = run(m.clone(), &s, false, 20);
            println!("{crit:22} seed {seed}: before {:.4}  worst-first s3 {:.4} s10 {:.4} s20 {:.4} | id-order s3 {:.4} s10 {:.4} s20 {:.4}", worst(&m, &s), a[2], a[9], a[19], b[2], b[9], b[19]);
        }
    }
}
