//! The robot's human model x_H(k+1) = x_H(k) + m + s Phi(k) theta + w_H (eqs. human_dyn, Phi,
//! varphi), adapted online by RLS-PA. It is linear in its parameters whatever the features:
//! the analytic features of `human::features` (m = 0, s = 1), or the last hidden layer of a
//! network whose last layer is theta (paper Section VIII; m, s its output normalization).
//! The blocks of theta the configuration does not estimate are fixed at the nominal model:
//! their features get zero gain, zero covariance and zero drift, so the recursion leaves them
//! exactly unchanged.

// Matrix products take the matrix by reference: by value a fixed-size P x P matrix is copied
// first (26 kB for the network model's P = 33, measured as 45% of an exploring step).
#![allow(clippy::op_ref)]

use super::candidates::CandidateMap;
use crate::config::{
    Config, CovNorm, EstimatorConfig, HumanModelKind, HumanParams, InitialGuess, NetworkConfig,
    Uncertainty,
};
use crate::error::{Error, Result};
use crate::estimate::rls::{update_theta, Covariance, RlsParams};
use crate::human::constant_velocity::{constant_velocity_theta, velocity_features};
use crate::human::features::{feature_vector, FeatureLayout};
use crate::human::nominal::nominal_theta;
use crate::nn::{
    robot_columns, write_robot_part, History, LocalAffine, Mlp, MlpScratch, MlpWeights, LAST_HIDDEN,
};
use nalgebra::{SMatrix, SVector};
use serde::{Deserialize, Serialize};

/// Where the regressor varphi comes from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum FeatureMap {
    /// varphi = [p_H - g, v_H, (x_H - x_R) / d^2] (P = 4D).
    Analytic,
    /// varphi = [last hidden layer of the network; 1] (P = LAST_HIDDEN + 1).
    Network(Box<NetworkFeatures>),
    /// varphi = v_H (P = D): the constant-velocity person.
    ConstantVelocity,
}

/// The frozen part of a network human model: all layers but the last, its input window, and
/// preallocated buffers (not part of the state: after a restore they are allocated once, at
/// the first step).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct NetworkFeatures {
    /// The network in raw units (normalization folded into its first and last layers).
    pub mlp: Mlp,
    /// The last H + 1 samples (x_H, x_R, goal).
    pub history: History,
    #[serde(skip)]
    buffers: Option<Buffers>,
}

/// The buffers of [`NetworkFeatures`].
#[derive(Clone, Debug)]
struct Buffers {
    scratch: MlpScratch,
    input: Vec<f64>,
    /// The candidates' map: affine in the last robot state of the window (cleared whenever
    /// the window changes, so that a step's candidates do not depend on earlier steps).
    candidates: LocalAffine,
    /// (x_H, goal) of the last candidate written in full, whose input outside the robot
    /// columns the map's anchor has (valid while `keyed`, until the window changes): a
    /// candidate with the same ones needs only its robot columns.
    key: Vec<f64>,
    /// The window the key was made with (`history` is public: a window changed from
    /// outside must not reuse the anchor).
    key_window: History,
    keyed: bool,
    /// The robot columns of a candidate.
    moved: Vec<f64>,
}

impl PartialEq for NetworkFeatures {
    fn eq(&self, other: &Self) -> bool {
        self.mlp == other.mlp && self.history == other.history
    }
}

impl NetworkFeatures {
    /// The buffers, allocated the first time (once per model, and once after a restore).
    fn buffers<'a>(
        mlp: &Mlp,
        history: &History,
        buffers: &'a mut Option<Buffers>,
    ) -> &'a mut Buffers {
        buffers.get_or_insert_with(|| Buffers {
            scratch: MlpScratch::new(mlp),
            input: vec![0.0; mlp.input_len()],
            candidates: LocalAffine::new(mlp, robot_columns(history.dim(), history.history())),
            key: vec![0.0; 3 * history.dim()],
            key_window: history.clone(),
            keyed: false,
            moved: vec![0.0; 2 * history.dim()],
        })
    }

    /// Forgets the candidates' map (the window changed).
    fn window_changed(&mut self) {
        if let Some(b) = self.buffers.as_mut() {
            b.candidates.clear();
            b.keyed = false;
        }
    }

    /// varphi of the current window (a forward pass).
    fn observed<const P: usize>(&mut self) -> SVector<f64, P> {
        let b = Self::buffers(&self.mlp, &self.history, &mut self.buffers);
        self.history.write_input(&mut b.input);
        let mut hidden = [0.0; LAST_HIDDEN];
        self.mlp.last_hidden(&b.input, &mut b.scratch, &mut hidden);
        with_bias(&hidden)
    }

    /// varphi of the window with its last sample replaced by (x_h, x_r, goal): through the
    /// candidates' map, which is exact (`nn::local`), so a step's candidates, which differ in
    /// x_r only, mostly cost a fraction of a forward pass.
    fn candidate<const P: usize>(
        &mut self,
        x_h: &[f64],
        x_r: &[f64],
        goal: &[f64],
    ) -> SVector<f64, P> {
        self.candidate_with_offset(x_h, x_r, goal).0
    }

    /// `candidate`, and whether it came from the map (then `LocalAffine::offset` is its
    /// offset from the anchor). A candidate with the last full one's x_h and goal (a step's
    /// candidates differ in x_r only) writes only its robot columns (`write_robot_part`).
    fn candidate_with_offset<const P: usize>(
        &mut self,
        x_h: &[f64],
        x_r: &[f64],
        goal: &[f64],
    ) -> (SVector<f64, P>, bool) {
        let d = self.history.dim();
        let b = Self::buffers(&self.mlp, &self.history, &mut self.buffers);
        let mut hidden = [0.0; LAST_HIDDEN];
        let same = b.keyed
            && b.key[..2 * d] == x_h[..2 * d]
            && b.key[2 * d..] == goal[..d]
            && b.key_window == self.history;
        let on_map = if same && b.candidates.anchor().is_some() {
            write_robot_part(d, x_r, &x_h[..d], &mut b.moved);
            b.candidates
                .last_hidden_moved(&self.mlp, &b.moved, &mut hidden)
        } else {
            self.history
                .write_input_with_last(x_h, x_r, goal, &mut b.input);
            let on_map = b.candidates.last_hidden(&self.mlp, &b.input, &mut hidden);
            b.key[..2 * d].copy_from_slice(&x_h[..2 * d]);
            b.key[2 * d..].copy_from_slice(&goal[..d]);
            b.key_window.copy_from(&self.history);
            b.keyed = true;
            on_map
        };
        (with_bias(&hidden), on_map)
    }
}

/// varphi = [h; 1].
fn with_bias<const P: usize>(hidden: &[f64; LAST_HIDDEN]) -> SVector<f64, P> {
    SVector::from_fn(|i, _| if i < LAST_HIDDEN { hidden[i] } else { 1.0 })
}

/// Human model with online adaptation, position dimension D, N = 2D states, P features.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HumanModel<const D: usize, const N: usize, const P: usize> {
    /// C (N x P): row i is theta block i.
    pub theta: SMatrix<f64, N, P>,
    /// Learning gain and parameter-error statistics.
    pub cov: Covariance<P>,
    /// Recursion settings (W in the normalized output space: w_var / s^2).
    pub params: RlsParams<P>,
    /// 1 on estimated features, 0 on known ones.
    pub mask: SVector<f64, P>,
    /// Source of the regressor.
    pub features: FeatureMap,
    /// Output offset m of the displacement.
    pub out_mean: SVector<f64, N>,
    /// Output scale s of the displacement.
    pub out_scale: f64,
}

