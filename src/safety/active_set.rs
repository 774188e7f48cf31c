//! Exact, allocation-free solver of the monitor's projection.
//!
//! ```text
//! u* = argmin 1/2 |u - r|^2   s.t.   a_i.u <= b_i  (i = 1..m),   lo <= u <= hi,
//! ```
//!
//! u in R^D, D <= 3, m <= [`MAX_ROWS`], with the least-violation semantics of
//! [`qp::project_general`](crate::safety::qp::project_general): rows are normalised
//! (a/|a|, b/|a|); a row with b = +inf is skipped; a = 0 with b >= 0 is skipped and a = 0 with
//! b < 0 becomes (0, -1), violated by 1 whatever u is. When the rows and the box have no common
//! point, t* = min over the box of max_i (a_i.u - b_i) and u is the projection of r onto
//! {u in box : a_i.u <= b_i + t*}, reported with `feasible = false`.
//!
//! # Method
//!
//! 1. **Projection: the dual active-set method of Goldfarb and Idnani** (Math. Programming 27,
//!    1983, pp. 1-33) with H = I, so J = I and only the QR factors of the active normals N are
//!    needed. It starts at the minimiser of the box alone (clamp(r), the faces the clamp
//!    touched active: a KKT pair of that subproblem, no feasible start needed) and repeatedly
//!    adds the most violated constraint p along u(t) = u - t z, lambda_A(t) = lambda_A - t w,
//!    lambda_p(t) = t, where a_p = N w + z, z orthogonal to the active normals. The full step
//!    t2 = viol_p / |z|^2 makes p tight; a partial step t1 = min lambda_j / w_j (w_j > 0)
//!    drops a constraint first. Every full step raises the objective by at least
//!    t2^2 |z|^2 / 2 > 0 and the objective of a KKT pair is a function of its active set, so
//!    no active set repeats and the method ends after finitely many steps (exact in exact
//!    arithmetic). If z = 0 and no w_j > 0, then a_p = -sum |w_j| a_j and every point of the
//!    set would have a_p.x >= a_p.u > b_p: the problem is infeasible (a certificate, not a
//!    guess). After each full step u and lambda are recomputed from the active set alone
//!    (u = r - Q Q^T r + Q R^-T c), so rounding does not accumulate along the path. Box faces
//!    are constraints with implicit unit normals: their values are coordinate reads.
//!    For D <= 3 at most D normals are active and the QR is by hand (modified Gram-Schmidt
//!    with one reorthogonalisation, "twice is enough", Giraud et al., Numer. Math. 101, 2005).
//!    The typical monitor call (r feasible, or one or two rows active) costs one to three
//!    scans of the rows.
//! 2. **Least violation (only when phase 1 ends without a feasible answer): the LP**
//!    min t s.t. a_i.u - t <= b_i, lo <= u <= hi in the D + 1 variables (u, t), by the primal
//!    active-set (simplex) method on the inequality form: move along -P c (P the projector
//!    onto the null space of the working normals) to the first blocking constraint, and at a
//!    point where c is in their span drop a constraint with a negative multiplier. This is the
//!    dual simplex method of the standard-form dual. Dantzig's rule (most negative
//!    multiplier) until the first degenerate step, then **Bland's rule** (smallest index to
//!    leave and to enter, ties made exact by snapping slacks within tolerance to 0):
//!    nondegenerate steps strictly lower t, and Bland's rule rules out cycling among the
//!    degenerate ones, so the LP is exact in finitely many steps. It starts from
//!    (clamp(r), max violation) and reuses the QR code above (at most 4 working normals).
//!    Chosen over Seidel's randomised
//!    incremental LP because it is deterministic, needs no recursion onto hyperplanes (where
//!    the box stops being a box), warm-starts at the clamp, and the degenerate vertices that
//!    matter here (many rows through one point, symmetric crowds) are exactly what Bland's
//!    rule handles; for m <= 256 Seidel's expected O(m) has nothing to gain.
//! 3. **Relaxed projection:** the primal active-set method (Nocedal and Wright, Numerical
//!    Optimization, Alg. 16.3) with H = I on the rows b_i + max(t*, 0), started at the LP's
//!    point, which lies in that set, with the LP's constraints tight there as working set.
//!    The relaxed set is often thin (a point, a segment), where
//!    a dual path can pass through badly conditioned vertices far away; the primal method
//!    stays inside the set and never has to decide feasibility. It ends after finitely many
//!    steps for the same reason as phase 1 (the objective decreases, no working set repeats
//!    after a nondegenerate step).
//!
//! # Tolerances
//!
//! With S = max(1, |r|, |lo|, |hi|) (max norms), a constraint counts as satisfied when its
//! violation is at most `TOL` (S + |b|), TOL = 1e-12: computing a.u - b loses about
//! eps (|a||u| + |b|) <= 4e-16 (S + |b|), so 1e-12 leaves a margin of ~2500 for the path.
//! A normal is dependent on the active ones when its part off their span is below 1e-13
//! (normals have unit length); with the violation tolerance above this only merges rows whose
//! intersection lies more than 10 S from the iterate, outside any point the box can offer.
//! `feasible` means every row holds to the tolerance: at phase 1's answer, or else at the LP's
//! point (t* <= tolerance). Phase 1 can end inconclusive on a feasible problem when rounding
//! spoils its certificate (rows within ~1e-9 of parallel, multipliers ~1e10); phases 2 and 3
//! then give the exact projection all the same (about 1 in 2000 of the deliberately
//! ill-conditioned problems of the unit test). The output is clamped into the box (a move of
//! at most the tolerance).
//!
//! # Contract
//!
//! r, lo, hi and every l finite, lo <= hi, s finite or +inf, at most [`MAX_ROWS`] rows with a
//! finite s; anything else is an [`QpError`] (no panic). No heap allocation, no panic, and a
//! finite result for every accepted input (tested to 1e9). Iteration caps, never reached in
//! the tests, make every loop finite whatever rounding does: phase 1 out of iterations hands
//! over to phases 2 and 3 (which then settle feasibility), and phase 3 out of iterations
//! returns its last iterate, which satisfies the relaxed rows.

