//! The constant-velocity person: varphi = v_H (P = D features) and the nominal model
//! x_H(k+1) = x_H(k) + [dt v_H; 0], the baseline that recorded pedestrians are measured
//! against. It has no goal and no robot term: its parameters are all intrinsic, so the
//! estimator learns them under `intrinsic` and `full` uncertainty, and under `interactive`
//! (nothing robot-dependent to learn) it is the fixed constant-velocity guess.

use nalgebra::{SMatrix, SVector};

/// varphi = v_H for position dimension D, state dimension N = 2D, P = D features.
pub fn velocity_features<const D: usize, const N: usize, const P: usize>(
    x_h: &SVector<f64, N>,
) -> SVector<f64, P> {
    SVector::from_fn(|i, _| x_h[D + i])
}

/// C of x_H(k+1) = x_H(k) + C v_H for a person who keeps their velocity: dt I on the
/// position rows, zero on the velocity rows.
pub fn constant_velocity_theta<const D: usize, const N: usize, const P: usize>(
    dt: f64,
) -> SMatrix<f64, N, P> {
    SMatrix::from_fn(|i, j| if i < D && i == j { dt } else { 0.0 })
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector4;

    #[test]
    fn a_person_with_the_nominal_parameters_moves_on_at_their_velocity() {
        let x = Vector4::new(1.0, 2.0, 0.5, -0.25);
        let phi: SVector<f64, 2> = velocity_features::<2, 4, 2>(&x);
        assert_eq!(phi.as_slice(), &[0.5, -0.25]);
        let next = x + constant_velocity_theta::<2, 4, 2>(0.4) * phi;
        assert_eq!(next.as_slice(), &[1.2, 1.9, 0.5, -0.25]);
    }
}
