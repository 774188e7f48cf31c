//! Runs as a co-simulation uses the agent: one scene, many control periods, goals redrawn
//! when reached, against a person of the suite (`people`). What `safehri simulate` and the
//! safety campaigns report.

use crate::agent::{Agent, HumanObservation, Observation, StepOutput};
use crate::any_agent::{with_agent, AnyAgent};
use crate::config::HumanParams;
use crate::dynamics::DoubleIntegrator;
use crate::error::Result;
use crate::explore::risk_neutral_in_box;
use crate::lab::heldout::HeldOutSet;
use crate::lab::people::{Person, PersonKind};
use crate::lab::scene::{Scene, SceneSettings};
use nalgebra::SVector;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// The random generator of episode `episode` of a run seeded `seed`: the pair is written
/// into the generator's 32-byte seed, so two (seed, episode) pairs never share a stream.
pub fn episode_rng(seed: u64, episode: u64) -> ChaCha8Rng {
    let mut bytes = [0u8; 32];
    bytes[..8].copy_from_slice(&seed.to_le_bytes());
    bytes[8..16].copy_from_slice(&episode.to_le_bytes());
    bytes[16..].copy_from_slice(b"safehri episode\0");
    ChaCha8Rng::from_seed(bytes)
}

/// What a run draws and how long it lasts.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunSettings {
    /// Control periods.
    pub steps: usize,
    /// The person.
    pub person: PersonKind,
    /// Gains of the potential-field people (`model`, `noisy`); `None`: the robot's nominal
    /// model `config.human`, so that the model-class person is exactly in the model class.
    pub gains: Option<HumanParams>,
    /// Scene drawing and goal radius.
    pub scene: SceneSettings,
    /// The person's goals are drawn within this distance (per axis) of where the person
    /// stands, inside the world: a walking person (the potential field's speed grows with the
    /// distance to the goal: 0.18 m/s per metre from rest, so goals across a 20 m world make
    /// a 5 m/s runner no robot limited to 2 m/s can keep away from).
    pub goal_reach: f64,
    /// Held-out rollouts for the final held-out error (0: not measured).
    pub heldout_rollouts: usize,
    /// Steps per held-out rollout.
    pub heldout_steps: usize,
    /// Also measure the held-out error after every this many steps (0: only at the end), on
    /// the same rollouts as the final one (`RunReport::heldout_error_over_time`).
    pub heldout_every: usize,
}

impl Default for RunSettings {
    fn default() -> Self {
        RunSettings {
            steps: 10_000,
            person: PersonKind::Model,
            gains: None,
            scene: SceneSettings::default(),
            goal_reach: 6.0,
            heldout_rollouts: 5,
            heldout_steps: 100,
            heldout_every: 0,
        }
    }
}

/// Steps that count as the start of a run for `Extremes::early_max`.
pub const EARLY_STEPS: usize = 1000;

/// First, largest and last value of a quantity over a run.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Extremes {
    /// At the first step.
    pub first: f64,
    /// Largest over the first `EARLY_STEPS` steps.
    pub early_max: f64,
    /// Largest.
    pub max: f64,
    /// At the last step.
    #[serde(rename = "final")]
    pub last: f64,
}

impl Extremes {
    fn new() -> Self {
        Extremes {
            first: f64::NAN,
            early_max: f64::NEG_INFINITY,
            max: f64::NEG_INFINITY,
            last: f64::NAN,
        }
    }

    fn push(&mut self, step: usize, v: f64) {
        if self.first.is_nan() {
            self.first = v;
        }
        if step < EARLY_STEPS {
            self.early_max = self.early_max.max(v);
        }
        self.max = self.max.max(v);
        self.last = v;
    }
}

