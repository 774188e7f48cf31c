//! Training: MSE in normalized space, a hand-written backward pass, Adam, single-threaded and
//! deterministic for a seed.
//!
//! One `ChaCha8Rng::seed_from_u64(seed)` draws, in order, the held-out split (whole
//! trajectories), the He initialization and each epoch's shuffle; the data come from
//! `dataset.seed`. Every sum runs in a fixed order, so the same configuration gives the same
//! bytes of `to_json_pretty()` (on one machine and build; across CPUs and compilers `f64`
//! arithmetic without FMA contraction is IEEE-exact too, but `ln`/`cos` in the normal draws
//! come from the platform's libm, so bit-exactness across platforms is not promised).
//!
//! The learning rate follows a cosine from `learning_rate` down to 5 % of it over the epochs.

use crate::error::{Error, Result};
use crate::lab::dataset::{generate, Dataset, DatasetConfig};
use crate::nn::mlp::{Layer, Mlp, MlpScratch, DEFAULT_WIDTHS};
use crate::nn::normalize::Normalization;
use crate::nn::weights::{MlpWeights, TrainingInfo, FORMAT, VERSION};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// Adam's first-moment decay.
pub const ADAM_BETA1: f64 = 0.9;
/// Adam's second-moment decay.
pub const ADAM_BETA2: f64 = 0.999;
/// Adam's epsilon.
pub const ADAM_EPS: f64 = 1e-8;
/// Final learning rate as a fraction of the initial one (cosine schedule).
pub const LR_FINAL_FRACTION: f64 = 0.05;

/// What and how to train.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrainConfig {
    /// The training data.
    pub dataset: DatasetConfig,
    /// Widths of the first two hidden layers (the third is `LAST_HIDDEN` = 32).
    pub widths: [usize; 2],
    /// Passes over the training samples.
    pub epochs: usize,
    /// Samples per Adam step.
    pub batch: usize,
    /// Initial Adam step size.
    pub learning_rate: f64,
    /// Seed of the split, the initialization and the shuffling.
    pub seed: u64,
    /// Fraction of the trajectories held out (whole trajectories), in (0, 1).
    pub heldout_fraction: f64,
}

impl Default for TrainConfig {
    fn default() -> Self {
        TrainConfig {
            dataset: DatasetConfig::default(),
            widths: DEFAULT_WIDTHS,
            epochs: 50,
            batch: 32,
            learning_rate: 3e-3,
            seed: 0,
            heldout_fraction: 0.1,
        }
    }
}

impl TrainConfig {
    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<()> {
        let d = &self.dataset;
        if d.trajectories < 2 {
            return Err(Error::config(
                "train.dataset.trajectories",
                format!("must be >= 2 (one is held out), got {}", d.trajectories),
            ));
        }
        if d.steps == 0 {
            return Err(Error::config("train.dataset.steps", "must be >= 1"));
        }
        if !(d.dt.is_finite() && d.dt > 0.0) {
            return Err(Error::config(
                "train.dataset.dt",
                format!("must be > 0, got {}", d.dt),
            ));
        }
        if !(d.gamma.is_finite() && d.gamma >= 0.0) {
            return Err(Error::config(
                "train.dataset.gamma",
                format!("must be >= 0, got {}", d.gamma),
            ));
        }
        if !(d.human_noise_var.is_finite() && d.human_noise_var >= 0.0) {
            return Err(Error::config(
                "train.dataset.human_noise_var",
                format!("must be >= 0, got {}", d.human_noise_var),
            ));
        }
        if d.history > 64 {
            return Err(Error::config(
                "train.dataset.history",
                format!("must be <= 64, got {}", d.history),
            ));
        }
        if self.widths.iter().any(|&w| w == 0 || w > 4096) {
            return Err(Error::config(
                "train.widths",
                format!("must be in 1..=4096, got {:?}", self.widths),
            ));
        }
        if self.epochs == 0 {
            return Err(Error::config("train.epochs", "must be >= 1"));
        }
        if self.batch == 0 {
            return Err(Error::config("train.batch", "must be >= 1"));
        }
        if !(self.learning_rate.is_finite() && self.learning_rate > 0.0) {
            return Err(Error::config(
                "train.learning_rate",
                format!("must be > 0, got {}", self.learning_rate),
            ));
        }
        if !(self.heldout_fraction > 0.0 && self.heldout_fraction < 1.0) {
            return Err(Error::config(
                "train.heldout_fraction",
                format!("must be in (0, 1), got {}", self.heldout_fraction),
            ));
        }
        Ok(())
    }
}

