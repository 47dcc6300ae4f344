//! Three families: damped Newton on their all-active equations q_i(x) − t = 0 ([`Ctx::three`]),
//! and the closed-form 3 × 3 solves it and the multiplier tests share (the Newton step,
//! [`Ctx::newton_step`]; the weights of a support, [`weights3`]).

use super::*;

impl Ctx<'_> {
    /// Residuals q_k − t of three families at (x, t), their gradients and the largest
    /// residual's size; None outside a member's domain. (Always inlined: returned through
    /// memory, its 80-byte result was reloaded before its stores had landed, a
    /// store-forwarding stall on every Newton step.)
    #[inline(always)]
    fn residuals(&self, ids: &[usize], x: &[f64; 2], t: f64) -> Option<([f64; 3], [[f64; 2]; 3], f64)> {
        let mut g = [[0.0; 2]; 3];
        let mut r = [0.0; 3];
        let mut worst: f64 = 0.0;
        for k in 0..3 {
            // q − t and ∇q.
            let (q, gk) = self.fams[ids[k]].value_grad(x)?;
            r[k] = q - t;
            g[k] = gk;
            worst = acc_max(worst, r[k].abs());
        }
        if !(worst.is_finite() && t.is_finite()) {
            return None;
        }
        Some((r, g, worst))
    }

    /// The Newton step (δx, δt) of q_k(x) − t = 0, k = 0, 1, 2, from residuals `r` and gradients
    /// `g`: rows g_k · δx − δt = r_k, solved by eliminating δt (differences of the rows, a 2 × 2
    /// system), with the relative singularity test of [`weights3`] on the full matrix.
    #[inline]
    pub(super) fn newton_step(r: &[f64; 3], g: &[[f64; 2]; 3]) -> Option<[f64; 3]> {
        let (u, v) = ([g[1][0] - g[0][0], g[1][1] - g[0][1]], [g[2][0] - g[0][0], g[2][1] - g[0][1]]);
        let det = u[0] * v[1] - u[1] * v[0];
        let row2 = |k: usize| g[k][0] * g[k][0] + g[k][1] * g[k][1] + 1.0;
        let col2 = |i: usize| g[0][i] * g[0][i] + g[1][i] * g[1][i] + g[2][i] * g[2][i];
        // det² > 1e-26 min(rows, columns), as two comparisons (the same for NaNs too, without
        // the NaN handling of `f64::min`).
        let d2 = det * det;
        if !(d2 > 1e-26 * (row2(0) * row2(1) * row2(2)) || d2 > 1e-26 * (col2(0) * col2(1) * 3.0)) {
            return None;
        }
        let (b0, b1) = (r[1] - r[0], r[2] - r[0]);
        let inv = 1.0 / det;
        let dx = [(b0 * v[1] - b1 * u[1]) * inv, (u[0] * b1 - v[0] * b0) * inv];
        Some([dx[0], dx[1], g[0][0] * dx[0] + g[0][1] * dx[1] - r[0]])
    }

    /// Damped Newton on the all-active equations of three families from x, at the level `t`
    /// raised to the first family's value there (by at most 1 + |t|), or at the largest of the
    /// three values for t = −inf: full steps while they reduce the largest residual relative
    /// to 1 + |t| (the merit; compared without dividing) and stay in the members' domains,
    /// halved otherwise.
    pub(super) fn three(&self, ids: &[usize], mut x: [f64; 2], t: f64) -> Option<([f64; 2], f64)> {
        debug_assert!(ids.len() == 3 && ids.iter().all(|&i| self.is_fam(i)));
        // The values at x (residuals at level 0), then the start level.
        let (mut r, mut jac, _) = self.residuals(ids, &x, 0.0)?;
        let mut t = if t == f64::NEG_INFINITY {
            r[0].max(r[1]).max(r[2])
        } else {
            t.max(r[0].min(t + 1.0 + t.abs()))
        };
        let mut worst: f64 = 0.0;
        for rk in &mut r {
            *rk -= t;
            worst = acc_max(worst, rk.abs());
        }
        if !worst.is_finite() {
            return None;
        }
        let mut signs_checked = false;
        for _ in 0..NEWTON_ITERS {
            // The merit is worst / scale.
            let scale = 1.0 + t.abs();
            if worst <= NEWTON_TOL * scale {
                return Some((x, t));
            }
            if !signs_checked && worst <= NEWTON_EARLY * scale {
                // (Once: the multipliers change little over the remaining steps.)
                signs_checked = true;
                // Near the all-active point the multipliers are those of the gradients here:
                // clearly negative ones mean these three are not a support (the caller would
                // reject the point for them), so the remaining steps are not worth taking.
                if let Some(w) = weights3(&jac, [1.0; 3]) {
                    let wmax = w.iter().fold(0.0f64, |m, &a| acc_max(m, a.abs()));
                    if w.iter().any(|&a| a < -EARLY_SIGN * wmax) {
                        return None;
                    }
                }
            }
            let step = Self::newton_step(&r, &jac)?;
            if worst <= NEWTON_BLIND * scale {
                // Quadratic convergence: the full step lands at the rounding floor. It is not
                // evaluated here: the caller checks every member's activity at the point.
                return Some(([x[0] - step[0], x[1] - step[1]], t - step[2]));
            }
            let mut alpha = 1.0;
            let mut accepted = false;
            for _ in 0..NEWTON_HALVINGS {
                let xn = [x[0] - alpha * step[0], x[1] - alpha * step[1]];
                let tn = t - alpha * step[2];
                if let Some((rn, jn, wn)) = self.residuals(ids, &xn, tn) {
                    // Merits compared by cross-multiplying: wn / scale_n < worst / scale.
                    let scale_n = 1.0 + tn.abs();
                    if wn * scale < worst * scale_n {
                        let stalled = wn * scale > 0.5 * worst * scale_n && worst < 1e-10 * scale;
                        x = xn;
                        t = tn;
                        r = rn;
                        jac = jn;
                        worst = wn;
                        accepted = true;
                        if stalled {
                            // Rounding floor: converged as far as it goes.
                            return Some((x, t));
                        }
                        break;
                    }
                }
                alpha *= 0.5;
            }
            if !accepted {
                return if worst < 1e-10 * (1.0 + t.abs()) { Some((x, t)) } else { None };
            }
        }
        None
    }
}

