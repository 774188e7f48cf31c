//! RLS-PA with forgetting (eq. learning_gain and the theta update) and the propagation of
//! E\[theta_tilde\] and Sigma_theta (eq. msee_theta), for x(k+1) = Phi(k) theta with
//! Phi = I_N (x) varphi^T (eq. Phi).
//!
//! Two drift models (`Drift`): the paper's deterministic drift d_theta, whose bias terms make
//! Sigma_theta grow quadratically in directions the data does not excite, and the bounded
//! default: a zero-mean drift of variance q = d_theta^2 per step and parameter (E\[theta_tilde\]
//! stays zero) with every parameter's variance capped at `cap` by the congruence
//! Sigma <- S Sigma S, S = diag(min(1, sqrt(cap_i / Sigma_ii))), which keeps Sigma_theta
//! symmetric PSD and bounds every entry by the cap (|Sigma_ij| <= sqrt(Sigma_ii Sigma_jj)).
//! With d_theta = 0 and the cap inactive both are eq. msee_theta.
//!
//! Structure used for speed: with F(0) = I_N (x) F_p, Sigma_theta(0) = I_N (x) A,
//! W = w I and a uniform d_theta, the recursion keeps
//!   F = I_N (x) f,  Sigma_theta = I_N (x) A + 1 1^T (x) B,  E\[theta_tilde\] = 1_N (x) e,
//! exactly (every term of eq. msee_theta maps this form to itself), so a step costs O(P^2)
//! with P the number of features, whatever the number N of predicted states.
//! Derivation: Phi^T Phi = I (x) varphi varphi^T; F(k+1) Phi^T Phi = I (x) g varphi^T with
//! g = f(k+1) varphi = f varphi / (lambda + varphi^T f varphi); Sigma_H = a I + b 1 1^T with
//! a = varphi^T A varphi + w, b = varphi^T B varphi.

// Matrix products take the matrix by reference: by value a fixed-size P x P matrix is copied
// first (26 kB for the network model's P = 33, measured as 45% of an exploring step).
#![allow(clippy::op_ref)]

use crate::config::{CovNorm, Drift};
use crate::wide::wide_kernel;
use nalgebra::{SMatrix, SVector};
use serde::{Deserialize, Serialize};

/// Fixed settings of the recursion.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RlsParams<const P: usize> {
    /// Forgetting factor lambda.
    pub lambda: f64,
    /// W = w I.
    pub w: f64,
    /// d_theta per feature (zero on features whose parameters are known).
    pub d_theta: SVector<f64, P>,
    /// How the drift enters Sigma_theta.
    pub drift: Drift,
    /// Bounded drift: variance cap per feature's parameters (zero on known features).
    pub cap: SVector<f64, P>,
    /// Anti-windup bound on trace(f): above it a step uses lambda = 1.
    pub f_trace_max: f64,
    /// N, the number of predicted state entries (rows of Phi).
    pub rows: usize,
}

/// Learning gain and parameter-error statistics, in the structured form above.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Covariance<const P: usize> {
    /// F = I_N (x) f.
    pub f: SMatrix<f64, P, P>,
    /// Sigma_theta = I_N (x) a + 1 1^T (x) b.
    pub a: SMatrix<f64, P, P>,
    /// See `a`.
    pub b: SMatrix<f64, P, P>,
    /// E\[theta_tilde\] = 1_N (x) e.
    pub e: SVector<f64, P>,
}

/// m x as nalgebra's product computes it, column by column (x_0 m_0, then + x_j m_j), so the
/// same bits; inlined always, so that the kernels' wide clones (`crate::wide`) compile it with
/// their registers (nalgebra's product is a call that the compiler does not inline there).
#[inline(always)]
fn mat_vec<const P: usize>(m: &SMatrix<f64, P, P>, x: &SVector<f64, P>) -> SVector<f64, P> {
    let cols = m.as_slice();
    let mut y = [0.0; P];
    for j in 0..P {
        let (c, xj): (&[f64; P], f64) = (cols[j * P..][..P].try_into().expect("a column"), x[j]);
        if j == 0 {
            for i in 0..P {
                y[i] = xj * c[i];
            }
        } else {
            for i in 0..P {
                y[i] += xj * c[i];
            }
        }
    }
    SVector::from(y)
}

/// Gain vector g = f(k+1) varphi and the effective forgetting factor of one step.
#[inline]
fn gain<const P: usize>(
    f: &SMatrix<f64, P, P>,
    phi: &SVector<f64, P>,
    params: &RlsParams<P>,
) -> (SVector<f64, P>, SVector<f64, P>, f64, f64) {
    gain_with_trace(f, f.trace(), phi, params)
}

/// `gain` with trace(f) already known (the exploration's candidates share one f).
#[inline]
fn gain_with_trace<const P: usize>(
    f: &SMatrix<f64, P, P>,
    f_trace: f64,
    phi: &SVector<f64, P>,
    params: &RlsParams<P>,
) -> (SVector<f64, P>, SVector<f64, P>, f64, f64) {
    let fphi = mat_vec(f, phi);
    let (g, s, lambda) = gain_of(&fphi, phi, f_trace, params);
    (g, fphi, s, lambda)
}

/// `gain_with_trace` with f varphi already known: (g, varphi^T f varphi, lambda).
#[inline(always)]
fn gain_of<const P: usize>(
    fphi: &SVector<f64, P>,
    phi: &SVector<f64, P>,
    f_trace: f64,
    params: &RlsParams<P>,
) -> (SVector<f64, P>, f64, f64) {
    let s = phi.dot(fphi);
    let mut lambda = params.lambda;
    if lambda < 1.0 {
        // trace of f(k+1) with forgetting; suspend forgetting (anti-windup) above the bound.
        let tr = (f_trace - fphi.norm_squared() / (lambda + s)) / lambda;
        if tr > params.f_trace_max {
            lambda = 1.0;
        }
    }
    let g = fphi / (lambda + s);
    (g, s, lambda)
}

/// Whether every entry of `m` is +0 or -0 (== 0.0), by or-ing the bits without the sign: no
/// early exit, so the loop vectorises (this runs on P x P matrices several times a step).
#[inline]
fn all_zero<const P: usize>(m: &SMatrix<f64, P, P>) -> bool {
    m.as_slice().iter().fold(0u64, |acc, x| acc | x.to_bits()) & !(1u64 << 63) == 0
}

/// Symmetric rank-two update m <- post(m - u g^T - g u^T + c g g^T + extra(i, j)) in place:
/// each upper-triangle entry is read once and written to both triangles, so the result is
/// exactly symmetric (and no matrix is copied: this is the estimator's inner loop).
#[inline]
fn joseph_in_place<const P: usize>(
    m: &mut SMatrix<f64, P, P>,
    u: &SVector<f64, P>,
    g: &SVector<f64, P>,
    c: f64,
    extra: impl Fn(usize, usize) -> f64,
    post: impl Fn(f64) -> f64,
) {
    for j in 0..P {
        for i in 0..=j {
            let v = post(m[(i, j)] - u[i] * g[j] - g[i] * u[j] + c * g[i] * g[j] + extra(i, j));
            m[(i, j)] = v;
            m[(j, i)] = v;
        }
    }
}

impl<const P: usize> Covariance<P> {
    /// Becomes a copy of `other` in place (`clone_from` of a derived `Clone` builds the copy
    /// and moves it: three passes over 35 kB for the network model's statistics). B is not
    /// written when it is zero in both (the bounded drift's case): the same values.
    pub fn copy_from(&mut self, other: &Self) {
        self.f.as_mut_slice().copy_from_slice(other.f.as_slice());
        self.a.as_mut_slice().copy_from_slice(other.a.as_slice());
        if !(all_zero(&other.b) && all_zero(&self.b)) {
            self.b.copy_from(&other.b);
        }
        self.e = other.e;
    }

    /// F(0) = f0 I, Sigma_theta(0) = sigma0 I, E[theta_tilde(0)] = 0, on the features where
    /// `mask` is 1 (zero elsewhere: those parameters are known).
    pub fn initial(mask: &SVector<f64, P>, f0: f64, sigma0: f64) -> Self {
        Covariance {
            f: SMatrix::from_diagonal(&(mask * f0)),
            a: SMatrix::from_diagonal(&(mask * sigma0)),
            b: SMatrix::zeros(),
            e: SVector::zeros(),
        }
    }

    /// Sigma_H(k+1) = Phi Sigma_theta Phi^T + W = a I + b 1 1^T; returns (a, b).
    pub fn output_covariance(&self, phi: &SVector<f64, P>, w: f64) -> (f64, f64) {
        (phi.dot(&(&self.a * phi)) + w, phi.dot(&(&self.b * phi)))
    }

    /// One step of eqs. learning_gain, E\[theta_tilde\] and msee_theta with regressor varphi
    /// (bounded drift: the zero-mean variant and the cap, see the module doc). Returns the
    /// new statistics and g = f(k+1) varphi (the theta update's gain).
    pub fn propagate(
        &self,
        phi: &SVector<f64, P>,
        params: &RlsParams<P>,
    ) -> (Self, SVector<f64, P>) {
        let mut next = self.clone();
        let g = next.propagate_in_place(phi, params);
        (next, g)
    }

    wide_kernel! {
        /// `propagate`, updating these statistics in place; returns g.
        pub fn propagate_in_place(
            &mut self,
            phi: &SVector<f64, P>,
            params: &RlsParams<P>,
        ) -> SVector<f64, P> = propagate_in_place_wide / propagate_in_place_portable;
    }

