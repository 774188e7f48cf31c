//! The paper's experiment grid (Section VII): uncertainty x strategy x safety over seeded
//! episodes, and the influence study (Section IX): gamma in {30, 70} under interactive
//! uncertainty, with the influence map.

use crate::agent::{PlanarAgent, PlanarMlpAgent};
use crate::config::{Config, HumanModelKind, HumanParams, Strategy, Uncertainty};
use crate::error::{Error, Result};
use crate::estimate::HumanModel;
use crate::files::configured_weights;
use crate::lab::episode::{run_episode, EpisodeLog};
use crate::lab::heldout::HeldOutSet;
use crate::lab::metrics::{influence, mean, per_step, sd};
use crate::lab::scene::{Scene, SceneSettings};
use crate::nn::{MlpWeights, LAST_HIDDEN};
use rand::SeedableRng;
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
    /// Agent configuration the runs start from (uncertainty, strategy, safety, gamma vary);
    /// by default the paper's algorithm (`Config::paper()`).
    pub base: Config,
    /// The simulated person's gains (gamma is set per run); `None`: the robot's nominal model
    /// `base.human`, so that the known blocks of theta are exact as in the paper.
    #[serde(default)]
    pub person: Option<HumanParams>,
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

impl Default for ExperimentSettings {
    fn default() -> Self {
        ExperimentSettings {
            seed: 1,
            episodes: 10,
            steps: 100,
            scene: SceneSettings::default(),
            heldout_rollouts: 5,
            heldout_steps: 100,
            gamma: 30.0,
            influence_gammas: vec![30.0, 70.0],
            base: Config::paper(),
            person: None,
            network: true,
            threads: default_threads(),
        }
    }
}

/// One run of the grid.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunSpec {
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
}

/// One influence map: how far the person moves at the next step for each robot position.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct InfluenceMap {
    /// gamma.
    pub gamma: f64,
    /// Half-width of the square around the person (m).
    pub extent: f64,
    /// values[row][col], row 0 at y = -extent.
    pub values: Vec<Vec<f64>>,
}

/// The whole reproduction.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Crate version that produced it.
    pub version: String,
    /// Settings used.
    pub settings: ExperimentSettings,
    /// Every run.
    pub runs: Vec<RunSummary>,
    /// Influence maps, one per gamma.
    pub influence: Vec<InfluenceMap>,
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

/// The runs of the grid followed by the extra gamma values of the influence study.
pub fn run_specs(s: &ExperimentSettings) -> Vec<(RunSpec, &'static str)> {
    let mut specs = Vec::new();
    for &uncertainty in &UNCERTAINTIES {
        for &strategy in &STRATEGIES {
            for safety in [true, false] {
                specs.push((
                    RunSpec {
                        model: HumanModelKind::Linear,
                        uncertainty,
                        strategy,
                        safety,
                        gamma: s.gamma,
                    },
                    "grid",
                ));
            }
        }
    }
    for &gamma in s.influence_gammas.iter().filter(|g| **g != s.gamma) {
        for &strategy in &STRATEGIES {
            for safety in [true, false] {
                specs.push((
                    RunSpec {
                        model: HumanModelKind::Linear,
                        uncertainty: Uncertainty::Interactive,
                        strategy,
                        safety,
                        gamma,
                    },
                    "influence",
                ));
            }
        }
    }
    if s.network {
        for &strategy in &STRATEGIES {
            for safety in [true, false] {
                specs.push((
                    RunSpec {
                        model: HumanModelKind::Mlp,
                        uncertainty: Uncertainty::Full,
                        strategy,
                        safety,
                        gamma: s.gamma,
                    },
                    "network",
                ));
            }
        }
    }
    specs
}

impl ExperimentSettings {
    /// The simulated person with influence `gamma`.
    pub fn person_with(&self, gamma: f64) -> HumanParams {
        let mut p = self
            .person
            .clone()
            .unwrap_or_else(|| self.base.human.clone());
        p.gamma = gamma;
        p
    }
}

