//! One placement of every free vertex of the icosahedral-20 stars of `bench_place_tet` (its
//! sweep placement with the star's current worst), for instruction counts:
//!
//! `valgrind --tool=callgrind target/release/examples/count_place_tet [CRITERION] [STARS]`
//!
//! (default `min-dihedral`, the 60 stars of `bench_place_tet`; `cube-24` for its cube's 216
//! interior vertices). Prints the sum of the placements' final badness, a check that two
//! builds placed alike.

use qcsmooth_core::criteria::planar::place::{PlaceOptions, Solver};
use qcsmooth_core::criteria::spatial::place::simplex_star_badness;
use qcsmooth_core::criteria::spatial::{place_simplex_vertex_in, SpatialWorkspace};
use qcsmooth_core::criteria::{Criterion, Spec};
use qcsmooth_core::mesh::generate::{icosahedral_star, perturbed_cube};
use qcsmooth_core::Mesh;

fn main() {
    let name = std::env::args().nth(1).unwrap_or_else(|| "min-dihedral".into());
    let stars = std::env::args().nth(2).unwrap_or_else(|| "icosahedral-20".into());
    let crit = Criterion::for_dim(3).find(|c| c.name() == name).expect("a criterion of tetrahedra");
    let meshes: Vec<Mesh> = if stars == "cube-24" {
        vec![perturbed_cube(512, 0.3, 7)]
    } else {
        (0..60).map(|s| icosahedral_star(1000 + s, false, s % 5 == 0)).collect()
    };
    let opts = PlaceOptions { solver: Solver::LpType, seed: 1 };
    let mut ws = SpatialWorkspace::<3>::default().without_certificate_checks();
    let (mut sum, mut n, mut bits) = (0.0, 0usize, 0u64);
    for m in &meshes {
        let s = Spec::parse(&[(crit.name().to_string(), 1.0)], m).unwrap();
        for v in (0..m.n_vertices()).filter(|&v| !m.is_fixed(v)) {
            let tb = simplex_star_badness::<3>(m, v, None, &s);
            let p = place_simplex_vertex_in::<3>(m, v, &s, &opts, &mut ws, tb).unwrap();
            sum += p.t;
            for c in p.x {
                bits = bits.rotate_left(5) ^ c.to_bits();
            }
            n += 1;
        }
    }
    println!("{} {} placements, sum of badness {:.17e}, positions hash {:016x}", crit.name(), n, sum, bits);
}
