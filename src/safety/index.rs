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

/// One safety constraint L u <= S (S = +inf when phi < 0: no constraint).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Halfspace<const D: usize> {
    /// L.
    pub l: SVector<f64, D>,
    /// S.
    pub s: f64,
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
mod tests {
    use super::*;
    use nalgebra::{Matrix4, Vector4};

    fn params() -> IndexParams {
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