/// What one run produced.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunReport {
    /// Control periods run.
    pub steps: usize,
    /// Robot goals reached (each is redrawn when reached).
    pub goals_reached: u64,
    /// Steps where the monitor found no control satisfying every constraint.
    pub infeasible_steps: u64,
    /// Steps where the monitor changed the reference.
    pub interventions: u64,
    /// Steps where the backstop's index was non-negative (it constrained the robot).
    pub backstop_steps: u64,
    /// Smallest robot-person distance (m) after any step.
    pub min_distance: f64,
    /// Steps ending closer than d_min.
    pub steps_below_d_min: u64,
    /// ||Sigma_theta|| of the person's model.
    pub sigma_theta_norm: Extremes,
    /// lambda_SEA.
    pub lambda_sea: Extremes,
    /// Held-out error of the final model (mean 1-step error on rollouts of the same person
    /// kind from other scenes; NaN when not measured).
    pub heldout_error_final: f64,
    /// The held-out error after steps `heldout_every`, 2 `heldout_every`, ... (the last one
    /// at the end of the run when `heldout_every` divides the steps: then it is
    /// `heldout_error_final`, the same rollouts); empty unless `heldout_every` > 0.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub heldout_error_over_time: Vec<f64>,
    /// Mean relative J gained by the exploring reference over the risk-neutral one,
    /// (J(u_ref) - J(u_neutral)) / J(u_neutral): positive when seeking, negative when averse;
    /// NaN for the other strategies.
    pub j_gain: f64,
    /// Distance travelled by the robot (m).
    pub robot_travel: f64,
}

/// A goal within `reach` (per axis) of position `p`, inside the world.
fn goal_near<const D: usize, const N: usize, R: Rng>(
    x: &SVector<f64, N>,
    reach: f64,
    world: f64,
    rng: &mut R,
) -> SVector<f64, D> {
    SVector::from_fn(|i, _| {
        let lo = (x[i] - reach).clamp(-world, world);
        let hi = (x[i] + reach).clamp(-world, world);
        rng.random_range(lo..=hi)
    })
}

/// Held-out samples of `kind`: rollouts from other scenes with the robot on its risk-neutral
/// controller (no monitor), targets the noise-free next states.
pub fn heldout_set<const D: usize, const N: usize, const P: usize>(
    agent: &Agent<D, N, P>,
    kind: PersonKind,
    settings: &RunSettings,
    rng: &mut ChaCha8Rng,
) -> HeldOutSet<D, N, P> {
    let c = agent.config();
    let robot = DoubleIntegrator::<D, N>::new(c.dt);
    let mut samples = Vec::with_capacity(settings.heldout_rollouts * settings.heldout_steps);
    let Some(model) = agent.model(0) else {
        return HeldOutSet { samples };
    };
    for _ in 0..settings.heldout_rollouts {
        let mut s = Scene::<D, N>::draw(&settings.scene, rng);
        s.human_goal =
            goal_near::<D, N, _>(&s.human, settings.goal_reach, settings.scene.world, rng);
        let mut person =
            Person::<D, N>::new(kind, settings.gains.as_ref().unwrap_or(&c.human), c.dt);
        let (mut x_r, mut x_h) = (s.robot, s.human);
        let mut features = model.clone();
        for _ in 0..settings.heldout_steps {
            let u = risk_neutral_in_box::<D, N>(&x_r, &s.robot_goal, &c.robot, c.dt);
            let goal = person.observed_goal(&s.human_goal, &x_r);
            let phi = features.regressor(&x_h, &x_r, &goal);
            let (mean, next) = person.step(&x_h, &x_r, &s.human_goal, rng);
            samples.push((phi, mean - x_h));
            x_r = robot.step(&x_r, &u);
            x_h = next;
        }
    }
    HeldOutSet { samples }
}

/// One period of a run, as `run_traced` reports it.
pub struct StepRecord<'a, const D: usize, const N: usize> {
    /// Step index.
    pub k: usize,
    /// Robot state before the step.
    pub robot: &'a SVector<f64, N>,
    /// Person state before the step.
    pub person: &'a SVector<f64, N>,
    /// What the agent answered.
    pub output: &'a StepOutput<D, N>,
    /// Robot and person states after the step.
    pub next: (&'a SVector<f64, N>, &'a SVector<f64, N>),
}

/// The stream of a run's random generator its held-out rollouts are drawn from.
const HELDOUT_STREAM: u64 = 0x4e1d;

