use qcsmooth_core::criteria::place::{PlaceOptions, Solver};
use qcsmooth_core::criteria::spatial::place::simplex_star_badness;
use qcsmooth_core::criteria::spatial::{place_simplex_vertex_in, SpatialWorkspace};
use qcsmooth_core::criteria::Spec;
use qcsmooth_core::mesh::generate::icosahedral_star;
fn main() {
    let crit = std::env::args().nth(1).unwrap_or("min-mean-ratio".into());
    let ms: Vec<_> = (0..60).map(|s| icosahedral_star(1000 + s, false, s % 5 == 0)).collect();
    let opts = PlaceOptions { solver: Solver::LpType, seed: 1 };
    let mut ws = SpatialWorkspace::<3>::default().without_certificate_checks();
    for _ in 0..200 {
        for m in &ms {
            let s = Spec::parse(&[(crit.clone(), 1.0)], m).unwrap();
            let tb = simplex_star_badness::<3>(m, 0, None, &s);
            let p = place_simplex_vertex_in::<3>(m, 0, &s, &opts, &mut ws, tb).unwrap();
            std::hint::black_box(p);
        }
    }
}
