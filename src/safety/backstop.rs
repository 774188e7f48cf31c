//! The model-free backstop: speed and separation monitoring in the spirit of ISO/TS 15066.
//! Whatever the human model predicts, the robot keeps a separation it can defend against any
//! person who moves at up to V = `human.v_max` in any direction.
//!
//! Index (metres): phi_B = d_min + c^2 / (2 a) - d, with d the distance, s = n . v_R the
//! robot's speed away from the person (n the unit vector from the person to the robot),
//! c = max(0, V - s) the worst-case closing speed and a the escape deceleration
//! (`safety.backstop_accel`). phi_B <= 0 means: if the person ran straight at the robot from
//! now on, the robot accelerating away at a would stop the closing (s = V) before d reaches
//! d_min. Along such an escape d_dot = s - V = -c and s_dot >= a (the turning of n only adds
//! |v_t|^2 / d), so phi_B_dot = -(c / a) s_dot + c <= 0: the set phi_B <= 0 is invariant, for
//! every person slower than the robot (V < v_max; the robot's speed box contains the disc of
//! radius v_max, so it can reach any escape speed below v_max in any direction).
//!
//! Constraint (as eq. safety_const, worst case over the person's velocity, no model):
//!   dphi_B/dx_R . x_R_dot + V |dphi_B/dp_H| <= rate,
//! rate = 0 where phi_B >= 0 (do not get worse) and -phi_B / t_s where phi_B < 0 (do not
//! cross zero within the period), with x_R_dot = (f_R(x_R) + g_R u - x_R) / t_s, so
//! L = g_R^T dphi_B/dx_R / t_s. Gradients, with v_t = v_R - s n:
//!   dphi_B/dp_R = -(c / a) v_t / d - n,  dphi_B/dv_R = -(c / a) n,  dphi_B/dp_H = -dphi_B/dp_R.

use crate::dynamics::DoubleIntegrator;
use crate::safety::index::Halfspace;
use nalgebra::SVector;

/// Settings of the backstop.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BackstopParams {
    /// Separation to keep (d_min).
    pub d_min: f64,
    /// Largest speed of any person, V.
    pub v_human: f64,
    /// Escape deceleration a.
    pub accel: f64,
    /// t_s.
    pub dt: f64,
}

/// The backstop index and its gradients at one state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BackstopEval<const N: usize> {
    /// phi_B (m).
    pub phi: f64,
    /// Worst-case closing speed c.
    pub closing: f64,
    /// dphi_B/dx_R.
    pub grad_robot: SVector<f64, N>,
    /// |dphi_B/dp_H|.
    pub grad_human_norm: f64,
}

/// phi_B and its gradients for robot state `x_r` and the person's position (first D entries
/// of `x_h`; the person's velocity is not used).
pub fn evaluate<const D: usize, const N: usize>(
    p: &BackstopParams,
    x_r: &SVector<f64, N>,
    x_h: &SVector<f64, N>,
) -> BackstopEval<N> {
    let mut rel = SVector::<f64, D>::zeros();
    let mut v = SVector::<f64, D>::zeros();
    for i in 0..D {
        rel[i] = x_r[i] - x_h[i];
        v[i] = x_r[D + i];
    }
    let d = rel.norm();
    let n = if d > 1e-12 {
        rel / d
    } else {
        SVector::<f64, D>::from_fn(|i, _| if i == 0 { 1.0 } else { 0.0 })
    };
    let s = n.dot(&v);
    let c = (p.v_human - s).max(0.0);
    let k = c / p.accel;
    let tangential = (v - n * s) / d.max(1e-12);
    let mut grad_robot = SVector::<f64, N>::zeros();
    for i in 0..D {
        grad_robot[i] = -k * tangential[i] - n[i];
        grad_robot[D + i] = -k * n[i];
    }
    let grad_human_norm = (tangential * k + n).norm();
    BackstopEval {
        phi: p.d_min + c * c / (2.0 * p.accel) - d,
        closing: c,
        grad_robot,
        grad_human_norm,
    }
}

