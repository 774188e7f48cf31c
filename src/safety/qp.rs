//! The projection u* = argmin 1/2 |u - u_ref|^2 s.t. L u <= S, lo <= u <= hi.
//!
//! Two layers: an exact closed form for one halfspace and the box (the fast path, no
//! allocation), and clarabel for any number of halfspaces. Both return, when the constraints
//! and the box cannot all hold, the control that violates the safety constraints least (for
//! several constraints: the smallest worst-case violation of the normalised rows, then the
//! point of that set nearest u_ref), flagged as infeasible.
//!
//! The clarabel layer is the reference that the tests and benches check the active-set
//! method against; the agent never calls it, so it is built only with the `reference-qp`
//! feature (what a simulator links has no clarabel).

#[cfg(feature = "reference-qp")]
use crate::error::{Error, Result};
#[cfg(feature = "reference-qp")]
use clarabel::algebra::CscMatrix;
#[cfg(feature = "reference-qp")]
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus};
use nalgebra::SVector;

/// Outcome of a projection.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Projection<const D: usize> {
    /// The control.
    pub u: SVector<f64, D>,
    /// False when the constraints and the box had no common point (u minimises the violation).
    pub feasible: bool,
}

#[cfg(feature = "reference-qp")]
fn clamp<const D: usize>(
    r: &SVector<f64, D>,
    lo: &SVector<f64, D>,
    hi: &SVector<f64, D>,
) -> SVector<f64, D> {
    SVector::from_fn(|i, _| r[i].clamp(lo[i], hi[i]))
}

/// Exact projection onto {a.u <= b} intersected with the box, by the piecewise-linear dual:
/// u(mu) = clamp(u_ref - mu a), and a.u(mu) is non-increasing in mu with at most 2D kinks.
pub fn project_halfspace_box<const D: usize>(
    r: &SVector<f64, D>,
    a: &SVector<f64, D>,
    b: f64,
    lo: &SVector<f64, D>,
    hi: &SVector<f64, D>,
) -> Projection<D> {
    let at = |mu: f64| SVector::<f64, D>::from_fn(|i, _| (r[i] - mu * a[i]).clamp(lo[i], hi[i]));
    let u0 = at(0.0);
    let h0 = a.dot(&u0);
    if h0 <= b || !b.is_finite() && b > 0.0 {
        return Projection {
            u: u0,
            feasible: true,
        };
    }
    // Kinks of mu -> clamp(r_i - mu a_i): where a component enters or leaves the box.
    let mut kinks = [f64::INFINITY; 8];
    let mut n = 0;
    for i in 0..D.min(4) {
        if a[i] != 0.0 {
            for bound in [lo[i], hi[i]] {
                let t = (r[i] - bound) / a[i];
                if t > 0.0 {
                    kinks[n] = t;
                    n += 1;
                }
            }
        }
    }
    let kinks = &mut kinks[..n];
    kinks.sort_by(|x, y| x.total_cmp(y));
    let (mut t_prev, mut h_prev) = (0.0, h0);
    for &t in kinks.iter() {
        let h = a.dot(&at(t));
        if h <= b {
            // h is affine on [t_prev, t]: solve h(mu) = b exactly there.
            let mu = if h_prev > h {
                t_prev + (h_prev - b) * (t - t_prev) / (h_prev - h)
            } else {
                t
            };
            let u = at(mu);
            return Projection { u, feasible: true };
        }
        t_prev = t;
        h_prev = h;
    }
    // Past the last kink every component with a_i != 0 sits at the bound that minimises a.u:
    // no point of the box satisfies the halfspace; this is the least-violating control nearest r.
    let u = at(t_prev.max(0.0) * 2.0 + 1.0);
    let u = SVector::from_fn(|i, _| {
        if a[i] == 0.0 {
            r[i].clamp(lo[i], hi[i])
        } else {
            u[i]
        }
    });
    Projection {
        u,
        feasible: a.dot(&u) <= b,
    }
}

/// Settings for the general QP layer.
#[cfg(feature = "reference-qp")]
#[derive(Clone, Debug, PartialEq)]
pub struct QpSettings {
    /// clarabel's absolute and relative gap and feasibility tolerances.
    pub tolerance: f64,
    /// clarabel's iteration limit.
    pub max_iter: u32,
}

#[cfg(feature = "reference-qp")]
impl Default for QpSettings {
    fn default() -> Self {
        QpSettings {
            tolerance: 1e-10,
            max_iter: 200,
        }
    }
}