// Index loops over i, j mirror the formulas (several arrays, a run-time length n <= 4).
#![allow(clippy::needless_range_loop)]

use crate::error::Error;
use crate::safety::index::Halfspace;
use crate::safety::qp::Projection;
use nalgebra::SVector;
use std::fmt;

/// Most rows with a finite s that [`project`] accepts (two halfspaces per person, 128 people).
pub const MAX_ROWS: usize = 256;

// Every person of the largest crowd an agent takes has two rows (the 3-sigma and the backstop).
const _: () = assert!(2 * crate::config::MAX_HUMANS <= MAX_ROWS);

/// Relative tolerance on violations (see the module doc).
const TOL: f64 = 1e-12;
/// Part of a unit normal off the span of the working normals below which it is dependent.
const DEP: f64 = 1e-13;
/// Normalised right-hand sides are kept above -B_MAX (b/|a| can overflow for tiny |a|).
const B_MAX: f64 = 1e300;

/// Internal vectors: up to 3 controls plus the LP's t.
type V = [f64; 4];

/// Why [`project`] refused its input.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum QpError {
    /// More than [`MAX_ROWS`] rows with a finite s (the count is given).
    TooManyRows(usize),
    /// r, lo, hi or some l is not finite, or some s is NaN or -inf.
    NonFinite,
    /// lo_i > hi_i on this axis.
    EmptyBox(usize),
}

impl fmt::Display for QpError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            QpError::TooManyRows(n) => write!(f, "{n} rows with finite s, at most {MAX_ROWS}"),
            QpError::NonFinite => write!(f, "non-finite r, box, l, or s (NaN or -inf)"),
            QpError::EmptyBox(i) => write!(f, "lo > hi on axis {i}"),
        }
    }
}

impl std::error::Error for QpError {}

impl From<QpError> for Error {
    fn from(e: QpError) -> Self {
        Error::input("active-set QP", e.to_string())
    }
}

fn dot(x: &V, y: &V, n: usize) -> f64 {
    let mut s = 0.0;
    for i in 0..n {
        s += x[i] * y[i];
    }
    s
}

/// Thin QR of the working normals, N = Q R, built column by column.
#[derive(Clone, Copy)]
struct Qr {
    q: [V; 4],
    r: [[f64; 4]; 4],
    k: usize,
}

impl Qr {
    const EMPTY: Qr = Qr {
        q: [[0.0; 4]; 4],
        r: [[0.0; 4]; 4],
        k: 0,
    };

    /// z = c - Q Q^T c and v = Q^T c (modified Gram-Schmidt, two passes).
    fn split(&self, c: &V, n: usize) -> (V, V) {
        let mut z = *c;
        let mut v = [0.0; 4];
        for _ in 0..2 {
            for i in 0..self.k {
                let s = dot(&self.q[i], &z, n);
                v[i] += s;
                for j in 0..n {
                    z[j] -= s * self.q[i][j];
                }
            }
        }
        (z, v)
    }

