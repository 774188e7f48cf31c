//! Features varphi(k) of the linear human model (eqs. u_H, varphi).
//!
//! varphi = [p_H - g; v_H; (x_H - x_R) / d^2] in R^P, P = 4D, and the model is
//! x_H(k+1) = x_H(k) + Phi(k) theta: the identity part (a person keeps their state unless
//! something moves them) is structural, which keeps every feature translation-invariant so
//! that Sigma_H does not grow with the absolute coordinates of the scene. The first 2D
//! features do not depend on the robot (the intrinsic block), the last 2D do (the interactive
//! block). The potential-field human of eq. u_H_sim lies exactly in this model class.

use nalgebra::SVector;

/// Squared distances below this are clamped in 1/d^2 (the human and robot would collide).
pub const MIN_DIST_SQ: f64 = 1e-6;

/// Largest magnitude of an analytic feature for inputs within +-`input_limit`: the
/// relative velocity over the clamped d^2 (the other features are smaller).
pub fn feature_limit(input_limit: f64) -> f64 {
    2.0 * input_limit / MIN_DIST_SQ
}

/// Index ranges of the feature blocks for position dimension `D`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FeatureLayout {
    /// Position dimension.
    pub d: usize,
}

impl FeatureLayout {
    /// Number of features, 4D.
    pub fn len(&self) -> usize {
        4 * self.d
    }

    /// Always false: a layout has 4D > 0 features.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Features that do not depend on the robot: p_H - g and v_H.
    pub fn intrinsic(&self) -> std::ops::Range<usize> {
        0..2 * self.d
    }

    /// Features that depend on the robot: (x_H - x_R) / d^2.
    pub fn interactive(&self) -> std::ops::Range<usize> {
        2 * self.d..4 * self.d
    }
}

/// varphi(x_H, x_R, g) for position dimension D, state dimension N = 2D, P = 4D features.
pub fn feature_vector<const D: usize, const N: usize, const P: usize>(
    x_h: &SVector<f64, N>,
    x_r: &SVector<f64, N>,
    goal: &SVector<f64, D>,
) -> SVector<f64, P> {
    let mut phi = SVector::<f64, P>::zeros();
    let mut d2 = 0.0;
    for i in 0..D {
        let dp = x_h[i] - x_r[i];
        d2 += dp * dp;
    }
    let inv = 1.0 / d2.max(MIN_DIST_SQ);
    for i in 0..D {
        phi[i] = x_h[i] - goal[i];
        phi[D + i] = x_h[D + i];
        phi[2 * D + i] = (x_h[i] - x_r[i]) * inv;
        phi[3 * D + i] = (x_h[D + i] - x_r[D + i]) * inv;
    }
    phi
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Vector2, Vector4};

    #[test]
    fn features_by_hand() {
        let xh = Vector4::new(1.0, 2.0, 0.5, -0.5);
        let xr = Vector4::new(4.0, 6.0, 1.0, 0.0);
        let g = Vector2::new(0.0, 1.0);
        let phi: SVector<f64, 8> = feature_vector::<2, 4, 8>(&xh, &xr, &g);
        // d^2 = 9 + 16 = 25.
        let expect = [
            1.0,
            1.0,
            0.5,
            -0.5,
            -3.0 / 25.0,
            -4.0 / 25.0,
            -0.5 / 25.0,
            -0.5 / 25.0,
        ];
        for (a, b) in phi.iter().zip(expect) {
            assert!((a - b).abs() < 1e-15);
        }
        let l = FeatureLayout { d: 2 };
        assert_eq!(l.intrinsic(), 0..4);
        assert_eq!(l.interactive(), 4..8);
    }
}
