//! Safety index phi = d_min^2 + rho - d^2 - k_phi d_dot (eq. safety_index), its gradients,
//! lambda_SEA (eq. lambda_SEA) and the halfspace L u <= S (eqs. set_of_safe_control,
//! safety_const).
//!
//! Discrete time, as the paper writes it: x_R_dot = (x_R(k+1) - x_R(k)) / t_s with
//! x_R(k+1) = f_R(x_R) + g_R u, so L = dphi/dx_R g_R / t_s and the drift term of S is
//! dphi/dx_R (f_R(x_R) - x_R) / t_s; x_H_dot_hat = (x_H(k+1|k) - x_H(k)) / t_s.

use crate::dynamics::DoubleIntegrator;
use nalgebra::{SMatrix, SVector};

/// Parameters of the index and the robust constraint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IndexParams {
    /// d_min.
    pub d_min: f64,
    /// eta_R.
    pub eta: f64,
    /// lambda_0.
    pub lambda0: f64,
    /// k_phi.
    pub k_phi: f64,
    /// Standard deviations in lambda_SEA (3).
    pub sigma_bound: f64,
    /// t_s.
    pub dt: f64,
    /// Also constrain where phi < 0, so that the robust linearised phi(k+1) stays <= 0.
    pub discrete_guard: bool,
}

/// The index and its parts at one state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SafetyEval<const N: usize> {
    /// phi.
    pub phi: f64,
    /// d = |p_R - p_H|.
    pub d: f64,
    /// d_dot.
    pub d_dot: f64,
    /// lambda_SEA.
    pub lambda_sea: f64,
    /// rho = eta t_s + lambda_SEA t_s.
    pub rho: f64,
    /// dphi/dx_R.
    pub grad_robot: SVector<f64, N>,
    /// dphi/dx_H = -dphi/dx_R (phi depends on relative states only).
    pub grad_human: SVector<f64, N>,
}

impl<const N: usize> SafetyEval<N> {
    /// The evaluation of nobody: phi = -inf at an infinite distance (what a person's report
    /// holds before the first step, and the scratch a step overwrites).
    pub fn none() -> Self {
        SafetyEval {
            phi: f64::NEG_INFINITY,
            d: f64::INFINITY,
            d_dot: 0.0,
            lambda_sea: 0.0,
            rho: 0.0,
            grad_robot: SVector::zeros(),
            grad_human: SVector::zeros(),
        }
    }
}

/// One safety constraint L u <= S (S = +inf when phi < 0: no constraint).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Halfspace<const D: usize> {
    /// L.
    pub l: SVector<f64, D>,
    /// S.
    pub s: f64,
}

impl<const D: usize> Halfspace<D> {
    /// The constraint every control satisfies: 0 u <= +inf.
    pub fn unconstrained() -> Self {
        Halfspace {
            l: SVector::zeros(),
            s: f64::INFINITY,
        }
    }
}

/// Evaluates phi, its gradients and lambda_SEA for robot state `x_r`, human state `x_h` and
/// the covariance of the predicted human state `sigma_h` = Sigma_H(k+1).
pub fn evaluate<const D: usize, const N: usize>(
    p: &IndexParams,
    x_r: &SVector<f64, N>,
    x_h: &SVector<f64, N>,
    sigma_h: &SMatrix<f64, N, N>,
) -> SafetyEval<N> {
    evaluate_with_residual::<D, N>(p, x_r, x_h, sigma_h, &SMatrix::zeros(), 0.0)
}