#[cfg(feature = "reference-qp")]
fn clarabel_settings(s: &QpSettings) -> DefaultSettings<f64> {
    DefaultSettings {
        verbose: false,
        max_iter: s.max_iter,
        tol_gap_abs: s.tolerance,
        tol_gap_rel: s.tolerance,
        tol_feas: s.tolerance,
        presolve_enable: false,
        ..DefaultSettings::default()
    }
}

/// Dense column-major (m x n) to CSC, dropping nothing (small problems).
#[cfg(feature = "reference-qp")]
fn csc(m: usize, n: usize, dense: &[f64]) -> CscMatrix<f64> {
    let mut colptr = Vec::with_capacity(n + 1);
    let mut rowval = Vec::new();
    let mut nzval = Vec::new();
    colptr.push(0);
    for j in 0..n {
        for i in 0..m {
            let v = dense[j * m + i];
            if v != 0.0 {
                rowval.push(i);
                nzval.push(v);
            }
        }
        colptr.push(rowval.len());
    }
    CscMatrix::new(m, n, colptr, rowval, nzval)
}

/// Runs clarabel on min 1/2 x'Px + q'x s.t. A x <= b (all rows nonnegative-cone slacks).
#[cfg(feature = "reference-qp")]
fn clarabel_solve(
    n: usize,
    p_diag: &[f64],
    q: &[f64],
    a_dense_colmajor: &[f64],
    b: &[f64],
    settings: &QpSettings,
) -> Result<(SolverStatus, Vec<f64>)> {
    let m = b.len();
    let mut p_dense = vec![0.0; n * n];
    for (i, v) in p_diag.iter().enumerate() {
        p_dense[i * n + i] = *v;
    }
    let p = csc(n, n, &p_dense);
    let a = csc(m, n, a_dense_colmajor);
    let cones = [NonnegativeConeT(m)];
    let mut solver = DefaultSolver::new(&p, q, &a, b, &cones, clarabel_settings(settings))
        .map_err(|e| Error::Solver(format!("clarabel setup: {e:?}")))?;
    solver.solve();
    Ok((solver.solution.status, solver.solution.x.clone()))
}

#[cfg(feature = "reference-qp")]
fn max_violation<const D: usize>(u: &SVector<f64, D>, rows: &[(SVector<f64, D>, f64)]) -> f64 {
    rows.iter()
        .map(|(a, b)| a.dot(u) - b)
        .fold(f64::NEG_INFINITY, f64::max)
}

/// General projection with clarabel for several halfspaces (rows with infinite S are
/// skipped). The status of every solve is checked; a non-solved answer is never used unchecked.
#[cfg(feature = "reference-qp")]
pub fn project_general<const D: usize>(
    r: &SVector<f64, D>,
    halfspaces: &[(SVector<f64, D>, f64)],
    lo: &SVector<f64, D>,
    hi: &SVector<f64, D>,
    settings: &QpSettings,
) -> Result<Projection<D>> {
    // Normalise rows so that violations are measured in control units.
    let rows: Vec<(SVector<f64, D>, f64)> = halfspaces
        .iter()
        .filter(|(_, s)| s.is_finite())
        .filter_map(|(a, s)| {
            let n = a.norm();
            if n > 0.0 {
                Some((a / n, s / n))
            } else if *s < 0.0 {
                Some((SVector::zeros(), -1.0)) // 0 <= S < 0: violated whatever u is
            } else {
                None
            }
        })
        .collect();
    let u_clamp = clamp(r, lo, hi);
    if rows.is_empty() || max_violation(&u_clamp, &rows) <= 0.0 {
        return Ok(Projection {
            u: u_clamp,
            feasible: true,
        });
    }
    let tol = 1e-7;
    let qp = |slack: f64| -> Result<Option<SVector<f64, D>>> {
        let m = rows.len() + 2 * D;
        let mut a = vec![0.0; m * D];
        let mut b = vec![0.0; m];
        for (k, (row, s)) in rows.iter().enumerate() {
            for j in 0..D {
                a[j * m + k] = row[j];
            }
            b[k] = s + slack;
        }
        for j in 0..D {
            let k = rows.len() + 2 * j;
            a[j * m + k] = 1.0;
            b[k] = hi[j];
            a[j * m + k + 1] = -1.0;
            b[k + 1] = -lo[j];
        }
        let q: Vec<f64> = (0..D).map(|i| -r[i]).collect();
        let (status, x) = clarabel_solve(D, &[1.0; D], &q, &a, &b, settings)?;
        let u = SVector::<f64, D>::from_fn(|i, _| x.get(i).copied().unwrap_or(f64::NAN));
        let ok_point = u.iter().all(|v| v.is_finite())
            && max_violation(&u, &rows) <= slack + tol
            && (0..D).all(|i| u[i] >= lo[i] - tol && u[i] <= hi[i] + tol);
        match status {
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => Ok(None),
            // Solved, or stopped early (e.g. MaxIterations) at an iterate we checked to be
            // feasible: safe to apply, if not exactly optimal.
            _ if ok_point => Ok(Some(clamp(&u, lo, hi))),
            other => Err(Error::Solver(format!(
                "clarabel stopped with status {other:?}"
            ))),
        }
    };
    if let Some(u) = qp(0.0)? {
        return Ok(Projection { u, feasible: true });
    }
    // Infeasible: min t s.t. a_i.u - t <= s_i, box; then project u_ref onto the relaxed set.
    let m = rows.len() + 2 * D;
    let n = D + 1;
    let mut a = vec![0.0; m * n];
    let mut b = vec![0.0; m];
    for (k, (row, s)) in rows.iter().enumerate() {
        for j in 0..D {
            a[j * m + k] = row[j];
        }
        a[D * m + k] = -1.0;
        b[k] = *s;
    }
    for j in 0..D {
        let k = rows.len() + 2 * j;
        a[j * m + k] = 1.0;
        b[k] = hi[j];
        a[j * m + k + 1] = -1.0;
        b[k + 1] = -lo[j];
    }
    let mut q = vec![0.0; n];
    q[D] = 1.0;
    let (status, x) = clarabel_solve(n, &vec![0.0; n], &q, &a, &b, settings)?;
    if !matches!(status, SolverStatus::Solved | SolverStatus::AlmostSolved) {
        return Err(Error::Solver(format!(
            "clarabel (least violation LP) stopped with status {status:?}"
        )));
    }
    let t = x[D].max(0.0);
    // Relax by the least violation plus as little as the solver's accuracy allows.
    for extra in [1e-10, tol] {
        if let Some(u) = qp(t + extra)? {
            return Ok(Projection { u, feasible: false });
        }
    }
    Err(Error::Solver("relaxed projection still infeasible".into()))
}

