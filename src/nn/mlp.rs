//! A 4-layer dense ReLU network in f64: in -> w1 -> w2 -> 32 -> out, ReLU after the first
//! three layers, linear output. Weights are row-major (`outputs` x `inputs`) per layer.
//!
//! # Candidate fast path
//!
//! The exploration objective evaluates the network at many inputs that differ only in a few
//! columns (the newest entry's robot position and velocity, `input::robot_columns`). The first
//! layer's pre-activation splits into a fixed part and a part in those columns,
//!
//! ```text
//! z1 = b1 + sum_{c not in cols} W1[:, c] x_c  +  sum_{c in cols} W1[:, c] x_c ,
//! ```
//!
//! so [`Mlp::first_layer_partial`] computes the fixed part once per step (into the scratch)
//! and [`Mlp::last_hidden_from_partial`] adds only the |cols| columns for each candidate
//! (w1 |cols| multiply-adds instead of w1 * inputs) before the remaining two hidden layers.
//! Neither allocates.

use crate::error::{Error, Result};
use rand::Rng;
use serde::{Deserialize, Deserializer, Serialize};
use std::ops::Range;

/// Width of the third hidden layer: varphi of the last-layer adaptation has this many
/// activations (plus a bias feature in the agent's regressor).
pub const LAST_HIDDEN: usize = 32;

/// Default widths of the first two hidden layers.
pub const DEFAULT_WIDTHS: [usize; 2] = [64, 64];

/// One dense layer y = W x + b, W row-major `outputs` x `inputs`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Layer {
    /// Number of inputs (columns of W).
    pub inputs: usize,
    /// Number of outputs (rows of W).
    pub outputs: usize,
    /// W, row-major, `outputs * inputs` values (a JSON null reads as NaN and is rejected by
    /// the weights loader with its position).
    #[serde(deserialize_with = "nullable_f64s")]
    pub weight: Vec<f64>,
    /// b, `outputs` values.
    #[serde(deserialize_with = "nullable_f64s")]
    pub bias: Vec<f64>,
}

/// serde_json writes non-finite floats as `null`; read them back as NaN so that validation
/// can say which value is bad instead of a bare type error.
pub(crate) fn nullable_f64s<'de, D: Deserializer<'de>>(
    d: D,
) -> std::result::Result<Vec<f64>, D::Error> {
    let v: Vec<Option<f64>> = Vec::deserialize(d)?;
    Ok(v.into_iter().map(|x| x.unwrap_or(f64::NAN)).collect())
}

impl Layer {
    /// A zero layer of this shape.
    pub fn zeros(inputs: usize, outputs: usize) -> Self {
        Layer {
            inputs,
            outputs,
            weight: vec![0.0; inputs * outputs],
            bias: vec![0.0; outputs],
        }
    }

    /// Row i of W.
    #[inline]
    pub fn row(&self, i: usize) -> &[f64] {
        &self.weight[i * self.inputs..(i + 1) * self.inputs]
    }

    /// out = W x + b.
    #[inline]
    pub(crate) fn affine(&self, x: &[f64], out: &mut [f64]) {
        debug_assert_eq!(x.len(), self.inputs);
        for (i, o) in out[..self.outputs].iter_mut().enumerate() {
            *o = self.bias[i] + dot(self.row(i), x);
        }
    }

    /// out = max(W x + b, 0).
    #[inline]
    pub(crate) fn affine_relu(&self, x: &[f64], out: &mut [f64]) {
        debug_assert_eq!(x.len(), self.inputs);
        for (i, o) in out[..self.outputs].iter_mut().enumerate() {
            *o = (self.bias[i] + dot(self.row(i), x)).max(0.0);
        }
    }
}

/// Dot product with four independent accumulators (vectorizes; fixed order, so deterministic).
#[inline]
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0f64; 4];
    let ca = a.chunks_exact(4);
    let cb = b.chunks_exact(4);
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        acc[0] += x[0] * y[0];
        acc[1] += x[1] * y[1];
        acc[2] += x[2] * y[2];
        acc[3] += x[3] * y[3];
    }
    let mut s = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    for (x, y) in ra.iter().zip(rb) {
        s += x * y;
    }
    s
}

/// The network. Build it with [`Mlp::from_layers`], [`Mlp::he_init`] or
/// `MlpWeights::network` (which validates a weights file); a deserialized `Mlp` is not
/// re-validated.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Mlp {
    layers: [Layer; 4],
}

