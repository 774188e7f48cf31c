//! The paper's experiment grid (Section VII): uncertainty x strategy x safety over seeded
//! episodes, and the influence study (Section IX): gamma in {30, 70} under interactive
//! uncertainty, with the influence map; in three regimes of constants (`Regime`), with the
//! exploring strategies under both objectives (the paper's J and the information gain), and
//! the paper's claims checked with paired comparisons (`claims`).
//!
//! Episode i draws its scene, the person's noise and the agent's seed from
//! `episode_seed(seed, i)` (a hash of the pair: no two seeds share a scene), and every run of a
//! regime uses the same episodes, so any two runs compare pair by pair.

use crate::agent::{PlanarAgent, PlanarMlpAgent};
use crate::config::{Config, HumanModelKind, HumanParams, Objective, Strategy, Uncertainty};
use crate::error::{Error, Result};
use crate::estimate::HumanModel;
use crate::files::configured_weights;
use crate::lab::episode::{run_episode, EpisodeLog};
use crate::lab::heldout::HeldOutSet;
use crate::lab::metrics::{influence, mean, per_step, sd};
use crate::lab::scene::{Scene, SceneSettings};
use crate::nn::{MlpWeights, LAST_HIDDEN};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// What `reproduce` runs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ExperimentSettings {
    /// Master seed: scenes, noise and agent seeds derive from it.
    pub seed: u64,
    /// Initial conditions per run.
    pub episodes: usize,
    /// Steps per episode.
    pub steps: usize,
    /// Scene drawing.
    pub scene: SceneSettings,
    /// Held-out rollouts (goal-directed, other initial conditions).
    pub heldout_rollouts: usize,
    /// Steps per held-out rollout.
    pub heldout_steps: usize,
    /// gamma of the main grid.
    pub gamma: f64,
    /// gamma values of the influence study.
    pub influence_gammas: Vec<f64>,
    /// The regimes of constants, each a base configuration of the paper's algorithm
    /// (uncertainty, strategy, objective, safety, gamma vary per run).
    pub regimes: Vec<Regime>,
    /// The simulated person's gains (gamma is set per run); `None`: the robot's nominal model
    /// (each regime's `base.human`), so that the known blocks of theta are exact as in the paper.
    #[serde(default)]
    pub person: Option<HumanParams>,
    /// Objectives of the exploring strategies: the paper's `sigma_norm` first.
    pub objectives: Vec<Objective>,
    /// Also run the network human model (paper Section VIII: full uncertainty, every strategy,
    /// safety on and off; weights from `base.network.weights` or the built-in ones).
    pub network: bool,
    /// Worker threads (results do not depend on it, so it is not written to summary.json).
    #[serde(skip, default = "default_threads")]
    pub threads: usize,
}

fn default_threads() -> usize {
    std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1)
        .min(8)
}

/// A set of constants the experiments run under, named, with its base configuration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Regime {
    /// Name (`default`, `noise_dominated`, `paper`, or the configuration file's).
    pub name: String,
    /// The paper's algorithm with these constants.
    pub base: Config,
}

impl Regime {
    /// Our calibrated constants: W = 1e-4 I matches the simulated person's noise.
    pub fn default_regime() -> Regime {
        Regime {
            name: "default".into(),
            base: Config::paper(),
        }
    }

    /// The robot assumes much more noise than the person has (W = 0.05 I, as
    /// configs/noise_dominated.toml): more excitation raises J.
    pub fn noise_dominated() -> Regime {
        let mut base = Config::paper();
        base.estimator.w_var = 0.05;
        Regime {
            name: "noise_dominated".into(),
            base,
        }
    }

