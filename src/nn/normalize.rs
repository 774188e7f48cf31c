//! Normalization of the network's inputs and targets, fitted on the training samples.
//!
//! * Input column c: `(x_c - input_mean[c]) / input_std[c]`, the std floored at
//!   [`INPUT_STD_FLOOR`] (some columns are constant, e.g. the newest entry's p_H(k) - p_H(k)).
//! * Target: `t = (x_H(k+1) - x_H(k) - output_mean) / output_scale`, with a per-component mean
//!   but ONE scalar scale for all components (the root mean of the per-component variances).
//!   A single scale keeps an isotropic process noise W = w I isotropic in normalized space
//!   (W / scale^2), so the agent's isotropic noise model and the RLS on the last layer see the
//!   same geometry in either space.
//!
//! `MlpWeights::network` folds both maps into the first and last layers, so the network it
//! returns takes raw inputs and predicts the raw displacement.

use serde::{Deserialize, Serialize};

use crate::nn::mlp::nullable_f64s;

/// Smallest input std used for scaling.
pub const INPUT_STD_FLOOR: f64 = 1e-3;
/// Smallest output scale.
pub const OUTPUT_SCALE_FLOOR: f64 = 1e-9;

/// Input and output normalization.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Normalization {
    /// Per-column input mean.
    #[serde(deserialize_with = "nullable_f64s")]
    pub input_mean: Vec<f64>,
    /// Per-column input std (already floored).
    #[serde(deserialize_with = "nullable_f64s")]
    pub input_std: Vec<f64>,
    /// Per-component mean of the displacement x_H(k+1) - x_H(k).
    #[serde(deserialize_with = "nullable_f64s")]
    pub output_mean: Vec<f64>,
    /// One scale for every output component.
    pub output_scale: f64,
}

impl Normalization {
    /// The identity map for these lengths.
    pub fn identity(input_len: usize, output_len: usize) -> Self {
        Normalization {
            input_mean: vec![0.0; input_len],
            input_std: vec![1.0; input_len],
            output_mean: vec![0.0; output_len],
            output_scale: 1.0,
        }
    }

    /// Fits on the samples `rows` of row-major `inputs` (`input_len` columns) and `labels`
    /// (`output_len` columns).
    pub fn fit(
        inputs: &[f64],
        input_len: usize,
        labels: &[f64],
        output_len: usize,
        rows: &[usize],
    ) -> Self {
        let n = rows.len().max(1) as f64;
        let (input_mean, input_var) = moments(inputs, input_len, rows, n);
        let (output_mean, output_var) = moments(labels, output_len, rows, n);
        let input_std = input_var
            .iter()
            .map(|v| v.sqrt().max(INPUT_STD_FLOOR))
            .collect();
        let mean_var = output_var.iter().sum::<f64>() / output_len.max(1) as f64;
        Normalization {
            input_mean,
            input_std,
            output_mean,
            output_scale: mean_var.sqrt().max(OUTPUT_SCALE_FLOOR),
        }
    }

    /// out = (x - mean) / std.
    pub fn normalize_input(&self, x: &[f64], out: &mut [f64]) {
        for (c, o) in out.iter_mut().enumerate() {
            *o = (x[c] - self.input_mean[c]) / self.input_std[c];
        }
    }

    /// The target of displacement `y`: (y - mean) / scale.
    pub fn normalize_output(&self, y: &[f64], out: &mut [f64]) {
        for (c, o) in out.iter_mut().enumerate() {
            *o = (y[c] - self.output_mean[c]) / self.output_scale;
        }
    }

    /// The displacement of target `t`: mean + scale t.
    pub fn denormalize_output(&self, t: &[f64], out: &mut [f64]) {
        for (c, o) in out.iter_mut().enumerate() {
            *o = self.output_mean[c] + self.output_scale * t[c];
        }
    }
}

/// Column means and (population) variances over `rows`, two-pass.
fn moments(data: &[f64], cols: usize, rows: &[usize], n: f64) -> (Vec<f64>, Vec<f64>) {
    let mut mean = vec![0.0; cols];
    for &r in rows {
        for (m, x) in mean.iter_mut().zip(&data[r * cols..(r + 1) * cols]) {
            *m += x;
        }
    }
    mean.iter_mut().for_each(|m| *m /= n);
    let mut var = vec![0.0; cols];
    for &r in rows {
        for ((v, m), x) in var
            .iter_mut()
            .zip(&mean)
            .zip(&data[r * cols..(r + 1) * cols])
        {
            *v += (x - m) * (x - m);
        }
    }
    var.iter_mut().for_each(|v| *v /= n);
    (mean, var)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fit_apply_and_invert() {
        // Two input columns (one constant), two outputs with different spreads.
        let inputs = [1.0, 5.0, 3.0, 5.0, 5.0, 5.0];
        let labels = [0.0, 10.0, 1.0, 10.0, 2.0, 16.0];
        let n = Normalization::fit(&inputs, 2, &labels, 2, &[0, 1, 2]);
        assert!((n.input_mean[0] - 3.0).abs() < 1e-12);
        assert!((n.input_std[0] - (8.0f64 / 3.0).sqrt()).abs() < 1e-12);
        assert_eq!(n.input_std[1], INPUT_STD_FLOOR, "constant column floored");
        // Variances 2/3 and 8: one scale sqrt((2/3 + 8) / 2).
        let s = ((2.0 / 3.0 + 8.0) / 2.0f64).sqrt();
        assert!((n.output_scale - s).abs() < 1e-12);
        let y = [0.3, -7.0];
        let mut t = [0.0; 2];
        let mut back = [0.0; 2];
        n.normalize_output(&y, &mut t);
        assert!((t[0] - (0.3 - 1.0) / s).abs() < 1e-12);
        n.denormalize_output(&t, &mut back);
        assert!((back[0] - y[0]).abs() < 1e-12 && (back[1] - y[1]).abs() < 1e-12);
        let mut xn = [0.0; 2];
        n.normalize_input(&[3.0, 5.0], &mut xn);
        assert_eq!(xn, [0.0, 0.0]);
    }
}
