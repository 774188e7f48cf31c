//! The active-set projection (`safety::active_set::project`) against an independent KKT
//! certificate, clarabel (`qp::project_general`), the one-row closed form
//! (`qp::project_halfspace_box`) and brute-force grids; crafted degenerate cases; the input
//! contract; and no heap allocation (a counting global allocator watches the calling thread).
//!
//! Tolerances. S = max(1, |r|, |lo|, |hi|) (max norms). An exact method in floating point is
//! off by about kappa eps S, kappa the conditioning of the active normals; for the random
//! problems here kappa stays below ~1e4, so errors are below ~1e-11 S. The certificate asks
//! for 1e-9 S (primal and stationarity residuals), which is two orders above that and many
//! orders below what a wrong active set or a wrong multiplier sign costs (a fraction of the
//! distances in the problem, ~1e-3 S or more). clarabel (interior point, tolerance 1e-10,
//! and it relaxes the least-violation set by 1e-10) is compared at 1e-6 S.

use nalgebra::{DMatrix, DVector, SVector};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use safehri::safety::active_set::{project, QpError, MAX_ROWS};
use safehri::safety::index::Halfspace;
use safehri::safety::qp::{project_general, project_halfspace_box, Projection, QpSettings};

mod common;
use common::allocations;

/// One projection problem.
#[derive(Clone, Debug)]
struct Case<const D: usize> {
    r: SVector<f64, D>,
    rows: Vec<Halfspace<D>>,
    lo: SVector<f64, D>,
    hi: SVector<f64, D>,
    /// Built around a point satisfying every row (random problems only).
    feasible_by_construction: bool,
}

impl<const D: usize> Case<D> {
    fn scale(&self) -> f64 {
        1f64.max(self.r.amax())
            .max(self.lo.amax())
            .max(self.hi.amax())
    }

    fn solve(&self) -> Projection<D> {
        project(&self.r, &self.rows, &self.lo, &self.hi)
            .unwrap_or_else(|e| panic!("{e} on {self:?}"))
    }

    /// clarabel's answer; None when it stops without one (MaxIterations, NumericalError).
    fn clarabel(&self) -> Option<Projection<D>> {
        let rows: Vec<_> = self.rows.iter().map(|h| (h.l, h.s)).collect();
        project_general(&self.r, &rows, &self.lo, &self.hi, &QpSettings::default()).ok()
    }

    /// The rows as the semantics define them, normalised here independently of the solver.
    fn normalised(&self) -> Vec<(SVector<f64, D>, f64)> {
        self.rows
            .iter()
            .filter(|h| h.s.is_finite())
            .filter_map(|h| {
                let n = h.l.norm();
                if n > 0.0 {
                    Some((h.l / n, h.s / n))
                } else if h.s < 0.0 {
                    Some((SVector::zeros(), -1.0))
                } else {
                    None
                }
            })
            .collect()
    }

    /// max_i (a_i.u - b_i) over the normalised rows (-inf without rows).
    fn worst(&self, u: &SVector<f64, D>) -> f64 {
        self.normalised()
            .iter()
            .map(|(a, b)| a.dot(u) - b)
            .fold(f64::NEG_INFINITY, f64::max)
    }
}

fn combinations(n: usize, k: usize) -> Vec<Vec<usize>> {
    let mut out = Vec::new();
    let mut cur = Vec::new();
    fn rec(start: usize, n: usize, k: usize, cur: &mut Vec<usize>, out: &mut Vec<Vec<usize>>) {
        if cur.len() == k {
            out.push(cur.clone());
            return;
        }
        for i in start..n {
            cur.push(i);
            rec(i + 1, n, k, cur, out);
            cur.pop();
        }
    }
    rec(0, n, k, &mut cur, &mut out);
    out
}

/// Least squares min |A x - g| by Householder QR and one step of iterative refinement; None
/// when A is numerically rank deficient. (Not nalgebra's SVD: for 2x2 and 3x3 it takes a
/// closed-form path through A^T A whose residuals reach 1e-9 on well-conditioned matrices.)
fn least_squares(a: &DMatrix<f64>, g: &DVector<f64>) -> Option<DVector<f64>> {
    let qr = a.clone().qr();
    let (q, r) = (qr.q(), qr.r());
    let dmax = r.diagonal().amax();
    if r.diagonal().iter().any(|d| d.abs() <= 1e-13 * dmax) {
        return None;
    }
    let mut x = r.solve_upper_triangular(&(q.transpose() * g))?;
    let res = g - a * &x;
    x += r.solve_upper_triangular(&(q.transpose() * res))?;
    Some(x)
}

/// Some lambda >= 0 with |g - sum lambda_i gens_i| <= tol, or None. By Caratheodory's theorem
/// for cones a linearly independent subset of at most dim(g) generators suffices, so all such
/// subsets are tried (least squares), smallest first.
fn in_cone(g: &DVector<f64>, gens: &[DVector<f64>], tol: f64) -> Option<Vec<(usize, f64)>> {
    cone_solutions(g, gens, tol, true).pop()
}