    /// Appends column c unless its part off the span is at most `eps` |c|.
    fn push(&mut self, c: &V, n: usize, eps: f64) -> bool {
        if self.k == 4 {
            return false;
        }
        let (z, v) = self.split(c, n);
        let nz = dot(&z, &z, n).sqrt();
        if nz.is_nan() || nz <= eps * dot(c, c, n).sqrt() || nz == 0.0 {
            return false;
        }
        let k = self.k;
        for (i, vi) in v.iter().enumerate().take(k) {
            self.r[i][k] = *vi;
        }
        self.r[k][k] = nz;
        for j in 0..n {
            self.q[k][j] = z[j] / nz;
        }
        self.k += 1;
        true
    }

    /// w with R w = v (back substitution).
    fn solve_r(&self, v: &V) -> V {
        let mut w = [0.0; 4];
        for i in (0..self.k).rev() {
            let mut s = v[i];
            for j in i + 1..self.k {
                s -= self.r[i][j] * w[j];
            }
            w[i] = s / self.r[i][i];
        }
        w
    }

    /// g with R^T g = c (forward substitution).
    fn solve_rt(&self, c: &V) -> V {
        let mut g = [0.0; 4];
        for i in 0..self.k {
            let mut s = c[i];
            for j in 0..i {
                s -= self.r[j][i] * g[j];
            }
            g[i] = s / self.r[i][i];
        }
        g
    }
}

/// The normalised problem. Constraint k < m is row k; k = m + 2j is u_j <= hi_j and
/// k = m + 2j + 1 is -u_j <= -lo_j.
struct Problem<const D: usize> {
    a: [V; MAX_ROWS],
    b: [f64; MAX_ROWS],
    m: usize,
    r: V,
    lo: V,
    hi: V,
    /// S of the module doc.
    scale: f64,
    /// Added to every row's b (0, or t* for the relaxed projection).
    shift: f64,
}

impl<const D: usize> Problem<D> {
    fn new(
        r: &SVector<f64, D>,
        rows: &[Halfspace<D>],
        lo: &SVector<f64, D>,
        hi: &SVector<f64, D>,
    ) -> Result<Self, QpError> {
        let mut p = Problem {
            a: [[0.0; 4]; MAX_ROWS],
            b: [0.0; MAX_ROWS],
            m: 0,
            r: [0.0; 4],
            lo: [0.0; 4],
            hi: [0.0; 4],
            scale: 1.0,
            shift: 0.0,
        };
        for j in 0..D {
            if !(r[j].is_finite() && lo[j].is_finite() && hi[j].is_finite()) {
                return Err(QpError::NonFinite);
            }
            if lo[j] > hi[j] {
                return Err(QpError::EmptyBox(j));
            }
            p.r[j] = r[j];
            p.lo[j] = lo[j];
            p.hi[j] = hi[j];
            p.scale = p.scale.max(r[j].abs()).max(lo[j].abs()).max(hi[j].abs());
        }
        let mut finite = 0;
        for h in rows {
            if h.s == f64::INFINITY {
                continue;
            }
            if !h.s.is_finite() || h.l.iter().any(|v| !v.is_finite()) {
                return Err(QpError::NonFinite);
            }
            finite += 1;
            if finite > MAX_ROWS {
                continue; // keep counting for the error
            }
            let k = p.m;
            let n2 = h.l.norm_squared();
            let b = if n2 > 1e-290 && n2 < 1e290 {
                let inv = 1.0 / n2.sqrt();
                for j in 0..D {
                    p.a[k][j] = h.l[j] * inv;
                }
                h.s * inv
            } else {
                // |l| by scaling with the largest entry (|l|^2 would under- or overflow).
                let amax = h.l.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                if amax == 0.0 {
                    if h.s < 0.0 {
                        p.b[k] = -1.0; // 0.u <= s < 0: violated by 1 whatever u is
                        p.m += 1;
                    }
                    continue;
                }
                let mut n2 = 0.0;
                for j in 0..D {
                    p.a[k][j] = h.l[j] / amax;
                    n2 += p.a[k][j] * p.a[k][j];
                }
                let n = n2.sqrt();
                for j in 0..D {
                    p.a[k][j] /= n;
                }
                h.s / amax / n
            };
            if b == f64::INFINITY {
                continue; // s/|l| beyond f64: never binding
            }
            p.b[k] = b.max(-B_MAX);
            p.m += 1;
        }
        if finite > MAX_ROWS {
            return Err(QpError::TooManyRows(finite));
        }
        Ok(p)
    }

    fn ncons(&self) -> usize {
        self.m + 2 * D
    }

    /// Right-hand side of constraint k.
    fn rhs(&self, k: usize) -> f64 {
        if k < self.m {
            self.b[k] + self.shift
        } else {
            let f = k - self.m;
            if f.is_multiple_of(2) {
                self.hi[f / 2]
            } else {
                -self.lo[f / 2]
            }
        }
    }

