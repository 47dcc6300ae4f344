//! Synthetic families and independent oracles shared by the qcp tests.
#![allow(dead_code, clippy::needless_range_loop)]

use qcsmooth_core::qcp::{Family, FamilyKind, Frac, Halfspace};

/// Weighted squared distance q = w |x - c|^2 (q-form with an exact Hessian).
#[derive(Clone, Copy, Debug)]
pub struct Ball<const D: usize> {
    pub c: [f64; D],
    pub w: f64,
}

/// Linear-fractional q = (p . x + p0) / (s . x + s0), +inf where the denominator is <= 0.
#[derive(Clone, Copy, Debug)]
pub struct LinFrac<const D: usize> {
    pub p: [f64; D],
    pub p0: f64,
    pub s: [f64; D],
    pub s0: f64,
}

/// Cotangent of the angle at the moving apex x of triangle (a, b, x), counter-clockwise:
/// n = (a - x) . (b - x), d = cross(b - a, x - a).
#[derive(Clone, Copy, Debug)]
pub struct ApexCot {
    pub a: [f64; 2],
    pub b: [f64; 2],
}

/// Cotangent of the angle at the fixed vertex a of triangle (a, b, x): n = (b - a) . (x - a),
/// d = cross(b - a, x - a).
#[derive(Clone, Copy, Debug)]
pub struct FixedCot {
    pub a: [f64; 2],
    pub b: [f64; 2],
    /// true: the triangle is (a, b, x) counter-clockwise; false: (b, a, x) i.e. the angle at a
    /// in the counter-clockwise triangle (b, a, x).
    pub ccw: bool,
}

/// Hides the fractional form and/or the Hessian of a family (to exercise the q-form path and
/// the finite-difference Hessians).
#[derive(Clone, Copy, Debug)]
pub struct QForm<F> {
    pub f: F,
    pub hess: bool,
}

/// A mixture of the above (one slice type for mixed programs).
#[derive(Clone, Copy, Debug)]
pub enum Mix<const D: usize> {
    Ball(Ball<D>),
    Lf(LinFrac<D>),
    QBall(QForm<Ball<D>>),
    QLf(QForm<LinFrac<D>>),
}

fn dot<const D: usize>(a: &[f64; D], b: &[f64; D]) -> f64 {
    (0..D).map(|i| a[i] * b[i]).sum()
}

impl<const D: usize> Family<D> for Ball<D> {
    fn value(&self, x: &[f64; D]) -> f64 {
        let mut s = 0.0;
        for i in 0..D {
            s += (x[i] - self.c[i]).powi(2);
        }
        self.w * s
    }
    fn grad(&self, x: &[f64; D]) -> [f64; D] {
        let mut g = [0.0; D];
        for i in 0..D {
            g[i] = 2.0 * self.w * (x[i] - self.c[i]);
        }
        g
    }
    fn hess(&self, _x: &[f64; D]) -> Option<[[f64; D]; D]> {
        let mut h = [[0.0; D]; D];
        for i in 0..D {
            h[i][i] = 2.0 * self.w;
        }
        Some(h)
    }
    fn kind(&self) -> FamilyKind {
        FamilyKind::PseudoConvex
    }
}

impl<const D: usize> Family<D> for LinFrac<D> {
    fn value(&self, x: &[f64; D]) -> f64 {
        let d = dot(&self.s, x) + self.s0;
        if d > 0.0 {
            (dot(&self.p, x) + self.p0) / d
        } else {
            f64::INFINITY
        }
    }
    fn grad(&self, x: &[f64; D]) -> [f64; D] {
        let d = dot(&self.s, x) + self.s0;
        let q = (dot(&self.p, x) + self.p0) / d;
        let mut g = [0.0; D];
        for i in 0..D {
            g[i] = (self.p[i] - q * self.s[i]) / d;
        }
        g
    }
    fn hess(&self, x: &[f64; D]) -> Option<[[f64; D]; D]> {
        // q = n/d, grad q = (p - q s)/d, hess = -(s g^T + g s^T)/d
        let d = dot(&self.s, x) + self.s0;
        let g = self.grad(x);
        let mut h = [[0.0; D]; D];
        for i in 0..D {
            for j in 0..D {
                h[i][j] = -(self.s[i] * g[j] + g[i] * self.s[j]) / d;
            }
        }
        Some(h)
    }
    fn fractional(&self, x: &[f64; D]) -> Option<Frac<D>> {
        Some(Frac {
            n: dot(&self.p, x) + self.p0,
            gn: self.p,
            hn: [[0.0; D]; D],
            d: dot(&self.s, x) + self.s0,
            gd: self.s,
            hd: [[0.0; D]; D],
        })
    }
    fn kind(&self) -> FamilyKind {
        FamilyKind::PseudoConvex
    }
}