/// The solutions of `in_cone` over the subsets (all of them, or only the first).
fn cone_solutions(
    g: &DVector<f64>,
    gens: &[DVector<f64>],
    tol: f64,
    first_only: bool,
) -> Vec<Vec<(usize, f64)>> {
    let mut out = Vec::new();
    if g.norm() <= tol {
        out.push(Vec::new());
        if first_only {
            return out;
        }
    }
    for k in 1..=g.len().min(gens.len()) {
        for subset in combinations(gens.len(), k) {
            let cols: Vec<_> = subset.iter().map(|&i| gens[i].clone()).collect();
            let a = DMatrix::from_columns(&cols);
            let Some(lam) = least_squares(&a, g) else {
                continue;
            };
            if lam.iter().any(|&l| l < -tol) {
                continue;
            }
            let lam = lam.map(|l| l.max(0.0));
            // Evaluating sum lambda_i n_i (unit n_i) in floating point is itself off by up to
            // a few eps sum lambda_i: no residual can be checked more finely than that.
            let rounding = 1e-14 * lam.iter().sum::<f64>();
            if (g - &a * &lam).norm() <= tol + rounding {
                out.push(subset.into_iter().zip(lam.iter().copied()).collect());
                if first_only {
                    return out;
                }
            }
        }
    }
    out
}

/// Certificate residuals of a claimed projection.
#[derive(Debug)]
struct Certificate {
    /// Number of constraints found active.
    active: usize,
    /// Largest slack (/ S) of a constraint given a multiplier > 0 (<= 1e-9 by construction).
    complementarity: f64,
}

/// Independent KKT certificate that u is the projection of r onto {u in box : a_i.u <= b_i +
/// relax}: primal feasibility, lambda >= 0 on the active rows and box faces with
/// r - u = sum lambda_k n_k, and complementary slackness (multipliers only on constraints with
/// slack <= 1e-9 (S + |b|): lambda_k > 0 implies slack_k ~ 0).
fn certify<const D: usize>(
    c: &Case<D>,
    u: &SVector<f64, D>,
    relax: f64,
    tol: f64,
) -> Result<Certificate, String> {
    let s = c.scale();
    let tol = tol * s;
    for j in 0..D {
        if !(u[j] >= c.lo[j] && u[j] <= c.hi[j]) {
            return Err(format!("u = {u} leaves the box on axis {j}"));
        }
    }
    let mut gens = Vec::new();
    let mut slacks = Vec::new();
    for (a, b) in c.normalised() {
        let slack = b + relax - a.dot(u);
        if slack < -tol * (1.0 + b.abs() / s) {
            return Err(format!(
                "row {a} . u <= {b} + {relax} violated by {}",
                -slack
            ));
        }
        if slack <= tol * (1.0 + b.abs() / s) {
            gens.push(DVector::from_iterator(D, a.iter().copied()));
            slacks.push(slack.max(0.0));
        }
    }
    for j in 0..D {
        for (sign, slack) in [(1.0, c.hi[j] - u[j]), (-1.0, u[j] - c.lo[j])] {
            if slack <= tol {
                let mut e = DVector::zeros(D);
                e[j] = sign;
                gens.push(e);
                slacks.push(slack);
            }
        }
    }
    let g = DVector::from_iterator(D, (c.r - u).iter().copied());
    let lam = in_cone(&g, &gens, tol).ok_or_else(|| {
        format!(
            "no lambda >= 0 with r - u = sum lambda n over the {} active constraints",
            gens.len()
        )
    })?;
    let complementarity = lam
        .iter()
        .filter(|&&(_, l)| l > 0.0)
        .map(|&(i, _)| slacks[i] / s)
        .fold(0.0, f64::max);
    Ok(Certificate {
        active: gens.len(),
        complementarity,
    })
}

/// Independent certificate that t = max_i (a_i.u - b_i) is the least worst violation over the
/// box, by weak duality: for any y >= 0 with sum y_i = 1, t* >= L(y), the minimum over the
/// box of sum y_i (a_i.u - b_i), which is sum_j min(w_j lo_j, w_j hi_j) minus sum y_i b_i
/// with w = sum y_i a_i (separable, computed exactly). So t - L(y) <= 1e-9 S
/// proves t within 1e-9 S of t*. Candidates y: the KKT multipliers of the LP
/// min t s.t. a_i.u - t <= b_i, lo <= u <= hi at u, i.e. (0, 1) = sum y_i (-a_i, 1) +
/// sum mu_j (-+e_j, 0) over the rows within 1e-9 S of t and the faces within 1e-3 S of u
/// (generous: a wrong face only weakens a bound, never makes it invalid), for every
/// Caratheodory subset; the best bound counts.
fn certify_least_violation<const D: usize>(
    c: &Case<D>,
    u: &SVector<f64, D>,
    tol: f64,
) -> Result<f64, String> {
    let s = c.scale();
    let t = c.worst(u);
    let rows = c.normalised();
    let mut gens = Vec::new();
    let mut tight = Vec::new();
    for (i, (a, b)) in rows.iter().enumerate() {
        if a.dot(u) - b >= t - tol * (s + b.abs()) {
            let mut g = DVector::zeros(D + 1);
            for j in 0..D {
                g[j] = -a[j];
            }
            g[D] = 1.0;
            gens.push(g);
            tight.push(i);
        }
    }
    for j in 0..D {
        for (sign, slack) in [(-1.0, c.hi[j] - u[j]), (1.0, u[j] - c.lo[j])] {
            if slack <= 1e-3 * s {
                let mut e = DVector::zeros(D + 1);
                e[j] = sign;
                gens.push(e);
            }
        }
    }
    let mut target = DVector::zeros(D + 1);
    target[D] = 1.0;
    let mut bound = f64::NEG_INFINITY;
    for lam in cone_solutions(&target, &gens, 1e-9, false) {
        let mut y = vec![0.0; rows.len()];
        for (k, l) in lam {
            if k < tight.len() {
                y[tight[k]] += l;
            }
        }
        let total: f64 = y.iter().sum();
        if total.is_nan() || total <= 0.0 {
            continue;
        }
        let mut w = SVector::<f64, D>::zeros();
        let mut l = 0.0;
        for ((a, b), yi) in rows.iter().zip(&y) {
            w += a * (yi / total);
            l -= b * (yi / total);
        }
        for j in 0..D {
            l += (w[j] * c.lo[j]).min(w[j] * c.hi[j]);
        }
        bound = bound.max(l);
    }
    if t - bound <= tol * s {
        Ok(t)
    } else {
        Err(format!(
            "t = {t} at u = {u}: the dual bound is only {bound}"
        ))
    }
}