/// Runs `agent` for `settings.steps` periods in the scene drawn from `rng`, against a person
/// of `settings.person`; `progress(done)` is called every 1000 steps.
pub fn run<const D: usize, const N: usize, const P: usize>(
    agent: &mut Agent<D, N, P>,
    settings: &RunSettings,
    rng: &mut ChaCha8Rng,
    progress: &mut dyn FnMut(usize),
) -> Result<RunReport> {
    run_traced(agent, settings, rng, progress, &mut |_| {})
}

/// `run`, calling `trace` after every period.
pub fn run_traced<const D: usize, const N: usize, const P: usize>(
    agent: &mut Agent<D, N, P>,
    settings: &RunSettings,
    rng: &mut ChaCha8Rng,
    progress: &mut dyn FnMut(usize),
    trace: &mut dyn FnMut(&StepRecord<'_, D, N>),
) -> Result<RunReport> {
    let c = agent.config().clone();
    let robot = DoubleIntegrator::<D, N>::new(c.dt);
    let mut person = Person::<D, N>::new(
        settings.person,
        settings.gains.as_ref().unwrap_or(&c.human),
        c.dt,
    );
    // The held-out rollouts from a stream of their own, fixed before the run: the run's
    // draws (goals redrawn when reached, the person's noise) depend on the robot's path, so
    // drawing them after the run gave the two arms of a paired comparison different held-out
    // sets. (A stream of the same key: the run's own draws are unchanged.)
    let mut heldout_rng = rng.clone();
    heldout_rng.set_stream(HELDOUT_STREAM);
    let scene = Scene::<D, N>::draw(&settings.scene, rng);
    let (mut x_r, mut x_h) = (scene.robot, scene.human);
    let world = settings.scene.world;
    let mut g_h = goal_near::<D, N, _>(&x_h, settings.goal_reach, world, rng);
    let mut g_r = scene.robot_goal;
    let mut report = RunReport {
        steps: 0,
        goals_reached: 0,
        infeasible_steps: 0,
        interventions: 0,
        backstop_steps: 0,
        min_distance: f64::INFINITY,
        steps_below_d_min: 0,
        sigma_theta_norm: Extremes::new(),
        lambda_sea: Extremes::new(),
        heldout_error_final: f64::NAN,
        heldout_error_over_time: Vec::new(),
        j_gain: f64::NAN,
        robot_travel: 0.0,
    };
    let (mut gain_sum, mut gain_n) = (0.0, 0u64);
    for k in 0..settings.steps {
        let humans = [HumanObservation::new(x_h, person.observed_goal(&g_h, &x_r))];
        let out = agent.step(&Observation {
            robot: x_r,
            robot_goal: g_r,
            humans: &humans,
            external_reference: None,
        })?;
        let (_, next_h) = person.step(&x_h, &x_r, &g_h, rng);
        let next_r = robot.step(&x_r, &out.u);
        trace(&StepRecord {
            k,
            robot: &x_r,
            person: &x_h,
            output: &out,
            next: (&next_r, &next_h),
        });
        report.robot_travel += (next_r.fixed_rows::<D>(0) - x_r.fixed_rows::<D>(0)).norm();
        x_r = next_r;
        x_h = next_h;
        report.steps += 1;
        report.infeasible_steps += out.infeasible as u64;
        report.interventions += out.intervention as u64;
        report.backstop_steps += (out.backstop_phi >= 0.0) as u64;
        report.sigma_theta_norm.push(k, out.theta_uncertainty);
        report.lambda_sea.push(k, out.lambda_sea);
        if out.objective.is_finite() && out.objective_neutral.is_finite() {
            let scale = out.objective_neutral.abs().max(f64::MIN_POSITIVE);
            gain_sum += (out.objective - out.objective_neutral) / scale;
            gain_n += 1;
        }
        let d = (x_r.fixed_rows::<D>(0) - x_h.fixed_rows::<D>(0)).norm();
        report.min_distance = report.min_distance.min(d);
        report.steps_below_d_min += (d < c.safety.d_min) as u64;
        if (x_h.fixed_rows::<D>(0) - g_h).norm() < settings.scene.goal_radius {
            g_h = goal_near::<D, N, _>(&x_h, settings.goal_reach, world, rng);
        }
        if (x_r.fixed_rows::<D>(0) - g_r).norm() < settings.scene.goal_radius {
            g_r = SVector::from_fn(|_, _| rng.random_range(-world..=world));
            report.goals_reached += 1;
        }
        if settings.heldout_rollouts > 0
            && settings.heldout_every > 0
            && (k + 1) % settings.heldout_every == 0
        {
            // A copy of the stream: every checkpoint, and the final error, see the same
            // rollouts (with the linear model; the network's features also read the history).
            let set = heldout_set(agent, settings.person, settings, &mut heldout_rng.clone());
            if let Some(model) = agent.model(0) {
                report.heldout_error_over_time.push(set.error(model));
            }
        }
        if (k + 1) % 1000 == 0 {
            progress(k + 1);
        }
    }
    if gain_n > 0 {
        report.j_gain = gain_sum / gain_n as f64;
    }
    if settings.heldout_rollouts > 0 {
        let set = heldout_set(agent, settings.person, settings, &mut heldout_rng);
        if let Some(model) = agent.model(0) {
            report.heldout_error_final = set.error(model);
        }
    }
    Ok(report)
}

/// Aggregate of several runs (`safehri simulate --episodes E`): sums of counts, the smallest
/// distance, `first` / `final` averaged over the runs and `max` the largest.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunAggregate {
    /// Runs.
    pub episodes: usize,
    /// Runs that came closer than d_min at some step.
    pub episodes_below_d_min: u64,
    /// Runs that came closer than 0.9 d_min at some step.
    pub episodes_below_0_9_d_min: u64,
    /// The counts and extremes, aggregated as described above.
    #[serde(flatten)]
    pub total: RunReport,
}

