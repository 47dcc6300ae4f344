//! The all-active points of a support ([`Ctx::points`]): the closed forms and one-dimensional
//! root finds of the module docs' table (one disk, disk + line, family + two lines, the external
//! tangency of two families, two families along a line); three families are solved by Newton
//! ([`Ctx::three`]) and tied pairs on their tie line ([`Ctx::tie`]).

use super::*;

/// A disk family's level sets in closed form: at level t, centre c(t) = t G − P and radius²
/// r²(t) = |c(t)|² − (C − t E), with G = g / 2s, P = p / 2s, C = c / s and E = e / s
/// (computed once per tangency search).
struct Disk {
    g2: [f64; 2],
    p2: [f64; 2],
    cs: f64,
    es: f64,
}

impl Disk {
    fn of(f: &CircleFamily) -> Disk {
        let inv2s = 0.5 / f.s;
        Disk {
            g2: [f.g[0] * inv2s, f.g[1] * inv2s],
            p2: [f.p[0] * inv2s, f.p[1] * inv2s],
            cs: 2.0 * f.c * inv2s,
            es: 2.0 * f.e * inv2s,
        }
    }

    /// Centre, its derivative in t, radius² and its derivative at level t.
    #[inline]
    fn at(&self, t: f64) -> ([f64; 2], [f64; 2], f64, f64) {
        let c = [t * self.g2[0] - self.p2[0], t * self.g2[1] - self.p2[1]];
        let r2 = dot(c, c) - (self.cs - t * self.es);
        let dr2 = 2.0 * dot(c, self.g2) + self.es;
        (c, self.g2, r2, dr2)
    }
}

/// Larger root of a t² + b t + c = 0 (a ≥ 0), None when there is none.
pub(super) fn larger_root(a: f64, b: f64, c: f64) -> Option<f64> {
    let scale = a.abs().max(b.abs()).max(c.abs());
    if !(scale > 0.0) || !scale.is_finite() {
        return None;
    }
    if a <= 1e-14 * scale {
        // Linear (the quadratic term vanishes: a constant denominator).
        if b.abs() <= 1e-14 * scale {
            return None;
        }
        return Some(-c / b);
    }
    let disc = b * b - 4.0 * a * c;
    if !(disc >= 0.0) {
        return None;
    }
    let sq = disc.sqrt();
    // Stable form of (−b + sq) / 2a.
    if b <= 0.0 {
        Some((-b + sq) / (2.0 * a))
    } else {
        let den = -b - sq;
        if den == 0.0 {
            return None;
        }
        Some(2.0 * c / den)
    }
}