    #[inline(always)]
    fn propagate_in_place_portable(
        &mut self,
        phi: &SVector<f64, P>,
        params: &RlsParams<P>,
    ) -> SVector<f64, P> {
        let (g, fphi, s, lambda) = gain(&self.f, phi, params);
        let zero = SVector::zeros();
        let c = -1.0 / (lambda + s);
        if lambda == 1.0 {
            // v / 1 = v: the same bits without a division per entry (forgetting suspended).
            joseph_in_place(&mut self.f, &zero, &fphi, c, |_, _| 0.0, |v| v);
        } else {
            joseph_in_place(&mut self.f, &zero, &fphi, c, |_, _| 0.0, |v| v / lambda);
        }
        let zero_b = all_zero(&self.b);
        let ua = mat_vec(&self.a, phi);
        let ub = if zero_b { zero } else { &self.b * phi };
        let (sa, sb) = (phi.dot(&ua) + params.w, phi.dot(&ub));
        let d = &params.d_theta;
        let keep = |v: f64| v;
        match params.drift {
            Drift::Paper => {
                // E[theta_tilde(k+1)] = (I - F(k+1) Phi^T Phi) E[theta_tilde(k)] + d_theta.
                let e = self.e - g * phi.dot(&self.e) + d;
                joseph_in_place(&mut self.a, &ua, &g, sa, |_, _| 0.0, keep);
                joseph_in_place(
                    &mut self.b,
                    &ub,
                    &g,
                    sb,
                    |i, j| e[i] * d[j] + d[i] * e[j] - d[i] * d[j],
                    keep,
                );
                self.e = e;
            }
            Drift::Bounded => {
                // Zero-mean drift: no bias term, q = d_theta^2 on the diagonal (each block).
                self.e -= g * phi.dot(&self.e);
                let q = |i: usize, j: usize| if i == j { d[i] * d[i] } else { 0.0 };
                joseph_in_place(&mut self.a, &ua, &g, sa, q, keep);
                // B = 0 stays exactly +0 (every term of its update is a signed zero added to
                // +0): skipped, the same bits.
                if !zero_b {
                    joseph_in_place(&mut self.b, &ub, &g, sb, |_, _| 0.0, keep);
                }
                let scale = cap_scale(&self.a, &self.b, &params.cap);
                // Only the parameters above their cap are scaled (their rows and columns);
                // B = 0 stays +0.
                for i in (0..P).filter(|&i| scale[i] < 1.0) {
                    for j in 0..P {
                        let k = if j == i { scale[i] } else { 1.0 };
                        self.a[(i, j)] *= scale[i] * k;
                        if !zero_b {
                            self.b[(i, j)] *= scale[i] * k;
                        }
                        if j != i {
                            self.a[(j, i)] *= scale[i];
                            if !zero_b {
                                self.b[(j, i)] *= scale[i];
                            }
                        }
                    }
                }
            }
        }
        g
    }

    /// ||Sigma_theta|| after one more step with regressor varphi, without building it: the
    /// exploration objective J(u) = ||Sigma_theta(k+2)|| (eqs. risk_seeking, risk_averse).
    pub fn norm_after(&self, phi: &SVector<f64, P>, params: &RlsParams<P>, norm: CovNorm) -> f64 {
        let (g, _, _, _) = gain(&self.f, phi, params);
        self.norm_after_with_gain(phi, &g, None, params, norm)
    }

    /// `norm_after` with the gain g = f(k+1) varphi already computed. `zero_b`: B = 0 and
    /// A varphi is known (the bounded drift keeps B = 0 from its initial statistics), so the
    /// B terms, all exactly zero, are skipped: the same value with a third of the work.
    #[inline]
    fn norm_after_with_gain(
        &self,
        phi: &SVector<f64, P>,
        g: &SVector<f64, P>,
        zero_b: Option<&SVector<f64, P>>,
        params: &RlsParams<P>,
        norm: CovNorm,
    ) -> f64 {
        let g = *g;
        if let (Some(ua), CovNorm::Frobenius, Drift::Bounded) = (zero_b, norm, params.drift) {
            return self.frobenius_after_without_b(phi, &g, ua, params);
        }
        let ua = &self.a * phi;
        let ub = &self.b * phi;
        let (sa, sb) = (phi.dot(&ua) + params.w, phi.dot(&ub));
        let d = &params.d_theta;
        let n = params.rows as f64;
        // Entry (i, j) of the updated A and B, as `propagate` writes them (before the cap).
        let (paper, e) = match params.drift {
            Drift::Paper => (true, self.e - g * phi.dot(&self.e) + d),
            Drift::Bounded => (false, SVector::zeros()),
        };
        let entry = |i: usize, j: usize| {
            let mut a = self.a[(i, j)] - ua[i] * g[j] - g[i] * ua[j] + sa * g[i] * g[j];
            let mut b = self.b[(i, j)] - ub[i] * g[j] - g[i] * ub[j] + sb * g[i] * g[j];
            if paper {
                b += e[i] * d[j] + d[i] * e[j] - d[i] * d[j];
            } else if i == j {
                a += d[i] * d[i];
            }
            (a, b)
        };
        let scale = if paper {
            SVector::from_element(1.0)
        } else {
            let diag = SVector::<f64, P>::from_fn(|i, _| {
                let (a, b) = entry(i, i);
                a + b
            });
            SVector::<f64, P>::from_fn(|i, _| cap_factor(diag[i], params.cap[i]))
        };
        match norm {
            CovNorm::Trace => {
                let mut tr = 0.0;
                for i in 0..P {
                    let (a, b) = entry(i, i);
                    tr += (a + b) * scale[i] * scale[i];
                }
                n * tr
            }
            CovNorm::Frobenius => {
                // Both updated matrices are symmetric: sum the upper triangle, off-diagonal
                // entries twice (half the work of the full double loop).
                let (mut sum_ab, mut sum_b) = (0.0, 0.0);
                for j in 0..P {
                    let (mut col_ab, mut col_b) = (0.0, 0.0);
                    for i in 0..j {
                        let (a, b) = entry(i, j);
                        let k = scale[i] * scale[j];
                        let (ab, b) = ((a + b) * k, b * k);
                        col_ab += ab * ab;
                        col_b += b * b;
                    }
                    let (a, b) = entry(j, j);
                    let k = scale[j] * scale[j];
                    let (ab, b) = ((a + b) * k, b * k);
                    sum_ab += 2.0 * col_ab + ab * ab;
                    sum_b += 2.0 * col_b + b * b;
                }
                (n * sum_ab + (n * n - n) * sum_b).max(0.0).sqrt()
            }
        }
    }

    /// The Frobenius branch of `norm_after_with_gain` (bounded drift) for B = 0, with
    /// ua = A varphi: entry by entry as there, without the B terms, each of which is zero.
    #[inline]
    fn frobenius_after_without_b(
        &self,
        phi: &SVector<f64, P>,
        g: &SVector<f64, P>,
        ua: &SVector<f64, P>,
        params: &RlsParams<P>,
    ) -> f64 {
        let sa = phi.dot(ua) + params.w;
        let d = &params.d_theta;
        let n = params.rows as f64;
        let entry = |i: usize, j: usize| {
            let a = self.a[(i, j)] - ua[i] * g[j] - g[i] * ua[j] + sa * g[i] * g[j];
            if i == j {
                a + d[i] * d[i]
            } else {
                a
            }
        };
        let scale = SVector::<f64, P>::from_fn(|i, _| cap_factor(entry(i, i), params.cap[i]));
        let mut sum = 0.0;
        for j in 0..P {
            let mut col = 0.0;
            for i in 0..j {
                let a = entry(i, j) * (scale[i] * scale[j]);
                col += a * a;
            }
            let a = entry(j, j) * (scale[j] * scale[j]);
            sum += 2.0 * col + a * a;
        }
        (n * sum).max(0.0).sqrt()
    }

    /// The expected information gain about theta of the observation with regressor varphi,
    /// log det(I + Phi Sigma_theta Phi^T / w) with Phi Sigma_theta Phi^T = a I + b 1 1^T
    /// (a = varphi^T A varphi, b = varphi^T B varphi), whose eigenvalues are a (N - 1 times)
    /// and a + N b: (N - 1) ln(1 + a / w) + ln(1 + (a + N b) / w).
    pub fn information_after(&self, phi: &SVector<f64, P>, params: &RlsParams<P>) -> f64 {
        let n = params.rows as f64;
        let a = phi.dot(&(&self.a * phi)).max(0.0);
        let b = phi.dot(&(&self.b * phi));
        let w = params.w;
        (n - 1.0) * (a / w).ln_1p() + ((a + n * b).max(0.0) / w).ln_1p()
    }

    /// ||Sigma_theta|| of the current statistics.
    pub fn norm(&self, rows: usize, norm: CovNorm) -> f64 {
        let n = rows as f64;
        match norm {
            CovNorm::Trace => n * (self.a.trace() + self.b.trace()),
            CovNorm::Frobenius => {
                // With B = 0, A + B is A entry by entry: the same sums without the copy.
                let (ab, b2) = if all_zero(&self.b) {
                    (self.a.norm_squared(), 0.0)
                } else {
                    ((self.a + self.b).norm_squared(), self.b.norm_squared())
                };
                (n * ab + (n * n - n) * b2).sqrt()
            }
        }
    }

    /// The full (N P) x (N P) Sigma_theta, theta ordered row by row of C (theta = [C_1 .. C_N]).
    pub fn sigma_theta_full(&self, rows: usize) -> nalgebra::DMatrix<f64> {
        let mut m = nalgebra::DMatrix::zeros(rows * P, rows * P);
        for bi in 0..rows {
            for bj in 0..rows {
                for i in 0..P {
                    for j in 0..P {
                        let diag = if bi == bj { self.a[(i, j)] } else { 0.0 };
                        m[(bi * P + i, bj * P + j)] = diag + self.b[(i, j)];
                    }
                }
            }
        }
        m
    }

    /// Replaces Sigma_theta by `full`, (N P) x (N P) with N = `rows` (theta ordered row by row
    /// of C). It must be finite, symmetric, positive semi-definite, of the form
    /// I_N (x) A + 1 1^T (x) B that the recursion keeps, and zero on the known features
    /// (`mask` 0); otherwise the error names what is wrong and nothing changes.
    pub fn set_sigma_theta_full(
        &mut self,
        full: &nalgebra::DMatrix<f64>,
        rows: usize,
        mask: &SVector<f64, P>,
    ) -> crate::error::Result<()> {
        use crate::error::Error;
        let np = rows * P;
        if full.nrows() != np || full.ncols() != np {
            return Err(Error::input(
                "sigma_theta",
                format!(
                    "must be {np} x {np}, got {} x {}",
                    full.nrows(),
                    full.ncols()
                ),
            ));
        }
        if full.iter().any(|v| !v.is_finite()) {
            return Err(Error::input("sigma_theta", "must be finite"));
        }
        let scale = full.amax().max(f64::MIN_POSITIVE);
        let tol = 1e-9 * scale;
        let block = |bi: usize, bj: usize| {
            SMatrix::<f64, P, P>::from_fn(|r, c| full[(bi * P + r, bj * P + c)])
        };
        let b = if rows > 1 {
            block(0, 1)
        } else {
            SMatrix::zeros()
        };
        let a = block(0, 0) - b;
        for bi in 0..rows {
            for bj in 0..rows {
                let expect = if bi == bj { a + b } else { b };
                if (block(bi, bj) - expect).amax() > tol {
                    return Err(Error::input(
                        "sigma_theta",
                        format!("block ({bi}, {bj}) breaks the I (x) A + 1 1^T (x) B structure"),
                    ));
                }
            }
        }
        if (full - full.transpose()).amax() > tol {
            return Err(Error::input("sigma_theta", "must be symmetric"));
        }
        for r in 0..P {
            for c in 0..P {
                if (mask[r] == 0.0 || mask[c] == 0.0)
                    && (a[(r, c)].abs() > tol || b[(r, c)].abs() > tol)
                {
                    return Err(Error::input(
                        "sigma_theta",
                        format!(
                            "feature {} is known under this uncertainty: its covariance must be zero",
                            r.min(c)
                        ),
                    ));
                }
            }
        }
        let min_eig = full.clone().symmetric_eigenvalues().min();
        if min_eig < -tol {
            return Err(Error::input(
                "sigma_theta",
                format!("must be positive semi-definite (eigenvalue {min_eig})"),
            ));
        }
        let sym = |m: SMatrix<f64, P, P>| (m + m.transpose()) * 0.5;
        let masked = |m: SMatrix<f64, P, P>| {
            SMatrix::<f64, P, P>::from_fn(|r, c| m[(r, c)] * mask[r] * mask[c])
        };
        self.a = masked(sym(a));
        self.b = masked(sym(b));
        Ok(())
    }