    /// Normal of constraint k; with `lp` the extra coordinate D is t's (-1 in rows).
    fn normal(&self, k: usize, lp: bool) -> V {
        if k < self.m {
            let mut g = self.a[k];
            if lp {
                g[D] = -1.0;
            }
            g
        } else {
            let f = k - self.m;
            let mut g = [0.0; 4];
            g[f / 2] = if f.is_multiple_of(2) { 1.0 } else { -1.0 };
            g
        }
    }

    /// n_k.x in R^D (faces read one coordinate).
    fn value(&self, k: usize, x: &V) -> f64 {
        if k < self.m {
            dot(&self.a[k], x, D)
        } else {
            let f = k - self.m;
            if f.is_multiple_of(2) {
                x[f / 2]
            } else {
                -x[f / 2]
            }
        }
    }

    fn violation(&self, k: usize, u: &V) -> f64 {
        self.value(k, u) - self.rhs(k)
    }

    /// Violation tolerance of constraint k.
    fn tol(&self, k: usize) -> f64 {
        TOL * (self.scale + self.rhs(k).abs())
    }

    fn clamp(&self, x: &V) -> V {
        let mut u = [0.0; 4];
        for j in 0..D {
            u[j] = x[j].max(self.lo[j]).min(self.hi[j]);
        }
        u
    }

    /// Largest row violation at u (rows only, shift included).
    fn worst_row(&self, u: &V) -> (usize, f64) {
        let mut best = (usize::MAX, f64::NEG_INFINITY);
        for k in 0..self.m {
            let v = self.violation(k, u);
            if v > best.1 {
                best = (k, v);
            }
        }
        best
    }
}

/// Working set: constraint indices, multipliers and the QR of the normals (in that order).
struct Working {
    k: [usize; 4],
    lam: [f64; 4],
    len: usize,
    qr: Qr,
}

impl Working {
    fn new() -> Self {
        Working {
            k: [0; 4],
            lam: [0.0; 4],
            len: 0,
            qr: Qr::EMPTY,
        }
    }

    fn contains(&self, k: usize) -> bool {
        self.k[..self.len].contains(&k)
    }

    /// Appends k if its normal is independent of the working ones.
    fn add<const D: usize>(&mut self, p: &Problem<D>, k: usize, lam: f64, lp: bool) -> bool {
        let n = if lp { D + 1 } else { D };
        if self.len == 4 || !self.qr.push(&p.normal(k, lp), n, DEP * 1e-2) {
            return false;
        }
        self.k[self.len] = k;
        self.lam[self.len] = lam;
        self.len += 1;
        true
    }

    /// Removes entry i and refactors the rest in order (at most 3 columns of length 4).
    fn remove<const D: usize>(&mut self, p: &Problem<D>, i: usize, lp: bool) {
        let (ks, lams, len) = (self.k, self.lam, self.len);
        self.len = 0;
        self.qr = Qr::EMPTY;
        for j in (0..len).filter(|&j| j != i) {
            // A subset of independent normals stays independent; the check is a safety net.
            self.add(p, ks[j], lams[j], lp);
        }
    }
}

/// Outcome of the dual active-set phase.
enum Dual {
    /// The projection.
    Optimal(V),
    /// Certified infeasible (or, as a safety net, out of iterations).
    Infeasible,
}

/// Sets u and lambda to the KKT pair of the working set as equalities, from scratch:
/// u = r - N y with N^T u = c, i.e. R y = Q^T r - R^-T c. A multiplier below -TOL S (only
/// possible through rounding on the path) is dropped and the pair recomputed.
fn polish<const D: usize>(p: &Problem<D>, w: &mut Working, u: &mut V) {
    for _ in 0..4 {
        let mut c = [0.0; 4];
        for (ci, &k) in c.iter_mut().zip(&w.k[..w.len]) {
            *ci = p.rhs(k);
        }
        let g = w.qr.solve_rt(&c);
        let (r_perp, qtr) = w.qr.split(&p.r, D);
        *u = r_perp;
        for i in 0..w.len {
            for j in 0..D {
                u[j] += w.qr.q[i][j] * g[i];
            }
        }
        let mut rhs = [0.0; 4];
        for i in 0..w.len {
            rhs[i] = qtr[i] - g[i];
        }
        let lam = w.qr.solve_r(&rhs);
        w.lam = lam;
        match (0..w.len).find(|&i| lam[i] < -TOL * p.scale) {
            Some(i) => w.remove(p, i, false),
            None => break,
        }
    }
    for l in w.lam.iter_mut() {
        *l = l.max(0.0);
    }
}