    /// As close to the paper and its precursor code as the model allows: t_s = 0.05,
    /// k_phi = 2, K = [1.5, 1.7], forgetting 0.997, F(0) = I, Sigma_theta(0) = 0.01 I,
    /// d_theta = 1e-3, no speed limit and no discrete guard (the paper's rule); the person
    /// keeps our walking gains (the precursor's ran at up to 7 m/s).
    pub fn paper() -> Regime {
        let mut base = Config::paper();
        base.dt = 0.05;
        base.safety.k_phi = 2.0;
        base.safety.discrete_guard = false;
        base.robot.k_p = 1.5;
        base.robot.k_v = 1.7;
        base.robot.v_max = 1e3;
        base.estimator.forgetting = 0.997;
        base.estimator.f0 = 1.0;
        base.estimator.sigma0 = 0.01;
        base.estimator.d_theta = 1e-3;
        Regime {
            name: "paper".into(),
            base,
        }
    }

    /// Which way more excitation moves the paper's J at the start, for one feature direction:
    /// dSigma'/dx has the sign of F W - 2 lambda Sigma_theta (docs/reproduce.md).
    pub fn j_regime(&self) -> &'static str {
        let e = &self.base.estimator;
        if e.f0 * e.w_var < 2.0 * e.forgetting * e.sigma0 {
            "excitation_lowers_j"
        } else {
            "excitation_raises_j"
        }
    }
}

impl Default for ExperimentSettings {
    fn default() -> Self {
        ExperimentSettings {
            seed: 1,
            episodes: 100,
            steps: 100,
            scene: SceneSettings::default(),
            heldout_rollouts: 5,
            heldout_steps: 100,
            gamma: 30.0,
            influence_gammas: vec![30.0, 70.0],
            regimes: vec![
                Regime::default_regime(),
                Regime::noise_dominated(),
                Regime::paper(),
            ],
            person: None,
            objectives: vec![
                Objective::SigmaNorm,
                Objective::InformationGain,
                Objective::PredictiveVariance,
            ],
            network: true,
            threads: default_threads(),
        }
    }
}

/// The seed of episode `episode` of a reproduction seeded `seed`: a hash of the pair
/// (ChaCha8 keyed with both, as `long_run::episode_rng`), so that the episodes of two seeds
/// share no scene.
pub fn episode_seed(seed: u64, episode: usize) -> u64 {
    use rand::Rng;
    crate::lab::long_run::episode_rng(seed, episode as u64).random()
}

/// One run of the grid.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunSpec {
    /// Index of the regime in `ExperimentSettings::regimes`.
    pub regime: usize,
    /// The exploring strategies' objective (`sigma_norm` for the others).
    pub objective: Objective,
    /// The robot's model of the person.
    pub model: HumanModelKind,
    /// Which blocks are estimated.
    pub uncertainty: Uncertainty,
    /// Reference strategy.
    pub strategy: Strategy,
    /// Monitor on or off.
    pub safety: bool,
    /// The person's gamma (truth and nominal).
    pub gamma: f64,
}