/// `evaluate` with the observed residual covariance `residual` and W = `w` I: lambda_SEA takes
/// the variance of dphi/dx_H . x_tilde as g^T (Sigma_H - W) g + max(g^T W g, g^T R g), i.e.
/// Sigma_H with W replaced by the residual covariance where, along g, that is larger.
pub fn evaluate_with_residual<const D: usize, const N: usize>(
    p: &IndexParams,
    x_r: &SVector<f64, N>,
    x_h: &SVector<f64, N>,
    sigma_h: &SMatrix<f64, N, N>,
    residual: &SMatrix<f64, N, N>,
    w: f64,
) -> SafetyEval<N> {
    let mut rel_p = SVector::<f64, D>::zeros();
    let mut rel_v = SVector::<f64, D>::zeros();
    for i in 0..D {
        rel_p[i] = x_r[i] - x_h[i];
        rel_v[i] = x_r[D + i] - x_h[D + i];
    }
    let d = rel_p.norm();
    // Direction from the human to the robot; any unit vector when they coincide.
    let n = if d > 1e-12 {
        rel_p / d
    } else {
        SVector::<f64, D>::from_fn(|i, _| if i == 0 { 1.0 } else { 0.0 })
    };
    let d_dot = n.dot(&rel_v);
    let dd = d.max(1e-12);
    let mut grad_robot = SVector::<f64, N>::zeros();
    for i in 0..D {
        // d(d^2)/dp_R = 2 rel_p; d(d_dot)/dp_R = (rel_v - d_dot n) / d; d(d_dot)/dv_R = n.
        grad_robot[i] = -2.0 * rel_p[i] - p.k_phi * (rel_v[i] - d_dot * n[i]) / dd;
        grad_robot[D + i] = -p.k_phi * n[i];
    }
    let grad_human = -grad_robot;
    let model = grad_human.dot(&(sigma_h * grad_human)).max(0.0);
    let observed = grad_human.dot(&(residual * grad_human));
    let var = model + (observed - w * grad_human.norm_squared()).max(0.0);
    let lambda_sea = p.sigma_bound / p.dt * var.sqrt() + p.lambda0;
    let rho = (p.eta + lambda_sea) * p.dt;
    let phi = p.d_min * p.d_min + rho - d * d - p.k_phi * d_dot;
    SafetyEval {
        phi,
        d,
        d_dot,
        lambda_sea,
        rho,
        grad_robot,
        grad_human,
    }
}

