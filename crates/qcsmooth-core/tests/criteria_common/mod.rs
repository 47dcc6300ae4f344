//! Shared helpers of the criteria tests: a deterministic generator and small meshes.
#![allow(dead_code)]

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

/// A star-shaped polygon with `k` link vertices around a free centre vertex 0 at `centre`;
/// `spread` in [0, 1) jitters the angles, radii lie in [rmin, rmax].
pub fn star_mesh(rng: &mut Rng, k: usize, spread: f64, rmin: f64, rmax: f64, centre: [f64; 2]) -> Mesh {
    let mut coords = vec![centre[0], centre[1]];
    let step = std::f64::consts::TAU / k as f64;
    let phase = rng.unif(0.0, std::f64::consts::TAU);
    for i in 0..k {
        let th = phase + step * (i as f64 + spread * rng.unif(-0.45, 0.45));
        let r = rng.unif(rmin, rmax);
        coords.push(r * th.cos());
        coords.push(r * th.sin());
    }
    let mut tris = Vec::new();
    for i in 0..k {
        tris.extend_from_slice(&[0, 1 + i as i64, 1 + ((i + 1) % k) as i64]);
    }
    Mesh::build(2, coords, &[(CellKind::Triangle, &tris)], &BuildOptions::default()).unwrap().0
}

/// A random star with 4 to 12 link vertices, one in four of them with a nearly degenerate
/// (thin) kernel; the centre is moved off the origin when that keeps the star valid.
pub fn random_star(rng: &mut Rng) -> Mesh {
    loop {
        let k = 4 + rng.below(9);
        let thin = rng.below(4) == 0;
        let (spread, rmin, rmax) = if thin { (0.95, 0.05, 2.0) } else { (0.8, 0.4, 1.6) };
        let c = [rng.unif(-0.5, 0.5) * rmin, rng.unif(-0.5, 0.5) * rmin];
        let m = star_mesh(rng, k, spread, rmin, rmax, [0.0, 0.0]);
        let mut coords = m.coords().to_vec();
        coords[0] = c[0];
        coords[1] = c[1];
        let mut tris = Vec::new();
        for i in 0..k {
            tris.extend_from_slice(&[0, 1 + i as i64, 1 + ((i + 1) % k) as i64]);
        }
        if let Ok((m, _)) = Mesh::build(2, coords, &[(CellKind::Triangle, &tris)], &BuildOptions::default()) {
            if !m.is_fixed(0) {
                return m;
            }
        }
    }
}

/// An n x n grid of unit squares split into triangles (alternating diagonals), each interior
/// vertex then jittered by up to `jitter` in each coordinate (a proposal that would make a cell
/// invalid is dropped, so the mesh stays valid).
pub fn jittered_grid(rng: &mut Rng, n: usize, jitter: f64) -> Mesh {
    let mut coords = Vec::new();
    for j in 0..=n {
        for i in 0..=n {
            coords.push(i as f64);
            coords.push(j as f64);
        }
    }
    let id = |i: usize, j: usize| (j * (n + 1) + i) as i64;
    let mut tris = Vec::new();
    for j in 0..n {
        for i in 0..n {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            if (i + j) % 2 == 0 {
                tris.extend_from_slice(&[a, b, c, a, c, d]);
            } else {
                tris.extend_from_slice(&[a, b, d, b, c, d]);
            }
        }
    }
    let mut m = Mesh::build(2, coords, &[(CellKind::Triangle, &tris)], &BuildOptions::default()).unwrap().0;
    for v in 0..m.n_vertices() {
        if m.is_fixed(v) {
            continue;
        }
        let p: [f64; 2] = m.point(v);
        let q = [p[0] + rng.unif(-jitter, jitter), p[1] + rng.unif(-jitter, jitter)];
        if qcsmooth_core::mesh::validity::star_valid_at(&m, v, &q) {
            m.set_point(v, q);
        }
    }
    m
}

/// Places vertex `v` (the LP-type driver, seed 1, as `place_vertex(m, v, spec, 1)`) and checks
/// the solver's raw certificate against the general program of its star, the pieces
/// themselves, whatever program the solver was given (circle families, or their squares for
/// `max-edge`): the outcome, and the check's result when the solve claimed an optimum.
pub fn place_and_verify_on_pieces(
    m: &Mesh,
    v: usize,
    spec: &qcsmooth_core::criteria::Spec,
) -> (qcsmooth_core::criteria::PlaceOutcome, Option<Result<(), String>>) {
    use qcsmooth_core::criteria::{
        place_vertex_in, star_badness, star_program, PlaceOptions, PlaceWorkspace, Solver,
    };
    use qcsmooth_core::qcp;
    let mut ws = PlaceWorkspace::new();
    let opts = PlaceOptions { solver: Solver::LpType, seed: 1 };
    let o = place_vertex_in(m, v, spec, &opts, &mut ws, star_badness(m, v, None, spec)).unwrap();
    let check = ws.solution().filter(|s| s.status == qcp::Status::Optimal).map(|sol| {
        let prog = star_program(m, v, spec).map_err(|e| e.to_string())?;
        qcp::verify(&prog.pieces, &prog.kernel, sol, qcp::CERTIFICATE_TOL)
    });
    (o, check)
}