/// The weights w of three support members with Σ w_k v_k = 0 and Σ f_k w_k = 1 (v_k: the
/// gradient of a family or the normal of a line; f_k: 1 for a family, 0 for a line): the 3 × 3
/// system with rows (v_kx), (v_ky), (f_k) and right-hand side (0, 0, 1). Its solution is the
/// third column of the inverse: the cofactors of the third row, (v_1 × v_2, v_2 × v_0,
/// v_0 × v_1), over the determinant Σ f_k (cofactor k). None when the matrix is singular to
/// working precision (|det| far below the Hadamard bounds of its rows and of its columns).
pub(super) fn weights3(v: &[[f64; 2]; 3], f: [f64; 3]) -> Option<[f64; 3]> {
    let cross = |a: [f64; 2], b: [f64; 2]| a[0] * b[1] - a[1] * b[0];
    let c = [cross(v[1], v[2]), cross(v[2], v[0]), cross(v[0], v[1])];
    let det = f[0] * c[0] + f[1] * c[1] + f[2] * c[2];
    let row2 = |i: usize| v[0][i] * v[0][i] + v[1][i] * v[1][i] + v[2][i] * v[2][i];
    let col2 = |k: usize| v[k][0] * v[k][0] + v[k][1] * v[k][1] + f[k] * f[k];
    // det² > 1e-26 min(rows, columns), as in `Ctx::newton_step`.
    let d2 = det * det;
    if !(d2 > 1e-26 * (row2(0) * row2(1) * (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]))
        || d2 > 1e-26 * (col2(0) * col2(1) * col2(2)))
    {
        return None;
    }
    let inv = 1.0 / det;
    Some([c[0] * inv, c[1] * inv, c[2] * inv])
}