/// Recursion settings for the estimated features `mask` with F(0) = f0 I and
/// Sigma_theta(0) = sigma0 I, in an output space scaled by `scale` (W = w_var I becomes
/// w_var / scale^2 I there).
fn recursion<const N: usize, const P: usize>(
    est: &EstimatorConfig,
    mask: &SVector<f64, P>,
    f0: f64,
    sigma0: f64,
    scale: f64,
) -> RlsParams<P> {
    RlsParams {
        lambda: est.forgetting,
        w: est.w_var / (scale * scale),
        d_theta: mask * est.d_theta,
        drift: est.drift,
        cap: mask * (est.sigma_cap * sigma0),
        f_trace_max: est.f_trace_max * f0 * mask.sum(),
        rows: N,
    }
}

/// 1 on the features whose parameters `uncertainty` estimates.
pub fn estimated_mask<const P: usize>(d: usize, uncertainty: Uncertainty) -> SVector<f64, P> {
    let layout = FeatureLayout { d };
    let mut m = SVector::<f64, P>::zeros();
    let ranges = match uncertainty {
        Uncertainty::Intrinsic => vec![layout.intrinsic()],
        Uncertainty::Interactive => vec![layout.interactive()],
        Uncertainty::Full => vec![layout.intrinsic(), layout.interactive()],
    };
    for r in ranges {
        for i in r {
            m[i] = 1.0;
        }
    }
    m
}

impl<const D: usize, const N: usize, const P: usize> HumanModel<D, N, P> {
    const SHAPE_OK: () = assert!(N == 2 * D, "need N = 2D");

    /// A model whose known blocks are the nominal `human` model and whose estimated blocks start
    /// at `est.initial`.
    pub fn new(est: &EstimatorConfig, human: &HumanParams, dt: f64) -> Result<Self> {
        let () = Self::SHAPE_OK;
        if P != 4 * D {
            return Err(Error::config(
                "model",
                format!(
                    "the analytic features have {} entries, this agent has {P}",
                    4 * D
                ),
            ));
        }
        let mask = estimated_mask::<P>(D, est.uncertainty);
        let nominal: SMatrix<f64, N, P> = nominal_theta::<D, N, P>(human, dt);
        Ok(Self::from_nominal(est, nominal, mask, FeatureMap::Analytic))
    }

    /// The constant-velocity model: theta starts at x_H(k+1) = x_H(k) + [dt v_H; 0] scaled by
    /// `est.initial` on the estimated features (all of them unless `uncertainty` is
    /// `interactive`: this model has no robot term, so then it is the fixed guess).
    pub fn constant_velocity(est: &EstimatorConfig, dt: f64) -> Result<Self> {
        let () = Self::SHAPE_OK;
        if P != D {
            return Err(Error::config(
                "model",
                format!("the constant-velocity features have {D} entries, this agent has {P}"),
            ));
        }
        let mask = match est.uncertainty {
            Uncertainty::Interactive => SVector::<f64, P>::zeros(),
            Uncertainty::Intrinsic | Uncertainty::Full => SVector::<f64, P>::from_element(1.0),
        };
        let nominal = constant_velocity_theta::<D, N, P>(dt);
        Ok(Self::from_nominal(
            est,
            nominal,
            mask,
            FeatureMap::ConstantVelocity,
        ))
    }

    /// A model of fixed features (no output scaling) whose known parameters are `nominal` and
    /// whose estimated ones (`mask`) start at `est.initial` times `nominal`.
    fn from_nominal(
        est: &EstimatorConfig,
        nominal: SMatrix<f64, N, P>,
        mask: SVector<f64, P>,
        features: FeatureMap,
    ) -> Self {
        let initial_scale = match est.initial {
            InitialGuess::Hold => 0.0,
            InitialGuess::Scaled(s) => s,
        };
        let theta = SMatrix::<f64, N, P>::from_fn(|i, j| {
            nominal[(i, j)] * if mask[j] != 0.0 { initial_scale } else { 1.0 }
        });
        HumanModel {
            theta,
            cov: Covariance::initial(&mask, est.f0, est.sigma0),
            params: recursion::<N, P>(est, &mask, est.f0, est.sigma0, 1.0),
            mask,
            features,
            out_mean: SVector::zeros(),
            out_scale: 1.0,
        }
    }

    /// The prior model `config` gives a person: one arm per human model (a network model needs
    /// its `weights`; the others take none).
    pub fn prior(config: &Config, weights: Option<&MlpWeights>) -> Result<Self> {
        let (est, dt) = (&config.estimator, config.dt);
        match config.model {
            HumanModelKind::Linear => Self::new(est, &config.human, dt),
            HumanModelKind::ConstantVelocity => Self::constant_velocity(est, dt),
            HumanModelKind::Mlp => match weights {
                Some(w) => Self::network(w, est, &config.network),
                None => Err(Error::Weights(
                    "the network model needs weights (Agent::with_network)".into(),
                )),
            },
        }
    }

    /// What a restored prior `self` of `config` is checked against, and whether it must equal
    /// it: the prior the configuration builds, or for the network model its own network (which
    /// the state carries) with the configuration's settings.
    pub fn restore_reference(&self, config: &Config) -> std::result::Result<(Self, bool), String> {
        match config.model {
            HumanModelKind::Linear | HumanModelKind::ConstantVelocity => {
                Ok((Self::prior(config, None).map_err(|e| e.to_string())?, true))
            }
            HumanModelKind::Mlp => Ok((
                self.network_reference(&config.estimator, &config.network),
                false,
            )),
        }
    }

    /// A network model (paper Section VIII): the frozen layers of `weights` give varphi, and
    /// theta starts at its trained last layer (in the normalized output space, so that
    /// F(0) = prior.f0 I and Sigma_theta(0) = prior.sigma0 I are on the scale the network was
    /// trained on); every parameter is estimated. Forgetting, d_theta and W come from `est`.
    pub fn network(
        weights: &MlpWeights,
        est: &EstimatorConfig,
        prior: &NetworkConfig,
    ) -> Result<Self> {
        let () = Self::SHAPE_OK;
        weights.validate()?;
        if P != LAST_HIDDEN + 1 || weights.dim != D || N != 2 * weights.dim {
            return Err(Error::config(
                "model",
                format!(
                    "a {}-dimensional network with {} features needs another agent (this one: D = {D}, P = {P})",
                    weights.dim,
                    LAST_HIDDEN + 1
                ),
            ));
        }
        let last = &weights.layers[3];
        let theta = SMatrix::<f64, N, P>::from_fn(|i, j| {
            if j < LAST_HIDDEN {
                last.weight[i * LAST_HIDDEN + j]
            } else {
                last.bias[i]
            }
        });
        let nm = &weights.normalization;
        let mask = SVector::<f64, P>::from_element(1.0);
        let scale = nm.output_scale;
        Ok(HumanModel {
            theta,
            cov: Covariance::initial(&mask, prior.f0, prior.sigma0),
            params: recursion::<N, P>(est, &mask, prior.f0, prior.sigma0, scale),
            mask,
            features: FeatureMap::Network(Box::new({
                let mlp = weights.network();
                let history = History::new(weights.dim, weights.history);
                let mut buffers = None;
                NetworkFeatures::buffers(&mlp, &history, &mut buffers);
                NetworkFeatures {
                    history,
                    mlp,
                    buffers,
                }
            })),
            out_mean: SVector::from_column_slice(&nm.output_mean),
            out_scale: scale,
        })
    }