/// Preallocated intermediate activations of one [`Mlp`].
#[derive(Clone, Debug)]
pub struct MlpScratch {
    h1: Vec<f64>,
    h2: Vec<f64>,
    h3: Vec<f64>,
    /// Fixed part of the first layer's pre-activation (candidate fast path).
    partial: Vec<f64>,
    /// Columns left out of `partial`.
    cols: Range<usize>,
}

impl MlpScratch {
    /// Scratch sized for `mlp`.
    pub fn new(mlp: &Mlp) -> Self {
        let [w1, w2, w3] = mlp.widths();
        MlpScratch {
            h1: vec![0.0; w1],
            h2: vec![0.0; w2],
            h3: vec![0.0; w3],
            partial: vec![0.0; w1],
            cols: 0..0,
        }
    }
}

impl Mlp {
    /// A network from its four layers; checks that the shapes chain, that the third hidden
    /// layer has `LAST_HIDDEN` units and that every value is finite.
    pub fn from_layers(layers: [Layer; 4]) -> Result<Self> {
        for (i, l) in layers.iter().enumerate() {
            let n = i + 1;
            if l.inputs == 0 || l.outputs == 0 {
                return Err(Error::Weights(format!(
                    "layer {n} has shape {} x {}, expected non-empty",
                    l.outputs, l.inputs
                )));
            }
            if i > 0 && l.inputs != layers[i - 1].outputs {
                return Err(Error::Weights(format!(
                    "layer {n} takes {} inputs but layer {} has {} outputs",
                    l.inputs,
                    i,
                    layers[i - 1].outputs
                )));
            }
            if l.weight.len() != l.inputs * l.outputs {
                return Err(Error::Weights(format!(
                    "layer {n} weight has {} values, expected {}",
                    l.weight.len(),
                    l.inputs * l.outputs
                )));
            }
            if l.bias.len() != l.outputs {
                return Err(Error::Weights(format!(
                    "layer {n} bias has {} values, expected {}",
                    l.bias.len(),
                    l.outputs
                )));
            }
            for (name, vals) in [("weight", &l.weight), ("bias", &l.bias)] {
                if let Some((j, v)) = vals.iter().enumerate().find(|(_, v)| !v.is_finite()) {
                    let what = if v.is_nan() { "NaN" } else { "infinite" };
                    return Err(Error::Weights(format!("layer {n} {name}[{j}] is {what}")));
                }
            }
        }
        if layers[2].outputs != LAST_HIDDEN {
            return Err(Error::Weights(format!(
                "layer 3 has {} outputs, expected {LAST_HIDDEN}",
                layers[2].outputs
            )));
        }
        Ok(Mlp { layers })
    }

    /// He initialization (W ~ N(0, 2 / fan_in), b = 0) from `rng`.
    pub fn he_init<R: Rng>(inputs: usize, widths: [usize; 2], outputs: usize, rng: &mut R) -> Self {
        let sizes = [inputs, widths[0], widths[1], LAST_HIDDEN, outputs];
        let layers: [Layer; 4] = std::array::from_fn(|i| {
            let mut l = Layer::zeros(sizes[i], sizes[i + 1]);
            let std = (2.0 / sizes[i] as f64).sqrt();
            for w in l.weight.iter_mut() {
                *w = std * crate::human::potential_field::standard_normal(rng);
            }
            l
        });
        Mlp { layers }
    }

    /// The four layers.
    pub fn layers(&self) -> &[Layer; 4] {
        &self.layers
    }

    pub(crate) fn layers_mut(&mut self) -> &mut [Layer; 4] {
        &mut self.layers
    }

    /// Input length.
    pub fn input_len(&self) -> usize {
        self.layers[0].inputs
    }

    /// Output length.
    pub fn output_len(&self) -> usize {
        self.layers[3].outputs
    }

    /// Hidden widths [w1, w2, 32].
    pub fn widths(&self) -> [usize; 3] {
        [
            self.layers[0].outputs,
            self.layers[1].outputs,
            self.layers[2].outputs,
        ]
    }

    /// Number of parameters.
    pub fn parameter_count(&self) -> usize {
        self.layers
            .iter()
            .map(|l| l.weight.len() + l.bias.len())
            .sum()
    }