/// Activations and deltas of one sample.
pub(crate) struct Workspace {
    a: [Vec<f64>; 4],
    delta: [Vec<f64>; 4],
}

impl Workspace {
    pub(crate) fn new(mlp: &Mlp) -> Self {
        let l = mlp.layers();
        Workspace {
            a: std::array::from_fn(|i| vec![0.0; l[i].outputs]),
            delta: std::array::from_fn(|i| vec![0.0; l[i].outputs]),
        }
    }
}

/// A zero gradient shaped like `mlp`.
pub(crate) fn zero_grad(mlp: &Mlp) -> [Layer; 4] {
    std::array::from_fn(|i| {
        let l = &mlp.layers()[i];
        Layer::zeros(l.inputs, l.outputs)
    })
}

/// Adds to `grad` the gradient of `weight * sum_c (y_c - t_c)^2` for one sample and returns
/// the sample's squared error sum.
pub(crate) fn accumulate(
    mlp: &Mlp,
    x: &[f64],
    t: &[f64],
    weight: f64,
    ws: &mut Workspace,
    grad: &mut [Layer; 4],
) -> f64 {
    let layers = mlp.layers();
    // Forward.
    {
        let [a1, a2, a3, y] = &mut ws.a;
        layers[0].affine_relu(x, a1);
        layers[1].affine_relu(a1, a2);
        layers[2].affine_relu(a2, a3);
        layers[3].affine(a3, y);
    }
    let mut sq = 0.0;
    for ((d, y), t) in ws.delta[3].iter_mut().zip(&ws.a[3]).zip(t) {
        let e = y - t;
        sq += e * e;
        *d = 2.0 * weight * e;
    }
    // Backward, layer 4 down to 1.
    for li in (0..4).rev() {
        let input: &[f64] = if li == 0 { x } else { &ws.a[li - 1] };
        let (lower, upper) = ws.delta.split_at_mut(li);
        let d = &upper[0];
        let g = &mut grad[li];
        let n_in = g.inputs;
        for (i, &di) in d.iter().enumerate() {
            if di == 0.0 {
                continue;
            }
            g.bias[i] += di;
            for (gw, a) in g.weight[i * n_in..(i + 1) * n_in].iter_mut().zip(input) {
                *gw += di * a;
            }
        }
        if li > 0 {
            // delta_{li-1} = W^T d, masked by the ReLU of layer li-1.
            let prev = &mut lower[li - 1];
            prev.iter_mut().for_each(|v| *v = 0.0);
            let w = &layers[li];
            for (i, &di) in d.iter().enumerate() {
                if di == 0.0 {
                    continue;
                }
                for (p, wv) in prev.iter_mut().zip(w.row(i)) {
                    *p += di * wv;
                }
            }
            for (p, a) in prev.iter_mut().zip(&ws.a[li - 1]) {
                if *a <= 0.0 {
                    *p = 0.0;
                }
            }
        }
    }
    sq
}

/// Mean squared error per component of `mlp` on rows `rows` of (`xs`, `ts`).
pub(crate) fn mse(mlp: &Mlp, xs: &[f64], ts: &[f64], rows: &[usize]) -> f64 {
    let (n_in, n_out) = (mlp.input_len(), mlp.output_len());
    let mut s = MlpScratch::new(mlp);
    let mut y = vec![0.0; n_out];
    let mut total = 0.0;
    for &r in rows {
        mlp.forward(&xs[r * n_in..(r + 1) * n_in], &mut s, &mut y);
        for (a, b) in y.iter().zip(&ts[r * n_out..(r + 1) * n_out]) {
            total += (a - b) * (a - b);
        }
    }
    total / (rows.len().max(1) * n_out) as f64
}

/// Mean squared error per component, in raw units (m, m/s), of the displacement predicted by
/// `net` (a raw-space network, `MlpWeights::network`) on every sample of `data`; against the
/// noise-free labels if `clean`.
pub fn displacement_mse(net: &Mlp, data: &Dataset, clean: bool) -> f64 {
    let rows: Vec<usize> = (0..data.len()).collect();
    let labels = if clean {
        &data.clean_labels
    } else {
        &data.labels
    };
    mse(net, &data.inputs, labels, &rows)
}