    /// varphi(k) at the observed step k (a network model also records the sample in its history).
    pub fn regressor(
        &mut self,
        x_h: &SVector<f64, N>,
        x_r: &SVector<f64, N>,
        goal: &SVector<f64, D>,
    ) -> SVector<f64, P> {
        match &mut self.features {
            FeatureMap::Analytic => feature_vector::<D, N, P>(x_h, x_r, goal),
            FeatureMap::ConstantVelocity => velocity_features::<D, N, P>(x_h),
            FeatureMap::Network(net) => {
                net.history
                    .push(x_h.as_slice(), x_r.as_slice(), goal.as_slice());
                net.window_changed();
                net.observed()
            }
        }
    }

    /// varphi(k+1) for a candidate next step (x_H(k+1|k), x_R(k+1) under a candidate u), without
    /// recording anything.
    pub fn candidate_regressor(
        &mut self,
        x_h: &SVector<f64, N>,
        x_r: &SVector<f64, N>,
        goal: &SVector<f64, D>,
    ) -> SVector<f64, P> {
        match &mut self.features {
            FeatureMap::Analytic => feature_vector::<D, N, P>(x_h, x_r, goal),
            FeatureMap::ConstantVelocity => velocity_features::<D, N, P>(x_h),
            FeatureMap::Network(net) => {
                net.candidate(x_h.as_slice(), x_r.as_slice(), goal.as_slice())
            }
        }
    }

    /// The candidates' regressors of this step as an affine map of the robot columns
    /// (`estimate::candidates`), anchored at the candidate (x_h, x_r, goal) or at the map's
    /// anchor when that candidate lies near it: the network features only (None for the
    /// analytic and constant-velocity ones, which are cheap as they are).
    pub fn candidate_map(
        &mut self,
        x_h: &SVector<f64, N>,
        x_r: &SVector<f64, N>,
        goal: &SVector<f64, D>,
    ) -> Option<CandidateMap<N, P>> {
        let FeatureMap::Network(net) = &mut self.features else {
            return None;
        };
        net.candidate_with_offset::<P>(x_h.as_slice(), x_r.as_slice(), goal.as_slice());
        let b = net.buffers.as_mut()?;
        let anchor = b.candidates.anchor()?;
        let (z3, m3) = b.candidates.slopes(&net.mlp)?;
        let units = z3.len();
        let mut map = CandidateMap {
            c: SVector::zeros(),
            l: SMatrix::zeros(),
            anchor,
        };
        for (i, &z) in z3.iter().enumerate().take(P.min(LAST_HIDDEN)) {
            if z > 0.0 {
                map.c[i] = z;
                for col in 0..N {
                    map.l[(i, col)] = m3[col * units + i];
                }
            }
        }
        if P > LAST_HIDDEN {
            map.c[LAST_HIDDEN] = 1.0;
        }
        Some(map)
    }

    /// `candidate_regressor`, with the candidate's offset from the map's anchor when it came
    /// from the map (`candidate_map`): (anchor, dx).
    pub fn candidate_regressor_on_map(
        &mut self,
        x_h: &SVector<f64, N>,
        x_r: &SVector<f64, N>,
        goal: &SVector<f64, D>,
    ) -> (SVector<f64, P>, Option<(u64, SVector<f64, N>)>) {
        let FeatureMap::Network(net) = &mut self.features else {
            return (self.candidate_regressor(x_h, x_r, goal), None);
        };
        let (phi, on_map) =
            net.candidate_with_offset::<P>(x_h.as_slice(), x_r.as_slice(), goal.as_slice());
        let offset = match (on_map, net.buffers.as_ref()) {
            (true, Some(b)) => b
                .candidates
                .anchor()
                .map(|a| (a, SVector::from_column_slice(b.candidates.offset()))),
            _ => None,
        };
        (phi, offset)
    }

    /// Whether `candidate_regressor` can be called along a predicted path (the analytic and
    /// constant-velocity features are functions of the states alone; the network's read the
    /// recorded history).
    pub fn rolls_forward(&self) -> bool {
        !matches!(self.features, FeatureMap::Network(_))
    }

    /// x_H(k+1|k) = x_H(k) + m + s Phi(k) theta(k).
    pub fn predict(&self, x_h: &SVector<f64, N>, phi: &SVector<f64, P>) -> SVector<f64, N> {
        x_h + self.out_mean + (&self.theta * phi) * self.out_scale
    }

    /// Sigma_H(k+1) = s^2 (Phi Sigma_theta Phi^T) + W.
    pub fn prediction_covariance(&self, phi: &SVector<f64, P>) -> SMatrix<f64, N, N> {
        let (a, b) = self.cov.output_covariance(phi, self.params.w);
        let s2 = self.out_scale * self.out_scale;
        (SMatrix::<f64, N, N>::from_element(b) + SMatrix::<f64, N, N>::identity() * a) * s2
    }

    /// Adapts theta and propagates F, E\[theta_tilde\], Sigma_theta with the regressor of the
    /// previous step and the state it led to; returns the prediction error x_tilde(k+1|k).
    pub fn update(
        &mut self,
        phi_prev: &SVector<f64, P>,
        x_prev: &SVector<f64, N>,
        x_now: &SVector<f64, N>,
    ) -> SVector<f64, N> {
        let g = self.cov.propagate_in_place(phi_prev, &self.params);
        let target = (x_now - x_prev - self.out_mean) / self.out_scale;
        update_theta(&mut self.theta, phi_prev, &target, &g) * self.out_scale
    }

    /// Sigma_theta(k+1) statistics after a step with regressor varphi(k) (independent of u(k)).
    pub fn covariance_after(&self, phi: &SVector<f64, P>) -> Covariance<P> {
        self.cov.propagate(phi, &self.params).0
    }

    /// ||Sigma_theta|| now.
    pub fn theta_uncertainty(&self, norm: CovNorm) -> f64 {
        self.cov.norm(N, norm)
    }

    /// Checks a restored previous step (varphi(k-1), x_H(k-1)) against what a step could have
    /// recorded: x_H within `input_limit`; an analytic varphi within the features' bound, a
    /// network's varphi equal to the network's output on the recorded input window.
    pub fn check_previous(
        &mut self,
        phi: &SVector<f64, P>,
        x: &SVector<f64, N>,
        input_limit: f64,
    ) -> std::result::Result<(), String> {
        if x.iter().any(|v| !(v.is_finite() && v.abs() <= input_limit)) {
            return Err("previous state beyond the input limit".into());
        }
        let ok = match &mut self.features {
            FeatureMap::Analytic => {
                let limit = crate::human::features::feature_limit(input_limit);
                phi.iter().all(|v| v.is_finite() && v.abs() <= limit)
            }
            FeatureMap::ConstantVelocity => *phi == velocity_features::<D, N, P>(x),
            // An empty window records no regressor (and has none to recompute).
            FeatureMap::Network(net) => {
                !net.history.is_empty() && {
                    let again: SVector<f64, P> = net.observed();
                    again == *phi
                }
            }
        };
        if ok {
            Ok(())
        } else {
            Err("previous regressor is not one a step records".into())
        }
    }

