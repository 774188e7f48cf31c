//! Control-affine double integrator, x(k+1) = f(x) + g(x) u (eq. control_affine), for the
//! robot and the simulated person. State x = [position; velocity] in R^N, N = 2D.

use nalgebra::{SMatrix, SVector};

/// Discrete double integrator of position dimension `D` and state dimension `N = 2D`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DoubleIntegrator<const D: usize, const N: usize> {
    /// Time step (s).
    pub dt: f64,
}

impl<const D: usize, const N: usize> DoubleIntegrator<D, N> {
    const SHAPE_OK: () = assert!(
        N == 2 * D,
        "state dimension must be twice the position dimension"
    );

    /// A double integrator with time step `dt`.
    pub fn new(dt: f64) -> Self {
        let () = Self::SHAPE_OK;
        DoubleIntegrator { dt }
    }

    /// f(x) = [p + dt v; v].
    pub fn drift(&self, x: &SVector<f64, N>) -> SVector<f64, N> {
        let mut out = *x;
        for i in 0..D {
            out[i] += self.dt * x[D + i];
        }
        out
    }

    /// g(x) = [dt^2/2 I; dt I] (constant).
    pub fn input_matrix(&self) -> SMatrix<f64, N, D> {
        let mut g = SMatrix::<f64, N, D>::zeros();
        for i in 0..D {
            g[(i, i)] = 0.5 * self.dt * self.dt;
            g[(D + i, i)] = self.dt;
        }
        g
    }

    /// x(k+1) = f(x) + g u.
    pub fn step(&self, x: &SVector<f64, N>, u: &SVector<f64, D>) -> SVector<f64, N> {
        let mut out = self.drift(x);
        for i in 0..D {
            out[i] += 0.5 * self.dt * self.dt * u[i];
            out[D + i] += self.dt * u[i];
        }
        out
    }
}

/// Position part of a state.
pub fn position<const D: usize, const N: usize>(x: &SVector<f64, N>) -> SVector<f64, D> {
    x.fixed_rows::<D>(0).into_owned()
}

/// Velocity part of a state.
pub fn velocity<const D: usize, const N: usize>(x: &SVector<f64, N>) -> SVector<f64, D> {
    x.fixed_rows::<D>(D).into_owned()
}

/// The per-step control box: |u_i| <= u_max intersected with the controls that keep
/// |v_i + dt u_i| <= v_max. Never empty: when |v_i| already exceeds v_max the bound saturates
/// at +-u_max (full braking).
pub fn control_box<const D: usize, const N: usize>(
    x: &SVector<f64, N>,
    dt: f64,
    u_max: f64,
    v_max: f64,
) -> (SVector<f64, D>, SVector<f64, D>) {
    let mut lo = SVector::<f64, D>::zeros();
    let mut hi = SVector::<f64, D>::zeros();
    for i in 0..D {
        let v = x[D + i];
        lo[i] = ((-v_max - v) / dt).clamp(-u_max, u_max);
        hi[i] = ((v_max - v) / dt).clamp(-u_max, u_max);
    }
    (lo, hi)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Vector2, Vector4};

    #[test]
    fn step_equals_drift_plus_input_matrix() {
        let m = DoubleIntegrator::<2, 4>::new(0.1);
        let x = Vector4::new(1.0, -2.0, 0.5, 3.0);
        let u = Vector2::new(2.0, -1.0);
        let a = m.step(&x, &u);
        let b = m.drift(&x) + m.input_matrix() * u;
        assert!((a - b).norm() < 1e-15);
        // Hand numbers: p = 1 + 0.05 + 0.005*2, v = 0.5 + 0.2.
        assert!((a[0] - 1.06).abs() < 1e-12 && (a[2] - 0.7).abs() < 1e-12);
    }

    #[test]
    fn control_box_respects_speed_limit_and_is_never_empty() {
        let x = Vector4::new(0.0, 0.0, 1.95, -5.0);
        let (lo, hi) = control_box::<2, 4>(&x, 0.1, 10.0, 2.0);
        assert!((hi[0] - 0.5).abs() < 1e-12 && (lo[0] + 10.0).abs() < 1e-12);
        // Over the limit: the box is a single full-braking value, still lo <= hi.
        assert_eq!(lo[1], 10.0);
        assert_eq!(hi[1], 10.0);
    }
}
