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
//! Neither allocates. Typical use for the candidate next step of J(u):
//!
//! ```text
//! history.write_input_with_last(&x_h_pred, &x_r_any, &goal, &mut input);   // once per step
//! net.first_layer_partial(&input, robot_columns(2, h), &mut scratch);      // once per step
//! for u in candidates {                                                     // per candidate
//!     let x_r = f_R(x_r) + g_R u;
//!     let values = [x_r[0] - x_h_pred[0], x_r[1] - x_h_pred[1], x_r[2], x_r[3]];
//!     net.last_hidden_from_partial(&values, &mut scratch, &mut varphi);
//! }
//! ```
//!
//! Inference (every method here) evaluates each layer as `b + sum_j x_j W[:, j]` over the
//! non-zero inputs x_j from a transposed copy of W: after a ReLU about half the inputs are
//! zero and are skipped, and the column updates vectorize. Training uses the row-major
//! layers directly (`train::accumulate`); both compute the same function up to rounding.

use crate::error::{Error, Result};
use crate::wide::wide_kernel;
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
/// can say which value is bad instead of a bare type error. Binary formats (the agent's saved
/// state) store plain floats: there the values are read as written.
pub(crate) fn nullable_f64s<'de, D: Deserializer<'de>>(
    d: D,
) -> std::result::Result<Vec<f64>, D::Error> {
    if !d.is_human_readable() {
        return Vec::deserialize(d);
    }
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

    #[cfg(feature = "lab")] // used by lab::train only
    /// out = W x + b.
    #[inline]
    pub(crate) fn affine(&self, x: &[f64], out: &mut [f64]) {
        debug_assert_eq!(x.len(), self.inputs);
        for (i, o) in out[..self.outputs].iter_mut().enumerate() {
            *o = self.bias[i] + dot(self.row(i), x);
        }
    }

    #[cfg(feature = "lab")] // used by lab::train only
    /// out = max(W x + b, 0).
    #[inline]
    pub(crate) fn affine_relu(&self, x: &[f64], out: &mut [f64]) {
        debug_assert_eq!(x.len(), self.inputs);
        for (i, o) in out[..self.outputs].iter_mut().enumerate() {
            *o = (self.bias[i] + dot(self.row(i), x)).max(0.0);
        }
    }
}

#[cfg(feature = "lab")] // used by lab::train only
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
/// `MlpWeights::network` (which validates a weights file); deserializing an `Mlp` validates
/// it too (`from_layers`).
///
/// Besides the row-major layers (the canonical form, serialized) it keeps a transposed copy
/// of each weight matrix for inference: a layer is evaluated as `b + sum_j x_j W[:, j]` over
/// the non-zero inputs x_j (after a ReLU about half are zero), contiguous `axpy`s that skip
/// inactive units. The copies are rebuilt whenever the layers change.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "MlpLayers", into = "MlpLayers")]
pub struct Mlp {
    layers: [Layer; 4],
    /// W^T of each layer, `inputs` x `outputs` row-major.
    transposed: [Vec<f64>; 4],
}

/// Serialized form of [`Mlp`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct MlpLayers {
    layers: [Layer; 4],
}

impl TryFrom<MlpLayers> for Mlp {
    type Error = Error;
    fn try_from(m: MlpLayers) -> Result<Self> {
        Mlp::from_layers(m.layers)
    }
}

impl From<Mlp> for MlpLayers {
    fn from(m: Mlp) -> Self {
        MlpLayers { layers: m.layers }
    }
}

fn transpose(l: &Layer) -> Vec<f64> {
    let mut t = vec![0.0; l.weight.len()];
    for i in 0..l.outputs {
        for j in 0..l.inputs {
            t[j * l.outputs + i] = l.weight[i * l.inputs + j];
        }
    }
    t
}

wide_kernel! {
    /// out = b + sum over non-zero x_j of x_j W[:, j] (W^T row-major in `t`), then ReLU if `relu`.
    fn sparse_affine(t: &[f64], bias: &[f64], x: &[f64], out: &mut [f64], relu: bool)
        = sparse_affine_wide / sparse_affine_portable;
}

#[inline(always)]
fn sparse_affine_portable(t: &[f64], bias: &[f64], x: &[f64], out: &mut [f64], relu: bool) {
    let n = bias.len();
    let out = &mut out[..n];
    out.copy_from_slice(bias);
    for (j, &xj) in x.iter().enumerate() {
        if xj != 0.0 {
            axpy(xj, &t[j * n..(j + 1) * n], out);
        }
    }
    if relu {
        out.iter_mut().for_each(|v| *v = v.max(0.0));
    }
}