fn cross(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

impl ApexCot {
    fn nd(&self, x: &[f64; 2]) -> (f64, [f64; 2], f64, [f64; 2]) {
        let (a, b) = (self.a, self.b);
        let n = (a[0] - x[0]) * (b[0] - x[0]) + (a[1] - x[1]) * (b[1] - x[1]);
        let gn = [2.0 * x[0] - a[0] - b[0], 2.0 * x[1] - a[1] - b[1]];
        let e = [b[0] - a[0], b[1] - a[1]];
        let d = cross(e, [x[0] - a[0], x[1] - a[1]]);
        let gd = [-e[1], e[0]];
        (n, gn, d, gd)
    }
}

impl Family<2> for ApexCot {
    fn value(&self, x: &[f64; 2]) -> f64 {
        let (n, _, d, _) = self.nd(x);
        if d > 0.0 {
            n / d
        } else {
            f64::INFINITY
        }
    }
    fn grad(&self, x: &[f64; 2]) -> [f64; 2] {
        let (n, gn, d, gd) = self.nd(x);
        let q = n / d;
        [(gn[0] - q * gd[0]) / d, (gn[1] - q * gd[1]) / d]
    }
    fn fractional(&self, x: &[f64; 2]) -> Option<Frac<2>> {
        let (n, gn, d, gd) = self.nd(x);
        Some(Frac { n, gn, hn: [[2.0, 0.0], [0.0, 2.0]], d, gd, hd: [[0.0; 2]; 2] })
    }
}

impl FixedCot {
    fn nd(&self, x: &[f64; 2]) -> (f64, [f64; 2], f64, [f64; 2]) {
        let (a, b) = (self.a, self.b);
        let e = [b[0] - a[0], b[1] - a[1]];
        let w = [x[0] - a[0], x[1] - a[1]];
        let n = e[0] * w[0] + e[1] * w[1];
        let (d, gd) = if self.ccw { (cross(e, w), [-e[1], e[0]]) } else { (-cross(e, w), [e[1], -e[0]]) };
        (n, e, d, gd)
    }
}

impl Family<2> for FixedCot {
    fn value(&self, x: &[f64; 2]) -> f64 {
        let (n, _, d, _) = self.nd(x);
        if d > 0.0 {
            n / d
        } else {
            f64::INFINITY
        }
    }
    fn grad(&self, x: &[f64; 2]) -> [f64; 2] {
        let (n, gn, d, gd) = self.nd(x);
        let q = n / d;
        [(gn[0] - q * gd[0]) / d, (gn[1] - q * gd[1]) / d]
    }
    fn fractional(&self, x: &[f64; 2]) -> Option<Frac<2>> {
        let (n, gn, d, gd) = self.nd(x);
        Some(Frac { n, gn, hn: [[0.0; 2]; 2], d, gd, hd: [[0.0; 2]; 2] })
    }
}

impl<const D: usize, F: Family<D>> Family<D> for QForm<F> {
    fn value(&self, x: &[f64; D]) -> f64 {
        self.f.value(x)
    }
    fn grad(&self, x: &[f64; D]) -> [f64; D] {
        self.f.grad(x)
    }
    fn hess(&self, x: &[f64; D]) -> Option<[[f64; D]; D]> {
        if self.hess {
            self.f.hess(x)
        } else {
            None
        }
    }
}

impl<const D: usize> Family<D> for Mix<D> {
    fn value(&self, x: &[f64; D]) -> f64 {
        match self {
            Mix::Ball(f) => f.value(x),
            Mix::Lf(f) => f.value(x),
            Mix::QBall(f) => f.value(x),
            Mix::QLf(f) => f.value(x),
        }
    }
    fn grad(&self, x: &[f64; D]) -> [f64; D] {
        match self {
            Mix::Ball(f) => f.grad(x),
            Mix::Lf(f) => f.grad(x),
            Mix::QBall(f) => f.grad(x),
            Mix::QLf(f) => f.grad(x),
        }
    }
    fn hess(&self, x: &[f64; D]) -> Option<[[f64; D]; D]> {
        match self {
            Mix::Ball(f) => f.hess(x),
            Mix::Lf(f) => f.hess(x),
            Mix::QBall(f) => f.hess(x),
            Mix::QLf(f) => f.hess(x),
        }
    }
    fn fractional(&self, x: &[f64; D]) -> Option<Frac<D>> {
        match self {
            Mix::Ball(f) => f.fractional(x),
            Mix::Lf(f) => f.fractional(x),
            Mix::QBall(f) => f.fractional(x),
            Mix::QLf(f) => f.fractional(x),
        }
    }
}

/// Planar star-shaped polygon around the origin: link vertices, counter-clockwise.
/// Families: for each triangle (v_k, v_{k+1}, x) the three angle cotangents; halfspaces: the
/// kernel (left of each link edge).
#[derive(Clone, Copy, Debug)]
pub enum Angle {
    Apex(ApexCot),
    Fixed(FixedCot),
}

impl Family<2> for Angle {
    fn value(&self, x: &[f64; 2]) -> f64 {
        match self {
            Angle::Apex(f) => f.value(x),
            Angle::Fixed(f) => f.value(x),
        }
    }
    fn grad(&self, x: &[f64; 2]) -> [f64; 2] {
        match self {
            Angle::Apex(f) => f.grad(x),
            Angle::Fixed(f) => f.grad(x),
        }
    }
    fn fractional(&self, x: &[f64; 2]) -> Option<Frac<2>> {
        match self {
            Angle::Apex(f) => f.fractional(x),
            Angle::Fixed(f) => f.fractional(x),
        }
    }
}

/// Min-angle families and kernel halfspaces of the star with the given link (CCW).
pub fn min_angle_star(link: &[[f64; 2]]) -> (Vec<Angle>, Vec<Halfspace<2>>) {
    let m = link.len();
    let mut fams = Vec::new();
    let mut hs = Vec::new();
    for k in 0..m {
        let a = link[k];
        let b = link[(k + 1) % m];
        fams.push(Angle::Apex(ApexCot { a, b }));
        fams.push(Angle::Fixed(FixedCot { a, b, ccw: true }));
        // angle at b of triangle (a, b, x): vertex b, other fixed vertex a, orientation flipped
        fams.push(Angle::Fixed(FixedCot { a: b, b: a, ccw: false }));
        let e = [b[0] - a[0], b[1] - a[1]];
        // cross(e, x - a) >= 0  <=>  (e_y, -e_x) . x <= (e_y, -e_x) . a
        let nrm = [e[1], -e[0]];
        hs.push(Halfspace { a: nrm, b: nrm[0] * a[0] + nrm[1] * a[1] });
    }
    (fams, hs)
}

/// A box |x_i| <= r as halfspaces.
pub fn boxed<const D: usize>(r: f64) -> Vec<Halfspace<D>> {
    let mut hs = Vec::new();
    for i in 0..D {
        let mut a = [0.0; D];
        a[i] = 1.0;
        hs.push(Halfspace { a, b: r });
        a[i] = -1.0;
        hs.push(Halfspace { a, b: r });
    }
    hs
}

/// Small deterministic generator for test data.
pub struct Rng(pub u64);

impl Rng {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    /// Uniform in [lo, hi).
    pub fn uni(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * ((self.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
    }
    pub fn point<const D: usize>(&mut self, r: f64) -> [f64; D] {
        let mut p = [0.0; D];
        for v in p.iter_mut() {
            *v = self.uni(-r, r);
        }
        p
    }
}

/// Brute-force minimum enclosing ball of points (all supports of size <= D+1): squared radius
/// and centre.
pub fn meb_brute<const D: usize>(pts: &[[f64; D]]) -> (f64, [f64; D]) {
    let n = pts.len();
    let mut best = (f64::INFINITY, [0.0; D]);
    let mut idx = Vec::new();
    fn rec<const D: usize>(pts: &[[f64; D]], start: usize, idx: &mut Vec<usize>, best: &mut (f64, [f64; D])) {
        if !idx.is_empty() {
            if let Some(c) = circumcentre(pts, idx) {
                let r2 = dist2(&c, &pts[idx[0]]);
                if r2 < best.0 && pts.iter().all(|p| dist2(&c, p) <= r2 * (1.0 + 1e-12) + 1e-14) {
                    *best = (r2, c);
                }
            }
        }
        if idx.len() == D + 1 {
            return;
        }
        for i in start..pts.len() {
            idx.push(i);
            rec(pts, i + 1, idx, best);
            idx.pop();
        }
    }
    let _ = n;
    rec(pts, 0, &mut idx, &mut best);
    best
}

pub fn dist2<const D: usize>(a: &[f64; D], b: &[f64; D]) -> f64 {
    (0..D).map(|i| (a[i] - b[i]).powi(2)).sum()
}

/// Centre of the smallest sphere through the points `idx` (in their affine hull).
fn circumcentre<const D: usize>(pts: &[[f64; D]], idx: &[usize]) -> Option<[f64; D]> {
    let p0 = pts[idx[0]];
    let m = idx.len() - 1;
    if m == 0 {
        return Some(p0);
    }
    // c = p0 + sum_k alpha_k v_k with 2 v_j . (c - p0) = |v_j|^2
    let v: Vec<[f64; D]> = idx[1..]
        .iter()
        .map(|&i| {
            let mut r = [0.0; D];
            for c in 0..D {
                r[c] = pts[i][c] - p0[c];
            }
            r
        })
        .collect();
    let mut a = vec![0.0; m * m];
    let mut b = vec![0.0; m];
    for j in 0..m {
        for k in 0..m {
            a[j * m + k] = 2.0 * dot(&v[j], &v[k]);
        }
        b[j] = dot(&v[j], &v[j]);
    }
    qcsmooth_core::geom::solve_dense(&mut a, &mut b, m)?;
    let mut c = p0;
    for k in 0..m {
        for r in 0..D {
            c[r] += b[k] * v[k][r];
        }
    }
    Some(c)
}

/// max_i q_i(x).
pub fn level<const D: usize, F: Family<D>>(fams: &[F], x: &[f64; D]) -> f64 {
    fams.iter().map(|f| f.value(x)).fold(f64::NEG_INFINITY, f64::max)
}

/// Is x strictly inside the halfspaces?
pub fn inside<const D: usize>(hs: &[Halfspace<D>], x: &[f64; D]) -> bool {
    hs.iter().all(|h| h.violation(x) < 0.0)
}

/// Best level over `n` uniform samples of the box |x_i| <= r that lie inside the halfspaces
/// (dense random sampling, an upper bound on the optimum).
pub fn sample_best<const D: usize, F: Family<D>>(
    fams: &[F],
    hs: &[Halfspace<D>],
    r: f64,
    n: usize,
    rng: &mut Rng,
) -> f64 {
    let mut best = f64::INFINITY;
    for _ in 0..n {
        let x = rng.point::<D>(r);
        if inside(hs, &x) {
            best = best.min(level(fams, &x));
        }
    }
    best
}

/// Independent oracle for linear-fractional programs with halfspaces: bisection on t, each
/// level tested for feasibility of the linear system {n_i - t d_i <= 0} + halfspaces by
/// enumerating the vertices of its arrangement (all D-subsets of boundary hyperplanes).
pub fn linfrac_oracle<const D: usize>(fams: &[LinFrac<D>], hs: &[Halfspace<D>], lo: f64, hi: f64) -> f64 {
    let feasible = |t: f64| -> bool {
        // rows a . x <= b
        let mut rows: Vec<([f64; D], f64)> = hs.iter().map(|h| (h.a, h.b)).collect();
        for f in fams {
            let mut a = [0.0; D];
            for i in 0..D {
                a[i] = f.p[i] - t * f.s[i];
            }
            rows.push((a, t * f.s0 - f.p0));
        }
        let m = rows.len();
        let mut idx = vec![0usize; D];
        fn comb<const D: usize>(
            rows: &[([f64; D], f64)],
            k: usize,
            start: usize,
            idx: &mut Vec<usize>,
            m: usize,
        ) -> bool {
            if k == D {
                let mut a = vec![0.0; D * D];
                let mut b = vec![0.0; D];
                for (r, &i) in idx.iter().enumerate() {
                    for c in 0..D {
                        a[r * D + c] = rows[i].0[c];
                    }
                    b[r] = rows[i].1;
                }
                if qcsmooth_core::geom::solve_dense(&mut a, &mut b, D).is_none() {
                    return false;
                }
                let mut x = [0.0; D];
                x.copy_from_slice(&b);
                return rows.iter().all(|(a, b)| {
                    let s: f64 = (0..D).map(|c| a[c] * x[c]).sum();
                    let sc: f64 = (0..D).map(|c| a[c].abs()).sum::<f64>()
                        * (1.0 + x.iter().map(|v| v.abs()).sum::<f64>());
                    s - b <= 1e-12 * sc.max(1.0)
                });
            }
            for i in start..m {
                idx[k] = i;
                if comb(rows, k + 1, i + 1, idx, m) {
                    return true;
                }
            }
            false
        }
        comb(&rows, 0, 0, &mut idx, m)
    };
    let (mut lo, mut hi) = (lo, hi);
    for _ in 0..200 {
        if hi - lo <= 1e-13 * (1.0 + hi.abs()) {
            break;
        }
        let mid = 0.5 * (lo + hi);
        if feasible(mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    hi
}
