//! The weights file: JSON with a format tag and version, the architecture, the normalization
//! and the four layers *in normalized space* (as trained), plus how they were trained.
//!
//! ```json
//! { "format": "safehri-mlp", "version": 1, "dim": 2, "history": 3, "widths": [64, 64, 32],
//!   "normalization": { "input_mean": [..], "input_std": [..], "output_mean": [..],
//!                      "output_scale": 0.1 },
//!   "layers": [ { "inputs": 40, "outputs": 64, "weight": [..], "bias": [..] }, .. ],
//!   "training": { "seed": 0, "epochs": 40, "gamma": 50.0, "train_loss": .., "heldout_loss": .. } }
//! ```
//!
//! [`MlpWeights::from_json`] checks, in this order, that the text is JSON, the format tag,
//! the version, the fields, dim == 2, `widths[2] == 32`, each layer's shape against the
//! architecture, then that every value is finite; every failure is an [`Error::Weights`]
//! naming what is wrong. Floats round-trip exactly (serde_json `float_roundtrip`).

use crate::error::{Error, Result};
use crate::nn::input::input_len;
use crate::nn::mlp::{Layer, Mlp, LAST_HIDDEN};
use crate::nn::normalize::Normalization;
use serde::{Deserialize, Serialize};

/// The `format` tag of a weights file.
pub const FORMAT: &str = "safehri-mlp";
/// The version this build writes and reads.
pub const VERSION: u32 = 1;

/// How a network was trained (informational; not used for prediction).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainingInfo {
    /// Training seed (split, initialization, shuffling).
    pub seed: u64,
    /// Epochs run.
    pub epochs: usize,
    /// gamma of the simulated person that produced the data.
    pub gamma: f64,
    /// Final MSE on the training samples, normalized space.
    pub train_loss: f64,
    /// Final MSE on the held-out trajectories, normalized space.
    pub heldout_loss: f64,
}

/// A trained network with everything needed to use it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MlpWeights {
    /// Always [`FORMAT`].
    pub format: String,
    /// Always [`VERSION`].
    pub version: u32,
    /// Position dimension D (2).
    pub dim: usize,
    /// Past steps H in the input window.
    pub history: usize,
    /// Hidden widths [w1, w2, 32].
    pub widths: [usize; 3],
    /// Input and output normalization.
    pub normalization: Normalization,
    /// The four layers, mapping normalized inputs to normalized targets.
    pub layers: Vec<Layer>,
    /// Provenance.
    pub training: TrainingInfo,
}

fn bad(m: impl Into<String>) -> Error {
    Error::Weights(m.into())
}

fn first_non_finite(vals: &[f64]) -> Option<(usize, &'static str)> {
    vals.iter()
        .enumerate()
        .find(|(_, v)| !v.is_finite())
        .map(|(i, v)| {
            (
                i,
                if v.is_nan() {
                    "NaN (or null)"
                } else {
                    "infinite"
                },
            )
        })
}

impl MlpWeights {
    /// Parses and validates a weights file.
    pub fn from_json(text: &str) -> Result<Self> {
        let value: serde_json::Value = serde_json::from_str(text).map_err(|e| {
            if e.is_eof() {
                bad(format!("truncated JSON ({e})"))
            } else {
                bad(format!("not valid JSON ({e})"))
            }
        })?;
        let obj = value
            .as_object()
            .ok_or_else(|| bad("expected a JSON object at the top level"))?;
        match obj.get("format").and_then(|f| f.as_str()) {
            Some(FORMAT) => {}
            Some(other) => return Err(bad(format!("format \"{other}\", expected \"{FORMAT}\""))),
            None => return Err(bad(format!("no \"format\" field (expected \"{FORMAT}\")"))),
        }
        match obj.get("version").and_then(|v| v.as_u64()) {
            Some(v) if v == VERSION as u64 => {}
            Some(v) => return Err(bad(format!("version {v}, this build reads {VERSION}"))),
            None => return Err(bad("no integer \"version\" field")),
        }
        let w: MlpWeights =
            serde_json::from_value(value).map_err(|e| bad(format!("bad field: {e}")))?;
        w.validate()?;
        Ok(w)
    }