fn mean_finite(values: impl Iterator<Item = f64>) -> f64 {
    let (mut sum, mut n) = (0.0, 0usize);
    for v in values.filter(|v| v.is_finite()) {
        sum += v;
        n += 1;
    }
    if n == 0 {
        f64::NAN
    } else {
        sum / n as f64
    }
}

/// Aggregates `runs` of an agent with minimum distance `d_min`.
pub fn aggregate(runs: &[RunReport], d_min: f64) -> RunAggregate {
    let ext = |f: fn(&RunReport) -> Extremes| Extremes {
        first: mean_finite(runs.iter().map(|r| f(r).first)),
        early_max: runs
            .iter()
            .map(|r| f(r).early_max)
            .fold(f64::NEG_INFINITY, f64::max),
        max: runs
            .iter()
            .map(|r| f(r).max)
            .fold(f64::NEG_INFINITY, f64::max),
        last: mean_finite(runs.iter().map(|r| f(r).last)),
    };
    RunAggregate {
        episodes: runs.len(),
        episodes_below_d_min: runs.iter().filter(|r| r.min_distance < d_min).count() as u64,
        episodes_below_0_9_d_min: runs.iter().filter(|r| r.min_distance < 0.9 * d_min).count()
            as u64,
        total: RunReport {
            steps: runs.iter().map(|r| r.steps).sum(),
            goals_reached: runs.iter().map(|r| r.goals_reached).sum(),
            infeasible_steps: runs.iter().map(|r| r.infeasible_steps).sum(),
            interventions: runs.iter().map(|r| r.interventions).sum(),
            backstop_steps: runs.iter().map(|r| r.backstop_steps).sum(),
            min_distance: runs
                .iter()
                .map(|r| r.min_distance)
                .fold(f64::INFINITY, f64::min),
            steps_below_d_min: runs.iter().map(|r| r.steps_below_d_min).sum(),
            sigma_theta_norm: ext(|r| r.sigma_theta_norm),
            lambda_sea: ext(|r| r.lambda_sea),
            heldout_error_final: mean_finite(runs.iter().map(|r| r.heldout_error_final)),
            heldout_error_over_time: (0..runs
                .iter()
                .map(|r| r.heldout_error_over_time.len())
                .max()
                .unwrap_or(0))
                .map(|i| {
                    mean_finite(
                        runs.iter()
                            .filter_map(|r| r.heldout_error_over_time.get(i).copied()),
                    )
                })
                .collect(),
            j_gain: mean_finite(runs.iter().map(|r| r.j_gain)),
            robot_travel: runs.iter().map(|r| r.robot_travel).sum(),
        },
    }
}