/// The dual method's start: the minimiser of the box alone, clamp(r), with the faces the
/// clamp touched active and their multipliers (r_j - hi_j, or lo_j - r_j): a KKT pair of
/// that subproblem.
fn clamp_start<const D: usize>(p: &Problem<D>) -> (V, Working) {
    let mut w = Working::new();
    for j in 0..D {
        if p.r[j] > p.hi[j] {
            w.add(p, p.m + 2 * j, p.r[j] - p.hi[j], false);
        } else if p.r[j] < p.lo[j] {
            w.add(p, p.m + 2 * j + 1, p.lo[j] - p.r[j], false);
        }
    }
    (p.clamp(&p.r), w)
}

/// Goldfarb-Idnani with H = I (module doc, step 1) on the rows b + shift and the box.
fn dual<const D: usize>(p: &Problem<D>) -> Dual {
    let (mut u, mut w) = clamp_start(p);
    for _ in 0..8 * (p.ncons() + 4) {
        // The most violated constraint outside the working set.
        let mut kp = usize::MAX;
        let mut worst = 0.0;
        for k in 0..p.ncons() {
            let v = p.violation(k, &u);
            if v > worst && v > p.tol(k) && !w.contains(k) {
                kp = k;
                worst = v;
            }
        }
        if kp == usize::MAX {
            return Dual::Optimal(u);
        }
        let np = p.normal(kp, false);
        let mut lam_p = 0.0;
        // At most one partial step per working constraint before the full step.
        for _ in 0..5 {
            let (z, v) = w.qr.split(&np, D);
            let s = w.qr.solve_r(&v); // a_p = N s + z
            let (mut t1, mut drop) = (f64::INFINITY, usize::MAX);
            for i in 0..w.len {
                if s[i] > 0.0 {
                    let t = w.lam[i] / s[i];
                    if t < t1 {
                        t1 = t;
                        drop = i;
                    }
                }
            }
            let zz = dot(&z, &z, D);
            let dependent = zz.sqrt() <= DEP;
            if dependent && drop == usize::MAX {
                // a_p = -sum |s_i| a_i over tight constraints: no point satisfies them all.
                return Dual::Infeasible;
            }
            let t2 = if dependent {
                f64::INFINITY
            } else {
                p.violation(kp, &u).max(0.0) / zz
            };
            let t = t1.min(t2);
            if !dependent {
                for j in 0..D {
                    u[j] -= t * z[j];
                }
            }
            for i in 0..w.len {
                w.lam[i] -= t * s[i];
            }
            lam_p += t;
            if t2 <= t1 {
                if w.add(p, kp, lam_p, false) {
                    polish(p, &mut w, &mut u);
                }
                break;
            }
            w.remove(p, drop, false);
        }
    }
    Dual::Infeasible
}

/// The least worst-case violation t* and a point of the box attaining it (module doc, step 2),
/// with the final working set (constraints tight there: the warm start of step 3).
fn least_violation<const D: usize>(p: &Problem<D>) -> (V, f64, Working) {
    let n = D + 1;
    let mut x = p.clamp(&p.r);
    let (k0, t0) = p.worst_row(&x);
    let mut w = Working::new();
    if k0 == usize::MAX {
        return (x, f64::NEG_INFINITY, w); // no rows: nothing to violate
    }
    x[D] = t0;
    w.add(p, k0, 0.0, true);
    let mut c = [0.0; 4];
    c[D] = 1.0;
    // g_k.x for the LP's normals: rows (a_k, -1), faces (+-e_j, 0); and |g_k|.
    let lp_dot = |k: usize, x: &V| {
        if k < p.m {
            p.value(k, x) - x[D]
        } else {
            p.value(k, x)
        }
    };
    let lp_norm = |k: usize| {
        if k < p.m && p.a[k] != [0.0; 4] {
            std::f64::consts::SQRT_2
        } else {
            1.0
        }
    };
    // Dantzig's rule (most negative multiplier) until the first degenerate step, Bland's rule
    // from then on: nondegenerate steps strictly lower t, so only degenerate ones can cycle,
    // and under Bland's rule they cannot.
    let mut bland = false;
    for _ in 0..50 * p.ncons() + 100 {
        let (z, v) = w.qr.split(&c, n);
        let dn = dot(&z, &z, n).sqrt();
        if dn > 1e-12 {
            // Ratio test along d = -z; the smallest index among tied blockers.
            let (mut alpha, mut enter) = (f64::INFINITY, usize::MAX);
            for k in 0..p.ncons() {
                let gd = -lp_dot(k, &z);
                if gd > 1e-12 * dn * lp_norm(k) && !w.contains(k) {
                    let mut slack = p.rhs(k) - lp_dot(k, &x);
                    if slack <= p.tol(k) + TOL * x[D].abs() {
                        slack = 0.0;
                    }
                    let a = slack / gd;
                    if a < alpha {
                        alpha = a;
                        enter = k;
                    }
                }
            }
            if enter == usize::MAX {
                break; // unbounded below: impossible with a finite box and m >= 1
            }
            bland |= alpha == 0.0;
            for j in 0..n {
                x[j] -= alpha * z[j];
            }
            if !w.add(p, enter, 0.0, true) {
                break; // numerically dependent blocker: stop at this feasible point
            }
        } else {
            // c = Q v is in the span: multipliers y with N y = -c, i.e. R y = -v.
            let mut mv = [0.0; 4];
            for i in 0..w.len {
                mv[i] = -v[i];
            }
            let y = w.qr.solve_r(&mv);
            let negative = (0..w.len).filter(|&i| y[i] < -1e-12);
            let leave = if bland {
                negative.min_by_key(|&i| w.k[i])
            } else {
                negative.min_by(|&i, &j| y[i].total_cmp(&y[j]))
            };
            match leave {
                Some(i) => w.remove(p, i, true),
                None => break,
            }
        }
    }
    let u = p.clamp(&x);
    let (_, t) = p.worst_row(&u);
    (u, t, w)
}