    /// Whether every entry is finite.
    pub fn is_finite(&self) -> bool {
        use crate::finite::all_finite;
        all_finite(self.f.as_slice())
            && all_finite(self.a.as_slice())
            && all_finite(self.b.as_slice())
            && all_finite(self.e.as_slice())
    }
}

/// The cap's scale factor for one parameter of variance `var`: min(1, sqrt(cap / var)).
#[inline]
fn cap_factor(var: f64, cap: f64) -> f64 {
    if var > cap {
        (cap / var).sqrt()
    } else {
        1.0
    }
}

/// S = diag(cap_factor(A_ii + B_ii, cap_i)): the diagonal of Sigma_theta is A_ii + B_ii in
/// every block, so one S for all blocks keeps the structured form.
#[inline]
fn cap_scale<const P: usize>(
    a: &SMatrix<f64, P, P>,
    b: &SMatrix<f64, P, P>,
    cap: &SVector<f64, P>,
) -> SVector<f64, P> {
    SVector::from_fn(|i, _| cap_factor(a[(i, i)] + b[(i, i)], cap[i]))
}

/// The exploration objective's view of Sigma_theta(k+1): the statistics and, for the bounded
/// drift's Frobenius norm, the sums that do not depend on the candidate, so that each candidate
/// costs five P x P products instead of the entry-by-entry update.
///
/// With M = A + B, v = (A + B) varphi, s = varphi^T (A + B) varphi + w and Q = diag(q), the
/// updated X = A' + B' = M - v g^T - g v^T + s g g^T + Q has
///   ||X||^2 = ||M||^2 - 4 g^T M v + 2 s g^T M g + 2 |v|^2 |g|^2 + 2 (v.g)^2
///             - 4 s (v.g) |g|^2 + s^2 |g|^4 + 2 sum_i q_i X0_ii + sum_i q_i^2
/// (X0 = X - Q), and B' likewise without Q; the cap's scaling only changes the rows and
/// columns of the capped parameters, whose entries are then corrected one by one.
#[derive(Clone, Debug)]
pub struct NextStep<const P: usize> {
    /// Sigma_theta(k+1) statistics.
    pub cov: Covariance<P>,
    m: SMatrix<f64, P, P>,
    m2: f64,
    b2: f64,
    /// trace(f), the same for every candidate.
    f_trace: f64,
    /// B = 0 exactly, the bounded drift's case (its recursion maps B = 0 to B = 0 and the
    /// statistics start there): every B term of a candidate is zero and is skipped, which
    /// gives the same bits with two of the five products (and M = A).
    zero_b: bool,
}

impl<const P: usize> NextStep<P> {
    /// The view of `cov`.
    pub fn new(cov: Covariance<P>) -> Self {
        let mut next = NextStep {
            cov,
            m: SMatrix::zeros(),
            m2: 0.0,
            b2: 0.0,
            f_trace: 0.0,
            zero_b: false,
        };
        next.derive();
        next
    }

    /// Becomes `NextStep::new(cov.propagate(phi, params).0)`, the same values, in place: no
    /// P x P statistics are moved (26 kB for the network model's, per person and step).
    pub fn set_after(&mut self, cov: &Covariance<P>, phi: &SVector<f64, P>, params: &RlsParams<P>) {
        self.cov.copy_from(cov);
        self.cov.propagate_in_place(phi, params);
        self.derive();
    }

    /// What the view keeps besides the statistics, from them: whether B = 0, M = A + B (not
    /// stored when B = 0: `m` is A then), ||M||^2, ||B||^2 and trace(f).
    fn derive(&mut self) {
        self.zero_b = all_zero(&self.cov.b);
        if !self.zero_b {
            self.m.copy_from(&self.cov.a);
            self.m += &self.cov.b;
        }
        self.m2 = self.m().norm_squared();
        self.b2 = if self.zero_b {
            0.0
        } else {
            self.cov.b.norm_squared()
        };
        self.f_trace = self.cov.f.trace();
    }

    /// Whether B = 0 (then M = A): the bounded drift's case.
    pub fn b_is_zero(&self) -> bool {
        self.zero_b
    }

    /// M = A + B, whose quadratic forms are the person's predictive variances (A itself when
    /// B = 0: A + 0 is A entry by entry).
    pub fn m(&self) -> &SMatrix<f64, P, P> {
        if self.zero_b {
            &self.cov.a
        } else {
            &self.m
        }
    }

    wide_kernel! {
        /// The products of a candidate regressor with f and M, by two P x P products
        /// (`estimate::candidates::AffineCandidates` makes them from an affine map instead).
        pub fn products(&self, phi: &SVector<f64, P>) -> CandidateProducts<P>
            = products_wide / products_portable;
    }

    #[inline(always)]
    fn products_portable(&self, phi: &SVector<f64, P>) -> CandidateProducts<P> {
        CandidateProducts {
            phi: *phi,
            fphi: mat_vec(&self.cov.f, phi),
            m_phi: mat_vec(self.m(), phi),
            ahat_fphi: None,
        }
    }

    /// `information_after` from the candidate's products (a = varphi^T M varphi; with B = 0
    /// that is varphi^T A varphi, otherwise the B term is taken as there).
    pub fn information_after_products(
        &self,
        c: &CandidateProducts<P>,
        params: &RlsParams<P>,
    ) -> f64 {
        if !self.zero_b {
            return self.cov.information_after(&c.phi, params);
        }
        information_gain(c.phi.dot(&c.m_phi).max(0.0), params)
    }

    /// `variance_reduction_after` from the candidate's products.
    pub fn variance_reduction_products(
        &self,
        c: &CandidateProducts<P>,
        params: &RlsParams<P>,
        future: &[EvaluationPoint<P>],
    ) -> f64 {
        let (g, _, _) = gain_of(&c.fphi, &c.phi, self.f_trace, params);
        let s = c.phi.dot(&c.m_phi) + params.w;
        self.variance_reduction_from(&c.phi, &g, &c.m_phi, s, params, future)
    }

    wide_kernel! {
        /// J = ||Sigma_theta(k+2)||_F under the bounded drift with B = 0 (`b_is_zero`), from the
        /// candidate's products and the step's `SquaredEntries`: the entrywise sum of
        /// `norm_after` expanded so that a candidate costs O(P K + P n_c) (K the map's columns,
        /// n_c the capped parameters) instead of the P^2 / 2 entries of the update
        /// (docs/design.md, "The network model's exploring step"). With Ahat = A + Q,
        /// Q = diag(d_theta^2), v = A varphi, s = varphi^T v + w, the update
        /// X = Ahat - v g^T - g v^T + s g g^T, the cap's S = diag(sigma_i) and omega_i = sigma_i^2,
        ///   ||S X S||^2 = omega^T H omega - 4 (omega o v)^T Ahat (omega o g)
        ///     + 2 s (omega o g)^T Ahat (omega o g) + 2 <v,v> <g,g> + 2 <v,g>^2
        ///     - 4 s <v,g> <g,g> + s^2 <g,g>^2,
        /// H = Ahat o Ahat, <a,b> = sum_i omega_i a_i b_i. Only the capped parameters have
        /// omega_i < 1: with e = 1 - omega, omega^T H omega = 1^T H 1 - 2 e^T H 1 + e^T H e and
        /// Ahat (omega o g) = Ahat g - Ahat (e o g), sums over the capped columns only. The cap
        /// shrinks a variance that one step raised by q_i at most, so e_i is small (about 1e-4 on
        /// the bench's scene) and these differences lose nothing; past e_i = 1/2 the weighted
        /// products are taken directly.
        pub fn frobenius_after_expanded(
            &self,
            c: &CandidateProducts<P>,
            sums: &SquaredEntries<P>,
            params: &RlsParams<P>,
        ) -> f64 = frobenius_after_expanded_wide / frobenius_after_expanded_portable;
    }

    #[inline(always)]
    fn frobenius_after_expanded_portable(
        &self,
        c: &CandidateProducts<P>,
        sums: &SquaredEntries<P>,
        params: &RlsParams<P>,
    ) -> f64 {
        debug_assert!(self.zero_b && params.drift == Drift::Bounded);
        let (g, s_f, lambda) = gain_of(&c.fphi, &c.phi, self.f_trace, params);
        let v = &c.m_phi;
        let s = c.phi.dot(v) + params.w;
        let a = &self.cov.a;
        let d = &params.d_theta;
        // omega_i = cap_factor^2 = cap_i / X_ii where capped (no square root needed), and
        // e_i = 1 - omega_i = (X_ii - cap_i) / X_ii.
        let (mut capped, mut n_c, mut e_max) = ([0usize; P], 0, 0.0f64);
        let mut e = SVector::<f64, P>::zeros();
        let omega = SVector::<f64, P>::from_fn(|i, _| {
            let x = a[(i, i)] + d[i] * d[i] - 2.0 * v[i] * g[i] + s * g[i] * g[i];
            let cap = params.cap[i];
            if x > cap {
                capped[n_c] = i;
                n_c += 1;
                let r = 1.0 / x;
                e[i] = (x - cap) * r;
                e_max = e_max.max(e[i]);
                cap * r
            } else {
                1.0
            }
        });
        let wg = omega.component_mul(&g);
        let wv = omega.component_mul(v);
        let (w_h_w, y) = if e_max <= 0.5 {
            // Ahat g = Ahat f varphi / (lambda + s_f).
            let a_fphi = match &c.ahat_fphi {
                Some(x) => *x,
                None => ahat_times(a, d, &c.fphi),
            };
            let mut y = a_fphi * (1.0 / (lambda + s_f));
            // Column sums over the capped j (fixed-length arrays: the loops vectorise).
            let (mut h_e, mut a_eg) = ([0.0; P], [0.0; P]);
            let (h, a_cols) = (sums.h.as_slice(), a.as_slice());
            for &j in &capped[..n_c] {
                let (ej, egj) = (e[j], e[j] * g[j]);
                let hj: &[f64; P] = h[j * P..][..P].try_into().expect("a column");
                let aj: &[f64; P] = a_cols[j * P..][..P].try_into().expect("a column");
                for i in 0..P {
                    h_e[i] += ej * hj[i];
                    a_eg[i] += egj * aj[i];
                }
                a_eg[j] += d[j] * d[j] * egj;
            }
            let (h_e, a_eg) = (SVector::from(h_e), SVector::from(a_eg));
            y -= a_eg;
            (sums.total - 2.0 * e.dot(&sums.row_sums) + e.dot(&h_e), y)
        } else {
            (omega.dot(&(&sums.h * &omega)), ahat_times(a, d, &wg))
        };
        let (vv, gg, vg) = (wv.dot(v), wg.dot(&g), wv.dot(&g));
        let sum = w_h_w - 4.0 * wv.dot(&y) + 2.0 * s * wg.dot(&y) + 2.0 * vv * gg + 2.0 * vg * vg
            - 4.0 * s * vg * gg
            + s * s * gg * gg;
        (params.rows as f64 * sum).max(0.0).sqrt()
    }

