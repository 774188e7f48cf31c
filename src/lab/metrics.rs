//! Summary statistics of the experiments and the influence of Section IX.

use crate::config::HumanParams;
use crate::lab::potential_field::PotentialFieldHuman;
use nalgebra::SVector;

/// Mean of a slice (NaN when empty).
pub fn mean(x: &[f64]) -> f64 {
    if x.is_empty() {
        return f64::NAN;
    }
    x.iter().sum::<f64>() / x.len() as f64
}

/// Sample standard deviation (0 for fewer than two values).
pub fn sd(x: &[f64]) -> f64 {
    if x.len() < 2 {
        return 0.0;
    }
    let m = mean(x);
    (x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (x.len() - 1) as f64).sqrt()
}

/// Standard error of the mean.
pub fn se(x: &[f64]) -> f64 {
    if x.is_empty() {
        return f64::NAN;
    }
    sd(x) / (x.len() as f64).sqrt()
}

/// Per-step mean and standard error across episodes of equally long series.
pub fn per_step(series: &[Vec<f64>]) -> (Vec<f64>, Vec<f64>) {
    let len = series.iter().map(|s| s.len()).min().unwrap_or(0);
    let mut m = Vec::with_capacity(len);
    let mut e = Vec::with_capacity(len);
    for k in 0..len {
        let col: Vec<f64> = series.iter().map(|s| s[k]).collect();
        m.push(mean(&col));
        e.push(se(&col));
    }
    (m, e)
}

/// How far a person with gains `person` would move at the next step (period `dt`) because of
/// a robot at rest at `robot`, the person at rest at the origin with its goal there:
/// |x_H(k+1) - x_H(k+1 | no robot)|.
pub fn influence(person: &HumanParams, dt: f64, robot: [f64; 2]) -> f64 {
    let human = PotentialFieldHuman::<2, 4>::new(person.clone(), dt, 0.0);
    let xh = SVector::<f64, 4>::zeros();
    let xr = SVector::<f64, 4>::new(robot[0], robot[1], 0.0, 0.0);
    let mut no_robot = person.clone();
    no_robot.gamma = 0.0;
    let free = PotentialFieldHuman::<2, 4>::new(no_robot, dt, 0.0);
    let g = SVector::<f64, 2>::zeros();
    (human.next_mean(&xh, &xr, &g) - free.next_mean(&xh, &xr, &g)).norm()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn statistics_by_hand() {
        let x = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(mean(&x), 2.5);
        assert!((sd(&x) - (5.0f64 / 3.0).sqrt()).abs() < 1e-15);
        assert!((se(&x) - (5.0f64 / 3.0).sqrt() / 2.0).abs() < 1e-15);
        let (m, e) = per_step(&[vec![1.0, 2.0], vec![3.0, 2.0]]);
        assert_eq!(m, vec![2.0, 2.0]);
        assert!((e[0] - 1.0).abs() < 1e-15 && e[1] == 0.0);
    }

    #[test]
    fn influence_by_hand() {
        let c = crate::config::Config::default();
        // Robot 2 m away on x: acceleration gamma k2_p / d = 0.75 m/s^2 away from the robot;
        // state change [dt^2/2; dt] * 0.75 on the x axis.
        let v = influence(&c.human, c.dt, [2.0, 0.0]);
        let expect = 0.75 * ((0.5 * 0.01f64).powi(2) + 0.01).sqrt();
        assert!((v - expect).abs() < 1e-12, "{v} vs {expect}");
    }
}