    /// The network's output for `input` into `out` (length `output_len`).
    pub fn forward(&self, input: &[f64], scratch: &mut MlpScratch, out: &mut [f64]) {
        assert_eq!(input.len(), self.input_len(), "Mlp::forward: input length");
        assert_eq!(out.len(), self.output_len(), "Mlp::forward: output length");
        let [l1, l2, l3, l4] = &self.layers;
        l1.affine_relu(input, &mut scratch.h1);
        l2.affine_relu(&scratch.h1, &mut scratch.h2);
        l3.affine_relu(&scratch.h2, &mut scratch.h3);
        l4.affine(&scratch.h3, out);
    }

    /// varphi: the post-activation output of the third hidden layer for `input`.
    pub fn last_hidden(
        &self,
        input: &[f64],
        scratch: &mut MlpScratch,
        out: &mut [f64; LAST_HIDDEN],
    ) {
        assert_eq!(
            input.len(),
            self.input_len(),
            "Mlp::last_hidden: input length"
        );
        let [l1, l2, l3, _] = &self.layers;
        l1.affine_relu(input, &mut scratch.h1);
        l2.affine_relu(&scratch.h1, &mut scratch.h2);
        l3.affine_relu(&scratch.h2, out);
    }

    /// The last layer: (W, out x 32 row-major; b, out).
    pub fn last_layer(&self) -> (&[f64], &[f64]) {
        (&self.layers[3].weight, &self.layers[3].bias)
    }

    /// out = W_4 h + b_4: the stored last layer applied to activations `h`.
    pub fn output_from_hidden(&self, h: &[f64; LAST_HIDDEN], out: &mut [f64]) {
        assert_eq!(
            out.len(),
            self.output_len(),
            "Mlp::output_from_hidden: output length"
        );
        self.layers[3].affine(h, out);
    }

    /// Candidate fast path, step 1: stores in `scratch` the first layer's pre-activation
    /// from every input column except `cols` (whose values in `input` are ignored).
    pub fn first_layer_partial(&self, input: &[f64], cols: Range<usize>, scratch: &mut MlpScratch) {
        assert_eq!(
            input.len(),
            self.input_len(),
            "Mlp::first_layer_partial: input length"
        );
        assert!(
            cols.start <= cols.end && cols.end <= input.len(),
            "Mlp::first_layer_partial: columns {cols:?} out of 0..{}",
            input.len()
        );
        let l1 = &self.layers[0];
        for (i, p) in scratch.partial.iter_mut().enumerate() {
            let row = l1.row(i);
            *p = l1.bias[i]
                + dot(&row[..cols.start], &input[..cols.start])
                + dot(&row[cols.end..], &input[cols.end..]);
        }
        scratch.cols = cols;
    }