    /// The step's `SquaredEntries` into `out` (in place: P x P).
    #[inline]
    pub fn squared_entries(&self, params: &RlsParams<P>, out: &mut SquaredEntries<P>) {
        let d = &params.d_theta;
        for (h, &a) in out.h.as_mut_slice().iter_mut().zip(self.cov.a.as_slice()) {
            *h = a * a;
        }
        for i in 0..P {
            let x = self.cov.a[(i, i)] + d[i] * d[i];
            out.h[(i, i)] = x * x;
        }
        // H 1: the columns added up (fixed-length arrays: the loop vectorises).
        let mut sums = [0.0; P];
        for col in out.h.as_slice().chunks_exact(P) {
            let col: &[f64; P] = col.try_into().expect("a column");
            for i in 0..P {
                sums[i] += col[i];
            }
        }
        out.row_sums = SVector::from(sums);
        out.total = out.row_sums.sum();
    }

    /// The expected information gain of the observation with regressor varphi(k+1)
    /// (`Covariance::information_after`; with B = 0 its b term is zero and not computed).
    pub fn information_after(&self, phi: &SVector<f64, P>, params: &RlsParams<P>) -> f64 {
        if !self.zero_b {
            return self.cov.information_after(phi, params);
        }
        information_gain(phi.dot(&(&self.cov.a * phi)).max(0.0), params)
    }

    /// The expected reduction of the person's predictive variance at the evaluation
    /// regressors `future` (psi_1 .. psi_H) by the observation with regressor varphi: with
    /// Phi_j = I_N (x) psi_j^T,
    ///   R(varphi) = sum_j tr(Phi_j Sigma_theta Phi_j^T) - tr(Phi_j Sigma_theta' Phi_j^T),
    /// Sigma_theta' the statistics after `propagate(varphi)` (docs/design.md, "Predictive
    /// variance"). tr(Phi_j (I_N (x) A + 1 1^T (x) B) Phi_j^T) = N psi_j^T (A + B) psi_j, and
    /// the update is rank two in M = A + B:
    ///   psi^T M' psi = psi^T M psi - 2 (v.psi)(g.psi) + s (g.psi)^2 + psi^T E psi,
    /// v = M varphi, s = varphi^T v + w, E the drift's term (Q = diag(d_theta^2) for the
    /// bounded drift, e' d^T + d e'^T - d d^T for the paper's); the cap S scales psi. So a
    /// candidate costs two matrix-vector products (f varphi, M varphi) and O(P) per
    /// evaluation regressor (two more products per regressor while the cap is active), never
    /// a P x P update: without an active cap psi^T M psi cancels, and the drop is
    /// 2 (v.psi)(g.psi) - s (g.psi)^2 - psi^T E psi.
    ///
    /// The evaluation regressors come as `EvaluationPoint`s (`evaluation_point`), which carry
    /// psi^T M psi: the same for every candidate of the step, so computed once.
    pub fn variance_reduction_after(
        &self,
        phi: &SVector<f64, P>,
        params: &RlsParams<P>,
        future: &[EvaluationPoint<P>],
    ) -> f64 {
        let (g, _, _, _) = gain_with_trace(&self.cov.f, self.f_trace, phi, params);
        let v = mat_vec(self.m(), phi);
        let s = phi.dot(&v) + params.w;
        self.variance_reduction_from(phi, &g, &v, s, params, future)
    }

    wide_kernel! {
        /// The body of `variance_reduction_after` for the gain g, v = M varphi and
        /// s = varphi^T v + w.
        fn variance_reduction_from(
            &self,
            phi: &SVector<f64, P>,
            g: &SVector<f64, P>,
            v: &SVector<f64, P>,
            s: f64,
            params: &RlsParams<P>,
            future: &[EvaluationPoint<P>],
        ) -> f64 = variance_reduction_from_wide / variance_reduction_from_portable;
    }

    #[inline(always)]
    fn variance_reduction_from_portable(
        &self,
        phi: &SVector<f64, P>,
        g: &SVector<f64, P>,
        v: &SVector<f64, P>,
        s: f64,
        params: &RlsParams<P>,
        future: &[EvaluationPoint<P>],
    ) -> f64 {
        let m = self.m();
        let d = &params.d_theta;
        let e_next = match params.drift {
            Drift::Paper => Some(self.cov.e - g * phi.dot(&self.cov.e) + d),
            Drift::Bounded => None,
        };
        // The cap from the updated diagonal (bounded drift only, as `propagate`).
        let mut capped = false;
        let scale = SVector::<f64, P>::from_fn(|i, _| {
            if e_next.is_some() {
                return 1.0;
            }
            let diag = m[(i, i)] - 2.0 * v[i] * g[i] + s * g[i] * g[i] + d[i] * d[i];
            let f = cap_factor(diag, params.cap[i]);
            capped |= f < 1.0;
            f
        });
        let mut reduction = 0.0;
        for point in future {
            let psi = &point.psi;
            let p = if capped {
                psi.component_mul(&scale)
            } else {
                *psi
            };
            let (vp, gp) = (v.dot(&p), g.dot(&p));
            let drift = match &e_next {
                Some(e) => {
                    let (ep, dp) = (e.dot(&p), d.dot(&p));
                    2.0 * ep * dp - dp * dp
                }
                None => p.component_mul(d).norm_squared(),
            };
            // psi^T M psi - p^T M p: zero without the cap.
            let shrink = if capped {
                point.m_psi - p.dot(&(m * p))
            } else {
                0.0
            };
            reduction += shrink + 2.0 * vp * gp - s * gp * gp - drift;
        }
        params.rows as f64 * reduction
    }

    /// The evaluation regressor psi of `variance_reduction_after` with its psi^T M psi.
    pub fn evaluation_point(&self, psi: &SVector<f64, P>) -> EvaluationPoint<P> {
        EvaluationPoint {
            psi: *psi,
            m_psi: psi.dot(&(self.m() * psi)),
        }
    }

    wide_kernel! {
        /// J = ||Sigma_theta(k+2)|| for the regressor varphi(k+1) (as `Covariance::norm_after`).
        pub fn norm_after(&self, phi: &SVector<f64, P>, params: &RlsParams<P>, norm: CovNorm) -> f64
            = norm_after_wide / norm_after_portable;
    }

    #[inline(always)]
    fn norm_after_portable(
        &self,
        phi: &SVector<f64, P>,
        params: &RlsParams<P>,
        norm: CovNorm,
    ) -> f64 {
        if params.drift != Drift::Bounded || norm != CovNorm::Frobenius {
            return self.cov.norm_after(phi, params, norm);
        }
        let c = &self.cov;
        let (g, _, _, _) = gain_with_trace(&c.f, self.f_trace, phi, params);
        let v = mat_vec(self.m(), phi);
        let s = phi.dot(&v) + params.w;
        let q = params.d_theta.component_mul(&params.d_theta);
        let x0_diag = SVector::<f64, P>::from_fn(|i, _| {
            self.m()[(i, i)] - 2.0 * v[i] * g[i] + s * g[i] * g[i]
        });
        // The cap: S = diag(s_i) from the diagonal of X, correcting only the capped rows. Each
        // costs about 20 P: past 0.4 P capped rows the entrywise sum is cheaper (both exact),
        // decided before the products that only the corrections need.
        let scale = SVector::<f64, P>::from_fn(|i, _| cap_factor(x0_diag[i] + q[i], params.cap[i]));
        if 5 * scale.iter().filter(|s| **s < 1.0).count() > 2 * P {
            // With B = 0, M = A (entry by entry: a + 0), so v is A varphi.
            let ua = self.zero_b.then_some(&v);
            return c.norm_after_with_gain(phi, &g, ua, params, norm);
        }
        let mg = mat_vec(self.m(), &g);
        let (gg, vg) = (g.norm_squared(), v.dot(&g));
        // X0 = M - v g^T - g v^T + s g g^T; B' = B - ub g^T - g ub^T + sb g g^T.
        let rank_two = |y2: f64, yg: f64, gyu: f64, u: &SVector<f64, P>, ug: f64, s: f64| {
            y2 - 4.0 * gyu + 2.0 * s * yg + 2.0 * u.norm_squared() * gg + 2.0 * ug * ug
                - 4.0 * s * ug * gg
                + s * s * gg * gg
        };
        let x0_2 = rank_two(self.m2, g.dot(&mg), mg.dot(&v), &v, vg, s);
        let mut x2 = x0_2;
        for i in 0..P {
            x2 += 2.0 * q[i] * x0_diag[i] + q[i] * q[i];
        }
        let s2 = scale.component_mul(&scale);
        // Off the diagonal (i, j) and (j, i) both count (2), a pair of capped rows once.
        let weight = |i: usize| {
            SVector::<f64, P>::from_fn(|j, _| {
                if j == i {
                    s2[i] * s2[i] - 1.0
                } else if scale[j] < 1.0 && j < i {
                    0.0
                } else {
                    2.0 * (s2[i] * s2[j] - 1.0)
                }
            })
        };
        let mut dx = 0.0;
        for i in (0..P).filter(|&i| scale[i] < 1.0) {
            // Row i of X as a vector, and the weight of each entry's correction.
            let mut x_row = self.m().row(i).transpose() - g * v[i] - v * g[i] + g * (s * g[i]);
            x_row[i] += q[i];
            dx += weight(i).dot(&x_row.component_mul(&x_row));
        }
        let n = params.rows as f64;
        // B' = 0 when B = 0: its terms add exactly +0.
        let b_part = if self.zero_b {
            0.0
        } else {
            let ub = &c.b * phi;
            let sb = phi.dot(&ub);
            let bg = &c.b * g;
            let b_2 = rank_two(self.b2, g.dot(&bg), bg.dot(&ub), &ub, ub.dot(&g), sb);
            let mut db = 0.0;
            for i in (0..P).filter(|&i| scale[i] < 1.0) {
                let b_row = c.b.row(i).transpose() - g * ub[i] - ub * g[i] + g * (sb * g[i]);
                db += weight(i).dot(&b_row.component_mul(&b_row));
            }
            (n * n - n) * (b_2 + db)
        };
        (n * (x2 + dx) + b_part).max(0.0).sqrt()
    }
}