/// Checks one answer by certificate (of the projection, and if infeasible first of t*).
fn check<const D: usize>(c: &Case<D>, p: &Projection<D>, tol: f64) -> Certificate {
    assert!(p.u.iter().all(|v| v.is_finite()), "{p:?} on {c:?}");
    if p.feasible {
        certify(c, &p.u, 0.0, tol).unwrap_or_else(|e| panic!("feasible: {e}\n{c:?}\n{p:?}"))
    } else {
        let t = certify_least_violation(c, &p.u, tol).unwrap_or_else(|e| {
            let q = c.clarabel();
            let tq = q.map(|q| c.worst(&q.u));
            panic!("least violation: {e}\n{c:?}\n{p:?}\nclarabel {q:?} t {tq:?}")
        });
        assert!(t > 0.0, "flagged infeasible with t* = {t}: {c:?}");
        certify(c, &p.u, t, tol).unwrap_or_else(|e| panic!("relaxed: {e}\n{c:?}\n{p:?}"))
    }
}

fn unit<const D: usize>(rng: &mut ChaCha8Rng) -> SVector<f64, D> {
    loop {
        let v = SVector::<f64, D>::from_fn(|_, _| rng.random_range(-1.0..1.0));
        let n = v.norm();
        if n > 0.1 && n <= 1.0 {
            return v / n;
        }
    }
}

/// A random problem: box with occasional pinned or thin axes, m in 1..=32 rows of random
/// scale, either all passing at or above a point of the box (feasible by construction, often
/// with several rows through that point) or with random offsets (mostly infeasible for large
/// m); now and then duplicates, opposite copies, zero and +inf rows, and with `tilted` copies
/// tilted by 1e-9 (ill-conditioned on purpose: certified, but neither clarabel, which relaxes
/// the set by 1e-10, nor a rescaled problem can be compared point for point there).
fn random_case<const D: usize>(rng: &mut ChaCha8Rng, tilted: bool) -> Case<D> {
    let mut lo = SVector::<f64, D>::zeros();
    let mut hi = SVector::<f64, D>::zeros();
    for j in 0..D {
        match rng.random_range(0..20) {
            0 => {
                let v = rng.random_range(-3.0..3.0);
                (lo[j], hi[j]) = (v, v);
            }
            1 => {
                let v = rng.random_range(-3.0..3.0);
                (lo[j], hi[j]) = (v, v + 1e-6);
            }
            _ => {
                lo[j] = -rng.random_range(0.2..5.0);
                hi[j] = rng.random_range(0.2..5.0);
            }
        }
    }
    let r = if rng.random_bool(0.3) {
        SVector::from_fn(|j, _| rng.random_range(lo[j]..=hi[j]))
    } else {
        SVector::from_fn(|_, _| rng.random_range(-8.0..8.0))
    };
    let m = rng.random_range(1..=32);
    let feasible_by_construction = rng.random_bool(0.5);
    let anchor = SVector::<f64, D>::from_fn(|j, _| rng.random_range(lo[j]..=hi[j]));
    let mut rows: Vec<Halfspace<D>> = Vec::with_capacity(m);
    while rows.len() < m {
        let extra = rng.random_range(0..40);
        if !rows.is_empty() && extra < 6 {
            let h = rows[rng.random_range(0..rows.len())];
            if !h.s.is_finite() || h.l.norm() == 0.0 {
                continue;
            }
            let h = match extra {
                // Duplicate, or a positive multiple.
                0 => h,
                1 => Halfspace {
                    l: h.l * 7.5,
                    s: h.s * 7.5,
                },
                // Nearly parallel: tilted by 1e-9; in the feasible mode with the same slack
                // at the anchor, else through the same points of its boundary.
                2 if tilted => {
                    let l = h.l + unit::<D>(rng) * (1e-9 * h.l.norm());
                    let s = if feasible_by_construction {
                        l.dot(&anchor) + (h.s - h.l.dot(&anchor)) * l.norm() / h.l.norm()
                    } else {
                        h.s
                    };
                    Halfspace { l, s }
                }
                2 => h,
                // Opposite: a slab. Feasible mode: through the anchor, or 1e-3 beyond it (the
                // anchor's slack in both rows); random mode: of width 0 or -1e-3 at the row.
                3 | 4 => {
                    let width = if extra == 3 { 1e-3 * h.l.norm() } else { 0.0 };
                    let s = if feasible_by_construction {
                        -h.l.dot(&anchor) + width
                    } else {
                        -h.s - width
                    };
                    Halfspace { l: -h.l, s }
                }
                // b = +inf: skipped.
                _ => Halfspace {
                    l: h.l,
                    s: f64::INFINITY,
                },
            };
            rows.push(h);
            continue;
        }
        if extra == 6 {
            // A zero row: ignored (s >= 0) or, rarely and not in the feasible mode, violated.
            let s = if feasible_by_construction || rng.random_bool(0.7) {
                rng.random_range(0.0..2.0)
            } else {
                -rng.random_range(0.1..2.0)
            };
            rows.push(Halfspace {
                l: SVector::zeros(),
                s,
            });
            continue;
        }
        let a = unit::<D>(rng);
        let mag = 10f64.powf(rng.random_range(-2.0..2.0));
        let offset = if feasible_by_construction {
            // At or above the anchor; one row in eight passes through it exactly.
            a.dot(&anchor)
                + if rng.random_range(0..8) == 0 {
                    0.0
                } else {
                    rng.random_range(0.0..2.0)
                }
        } else {
            rng.random_range(-3.0..3.0)
        };
        rows.push(Halfspace {
            l: a * mag,
            s: offset * mag,
        });
    }
    Case {
        r,
        rows,
        lo,
        hi,
        feasible_by_construction,
    }
}