    /// Checks architecture, shapes and values (everything `from_json` checks after parsing).
    pub fn validate(&self) -> Result<()> {
        if self.format != FORMAT {
            return Err(bad(format!(
                "format \"{}\", expected \"{FORMAT}\"",
                self.format
            )));
        }
        if self.version != VERSION {
            return Err(bad(format!(
                "version {}, this build reads {VERSION}",
                self.version
            )));
        }
        if self.dim != 2 {
            return Err(bad(format!(
                "dim {} is not supported, this build reads dim 2",
                self.dim
            )));
        }
        if self.widths[2] != LAST_HIDDEN {
            return Err(bad(format!(
                "widths[2] is {}, expected {LAST_HIDDEN}",
                self.widths[2]
            )));
        }
        if self.widths[0] == 0 || self.widths[1] == 0 {
            return Err(bad(format!("widths {:?} must be positive", self.widths)));
        }
        if self.layers.len() != 4 {
            return Err(bad(format!("{} layers, expected 4", self.layers.len())));
        }
        let n_in = input_len(self.dim, self.history);
        let n_out = 2 * self.dim;
        let sizes = [n_in, self.widths[0], self.widths[1], self.widths[2], n_out];
        for (i, l) in self.layers.iter().enumerate() {
            let n = i + 1;
            let (rows, cols) = (sizes[i + 1], sizes[i]);
            if l.inputs != cols || l.outputs != rows {
                return Err(bad(format!(
                    "layer {n} has shape {} x {}, expected {rows} x {cols} (outputs x inputs)",
                    l.outputs, l.inputs
                )));
            }
            if l.weight.len() != rows * cols {
                return Err(bad(format!(
                    "layer {n} weight has {} values, expected {}",
                    l.weight.len(),
                    rows * cols
                )));
            }
            if l.bias.len() != rows {
                return Err(bad(format!(
                    "layer {n} bias has {} values, expected {rows}",
                    l.bias.len()
                )));
            }
            for (name, vals) in [("weight", &l.weight), ("bias", &l.bias)] {
                if let Some((j, what)) = first_non_finite(vals) {
                    return Err(bad(format!("layer {n} {name}[{j}] is {what}")));
                }
            }
        }
        let nm = &self.normalization;
        for (name, vals, len) in [
            ("input_mean", &nm.input_mean, n_in),
            ("input_std", &nm.input_std, n_in),
            ("output_mean", &nm.output_mean, n_out),
        ] {
            if vals.len() != len {
                return Err(bad(format!(
                    "normalization.{name} has {} values, expected {len}",
                    vals.len()
                )));
            }
            if let Some((j, what)) = first_non_finite(vals) {
                return Err(bad(format!("normalization.{name}[{j}] is {what}")));
            }
        }
        if let Some((j, s)) = nm.input_std.iter().enumerate().find(|(_, s)| **s <= 0.0) {
            return Err(bad(format!(
                "normalization.input_std[{j}] is {s}, expected > 0"
            )));
        }
        if !(nm.output_scale.is_finite() && nm.output_scale > 0.0) {
            return Err(bad(format!(
                "normalization.output_scale is {}, expected a finite value > 0",
                nm.output_scale
            )));
        }
        Ok(())
    }

    /// Pretty-printed JSON (deterministic: same weights, same bytes).
    pub fn to_json_pretty(&self) -> String {
        serde_json::to_string_pretty(self).expect("MlpWeights always serializes")
    }

    /// The network as stored: normalized inputs to normalized targets.
    pub fn network_normalized(&self) -> Mlp {
        let layers: [Layer; 4] = std::array::from_fn(|i| self.layers[i].clone());
        Mlp::from_layers(layers).expect("MlpWeights::network_normalized on unvalidated weights")
    }