/// Primal active-set method (Nocedal and Wright, Numerical Optimization, 2nd ed., Alg. 16.3)
/// with H = I from a feasible point x0 (module doc, step 3). Each step moves along
/// p = P (r - x), P the projector onto the null space of the working normals, as far as 1 or
/// the first blocking constraint (added); at p = 0 the constraint with the most negative
/// multiplier of r - x = N lambda is dropped, and if there is none x is the projection. x
/// stays feasible throughout, so nothing has to be decided about feasibility here. The
/// working set starts with those of `tight` (the LP's) that are tight at x0 and independent.
/// Returns
/// the point and whether it converged (else: the last feasible iterate).
fn primal<const D: usize>(p: &Problem<D>, x0: &V, tight: &[usize]) -> (V, bool) {
    let mut x = *x0;
    let mut w = Working::new();
    for &k in tight {
        // Tight for the LP need not mean tight here (t* < 0 relaxes nothing): check.
        if p.violation(k, &x).abs() <= p.tol(k) {
            w.add(p, k, 0.0, false);
        }
    }
    for _ in 0..8 * (p.ncons() + 4) {
        let mut g = [0.0; 4];
        for j in 0..D {
            g[j] = p.r[j] - x[j];
        }
        let (step, qtg) = w.qr.split(&g, D);
        let sn = dot(&step, &step, D).sqrt();
        if sn <= 1e-15 * p.scale {
            let lam = w.qr.solve_r(&qtg);
            let drop = (0..w.len)
                .filter(|&i| lam[i] < -TOL * p.scale)
                .min_by(|&i, &j| lam[i].total_cmp(&lam[j]));
            match drop {
                Some(i) => {
                    w.remove(p, i, false);
                    continue;
                }
                None => return (x, true),
            }
        }
        let (mut alpha, mut block) = (1.0, usize::MAX);
        for k in 0..p.ncons() {
            if w.contains(k) {
                continue;
            }
            let ns = p.value(k, &step);
            if ns > 1e-14 * sn {
                // Slack within tolerance (or below 0 by rounding) counts as tight.
                let mut slack = p.rhs(k) - p.value(k, &x);
                if slack <= p.tol(k) {
                    slack = 0.0;
                }
                let a = slack / ns;
                if a < alpha {
                    alpha = a;
                    block = k;
                }
            }
        }
        for j in 0..D {
            x[j] += alpha * step[j];
        }
        if block != usize::MAX {
            // n_k.p > 0 with p orthogonal to the working normals: n_k is independent of them.
            w.add(p, block, 0.0, false);
        }
    }
    (x, false)
}

/// Which phase produced the answer (for the tests of the safety net).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Path {
    /// Phase 1 alone.
    Projection,
    /// Phases 2 and 3.
    Relaxed,
    /// Phase 3 ran out of iterations; its last (feasible) iterate was returned (safety net).
    Capped,
}