/// Aggregates of one run over its episodes (names fixed: other tools read them).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunSummary {
    /// The regime's name.
    pub regime: String,
    /// The exploring strategies' objective.
    pub objective: Objective,
    /// "linear".
    pub model: String,
    /// Uncertainty type.
    pub uncertainty: Uncertainty,
    /// Strategy.
    pub strategy: Strategy,
    /// Safety monitor on.
    pub safety: bool,
    /// gamma.
    pub gamma: f64,
    /// "grid" or "influence".
    pub study: String,
    /// Interventions per episode, mean.
    pub interventions_mean: f64,
    /// Interventions per episode, sample SD.
    pub interventions_sd: f64,
    /// Per-step mean runtime error.
    pub runtime_error: Vec<f64>,
    /// Its standard error.
    pub runtime_error_se: Vec<f64>,
    /// Per-step mean held-out error.
    pub heldout_error: Vec<f64>,
    /// Its standard error.
    pub heldout_error_se: Vec<f64>,
    /// Per-step mean reachable-set size.
    pub reachable_set: Vec<f64>,
    /// Its standard error.
    pub reachable_set_se: Vec<f64>,
    /// Per-step mean cumulative interventions.
    pub interventions_cumulative: Vec<f64>,
    /// Smallest robot-human distance over all episodes.
    pub min_distance: f64,
    /// Steps with distance < d_min, all episodes together.
    pub collision_steps: u64,
    /// Steps where the monitor had no feasible control, all episodes together.
    pub infeasible_steps: u64,
    /// Mean robot-human distance over all steps and episodes.
    pub mean_distance: f64,
    /// Held-out error averaged over the last 10 steps.
    pub final_heldout_error: f64,
    /// Runtime error averaged over the last 10 steps.
    pub final_runtime_error: f64,
    /// Per episode (in episode order, the same scenes in every run of the regime): the
    /// held-out error averaged over the last 10 steps.
    pub episode_final_heldout_error: Vec<f64>,
    /// Per episode: the interventions.
    pub episode_interventions: Vec<u64>,
    /// Per episode: the smallest distance.
    pub episode_min_distance: Vec<f64>,
    /// Robot goals reached per episode, mean (the robot's goal is redrawn when reached): the
    /// task cost of exploring in these episodes. Absent from summaries written before it.
    #[serde(default)]
    pub goals_mean: f64,
}

/// One influence map: how far the person moves at the next step for each robot position.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct InfluenceMap {
    /// The regime's name.
    pub regime: String,
    /// gamma.
    pub gamma: f64,
    /// Half-width of the square around the person (m).
    pub extent: f64,
    /// `values[row][col]`, row 0 at y = -extent.
    pub values: Vec<Vec<f64>>,
}

/// A regime as summary.json describes it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RegimeSummary {
    /// Name.
    pub name: String,
    /// Which way more excitation moves the paper's J at the start (`Regime::j_regime`).
    pub j_regime: String,
    /// F(0) W, against
    pub f0_w: f64,
    /// 2 lambda Sigma_theta(0).
    pub two_lambda_sigma0: f64,
    /// Whether the network model ran (it was trained at t_s = 0.1 s).
    pub network: bool,
}

/// The whole reproduction.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Crate version that produced it.
    pub version: String,
    /// Settings used.
    pub settings: ExperimentSettings,
    /// The regimes, in the order of `settings.regimes`.
    pub regimes: Vec<RegimeSummary>,
    /// The seed of each episode (`episode_seed(settings.seed, i)`).
    pub episode_seeds: Vec<u64>,
    /// Every run.
    pub runs: Vec<RunSummary>,
    /// Influence maps, one per regime and gamma.
    pub influence: Vec<InfluenceMap>,
    /// The paper's claims, checked (`claims::check`).
    pub claims: Vec<crate::lab::stats::Claim>,
}

/// Which run of a summary: the fields that tell runs apart (the claims and the report look
/// runs up by it).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunKey<'a> {
    /// The regime's name.
    pub regime: &'a str,
    /// `RunSummary::model` ("linear" or "mlp").
    pub model: &'a str,
    /// Uncertainty type.
    pub uncertainty: Uncertainty,
    /// Strategy.
    pub strategy: Strategy,
    /// The exploring strategies' objective.
    pub objective: Objective,
    /// Safety monitor on.
    pub safety: bool,
    /// gamma.
    pub gamma: f64,
}

impl Summary {
    /// The run `key` names, if the summary has it.
    pub fn run(&self, key: &RunKey) -> Option<&RunSummary> {
        self.runs.iter().find(|r| {
            r.regime == key.regime
                && r.model == key.model
                && r.uncertainty == key.uncertainty
                && r.strategy == key.strategy
                && r.objective == key.objective
                && r.safety == key.safety
                && r.gamma == key.gamma
        })
    }
}

/// A run with its raw episode logs (for figures).
#[derive(Clone, Debug)]
pub struct RunResult {
    /// What ran.
    pub spec: RunSpec,
    /// One log per episode.
    pub logs: Vec<EpisodeLog>,
}