    /// The network with the normalization folded in: it takes the raw input of
    /// `nn::input` and predicts the raw displacement x_H(k+1) - x_H(k). Only the first
    /// layer (W1 / std per column, b1 - W1 (mean / std)) and the last layer (scale W4,
    /// scale b4 + mean) differ from the stored ones; varphi (the third hidden layer) is the
    /// same as the normalized network's. Panics if the weights do not validate (`from_json`
    /// always validates).
    pub fn network(&self) -> Mlp {
        let nm = &self.normalization;
        let mut layers: [Layer; 4] = std::array::from_fn(|i| self.layers[i].clone());
        let l1 = &mut layers[0];
        for i in 0..l1.outputs {
            let row = &mut l1.weight[i * l1.inputs..(i + 1) * l1.inputs];
            let mut shift = 0.0;
            for (c, w) in row.iter_mut().enumerate() {
                *w /= nm.input_std[c];
                shift += *w * nm.input_mean[c];
            }
            l1.bias[i] -= shift;
        }
        let l4 = &mut layers[3];
        let s = nm.output_scale;
        for i in 0..l4.outputs {
            for w in &mut l4.weight[i * l4.inputs..(i + 1) * l4.inputs] {
                *w *= s;
            }
            l4.bias[i] = s * l4.bias[i] + nm.output_mean[i];
        }
        Mlp::from_layers(layers).expect("MlpWeights::network on unvalidated weights")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::mlp::MlpScratch;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn sample_weights() -> MlpWeights {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let n_in = input_len(2, 3);
        let mlp = Mlp::he_init(n_in, [8, 6], 4, &mut rng);
        let mut nm = Normalization::identity(n_in, 4);
        for c in 0..n_in {
            nm.input_mean[c] = rng.random_range(-2.0..2.0);
            nm.input_std[c] = rng.random_range(0.5..3.0);
        }
        nm.output_mean = vec![0.01, -0.02, 0.3, 0.0];
        nm.output_scale = 0.07;
        MlpWeights {
            format: FORMAT.into(),
            version: VERSION,
            dim: 2,
            history: 3,
            widths: [8, 6, 32],
            normalization: nm,
            layers: mlp.layers().to_vec(),
            training: TrainingInfo {
                seed: 1,
                epochs: 2,
                gamma: 50.0,
                train_loss: 0.5,
                heldout_loss: 0.6,
            },
        }
    }

    fn err(text: &str) -> String {
        match MlpWeights::from_json(text) {
            Err(Error::Weights(m)) => m,
            other => panic!("expected Error::Weights, got {other:?}"),
        }
    }

    #[test]
    fn round_trip_is_exact() {
        let w = sample_weights();
        let text = w.to_json_pretty();
        let back = MlpWeights::from_json(&text).unwrap();
        assert_eq!(back, w);
        assert_eq!(back.to_json_pretty(), text);
    }

    #[test]
    fn folded_network_equals_normalize_then_network_then_denormalize() {
        let w = sample_weights();
        let raw = w.network();
        let norm = w.network_normalized();
        let nm = &w.normalization;
        let mut rng = ChaCha8Rng::seed_from_u64(8);
        let mut s1 = MlpScratch::new(&raw);
        let mut s2 = MlpScratch::new(&norm);
        for _ in 0..20 {
            let x: Vec<f64> = (0..40).map(|_| rng.random_range(-4.0..4.0)).collect();
            let mut xn = vec![0.0; 40];
            nm.normalize_input(&x, &mut xn);
            let (mut y_raw, mut t, mut y) = ([0.0; 4], [0.0; 4], [0.0; 4]);
            raw.forward(&x, &mut s1, &mut y_raw);
            norm.forward(&xn, &mut s2, &mut t);
            nm.denormalize_output(&t, &mut y);
            for (a, b) in y_raw.iter().zip(&y) {
                assert!((a - b).abs() < 1e-12, "{a} vs {b}");
            }
            let (mut h1, mut h2) = ([0.0; 32], [0.0; 32]);
            raw.last_hidden(&x, &mut s1, &mut h1);
            norm.last_hidden(&xn, &mut s2, &mut h2);
            for (a, b) in h1.iter().zip(&h2) {
                assert!((a - b).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn bad_files_are_clear_errors() {
        let w = sample_weights();
        let text = w.to_json_pretty();

        let m = err(&text.replace("\"safehri-mlp\"", "\"other-mlp\""));
        assert_eq!(m, "format \"other-mlp\", expected \"safehri-mlp\"");

        let m = err(&text.replace("\"version\": 1", "\"version\": 7"));
        assert_eq!(m, "version 7, this build reads 1");

        let m = err(&text[..text.len() / 2]);
        assert!(m.starts_with("truncated JSON"), "{m}");

        let m = err("{\"format\": \"safehri-mlp\", \"version\": 1, \"dim\": 2}");
        assert!(m.contains("missing field"), "{m}");

        let mut v = w.clone();
        v.dim = 3;
        assert_eq!(
            err(&v.to_json_pretty()),
            "dim 3 is not supported, this build reads dim 2"
        );

        let mut v = w.clone();
        v.widths[2] = 16;
        assert_eq!(err(&v.to_json_pretty()), "widths[2] is 16, expected 32");

        let mut v = w.clone();
        v.layers[1].weight.truncate(10);
        assert_eq!(
            err(&v.to_json_pretty()),
            "layer 2 weight has 10 values, expected 48"
        );

        let mut v = w.clone();
        v.history = 2;
        assert_eq!(
            err(&v.to_json_pretty()),
            "layer 1 has shape 8 x 40, expected 8 x 30 (outputs x inputs)"
        );

        let mut v = w.clone();
        v.layers.pop();
        assert_eq!(err(&v.to_json_pretty()), "3 layers, expected 4");

        // NaN serializes as null, which reads back as NaN and is named.
        let mut v = w.clone();
        v.layers[0].bias[3] = f64::NAN;
        assert_eq!(err(&v.to_json_pretty()), "layer 1 bias[3] is NaN (or null)");

        let mut v = w.clone();
        v.normalization.input_std[5] = 0.0;
        assert_eq!(
            err(&v.to_json_pretty()),
            "normalization.input_std[5] is 0, expected > 0"
        );

        // A huge exponent overflows: rejected either by the parser or as infinite.
        let bias0 = format!("{}", w.layers[3].bias[0]);
        assert!(text.contains(&bias0));
        let huge = text.replacen(
            &format!("\"bias\": [\n        {bias0}"),
            "\"bias\": [\n        1e999",
            1,
        );
        assert_ne!(huge, text, "the substitution must hit");
        let m = err(&huge);
        assert!(m.contains("out of range") || m.contains("infinite"), "{m}");

        assert!(err("[1, 2]").contains("JSON object"));
        assert!(err("{]").starts_with("not valid JSON"));
    }

    #[test]
    fn weights_error_code_and_display() {
        let e = Error::Weights("x".into());
        assert_eq!(e.code(), 7);
        assert_eq!(e.to_string(), "invalid MLP weights: x");
    }
}