/// The same error for the "hold" model (zero displacement: the person keeps their state).
pub fn hold_mse(data: &Dataset, clean: bool) -> f64 {
    let labels = if clean {
        &data.clean_labels
    } else {
        &data.labels
    };
    labels.iter().map(|v| v * v).sum::<f64>() / labels.len().max(1) as f64
}

fn shuffle<R: Rng>(v: &mut [usize], rng: &mut R) {
    for i in (1..v.len()).rev() {
        let j = rng.random_range(0..=i);
        v.swap(i, j);
    }
}

/// Generates `cfg.dataset` and trains on it; `progress(epoch, train, heldout)` is called after
/// every epoch (1-based) with the epoch's mean mini-batch loss and the held-out loss, both
/// normalized-space MSE.
pub fn train(cfg: &TrainConfig, progress: &mut dyn FnMut(usize, f64, f64)) -> Result<MlpWeights> {
    cfg.validate()?;
    let data = generate(&cfg.dataset);
    train_on(&data, cfg, progress)
}

/// Trains on an already generated `data` (which must come from `cfg.dataset`'s shape:
/// dim 2, `cfg.dataset.history`).
pub fn train_on(
    data: &Dataset,
    cfg: &TrainConfig,
    progress: &mut dyn FnMut(usize, f64, f64),
) -> Result<MlpWeights> {
    cfg.validate()?;
    if data.history != cfg.dataset.history || data.dim != 2 || data.trajectories.len() < 2 {
        return Err(Error::config(
            "train.dataset",
            "the dataset does not match the configuration",
        ));
    }
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    // Held-out split by trajectory.
    let n_traj = data.trajectories.len();
    let mut order: Vec<usize> = (0..n_traj).collect();
    shuffle(&mut order, &mut rng);
    let n_held = ((cfg.heldout_fraction * n_traj as f64).round() as usize).clamp(1, n_traj - 1);
    let mut held_traj = order[..n_held].to_vec();
    held_traj.sort_unstable();
    let mut is_held = vec![false; n_traj];
    held_traj.iter().for_each(|&t| is_held[t] = true);
    let mut train_rows = Vec::new();
    let mut held_rows = Vec::new();
    for (t, r) in data.trajectories.iter().enumerate() {
        if is_held[t] {
            held_rows.extend(r.clone());
        } else {
            train_rows.extend(r.clone());
        }
    }
    // Normalization from the training rows; normalized copies of every sample.
    let (n_in, n_out) = (data.input_len, data.output_len);
    let norm = Normalization::fit(&data.inputs, n_in, &data.labels, n_out, &train_rows);
    let mut xs = vec![0.0; data.inputs.len()];
    let mut ts = vec![0.0; data.labels.len()];
    for i in 0..data.len() {
        norm.normalize_input(data.input(i), &mut xs[i * n_in..(i + 1) * n_in]);
        norm.normalize_output(data.label(i), &mut ts[i * n_out..(i + 1) * n_out]);
    }
    let mut mlp = Mlp::he_init(n_in, cfg.widths, n_out, &mut rng);
    let mut ws = Workspace::new(&mlp);
    let mut grad = zero_grad(&mlp);
    let mut m1 = zero_grad(&mlp);
    let mut m2 = zero_grad(&mlp);
    let mut step: i32 = 0;
    let mut rows = train_rows.clone();
    let steps_per_epoch = rows.len().div_ceil(cfg.batch);
    let total_steps = (steps_per_epoch * cfg.epochs) as f64;
    let mut heldout = f64::NAN;
    for epoch in 0..cfg.epochs {
        shuffle(&mut rows, &mut rng);
        let mut epoch_sq = 0.0;
        for batch in rows.chunks(cfg.batch) {
            grad.iter_mut().for_each(|l| {
                l.weight.iter_mut().for_each(|v| *v = 0.0);
                l.bias.iter_mut().for_each(|v| *v = 0.0);
            });
            let w = 1.0 / (batch.len() * n_out) as f64;
            for &r in batch {
                epoch_sq += accumulate(
                    &mlp,
                    &xs[r * n_in..(r + 1) * n_in],
                    &ts[r * n_out..(r + 1) * n_out],
                    w,
                    &mut ws,
                    &mut grad,
                );
            }
            // Adam with a cosine learning-rate schedule.
            let progress_frac = step as f64 / total_steps;
            let lr = cfg.learning_rate
                * (LR_FINAL_FRACTION
                    + (1.0 - LR_FINAL_FRACTION)
                        * 0.5
                        * (1.0 + (std::f64::consts::PI * progress_frac).cos()));
            step += 1;
            let c1 = 1.0 - ADAM_BETA1.powi(step);
            let c2 = 1.0 - ADAM_BETA2.powi(step);
            mlp.update(|layers| {
                for (((p, g), m), v) in layers
                    .iter_mut()
                    .zip(&grad)
                    .zip(m1.iter_mut())
                    .zip(m2.iter_mut())
                {
                    adam(
                        &mut p.weight,
                        &g.weight,
                        &mut m.weight,
                        &mut v.weight,
                        lr,
                        c1,
                        c2,
                    );
                    adam(&mut p.bias, &g.bias, &mut m.bias, &mut v.bias, lr, c1, c2);
                }
            });
        }
        let train_loss = epoch_sq / (rows.len() * n_out) as f64;
        heldout = mse(&mlp, &xs, &ts, &held_rows);
        progress(epoch + 1, train_loss, heldout);
    }
    let train_loss = mse(&mlp, &xs, &ts, &train_rows);
    let weights = MlpWeights {
        format: FORMAT.to_string(),
        version: VERSION,
        dim: data.dim,
        history: data.history,
        widths: mlp.widths(),
        normalization: norm,
        layers: mlp.layers().to_vec(),
        training: TrainingInfo {
            seed: cfg.seed,
            epochs: cfg.epochs,
            gamma: cfg.dataset.gamma,
            train_loss,
            heldout_loss: heldout,
        },
    };
    weights.validate()?;
    Ok(weights)
}