#[cfg(test)]
mod tests {
    use super::*;
    #[cfg(feature = "reference-qp")]
    use crate::test_support::lcg;
    use nalgebra::Vector2;

    fn objective(u: &Vector2<f64>, r: &Vector2<f64>) -> f64 {
        0.5 * (u - r).norm_squared()
    }

    #[test]
    fn closed_form_by_hand() {
        let lo = Vector2::new(-1.0, -1.0);
        let hi = Vector2::new(1.0, 1.0);
        // u1 + u2 <= 0 from r = (0.5, 0.5): projection (0, 0).
        let p = project_halfspace_box(
            &Vector2::new(0.5, 0.5),
            &Vector2::new(1.0, 1.0),
            0.0,
            &lo,
            &hi,
        );
        assert!(p.feasible && p.u.norm() < 1e-15);
        // u1 <= -2 is impossible in the box: least violation u1 = -1, u2 = clamp(3) = 1.
        let p = project_halfspace_box(
            &Vector2::new(0.0, 3.0),
            &Vector2::new(1.0, 0.0),
            -2.0,
            &lo,
            &hi,
        );
        assert!(!p.feasible && p.u == Vector2::new(-1.0, 1.0));
        // Infinite S: just the box.
        let p = project_halfspace_box(
            &Vector2::new(4.0, 0.2),
            &Vector2::new(1.0, 0.0),
            f64::INFINITY,
            &lo,
            &hi,
        );
        assert!(p.feasible && p.u == Vector2::new(1.0, 0.2));
    }