/// Episode `episode` of a run of `config` seeded `seed`, alone: its scene, person and agent
/// seed come from `episode_rng(seed, episode)`, so it is exactly run `episode` of
/// `run_episodes(config, settings, _, seed, _, _)`, whatever runs it (a thread of
/// `run_episodes`, a shard of a campaign on another machine). `progress(steps)` gets the steps
/// done since its last call.
pub fn run_episode(
    config: &crate::config::Config,
    settings: &RunSettings,
    seed: u64,
    episode: u64,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<RunReport> {
    let mut rng = episode_rng(seed, episode);
    let mut c = config.clone();
    c.seed = rng.random();
    let mut agent = AnyAgent::new(c)?;
    let mut last = 0;
    let report = with_agent!(&mut agent, a => run(a.as_mut(), settings, &mut rng, &mut |done| {
        progress(done - last);
        last = done;
    }))?;
    progress(report.steps - last);
    Ok(report)
}

/// Runs `episodes` runs of `config` (any dimension and human model) on `threads` threads;
/// run i is `run_episode(config, settings, seed, i)`, so the result does not depend on the
/// thread count. `progress(steps)` gets the steps done since its last call.
pub fn run_episodes(
    config: &crate::config::Config,
    settings: &RunSettings,
    episodes: usize,
    seed: u64,
    threads: usize,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<Vec<RunReport>> {
    config.validate()?;
    run_indexed(episodes, threads, &|i| {
        run_episode(config, settings, seed, i as u64, progress)
    })
}

/// `run(i)` for i in 0..count on `threads` threads (each takes the next index left), the
/// results in index order: what runs which index does not change them. The first error by
/// index, if any. Shared by the long runs and the crowd suite (`crowd`).
pub fn run_indexed<T: Send>(
    count: usize,
    threads: usize,
    run: &(dyn Fn(usize) -> Result<T> + Sync),
) -> Result<Vec<T>> {
    let next = std::sync::atomic::AtomicUsize::new(0);
    let slots: Vec<std::sync::Mutex<Option<Result<T>>>> =
        (0..count).map(|_| std::sync::Mutex::new(None)).collect();
    std::thread::scope(|scope| {
        for _ in 0..threads.clamp(1, count.max(1)) {
            scope.spawn(|| loop {
                let i = next.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                if i >= count {
                    break;
                }
                let r = run(i);
                *slots[i].lock().expect("no poisoned slot") = Some(r);
            });
        }
    });
    slots
        .into_iter()
        .map(|s| {
            s.into_inner()
                .expect("no poisoned slot")
                .expect("every run ran")
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Config;

    /// Measuring the held-out error during a run does not change the run: the same report
    /// with and without checkpoints, the checkpoints falling while the model learns, the
    /// last one the final error (the same rollouts).
    #[test]
    fn checkpoints_measure_the_run_without_changing_it() {
        let settings = RunSettings {
            steps: 600,
            ..RunSettings::default()
        };
        // Risk-seeking: the robot's path depends on the model (and j_gain is finite).
        let mut config = Config::default();
        config.explore.strategy = crate::config::Strategy::RiskSeeking;
        let plain = run_episode(&config, &settings, 4, 1, &|_| {}).expect("valid");
        let every = RunSettings {
            heldout_every: 200,
            ..settings
        };
        let mut measured = run_episode(&config, &every, 4, 1, &|_| {}).expect("valid");
        let over_time = std::mem::take(&mut measured.heldout_error_over_time);
        assert_eq!(measured, plain);
        assert_eq!(over_time.len(), 3);
        assert_eq!(over_time[2], plain.heldout_error_final);
        assert!(over_time[0] > over_time[2], "{over_time:?}");
        // Averaged over runs checkpoint by checkpoint.
        let mut other = plain.clone();
        other.heldout_error_over_time = vec![0.0, 1.0];
        measured.heldout_error_over_time = over_time.clone();
        let agg = aggregate(&[measured, other], 2.0);
        let want = [over_time[0] / 2.0, (over_time[1] + 1.0) / 2.0, over_time[2]];
        assert_eq!(agg.total.heldout_error_over_time, want);
    }
}