    /// This network model with the recursion settings and mask that `est` and `prior` give
    /// it (what a restored network model is checked against: its network is in the state).
    pub fn network_reference(&self, est: &EstimatorConfig, prior: &NetworkConfig) -> Self {
        let mask = SVector::<f64, P>::from_element(1.0);
        let mut m = self.clone();
        m.params = recursion::<N, P>(est, &mask, prior.f0, prior.sigma0, self.out_scale);
        m.mask = mask;
        m
    }

    /// Checks a restored model: its settings against `fresh` (`check_settings`) and its
    /// values against the limits (`check_values`).
    pub fn check_restored(
        &self,
        fresh: &Self,
        theta_limit: f64,
        sigma_limit: f64,
    ) -> std::result::Result<(), String> {
        self.check_settings(fresh)?;
        self.check_values(theta_limit, sigma_limit)
    }

    /// Checks a restored model against the model its configuration builds (`fresh`): the
    /// same settings, mask and feature source, and for the network model the same network.
    pub fn check_settings(&self, fresh: &Self) -> std::result::Result<(), String> {
        if self.params != fresh.params || self.mask != fresh.mask {
            return Err("model settings disagree with its configuration".into());
        }
        if self.out_mean != fresh.out_mean || self.out_scale != fresh.out_scale {
            return Err("model output scaling disagrees with its network".into());
        }
        match (&self.features, &fresh.features) {
            (FeatureMap::Analytic, FeatureMap::Analytic) => {}
            (FeatureMap::ConstantVelocity, FeatureMap::ConstantVelocity) => {}
            (FeatureMap::Network(a), FeatureMap::Network(b)) => {
                if a.mlp != b.mlp {
                    return Err("network differs from the agent's".into());
                }
                if !a.history.is_consistent()
                    || a.history.dim() != b.history.dim()
                    || a.history.history() != b.history.history()
                {
                    return Err("network input window is inconsistent".into());
                }
            }
            _ => return Err("feature source disagrees with its configuration".into()),
        }
        Ok(())
    }

    /// Checks the model's values against the limits a step needs: theta and E\[theta_tilde\]
    /// within `theta_limit`, Sigma_theta's blocks within `sigma_limit`, the learning gain and
    /// Sigma_theta symmetric positive semi-definite, zero on known features (allocates: for
    /// construction and restores, not for steps).
    pub fn check_values(
        &self,
        theta_limit: f64,
        sigma_limit: f64,
    ) -> std::result::Result<(), String> {
        if !self.is_finite() {
            return Err("non-finite theta or statistics".into());
        }
        if self.theta.iter().any(|v| v.abs() > theta_limit) {
            return Err(format!("theta beyond +-{theta_limit:e}"));
        }
        let c = &self.cov;
        let n = N as f64;
        if c.e.iter().any(|v| v.abs() > theta_limit) {
            return Err(format!("E[theta_tilde] beyond +-{theta_limit:e}"));
        }
        if c.a.iter().chain(c.b.iter()).any(|v| v.abs() > sigma_limit) {
            return Err(format!("Sigma_theta beyond +-{sigma_limit:e}"));
        }
        // The anti-windup suspends forgetting whenever trace(F) would pass its bound, and
        // without forgetting trace(F) only falls: it never exceeds the bound (>= trace F(0)).
        if c.f.trace() > self.params.f_trace_max * (1.0 + 1e-9) {
            return Err("F beyond its anti-windup bound".into());
        }
        // Sigma_theta = I (x) A + 1 1^T (x) B has the eigenvalues of A and of A + N B.
        for (name, m) in [
            ("F", c.f),
            ("Sigma_theta", c.a),
            ("Sigma_theta", c.a + c.b * n),
        ] {
            if !psd(&m) {
                return Err(format!("{name} is not symmetric positive semi-definite"));
            }
        }
        for r in 0..P {
            for col in 0..P {
                let known = self.mask[r] == 0.0 || self.mask[col] == 0.0;
                if known && (c.f[(r, col)] != 0.0 || c.a[(r, col)] != 0.0 || c.b[(r, col)] != 0.0) {
                    return Err(format!(
                        "statistics of known feature {} are not zero",
                        r.min(col)
                    ));
                }
            }
        }
        Ok(())
    }

    /// Projects the model onto the limits of `check_values` after a step (no allocation):
    /// theta and E\[theta_tilde\] clamped entry by entry to +-`theta_limit` (the parameter
    /// projection of adaptive control onto a box that holds every model of interest), and
    /// Sigma_theta's blocks scaled by one factor back to `sigma_limit` (a positive factor keeps
    /// it positive semi-definite and in its structured form). Returns whether anything moved.
    pub fn project_onto_limits(&mut self, theta_limit: f64, sigma_limit: f64) -> bool {
        let mut moved = false;
        // The largest magnitude first (vectorised; NaN never counts as beyond, as below): the
        // entry-by-entry clamp only when something is beyond the limit.
        let max_abs = |v: &[f64]| {
            v.iter()
                .fold(0.0_f64, |m, x| if x.abs() > m { x.abs() } else { m })
        };
        if max_abs(self.theta.as_slice()).max(max_abs(self.cov.e.as_slice())) > theta_limit {
            for v in self.theta.iter_mut().chain(self.cov.e.iter_mut()) {
                if v.abs() > theta_limit {
                    *v = v.clamp(-theta_limit, theta_limit);
                    moved = true;
                }
            }
        }
        // Cheap sufficient test first (P entries, not 2 P^2): A and M = A + N B are positive
        // semi-definite, so |A_ij| <= max_k A_kk and |B_ij| <= (max_k M_kk + max_k A_kk) / N;
        // with half the limit as the threshold, rounding cannot carry an entry past it.
        let (c, n) = (&self.cov, N as f64);
        let (mut diag_a, mut diag_m) = (0.0_f64, 0.0_f64);
        for k in 0..P {
            diag_a = diag_a.max(c.a[(k, k)].abs());
            diag_m = diag_m.max((c.a[(k, k)] + n * c.b[(k, k)]).abs());
        }
        if diag_a.max((diag_m + diag_a) / n) <= 0.5 * sigma_limit {
            return moved;
        }
        let largest = self.cov.a.amax().max(self.cov.b.amax());
        if largest > sigma_limit {
            let k = sigma_limit / largest;
            self.cov.a *= k;
            self.cov.b *= k;
            moved = true;
        }
        moved
    }

    /// Whether theta and every statistic of the recursion are finite.
    pub fn is_finite(&self) -> bool {
        crate::finite::all_finite(self.theta.as_slice()) && self.cov.is_finite()
    }

    /// A backup of what a step changes (theta, the statistics, a network's input window),
    /// for `restore`; allocates (a network's window), so the agent makes it once.
    pub fn backup(&self) -> ModelBackup<N, P> {
        ModelBackup {
            theta: self.theta,
            cov: self.cov.clone(),
            history: match &self.features {
                FeatureMap::Analytic | FeatureMap::ConstantVelocity => None,
                FeatureMap::Network(net) => Some(net.history.clone()),
            },
        }
    }