    /// Candidate fast path, step 2: varphi for the input whose columns `cols` (as given to
    /// `first_layer_partial`) take `values`, the others those given to `first_layer_partial`.
    pub fn last_hidden_from_partial(
        &self,
        values: &[f64],
        scratch: &mut MlpScratch,
        out: &mut [f64; LAST_HIDDEN],
    ) {
        let cols = scratch.cols.clone();
        assert_eq!(
            values.len(),
            cols.len(),
            "Mlp::last_hidden_from_partial: values for columns {cols:?}"
        );
        let [l1, l2, l3, _] = &self.layers;
        for (i, h) in scratch.h1.iter_mut().enumerate() {
            let w = &l1.row(i)[cols.clone()];
            let mut z = scratch.partial[i];
            for (a, b) in w.iter().zip(values) {
                z += a * b;
            }
            *h = z.max(0.0);
        }
        l2.affine_relu(&scratch.h1, &mut scratch.h2);
        l3.affine_relu(&scratch.h2, out);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn forward_by_hand_on_a_tiny_network() {
        // in 1 -> 1 -> 1 -> 32 -> 1 with hand-chosen weights.
        let mut l3 = Layer::zeros(1, LAST_HIDDEN);
        l3.weight[0] = 2.0;
        l3.weight[1] = -1.0; // unit 1 stays at 0 after ReLU
        let mut l4 = Layer::zeros(LAST_HIDDEN, 1);
        l4.weight[0] = 0.5;
        l4.weight[1] = 100.0;
        l4.bias[0] = 0.25;
        let l1 = Layer {
            inputs: 1,
            outputs: 1,
            weight: vec![3.0],
            bias: vec![-1.0],
        };
        let l2 = Layer {
            inputs: 1,
            outputs: 1,
            weight: vec![1.0],
            bias: vec![0.5],
        };
        let mlp = Mlp::from_layers([l1, l2, l3, l4]).unwrap();
        let mut s = MlpScratch::new(&mlp);
        let mut out = [0.0];
        mlp.forward(&[1.0], &mut s, &mut out);
        // h1 = relu(3 - 1) = 2, h2 = 2.5, h3 = [5, 0, ...], y = 2.5 + 0.25.
        assert_eq!(out[0], 2.75);
        mlp.forward(&[0.0], &mut s, &mut out);
        // h1 = 0, h2 = 0.5, h3 = [1, 0..], y = 0.75.
        assert_eq!(out[0], 0.75);
    }

    #[test]
    fn candidate_fast_path_equals_forward() {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let mlp = Mlp::he_init(40, [64, 64], 4, &mut rng);
        let mut s = MlpScratch::new(&mlp);
        let base: Vec<f64> = (0..40).map(|_| rng.random_range(-3.0..3.0)).collect();
        let cols = crate::nn::input::robot_columns(2, 3);
        mlp.first_layer_partial(&base, cols.clone(), &mut s);
        let mut worst = 0.0f64;
        let mut active = 0;
        for _ in 0..50 {
            let vals: Vec<f64> = (0..4).map(|_| rng.random_range(-5.0..5.0)).collect();
            let mut h_fast = [0.0; LAST_HIDDEN];
            mlp.last_hidden_from_partial(&vals, &mut s, &mut h_fast);
            let mut x = base.clone();
            x[cols.clone()].copy_from_slice(&vals);
            let mut s2 = MlpScratch::new(&mlp);
            let mut h = [0.0; LAST_HIDDEN];
            mlp.last_hidden(&x, &mut s2, &mut h);
            for (a, b) in h.iter().zip(&h_fast) {
                worst = worst.max((a - b).abs());
                active += (*a > 0.0) as usize;
            }
            let mut y = [0.0; 4];
            let mut y_fast = [0.0; 4];
            mlp.forward(&x, &mut s2, &mut y);
            mlp.output_from_hidden(&h_fast, &mut y_fast);
            for (a, b) in y.iter().zip(&y_fast) {
                worst = worst.max((a - b).abs());
            }
        }
        assert!(worst < 1e-12, "fast path differs by {worst}");
        assert!(
            active > 200,
            "too few active units ({active}) for a meaningful check"
        );
    }

    #[test]
    fn from_layers_rejects_bad_shapes_and_values() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let good = Mlp::he_init(6, [5, 4], 3, &mut rng);
        assert!(Mlp::from_layers(good.layers().clone()).is_ok());
        let mut l = good.layers().clone();
        l[1].weight.pop();
        let e = Mlp::from_layers(l).unwrap_err();
        assert_eq!(
            e,
            Error::Weights("layer 2 weight has 19 values, expected 20".into())
        );
        let mut l = good.layers().clone();
        l[0].bias[3] = f64::NAN;
        assert_eq!(
            Mlp::from_layers(l).unwrap_err(),
            Error::Weights("layer 1 bias[3] is NaN".into())
        );
        let mut l = good.layers().clone();
        l[2] = Layer::zeros(4, 16);
        l[3] = Layer::zeros(16, 3);
        assert_eq!(
            Mlp::from_layers(l).unwrap_err(),
            Error::Weights("layer 3 has 16 outputs, expected 32".into())
        );
        let mut l = good.layers().clone();
        l[1] = Layer::zeros(7, 4);
        assert!(
            matches!(Mlp::from_layers(l), Err(Error::Weights(m)) if m.contains("layer 2 takes 7 inputs"))
        );
    }

    #[test]
    fn dot_matches_naive_sum() {
        let a: Vec<f64> = (0..13).map(|i| i as f64 * 0.5 - 2.0).collect();
        let b: Vec<f64> = (0..13).map(|i| (i * i) as f64 * 0.1).collect();
        let naive: f64 = a.iter().zip(&b).map(|(x, y)| x * y).sum();
        assert!((dot(&a, &b) - naive).abs() < 1e-12);
    }
}