/// Tally of one random run.
#[derive(Default, Debug)]
struct Tally {
    feasible: usize,
    infeasible: usize,
    /// Feasible answers with at least one active row (not just the clamp).
    active: usize,
    clarabel: usize,
    /// clarabel stopped without an answer (not counted against us).
    clarabel_failed: usize,
    /// Infeasible cases more than 1e-6 S apart, explained by clarabel's 1e-10 relaxation.
    clarabel_relaxed: usize,
    max_clarabel_gap: f64,
    max_complementarity: f64,
    /// Most constraints found active at one answer.
    max_active: usize,
}

fn random_run<const D: usize>(seed: u64, n: usize, tally: &mut Tally) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    for i in 0..n {
        let compare = i % 10 == 0;
        let c = random_case::<D>(&mut rng, !compare);
        let p = c.solve();
        let cert = check(&c, &p, 1e-9);
        assert!(p.feasible || !c.feasible_by_construction, "{c:?}\n{p:?}");
        let feasible = p.feasible;
        tally.max_active = tally.max_active.max(cert.active);
        tally.max_complementarity = tally.max_complementarity.max(cert.complementarity);
        if feasible {
            tally.feasible += 1;
            if p.u != SVector::<f64, D>::from_fn(|j, _| c.r[j].clamp(c.lo[j], c.hi[j])) {
                tally.active += 1;
            }
        } else {
            tally.infeasible += 1;
        }
        if compare {
            // clarabel: same flag, same point; if infeasible, the same least violation.
            tally.clarabel += 1;
            let Some(q) = c.clarabel() else {
                tally.clarabel_failed += 1;
                continue;
            };
            let s = c.scale();
            assert_eq!(
                p.feasible, q.feasible,
                "flag: ours {p:?} clarabel {q:?}\n{c:?}"
            );
            let gap = (p.u - q.u).amax() / s;
            if !p.feasible {
                let (t, tq) = (c.worst(&p.u), c.worst(&q.u));
                assert!((t - tq).abs() < 1e-6 * s, "t* {t} vs clarabel {tq}\n{c:?}");
                if gap >= 1e-6 {
                    // clarabel projects onto {b + t* + 1e-10}: on a thin relaxed set that moves
                    // its point by 1e-10 / (an angle). Accepted only when visibly so: clarabel
                    // uses the extra slack (worse t) and is no farther from r (bigger set).
                    let f = |u: &SVector<f64, D>| 0.5 * (u - c.r).norm_squared();
                    assert!(
                        gap < 1e-4 && tq > t + 1e-11 * s && f(&q.u) <= f(&p.u) + 1e-12 * s * s,
                        "gap {gap}: ours {p:?} clarabel {q:?}\n{c:?}"
                    );
                    tally.clarabel_relaxed += 1;
                }
            } else {
                assert!(gap < 1e-6, "gap {gap}: ours {p:?} clarabel {q:?}\n{c:?}");
            }
            tally.max_clarabel_gap = tally.max_clarabel_gap.max(gap);
        }
    }
}

/// 10^5 random problems (half D = 2, half D = 3), every answer certified, one in ten
/// compared with clarabel.
#[test]
fn random_problems_certified_and_agree_with_clarabel() {
    let mut t2 = Tally::default();
    let mut t3 = Tally::default();
    random_run::<2>(1, 50_000, &mut t2);
    random_run::<3>(2, 50_000, &mut t3);
    println!("D = 2: {t2:?}\nD = 3: {t3:?}");
    for t in [&t2, &t3] {
        let n = t.feasible + t.infeasible;
        assert_eq!(n, 50_000);
        assert!(t.feasible > n / 5 && t.infeasible > n / 5, "{t:?}");
        assert!(t.active > n / 10, "too few active feasible cases: {t:?}");
        assert_eq!(t.clarabel, 5_000);
        assert!(t.clarabel_failed < 50 && t.clarabel_relaxed < 10, "{t:?}");
    }
}