    /// Overwrites `backup` with what a step changes, without allocating once `backup` came
    /// from `backup()` of a model of the same shape.
    pub fn save_into(&self, backup: &mut ModelBackup<N, P>) {
        backup.theta = self.theta;
        backup.cov.copy_from(&self.cov);
        if let (FeatureMap::Network(net), Some(h)) = (&self.features, backup.history.as_mut()) {
            h.copy_from(&net.history);
        }
    }

    /// Puts back what `save_into` saved (no allocation).
    pub fn restore(&mut self, backup: &ModelBackup<N, P>) {
        self.theta = backup.theta;
        self.cov.copy_from(&backup.cov);
        if let (FeatureMap::Network(net), Some(h)) = (&mut self.features, backup.history.as_ref()) {
            net.history.copy_from(h);
            net.window_changed();
        }
    }
}

/// Whether `m` is symmetric and positive semi-definite, up to rounding relative to its
/// largest entry (allocates: for restores, not for steps).
pub(crate) fn psd<const P: usize>(m: &SMatrix<f64, P, P>) -> bool {
    let tol = 1e-8 * m.amax().max(f64::MIN_POSITIVE);
    if (m - m.transpose()).amax() > tol {
        return false;
    }
    let dynamic = nalgebra::DMatrix::from_column_slice(P, P, m.as_slice());
    dynamic.symmetric_eigenvalues().min() >= -tol
}

/// What one step of a `HumanModel` changes, saved so that a failed step can be undone.
#[derive(Clone, Debug)]
pub struct ModelBackup<const N: usize, const P: usize> {
    theta: SMatrix<f64, N, P>,
    cov: Covariance<P>,
    history: Option<History>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::human::nominal_theta;
    use crate::test_support::lcg;
    use nalgebra::{Vector2, Vector4};

    #[test]
    fn masks_split_the_blocks() {
        let i: SVector<f64, 8> = estimated_mask(2, Uncertainty::Intrinsic);
        let r: SVector<f64, 8> = estimated_mask(2, Uncertainty::Interactive);
        let f: SVector<f64, 8> = estimated_mask(2, Uncertainty::Full);
        assert_eq!(i.as_slice(), &[1., 1., 1., 1., 0., 0., 0., 0.]);
        assert_eq!(r.as_slice(), &[0., 0., 0., 0., 1., 1., 1., 1.]);
        assert_eq!(f.sum(), 8.0);
    }

    #[test]
    fn hold_guess_predicts_no_motion_in_the_estimated_block_and_learns_the_truth() {
        let est = EstimatorConfig {
            forgetting: 1.0,
            d_theta: 0.0,
            f0: 1e6,
            ..Default::default()
        };
        let human = HumanParams::default();
        let mut m = HumanModel::<2, 4, 8>::new(&est, &human, 0.1).unwrap();
        assert!(m.theta.norm() == 0.0 || m.theta.iter().all(|v| *v == 0.0));
        // The potential-field person lies in the model class: its next state is
        // x + C varphi with C the nominal model (the lab checks this against its simulator).
        let truth: SMatrix<f64, 4, 8> = nominal_theta::<2, 4, 8>(&human, 0.1);
        // Rich excitation: robot circling, goal switching.
        let mut xh = Vector4::new(0.0, 0.0, 0.0, 0.0);
        for k in 0..400 {
            let t = k as f64 * 0.1;
            let xr = Vector4::new(
                3.0 * t.cos(),
                3.0 * (0.7 * t).sin(),
                -3.0 * t.sin(),
                2.1 * (0.7 * t).cos(),
            );
            let g = Vector2::new(5.0 * (0.3 * t).cos(), 4.0 * (0.2 * t).sin());
            let phi = m.regressor(&xh, &xr, &g);
            let next = xh + truth * feature_vector::<2, 4, 8>(&xh, &xr, &g);
            m.update(&phi, &xh, &next);
            xh = next;
        }
        assert!(
            (m.theta - truth).norm() < 1e-3 * truth.norm(),
            "{} vs {}",
            m.theta,
            truth
        );
    }

    use crate::estimate::network::default_weights;
    use crate::nn::{History, MlpScratch};

    fn est() -> EstimatorConfig {
        EstimatorConfig {
            forgetting: 0.95,
            w_var: 0.18,
            d_theta: 0.01,
            sigma_cap: 4.0,
            f_trace_max: 1.5,
            ..Default::default()
        }
    }

    type Planar = HumanModel<2, 4, 8>;
    type Network = HumanModel<2, 4, { LAST_HIDDEN + 1 }>;

    fn network() -> Network {
        Network::network(
            &default_weights().unwrap(),
            &est(),
            &NetworkConfig::default(),
        )
        .unwrap()
    }

    /// A planar model with every statistic away from its initial value: the output scaling
    /// of a network model (m, s) on the analytic features, and Sigma_theta with B != 0.
    fn scaled_planar() -> Planar {
        let mut m = Planar::new(&est(), &HumanParams::default(), 0.1).unwrap();
        m.out_mean = SVector::<f64, 4>::new(0.1, -0.2, 0.3, 0.05);
        m.out_scale = 1.7;
        let mut seed = 17u64;
        m.theta = SMatrix::from_fn(|_, _| lcg(&mut seed));
        m.cov.b = SMatrix::from_fn(|i, j| 0.002 * (1.0 + (i == j) as u8 as f64));
        m
    }

    /// The settings by hand: W = w_var / s^2 in the normalised output space, d_theta and the
    /// cap only on the estimated features, the trace bound f_trace_max f0 per estimated one.
    #[test]
    fn the_recursion_settings_follow_the_scale_and_the_mask() {
        let mask = SVector::<f64, 8>::from_column_slice(&[1., 1., 1., 1., 0., 0., 0., 0.]);
        let p = recursion::<4, 8>(&est(), &mask, 2.0, 0.5, 3.0);
        assert_eq!(p.lambda, 0.95);
        assert!((p.w - 0.02).abs() < 1e-15, "{}", p.w);
        assert_eq!(p.d_theta, mask * 0.01);
        assert_eq!(p.cap, mask * 2.0);
        assert_eq!(p.f_trace_max, 12.0);
        assert_eq!(p.rows, 4);
        assert_eq!(p.drift, est().drift);
    }

    /// The network model's theta is the trained last layer (weights then bias, row by row),
    /// its output scaling the network's, its settings those of its scale.
    #[test]
    fn the_network_model_starts_at_the_trained_last_layer() {
        let w = default_weights().unwrap();
        let m = network();
        let last = &w.layers[3];
        for i in 0..4 {
            for j in 0..LAST_HIDDEN {
                assert_eq!(m.theta[(i, j)], last.weight[i * LAST_HIDDEN + j]);
            }
            assert_eq!(m.theta[(i, LAST_HIDDEN)], last.bias[i]);
        }
        assert_eq!(m.out_scale, w.normalization.output_scale);
        assert_eq!(m.out_mean.as_slice(), &w.normalization.output_mean[..]);
        let s = w.normalization.output_scale;
        assert!((m.params.w - est().w_var / (s * s)).abs() <= 1e-12 * m.params.w);
        assert_eq!(m.mask.sum(), (LAST_HIDDEN + 1) as f64);
        // A network for another agent shape is refused with the shapes named.
        let wrong = HumanModel::<2, 4, 8>::network(&w, &est(), &NetworkConfig::default());
        assert!(wrong.unwrap_err().to_string().contains("P = 8"));
        let wrong_dim =
            HumanModel::<3, 6, { LAST_HIDDEN + 1 }>::network(&w, &est(), &NetworkConfig::default());
        assert!(wrong_dim.unwrap_err().to_string().contains("D = 3"));
    }