/// y += a x.
#[inline]
fn axpy(a: f64, x: &[f64], y: &mut [f64]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += a * xi;
    }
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
        Ok(Mlp::with_transposes(layers))
    }

    fn with_transposes(layers: [Layer; 4]) -> Self {
        let transposed = std::array::from_fn(|i| transpose(&layers[i]));
        Mlp { layers, transposed }
    }

    /// He initialization (W ~ N(0, 2 / fan_in), b = 0) from `rng`.
    pub fn he_init<R: Rng>(inputs: usize, widths: [usize; 2], outputs: usize, rng: &mut R) -> Self {
        let sizes = [inputs, widths[0], widths[1], LAST_HIDDEN, outputs];
        let layers: [Layer; 4] = std::array::from_fn(|i| {
            let mut l = Layer::zeros(sizes[i], sizes[i + 1]);
            let std = (2.0 / sizes[i] as f64).sqrt();
            for w in l.weight.iter_mut() {
                *w = std * crate::gaussian::standard_normal(rng);
            }
            l
        });
        Mlp::with_transposes(layers)
    }

    /// The four layers.
    pub fn layers(&self) -> &[Layer; 4] {
        &self.layers
    }

    #[cfg(feature = "lab")] // used by lab::train only
    /// Changes the layers in place (shapes must stay) and rebuilds the transposed copies.
    pub(crate) fn update(&mut self, f: impl FnOnce(&mut [Layer; 4])) {
        f(&mut self.layers);
        for (t, l) in self.transposed.iter_mut().zip(&self.layers) {
            debug_assert_eq!(t.len(), l.weight.len());
            for i in 0..l.outputs {
                for j in 0..l.inputs {
                    t[j * l.outputs + i] = l.weight[i * l.inputs + j];
                }
            }
        }
    }

    fn dense(&self, i: usize, x: &[f64], out: &mut [f64], relu: bool) {
        sparse_affine(&self.transposed[i], &self.layers[i].bias, x, out, relu);
    }

    /// W_i^T of layer `i`, `inputs` x `outputs` row-major.
    pub(crate) fn transposed(&self, i: usize) -> &[f64] {
        &self.transposed[i]
    }

    /// out = W_i x + b_i, layer `i`'s pre-activation (as `last_hidden` computes it).
    pub(crate) fn affine(&self, i: usize, x: &[f64], out: &mut [f64]) {
        self.dense(i, x, out, false);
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
        self.dense(0, input, &mut scratch.h1, true);
        self.dense(1, &scratch.h1, &mut scratch.h2, true);
        self.dense(2, &scratch.h2, &mut scratch.h3, true);
        self.dense(3, &scratch.h3, out, false);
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
        self.dense(0, input, &mut scratch.h1, true);
        self.dense(1, &scratch.h1, &mut scratch.h2, true);
        self.dense(2, &scratch.h2, out, true);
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
        self.dense(3, h, out, false);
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
        let n = self.layers[0].outputs;
        let t = &self.transposed[0];
        let p = &mut scratch.partial;
        p.copy_from_slice(&self.layers[0].bias);
        for (j, &xj) in input.iter().enumerate() {
            if xj != 0.0 && !cols.contains(&j) {
                axpy(xj, &t[j * n..(j + 1) * n], p);
            }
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
        let n = self.layers[0].outputs;
        let t = &self.transposed[0];
        let h1 = &mut scratch.h1;
        h1.copy_from_slice(&scratch.partial);
        for (j, &v) in cols.zip(values) {
            axpy(v, &t[j * n..(j + 1) * n], h1);
        }
        h1.iter_mut().for_each(|v| *v = v.max(0.0));
        self.dense(1, &scratch.h1, &mut scratch.h2, true);
        self.dense(2, &scratch.h2, out, true);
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
    fn serde_round_trip_and_validation() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let mlp = Mlp::he_init(6, [5, 4], 3, &mut rng);
        let text = serde_json::to_string(&mlp).unwrap();
        let back: Mlp = serde_json::from_str(&text).unwrap();
        assert_eq!(back, mlp);
        let mut bad = mlp.layers().clone();
        bad[0].weight.pop();
        let text = serde_json::to_string(&MlpLayers { layers: bad }).unwrap();
        let e = serde_json::from_str::<Mlp>(&text).unwrap_err().to_string();
        assert!(
            e.contains("layer 1 weight has 29 values, expected 30"),
            "{e}"
        );
    }

    #[test]
    fn update_refreshes_the_inference_copies() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut mlp = Mlp::he_init(6, [5, 4], 3, &mut rng);
        mlp.update(|l| l[3].weight.iter_mut().for_each(|w| *w *= 2.0));
        let mut row = [0.0; 3];
        let mut fast = [0.0; 3];
        let x = [0.3, -1.0, 2.0, 0.5, 0.0, 1.5];
        let mut s = MlpScratch::new(&mlp);
        mlp.forward(&x, &mut s, &mut fast);
        // Row-major reference forward.
        let l = mlp.layers();
        let (mut a, mut b, mut c) = (vec![0.0; 5], vec![0.0; 4], vec![0.0; 32]);
        l[0].affine_relu(&x, &mut a);
        l[1].affine_relu(&a, &mut b);
        l[2].affine_relu(&b, &mut c);
        l[3].affine(&c, &mut row);
        for (p, q) in row.iter().zip(&fast) {
            assert!((p - q).abs() < 1e-12, "{p} vs {q}");
        }
        assert!(row.iter().any(|v| v.abs() > 1e-3));
    }

    #[test]
    fn dot_matches_naive_sum() {
        let a: Vec<f64> = (0..13).map(|i| i as f64 * 0.5 - 2.0).collect();
        let b: Vec<f64> = (0..13).map(|i| (i * i) as f64 * 0.1).collect();
        let naive: f64 = a.iter().zip(&b).map(|(x, y)| x * y).sum();
        assert!((dot(&a, &b) - naive).abs() < 1e-12);
    }
}