/// L u <= S of the backstop for this evaluation.
pub fn constraint<const D: usize, const N: usize>(
    p: &BackstopParams,
    eval: &BackstopEval<N>,
    robot: &DoubleIntegrator<D, N>,
    x_r: &SVector<f64, N>,
) -> Halfspace<D> {
    let l = (robot.input_matrix().transpose() * eval.grad_robot) / p.dt;
    let rate = if eval.phi >= 0.0 {
        0.0
    } else {
        -eval.phi / p.dt
    };
    let drift_rate = (robot.drift(x_r) - x_r) / p.dt;
    let s = rate - p.v_human * eval.grad_human_norm - eval.grad_robot.dot(&drift_rate);
    Halfspace { l, s }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector4;

    fn params() -> BackstopParams {
        BackstopParams {
            d_min: 2.0,
            v_human: 1.5,
            accel: 5.0,
            dt: 0.1,
        }
    }

    /// Robot at (4, 0) moving at (-1, 0) towards a person at the origin.
    #[test]
    fn index_and_constraint_by_hand() {
        let p = params();
        let xr = Vector4::new(4.0, 0.0, -1.0, 0.0);
        let e = evaluate::<2, 4>(&p, &xr, &Vector4::zeros());
        // s = -1, c = 2.5, phi = 2 + 6.25 / 10 - 4 = -1.375.
        assert!((e.closing - 2.5).abs() < 1e-15 && (e.phi + 1.375).abs() < 1e-12);
        // v_t = 0: grad_p = -n = (-1, 0); grad_v = -(c / a) n = (-0.5, 0).
        assert!((e.grad_robot - Vector4::new(-1.0, 0.0, -0.5, 0.0)).norm() < 1e-15);
        assert!((e.grad_human_norm - 1.0).abs() < 1e-15);
        let robot = DoubleIntegrator::<2, 4>::new(0.1);
        let h = constraint(&p, &e, &robot, &xr);
        // L = (dt^2 / 2 * -1 + dt * -0.5) / dt = -0.55 along x.
        assert!((h.l[0] + 0.55).abs() < 1e-12 && h.l[1].abs() < 1e-15);
        // S = 1.375 / 0.1 - 1.5 * 1 - grad_p . v_R = 13.75 - 1.5 - 1 = 11.25.
        assert!((h.s - 11.25).abs() < 1e-12);
    }

    /// The gradient against central finite differences, with a tangential velocity.
    #[test]
    fn gradients_match_finite_differences() {
        let p = params();
        let xr = Vector4::new(2.5, 1.0, -0.7, 1.3);
        let xh = Vector4::new(0.3, -0.4, 0.0, 0.0);
        let e = evaluate::<2, 4>(&p, &xr, &xh);
        assert!(e.closing > 0.0);
        let h = 1e-6;
        for i in 0..4 {
            let mut up = xr;
            let mut dn = xr;
            up[i] += h;
            dn[i] -= h;
            let fd = (evaluate::<2, 4>(&p, &up, &xh).phi - evaluate::<2, 4>(&p, &dn, &xh).phi)
                / (2.0 * h);
            assert!(
                (fd - e.grad_robot[i]).abs() < 1e-6,
                "entry {i}: {fd} vs {}",
                e.grad_robot[i]
            );
        }
        let mut g_h = nalgebra::Vector2::zeros();
        for i in 0..2 {
            let mut up = xh;
            let mut dn = xh;
            up[i] += h;
            dn[i] -= h;
            g_h[i] = (evaluate::<2, 4>(&p, &xr, &up).phi - evaluate::<2, 4>(&p, &xr, &dn).phi)
                / (2.0 * h);
        }
        assert!((g_h.norm() - e.grad_human_norm).abs() < 1e-6);
    }

    /// Where phi_B >= 0 the required rate is 0 (do not get worse): robot at (2.5, 0) moving at
    /// (-1, 0), s = -1, c = 2.5, phi_B = 2 + 0.625 - 2.5 = 0.125; L = -0.55 along x and
    /// S = 0 - 1.5 * 1 - (-1)(-1) = -2.5.
    #[test]
    fn inside_the_backstop_set_the_rate_is_zero_by_hand() {
        let p = params();
        let xr = Vector4::new(2.5, 0.0, -1.0, 0.0);
        let e = evaluate::<2, 4>(&p, &xr, &Vector4::zeros());
        assert!((e.phi - 0.125).abs() < 1e-12, "{}", e.phi);
        let h = constraint(&p, &e, &DoubleIntegrator::<2, 4>::new(0.1), &xr);
        assert!((h.l[0] + 0.55).abs() < 1e-12 && h.l[1].abs() < 1e-15);
        assert!((h.s + 2.5).abs() < 1e-12, "{}", h.s);
    }

    /// L u - S = (worst-case rate of phi_B) - rate for every u, the worst-case rate taken from
    /// finite differences of phi_B alone: along the robot's step, plus V times the norm of
    /// its gradient in the person's position. At a state with a tangential velocity (so that
    /// |dphi_B/dp_H| != 1), inside and outside the set phi_B <= 0.
    #[test]
    fn l_and_s_match_the_finite_difference_worst_case_rate() {
        let p = params();
        let robot = DoubleIntegrator::<2, 4>::new(0.1);
        let xh = Vector4::new(0.3, -0.4, 0.0, 0.0);
        let phi = |xr: &Vector4<f64>, xh: &Vector4<f64>| evaluate::<2, 4>(&p, xr, xh).phi;
        for xr in [
            Vector4::new(2.5, 1.0, -0.7, 1.3),
            Vector4::new(1.8, 0.9, -1.2, 0.4),
        ] {
            let e = evaluate::<2, 4>(&p, &xr, &xh);
            assert!(
                (e.grad_human_norm - 1.0).abs() > 0.01,
                "{}",
                e.grad_human_norm
            );
            let c = constraint(&p, &e, &robot, &xr);
            let rate = if e.phi >= 0.0 { 0.0 } else { -e.phi / p.dt };
            let h = 1e-6;
            let mut g_h = nalgebra::Vector2::zeros();
            for i in 0..2 {
                let mut dx = Vector4::zeros();
                dx[i] = h;
                g_h[i] = (phi(&xr, &(xh + dx)) - phi(&xr, &(xh - dx))) / (2.0 * h);
            }
            for u in [
                nalgebra::Vector2::zeros(),
                nalgebra::Vector2::new(3.0, -2.0),
            ] {
                let dr = robot.step(&xr, &u) - xr;
                let along =
                    (phi(&(xr + dr * h), &xh) - phi(&(xr - dr * h), &xh)) / (2.0 * h * p.dt);
                let worst = along + p.v_human * g_h.norm();
                let analytic = c.l.dot(&u) - c.s + rate;
                assert!(
                    (worst - analytic).abs() < 1e-5,
                    "{xr} {u}: {worst} vs {analytic}"
                );
            }
        }
    }

    /// Robot on the person: the direction falls back to the x axis, so a robot moving at
    /// (0, 1) has s = 0 along it and the full closing speed V: phi_B = 2 + 1.5^2 / 10 = 2.225
    /// and dphi_B/dv_R = -(c / a) n = (-0.3, 0).
    #[test]
    fn coincident_positions_use_the_x_axis() {
        let p = params();
        let xh = Vector4::new(1.0, 1.0, 0.0, 0.0);
        let e = evaluate::<2, 4>(&p, &Vector4::new(1.0, 1.0, 0.0, 1.0), &xh);
        assert_eq!(e.closing, 1.5);
        assert!((e.phi - 2.225).abs() < 1e-12, "{}", e.phi);
        assert!((e.grad_robot[2] + 0.3).abs() < 1e-15 && e.grad_robot[3] == 0.0);
    }

    /// Fleeing faster than V: no closing speed, phi_B = d_min - d.
    #[test]
    fn fleeing_faster_than_the_person_leaves_only_the_distance() {
        let p = params();
        let e = evaluate::<2, 4>(&p, &Vector4::new(3.0, 0.0, 1.8, 0.0), &Vector4::zeros());
        assert_eq!(e.closing, 0.0);
        assert!((e.phi + 1.0).abs() < 1e-15);
    }
}