/// Strategies in report order.
pub const STRATEGIES: [Strategy; 3] = [
    Strategy::RiskNeutral,
    Strategy::RiskSeeking,
    Strategy::RiskAverse,
];
/// Uncertainty types in report order.
pub const UNCERTAINTIES: [Uncertainty; 3] = [
    Uncertainty::Intrinsic,
    Uncertainty::Interactive,
    Uncertainty::Full,
];

/// Whether the network model runs in `regime` (it was trained at t_s = 0.1 s).
fn network_runs(s: &ExperimentSettings, regime: &Regime) -> bool {
    s.network && (regime.base.dt - 0.1).abs() < 1e-12
}

/// Per regime: the runs of the grid (the exploring strategies once per objective), then the
/// extra gamma values of the influence study, then the network model.
pub fn run_specs(s: &ExperimentSettings) -> Vec<(RunSpec, &'static str)> {
    let mut specs = Vec::new();
    let objectives = |st: Strategy| -> Vec<Objective> {
        match st {
            Strategy::RiskSeeking | Strategy::RiskAverse => s.objectives.clone(),
            _ => vec![Objective::SigmaNorm],
        }
    };
    for (regime, r) in s.regimes.iter().enumerate() {
        let mut push = |spec: RunSpec, study: &'static str| specs.push((spec, study));
        for &uncertainty in &UNCERTAINTIES {
            for &strategy in &STRATEGIES {
                for objective in objectives(strategy) {
                    for safety in [true, false] {
                        push(
                            RunSpec {
                                regime,
                                objective,
                                model: HumanModelKind::Linear,
                                uncertainty,
                                strategy,
                                safety,
                                gamma: s.gamma,
                            },
                            "grid",
                        );
                    }
                }
            }
        }
        for &gamma in s.influence_gammas.iter().filter(|g| **g != s.gamma) {
            for &strategy in &STRATEGIES {
                for safety in [true, false] {
                    push(
                        RunSpec {
                            regime,
                            objective: Objective::SigmaNorm,
                            model: HumanModelKind::Linear,
                            uncertainty: Uncertainty::Interactive,
                            strategy,
                            safety,
                            gamma,
                        },
                        "influence",
                    );
                }
            }
        }
        if network_runs(s, r) {
            for &strategy in &STRATEGIES {
                for safety in [true, false] {
                    push(
                        RunSpec {
                            regime,
                            objective: Objective::SigmaNorm,
                            model: HumanModelKind::Mlp,
                            uncertainty: Uncertainty::Full,
                            strategy,
                            safety,
                            gamma: s.gamma,
                        },
                        "network",
                    );
                }
            }
        }
    }
    specs
}

impl ExperimentSettings {
    /// The simulated person of regime `regime` with influence `gamma`.
    pub fn person_with(&self, regime: usize, gamma: f64) -> HumanParams {
        let mut p = self
            .person
            .clone()
            .unwrap_or_else(|| self.regimes[regime].base.human.clone());
        p.gamma = gamma;
        p
    }

    /// The regime called `name`.
    pub fn regime(&self, name: &str) -> Option<(usize, &Regime)> {
        self.regimes
            .iter()
            .enumerate()
            .find(|(_, r)| r.name == name)
    }
}

fn config_for(s: &ExperimentSettings, spec: &RunSpec) -> Config {
    let mut c = s.regimes[spec.regime].base.clone();
    c.explore.objective = spec.objective;
    c.dim = 2;
    c.humans = 1;
    c.estimator.uncertainty = spec.uncertainty;
    c.explore.strategy = spec.strategy;
    c.safety.enabled = spec.safety;
    c.human.gamma = spec.gamma;
    c.model = spec.model;
    c
}

/// The held-out set a run is measured on (its regressors depend on the model).
#[derive(Debug, PartialEq)]
pub enum HeldOut {
    /// Analytic features.
    Linear(HeldOutSet<2, 4, 8>),
    /// Network features.
    Network(HeldOutSet<2, 4, { LAST_HIDDEN + 1 }>),
}