impl Ctx<'_> {
    /// One disk alone: the level where it shrinks to a point.
    fn one(&self, f: &CircleFamily) -> Option<([f64; 2], f64)> {
        if !(f.s > 0.0) {
            return None;
        }
        // Radius² ∝ |p − t g|² − 4 s (c − t e).
        let a = dot(f.g, f.g);
        let b = 4.0 * f.s * f.e - 2.0 * dot(f.p, f.g);
        let c = dot(f.p, f.p) - 4.0 * f.s * f.c;
        let t = larger_root(a, b, c)?;
        let x = [(t * f.g[0] - f.p[0]) / (2.0 * f.s), (t * f.g[1] - f.p[1]) / (2.0 * f.s)];
        Some((x, t))
    }

    /// A disk tangent to the line a · x = b (a unit).
    fn one_line(&self, f: &CircleFamily, a: [f64; 2], b: f64) -> Option<([f64; 2], f64)> {
        if !(f.s > 0.0) {
            return None;
        }
        let xh = [a[0] * b, a[1] * b];
        let tau = [-a[1], a[0]];
        // Along x = xh + u tau: N − tD = s u² + (β0 − t β1) u + (γ0 − t γ1).
        let b0 = dot(f.p, tau);
        let b1 = dot(f.g, tau);
        let g0 = f.s * b * b + dot(f.p, xh) + f.c;
        let g1 = dot(f.g, xh) + f.e;
        // Tangency: 4 s γ(t) = β(t)².
        let t = larger_root(b1 * b1, 4.0 * f.s * g1 - 2.0 * b0 * b1, b0 * b0 - 4.0 * f.s * g0)?;
        let u = -(b0 - t * b1) / (2.0 * f.s);
        Some(([xh[0] + u * tau[0], xh[1] + u * tau[1]], t))
    }

    /// A family at the corner of two lines.
    fn one_corner(
        &self,
        f: &CircleFamily,
        l1: ([f64; 2], f64),
        l2: ([f64; 2], f64),
    ) -> Option<([f64; 2], f64)> {
        let det = l1.0[0] * l2.0[1] - l1.0[1] * l2.0[0];
        if !(det.abs() > 1e-12) {
            return None;
        }
        let x = [(l1.1 * l2.0[1] - l2.1 * l1.0[1]) / det, (l1.0[0] * l2.1 - l2.0[0] * l1.1) / det];
        let t = f.value(&x);
        if !t.is_finite() {
            return None;
        }
        Some((x, t))
    }

    /// External tangency of a disk `f` and a disk or halfplane `h` at level t: the gap (> 0
    /// while the regions are disjoint, +inf while the disk is empty), its derivative in t and
    /// the point of the disk nearest to `h`; `df` and `dh` are their [`Disk`] forms (`dh`:
    /// `None` for a halfplane).
    fn gap(df: &Disk, h: &CircleFamily, dh: Option<&Disk>, t: f64) -> (f64, f64, [f64; 2]) {
        let (cf, dcf, rf2, drf2) = df.at(t);
        if !(rf2 >= 0.0) {
            return (f64::INFINITY, 0.0, cf);
        }
        let rf = rf2.sqrt();
        let drf = if rf > 0.0 { drf2 / (2.0 * rf) } else { f64::INFINITY };
        if let Some(dh) = dh {
            let (ch, dch, rh2, drh2) = dh.at(t);
            if !(rh2 >= 0.0) {
                return (f64::INFINITY, 0.0, cf);
            }
            let rh = rh2.sqrt();
            let drh = if rh > 0.0 { drh2 / (2.0 * rh) } else { f64::INFINITY };
            let d = [ch[0] - cf[0], ch[1] - cf[1]];
            let dd = [dch[0] - dcf[0], dch[1] - dcf[1]];
            let l = dot(d, d).sqrt();
            if !(l > 0.0) {
                return (-rf - rh, f64::NAN, cf);
            }
            let inv_l = 1.0 / l;
            let x = [cf[0] + rf * d[0] * inv_l, cf[1] + rf * d[1] * inv_l];
            (l - rf - rh, dot(d, dd) * inv_l - drf - drh, x)
        } else {
            // Halfplane n · x + o ≤ 0 with n = p − t g, o = c0 − t e.
            let n = [h.p[0] - t * h.g[0], h.p[1] - t * h.g[1]];
            let dn = [-h.g[0], -h.g[1]];
            let o = h.c - t * h.e;
            let ln = dot(n, n).sqrt();
            if !(ln > 0.0) {
                return (f64::NAN, f64::NAN, cf);
            }
            let inv_ln = 1.0 / ln;
            let num = dot(n, cf) + o;
            let dnum = dot(dn, cf) + dot(n, dcf) - h.e;
            let dln = dot(n, dn) * inv_ln;
            let dist = num * inv_ln;
            let ddist = (dnum * ln - num * dln) * (inv_ln * inv_ln);
            (dist - rf, ddist - drf, [cf[0] - rf * n[0] * inv_ln, cf[1] - rf * n[1] * inv_ln])
        }
    }

    /// [`Ctx::gap`] restricted to the domains: an overlap whose deepest point lies outside
    /// either family's domain belongs to the other branch of the conics (where D < 0) and does
    /// not count.
    fn domain_gap(
        f: &CircleFamily,
        df: &Disk,
        h: &CircleFamily,
        dh: Option<&Disk>,
        t: f64,
    ) -> (f64, f64, [f64; 2]) {
        let (g, dg, x) = Ctx::gap(df, h, dh, t);
        if g <= 0.0 && !(f.den(&x) > 0.0 && h.den(&x) > 0.0) {
            return (f64::INFINITY, 0.0, x);
        }
        (g, dg, x)
    }

    /// Two families touching (see [`Ctx::gap`]) at a level in [t_lo, ∞), bracketed from above
    /// by their level at `xh`: Newton on the gap, safeguarded by bisection of the bracket.
    fn two(&self, f: &CircleFamily, h: &CircleFamily, t_lo: f64, xh: &[f64; 2]) -> Option<([f64; 2], f64)> {
        let (f, h) = if f.s > 0.0 { (f, h) } else { (h, f) };
        if !(f.s > 0.0) {
            return None;
        }
        let df = Disk::of(f);
        let dh = (h.s > 0.0).then(|| Disk::of(h));
        let dh = dh.as_ref();
        let mut hi = f.value(xh).max(h.value(xh));
        if !hi.is_finite() {
            return None;
        }
        let (mut ghi, mut dhi, mut xhi) = Ctx::domain_gap(f, &df, h, dh, hi);
        if ghi.is_nan() {
            return None;
        }
        if ghi > 0.0 {
            // Rounding at a point where both are nearly active: nudge up.
            hi += 1e-12 * (1.0 + hi.abs());
            (ghi, dhi, xhi) = Ctx::domain_gap(f, &df, h, dh, hi);
            if !(ghi <= 0.0) {
                return None;
            }
        }
        let (mut lo, mut glo, mut dlo, mut xlo);
        if t_lo.is_finite() {
            lo = t_lo.min(hi);
            (glo, dlo, xlo) = Ctx::domain_gap(f, &df, h, dh, lo);
            if !(glo > 0.0) {
                // Already touching below t_lo: not a support of this subproblem.
                return None;
            }
        } else {
            let mut span = 1.0 + hi.abs();
            let mut k = 0;
            loop {
                lo = hi - span;
                (glo, dlo, xlo) = Ctx::domain_gap(f, &df, h, dh, lo);
                if glo > 0.0 {
                    break;
                }
                k += 1;
                if k > 40 || glo.is_nan() {
                    return None;
                }
                span *= 4.0;
            }
        }
        // Newton from the end with the smaller finite gap; bisection when a step leaves the
        // bracket.
        let (mut t, mut g, mut dg) =
            if glo.is_finite() && glo < -ghi { (lo, glo, dlo) } else { (hi, ghi, dhi) };
        for _ in 0..MAX_ITERS {
            let mut tn = if dg.is_finite() && dg != 0.0 { t - g / dg } else { f64::NAN };
            if !(tn > lo && tn < hi) {
                tn = 0.5 * (lo + hi);
            }
            let (gn, dgn, xn) = Ctx::domain_gap(f, &df, h, dh, tn);
            if gn.is_nan() {
                return None;
            }
            if gn <= 0.0 {
                hi = tn;
                ghi = gn;
                xhi = xn;
            } else {
                lo = tn;
                glo = gn;
                xlo = xn;
            }
            t = tn;
            g = gn;
            dg = dgn;
            if hi - lo <= 1e-15 * (1.0 + hi.abs()) || gn.abs() <= GAP_TOL {
                break;
            }
        }
        let _ = dlo;
        // The end nearer to touching.
        if glo.abs() < ghi.abs() {
            Some((xlo, lo))
        } else {
            Some((xhi, hi))
        }
    }

    /// Two families equal on the line a · x = b (a unit): along x = xh + u τ each q is a
    /// quadratic over an affine function of u, so q_f = q_h is a cubic in u. Returns its roots
    /// inside both domains as (x, t).
    fn two_line(
        &self,
        f: &CircleFamily,
        h: &CircleFamily,
        a: [f64; 2],
        b: f64,
    ) -> ([([f64; 2], f64); 3], usize) {
        let xh = [a[0] * b, a[1] * b];
        let tau = [-a[1], a[0]];
        let along = |f: &CircleFamily| {
            (f.s, dot(f.p, tau), f.s * b * b + dot(f.p, xh) + f.c, dot(f.g, tau), dot(f.g, xh) + f.e)
        };
        let (a2, a1, a0, e1, e0) = along(f);
        let (c2, c1, c0, d1, d0) = along(h);
        let poly = [
            a2 * d1 - c2 * e1,
            a2 * d0 + a1 * d1 - c2 * e0 - c1 * e1,
            a1 * d0 + a0 * d1 - c1 * e0 - c0 * e1,
            a0 * d0 - c0 * e0,
        ];
        let (roots, nr) = cubic_roots(poly);
        let mut out = [([0.0; 2], 0.0); 3];
        let mut n = 0;
        for &u0 in &roots[..nr] {
            // Polish on q_f − q_h itself (the polynomial form loses digits to cancellation).
            let mut u = u0;
            for _ in 0..3 {
                let x = [xh[0] + u * tau[0], xh[1] + u * tau[1]];
                let phi = f.value(&x) - h.value(&x);
                if !phi.is_finite() || phi == 0.0 {
                    break;
                }
                let (gf, gh) = (f.grad(&x), h.grad(&x));
                let dphi = dot([gf[0] - gh[0], gf[1] - gh[1]], tau);
                if !(dphi != 0.0) {
                    break;
                }
                let un = u - phi / dphi;
                if !un.is_finite() {
                    break;
                }
                u = un;
            }
            let x = [xh[0] + u * tau[0], xh[1] + u * tau[1]];
            let (qf, qh) = (f.value(&x), h.value(&x));
            if qf.is_finite() && qh.is_finite() {
                out[n] = (x, 0.5 * (qf + qh));
                n += 1;
            }
        }
        (out, n)
    }

    /// The all-active points of a support (families first in `ids`): up to three.
    pub(super) fn points(
        &self,
        ids: &[usize],
        t_lo: f64,
        hint: &([f64; 2], f64),
    ) -> ([([f64; 2], f64); 3], usize) {
        let nfam = ids.iter().filter(|&&i| self.is_fam(i)).count();
        let mut out = [([0.0; 2], 0.0); 3];
        let single = match (ids.len(), nfam) {
            (1, 1) => self.one(&self.fams[ids[0]]),
            (2, 1) => {
                let (a, b) = self.line(ids[1]);
                self.one_line(&self.fams[ids[0]], a, b)
            }
            (3, 1) => self.one_corner(&self.fams[ids[0]], self.line(ids[1]), self.line(ids[2])),
            (2, 2) => match self.tie(ids[0], ids[1]) {
                // A tied pair: every point of the tie line is all-active; the one nearest to
                // the hint (the least move from the previous optimum).
                Some((tt, a, u)) => {
                    let tau = dot([hint.0[0] - a[0], hint.0[1] - a[1]], u);
                    Some(([a[0] + tau * u[0], a[1] + tau * u[1]], tt))
                }
                None => self.two(&self.fams[ids[0]], &self.fams[ids[1]], t_lo, &hint.0),
            },
            (3, 2) => {
                let (a, b) = self.line(ids[2]);
                if let Some((tt, p, u)) = self.tie(ids[0], ids[1]) {
                    // The tie line meets the line.
                    let au = dot(a, u);
                    if au == 0.0 {
                        return (out, 0);
                    }
                    let tau = (b - dot(a, p)) / au;
                    out[0] = ([p[0] + tau * u[0], p[1] + tau * u[1]], tt);
                    return (out, 1);
                }
                return self.two_line(&self.fams[ids[0]], &self.fams[ids[1]], a, b);
            }
            (3, 3) => {
                for (i, k, j) in
                    [(ids[0], ids[1], ids[2]), (ids[0], ids[2], ids[1]), (ids[1], ids[2], ids[0])]
                {
                    if let Some((tt, p, u)) = self.tie(i, k) {
                        // The third family at the tie level along the tie line p + τ u:
                        // s τ² + B τ + C = 0 (u a unit vector).
                        let f = &self.fams[j];
                        let qb = 2.0 * f.s * dot(p, u) + dot(f.p, u) - tt * dot(f.g, u);
                        let qc = f.num(&p) - tt * f.den(&p);
                        let mut n = 0;
                        let mut push = |tau: f64| {
                            if tau.is_finite() && n < 3 {
                                out[n] = ([p[0] + tau * u[0], p[1] + tau * u[1]], tt);
                                n += 1;
                            }
                        };
                        if f.s > 0.0 {
                            if let Some(r) = larger_root(f.s, qb, qc) {
                                push(r);
                                if r != 0.0 {
                                    push(qc / (f.s * r));
                                }
                            }
                        } else if qb != 0.0 {
                            push(-qc / qb);
                        }
                        return (out, n);
                    }
                }
                let (x, t) = *hint;
                if t.is_nan() || t == f64::INFINITY {
                    return (out, 0);
                }
                self.three(ids, x, t)
            }
            _ => None,
        };
        match single {
            Some(p) => {
                out[0] = p;
                (out, 1)
            }
            None => (out, 0),
        }
    }
}