    /// The shipped network evaluated directly on an input window of its own: what a network
    /// model's regressors are checked against, along a test walk.
    struct DirectNetwork {
        mlp: Mlp,
        history: History,
        scratch: MlpScratch,
        input: Vec<f64>,
    }

    impl DirectNetwork {
        const GOAL: Vector2<f64> = Vector2::new(4.0, 1.0);

        fn new() -> Self {
            let w = default_weights().unwrap();
            let mlp = w.network();
            DirectNetwork {
                history: History::new(2, w.history),
                scratch: MlpScratch::new(&mlp),
                input: vec![0.0; mlp.input_len()],
                mlp,
            }
        }

        /// The person's and the robot's state at step k of the walk.
        fn walk(k: usize) -> (Vector4<f64>, Vector4<f64>) {
            let t = k as f64;
            (
                Vector4::new(0.3 * t, 0.1, 0.3, 0.0),
                Vector4::new(2.0, 1.0 - 0.2 * t, 0.0, -0.2),
            )
        }

        /// Records (x_h, x_r, GOAL) in the window, then `hidden(fill)`.
        fn observe(
            &mut self,
            x_h: &Vector4<f64>,
            x_r: &Vector4<f64>,
            fill: impl FnOnce(&History, &mut [f64]),
        ) -> [f64; LAST_HIDDEN] {
            self.history
                .push(x_h.as_slice(), x_r.as_slice(), Self::GOAL.as_slice());
            self.hidden(fill)
        }

        /// The last hidden layer on the input `fill` writes from the window.
        fn hidden(&mut self, fill: impl FnOnce(&History, &mut [f64])) -> [f64; LAST_HIDDEN] {
            fill(&self.history, &mut self.input);
            let mut hidden = [0.0; LAST_HIDDEN];
            self.mlp
                .last_hidden(&self.input, &mut self.scratch, &mut hidden);
            hidden
        }
    }

    /// varphi of the network model is the network's last hidden layer on the input window,
    /// then a 1 (the bias feature), computed here from the window directly.
    #[test]
    fn the_network_regressor_is_the_last_hidden_layer_and_a_one() {
        let mut m = network();
        let mut direct = DirectNetwork::new();
        for k in 0..5 {
            let (xh, xr) = DirectNetwork::walk(k);
            let phi = m.regressor(&xh, &xr, &DirectNetwork::GOAL);
            let hidden = direct.observe(&xh, &xr, |h, input| h.write_input(input));
            assert_eq!(&phi.as_slice()[..LAST_HIDDEN], &hidden[..]);
            assert_eq!(phi[LAST_HIDDEN], 1.0);
            assert!(hidden.iter().any(|h| *h != 0.0));
        }
    }

    /// A step's candidates (the robot's next state varied, the person's prediction and goal
    /// fixed) get the forward pass's varphi through the candidates' map, step after step:
    /// the map is exact and follows the window as it moves.
    #[test]
    fn the_network_candidate_regressors_are_the_forward_passs_step_after_step() {
        let mut m = network();
        let mut direct = DirectNetwork::new();
        let goal = DirectNetwork::GOAL;
        let mut seed = 5;
        for k in 0..6 {
            let t = k as f64;
            let (xh, xr) = DirectNetwork::walk(k);
            m.regressor(&xh, &xr, &goal);
            direct.observe(&xh, &xr, |h, input| h.write_input(input));
            let next_h = Vector4::new(0.3 * t + 0.03, 0.1, 0.3, 0.0);
            for scale in [0.0, 1e-4, 0.01, 0.1, 1.0] {
                for _ in 0..20 {
                    let du = Vector2::new(lcg(&mut seed), lcg(&mut seed)) * (10.0 * scale);
                    // x_R(k+1) under a candidate, dt = 0.1.
                    let next_r = Vector4::new(
                        2.0 + 0.005 * du[0],
                        1.0 - 0.2 * t - 0.02 + 0.005 * du[1],
                        0.1 * du[0],
                        -0.2 + 0.1 * du[1],
                    );
                    let phi = m.candidate_regressor(&next_h, &next_r, &goal);
                    let hidden = direct.hidden(|h, input| {
                        h.write_input_with_last(
                            next_h.as_slice(),
                            next_r.as_slice(),
                            goal.as_slice(),
                            input,
                        )
                    });
                    for (a, b) in phi.iter().zip(&hidden) {
                        assert!(
                            (a - b).abs() <= 1e-12 * (1.0 + b.abs()),
                            "step {k}: {a} against {b}"
                        );
                    }
                    assert_eq!(phi[LAST_HIDDEN], 1.0);
                }
            }
        }
    }

    /// The candidates' map of a step is the regressor near its anchor: a candidate from the
    /// map carries its offset, and c + L dx is its varphi; the regressor's values are those
    /// of `candidate_regressor`; a new window is a new anchor, whose offsets the old map
    /// does not take.
    #[test]
    fn the_candidates_map_is_the_regressor_near_its_anchor() {
        let mut m = network();
        let goal = DirectNetwork::GOAL;
        let (mut seed, mut on_map, mut previous) = (9, 0, None);
        for k in 0..6 {
            let t = k as f64;
            let (xh, xr) = DirectNetwork::walk(k);
            m.regressor(&xh, &xr, &goal);
            let next_h = Vector4::new(0.3 * t + 0.03, 0.1, 0.3, 0.0);
            let robot = |du: Vector2<f64>| {
                Vector4::new(
                    2.0 + 0.005 * du[0],
                    1.0 - 0.2 * t - 0.02 + 0.005 * du[1],
                    0.1 * du[0],
                    -0.2 + 0.1 * du[1],
                )
            };
            let map = m
                .candidate_map(&next_h, &robot(Vector2::zeros()), &goal)
                .expect("a network model has a map");
            assert_ne!(
                Some(map.anchor),
                previous,
                "step {k}: a new window, a new anchor"
            );
            previous = Some(map.anchor);
            for scale in [1e-3, 0.1, 1.0] {
                for _ in 0..20 {
                    let du = Vector2::new(lcg(&mut seed), lcg(&mut seed)) * (10.0 * scale);
                    let (phi, offset) = m.candidate_regressor_on_map(&next_h, &robot(du), &goal);
                    assert_eq!(phi, m.candidate_regressor(&next_h, &robot(du), &goal));
                    if let Some((anchor, dx)) = offset {
                        assert_eq!(anchor, map.anchor);
                        let affine = map.c + map.l * dx;
                        for (a, b) in affine.iter().zip(phi.iter()) {
                            assert!((a - b).abs() <= 1e-12 * (1.0 + b.abs()), "{a} against {b}");
                        }
                        on_map += 1;
                    }
                }
            }
        }
        assert!(on_map > 150, "{on_map} of 360 candidates from the map");
        let mut planar = Planar::new(&est(), &HumanParams::default(), 0.1).unwrap();
        let x = Vector4::new(1.0, 0.0, 0.5, 0.0);
        assert!(
            planar.candidate_map(&x, &x, &goal).is_none(),
            "the analytic features have none"
        );
        assert!(planar.candidate_regressor_on_map(&x, &x, &goal).1.is_none());
    }