/// L and S of eq. safety_const for this evaluation, robot model and predicted human state.
pub fn constraint<const D: usize, const N: usize>(
    p: &IndexParams,
    eval: &SafetyEval<N>,
    robot: &DoubleIntegrator<D, N>,
    x_r: &SVector<f64, N>,
    x_h: &SVector<f64, N>,
    x_h_pred: &SVector<f64, N>,
) -> Halfspace<D> {
    let l = (robot.input_matrix().transpose() * eval.grad_robot) / p.dt;
    // Required rate of phi: -eta where phi >= 0 (eq. safety_const). Where phi < 0 the paper
    // sets no constraint; the discrete guard asks the robust linearised phi(k+1) <= 0 instead.
    let rate = if eval.phi >= 0.0 {
        -p.eta
    } else if p.discrete_guard {
        -eval.phi / p.dt
    } else {
        return Halfspace {
            l,
            s: f64::INFINITY,
        };
    };
    let human_rate = (x_h_pred - x_h) / p.dt;
    let drift_rate = (robot.drift(x_r) - x_r) / p.dt;
    let s = rate
        - eval.lambda_sea
        - eval.grad_human.dot(&human_rate)
        - eval.grad_robot.dot(&drift_rate);
    Halfspace { l, s }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use nalgebra::{Matrix4, Vector2, Vector4};

    /// The parameters of the hand-computed cases here and in the monitor's tests.
    pub(crate) fn params() -> IndexParams {
        IndexParams {
            d_min: 2.0,
            eta: 1.0,
            lambda0: 1.0,
            k_phi: 2.0,
            sigma_bound: 3.0,
            dt: 0.1,
            discrete_guard: false,
        }
    }

    /// Robot at (3, 0) moving at (-1, 0) toward a resting human at the origin, Sigma_H = 0.
    #[test]
    fn phi_l_s_and_lambda_by_hand() {
        let p = params();
        let xr = Vector4::new(3.0, 0.0, -1.0, 0.0);
        let xh = Vector4::zeros();
        let e = evaluate::<2, 4>(&p, &xr, &xh, &Matrix4::zeros());
        // d = 3, d_dot = -1, lambda = lambda0 = 1, rho = (1 + 1) 0.1 = 0.2.
        assert!((e.d - 3.0).abs() < 1e-15 && (e.d_dot + 1.0).abs() < 1e-15);
        assert!((e.lambda_sea - 1.0).abs() < 1e-15 && (e.rho - 0.2).abs() < 1e-15);
        // phi = 4 + 0.2 - 9 + 2 = -2.8.
        assert!((e.phi + 2.8).abs() < 1e-12);
        // d_min enters squared: with d_min = 3, phi = 9 + 0.2 - 9 + 2 = 2.2 (d_min = 2 cannot
        // tell d_min^2 from 2 d_min).
        let p3 = IndexParams { d_min: 3.0, ..p };
        let e3 = evaluate::<2, 4>(&p3, &xr, &xh, &Matrix4::zeros());
        assert!((e3.phi - 2.2).abs() < 1e-12, "{}", e3.phi);
        // dphi/dp_R = -2 (3, 0) - 2 ((-1, 0) - (-1)(1, 0)) / 3 = (-6, 0); dphi/dv_R = -2 (1, 0).
        assert!((e.grad_robot - Vector4::new(-6.0, 0.0, -2.0, 0.0)).norm() < 1e-12);
        // Closer and faster: robot at (2, 0) moving at (-2, 0); phi = 4 + 0.2 - 4 + 4 = 4.2.
        let xr = Vector4::new(2.0, 0.0, -2.0, 0.0);
        let e = evaluate::<2, 4>(&p, &xr, &xh, &Matrix4::zeros());
        assert!((e.phi - 4.2).abs() < 1e-12);
        let robot = DoubleIntegrator::<2, 4>::new(0.1);
        let h = constraint(&p, &e, &robot, &xr, &xh, &xh);
        // grad_robot = (-4, 0, -2, 0); L = (-4 * 0.005 - 2 * 0.1) / 0.1 = -2.2 along x.
        assert!((h.l[0] + 2.2).abs() < 1e-12 && h.l[1].abs() < 1e-15);
        // S = -1 - 1 - 0 - grad_robot . (v_R, 0) = -2 - (-4)(-2) = -10.
        assert!((h.s + 10.0).abs() < 1e-12);
    }

    /// Relative velocity not parallel to the relative position, so the tangential term of
    /// dphi/dp_R is non-zero. Human at (1, -1) moving at (0.5, 0.5), robot at (4, 3) moving at
    /// (-0.5, 0.5): rel_p = (3, 4), d = 5, n = (0.6, 0.8), rel_v = (-1, 0), d_dot = -0.6.
    #[test]
    fn phi_and_gradients_by_hand_with_a_tangential_velocity() {
        let p = params();
        let xr = Vector4::new(4.0, 3.0, -0.5, 0.5);
        let xh = Vector4::new(1.0, -1.0, 0.5, 0.5);
        let e = evaluate::<2, 4>(&p, &xr, &xh, &Matrix4::zeros());
        assert!((e.d - 5.0).abs() < 1e-15 && (e.d_dot + 0.6).abs() < 1e-15);
        // phi = 4 + 0.2 - 25 - 2 (-0.6) = -19.6.
        assert!((e.phi + 19.6).abs() < 1e-12, "{}", e.phi);
        // dphi/dp_R = -2 rel_p - k_phi (rel_v - d_dot n) / d
        //           = (-6, -8) - 2 ((-1, 0) + 0.6 (0.6, 0.8)) / 5 = (-6, -8) - (-0.256, 0.192);
        // dphi/dv_R = -k_phi n = (-1.2, -1.6).
        let want = Vector4::new(-5.744, -8.192, -1.2, -1.6);
        assert!((e.grad_robot - want).norm() < 1e-12, "{}", e.grad_robot);
        assert_eq!(e.grad_human, -e.grad_robot);
        // The tangential term is what makes dphi/dp_R differ from -2 rel_p: it is checked.
        assert!((e.grad_robot[1] + 8.0).abs() > 0.1);
    }

    /// Robot and human at the same point: the direction falls back to the x axis, so with a
    /// relative velocity (1, 0) d_dot = 1 and the tangential term vanishes; with (0, 1) the
    /// direction is still x (d_dot = 0), not y.
    #[test]
    fn coincident_positions_use_the_x_axis_as_the_direction() {
        let p = params();
        let xh = Vector4::new(1.0, 2.0, 0.0, 0.0);
        let e = evaluate::<2, 4>(
            &p,
            &Vector4::new(1.0, 2.0, 1.0, 0.0),
            &xh,
            &Matrix4::zeros(),
        );
        assert_eq!((e.d, e.d_dot), (0.0, 1.0));
        // phi = 4 + 0.2 - 0 - 2 * 1 = 2.2; dphi/dx_R = (0, 0, -k_phi n) = (0, 0, -2, 0).
        assert!((e.phi - 2.2).abs() < 1e-12, "{}", e.phi);
        assert_eq!(e.grad_robot, Vector4::new(0.0, 0.0, -2.0, 0.0));
        let e = evaluate::<2, 4>(
            &p,
            &Vector4::new(1.0, 2.0, 0.0, 1.0),
            &xh,
            &Matrix4::zeros(),
        );
        assert_eq!(e.d_dot, 0.0);
        assert_eq!(e.grad_robot[2], -2.0);
        assert_eq!(e.grad_robot[3], 0.0);
        // Just apart (d = 1e-6 along y) the direction is y.
        let e = evaluate::<2, 4>(
            &p,
            &Vector4::new(1.0, 2.0 + 1e-6, 0.0, 1.0),
            &xh,
            &Matrix4::zeros(),
        );
        assert!((e.d_dot - 1.0).abs() < 1e-12 && (e.grad_robot[3] + 2.0).abs() < 1e-12);
    }

    /// phi of a robot state (Sigma_H = 0, so lambda_SEA = lambda_0 does not depend on x_R).
    fn phi_at(p: &IndexParams, xr: &Vector4<f64>, xh: &Vector4<f64>) -> f64 {
        evaluate::<2, 4>(p, xr, xh, &Matrix4::zeros()).phi
    }

    /// dphi/dx_R and dphi/dx_H against central finite differences of phi, at states with and
    /// without a tangential relative velocity.
    #[test]
    fn gradients_match_finite_differences_of_phi() {
        let p = params();
        let cases = [
            (
                Vector4::new(4.0, 3.0, -0.5, 0.5),
                Vector4::new(1.0, -1.0, 0.5, 0.5),
            ),
            (
                Vector4::new(-1.3, 2.2, 0.7, -1.9),
                Vector4::new(0.4, 0.1, -0.3, 0.8),
            ),
            (Vector4::new(3.0, 0.0, -1.0, 0.0), Vector4::zeros()),
        ];
        let h = 1e-6;
        for (xr, xh) in cases {
            let e = evaluate::<2, 4>(&p, &xr, &xh, &Matrix4::zeros());
            for i in 0..4 {
                let mut dx = Vector4::zeros();
                dx[i] = h;
                let fd_r = (phi_at(&p, &(xr + dx), &xh) - phi_at(&p, &(xr - dx), &xh)) / (2.0 * h);
                let fd_h = (phi_at(&p, &xr, &(xh + dx)) - phi_at(&p, &xr, &(xh - dx))) / (2.0 * h);
                assert!(
                    (fd_r - e.grad_robot[i]).abs() < 1e-6,
                    "dphi/dx_R[{i}] at {xr}: fd {fd_r} vs {}",
                    e.grad_robot[i]
                );
                assert!(
                    (fd_h - e.grad_human[i]).abs() < 1e-6,
                    "dphi/dx_H[{i}]: fd {fd_h} vs {}",
                    e.grad_human[i]
                );
            }
        }
    }

    /// The linearised rate of phi along the step the robot takes with control u and the
    /// predicted human step, by finite differences of phi alone:
    /// (phi(x_R + eps (x_R(k+1) - x_R), x_H + eps (x_H(k+1|k) - x_H)) - phi) / (eps t_s).
    fn phi_rate_fd(
        p: &IndexParams,
        robot: &DoubleIntegrator<2, 4>,
        xr: &Vector4<f64>,
        xh: &Vector4<f64>,
        xh_pred: &Vector4<f64>,
        u: &Vector2<f64>,
    ) -> f64 {
        let eps = 1e-6;
        let dr = robot.step(xr, u) - xr;
        let dh = xh_pred - xh;
        let plus = phi_at(p, &(xr + dr * eps), &(xh + dh * eps));
        let minus = phi_at(p, &(xr - dr * eps), &(xh - dh * eps));
        (plus - minus) / (2.0 * eps * p.dt)
    }

    /// L u - S = phi_dot(u) - rate + lambda_SEA: L and S reproduce, for every u, the
    /// finite-difference rate of phi, with rate = -eta where phi >= 0 and, with the guard,
    /// -phi / t_s where phi < 0.
    #[test]
    fn l_and_s_match_finite_differences_of_phi_along_the_step() {
        let robot = DoubleIntegrator::<2, 4>::new(0.1);
        let xh = Vector4::new(1.0, -1.0, 0.5, 0.5);
        let xh_pred = Vector4::new(1.05, -0.93, 0.5, 0.7);
        let controls = [
            Vector2::zeros(),
            Vector2::new(3.0, -1.0),
            Vector2::new(-2.0, 4.0),
        ];
        // phi < 0 (d = 5) with the guard, and phi > 0 (d about 1.4).
        for (xr, guard) in [
            (Vector4::new(4.0, 3.0, -0.5, 0.5), true),
            (Vector4::new(2.0, 0.0, -1.5, 0.8), false),
            (Vector4::new(2.0, 0.0, -1.5, 0.8), true),
        ] {
            let p = IndexParams {
                discrete_guard: guard,
                ..params()
            };
            let e = evaluate::<2, 4>(&p, &xr, &xh, &Matrix4::zeros());
            let c = constraint(&p, &e, &robot, &xr, &xh, &xh_pred);
            let rate = if e.phi >= 0.0 { -p.eta } else { -e.phi / p.dt };
            assert!(c.s.is_finite());
            for u in controls {
                let fd = phi_rate_fd(&p, &robot, &xr, &xh, &xh_pred, &u);
                let analytic = c.l.dot(&u) - c.s + rate - e.lambda_sea;
                assert!(
                    (fd - analytic).abs() < 1e-5,
                    "phi {} u {u}: fd {fd} vs {analytic}",
                    e.phi
                );
            }
        }
    }

    /// The default (guard on) branch by hand, at the state of the tangential case (phi = -19.6):
    /// the required rate is -phi / t_s = 196 instead of no constraint.
    #[test]
    fn the_discrete_guard_constrains_where_phi_is_negative_by_hand() {
        let robot = DoubleIntegrator::<2, 4>::new(0.1);
        let xr = Vector4::new(4.0, 3.0, -0.5, 0.5);
        let xh = Vector4::new(1.0, -1.0, 0.5, 0.5);
        // Constant-velocity prediction: x_H(k+1|k) - x_H = t_s (0.5, 0.5, 0, 0).
        let xh_pred = Vector4::new(1.05, -0.95, 0.5, 0.5);
        let guarded = IndexParams {
            discrete_guard: true,
            ..params()
        };
        let e = evaluate::<2, 4>(&guarded, &xr, &xh, &Matrix4::zeros());
        let c = constraint(&guarded, &e, &robot, &xr, &xh, &xh_pred);
        // L = g_R^T grad / t_s = 0.05 dphi/dp_R + dphi/dv_R
        //   = (-0.2872 - 1.2, -0.4096 - 1.6) = (-1.4872, -2.0096).
        assert!(
            (c.l - Vector2::new(-1.4872, -2.0096)).norm() < 1e-12,
            "{}",
            c.l
        );
        // S = 196 - lambda (1) - dphi/dx_H . (0.5, 0.5, 0, 0) - dphi/dx_R . (v_R, 0)
        //   = 196 - 1 - 6.968 - (2.872 - 4.096) = 189.256.
        assert!((c.s - 189.256).abs() < 1e-9, "{}", c.s);
        // Without the guard, the same state carries no constraint; with phi >= 0 both agree.
        let unguarded = params();
        let e0 = evaluate::<2, 4>(&unguarded, &xr, &xh, &Matrix4::zeros());
        assert_eq!(e0.phi, e.phi);
        let c0 = constraint(&unguarded, &e0, &robot, &xr, &xh, &xh_pred);
        assert_eq!(c0.s, f64::INFINITY);
        assert_eq!(c0.l, c.l);
        let close = Vector4::new(2.0, 0.0, -2.0, 0.0);
        let eg = evaluate::<2, 4>(&guarded, &close, &Vector4::zeros(), &Matrix4::zeros());
        let eu = evaluate::<2, 4>(&unguarded, &close, &Vector4::zeros(), &Matrix4::zeros());
        assert!(eg.phi > 0.0);
        let zero = Vector4::zeros();
        assert_eq!(
            constraint(&guarded, &eg, &robot, &close, &zero, &zero),
            constraint(&unguarded, &eu, &robot, &close, &zero, &zero)
        );
        // At phi = 0 exactly the paper's branch (rate -eta) applies, not the guard's (rate 0).
        let at_zero = SafetyEval { phi: 0.0, ..e };
        let cz = constraint(&guarded, &at_zero, &robot, &xr, &xh, &xh_pred);
        assert!((cz.s - (189.256 - 196.0 - 1.0)).abs() < 1e-9, "{}", cz.s);
    }

    #[test]
    fn lambda_sea_grows_with_sigma_h() {
        let p = params();
        let xr = Vector4::new(3.0, 0.0, 0.0, 0.0);
        let xh = Vector4::zeros();
        let sigma = Matrix4::identity() * 0.01;
        let e = evaluate::<2, 4>(&p, &xr, &xh, &sigma);
        // grad_human = (6, 0, 2, 0): var = 0.01 * 40 = 0.4; lambda = 3 / 0.1 * sqrt(0.4) + 1.
        let expect = 30.0 * 0.4f64.sqrt() + 1.0;
        assert!((e.lambda_sea - expect).abs() < 1e-12);
        assert!((e.rho - (1.0 + expect) * 0.1).abs() < 1e-12);
    }

    /// The residual covariance replaces W along dphi/dx_H only where it is larger:
    /// var = g^T (Sigma_H - W) g + max(g^T W g, g^T R g).
    #[test]
    fn residuals_widen_lambda_only_where_they_exceed_w() {
        let p = params();
        let xr = Vector4::new(3.0, 0.0, 0.0, 0.0);
        let xh = Vector4::zeros();
        let w = 0.01;
        let sigma = Matrix4::identity() * w; // the model: W alone
                                             // g = grad_human = (6, 0, 2, 0), |g|^2 = 40: g^T W g = 0.4.
        let base = evaluate::<2, 4>(&p, &xr, &xh, &sigma);
        // A residual smaller than W along g changes nothing.
        let small = Matrix4::identity() * 0.001;
        let e = evaluate_with_residual::<2, 4>(&p, &xr, &xh, &sigma, &small, w);
        assert_eq!(e.lambda_sea, base.lambda_sea);
        // A residual orthogonal to g changes nothing either (y entries only).
        let mut side = Matrix4::zeros();
        side[(1, 1)] = 5.0;
        side[(3, 3)] = 5.0;
        let e = evaluate_with_residual::<2, 4>(&p, &xr, &xh, &sigma, &side, w);
        assert_eq!(e.lambda_sea, base.lambda_sea);
        // A large residual on x: g^T R g = 36 * 0.1 = 3.6 replaces 0.4.
        let mut big = Matrix4::zeros();
        big[(0, 0)] = 0.1;
        let e = evaluate_with_residual::<2, 4>(&p, &xr, &xh, &sigma, &big, w);
        let expect = 30.0 * (0.4f64 - 0.4 + 3.6).sqrt() + 1.0;
        assert!(
            (e.lambda_sea - expect).abs() < 1e-12,
            "{} vs {expect}",
            e.lambda_sea
        );
    }
}
