//! The robot's nominal human model: the parameters C of x_H(k+1) = x_H(k) + C varphi that a
//! potential-field person (eq. u_H_sim) with gains `HumanParams` has. The blocks of theta the
//! estimator does not estimate stay at these values.

use crate::config::HumanParams;
use nalgebra::SMatrix;

/// C of the model x_H(k+1) = x_H(k) + C varphi for the potential-field human with `params`:
/// the person's displacement [dt v + dt^2/2 u; dt u] written in the features.
pub fn nominal_theta<const D: usize, const N: usize, const P: usize>(
    params: &HumanParams,
    dt: f64,
) -> SMatrix<f64, N, P> {
    // u = c . [p_H - g, v_H, r_p, r_v] per axis.
    let c = [
        -params.k1_p,
        -params.k1_v,
        params.gamma * params.k2_p,
        params.gamma * params.k2_v,
    ];
    let mut theta = SMatrix::<f64, N, P>::zeros();
    for i in 0..D {
        for (blk, ci) in c.iter().enumerate() {
            theta[(i, blk * D + i)] = 0.5 * dt * dt * ci;
            theta[(D + i, blk * D + i)] = dt * ci;
        }
        theta[(i, D + i)] += dt;
    }
    theta
}