    /// Two network models are equal when their networks and input windows are: a copy is,
    /// a model that has seen a step is not, nor one whose network differs.
    #[test]
    fn network_models_compare_their_network_and_their_window() {
        let a = network();
        assert!(a == a.clone());
        let mut stepped = a.clone();
        stepped.regressor(
            &Vector4::new(0.0, 0.0, 0.3, 0.0),
            &Vector4::zeros(),
            &Vector2::new(1.0, 0.0),
        );
        assert!(a != stepped);
        let mut other_net = a.clone();
        if let FeatureMap::Network(net) = &mut other_net.features {
            let mut weights = default_weights().unwrap();
            weights.layers[0].bias[0] += 0.5;
            net.mlp = weights.network();
        }
        assert!(a != other_net);
    }

    /// x_H(k+1|k) = x_H(k) + m + s C varphi, entry by entry.
    #[test]
    fn the_prediction_adds_the_offset_and_the_scaled_displacement() {
        let m = scaled_planar();
        let xh = Vector4::new(1.0, 2.0, -0.5, 0.25);
        let phi = SVector::<f64, 8>::from_fn(|i, _| 0.1 * i as f64 - 0.3);
        let got = m.predict(&xh, &phi);
        for i in 0..4 {
            let c_phi: f64 = (0..8).map(|j| m.theta[(i, j)] * phi[j]).sum();
            let want = xh[i] + m.out_mean[i] + 1.7 * c_phi;
            assert!((got[i] - want).abs() < 1e-14, "{i}: {} vs {want}", got[i]);
        }
    }

    /// Sigma_H = s^2 (Phi Sigma_theta Phi^T + W) with the full Sigma_theta and Phi = I (x) varphi^T.
    #[test]
    fn the_prediction_covariance_is_the_dense_phi_sigma_phi_t() {
        let m = scaled_planar();
        let phi = SVector::<f64, 8>::from_fn(|i, _| 0.2 * i as f64 - 0.5);
        let full = m.cov.sigma_theta_full(4);
        let mut big_phi = nalgebra::DMatrix::<f64>::zeros(4, 32);
        for r in 0..4 {
            for j in 0..8 {
                big_phi[(r, r * 8 + j)] = phi[j];
            }
        }
        let w = nalgebra::DMatrix::<f64>::identity(4, 4) * m.params.w;
        let want = (&big_phi * &full * big_phi.transpose() + w) * (1.7 * 1.7);
        let got = m.prediction_covariance(&phi);
        for i in 0..4 {
            for j in 0..4 {
                assert!(
                    (got[(i, j)] - want[(i, j)]).abs() < 1e-14,
                    "{got} vs {want}"
                );
            }
        }
        assert!(got[(0, 1)] != 0.0, "B enters off the diagonal");
    }

    /// The update returns the prediction error in raw units and moves theta by the RLS step
    /// on the normalised target (x_now - x_prev - m) / s.
    #[test]
    fn the_update_learns_the_normalised_displacement_and_returns_the_raw_error() {
        let mut m = scaled_planar();
        let phi = SVector::<f64, 8>::from_fn(|i, _| 0.3 - 0.1 * i as f64);
        let x_prev = Vector4::new(0.5, -1.0, 0.2, 0.1);
        let x_now = Vector4::new(0.6, -0.9, 0.4, 0.0);
        let predicted = m.predict(&x_prev, &phi);
        let (_, g) = m.cov.propagate(&phi, &m.params);
        let theta_before = m.theta;
        let err = m.update(&phi, &x_prev, &x_now);
        assert!((err - (x_now - predicted)).norm() < 1e-14, "{err}");
        let target = (x_now - x_prev - m.out_mean) / 1.7;
        let want = theta_before + (target - theta_before * phi) * g.transpose();
        assert!((m.theta - want).norm() < 1e-14);
    }

    /// ||Sigma_theta|| of the model is the norm of its full (N P) x (N P) Sigma_theta.
    #[test]
    fn the_theta_uncertainty_is_the_norm_of_the_full_covariance() {
        let m = scaled_planar();
        let full = m.cov.sigma_theta_full(4);
        let fro = m.theta_uncertainty(CovNorm::Frobenius);
        let tr = m.theta_uncertainty(CovNorm::Trace);
        assert!((fro - full.norm()).abs() < 1e-14 * fro && fro > 0.0);
        assert!((tr - full.trace()).abs() < 1e-14 * tr && tr > 0.0);
    }

    /// A restored previous step must be one a step could have recorded.
    #[test]
    fn a_previous_step_is_checked_against_what_a_step_records() {
        let mut m = Planar::new(&est(), &HumanParams::default(), 0.1).unwrap();
        let xh = Vector4::new(1.0, 0.0, 0.5, 0.0);
        let xr = Vector4::new(3.0, 0.0, 0.0, 0.0);
        let goal = Vector2::new(5.0, 0.0);
        let phi = m.regressor(&xh, &xr, &goal);
        assert_eq!(m.check_previous(&phi, &xh, 100.0), Ok(()));
        // The state beyond the input limit, or not finite.
        assert!(m.check_previous(&phi, &xh, 0.9).is_err());
        let mut nan = xh;
        nan[2] = f64::NAN;
        assert!(m.check_previous(&phi, &nan, 100.0).is_err());
        // A regressor no state within the limit gives.
        let limit = crate::human::features::feature_limit(100.0);
        let mut far = phi;
        far[5] = 1.01 * limit;
        assert!(m.check_previous(&far, &xh, 100.0).is_err());
        far[5] = 0.99 * limit;
        assert_eq!(m.check_previous(&far, &xh, 100.0), Ok(()));
        far[5] = f64::INFINITY;
        assert!(m.check_previous(&far, &xh, 100.0).is_err());

        // The network's: the regressor of its recorded window, and only after a step.
        let mut n = network();
        let none = SVector::<f64, { LAST_HIDDEN + 1 }>::from_element(1.0);
        assert!(n.check_previous(&none, &xh, 100.0).is_err(), "empty window");
        let phi = n.regressor(&xh, &xr, &goal);
        assert_eq!(n.check_previous(&phi, &xh, 100.0), Ok(()));
        let mut other = phi;
        other[3] += 1e-9;
        assert!(n.check_previous(&other, &xh, 100.0).is_err());
    }

    fn refusal<const D: usize, const N: usize, const P: usize>(
        m: &HumanModel<D, N, P>,
        fresh: &HumanModel<D, N, P>,
    ) -> String {
        m.check_restored(fresh, 10.0, 5.0).unwrap_err()
    }