/// One row: the closed form and the active-set method are both exact.
#[test]
fn one_row_agrees_with_the_closed_form() {
    fn run<const D: usize>(seed: u64) -> (usize, usize) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut counts = (0, 0);
        for _ in 0..10_000 {
            let mut c = random_case::<D>(&mut rng, true);
            c.rows.truncate(1);
            if c.rows[0].s == f64::INFINITY || c.rows[0].l.norm() == 0.0 {
                continue;
            }
            let h = c.rows[0];
            let p = c.solve();
            let q = project_halfspace_box(&c.r, &h.l, h.s, &c.lo, &c.hi);
            assert_eq!(
                p.feasible, q.feasible,
                "ours {p:?} closed form {q:?}\n{c:?}"
            );
            let gap = (p.u - q.u).amax() / c.scale();
            assert!(
                gap < 1e-12,
                "gap {gap}: ours {p:?} closed form {q:?}\n{c:?}"
            );
            if p.feasible {
                counts.0 += 1;
            } else {
                counts.1 += 1;
            }
        }
        counts
    }
    for (feasible, infeasible) in [run::<2>(3), run::<3>(4)] {
        assert!(
            feasible > 1000 && infeasible > 100,
            "{feasible} {infeasible}"
        );
    }
}

/// 2-D brute force: no grid point of the feasible set is closer to r; for infeasible
/// problems no grid point of the box has a smaller worst violation.
#[test]
fn grid_brute_force_2d() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let (mut feasible, mut infeasible) = (0, 0);
    let n = 150;
    while feasible + infeasible < 400 {
        let mut c = random_case::<2>(&mut rng, true);
        c.rows.truncate(rng.random_range(1..=6));
        if (0..2).any(|j| c.hi[j] - c.lo[j] < 1e-3) {
            continue; // a grid says nothing on a pinned axis
        }
        let p = c.solve();
        let best = 0.5 * (p.u - c.r).norm_squared();
        let t = c.worst(&p.u);
        let rows = c.normalised();
        for i in 0..=n {
            for j in 0..=n {
                let u = nalgebra::Vector2::new(
                    c.lo[0] + (c.hi[0] - c.lo[0]) * i as f64 / n as f64,
                    c.lo[1] + (c.hi[1] - c.lo[1]) * j as f64 / n as f64,
                );
                let w = rows
                    .iter()
                    .map(|(a, b)| a.dot(&u) - b)
                    .fold(f64::NEG_INFINITY, f64::max);
                if p.feasible {
                    if w <= 0.0 {
                        let f = 0.5 * (u - c.r).norm_squared();
                        assert!(f >= best - 1e-9, "grid point {u} beats {}: {c:?}", p.u);
                    }
                } else {
                    assert!(
                        w >= t - 1e-9,
                        "grid point {u} violates less than {}: {c:?}",
                        p.u
                    );
                }
            }
        }
        if p.feasible {
            feasible += 1;
        } else {
            infeasible += 1;
        }
    }
    assert!(feasible > 50 && infeasible > 50, "{feasible} {infeasible}");
}

fn hs<const D: usize>(l: [f64; D], s: f64) -> Halfspace<D> {
    Halfspace {
        l: SVector::from(l),
        s,
    }
}

fn case2(r: [f64; 2], rows: &[([f64; 2], f64)], lo: [f64; 2], hi: [f64; 2]) -> Case<2> {
    Case {
        r: SVector::from(r),
        rows: rows.iter().map(|&(l, s)| hs(l, s)).collect(),
        lo: SVector::from(lo),
        hi: SVector::from(hi),
        feasible_by_construction: false,
    }
}

/// Solves and certifies; if clarabel answers, compares the flag, t* (1e-6) and, given
/// `clarabel_tol`, the point. Returns the answer and whether clarabel answered.
fn crafted<const D: usize>(
    c: &Case<D>,
    tol: f64,
    clarabel_tol: Option<f64>,
) -> (Projection<D>, bool) {
    let p = c.solve();
    check(c, &p, tol);
    let Some(q) = c.clarabel() else {
        return (p, false);
    };
    assert_eq!(p.feasible, q.feasible, "ours {p:?} clarabel {q:?}\n{c:?}");
    if !p.feasible {
        let (t, tq) = (c.worst(&p.u), c.worst(&q.u));
        assert!(
            (t - tq).abs() < 1e-6 * c.scale(),
            "t* {t} vs clarabel {tq}\n{c:?}"
        );
    }
    if let Some(ct) = clarabel_tol {
        assert!(
            (p.u - q.u).amax() <= ct * c.scale(),
            "ours {p:?} clarabel {q:?}\n{c:?}"
        );
    }
    (p, true)
}

/// Like `crafted` with the point compared at 1e-6, clarabel required to answer.
fn crafted_all<const D: usize>(c: &Case<D>, tol: f64) -> Projection<D> {
    let (p, answered) = crafted(c, tol, Some(1e-6));
    assert!(answered, "clarabel failed on {c:?}");
    p
}

