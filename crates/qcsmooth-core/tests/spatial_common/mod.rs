//! Shared helpers of the spatial (tetrahedral) tests: random star-shaped polyhedra around one
//! free vertex, and the spatial criteria.
#![allow(dead_code)]

use qcsmooth_core::criteria::Criterion;
use qcsmooth_core::mesh::BuildOptions;
use qcsmooth_core::{CellKind, Mesh};

/// Small deterministic generator (splitmix64).
pub struct Rng(pub u64);
impl Rng {
    pub fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    pub fn unif(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * ((self.next() >> 11) as f64 / (1u64 << 53) as f64)
    }
    pub fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

/// The 12 vertices and 20 faces (outward, counter-clockwise) of the icosahedron.
fn icosahedron() -> (Vec<[f64; 3]>, Vec<[usize; 3]>) {
    let t = (1.0 + 5f64.sqrt()) / 2.0;
    let v = vec![
        [-1.0, t, 0.0],
        [1.0, t, 0.0],
        [-1.0, -t, 0.0],
        [1.0, -t, 0.0],
        [0.0, -1.0, t],
        [0.0, 1.0, t],
        [0.0, -1.0, -t],
        [0.0, 1.0, -t],
        [t, 0.0, -1.0],
        [t, 0.0, 1.0],
        [-t, 0.0, -1.0],
        [-t, 0.0, 1.0],
    ];
    let f = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    (v, f)
}

/// A star-shaped polyhedron: a perturbed icosahedron (20 tets) or its subdivision (80 tets
/// when `fine`), link radii in [rmin, rmax], around one free vertex near the origin (vertex
/// 0). `thin`: one link vertex pulled far in, for a nearly degenerate kernel. Every tet
/// (x, a, b, c) positively oriented.
pub fn star(rng: &mut Rng, fine: bool, thin: bool) -> Mesh {
    loop {
        let (mut v, mut f) = icosahedron();
        if fine {
            // Split every face in four (edge midpoints projected to the sphere).
            let mut mids = std::collections::HashMap::new();
            let mut nf = Vec::new();
            for &[a, b, c] in &f {
                let mut mid = |i: usize, j: usize, v: &mut Vec<[f64; 3]>| -> usize {
                    let key = (i.min(j), i.max(j));
                    *mids.entry(key).or_insert_with(|| {
                        let m = [0, 1, 2].map(|k| (v[i][k] + v[j][k]) / 2.0);
                        v.push(m);
                        v.len() - 1
                    })
                };
                let (ab, bc, ca) = (mid(a, b, &mut v), mid(b, c, &mut v), mid(c, a, &mut v));
                nf.extend_from_slice(&[[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]]);
            }
            f = nf;
        }
        let mut coords = vec![rng.unif(-0.15, 0.15), rng.unif(-0.15, 0.15), rng.unif(-0.15, 0.15)];
        let n = v.len();
        for (i, p) in v.iter().enumerate() {
            let len = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
            let mut r = rng.unif(0.6, 1.4);
            if thin && i == n / 2 {
                r = 0.12;
            }
            for k in 0..3 {
                coords.push(r * (p[k] / len + rng.unif(-0.12, 0.12)));
            }
        }
        let tets: Vec<i64> =
            f.iter().flat_map(|&[a, b, c]| [0i64, 1 + a as i64, 1 + b as i64, 1 + c as i64]).collect();
        if let Ok((m, _)) = Mesh::build(3, coords, &[(CellKind::Tetra, &tets)], &BuildOptions::default()) {
            if m.n_free() == 1 && !m.is_fixed(0) {
                return m;
            }
        }
    }
}

/// The criteria of tetrahedral meshes.
pub fn spatial_criteria() -> Vec<Criterion> {
    Criterion::for_dim(3).collect()
}

/// Whether the criterion's mesh-level badness takes every vertex / ridge while its pieces
/// take the moving vertex's (see `criteria::spatial`).
pub fn external(c: Criterion) -> bool {
    matches!(
        c,
        Criterion::MaxExternalAltitude
            | Criterion::MinExternalDihedral
            | Criterion::MaxExternalDihedral
            | Criterion::MinInteriorSolidAngle
    )
}