pub(crate) fn solve<const D: usize>(
    r: &SVector<f64, D>,
    rows: &[Halfspace<D>],
    lo: &SVector<f64, D>,
    hi: &SVector<f64, D>,
) -> Result<(Projection<D>, Path), QpError> {
    const { assert!(D >= 1 && D <= 3, "active_set::project is for D <= 3") };
    let mut p = Problem::<D>::new(r, rows, lo, hi)?;
    let out = |p: &Problem<D>, u: &V, feasible: bool| {
        let u = p.clamp(u);
        let u = SVector::<f64, D>::from_fn(|j, _| u[j]);
        if u.iter().all(|v| v.is_finite()) {
            Projection { u, feasible }
        } else {
            // Unreachable for accepted inputs (a last guard: never NaN out).
            let c = p.clamp(&p.r);
            Projection {
                u: SVector::from_fn(|j, _| c[j]),
                feasible: false,
            }
        }
    };
    if let Dual::Optimal(u) = dual(&p) {
        return Ok((out(&p, &u, true), Path::Projection));
    }
    // Infeasible (or, numerically, not certified feasible): t* decides, and the relaxed set
    // {b + max(t*, 0)} contains the LP point, the feasible start of the primal method.
    let (u_lp, t, lp) = least_violation(&p);
    let feasible = (0..p.m).all(|k| p.violation(k, &u_lp) <= p.tol(k));
    p.shift = t.max(0.0);
    let (u, converged) = primal(&p, &u_lp, &lp.k[..lp.len]);
    let path = if converged {
        Path::Relaxed
    } else {
        Path::Capped
    };
    Ok((out(&p, &u, feasible), path))
}