#[test]
fn by_hand() {
    let b = ([-1.0, -1.0], [1.0, 1.0]);
    // u1 <= 0, u2 <= 0 from (1, 1): the corner (0, 0).
    let p = crafted_all(
        &case2(
            [1.0, 1.0],
            &[([1.0, 0.0], 0.0), ([0.0, 1.0], 0.0)],
            b.0,
            b.1,
        ),
        1e-12,
    );
    assert!(p.feasible && p.u.norm() < 1e-15);
    // u1 <= -3 and u1 >= 3: t* = 3 at u1 = 0; u2 stays at 0.5.
    let p = crafted_all(
        &case2(
            [0.7, 0.5],
            &[([1.0, 0.0], -3.0), ([-1.0, 0.0], -3.0)],
            b.0,
            b.1,
        ),
        1e-12,
    );
    assert!(!p.feasible && (p.u - SVector::from([0.0, 0.5])).norm() < 1e-15);
    // The slab 1 <= u1 <= 1 (width 0) is feasible; 1.001 <= u1 <= 1 is not: t* = 5e-4.
    let c = case2(
        [3.0, 0.2],
        &[([1.0, 0.0], 1.0), ([-1.0, 0.0], -1.0)],
        [-2.0; 2],
        [2.0; 2],
    );
    let p = crafted_all(&c, 1e-12);
    assert!(p.feasible && p.u == SVector::from([1.0, 0.2]));
    let c = case2(
        [3.0, 0.2],
        &[([1.0, 0.0], 1.0), ([-1.0, 0.0], -1.001)],
        [-2.0; 2],
        [2.0; 2],
    );
    let p = crafted_all(&c, 1e-12);
    assert!(!p.feasible && (p.u - SVector::from([1.0005, 0.2])).norm() < 1e-15);
    // No rows, or only +inf rows: the clamp.
    let c = case2([3.0, -0.5], &[], b.0, b.1);
    assert_eq!(c.solve().u, SVector::from([1.0, -0.5]));
    let c = case2([3.0, -0.5], &[([1.0, 2.0], f64::INFINITY)], b.0, b.1);
    assert_eq!(c.solve().u, SVector::from([1.0, -0.5]));
}

#[test]
fn r_already_feasible_is_returned_unchanged() {
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    let mut n = 0;
    for _ in 0..5000 {
        let mut c = random_case::<3>(&mut rng, true);
        c.r = SVector::from_fn(|j, _| rng.random_range(c.lo[j]..=c.hi[j]));
        if c.worst(&c.r) <= 0.0 {
            let p = c.solve();
            assert!(p.feasible && p.u == c.r, "{p:?} {c:?}");
            n += 1;
        }
    }
    assert!(n > 100, "{n}");
}

/// +inf rows are skipped: the answer is bit for bit the one without them.
#[test]
fn infinite_rows_change_nothing() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for _ in 0..2000 {
        let c = random_case::<2>(&mut rng, true);
        let mut d = c.clone();
        d.rows.retain(|h| h.s.is_finite());
        for k in 0..3 {
            d.rows
                .insert(k * 2 % (d.rows.len() + 1), hs([1.0, -2.0], f64::INFINITY));
        }
        let mut e = c.clone();
        e.rows.retain(|h| h.s.is_finite());
        assert_eq!(d.solve(), e.solve());
    }
}

/// Duplicates and positive multiples of a row: the one-row answer.
#[test]
fn duplicate_rows() {
    let lo = SVector::from([-1.0, -2.0, -1.0]);
    let hi = SVector::from([2.0, 1.0, 1.0]);
    let r = SVector::from([1.5, 0.8, -3.0]);
    let l = SVector::from([0.3, 1.0, -0.2]);
    for s in [-0.5, 0.2, -4.0] {
        let rows: Vec<_> = (1..=12)
            .map(|k| Halfspace {
                l: l * k as f64,
                s: s * k as f64,
            })
            .collect();
        let c = Case {
            r,
            rows,
            lo,
            hi,
            feasible_by_construction: false,
        };
        let p = crafted_all(&c, 1e-12);
        let q = project_halfspace_box(&r, &l, s, &lo, &hi);
        assert_eq!(p.feasible, q.feasible);
        assert!((p.u - q.u).amax() < 1e-13, "{p:?} {q:?}");
    }
}

/// Rows at angles from 1e-3 down to 0 through one point, and near-opposite pairs. Certified
/// throughout; the point is compared with clarabel only at angle 1e-3: below, clarabel's
/// 1e-10 relaxation moves its point by up to 1e-10 / angle along the wedge (at 1e-6, 2e-4).
#[test]
fn nearly_parallel_and_nearly_opposite_rows() {
    for eps in [1e-3, 1e-6, 1e-9, 1e-12, 1e-15, 0.0] {
        let point = (eps >= 1e-3).then_some(1e-6);
        // u2 <= 0 and eps u1 + u2 <= 0 from above: the corner at the origin for eps > 0.
        let c = case2(
            [0.5, 2.0],
            &[([0.0, 1.0], 0.0), ([eps, 1.0], 0.0), ([-eps, 1.0], 0.0)],
            [-1.0; 2],
            [1.0; 2],
        );
        let (p, _) = crafted(&c, 1e-9, point);
        assert!(p.feasible);
        // Near-opposite: u2 <= 0.1 and -u2 - eps u1 <= -0.1 + d (a thin wedge or slab).
        for d in [1e-3, 0.0, -1e-3] {
            let c = case2(
                [0.3, -2.0],
                &[([0.0, 1.0], 0.1), ([-eps, -1.0], -0.1 + d)],
                [-1.0; 2],
                [1.0; 2],
            );
            let (p, _) = crafted(&c, 1e-9, point);
            if d < 0.0 && eps < 1e-4 {
                assert!(!p.feasible);
            }
        }
    }
    // Random rotations of the same near-parallel bundles in 3-D.
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    for _ in 0..500 {
        let a = unit::<3>(&mut rng);
        let rows: Vec<_> = (0..6)
            .map(|k| {
                let l = a + unit::<3>(&mut rng) * 10f64.powi(-3 - 2 * (k % 4));
                Halfspace {
                    l,
                    s: rng.random_range(-0.5..0.5),
                }
            })
            .collect();
        let c = Case {
            r: unit::<3>(&mut rng) * 3.0,
            rows,
            lo: SVector::from([-1.0; 3]),
            hi: SVector::from([1.0; 3]),
            feasible_by_construction: false,
        };
        crafted(&c, 1e-9, None);
    }
}