    /// The closed form against clarabel and a brute-force grid, on random instances.
    #[cfg(feature = "reference-qp")]
    #[test]
    fn closed_form_agrees_with_clarabel_and_brute_force() {
        let mut seed = 42u64;
        let settings = QpSettings::default();
        let mut infeasible = 0;
        for case in 0..400 {
            let lo = Vector2::new(
                -1.0 - lcg(&mut seed).abs() * 5.0,
                -1.0 - lcg(&mut seed).abs() * 5.0,
            );
            let hi = Vector2::new(lcg(&mut seed).abs() * 5.0, lcg(&mut seed).abs() * 5.0);
            let r = Vector2::new(lcg(&mut seed) * 10.0, lcg(&mut seed) * 10.0);
            let mut a = Vector2::new(lcg(&mut seed), lcg(&mut seed));
            if case % 17 == 0 {
                a[1] = 0.0;
            }
            let b = lcg(&mut seed) * 8.0;
            let fast = project_halfspace_box(&r, &a, b, &lo, &hi);
            let general = project_general(&r, &[(a, b)], &lo, &hi, &settings).unwrap();
            assert_eq!(
                fast.feasible, general.feasible,
                "case {case}: r {r} a {a} b {b} lo {lo} hi {hi} fast {} general {}",
                fast.u, general.u
            );
            assert!(
                (fast.u - general.u).norm() < 1e-6,
                "case {case}: {} vs {} (r {r} a {a} b {b} lo {lo} hi {hi}; objective {} vs {}, a.u-b {} vs {})",
                fast.u,
                general.u,
                objective(&fast.u, &r),
                objective(&general.u, &r),
                a.dot(&fast.u) - b,
                a.dot(&general.u) - b
            );
            if !fast.feasible {
                infeasible += 1;
                continue;
            }
            // Brute force: no grid point that satisfies the constraints is closer to r.
            let n = 200;
            let best = objective(&fast.u, &r);
            for i in 0..=n {
                for j in 0..=n {
                    let u = Vector2::new(
                        lo[0] + (hi[0] - lo[0]) * i as f64 / n as f64,
                        lo[1] + (hi[1] - lo[1]) * j as f64 / n as f64,
                    );
                    if a.dot(&u) <= b {
                        assert!(
                            objective(&u, &r) >= best - 1e-9,
                            "case {case}: grid point {u} beats {}",
                            fast.u
                        );
                    }
                }
            }
            assert!(a.dot(&fast.u) <= b + 1e-9);
        }
        assert!(
            infeasible > 5 && infeasible < 300,
            "{infeasible} infeasible cases: test not informative"
        );
    }

    #[cfg(feature = "reference-qp")]
    #[test]
    fn general_several_halfspaces_feasible_and_infeasible() {
        let lo = Vector2::new(-1.0, -1.0);
        let hi = Vector2::new(1.0, 1.0);
        let s = QpSettings::default();
        // u1 <= 0 and u2 <= 0 from r = (1, 1): (0, 0).
        let p = project_general(
            &Vector2::new(1.0, 1.0),
            &[(Vector2::new(1.0, 0.0), 0.0), (Vector2::new(0.0, 1.0), 0.0)],
            &lo,
            &hi,
            &s,
        )
        .unwrap();
        assert!(p.feasible && p.u.norm() < 1e-6);
        // u1 <= -3 and -u1 <= -3 (u1 >= 3): contradictory; least worst violation at u1 = 0
        // (each violated by 3); u2 stays at r2 = 0.5.
        let p = project_general(
            &Vector2::new(0.7, 0.5),
            &[
                (Vector2::new(1.0, 0.0), -3.0),
                (Vector2::new(-1.0, 0.0), -3.0),
            ],
            &lo,
            &hi,
            &s,
        )
        .unwrap();
        assert!(!p.feasible);
        assert!((p.u - Vector2::new(0.0, 0.5)).norm() < 1e-5, "{}", p.u);
    }

    /// No point satisfies a.u <= -inf: the closed form reports it infeasible (and b = +inf,
    /// or NaN, as the comparisons read them).
    #[test]
    fn closed_form_with_infinite_or_nan_b() {
        let lo = Vector2::new(-1.0, -1.0);
        let hi = Vector2::new(1.0, 1.0);
        let (r, a) = (Vector2::new(0.5, 0.2), Vector2::new(1.0, 0.0));
        let p = project_halfspace_box(&r, &a, f64::NEG_INFINITY, &lo, &hi);
        assert!(!p.feasible && p.u == Vector2::new(-1.0, 0.2), "{p:?}");
        let p = project_halfspace_box(&r, &a, f64::INFINITY, &lo, &hi);
        assert!(p.feasible && p.u == r);
    }

    /// QpSettings reach clarabel as they say; clarabel is quiet (a co-simulation plugin must
    /// not print) and runs without presolve, as configured.
    #[cfg(feature = "reference-qp")]
    #[test]
    fn the_settings_reach_clarabel() {
        let s = QpSettings {
            tolerance: 3e-11,
            max_iter: 77,
        };
        let c = clarabel_settings(&s);
        assert_eq!(
            (c.tol_gap_abs, c.tol_gap_rel, c.tol_feas),
            (3e-11, 3e-11, 3e-11)
        );
        assert_eq!(c.max_iter, 77);
        assert!(!c.verbose && !c.presolve_enable);
    }