/// The projection of r onto {l.u <= s for each row} and the box, exactly (module doc).
pub fn project<const D: usize>(
    r: &SVector<f64, D>,
    rows: &[Halfspace<D>],
    lo: &SVector<f64, D>,
    hi: &SVector<f64, D>,
) -> Result<Projection<D>, QpError> {
    solve(r, rows, lo, hi).map(|(p, _)| p)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::lcg;

    /// Random, deliberately ill-conditioned problems: rows tilted from one another by 1e-3 to
    /// 1e-15, slabs of width 0 and +-1e-6, thin and pinned axes.
    fn run<const D: usize>(seed: u64, n: usize) -> [usize; 4] {
        let mut st = seed;
        // [phase 1, phases 2-3 infeasible, phases 2-3 feasible, capped]
        let mut paths = [0; 4];
        for _ in 0..n {
            let mut lo = SVector::<f64, D>::zeros();
            let mut hi = SVector::<f64, D>::zeros();
            for j in 0..D {
                lo[j] = -1.0 - lcg(&mut st).abs() * 3.0;
                hi[j] = match (lcg(&mut st) * 4.0) as i32 {
                    3 => lo[j],
                    -3 => lo[j] + 1e-9,
                    _ => 1.0 + lcg(&mut st).abs() * 3.0,
                };
            }
            let r = SVector::<f64, D>::from_fn(|_, _| lcg(&mut st) * 6.0);
            let m = 1 + ((lcg(&mut st).abs() * 24.0) as usize);
            let mut rows: Vec<Halfspace<D>> = Vec::new();
            while rows.len() < m {
                let k = (lcg(&mut st).abs() * 8.0) as usize;
                if let (Some(h), true) = (rows.last().copied(), k < 4) {
                    let tilt = 10f64.powi(-3 - 4 * k as i32);
                    let e = SVector::<f64, D>::from_fn(|_, _| lcg(&mut st));
                    rows.push(match k {
                        0..=2 => Halfspace {
                            l: h.l + e * tilt,
                            s: h.s,
                        },
                        _ => Halfspace {
                            l: -h.l,
                            s: -h.s
                                + 1e-6 * lcg(&mut st).signum() * (lcg(&mut st) > 0.0) as i32 as f64,
                        },
                    });
                } else {
                    let l = SVector::<f64, D>::from_fn(|_, _| lcg(&mut st));
                    rows.push(Halfspace {
                        l,
                        s: lcg(&mut st) * 2.0,
                    });
                }
            }
            let (q, path) = solve(&r, &rows, &lo, &hi).unwrap();
            assert!(q.u.iter().all(|v| v.is_finite()));
            paths[match (path, q.feasible) {
                (Path::Projection, _) => 0,
                (Path::Relaxed, false) => 1,
                (Path::Relaxed, true) => 2,
                (Path::Capped, _) => 3,
            }] += 1;
        }
        paths
    }

    /// The safety net (phase 3 out of iterations) is never reached, and phase 1 fails to
    /// certify a feasible problem only on the ill-conditioned few (then phases 2-3 decide).
    #[test]
    fn safety_net_unused_and_phase_one_rarely_inconclusive() {
        for paths in [run::<2>(1, 20_000), run::<3>(2, 20_000)] {
            println!("[phase 1, infeasible, feasible after phase 1 failed, capped] {paths:?}");
            assert_eq!(paths[3], 0, "{paths:?}");
            assert!(paths[0] > 1_000 && paths[1] > 1_000, "{paths:?}");
            assert!(paths[2] < 200, "{paths:?}");
        }
    }

    fn problem<const D: usize>(
        r: [f64; D],
        rows: &[([f64; D], f64)],
        lo: f64,
        hi: f64,
    ) -> Problem<D> {
        let rows: Vec<Halfspace<D>> = rows
            .iter()
            .map(|(l, s)| Halfspace {
                l: SVector::from(*l),
                s: *s,
            })
            .collect();
        let b = SVector::<f64, D>::from_element(1.0);
        Problem::new(&SVector::from(r), &rows, &(b * lo), &(b * hi)).unwrap()
    }

    /// The start by hand: r = (3, -4, 0.5) in [-1, 1]^3 clamps to (1, -1, 0.5) with the
    /// upper face of axis 0 (multiplier 2) and the lower face of axis 1 (multiplier 3)
    /// active; r inside the box starts with no face.
    #[test]
    fn the_dual_starts_at_the_clamp_with_the_touched_faces_active() {
        let p = problem::<3>([3.0, -4.0, 0.5], &[([1.0, 1.0, 0.0], 5.0)], -1.0, 1.0);
        let (u, w) = clamp_start(&p);
        assert_eq!(u[..3], [1.0, -1.0, 0.5]);
        // Constraint m + 2j is u_j <= hi_j, m + 2j + 1 is -u_j <= -lo_j (m = 1 row).
        assert_eq!(w.k[..w.len], [1, 4]);
        assert_eq!(w.lam[..w.len], [2.0, 3.0]);
        for k in 0..p.ncons() {
            let tight = p.violation(k, &u).abs() < 1e-15;
            assert_eq!(w.contains(k), tight, "constraint {k}");
        }
        let (u, w) = clamp_start(&problem::<2>([0.25, -0.5], &[], -1.0, 1.0));
        assert_eq!((u[..2].to_vec(), w.len), (vec![0.25, -0.5], 0));
    }

    /// polish puts u and lambda at the KKT pair of the working set taken as equalities:
    /// two rows through (1, 1) in 2-D, r = (3, 2): u = (1, 1), r - u = N lambda with
    /// lambda = (2, 1) / |a| for the normals (1, 0) and (0, 1) scaled. A row whose
    /// multiplier would be negative is dropped and the pair recomputed without it.
    /// polish on the rows u_x <= 1 (normal (2, 0) scaled) and u_y <= 1, both in the working
    /// set, from r: the point and the working set it leaves.
    fn polished(r: [f64; 2]) -> (V, Working) {
        let p = problem::<2>(r, &[([2.0, 0.0], 2.0), ([0.0, 1.0], 1.0)], -10.0, 10.0);
        let mut w = Working::new();
        assert!(w.add(&p, 0, 0.0, false) && w.add(&p, 1, 0.0, false));
        let mut u = [0.0; 4];
        polish(&p, &mut w, &mut u);
        (u, w)
    }

    #[test]
    fn polish_gives_the_kkt_pair_and_drops_a_negative_multiplier() {
        let (u, w) = polished([3.0, 2.0]);
        assert_eq!(u[..2], [1.0, 1.0]);
        assert_eq!((w.len, w.lam[0], w.lam[1]), (2, 2.0, 1.0));
        // r = (3, 0.5): the second row (u_y <= 1) would pull u up, multiplier -0.5: dropped,
        // and u is the projection onto the first row alone.
        let (u, w) = polished([3.0, 0.5]);
        assert_eq!(u[..2], [1.0, 0.5]);
        assert_eq!((w.len, w.k[0], w.lam[0]), (1, 0, 2.0));
        // A zero multiplier (r on the row's normal line through the optimum) is kept.
        let (_, w) = polished([3.0, 1.0]);
        assert_eq!((w.len, w.lam[0], w.lam[1]), (2, 2.0, 0.0));
    }

    /// Problems phase 1 certifies are answered by phase 1 alone, also with no rows at all
    /// (its iteration budget is never zero).
    #[test]
    fn phase_one_alone_answers_what_it_certifies() {
        let lo = SVector::<f64, 2>::from_element(-1.0);
        let hi = SVector::<f64, 2>::from_element(1.0);
        for r in [
            SVector::<f64, 2>::new(0.3, -0.2),
            SVector::<f64, 2>::new(3.0, -4.0),
        ] {
            let (q, path) = solve(&r, &[], &lo, &hi).unwrap();
            assert_eq!(path, Path::Projection);
            assert!(q.feasible && q.u == SVector::<f64, 2>::new(r[0].min(1.0), r[1].max(-1.0)));
        }
        let row = Halfspace {
            l: SVector::<f64, 2>::new(1.0, 1.0),
            s: 0.0,
        };
        let (q, path) = solve(&SVector::<f64, 2>::new(0.5, 0.5), &[row], &lo, &hi).unwrap();
        assert_eq!(path, Path::Projection);
        assert!(q.feasible && q.u.norm() < 1e-15, "{q:?}");
    }
}