/// Everything the runs share: the network's weights.
pub struct Shared {
    weights: Option<MlpWeights>,
}

impl Shared {
    /// The weights if a run of `specs` needs them.
    pub fn new(s: &ExperimentSettings, specs: &[(RunSpec, &str)]) -> Result<Self> {
        let weights = match specs.iter().find(|(sp, _)| sp.model == HumanModelKind::Mlp) {
            Some((sp, _)) => Some(configured_weights(&s.regimes[sp.regime].base)?),
            None => None,
        };
        Ok(Shared { weights })
    }
}

/// The seed of episode `i`'s held-out rollouts (every run of the episode meets the same ones).
fn heldout_seed(s: &ExperimentSettings, i: usize) -> u64 {
    episode_seed(s.seed, i).wrapping_add(77)
}

/// The held-out set of one episode of `spec`: `heldout_rollouts` rollouts of the person of its
/// regime and gamma from `seed`, with the regressors of its model. Drawn per episode (from the
/// episode's seed, so every run of the episode meets the same set): with one set for all the
/// episodes of a seed set, the paired comparisons were conditional on those few rollouts, and
/// verdicts that held on one seed set were contradicted on another (the set's own variation,
/// which no within-set test sees).
fn heldout_set(
    s: &ExperimentSettings,
    spec: &RunSpec,
    weights: Option<&MlpWeights>,
    seed: u64,
) -> Result<HeldOut> {
    let mut c = s.regimes[spec.regime].base.clone();
    c.human.gamma = spec.gamma;
    let person = s.person_with(spec.regime, spec.gamma);
    let (r, n) = (s.heldout_rollouts, s.heldout_steps);
    Ok(match (spec.model, weights) {
        (HumanModelKind::Mlp, Some(w)) => {
            let model = HumanModel::network(w, &c.estimator, &c.network)?;
            HeldOut::Network(HeldOutSet::generate(
                &c, &person, &s.scene, r, n, seed, &model,
            ))
        }
        (HumanModelKind::Mlp, None) => return Err(Error::Weights("no weights loaded".into())),
        _ => {
            let model = HumanModel::new(&c.estimator, &c.human, c.dt)?;
            HeldOut::Linear(HeldOutSet::generate(
                &c, &person, &s.scene, r, n, seed, &model,
            ))
        }
    })
}

/// Runs every episode of one spec. Episode i uses the same scene and noise in every run.
pub fn run_one(s: &ExperimentSettings, spec: &RunSpec, shared: &Shared) -> Result<RunResult> {
    let mut logs = Vec::with_capacity(s.episodes);
    let person = s.person_with(spec.regime, spec.gamma);
    for i in 0..s.episodes {
        // Everything of episode i from its own seed: the same scene in every run.
        let mut rng = ChaCha8Rng::seed_from_u64(episode_seed(s.seed, i));
        let mut c = config_for(s, spec);
        c.seed = rng.random();
        let noise_seed: u64 = rng.random();
        let scene = Scene::<2, 4>::draw(&s.scene, &mut rng);
        let heldout = heldout_set(s, spec, shared.weights.as_ref(), heldout_seed(s, i))?;
        let log = match &heldout {
            HeldOut::Network(h) => {
                let w = shared
                    .weights
                    .as_ref()
                    .ok_or_else(|| Error::Weights("no weights loaded".into()))?;
                let agent = PlanarMlpAgent::with_network(c, w)?;
                run_episode(
                    agent,
                    &person,
                    &scene,
                    &s.scene,
                    s.steps,
                    noise_seed,
                    Some(h),
                )?
            }
            HeldOut::Linear(h) => {
                let agent = PlanarAgent::new(c)?;
                run_episode(
                    agent,
                    &person,
                    &scene,
                    &s.scene,
                    s.steps,
                    noise_seed,
                    Some(h),
                )?
            }
        };
        logs.push(log);
    }
    Ok(RunResult { spec: *spec, logs })
}