/// An evaluation regressor psi of the predictive-variance objective and psi^T (A + B) psi
/// under the statistics it was made for (`NextStep::evaluation_point`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EvaluationPoint<const P: usize> {
    /// psi.
    pub psi: SVector<f64, P>,
    m_psi: f64,
}

impl<const P: usize> Default for EvaluationPoint<P> {
    fn default() -> Self {
        EvaluationPoint {
            psi: SVector::zeros(),
            m_psi: 0.0,
        }
    }
}

/// (A + Q) x, Q = diag(d_theta^2).
#[inline(always)]
fn ahat_times<const P: usize>(
    a: &SMatrix<f64, P, P>,
    d: &SVector<f64, P>,
    x: &SVector<f64, P>,
) -> SVector<f64, P> {
    a * x + d.component_mul(d).component_mul(x)
}

/// H = (A + Q) o (A + Q) of one step's statistics, its row sums H 1 and 1^T H 1: what
/// `NextStep::frobenius_after_expanded` needs besides the candidate.
#[derive(Clone, Debug, PartialEq)]
pub struct SquaredEntries<const P: usize> {
    h: SMatrix<f64, P, P>,
    row_sums: SVector<f64, P>,
    total: f64,
}

impl<const P: usize> Default for SquaredEntries<P> {
    fn default() -> Self {
        SquaredEntries {
            h: SMatrix::zeros(),
            row_sums: SVector::zeros(),
            total: 0.0,
        }
    }
}

/// A candidate regressor with its products with the step's statistics, f varphi and
/// M varphi (M = A + B): what every objective takes from a candidate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CandidateProducts<const P: usize> {
    /// varphi(k+1).
    pub phi: SVector<f64, P>,
    /// f varphi.
    pub fphi: SVector<f64, P>,
    /// M varphi.
    pub m_phi: SVector<f64, P>,
    /// (A + Q) f varphi when known (`estimate::candidates`; else computed where needed).
    pub ahat_fphi: Option<SVector<f64, P>>,
}

/// The information gain with B = 0: (N - 1) ln(1 + a / w) + ln(1 + a / w), a = varphi^T A
/// varphi (`Covariance::information_after`).
fn information_gain<const P: usize>(a: f64, params: &RlsParams<P>) -> f64 {
    let n = params.rows as f64;
    let w = params.w;
    (n - 1.0) * (a / w).ln_1p() + (a / w).ln_1p()
}