    /// Where clamp(r) already satisfies the rows (or there are none) it is the answer, exactly,
    /// without a solve; a zero row with S >= 0 is skipped and one with S < 0 can never hold.
    #[cfg(feature = "reference-qp")]
    #[test]
    fn general_feasible_clamp_exactly_and_zero_rows() {
        let lo = Vector2::new(-1.0, -1.0);
        let hi = Vector2::new(1.0, 1.0);
        let s = QpSettings::default();
        let r = Vector2::new(0.3, 1.7);
        let clamped = Vector2::new(0.3, 1.0);
        for rows in [
            vec![],
            vec![(Vector2::new(1.0, 1.0), 1.3)],
            vec![(Vector2::zeros(), 0.0)],
        ] {
            let p = project_general(&r, &rows, &lo, &hi, &s).unwrap();
            assert!(p.feasible && p.u == clamped, "{rows:?}: {p:?}");
        }
        let p = project_general(&r, &[(Vector2::zeros(), -0.5)], &lo, &hi, &s).unwrap();
        assert!(!p.feasible && (p.u - clamped).norm() < 1e-6, "{p:?}");
        // A skipped zero row beside one that binds: the binding one alone decides.
        let rows = [(Vector2::zeros(), 0.0), (Vector2::new(0.0, 1.0), 0.5)];
        let p = project_general(&r, &rows, &lo, &hi, &s).unwrap();
        assert!(
            p.feasible && (p.u - Vector2::new(0.3, 0.5)).norm() < 1e-6,
            "{p:?}"
        );
    }

    /// In three dimensions (2 D = 6 box rows, not 2 + D), by hand: one binding row, and two
    /// contradictory rows whose least violation is at u_x = 0.
    #[cfg(feature = "reference-qp")]
    #[test]
    fn general_in_three_dimensions_by_hand() {
        use nalgebra::Vector3;
        let lo = Vector3::new(-1.0, -2.0, -0.5);
        let hi = Vector3::new(1.0, 0.5, 2.0);
        let s = QpSettings::default();
        // u_x + u_z <= 1 from r = (2, 0.2, 3): clamp (1, 0.2, 2) violates it by 2; the
        // projection of r onto the row within the box is (0, 0.2, 1) (u_z's face is not
        // active there: r - u = (2, 0, 2) is along the row's normal).
        let r = Vector3::new(2.0, 0.2, 3.0);
        let p = project_general(&r, &[(Vector3::new(1.0, 0.0, 1.0), 1.0)], &lo, &hi, &s).unwrap();
        assert!(
            p.feasible && (p.u - Vector3::new(0.0, 0.2, 1.0)).norm() < 1e-6,
            "{p:?}"
        );
        // u_x <= -3 and u_x >= 3: least violation 3 at u_x = 0, the rest clamp(r).
        let rows = [
            (Vector3::new(1.0, 0.0, 0.0), -3.0),
            (Vector3::new(-1.0, 0.0, 0.0), -3.0),
        ];
        let p = project_general(&Vector3::new(0.7, 0.3, -4.0), &rows, &lo, &hi, &s).unwrap();
        assert!(
            !p.feasible && (p.u - Vector3::new(0.0, 0.3, -0.5)).norm() < 1e-5,
            "{p:?}"
        );
    }

    /// clarabel stopped before its first iteration (max_iter 0) returns an unchecked start:
    /// it is used only where it satisfies the rows and the box, otherwise the call fails
    /// with the status; no point outside the set is ever returned as feasible.
    #[cfg(feature = "reference-qp")]
    #[test]
    fn general_uses_an_early_stop_only_at_a_checked_point() {
        let lo = Vector2::new(-1.0, -1.0);
        let hi = Vector2::new(1.0, 1.0);
        let none = QpSettings {
            max_iter: 0,
            ..QpSettings::default()
        };
        let mut seed = 13u64;
        let (mut refused, mut answered) = (0, 0);
        for _ in 0..100 {
            let r = Vector2::new(3.0 * lcg(&mut seed), 3.0 * lcg(&mut seed));
            let rows: Vec<(Vector2<f64>, f64)> = (0..3)
                .map(|_| {
                    (
                        Vector2::new(lcg(&mut seed), lcg(&mut seed)),
                        0.2 * lcg(&mut seed),
                    )
                })
                .collect();
            match project_general(&r, &rows, &lo, &hi, &none) {
                Err(e) => {
                    assert!(e.to_string().contains("status"), "{e}");
                    refused += 1;
                }
                Ok(p) => {
                    answered += 1;
                    if p.feasible {
                        for (a, b) in &rows {
                            assert!(a.dot(&p.u) <= b + 1e-6 * a.norm(), "{p:?} {rows:?}");
                        }
                    }
                }
            }
        }
        println!("{refused} refused, {answered} answered");
        assert!(refused > 5, "{refused} refused, {answered} answered");
    }
}