/// a = 0: ignored when s >= 0; with s < 0 violated by 1 whatever u is (t* >= 1).
#[test]
fn zero_rows() {
    let b = ([-1.0; 2], [1.0; 2]);
    let c = case2(
        [2.0, 0.0],
        &[([0.0, 0.0], 0.0), ([1.0, 0.0], 0.5)],
        b.0,
        b.1,
    );
    let p = crafted_all(&c, 1e-12);
    assert!(p.feasible && p.u == SVector::from([0.5, 0.0]));
    // 0 <= -5 alone: t* = 1, the relaxed set is the whole box: the clamp.
    let c = case2(
        [2.0, 0.0],
        &[([0.0, 0.0], -5.0), ([1.0, 0.0], 0.5)],
        b.0,
        b.1,
    );
    let p = crafted_all(&c, 1e-12);
    assert!(!p.feasible && p.u == SVector::from([1.0, 0.0]));
    // With a row violated by more than 1 (u1 <= -3): t* = 2, u1 = -1.
    let c = case2(
        [2.0, 0.3],
        &[([0.0, 0.0], -5.0), ([1.0, 0.0], -3.0)],
        b.0,
        b.1,
    );
    let p = crafted_all(&c, 1e-12);
    assert!(!p.feasible && p.u == SVector::from([-1.0, 0.3]));
    // With u1 <= -1.5 (violation >= 0.5 < 1): t* = 1, u1 <= -0.5.
    let c = case2(
        [2.0, 0.3],
        &[([0.0, 0.0], -5.0), ([1.0, 0.0], -1.5)],
        b.0,
        b.1,
    );
    let p = crafted_all(&c, 1e-12);
    assert!(!p.feasible && (p.u - SVector::from([-0.5, 0.3])).norm() < 1e-15);
}

/// lo_i == hi_i: the axis is pinned.
#[test]
fn pinned_axes() {
    // Pinned u2 = 0.5; u1 + u2 <= 0 leaves u1 <= -0.5.
    let c = case2([1.0, 1.0], &[([1.0, 1.0], 0.0)], [-1.0, 0.5], [1.0, 0.5]);
    let p = crafted_all(&c, 1e-12);
    assert!(p.feasible && (p.u - SVector::from([-0.5, 0.5])).norm() < 1e-15);
    // Both pinned: the point itself, feasible or not.
    let c = case2([1.0, 1.0], &[([1.0, 1.0], 0.0)], [0.2, -0.3], [0.2, -0.3]);
    assert!(crafted_all(&c, 1e-12).feasible);
    let c = case2(
        [1.0, 1.0],
        &[([1.0, 1.0], -1.0), ([1.0, -1.0], 0.0)],
        [0.2; 2],
        [0.2; 2],
    );
    let p = crafted_all(&c, 1e-12);
    assert!(!p.feasible && p.u == SVector::from([0.2, 0.2]));
    // Random 3-D problems with one or two pinned axes.
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let (mut kinds, mut clarabel_failed) = ([0; 2], 0);
    for k in 0..2000 {
        let mut c = random_case::<3>(&mut rng, false);
        for j in 0..1 + k % 2 {
            c.hi[j] = c.lo[j];
        }
        let (p, answered) = crafted(&c, 1e-9, Some(1e-6));
        kinds[p.feasible as usize] += 1;
        clarabel_failed += !answered as usize;
    }
    println!("pinned: [infeasible, feasible] = {kinds:?}, clarabel failed {clarabel_failed}");
    assert!(kinds[0] > 200 && kinds[1] > 200, "{kinds:?}");
}