/// Real roots of p3 u³ + p2 u² + p1 u + p0 (up to three, each polished by Newton steps).
fn cubic_roots(p: [f64; 4]) -> ([f64; 3], usize) {
    let [p3, p2, p1, p0] = p;
    let scale = p3.abs().max(p2.abs()).max(p1.abs()).max(p0.abs());
    let mut out = [0.0; 3];
    let mut n = 0;
    if !(scale > 0.0) || !scale.is_finite() {
        return (out, 0);
    }
    let push = |u: f64, out: &mut [f64; 3], n: &mut usize| {
        if u.is_finite() && *n < 3 {
            out[*n] = u;
            *n += 1;
        }
    };
    if p3.abs() <= 1e-12 * scale {
        if p2.abs() <= 1e-12 * scale {
            if p1.abs() > 1e-12 * scale {
                push(-p0 / p1, &mut out, &mut n);
            }
        } else {
            let disc = p1 * p1 - 4.0 * p2 * p0;
            if disc >= 0.0 {
                let q = -0.5 * (p1 + p1.signum() * disc.sqrt());
                if q != 0.0 {
                    push(q / p2, &mut out, &mut n);
                    push(p0 / q, &mut out, &mut n);
                } else {
                    push(0.0, &mut out, &mut n);
                }
            }
        }
    } else {
        // Depressed cubic y³ + P y + Q with u = y − b/3.
        let (b, c, d) = (p2 / p3, p1 / p3, p0 / p3);
        let pp = c - b * b / 3.0;
        let qq = 2.0 * b * b * b / 27.0 - b * c / 3.0 + d;
        let disc = qq * qq / 4.0 + pp * pp * pp / 27.0;
        let shift = -b / 3.0;
        if disc > 0.0 {
            let sq = disc.sqrt();
            let y = (-qq / 2.0 + sq).cbrt() + (-qq / 2.0 - sq).cbrt();
            push(y + shift, &mut out, &mut n);
        } else if pp < 0.0 {
            let r = (-pp / 3.0).sqrt();
            let arg = (-qq / (2.0 * r * r * r)).clamp(-1.0, 1.0);
            let phi = arg.acos();
            for k in 0..3 {
                let y = 2.0 * r * ((phi + 2.0 * std::f64::consts::PI * k as f64) / 3.0).cos();
                push(y + shift, &mut out, &mut n);
            }
        } else {
            push(shift, &mut out, &mut n);
        }
    }
    // Newton polish on the original polynomial.
    for u in out[..n].iter_mut() {
        for _ in 0..3 {
            let f = ((p3 * *u + p2) * *u + p1) * *u + p0;
            let df = (3.0 * p3 * *u + 2.0 * p2) * *u + p1;
            if df == 0.0 {
                break;
            }
            let un = *u - f / df;
            if !un.is_finite() {
                break;
            }
            *u = un;
        }
    }
    (out, n)
}