fn tail_mean(x: &[f64], n: usize) -> f64 {
    mean(&x[x.len().saturating_sub(n)..])
}

/// Aggregates a run.
pub fn summarize(s: &ExperimentSettings, r: &RunResult, study: &str) -> RunSummary {
    let logs = &r.logs;
    let col = |f: &dyn Fn(&EpisodeLog) -> Vec<f64>| logs.iter().map(f).collect::<Vec<_>>();
    let (runtime_error, runtime_error_se) = per_step(&col(&|l| l.runtime_error.clone()));
    let (heldout_error, heldout_error_se) = per_step(&col(&|l| l.heldout_error.clone()));
    let (reachable_set, reachable_set_se) = per_step(&col(&|l| l.reachable_set.clone()));
    let (interventions_cumulative, _) = per_step(&col(&|l| {
        l.interventions.iter().map(|v| *v as f64).collect()
    }));
    let totals: Vec<f64> = logs
        .iter()
        .map(|l| l.interventions.last().copied().unwrap_or(0) as f64)
        .collect();
    let d_min = s.regimes[r.spec.regime].base.safety.d_min;
    let all_d: Vec<f64> = logs
        .iter()
        .flat_map(|l| l.distance.iter().copied())
        .collect();
    RunSummary {
        regime: s.regimes[r.spec.regime].name.clone(),
        objective: r.spec.objective,
        episode_final_heldout_error: logs
            .iter()
            .map(|l| tail_mean(&l.heldout_error, 10))
            .collect(),
        episode_interventions: logs
            .iter()
            .map(|l| l.interventions.last().copied().unwrap_or(0))
            .collect(),
        episode_min_distance: logs
            .iter()
            .map(|l| l.distance.iter().copied().fold(f64::INFINITY, f64::min))
            .collect(),
        model: r.spec.model.name().into(),
        uncertainty: r.spec.uncertainty,
        strategy: r.spec.strategy,
        safety: r.spec.safety,
        gamma: r.spec.gamma,
        study: study.into(),
        interventions_mean: mean(&totals),
        goals_mean: mean(
            &logs
                .iter()
                .map(|l| l.robot_goals.len().saturating_sub(1) as f64)
                .collect::<Vec<_>>(),
        ),
        interventions_sd: sd(&totals),
        final_heldout_error: tail_mean(&heldout_error, 10),
        final_runtime_error: tail_mean(&runtime_error, 10),
        runtime_error,
        runtime_error_se,
        heldout_error,
        heldout_error_se,
        reachable_set,
        reachable_set_se,
        interventions_cumulative,
        min_distance: all_d.iter().copied().fold(f64::INFINITY, f64::min),
        collision_steps: all_d.iter().filter(|d| **d < d_min).count() as u64,
        infeasible_steps: logs.iter().map(|l| l.infeasible_steps).sum(),
        mean_distance: mean(&all_d),
    }
}

/// Influence map on a `cells` x `cells` grid over [-extent, extent]^2 around the person.
pub fn influence_map(
    s: &ExperimentSettings,
    regime: usize,
    gamma: f64,
    extent: f64,
    cells: usize,
) -> InfluenceMap {
    let person = s.person_with(regime, gamma);
    let dt = s.regimes[regime].base.dt;
    let at = |i: usize| -extent + (i as f64 + 0.5) * 2.0 * extent / cells as f64;
    let values = (0..cells)
        .map(|r| {
            (0..cells)
                .map(|k| influence(&person, dt, [at(k), at(r)]))
                .collect()
        })
        .collect();
    InfluenceMap {
        regime: s.regimes[regime].name.clone(),
        gamma,
        extent,
        values,
    }
}