/// Many rows through one point: degenerate vertices for the projection and for the LP.
#[test]
fn degenerate_vertices() {
    // 32 rows through p = (0.2, -0.1, 0.3) with normals in a cone; r = p + a positive
    // combination of them: the answer is p.
    let mut rng = ChaCha8Rng::seed_from_u64(10);
    let pt = SVector::from([0.2, -0.1, 0.3]);
    for _ in 0..200 {
        let axis = unit::<3>(&mut rng);
        let normals: Vec<_> = (0..32)
            .map(|_| (axis + unit::<3>(&mut rng) * 0.5).normalize())
            .collect();
        let rows: Vec<_> = normals
            .iter()
            .map(|a| Halfspace {
                l: *a * 3.0,
                s: 3.0 * a.dot(&pt),
            })
            .collect();
        let r = pt + normals[0] * 0.3 + normals[1] * 0.2 + normals[5] * 0.4;
        let c = Case {
            r,
            rows,
            lo: SVector::from([-1.0; 3]),
            hi: SVector::from([1.0; 3]),
            feasible_by_construction: false,
        };
        let p = crafted_all(&c, 1e-9);
        assert!(p.feasible && (p.u - pt).norm() < 1e-9, "{p:?}");
    }
    // A crowd all around: a_k = (cos, sin) for k = 0..n, a_k.u <= -1. t* = 1 at u = 0,
    // with n tight rows at the LP optimum.
    for n in [3, 4, 8, 17, 32, 64] {
        let rows: Vec<_> = (0..n)
            .map(|k| {
                let th = 2.0 * std::f64::consts::PI * k as f64 / n as f64;
                ([th.cos(), th.sin()], -1.0)
            })
            .collect();
        let c = case2([0.7, -0.4], &rows, [-2.0; 2], [2.0; 2]);
        let p = if n <= 32 {
            crafted_all(&c, 1e-9)
        } else {
            let p = c.solve();
            check(&c, &p, 1e-9);
            p
        };
        assert!(!p.feasible && p.u.norm() < 1e-12, "{n}: {p:?}");
        assert!((c.worst(&p.u) - 1.0).abs() < 1e-12);
    }
}

/// Values up to 1e9: the answer scales with the problem (u -> 1e9 u), and the scale of each
/// row (l, s) -> c (l, s), c = 1e9 or 1e-9, does not matter.
#[test]
fn huge_values() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let (mut feasible, mut infeasible) = (0, 0);
    let k = 1e9;
    for _ in 0..3000 {
        let mut c = random_case::<3>(&mut rng, false);
        // A violated zero row costs 1 whatever the scale: not scale invariant, left out.
        c.rows.retain(|h| h.l.norm() > 0.0);
        let p = c.solve();
        let big = Case {
            r: c.r * k,
            rows: c
                .rows
                .iter()
                .map(|h| {
                    let f = if rng.random_bool(0.5) { 1e9 } else { 1e-9 };
                    Halfspace {
                        l: h.l * f,
                        s: h.s * k * f,
                    }
                })
                .collect(),
            lo: c.lo * k,
            hi: c.hi * k,
            feasible_by_construction: c.feasible_by_construction,
        };
        let q = big.solve();
        check(&big, &q, 1e-9);
        assert_eq!(p.feasible, q.feasible, "{c:?}\n{big:?}");
        let gap = (q.u / k - p.u).amax() / c.scale();
        assert!(gap < 1e-9, "gap {gap}: {p:?} vs {q:?} / 1e9");
        if p.feasible {
            feasible += 1;
        } else {
            infeasible += 1;
        }
    }
    assert!(
        feasible > 500 && infeasible > 500,
        "{feasible} {infeasible}"
    );
    // Mixed extreme magnitudes stay finite and are still certified.
    let c = case2(
        [1e9, -1e9],
        &[([1e-9, 1e9], -1e9), ([1e9, 1e9], 1e9), ([-1e9, 3.0], 1e-9)],
        [-1e9; 2],
        [1e9; 2],
    );
    let p = c.solve();
    check(&c, &p, 1e-9);
}

#[test]
fn contract_errors() {
    let z = SVector::from([0.0; 2]);
    let one = SVector::from([1.0; 2]);
    let row = hs([1.0, 0.0], 0.5);
    let full = vec![row; MAX_ROWS];
    assert!(project(&z, &full, &-one, &one).is_ok());
    let over = vec![row; MAX_ROWS + 1];
    assert_eq!(
        project(&z, &over, &-one, &one),
        Err(QpError::TooManyRows(MAX_ROWS + 1))
    );
    // +inf rows do not count.
    let mut with_inf = full.clone();
    with_inf.push(hs([1.0, 0.0], f64::INFINITY));
    assert!(project(&z, &with_inf, &-one, &one).is_ok());
    for bad in [f64::NAN, f64::NEG_INFINITY] {
        assert_eq!(
            project(&z, &[hs([1.0, 0.0], bad)], &-one, &one),
            Err(QpError::NonFinite)
        );
        assert_eq!(
            project(&z, &[hs([bad, 0.0], 1.0)], &-one, &one),
            Err(QpError::NonFinite)
        );
        assert_eq!(
            project(&SVector::from([0.0, bad]), &[row], &-one, &one),
            Err(QpError::NonFinite)
        );
        assert_eq!(
            project(&z, &[row], &SVector::from([0.0, bad]), &one),
            Err(QpError::NonFinite)
        );
    }
    assert_eq!(
        project(&z, &[row], &SVector::from([0.0, 2.0]), &one),
        Err(QpError::EmptyBox(1))
    );
    let e: safehri::error::Error = QpError::TooManyRows(70).into();
    assert!(e.to_string().contains("70"), "{e}");
}

#[test]
fn allocates_nothing() {
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    let cases: Vec<_> = (0..2000)
        .map(|_| random_case::<3>(&mut rng, true))
        .collect();
    let mut out = Vec::with_capacity(cases.len());
    let before = allocations();
    for c in &cases {
        out.push(project(&c.r, &c.rows, &c.lo, &c.hi));
    }
    assert_eq!(allocations() - before, 0);
    let infeasible = out.iter().filter(|p| !p.unwrap().feasible).count();
    assert!(infeasible > 100 && infeasible < 1900, "{infeasible}");
}