/// Applies the theta update C <- C + x_tilde g^T (row i of C is theta block i); returns x_tilde.
pub fn update_theta<const N: usize, const P: usize>(
    theta: &mut SMatrix<f64, N, P>,
    phi: &SVector<f64, P>,
    target: &SVector<f64, N>,
    g: &SVector<f64, P>,
) -> SVector<f64, N> {
    let err = target - &*theta * phi;
    *theta += err * g.transpose();
    err
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::lcg;
    use nalgebra::{DMatrix, DVector};

    /// The paper's recursion with forgetting `lambda`; the anti-windup bound is the default
    /// one (trace(f) at most trace(F(0)) = P for F(0) = I), so that tests see it act.
    fn params<const P: usize>(lambda: f64, d: f64, rows: usize) -> RlsParams<P> {
        RlsParams {
            lambda,
            w: 0.02,
            d_theta: SVector::from_element(d),
            drift: Drift::Paper,
            cap: SVector::from_element(f64::INFINITY),
            f_trace_max: P as f64,
            rows,
        }
    }

    /// The structured recursion equals the paper's equations written with full matrices.
    #[test]
    fn structured_recursion_matches_the_dense_equations() {
        const P: usize = 3;
        let n = 2;
        let prm = params::<P>(0.9, 1e-2, n);
        let mut cov = Covariance::<P>::initial(&SVector::from_element(1.0), 1.0, 0.05);
        let np = n * P;
        let mut f_full = DMatrix::<f64>::identity(np, np);
        let mut sig = DMatrix::<f64>::identity(np, np) * 0.05;
        let mut e_full = DVector::<f64>::zeros(np);
        let dth = DVector::from_element(np, 1e-2);
        let w_full = DMatrix::<f64>::identity(n, n) * prm.w;
        let mut seed = 7u64;
        let (mut suspended, mut forgetting) = (0, 0);
        for k in 0..40 {
            // Weak excitation on two steps of three: forgetting then pushes trace(f) up to
            // the anti-windup bound, so both of its branches are compared.
            let scale = if k % 3 == 0 { 1.0 } else { 0.05 };
            let phi = SVector::<f64, P>::from_fn(|_, _| lcg(&mut seed) * scale);
            let mut big_phi = DMatrix::<f64>::zeros(n, np);
            for r in 0..n {
                for j in 0..P {
                    big_phi[(r, r * P + j)] = phi[j];
                }
            }
            let dense_f = |lam: f64| {
                let inner = (DMatrix::identity(n, n) * lam
                    + &big_phi * &f_full * big_phi.transpose())
                .try_inverse()
                .unwrap();
                (&f_full - &f_full * big_phi.transpose() * inner * &big_phi * &f_full) / lam
            };
            // Anti-windup in the dense form: F = I_N (x) f, so trace(F) = N trace(f); where
            // forgetting would take trace(f) above the bound the step uses lambda = 1.
            let mut f_new = dense_f(prm.lambda);
            if f_new.trace() / n as f64 > prm.f_trace_max {
                f_new = dense_f(1.0);
                suspended += 1;
            } else {
                forgetting += 1;
            }
            let sigma_h = &big_phi * &sig * big_phi.transpose() + &w_full;
            let ptp = big_phi.transpose() * &big_phi;
            e_full = (DMatrix::identity(np, np) - &f_new * &ptp) * &e_full + &dth;
            sig = &f_new * big_phi.transpose() * &sigma_h * &big_phi * &f_new
                - &sig * &ptp * &f_new
                - &f_new * &ptp * &sig
                + &e_full * dth.transpose()
                + &dth * e_full.transpose()
                - &dth * dth.transpose()
                + &sig;
            f_full = f_new;
            let expected_norm = sig.norm();
            let predicted = cov.norm_after(&phi, &prm, CovNorm::Frobenius);
            let predicted_tr = cov.norm_after(&phi, &prm, CovNorm::Trace);
            cov = cov.propagate(&phi, &prm).0;
            let mine = cov.sigma_theta_full(n);
            assert!(
                (&mine - &sig).norm() < 1e-10 * (1.0 + sig.norm()),
                "{mine} vs {sig}"
            );
            assert!((predicted - expected_norm).abs() < 1e-10 * (1.0 + expected_norm));
            assert!((predicted_tr - sig.trace()).abs() < 1e-10 * (1.0 + sig.trace().abs()));
            assert!(
                (cov.norm(n, CovNorm::Frobenius) - expected_norm).abs()
                    < 1e-10 * (1.0 + expected_norm)
            );
            for r in 0..n {
                for i in 0..P {
                    for j in 0..P {
                        assert!((f_full[(r * P + i, r * P + j)] - cov.f[(i, j)]).abs() < 1e-12);
                    }
                }
                for i in 0..P {
                    assert!((e_full[r * P + i] - cov.e[i]).abs() < 1e-12);
                }
            }
        }
        // Both branches of the anti-windup rule were compared.
        assert!(suspended > 0 && forgetting > 0, "{suspended} {forgetting}");
    }

    /// Anti-windup: lambda = 0.9, three directions excited in turn every fifth step and a
    /// fourth never: forgetting would grow the unexcited entries of f as 0.9^-k. The bound
    /// keeps trace(f) <= trace(F(0)) = 4 at every step, by suspending forgetting on some steps
    /// (the never-excited entry then stays put) and not on others (it divides by 0.9).
    /// Without the bound the same steps wind it up past 1e20.
    #[test]
    fn forgetting_is_suspended_at_the_trace_bound_and_winds_up_without_it() {
        const P: usize = 4;
        let bounded_prm = params::<P>(0.9, 0.0, 2);
        let unbounded_prm = RlsParams {
            f_trace_max: f64::INFINITY,
            ..bounded_prm.clone()
        };
        let init = Covariance::<P>::initial(&SVector::from_element(1.0), 1.0, 0.01);
        let (mut bounded, mut unbounded) = (init.clone(), init);
        let (mut suspended, mut forgetting) = (0, 0);
        for k in 0..500 {
            let mut phi = SVector::<f64, P>::zeros();
            if k % 5 == 0 {
                phi[(k / 5) % 3] = 1.0;
            }
            let before = bounded.f[(3, 3)];
            bounded = bounded.propagate(&phi, &bounded_prm).0;
            unbounded = unbounded.propagate(&phi, &unbounded_prm).0;
            assert!(
                bounded.f.trace() <= 4.0 * (1.0 + 1e-12),
                "step {k}: {}",
                bounded.f
            );
            if bounded.f[(3, 3)] == before {
                suspended += 1;
            } else {
                assert!((bounded.f[(3, 3)] - before / 0.9).abs() < 1e-12 * before);
                forgetting += 1;
            }
        }
        assert!(
            suspended > 10 && forgetting > 10,
            "{suspended} {forgetting}"
        );
        assert!(unbounded.f.trace() > 1e20, "{}", unbounded.f.trace());
        // By hand, the first step: f00 = (1 - 1 / 1.9) / 0.9, f11 = 1 / 0.9; trace 3.86 < 4.
        let phi = SVector::<f64, P>::new(1.0, 0.0, 0.0, 0.0);
        let one = Covariance::<P>::initial(&SVector::from_element(1.0), 1.0, 0.01)
            .propagate(&phi, &bounded_prm)
            .0;
        assert!((one.f[(0, 0)] - (1.0 - 1.0 / 1.9) / 0.9).abs() < 1e-15);
        assert!((one.f[(1, 1)] - 1.0 / 0.9).abs() < 1e-15);
    }

    /// With lambda = 1 and F(0) = f0 I, RLS equals ridge least squares with regulariser I / f0;
    /// with lambda < 1 it equals the exponentially weighted version. Checked against a direct
    /// weighted batch solution.
    #[test]
    fn rls_matches_weighted_batch_least_squares() {
        const P: usize = 4;
        const N: usize = 2;
        for &lambda in &[1.0, 0.95] {
            // Weighted least squares is RLS without anti-windup: the bound is lifted here (a
            // suspended step is not exponential weighting; the test above checks that rule).
            let prm = RlsParams {
                f_trace_max: f64::INFINITY,
                ..params::<P>(lambda, 0.0, N)
            };
            let f0 = 10.0;
            let mut cov = Covariance::<P>::initial(&SVector::from_element(1.0), f0, 0.0);
            let mut theta = SMatrix::<f64, N, P>::zeros();
            let mut seed = 11u64;
            let mut rows_phi = Vec::new();
            let mut rows_y = Vec::new();
            let k = 40;
            for _ in 0..k {
                let phi = SVector::<f64, P>::from_fn(|_, _| lcg(&mut seed));
                let y = SVector::<f64, N>::from_fn(|_, _| lcg(&mut seed));
                let (next, g) = cov.propagate(&phi, &prm);
                update_theta(&mut theta, &phi, &y, &g);
                cov = next;
                rows_phi.push(phi);
                rows_y.push(y);
            }
            // Batch: minimise sum_t lambda^(k-1-t) |y_t - C phi_t|^2 + lambda^k / f0 |C|^2.
            let mut h = SMatrix::<f64, P, P>::identity() * (lambda.powi(k) / f0);
            let mut rhs = SMatrix::<f64, P, N>::zeros();
            for t in 0..k as usize {
                let wgt = lambda.powi(k - 1 - t as i32);
                h += rows_phi[t] * rows_phi[t].transpose() * wgt;
                rhs += rows_phi[t] * rows_y[t].transpose() * wgt;
            }
            let batch = (h.try_inverse().unwrap() * rhs).transpose();
            assert!(
                (batch - theta).norm() < 1e-9,
                "lambda {lambda}: {batch} vs {theta}"
            );
        }
    }

    #[test]
    fn known_features_stay_exactly_fixed() {
        const P: usize = 4;
        let mask = SVector::<f64, P>::from_column_slice(&[1.0, 1.0, 0.0, 0.0]);
        let mut prm = params::<P>(0.99, 1e-3, 2);
        prm.d_theta = mask * 1e-3;
        let mut cov = Covariance::<P>::initial(&mask, 1.0, 0.01);
        let mut theta = SMatrix::<f64, 2, P>::from_element(0.5);
        let mut seed = 3u64;
        for _ in 0..200 {
            let phi = SVector::<f64, P>::from_fn(|_, _| lcg(&mut seed));
            let y = SVector::<f64, 2>::from_fn(|_, _| lcg(&mut seed));
            let (next, g) = cov.propagate(&phi, &prm);
            update_theta(&mut theta, &phi, &y, &g);
            cov = next;
        }
        for r in 0..2 {
            assert_eq!(theta[(r, 2)], 0.5);
            assert_eq!(theta[(r, 3)], 0.5);
        }
        for i in 0..P {
            for j in 2..P {
                assert_eq!(cov.f[(i, j)], 0.0);
                assert_eq!(cov.a[(i, j)], 0.0);
                assert_eq!(cov.b[(i, j)], 0.0);
            }
        }
    }

    fn bounded<const P: usize>(d: f64, cap: f64, rows: usize) -> RlsParams<P> {
        RlsParams {
            drift: Drift::Bounded,
            cap: SVector::from_element(cap),
            ..params::<P>(0.97, d, rows)
        }
    }

    /// With d_theta = 0 (and the cap out of reach) the bounded recursion is the paper's.
    #[test]
    fn bounded_drift_without_drift_is_the_papers_recursion() {
        const P: usize = 3;
        let (mut a, mut b) = (
            Covariance::<P>::initial(&SVector::from_element(1.0), 1.0, 0.05),
            Covariance::<P>::initial(&SVector::from_element(1.0), 1.0, 0.05),
        );
        let (pa, pb) = (params::<P>(0.97, 0.0, 2), bounded::<P>(0.0, 1e9, 2));
        // A bias E[theta_tilde] (a restored one: the bounded drift adds none) shrinks alike.
        a.e = SVector::<f64, P>::new(0.1, -0.2, 0.05);
        b.e = a.e;
        let mut seed = 5u64;
        for _ in 0..50 {
            let phi = SVector::<f64, P>::from_fn(|_, _| lcg(&mut seed));
            a = a.propagate(&phi, &pa).0;
            b = b.propagate(&phi, &pb).0;
        }
        assert_eq!(a, b);
    }

    /// Unexcited, each parameter's variance grows by q = d_theta^2 per step up to the cap,
    /// exactly; correlations shrink with it, and the result stays PSD.
    #[test]
    fn bounded_drift_adds_q_per_step_and_stops_at_the_cap() {
        const P: usize = 2;
        let prm = bounded::<P>(0.01, 0.05, 2);
        let mut cov = Covariance::<P>::initial(&SVector::from_element(1.0), 1.0, 0.01);
        cov.b = SMatrix::<f64, P, P>::from_element(0.005);
        let zero = SVector::<f64, P>::zeros();
        let after = cov.propagate(&zero, &prm).0;
        // Diagonal: 0.01 + 0.005 + 1e-4 per parameter.
        assert!((after.a[(0, 0)] + after.b[(0, 0)] - 0.0151).abs() < 1e-15);
        let mut cov = after;
        for _ in 0..1000 {
            cov = cov.propagate(&zero, &prm).0;
        }
        for i in 0..P {
            assert!(
                (cov.a[(i, i)] + cov.b[(i, i)] - 0.05).abs() < 1e-12,
                "{}",
                cov.a
            );
        }
        let full = cov.sigma_theta_full(2);
        assert!(full.symmetric_eigenvalues().min() > -1e-15);
        assert_eq!(cov.e, SVector::<f64, P>::zeros());
        // The paper's drift on the same steps keeps growing, quadratically.
        let mut paper = Covariance::<P>::initial(&SVector::from_element(1.0), 1.0, 0.01);
        let pp = params::<P>(0.97, 0.01, 2);
        for _ in 0..1000 {
            paper = paper.propagate(&zero, &pp).0;
        }
        // b_ii = sum_k (2 k d^2 - d^2) = d^2 (1000^2) ~ 100.
        assert!(paper.b[(0, 0)] > 90.0, "{}", paper.b);
    }

    /// norm_after is the norm of what propagate returns, in both drift modes and with the cap
    /// active.
    #[test]
    fn the_objective_is_the_norm_of_the_propagated_covariance() {
        const P: usize = 4;
        let mut seed = 9u64;
        for prm in [params::<P>(0.97, 1e-2, 3), bounded::<P>(0.05, 0.02, 3)] {
            let mut cov = Covariance::<P>::initial(&SVector::from_element(1.0), 1.0, 0.02);
            // Correlations across blocks (B != 0), which the bounded drift alone never makes.
            cov.b = SMatrix::from_element(0.001) + SMatrix::identity() * 0.001;
            for step in 0..60 {
                let mut phi = SVector::<f64, P>::from_fn(|_, _| lcg(&mut seed));
                if step % 3 == 0 {
                    phi[3] = 0.0; // leave a direction unexcited: the cap binds there
                }
                for norm in [CovNorm::Frobenius, CovNorm::Trace] {
                    let predicted = cov.norm_after(&phi, &prm, norm);
                    let actual = cov.propagate(&phi, &prm).0.norm(3, norm);
                    assert!(
                        (predicted - actual).abs() <= 1e-12 * (1.0 + actual.abs()),
                        "{norm:?} {predicted} vs {actual}"
                    );
                }
                cov = cov.propagate(&phi, &prm).0;
            }
        }
    }

    /// The precomputed objective is the same J as the entry-by-entry one (bounded drift,
    /// Frobenius), the cap active on some parameters and not others.
    #[test]
    fn the_objective_with_precomputed_sums_is_the_entrywise_one() {
        const P: usize = 5;
        let mut seed = 21u64;
        let prm = bounded::<P>(0.05, 0.02, 4);
        let mut cov = Covariance::<P>::initial(&SVector::from_element(1.0), 1.0, 0.02);
        cov.b = SMatrix::from_element(0.001) + SMatrix::identity() * 0.001;
        let mut capped = 0;
        for step in 0..80 {
            let mut phi = SVector::<f64, P>::from_fn(|_, _| lcg(&mut seed) * 2.0);
            if step % 2 == 0 {
                phi[4] = 0.0;
                phi[1] *= 0.01;
            }
            let next = NextStep::new(cov.clone());
            for _ in 0..5 {
                let cand = SVector::<f64, P>::from_fn(|_, _| lcg(&mut seed) * 3.0);
                let want = cov.norm_after(&cand, &prm, CovNorm::Frobenius);
                let got = next.norm_after(&cand, &prm, CovNorm::Frobenius);
                assert!((got - want).abs() <= 1e-10 * want, "{got} vs {want}");
                let (after, _) = cov.propagate(&cand, &prm);
                if (0..P).any(|i| (after.a[(i, i)] + after.b[(i, i)] - prm.cap[i]).abs() < 1e-15) {
                    capped += 1;
                }
            }
            cov = cov.propagate(&phi, &prm).0;
        }
        assert!(capped > 20, "the cap was active in {capped} candidates");
    }

    /// The predictive-variance reduction equals its definition computed with full matrices:
    /// sum_j tr(Phi_j Sigma_theta Phi_j^T) before minus after `propagate`, Phi_j = I_N (x)
    /// psi_j^T built entry by entry, for both drifts and with the cap active.
    #[test]
    fn variance_reduction_is_the_drop_of_the_dense_predictive_traces() {
        const P: usize = 4;
        let n = 3;
        let trace_at = |cov: &Covariance<P>, psi: &SVector<f64, P>| {
            let full = cov.sigma_theta_full(n);
            let mut big = DMatrix::<f64>::zeros(n, n * P);
            for r in 0..n {
                for j in 0..P {
                    big[(r, r * P + j)] = psi[j];
                }
            }
            (&big * full * big.transpose()).trace()
        };
        let mut seed = 5u64;
        let mut capped = 0;
        for prm in [params::<P>(0.95, 1e-2, n), bounded::<P>(0.05, 0.02, n)] {
            let mut cov = Covariance::<P>::initial(&SVector::from_element(1.0), 1.0, 0.02);
            cov.b = SMatrix::from_element(0.002) + SMatrix::identity() * 0.002;
            for _ in 0..25 {
                let future: Vec<SVector<f64, P>> = (0..3)
                    .map(|_| SVector::from_fn(|_, _| lcg(&mut seed) * 2.0))
                    .collect();
                let cand = SVector::<f64, P>::from_fn(|_, _| lcg(&mut seed) * 2.0);
                let (after, _) = cov.propagate(&cand, &prm);
                let want: f64 = future
                    .iter()
                    .map(|psi| trace_at(&cov, psi) - trace_at(&after, psi))
                    .sum();
                let next = NextStep::new(cov.clone());
                let points: Vec<_> = future
                    .iter()
                    .map(|psi| next.evaluation_point(psi))
                    .collect();
                let got = next.variance_reduction_after(&cand, &prm, &points);
                assert!(
                    (got - want).abs() <= 1e-11 * want.abs().max(1e-3),
                    "{got} vs {want}"
                );
                if (0..P).any(|i| (after.a[(i, i)] + after.b[(i, i)] - prm.cap[i]).abs() < 1e-15) {
                    capped += 1;
                }
                let phi = SVector::<f64, P>::from_fn(|_, _| lcg(&mut seed));
                cov = cov.propagate(&phi, &prm).0;
            }
        }
        assert!(capped > 5, "the cap was active in {capped} candidates");
    }

    /// A regressor along the evaluation regressors reduces their variance more than one
    /// orthogonal to them (what makes the objective choose informative controls).
    #[test]
    fn excitation_along_the_evaluation_regressors_reduces_their_variance_most() {
        const P: usize = 3;
        let prm = params::<P>(1.0, 0.0, 2);
        let cov = Covariance::<P>::initial(&SVector::from_element(1.0), 1.0, 0.05);
        let next = NextStep::new(cov);
        let future = [next.evaluation_point(&SVector::<f64, P>::new(1.0, 0.0, 0.0))];
        let along = next.variance_reduction_after(
            &SVector::<f64, P>::from_column_slice(&[1.0, 0.0, 0.0]),
            &prm,
            &future,
        );
        let across = next.variance_reduction_after(
            &SVector::<f64, P>::from_column_slice(&[0.0, 1.0, 0.0]),
            &prm,
            &future,
        );
        assert!(along > 0.0 && across.abs() < 1e-15, "{along} {across}");
    }

    /// The information gain by its definition: log det of the full N x N matrix, and it
    /// grows with the excitation along an uncertain direction.
    #[test]
    fn information_gain_is_the_log_det_and_grows_with_excitation() {
        const P: usize = 3;
        let mut prm = params::<P>(0.97, 0.0, 3);
        prm.w = 0.02;
        let mut cov = Covariance::<P>::initial(&SVector::from_element(1.0), 1.0, 0.05);
        cov.b = SMatrix::<f64, P, P>::from_element(0.01) + SMatrix::identity() * 0.01;
        let phi = SVector::<f64, P>::new(0.4, -1.2, 0.7);
        let full = cov.sigma_theta_full(3);
        let mut big_phi = nalgebra::DMatrix::<f64>::zeros(3, 3 * P);
        for r in 0..3 {
            for j in 0..P {
                big_phi[(r, r * P + j)] = phi[j];
            }
        }
        let m = nalgebra::DMatrix::<f64>::identity(3, 3)
            + &big_phi * &full * big_phi.transpose() / prm.w;
        let want = m.determinant().ln();
        let got = cov.information_after(&phi, &prm);
        assert!((got - want).abs() < 1e-12 * want.abs(), "{got} vs {want}");
        assert!(cov.information_after(&(phi * 2.0), &prm) > got);
        assert_eq!(cov.information_after(&SVector::zeros(), &prm), 0.0);
    }

    /// The cap is the congruence S Sigma_theta S of the uncapped update with
    /// S = diag(min(1, sqrt(cap / Sigma_ii))), computed here on the full (N P) x (N P) matrix:
    /// the capped parameters' rows and columns scale, the others stay, symmetry is exact.
    #[test]
    fn the_cap_is_the_congruence_of_the_uncapped_update() {
        const P: usize = 3;
        let n = 2;
        let capped = bounded::<P>(0.1, 0.022, n);
        let free = RlsParams {
            cap: SVector::from_element(f64::INFINITY),
            ..capped.clone()
        };
        let mut cov = Covariance::<P>::initial(&SVector::from_element(1.0), 1.0, 0.015);
        cov.b = SMatrix::from_element(0.001) + SMatrix::identity() * 0.001;
        // Parameter 0 barely excited (its variance grows past the cap), 1 strongly.
        let phi = SVector::<f64, P>::new(0.05, 1.0, -0.3);
        let full = cov.propagate(&phi, &free).0.sigma_theta_full(n);
        let s = DVector::from_fn(n * P, |k, _| {
            let v = full[(k, k)];
            if v > 0.022 {
                (0.022 / v).sqrt()
            } else {
                1.0
            }
        });
        assert!(
            s.iter().any(|x| *x < 1.0) && s.iter().any(|x| *x == 1.0),
            "{s}"
        );
        let want = DMatrix::from_fn(n * P, n * P, |i, j| full[(i, j)] * s[i] * s[j]);
        let got = cov.propagate(&phi, &capped).0;
        assert!((got.sigma_theta_full(n) - &want).amax() < 1e-15, "{want}");
        assert_eq!(got.a, got.a.transpose());
        assert_eq!(got.b, got.b.transpose());
    }

    /// The precomputed objective is the entry-by-entry one in every mode: the paper's drift
    /// and the trace norm (which it hands over), no cap, a cap on one parameter only (the
    /// fast path with its row correction) and caps on most (handed over too).
    #[test]
    fn the_precomputed_objective_agrees_in_every_mode() {
        const P: usize = 4;
        let mut seed = 33u64;
        let one_cap = RlsParams {
            cap: SVector::<f64, P>::new(0.02, f64::INFINITY, f64::INFINITY, f64::INFINITY),
            ..bounded::<P>(0.05, 0.0, 3)
        };
        let modes = [
            (params::<P>(0.97, 1e-2, 3), CovNorm::Frobenius),
            (params::<P>(0.97, 1e-2, 3), CovNorm::Trace),
            (bounded::<P>(0.05, 0.02, 3), CovNorm::Trace),
            (bounded::<P>(0.05, f64::INFINITY, 3), CovNorm::Frobenius),
            (one_cap, CovNorm::Frobenius),
            // Every parameter capped soon: the entrywise sum it hands over to.
            (bounded::<P>(0.05, 0.02, 3), CovNorm::Frobenius),
        ];
        for (prm, norm) in modes {
            let mut cov = Covariance::<P>::initial(&SVector::from_element(1.0), 1.0, 0.015);
            cov.b = SMatrix::from_element(0.001) + SMatrix::identity() * 0.001;
            for step in 0..40 {
                let next = NextStep::new(cov.clone());
                for _ in 0..4 {
                    let cand = SVector::<f64, P>::from_fn(|_, _| lcg(&mut seed) * 2.0);
                    let want = cov.norm_after(&cand, &prm, norm);
                    let got = next.norm_after(&cand, &prm, norm);
                    assert!(
                        (got - want).abs() <= 1e-10 * want,
                        "{:?} {norm:?}: {got} vs {want}",
                        prm.drift
                    );
                    let info = cov.information_after(&cand, &prm);
                    assert_eq!(next.information_after(&cand, &prm), info);
                    assert!(info > 0.0);
                }
                let mut phi = SVector::<f64, P>::from_fn(|_, _| lcg(&mut seed));
                if step % 2 == 0 {
                    phi[0] = 0.0; // parameter 0 unexcited: its variance reaches the cap
                }
                cov = cov.propagate(&phi, &prm).0;
            }
        }
    }

    /// The bounded drift keeps B = 0 from the initial statistics, and there the objectives
    /// skip every B term: the same bits as the general computation, with the cap inactive,
    /// on one parameter (the fast path's row correction) and on most (the entrywise sum).
    #[test]
    fn without_b_the_objectives_give_the_same_bits() {
        const P: usize = 6;
        let mut seed = 57u64;
        let one_cap = RlsParams {
            cap: SVector::<f64, P>::from_fn(|i, _| if i == 0 { 0.02 } else { f64::INFINITY }),
            ..bounded::<P>(0.05, 0.0, 2)
        };
        let modes = [
            bounded::<P>(0.05, f64::INFINITY, 2),
            one_cap,
            bounded::<P>(0.05, 0.02, 2),
        ];
        let (mut fast, mut entrywise) = (0, 0);
        for prm in modes {
            let mut cov = Covariance::<P>::initial(&SVector::from_element(1.0), 1.0, 0.015);
            for step in 0..40 {
                assert_eq!(
                    cov.b,
                    SMatrix::<f64, P, P>::zeros(),
                    "the recursion keeps B = 0"
                );
                let next = NextStep::new(cov.clone());
                assert!(next.zero_b);
                // The general path's view: M = A + B stored (a view with B = 0 keeps none).
                let general = NextStep {
                    zero_b: false,
                    m: cov.a + cov.b,
                    ..next.clone()
                };
                for _ in 0..4 {
                    let cand = SVector::<f64, P>::from_fn(|_, _| lcg(&mut seed) * 2.0);
                    let got = next.norm_after(&cand, &prm, CovNorm::Frobenius);
                    let want = general.norm_after(&cand, &prm, CovNorm::Frobenius);
                    assert_eq!(got.to_bits(), want.to_bits(), "{got} vs {want}");
                    let (g, _, _, _) = gain(&cov.f, &cand, &prm);
                    let ua = &cov.a * cand;
                    let got =
                        cov.norm_after_with_gain(&cand, &g, Some(&ua), &prm, CovNorm::Frobenius);
                    let want = cov.norm_after(&cand, &prm, CovNorm::Frobenius);
                    assert_eq!(got.to_bits(), want.to_bits(), "{got} vs {want}");
                    let (got, want) = (
                        next.information_after(&cand, &prm),
                        general.information_after(&cand, &prm),
                    );
                    assert_eq!(got.to_bits(), want.to_bits());
                    let after = cov.propagate(&cand, &prm).0;
                    let capped = (0..P).filter(|&i| after.a[(i, i)] >= prm.cap[i]).count();
                    if 5 * capped > 2 * P {
                        entrywise += 1;
                    } else {
                        fast += 1;
                    }
                }
                let mut phi = SVector::<f64, P>::from_fn(|_, _| lcg(&mut seed));
                if step % 2 == 0 {
                    phi[0] = 0.0;
                    phi[1] = 0.0;
                    phi[2] = 0.0;
                }
                cov = cov.propagate(&phi, &prm).0;
            }
        }
        assert!(
            fast > 50 && entrywise > 20,
            "{fast} fast, {entrywise} entrywise"
        );
    }

    /// Statistics of a P = 33 bounded-drift recursion (the network model's size) after
    /// `steps` steps in which the first `excited` features are excited and the rest reach
    /// their cap, with B = 0 as the bounded drift keeps it.
    fn network_sized(
        steps: usize,
        excited: usize,
        seed: &mut u64,
    ) -> (Covariance<33>, RlsParams<33>) {
        let prm = RlsParams {
            d_theta: SVector::from_element(0.01),
            ..bounded::<33>(0.01, 0.02, 4)
        };
        let mut cov = Covariance::<33>::initial(&SVector::from_element(1.0), 1.0, 0.015);
        for _ in 0..steps {
            let phi = SVector::<f64, 33>::from_fn(|i, _| if i < excited { lcg(seed) } else { 0.0 });
            cov.propagate_in_place(&phi, &prm);
        }
        (cov, prm)
    }

    /// The expanded Frobenius norm is the entrywise one of `Covariance::norm_after` (the
    /// definition: the norm of what `propagate` returns) with no parameter capped, with about
    /// half of them capped (the network model's usual case) and with most, and on the
    /// direct branch (a cap far below the variances: e_i > 1/2).
    #[test]
    fn the_expanded_norm_is_the_entrywise_one() {
        let mut seed = 71u64;
        let mut capped_seen = 0;
        for (steps, excited) in [(0, 33), (60, 33), (200, 16), (300, 3)] {
            let (cov, prm) = network_sized(steps, excited, &mut seed);
            let mut sums = SquaredEntries::default();
            for (tight, prm) in [
                (false, prm.clone()),
                (
                    true,
                    RlsParams {
                        cap: SVector::from_element(1e-4),
                        ..prm
                    },
                ),
            ] {
                let next = NextStep::new(cov.clone());
                assert!(next.b_is_zero());
                next.squared_entries(&prm, &mut sums);
                for _ in 0..20 {
                    let phi = SVector::<f64, 33>::from_fn(|_, _| lcg(&mut seed) * 1.5);
                    let want = cov.norm_after(&phi, &prm, CovNorm::Frobenius);
                    let got = next.frobenius_after_expanded(&next.products(&phi), &sums, &prm);
                    assert!(
                        (got - want).abs() <= 1e-12 * want,
                        "{steps} steps, tight {tight}: {got} vs {want}"
                    );
                    let after = cov.propagate(&phi, &prm).0;
                    capped_seen += (0..33)
                        .filter(|&i| after.a[(i, i)] >= prm.cap[i] * (1.0 - 1e-12))
                        .count();
                }
            }
        }
        assert!(
            capped_seen > 1000,
            "the cap was active on {capped_seen} parameters"
        );
    }

    /// `mat_vec` is nalgebra's matrix-vector product bit for bit (entries of every sign and
    /// scale, zeros among them), at the linear and the network model's sizes.
    #[test]
    fn mat_vec_is_nalgebras_product() {
        fn check<const P: usize>(seed: &mut u64) {
            for _ in 0..50 {
                let scale = |seed: &mut u64| {
                    let x = lcg(seed);
                    if x.abs() < 0.1 {
                        0.0
                    } else {
                        x * 10f64.powi((lcg(seed) * 8.0) as i32)
                    }
                };
                let m = SMatrix::<f64, P, P>::from_fn(|_, _| scale(seed));
                let x = SVector::<f64, P>::from_fn(|_, _| scale(seed));
                let (got, want) = (mat_vec(&m, &x), &m * &x);
                assert!(got
                    .iter()
                    .zip(want.iter())
                    .all(|(a, b)| a.to_bits() == b.to_bits()));
            }
        }
        let mut seed = 83u64;
        check::<8>(&mut seed);
        check::<33>(&mut seed);
    }

    /// The wide clones of this module's kernels (`crate::wide`) give the portable clones'
    /// bits: the expanded norm (both of its branches: caps active on some or most
    /// parameters), the products and the propagation, on the network model's size.
    #[test]
    fn the_wide_kernels_give_the_portable_bits() {
        use crate::wide::tests::portable_only;
        let mut seed = 79u64;
        for (steps, excited) in [(0, 33), (200, 16), (300, 3)] {
            let (cov, prm) = network_sized(steps, excited, &mut seed);
            for cap in [prm.cap, SVector::from_element(1e-4)] {
                let prm = RlsParams { cap, ..prm.clone() };
                let next = NextStep::new(cov.clone());
                let mut sums = SquaredEntries::default();
                next.squared_entries(&prm, &mut sums);
                for _ in 0..20 {
                    let phi = SVector::<f64, 33>::from_fn(|_, _| lcg(&mut seed) * 1.5);
                    let norm = |next: &NextStep<33>| {
                        let c = next.products(&phi);
                        let j = next.frobenius_after_expanded(&c, &sums, &prm);
                        (c.fphi, c.m_phi, j.to_bits())
                    };
                    assert_eq!(norm(&next), portable_only(|| norm(&next)));
                    let propagate = || {
                        let mut after = cov.clone();
                        let g = after.propagate_in_place(&phi, &prm);
                        (after, g)
                    };
                    let (wide, portable) = (propagate(), portable_only(propagate));
                    assert_eq!(wide.1, portable.1);
                    assert!(wide
                        .0
                        .f
                        .iter()
                        .zip(portable.0.f.iter())
                        .all(|(a, b)| a.to_bits() == b.to_bits()));
                    assert!(wide
                        .0
                        .a
                        .iter()
                        .zip(portable.0.a.iter())
                        .all(|(a, b)| a.to_bits() == b.to_bits()));
                }
            }
        }
    }

    /// The objectives computed from a candidate's products are the objectives of its
    /// regressor, bit for bit, and `set_after` is `new` of the propagated statistics.
    #[test]
    fn products_and_set_after_give_the_same_bits() {
        let mut seed = 73u64;
        let (cov, prm) = network_sized(120, 20, &mut seed);
        let phi_k = SVector::<f64, 33>::from_fn(|_, _| lcg(&mut seed));
        let want = NextStep::new(cov.propagate(&phi_k, &prm).0);
        let mut next = NextStep::new(Covariance::initial(&SVector::from_element(1.0), 2.0, 0.5));
        next.set_after(&cov, &phi_k, &prm);
        assert_eq!(next.cov, want.cov);
        assert_eq!(
            (next.m(), next.m2, next.b2, next.f_trace),
            (want.m(), want.m2, want.b2, want.f_trace)
        );
        let future: Vec<_> = (0..3)
            .map(|_| next.evaluation_point(&SVector::from_fn(|_, _| lcg(&mut seed))))
            .collect();
        for _ in 0..10 {
            let phi = SVector::<f64, 33>::from_fn(|_, _| lcg(&mut seed));
            let c = next.products(&phi);
            assert_eq!(
                next.information_after_products(&c, &prm),
                next.information_after(&phi, &prm)
            );
            assert_eq!(
                next.variance_reduction_products(&c, &prm, &future),
                next.variance_reduction_after(&phi, &prm, &future)
            );
        }
        let mut copy = Covariance::initial(&SVector::from_element(1.0), 3.0, 0.1);
        copy.copy_from(&cov);
        assert_eq!(copy, cov);
        copy.b[(1, 2)] = 0.5;
        copy.copy_from(&cov);
        assert_eq!(copy, cov, "a non-zero B of the copy is overwritten");
    }

    #[test]
    fn finiteness_covers_every_statistic() {
        let cov = Covariance::<3>::initial(&SVector::from_element(1.0), 1.0, 0.01);
        assert!(cov.is_finite());
        for which in 0..4 {
            let mut bad = cov.clone();
            match which {
                0 => bad.f[(0, 1)] = f64::NAN,
                1 => bad.a[(2, 2)] = f64::INFINITY,
                2 => bad.b[(1, 0)] = f64::NEG_INFINITY,
                _ => bad.e[1] = f64::NAN,
            }
            assert!(!bad.is_finite(), "{which}");
        }
    }

    /// The full Sigma_theta round-trips through `set_sigma_theta_full` (three blocks, a
    /// known feature, distinct A and B), and every matrix the recursion cannot hold is
    /// refused with the reason, leaving the statistics as they were.
    #[test]
    fn the_full_covariance_round_trips_and_bad_ones_are_refused() {
        const P: usize = 3;
        let rows = 3;
        let mask = SVector::<f64, P>::new(1.0, 1.0, 0.0);
        let mut cov = Covariance::<P>::initial(&mask, 1.0, 0.0);
        // Small entries (amax 0.005): the tolerance 1e-9 max|entry| is relative.
        let a = SMatrix::<f64, P, P>::new(4e-3, 1e-3, 0.0, 1e-3, 3e-3, 0.0, 0.0, 0.0, 0.0);
        let b = SMatrix::<f64, P, P>::new(1e-3, -5e-4, 0.0, -5e-4, 2e-3, 0.0, 0.0, 0.0, 0.0);
        let structured = |a: &SMatrix<f64, P, P>, b: &SMatrix<f64, P, P>, rows: usize| {
            DMatrix::from_fn(rows * P, rows * P, |i, j| {
                let (bi, bj, r, c) = (i / P, j / P, i % P, j % P);
                b[(r, c)] + if bi == bj { a[(r, c)] } else { 0.0 }
            })
        };
        let full = structured(&a, &b, rows);
        cov.set_sigma_theta_full(&full, rows, &mask).unwrap();
        assert_eq!((cov.a, cov.b), (a, b));
        assert_eq!(cov.sigma_theta_full(rows), full);
        // One block: B is not identifiable, A holds it all.
        let mut one = Covariance::<P>::initial(&mask, 1.0, 0.0);
        one.set_sigma_theta_full(&structured(&a, &b, 1), 1, &mask)
            .unwrap();
        assert!((one.a - (a + b)).amax() < 1e-18 && one.b == SMatrix::<f64, P, P>::zeros());

        let before = cov.clone();
        let refused = |m: DMatrix<f64>, what: &str| {
            let mut c = before.clone();
            let e = c
                .set_sigma_theta_full(&m, rows, &mask)
                .unwrap_err()
                .to_string();
            assert!(e.contains(what), "{e:?} should say {what:?}");
            assert_eq!(c, before);
        };
        refused(DMatrix::zeros(9, 8), "must be 9 x 9");
        refused(DMatrix::zeros(8, 9), "must be 9 x 9");
        let mut m = full.clone();
        m[(4, 1)] = f64::NAN;
        refused(m, "finite");
        // Within 1e-9 max|entry| of the structure it is accepted, beyond it refused.
        let mut near = full.clone();
        near[(7, 7)] += 2e-12;
        cov.clone()
            .set_sigma_theta_full(&near, rows, &mask)
            .unwrap();
        let mut m = full.clone();
        m[(7, 7)] += 5e-11;
        refused(m, "block (2, 2)");
        let mut m = full.clone();
        m[(3, 7)] += 5e-11;
        m[(7, 3)] += 5e-11;
        refused(m, "block (1, 2)");
        // Structured but not symmetric: A with A_01 != A_10.
        let mut skew = a;
        skew[(0, 1)] += 5e-4;
        refused(structured(&skew, &b, rows), "symmetric");
        // A known feature (2) carries no covariance, in A or in B, on or off the diagonal.
        let on = |m: &SMatrix<f64, P, P>, i: usize, j: usize| {
            let mut m = *m;
            m[(i, j)] = 1e-3;
            m[(j, i)] = 1e-3;
            m
        };
        refused(structured(&on(&a, 2, 2), &b, rows), "feature 2");
        refused(structured(&on(&a, 0, 2), &b, rows), "feature 0");
        refused(structured(&a, &on(&b, 2, 2), rows), "feature 2");
        // Symmetric and structured but indefinite: A + N B with a negative eigenvalue.
        let neg = SMatrix::<f64, P, P>::new(-2e-3, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        refused(structured(&a, &neg, rows), "positive semi-definite");
    }
}