fn adam(p: &mut [f64], g: &[f64], m: &mut [f64], v: &mut [f64], lr: f64, c1: f64, c2: f64) {
    for (((p, g), m), v) in p.iter_mut().zip(g).zip(m.iter_mut()).zip(v.iter_mut()) {
        *m = ADAM_BETA1 * *m + (1.0 - ADAM_BETA1) * g;
        *v = ADAM_BETA2 * *v + (1.0 - ADAM_BETA2) * g * g;
        *p -= lr * (*m / c1) / ((*v / c2).sqrt() + ADAM_EPS);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Loss of `mlp` on the samples, (1 / (n out)) sum (y - t)^2.
    fn loss(mlp: &Mlp, xs: &[f64], ts: &[f64], n: usize) -> f64 {
        let rows: Vec<usize> = (0..n).collect();
        mse(mlp, xs, ts, &rows)
    }

    fn nudge(m: &mut Mlp, li: usize, which: usize, j: usize, h: f64) {
        m.update(|layers| {
            let l = &mut layers[li];
            if which == 0 {
                l.weight[j] += h;
            } else {
                l.bias[j] += h;
            }
        });
    }

    #[test]
    fn gradient_matches_central_differences() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let (n_in, n_out, n) = (5, 3, 7);
        let mut mlp = Mlp::he_init(n_in, [6, 7], n_out, &mut rng);
        // Non-zero biases so that the bias gradients are exercised with a generic pattern.
        mlp.update(|layers| {
            for l in layers.iter_mut() {
                for b in l.bias.iter_mut() {
                    *b = rng.random_range(-0.3..0.3);
                }
            }
        });
        let xs: Vec<f64> = (0..n * n_in).map(|_| rng.random_range(-2.0..2.0)).collect();
        let ts: Vec<f64> = (0..n * n_out)
            .map(|_| rng.random_range(-1.0..1.0))
            .collect();
        let mut grad = zero_grad(&mlp);
        let mut ws = Workspace::new(&mlp);
        let w = 1.0 / (n * n_out) as f64;
        for r in 0..n {
            accumulate(
                &mlp,
                &xs[r * n_in..(r + 1) * n_in],
                &ts[r * n_out..(r + 1) * n_out],
                w,
                &mut ws,
                &mut grad,
            );
        }
        let h = 1e-6;
        let (mut num, mut den, mut worst, mut checked) = (0.0f64, 0.0f64, 0.0f64, 0);
        for (li, g) in grad.iter().enumerate() {
            for which in 0..2 {
                let len = if which == 0 {
                    g.weight.len()
                } else {
                    g.bias.len()
                };
                for j in 0..len {
                    let analytic = if which == 0 { g.weight[j] } else { g.bias[j] };
                    let mut plus = mlp.clone();
                    let mut minus = mlp.clone();
                    nudge(&mut plus, li, which, j, h);
                    nudge(&mut minus, li, which, j, -h);
                    let fd = (loss(&plus, &xs, &ts, n) - loss(&minus, &xs, &ts, n)) / (2.0 * h);
                    num += (analytic - fd).powi(2);
                    den += analytic.powi(2).max(fd.powi(2));
                    let rel = (analytic - fd).abs() / (analytic.abs() + fd.abs()).max(1e-6);
                    worst = worst.max(rel);
                    checked += 1;
                }
            }
        }
        let rel = (num / den).sqrt();
        assert_eq!(checked, mlp.parameter_count());
        assert!(den > 1e-6, "gradient is trivially zero");
        assert!(rel < 1e-6, "relative gradient error {rel}");
        assert!(worst < 1e-4, "worst per-parameter relative error {worst}");
    }

    fn quick() -> TrainConfig {
        TrainConfig {
            dataset: DatasetConfig {
                trajectories: 150,
                ..Default::default()
            },
            widths: [32, 32],
            epochs: 25,
            ..Default::default()
        }
    }

    #[test]
    fn training_lowers_heldout_loss_and_beats_hold_model() {
        let cfg = quick();
        let mut curve = Vec::new();
        let t0 = std::time::Instant::now();
        let w = train(&cfg, &mut |e, tr, he| curve.push((e, tr, he))).unwrap();
        eprintln!("quick training: {:?}, curve {curve:?}", t0.elapsed());
        assert_eq!(curve.len(), cfg.epochs);
        let first = curve[0].2;
        let last = curve.last().unwrap().2;
        assert!(last < 0.05, "held-out normalized MSE {last}");
        assert!(last < 0.5 * first, "held-out {first} -> {last}");
        assert_eq!(w.training.heldout_loss, last);
        // Fresh trajectories (another dataset seed): far better than holding still.
        let test = generate(&DatasetConfig {
            trajectories: 20,
            seed: 99,
            ..Default::default()
        });
        let net = w.network();
        let e_net = displacement_mse(&net, &test, true);
        let e_hold = hold_mse(&test, true);
        eprintln!("fresh trajectories: net {e_net:e}, hold {e_hold:e}");
        assert!(e_net < 0.05 * e_hold, "net {e_net} vs hold {e_hold}");
    }

    #[test]
    fn deterministic_for_a_seed() {
        let cfg = TrainConfig {
            dataset: DatasetConfig {
                trajectories: 10,
                steps: 40,
                ..Default::default()
            },
            widths: [16, 16],
            epochs: 2,
            ..Default::default()
        };
        let a = train(&cfg, &mut |_, _, _| {}).unwrap().to_json_pretty();
        let b = train(&cfg, &mut |_, _, _| {}).unwrap().to_json_pretty();
        assert!(a == b, "same seed, different bytes");
        let c = train(
            &TrainConfig {
                seed: 1,
                ..cfg.clone()
            },
            &mut |_, _, _| {},
        )
        .unwrap();
        let wa = MlpWeights::from_json(&a).unwrap();
        assert_ne!(wa.layers, c.layers, "another seed, same weights");
    }

    #[test]
    fn bad_configs_name_their_field() {
        type Case = (fn(&mut TrainConfig), &'static str);
        let cases: [Case; 4] = [
            (|c| c.epochs = 0, "train.epochs"),
            (|c| c.heldout_fraction = 1.0, "train.heldout_fraction"),
            (|c| c.widths = [0, 4], "train.widths"),
            (|c| c.dataset.trajectories = 1, "train.dataset.trajectories"),
        ];
        for (f, field) in cases {
            let mut c = TrainConfig::default();
            f(&mut c);
            match train(&c, &mut |_, _, _| {}) {
                Err(Error::InvalidConfig { field: got, .. }) => assert_eq!(got, field),
                other => panic!("{field}: {other:?}"),
            }
        }
    }
}

#[cfg(test)]
mod timing {
    use super::*;
    use crate::config::HumanParams;
    use crate::lab::potential_field::PotentialFieldHuman;
    use crate::nn::input::robot_columns;
    use crate::nn::mlp::LAST_HIDDEN;
    use nalgebra::{Vector2, Vector4};

    /// Prints the default training's time and losses and the per-candidate network cost:
    /// `cargo test --release --no-default-features --lib nn::train::timing -- --ignored --nocapture`.
    #[test]
    #[ignore]
    fn default_training_time_and_losses() {
        let cfg = TrainConfig::default();
        let t0 = std::time::Instant::now();
        let data = generate(&cfg.dataset);
        let t_gen = t0.elapsed();
        let t1 = std::time::Instant::now();
        let w = train_on(&data, &cfg, &mut |e, tr, he| {
            eprintln!("epoch {e:3}: train {tr:.5}  held-out {he:.5}")
        })
        .unwrap();
        eprintln!("generate {t_gen:?}, train {:?}", t1.elapsed());
        eprintln!(
            "final train {:.5}, held-out {:.5} (normalized MSE); output scale {:.5}",
            w.training.train_loss, w.training.heldout_loss, w.normalization.output_scale
        );
        let test = generate(&DatasetConfig {
            trajectories: 40,
            seed: 99,
            ..Default::default()
        });
        let net = w.network();
        eprintln!(
            "fresh trajectories, raw MSE per component: net {:.3e} (noise-free label), {:.3e} (observed); hold {:.3e}",
            displacement_mse(&net, &test, true),
            displacement_mse(&net, &test, false),
            hold_mse(&test, true)
        );
        let mut s = MlpScratch::new(&net);
        let mut h = [0.0; LAST_HIDDEN];
        let x = test.input(50).to_vec();
        let n = 200_000;
        let t = std::time::Instant::now();
        for i in 0..n {
            let mut xi = x.clone();
            xi[34] += i as f64 * 1e-9;
            net.last_hidden(&xi, &mut s, &mut h);
        }
        let full = t.elapsed().as_nanos() as f64 / n as f64;
        let cols = robot_columns(2, 3);
        net.first_layer_partial(&x, cols.clone(), &mut s);
        let t = std::time::Instant::now();
        for i in 0..n {
            let v = [x[34] + i as f64 * 1e-9, x[35], x[36], x[37]];
            net.last_hidden_from_partial(&v, &mut s, &mut h);
        }
        let fast = t.elapsed().as_nanos() as f64 / n as f64;
        eprintln!(
            "last_hidden {full:.0} ns, last_hidden_from_partial {fast:.0} ns (h[0] {})",
            h[0]
        );
        eprintln!("weights JSON {} bytes", w.to_json_pretty().len());
        let shifted = generate(&DatasetConfig {
            trajectories: 40,
            seed: 99,
            gamma: 30.0,
            ..Default::default()
        });
        eprintln!(
            "online person (gamma 30), raw MSE: net {:.3e} (noise-free), hold {:.3e}",
            displacement_mse(&net, &shifted, true),
            hold_mse(&shifted, true)
        );
        // Within 3 m of the robot, on the states of gamma-50 trajectories: the network's
        // error against the gamma-50 and the gamma-30 person (what adaptation must close).
        let same = generate(&DatasetConfig {
            trajectories: 40,
            seed: 99,
            ..Default::default()
        });
        let mk = |g: f64| {
            let p = HumanParams {
                gamma: g,
                ..Default::default()
            };
            PotentialFieldHuman::<2, 4>::new(p, 0.1, 0.0)
        };
        let (h50, h30) = (mk(50.0), mk(30.0));
        let (mut shift, mut e50, mut e30, mut n) = (0.0, 0.0, 0.0, 0);
        let mut y = [0.0; 4];
        for i in 0..same.len() {
            let x = same.input(i);
            if x[34].hypot(x[35]) < 3.0 {
                let xh = Vector4::new(0.0, 0.0, x[32], x[33]);
                let xr = Vector4::new(x[34], x[35], x[36], x[37]);
                let g = Vector2::new(x[38], x[39]);
                let a = h50.next_mean(&xh, &xr, &g) - xh;
                let b = h30.next_mean(&xh, &xr, &g) - xh;
                net.forward(x, &mut s, &mut y);
                let y = Vector4::from_row_slice(&y);
                shift += (a - b).norm_squared();
                e50 += (y - a).norm_squared();
                e30 += (y - b).norm_squared();
                n += 4;
            }
        }
        let n = n as f64;
        eprintln!(
            "within 3 m: net vs gamma-50 person {:.3e}, vs gamma-30 person {:.3e}; gamma 50 vs 30 {:.3e}",
            e50 / n,
            e30 / n,
            shift / n
        );
        let again = train_on(&data, &cfg, &mut |_, _, _| {}).unwrap();
        assert!(
            again.to_json_pretty() == w.to_json_pretty(),
            "default training is not bit-reproducible"
        );
        eprintln!("retrained: identical bytes");
    }
}