fn config_for(s: &ExperimentSettings, spec: &RunSpec) -> Config {
    let mut c = s.base.clone();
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
pub enum HeldOut {
    /// Analytic features.
    Linear(HeldOutSet<2, 4, 8>),
    /// Network features.
    Network(HeldOutSet<2, 4, { LAST_HIDDEN + 1 }>),
}

/// Everything the runs share: held-out sets per (model, gamma) and the network's weights.
pub struct Shared {
    heldouts: Vec<(HumanModelKind, f64, HeldOut)>,
    weights: Option<MlpWeights>,
}

impl Shared {
    /// Held-out sets for every (model, gamma) of `specs`, and the weights if a run needs them.
    pub fn new(s: &ExperimentSettings, specs: &[(RunSpec, &str)]) -> Result<Self> {
        let weights = if specs.iter().any(|(sp, _)| sp.model == HumanModelKind::Mlp) {
            Some(configured_weights(&s.base)?)
        } else {
            None
        };
        let mut heldouts: Vec<(HumanModelKind, f64, HeldOut)> = Vec::new();
        for (spec, _) in specs {
            if heldouts
                .iter()
                .any(|(m, g, _)| *m == spec.model && *g == spec.gamma)
            {
                continue;
            }
            let mut c = s.base.clone();
            c.human.gamma = spec.gamma;
            let person = s.person_with(spec.gamma);
            let (r, n, seed) = (s.heldout_rollouts, s.heldout_steps, s.seed.wrapping_add(77));
            let set = match (spec.model, &weights) {
                (HumanModelKind::Mlp, Some(w)) => {
                    let model = HumanModel::network(w, &c.estimator, &c.network)?;
                    HeldOut::Network(HeldOutSet::generate(
                        &c, &person, &s.scene, r, n, seed, &model,
                    ))
                }
                _ => {
                    let model = HumanModel::new(&c.estimator, &c.human, c.dt)?;
                    HeldOut::Linear(HeldOutSet::generate(
                        &c, &person, &s.scene, r, n, seed, &model,
                    ))
                }
            };
            heldouts.push((spec.model, spec.gamma, set));
        }
        Ok(Shared { heldouts, weights })
    }

    fn heldout(&self, spec: &RunSpec) -> &HeldOut {
        &self
            .heldouts
            .iter()
            .find(|(m, g, _)| *m == spec.model && *g == spec.gamma)
            .expect("a held-out set per (model, gamma) of the specs")
            .2
    }
}

/// Runs every episode of one spec. Episode i uses the same scene and noise in every run.
pub fn run_one(s: &ExperimentSettings, spec: &RunSpec, shared: &Shared) -> Result<RunResult> {
    let mut logs = Vec::with_capacity(s.episodes);
    let person = s.person_with(spec.gamma);
    for i in 0..s.episodes {
        let mut c = config_for(s, spec);
        c.seed = s.seed.wrapping_mul(1_000_003).wrapping_add(i as u64);
        let mut scene_rng = ChaCha8Rng::seed_from_u64(s.seed.wrapping_add(1000 + i as u64));
        let scene = Scene::<2, 4>::draw(&s.scene, &mut scene_rng);
        let noise_seed = s.seed.wrapping_add(2000 + i as u64);
        let log = match shared.heldout(spec) {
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
    let d_min = s.base.safety.d_min;
    let all_d: Vec<f64> = logs
        .iter()
        .flat_map(|l| l.distance.iter().copied())
        .collect();
    RunSummary {
        model: match r.spec.model {
            HumanModelKind::Linear => "linear".into(),
            HumanModelKind::Mlp => "mlp".into(),
        },
        uncertainty: r.spec.uncertainty,
        strategy: r.spec.strategy,
        safety: r.spec.safety,
        gamma: r.spec.gamma,
        study: study.into(),
        interventions_mean: mean(&totals),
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
    gamma: f64,
    extent: f64,
    cells: usize,
) -> InfluenceMap {
    let person = s.person_with(gamma);
    let dt = s.base.dt;
    let at = |i: usize| -extent + (i as f64 + 0.5) * 2.0 * extent / cells as f64;
    let values = (0..cells)
        .map(|r| {
            (0..cells)
                .map(|k| influence(&person, dt, [at(k), at(r)]))
                .collect()
        })
        .collect();
    InfluenceMap {
        gamma,
        extent,
        values,
    }
}

/// Runs everything; `progress(done, total, label)` is called after each run.
pub fn reproduce(
    s: &ExperimentSettings,
    progress: &(dyn Fn(usize, usize, &str) + Sync),
) -> Result<(Summary, Vec<RunResult>)> {
    s.base.validate()?;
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
                    "{} {} {} safety={} gamma={}",
                    spec.model.name(),
                    spec.uncertainty.name(),
                    spec.strategy.name(),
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
    let influence = s
        .influence_gammas
        .iter()
        .map(|&g| influence_map(s, g, 6.0, 41))
        .collect();
    let summary = Summary {
        version: env!("CARGO_PKG_VERSION").into(),
        settings: s.clone(),
        runs,
        influence,
    };
    Ok((summary, results))
}