    /// A restored model passes when it could be the configured model after some steps, and
    /// each way it cannot be is refused with what is wrong.
    #[test]
    fn a_restored_model_is_checked_against_its_configuration_and_the_limits() {
        let fresh = Planar::new(&est(), &HumanParams::default(), 0.1).unwrap();
        assert_eq!(fresh.check_restored(&fresh, 10.0, 5.0), Ok(()));
        let with = |edit: &dyn Fn(&mut Planar)| {
            let mut m = fresh.clone();
            edit(&mut m);
            m
        };
        let refused = |edit: &dyn Fn(&mut Planar), what: &str| {
            let e = refusal(&with(edit), &fresh);
            assert!(e.contains(what), "{e:?} should name {what:?}");
        };
        refused(&|m| m.params.lambda = 0.9, "settings");
        refused(&|m| m.mask[0] = 0.0, "settings");
        refused(&|m| m.out_mean[1] = 0.1, "output scaling");
        refused(&|m| m.out_scale = 2.0, "output scaling");
        refused(&|m| m.theta[(1, 2)] = f64::NAN, "non-finite");
        refused(&|m| m.cov.e[2] = f64::INFINITY, "non-finite");
        // The limits are inclusive: at the limit a value passes, above it it is refused.
        let at = |edit: &dyn Fn(&mut Planar)| with(edit).check_restored(&fresh, 10.0, 5.0);
        assert_eq!(at(&|m| m.theta[(0, 0)] = -10.0), Ok(()));
        refused(&|m| m.theta[(0, 0)] = -10.5, "theta beyond");
        assert_eq!(at(&|m| m.cov.e[3] = 10.0), Ok(()));
        refused(&|m| m.cov.e[3] = 10.5, "E[theta_tilde] beyond");
        assert_eq!(at(&|m| m.cov.a[(4, 4)] = 5.0), Ok(()));
        refused(&|m| m.cov.a[(4, 4)] = 5.5, "Sigma_theta beyond");
        refused(&|m| m.cov.b[(4, 4)] = 5.5, "Sigma_theta beyond");
        // trace(F) up to the anti-windup bound (with rounding room 1e-9), not past it.
        let bound = fresh.params.f_trace_max;
        let single = |v: f64| {
            move |m: &mut Planar| {
                m.cov.f = SMatrix::zeros();
                m.cov.f[(0, 0)] = v;
            }
        };
        assert_eq!(at(&single(bound)), Ok(()));
        assert_eq!(at(&single(bound * (1.0 + 1e-9))), Ok(()));
        refused(&single(bound * (1.0 + 3e-9)), "anti-windup");
        // F, A and A + N B positive semi-definite (the eigenvalues of Sigma_theta).
        refused(&|m| m.cov.f[(1, 1)] = -1e-3, "F is not");
        refused(&|m| m.cov.a[(1, 1)] = -1e-3, "Sigma_theta is not");
        // A PSD but A + N B not: -0.01 on the diagonal (A + B / N and A - N B would pass).
        refused(&|m| m.cov.b[(1, 1)] = -0.005, "Sigma_theta is not");
        // ... and with A_11 = 0, where A (N B) = 0 would pass.
        refused(
            &|m| {
                m.cov.a[(1, 1)] = 0.0;
                m.cov.b[(1, 1)] = -0.005;
            },
            "Sigma_theta is not",
        );

        // Known features (interactive uncertainty: the intrinsic block is known) carry no
        // statistics, in F, in A or in B.
        let interactive = EstimatorConfig {
            uncertainty: Uncertainty::Interactive,
            ..est()
        };
        let fresh = Planar::new(&interactive, &HumanParams::default(), 0.1).unwrap();
        assert_eq!(fresh.check_restored(&fresh, 10.0, 5.0), Ok(()));
        for which in 0..3 {
            let mut m = fresh.clone();
            let c = &mut m.cov;
            [&mut c.f, &mut c.a, &mut c.b][which][(2, 2)] = 0.01;
            let e = refusal(&m, &fresh);
            assert!(e.contains("known feature 2"), "{which}: {e}");
        }
    }

    /// A restored network model: the same network, a consistent window of the same shape.
    #[test]
    fn a_restored_network_model_needs_the_agents_network_and_window_shape() {
        let fresh = network();
        let mut stepped = fresh.clone();
        let goal = Vector2::new(1.0, 0.0);
        stepped.regressor(&Vector4::new(0.0, 0.0, 0.3, 0.0), &Vector4::zeros(), &goal);
        assert_eq!(stepped.check_restored(&fresh, 1e6, 1e6), Ok(()));
        let edit = |f: &dyn Fn(&mut NetworkFeatures)| {
            let mut m = stepped.clone();
            if let FeatureMap::Network(net) = &mut m.features {
                f(net);
            }
            m.check_restored(&fresh, 1e6, 1e6).unwrap_err()
        };
        let w = default_weights().unwrap();
        let mut other = w.clone();
        other.layers[1].bias[0] += 1.0;
        let other = other.network();
        assert!(edit(&|n| n.mlp = other.clone()).contains("network differs"));
        let nan = [f64::NAN, 0.0, 0.0, 0.0];
        let window = "input window is inconsistent";
        assert!(edit(&|n| n.history.push(&nan, &[0.0; 4], &[0.0; 2])).contains(window));
        assert!(edit(&|n| n.history = History::new(3, w.history)).contains(window));
        assert!(edit(&|n| n.history = History::new(2, w.history + 1)).contains(window));
        let mut analytic = stepped.clone();
        analytic.features = FeatureMap::Analytic;
        let e = analytic.check_restored(&fresh, 1e6, 1e6).unwrap_err();
        assert!(e.contains("feature source"), "{e}");
    }

    #[test]
    fn finiteness_covers_theta_and_the_statistics() {
        let m = scaled_planar();
        assert!(m.is_finite());
        let mut bad = m.clone();
        bad.theta[(3, 7)] = f64::NAN;
        assert!(!bad.is_finite());
        let mut bad = m.clone();
        bad.cov.b[(0, 1)] = f64::INFINITY;
        assert!(!bad.is_finite());
    }

    /// What `save_into` saved, `restore` puts back: theta, the statistics and the window.
    #[test]
    fn restore_undoes_a_step_exactly() {
        let mut m = network();
        let (xh, xr, goal) = (
            Vector4::new(0.0, 0.0, 0.3, 0.0),
            Vector4::zeros(),
            Vector2::new(1.0, 0.0),
        );
        let phi = m.regressor(&xh, &xr, &goal);
        let mut backup = m.backup();
        m.update(&phi, &xh, &Vector4::new(0.03, 0.0, 0.3, 0.0));
        m.regressor(&xh, &xr, &goal);
        m.save_into(&mut backup);
        let saved = m.clone();
        let x2 = Vector4::new(0.03, 0.01, 0.3, 0.1);
        let phi2 = m.regressor(&x2, &xr, &goal);
        m.update(&phi2, &x2, &Vector4::new(0.06, 0.02, 0.3, 0.1));
        assert!(m != saved && m.theta != saved.theta && m.cov != saved.cov);
        m.restore(&backup);
        assert!(m == saved);
    }

    /// psd by hand: symmetric and no eigenvalue below -1e-8 max|m_ij|.
    #[test]
    fn psd_means_symmetric_with_no_eigenvalue_below_the_rounding_tolerance() {
        use nalgebra::Matrix2;
        assert!(psd(&Matrix2::new(2.0, 1.0, 1.0, 2.0)));
        assert!(psd(&Matrix2::new(1.0, 1.0, 1.0, 1.0)), "singular PSD");
        assert!(psd(&Matrix2::<f64>::zeros()));
        assert!(!psd(&Matrix2::new(1.0, 0.0, 0.0, -0.5)));
        // The eigenvalues of the lower triangle are fine, the matrix is not symmetric.
        assert!(!psd(&Matrix2::new(2.0, 1.5, 0.0, 2.0)));
        // The tolerance is relative: -1e-7 passes next to 100 (tol 1e-6), not next to 1.
        assert!(psd(&Matrix2::new(100.0, 0.0, 0.0, -1e-7)));
        assert!(!psd(&Matrix2::new(1.0, 0.0, 0.0, -1e-7)));
    }
}