/// Runs every run of the grid; `progress(done, total, label)` is called after each run. The
/// summary's `claims` are left empty (`lab::reproduction::reproduce` checks them).
pub fn run_grid(
    s: &ExperimentSettings,
    progress: &(dyn Fn(usize, usize, &str) + Sync),
) -> Result<(Summary, Vec<RunResult>)> {
    for r in &s.regimes {
        r.base
            .validate()
            .map_err(|e| Error::config(&format!("regime {}", r.name), e.to_string()))?;
    }
    let specs = run_specs(s);
    let shared = Shared::new(s, &specs)?;
    let total = specs.len();
    let done = std::sync::atomic::AtomicUsize::new(0);
    let next = std::sync::atomic::AtomicUsize::new(0);
    let slots: Vec<std::sync::Mutex<Option<Result<RunResult>>>> =
        (0..total).map(|_| std::sync::Mutex::new(None)).collect();
    std::thread::scope(|scope| {
        for _ in 0..s.threads.max(1) {
            scope.spawn(|| loop {
                let i = next.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                if i >= total {
                    break;
                }
                let (spec, _) = &specs[i];
                let r = run_one(s, spec, &shared);
                *slots[i].lock().expect("no poisoned slot") = Some(r);
                let n = done.fetch_add(1, std::sync::atomic::Ordering::SeqCst) + 1;
                let label = format!(
                    "{} {} {} {}{} safety={} gamma={}",
                    s.regimes[spec.regime].name,
                    spec.model.name(),
                    spec.uncertainty.name(),
                    spec.strategy.name(),
                    match (spec.strategy, spec.objective) {
                        (Strategy::RiskSeeking | Strategy::RiskAverse, o) => format!(" ({o})"),
                        _ => String::new(),
                    },
                    if spec.safety { "on" } else { "off" },
                    spec.gamma
                );
                progress(n, total, &label);
            });
        }
    });
    let mut results = Vec::with_capacity(total);
    let mut runs = Vec::with_capacity(total);
    for (slot, (_, study)) in slots.into_iter().zip(&specs) {
        let r = slot
            .into_inner()
            .expect("no poisoned slot")
            .expect("every run ran")?;
        runs.push(summarize(s, &r, study));
        results.push(r);
    }
    let influence = (0..s.regimes.len())
        .flat_map(|r| {
            s.influence_gammas
                .iter()
                .map(move |&g| influence_map(s, r, g, 6.0, 41))
        })
        .collect();
    let regimes = s
        .regimes
        .iter()
        .map(|r| RegimeSummary {
            name: r.name.clone(),
            j_regime: r.j_regime().into(),
            f0_w: r.base.estimator.f0 * r.base.estimator.w_var,
            two_lambda_sigma0: 2.0 * r.base.estimator.forgetting * r.base.estimator.sigma0,
            network: network_runs(s, r),
        })
        .collect();
    let summary = Summary {
        version: env!("CARGO_PKG_VERSION").into(),
        settings: s.clone(),
        regimes,
        episode_seeds: (0..s.episodes).map(|i| episode_seed(s.seed, i)).collect(),
        runs,
        influence,
        claims: Vec::new(),
    };
    Ok((summary, results))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every run of an episode is measured on the same held-out rollouts (the pairing), and
    /// another episode on other ones (the pairs are independent replicates).
    #[test]
    fn each_episode_has_its_own_held_out_set_and_its_runs_share_it() {
        let s = ExperimentSettings::default();
        let spec = |strategy| RunSpec {
            regime: 0,
            objective: Objective::SigmaNorm,
            model: HumanModelKind::Linear,
            uncertainty: Uncertainty::Full,
            strategy,
            safety: true,
            gamma: s.gamma,
        };
        let set =
            |strategy, i| heldout_set(&s, &spec(strategy), None, heldout_seed(&s, i)).unwrap();
        assert_eq!(set(Strategy::RiskSeeking, 0), set(Strategy::RiskNeutral, 0));
        assert_ne!(set(Strategy::RiskNeutral, 0), set(Strategy::RiskNeutral, 1));
    }
}
