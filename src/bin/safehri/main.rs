//! `safehri`: reproduce the paper's experiments, run long co-simulations against the people of
//! the suite, benchmark the step, train the network model, print the default config.

#[cfg(feature = "capi")]
mod capi_bench;

/// A line of the human-readable report: on stdout, or on stderr with `--json`, where stdout
/// carries only the JSON (so that `safehri ... --json | jq` works).
macro_rules! report {
    ($json:expr, $($arg:tt)*) => {
        if $json {
            eprintln!($($arg)*)
        } else {
            println!($($arg)*)
        }
    };
}

use clap::{Args, Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use safehri::config::{HumanModelKind, Objective, Strategy, Uncertainty, MAX_HUMANS};
use safehri::lab::crowd::{self, CrowdKind, CrowdSettings, Subject};
use safehri::lab::experiments::{ExperimentSettings, Regime};
use safehri::lab::exploration::StudySettings as ExplorationStudy;
use safehri::lab::long_run::{aggregate, run_episodes, RunSettings};
use safehri::lab::people::PersonKind;
use safehri::lab::predict::{predict, PredictSettings};
use safehri::lab::recording::{Recording, RecordingOptions};
use safehri::lab::replay::{
    aggregate as replay_aggregate, figure as replay_figure, replay, ReplaySettings,
};
use safehri::lab::report;
use safehri::lab::reproduce;
use safehri::Config;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Safe exploration of human models during human-robot interaction (Pandya & Liu).
#[derive(Parser)]
#[command(name = "safehri", version, about, propagate_version = true)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Runs the paper's grid and influence study; writes summary.json, table.md and SVG figures.
    Reproduce(ReproduceArgs),
    /// One long run (or several) against a person of the suite, goals redrawn when reached;
    /// or episodes of the crowd suite (`--person crowd|walkers --humans N`).
    Simulate(SimulateArgs),
    /// Median nanoseconds of one Agent step per strategy (full uncertainty, safety on).
    Bench(BenchArgs),
    /// Trains the network human model (paper Section VIII) on the gamma = 50 person.
    TrainMlp(TrainArgs),
    /// The human model on a recording of real people (frame person x y), adapted online in
    /// time order: 8 + 12 windows against constant velocity, and the calibration of Sigma_H.
    Predict(PredictArgs),
    /// A robot crosses a recorded scene among its people, who do not react to it: episodes
    /// from seeded start times, starts and goals; safety, goals, freezing, step times.
    Replay(ReplayArgs),
    /// Exploration against risk-neutral: paired long runs per seed set, person and objective;
    /// the final held-out error's gain with a bootstrap interval and Holm-adjusted p, and the
    /// task's cost (docs/exploration.md).
    ExploreStudy(ExploreStudyArgs),
    /// Prints the default configuration as TOML.
    Config(ConfigArgs),
}

#[derive(Args)]
struct ExploreStudyArgs {
    /// Agent configuration (its strategy and objective are set by the study).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Disjoint seed sets, comma-separated.
    #[arg(long, value_delimiter = ',', default_values_t = ExplorationStudy::default().seeds)]
    seeds: Vec<u64>,
    /// Paired episodes per seed set, person and objective (at least 2).
    #[arg(long, default_value_t = ExplorationStudy::default().episodes as u64,
          value_parser = clap::value_parser!(u64).range(2..))]
    episodes: u64,
    /// Control periods per episode.
    #[arg(long, default_value_t = ExplorationStudy::default().steps as u64,
          value_parser = clap::value_parser!(u64).range(1..))]
    steps: u64,
    /// The people, comma-separated: model, noisy, erratic, walker (long runs), or crowd,
    /// walkers (crossings of the crowd suite among `--humans` people, each episode at most
    /// 300 periods; `--steps` and `--heldout-every` are the long runs').
    #[arg(long, value_delimiter = ',', default_values_t = ExplorationStudy::default().people)]
    people: Vec<Subject>,
    /// People of the crowd kinds.
    #[arg(long, default_value_t = ExplorationStudy::default().humans as u64,
          value_parser = clap::value_parser!(u64).range(1..=128))]
    humans: u64,
    /// The crowd kinds: score the final models on the same people continuing after the
    /// crossing instead of on a new crowd.
    #[arg(long)]
    same_people: bool,
    /// The exploring objectives, comma-separated [default: all].
    #[arg(long, value_delimiter = ',')]
    objectives: Vec<Objective>,
    /// Also compare the held-out error after every this many steps (each comparison's
    /// `over_time`; 0: only the final).
    #[arg(long, default_value_t = ExplorationStudy::default().heldout_every as u64)]
    heldout_every: u64,
    /// Worker threads (results do not depend on it).
    #[arg(long, default_value_t = default_threads())]
    threads: usize,
    /// Prints only one line of JSON on stdout (the table goes to stderr).
    #[arg(long)]
    json: bool,
}

#[derive(Args)]
struct ReplayArgs {
    /// The recording (rows `frame person x y`, tab- or space-separated, metres).
    file: PathBuf,
    #[command(flatten)]
    clock: RecordingArgs,
    /// Episodes.
    #[arg(long, default_value_t = 100, value_parser = clap::value_parser!(u64).range(1..))]
    episodes: u64,
    /// Index of the first episode (`--first-episode I --episodes 1` runs episode I again).
    #[arg(long, default_value_t = 0)]
    first_episode: u64,
    /// Seed of the episodes' start times, starts and goals.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Longest episode (s).
    #[arg(long, default_value_t = 60.0)]
    max_time: f64,
    /// Agent configuration [default: configs/crowd.toml, built in].
    #[arg(long)]
    config: Option<PathBuf>,
    /// Writes one SVG per episode into this directory (robot and people paths, closest approach).
    #[arg(long)]
    svg: Option<PathBuf>,
    /// Worker threads (results do not depend on it; step times a little).
    #[arg(long, default_value_t = default_threads())]
    threads: usize,
    /// Prints only one line of JSON on stdout (the summary goes to stderr).
    #[arg(long)]
    json: bool,
}

/// How to read a recording's clock (`predict`, `replay`).
#[derive(Args)]
struct RecordingArgs {
    /// Seconds between consecutive annotated frames (10 frame numbers in the ETH/UCY files).
    #[arg(long, default_value_t = RecordingOptions::default().frame_dt)]
    frame_dt: f64,
    /// Multiplies every duration of the recording (biwi_eth.txt needs about 1.6: its frame
    /// numbers run on another clock; docs/real-people.md).
    #[arg(long, default_value_t = RecordingOptions::default().time_scale)]
    time_scale: f64,
}

impl RecordingArgs {
    fn read(&self, path: &Path) -> Result<Recording, String> {
        let opts = RecordingOptions {
            frame_dt: self.frame_dt,
            time_scale: self.time_scale,
        };
        Recording::read(path, &opts).map_err(|e| e.to_string())
    }
}

#[derive(Args)]
struct PredictArgs {
    /// The recording (rows `frame person x y`, tab- or space-separated, metres).
    file: PathBuf,
    #[command(flatten)]
    clock: RecordingArgs,
    /// Observed positions per window.
    #[arg(long, default_value_t = 8)]
    observe: usize,
    /// Predicted positions per window.
    #[arg(long, default_value_t = 12)]
    horizon: usize,
    /// Agent configuration [default: configs/crowd.toml, built in]; its dt is replaced by the
    /// recording's period.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Prints only one line of JSON on stdout (the table goes to stderr).
    #[arg(long)]
    json: bool,
}

#[derive(Args)]
struct ReproduceArgs {
    /// Output directory.
    #[arg(long, default_value = "results")]
    out: PathBuf,
    /// Master seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Episodes per run (every strategy of a cell runs on the same episodes: paired).
    #[arg(long, default_value_t = 100, value_parser = clap::value_parser!(u64).range(1..))]
    episodes: u64,
    /// Steps per episode.
    #[arg(long, default_value_t = 100, value_parser = clap::value_parser!(u64).range(1..))]
    steps: u64,
    /// Base configuration (TOML, or JSON when the name ends in .json): one regime named after
    /// the file, in place of the three built-in regimes (default, noise_dominated, paper).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Checks the claims the episodes did not settle (inconclusive, p before adjustment below
    /// 0.2) again on this many episodes: their regimes run again, the first episodes the
    /// same; written to confirm.json.
    #[arg(long, value_parser = clap::value_parser!(u64).range(2..))]
    confirm: Option<u64>,
    /// No progress output.
    #[arg(long)]
    quiet: bool,
}

#[derive(Args)]
struct SimulateArgs {
    /// Agent configuration (TOML, or JSON when the name ends in .json); default: built-in.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Control periods per run [default: 10000; the crowd kinds: 300, an episode ending
    /// earlier at the goal].
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    steps: Option<u64>,
    /// Seed of scenes, people and agents.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// The person: model, noisy, erratic or walker; or a crowd of `--humans` people: crowd
    /// (social-force people crossing the robot's way) or walkers (straight across, reacting
    /// to nobody).
    #[arg(long, default_value = "model")]
    person: Subject,
    /// People of the crowd kinds (1 to 128) [default: the configuration's `humans`]; the other
    /// kinds are one person.
    #[arg(long)]
    humans: Option<usize>,
    /// The crowd kinds: index of the first episode (episodes I..I+E; `--first-episode I
    /// --episodes 1` replays episode I of the seed).
    #[arg(long)]
    first_episode: Option<u64>,
    /// The crowd kinds: the JSON line lists every episode too (`runs`).
    #[arg(long)]
    per_episode: bool,
    /// The person's goals are drawn within this distance (m, per axis) of where the person
    /// stands (the potential-field person walks faster the farther its goal).
    #[arg(long, default_value_t = RunSettings::default().goal_reach)]
    goal_reach: f64,
    /// Also measure the held-out error every this many steps (the JSON's
    /// `heldout_error_over_time`, averaged over the episodes; the last at the end of the run)
    /// [default: only at the end]
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    heldout_every: Option<u64>,
    /// Independent runs (each its own scene), aggregated.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..))]
    episodes: u64,
    /// Overrides explore.strategy (risk_neutral, risk_seeking, risk_averse).
    #[arg(long)]
    strategy: Option<Strategy>,
    /// Overrides estimator.uncertainty (intrinsic, interactive, full).
    #[arg(long)]
    uncertainty: Option<Uncertainty>,
    /// Worker threads (results do not depend on it).
    #[arg(long, default_value_t = default_threads())]
    threads: usize,
    /// Prints only one line of JSON on stdout (the summary goes to stderr).
    #[arg(long)]
    json: bool,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
}

#[derive(Args)]
struct BenchArgs {
    /// Prints only one line of JSON on stdout (the table goes to stderr).
    #[arg(long)]
    json: bool,
    /// Timed steps (risk-neutral; a quarter of that when exploring).
    #[arg(long, default_value_t = 20_000)]
    steps: usize,
}

#[derive(Args)]
struct TrainArgs {
    /// Weights file to write.
    #[arg(long, default_value = "mlp.json")]
    out: PathBuf,
    /// Training seed.
    #[arg(long)]
    seed: Option<u64>,
    /// Epochs.
    #[arg(long)]
    epochs: Option<usize>,
    /// Length of the input window (samples of history).
    #[arg(long)]
    history: Option<usize>,
    /// No progress output.
    #[arg(long)]
    quiet: bool,
}

#[derive(Args)]
struct ConfigArgs {
    /// The configuration of the paper's algorithm (what `reproduce` starts from) instead.
    #[arg(long, conflicts_with = "crowd")]
    paper: bool,
    /// The service robot among pedestrians (configs/crowd.toml: what `predict` starts from).
    #[arg(long)]
    crowd: bool,
    /// The settings reference instead (docs/settings.md's table: key, meaning, unit, default,
    /// accepted values, FMU parameter).
    #[arg(long, conflicts_with_all = ["paper", "crowd"])]
    reference: bool,
}

fn default_threads() -> usize {
    std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1)
        .min(8)
}

/// Reads a configuration file: JSON when its name ends in `.json`, TOML otherwise.
fn read_config(path: &Path) -> Result<Config, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let parsed = if path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("json"))
    {
        Config::from_json(&text)
    } else {
        Config::from_toml(&text)
    };
    parsed.map_err(|e| format!("{}: {e}", path.display()))
}

fn progress_bar(total: u64, quiet: bool, unit: &str) -> ProgressBar {
    if quiet {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(total);
    bar.set_style(
        ProgressStyle::with_template(&format!(
            "{{elapsed_precise}} [{{bar:30}}] {{pos}}/{{len}} {unit} {{msg}}"
        ))
        .expect("valid template")
        .progress_chars("#>."),
    );
    bar
}

/// The grid's progress callback (`reproduce`, `confirm`): `bar` at run `done` of `total`, the
/// run's label after `prefix`.
fn run_progress<'a>(
    bar: &'a ProgressBar,
    prefix: &'a str,
) -> impl Fn(usize, usize, &str) + Sync + 'a {
    move |done, total, label| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
        bar.set_message(format!("{prefix}{label}"));
    }
}

fn run_reproduce(a: ReproduceArgs) -> Result<(), String> {
    let mut s = ExperimentSettings {
        seed: a.seed,
        episodes: a.episodes as usize,
        steps: a.steps as usize,
        ..ExperimentSettings::default()
    };
    if let Some(path) = &a.config {
        let c = read_config(path)?;
        let reference = Config::paper();
        let varied = [
            ("dim", c.dim != 2),
            ("humans", c.humans != 1),
            ("model", c.model != reference.model),
            (
                "explore.strategy",
                c.explore.strategy != reference.explore.strategy,
            ),
            (
                "explore.objective",
                c.explore.objective != reference.explore.objective,
            ),
            (
                "estimator.uncertainty",
                c.estimator.uncertainty != reference.estimator.uncertainty,
            ),
            (
                "safety.enabled",
                c.safety.enabled != reference.safety.enabled,
            ),
            ("human.gamma", c.human.gamma != reference.human.gamma),
        ];
        for (field, differs) in varied {
            if differs {
                eprintln!(
                    "warning: {}: reproduce ignores `{field}` (its grid sets it: planar, one \
                     person, every model, strategy, objective, uncertainty, safety and gamma)",
                    path.display()
                );
            }
        }
        let name = path
            .file_stem()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "config".into());
        s.regimes = vec![Regime { name, base: c }];
    }
    let start = std::time::Instant::now();
    let bar = progress_bar(0, a.quiet, "runs");
    let (summary, results) = reproduce(&s, &run_progress(&bar, "")).map_err(|e| e.to_string())?;
    bar.finish_and_clear();
    let mut files = report::write_all(&a.out, &summary, &results)
        .map_err(|e| format!("{}: {e}", a.out.display()))?;
    if let Some(n) = a.confirm {
        let bar = progress_bar(0, a.quiet, "runs");
        let progress = run_progress(&bar, "confirming: ");
        let c = safehri::lab::confirm(&s, &summary, n as usize, &progress)
            .map_err(|e| e.to_string())?;
        bar.finish_and_clear();
        let path = a.out.join("confirm.json");
        let text = serde_json::to_string_pretty(&c).map_err(|e| e.to_string())? + "\n";
        std::fs::write(&path, text).map_err(|e| format!("{}: {e}", path.display()))?;
        if !a.quiet {
            eprintln!(
                "{} unsettled claims of {} checked again on {n} episodes:",
                c.claims.len(),
                summary.claims.len()
            );
            for x in &c.claims {
                let (b, f) = (&x.before, &x.after);
                eprintln!(
                    "  {} {} {}, safety {}: {}: {} (p {:.3}) -> {} (p adjusted {:.3})",
                    b.id,
                    b.regime,
                    b.uncertainty,
                    b.safety,
                    b.compared,
                    b.verdict.name(),
                    b.p_value,
                    f.verdict.name(),
                    f.p_adjusted
                );
            }
        }
        files.push(path);
    }
    if !a.quiet {
        eprintln!("done in {:.1} s", start.elapsed().as_secs_f64());
    }
    for f in files {
        println!("{}", f.display());
    }
    Ok(())
}

fn run_simulate(a: SimulateArgs) -> Result<(), String> {
    let mut config = match &a.config {
        Some(path) => read_config(path)?,
        None => Config::default(),
    };
    if let Some(s) = a.strategy {
        config.explore.strategy = s;
    }
    if let Some(u) = a.uncertainty {
        config.estimator.uncertainty = u;
    }
    if config.explore.strategy == Strategy::External {
        return Err("simulate has no external reference: choose another --strategy".into());
    }
    let person = match a.person {
        Subject::One(k) => k,
        Subject::Crowd(k) => return run_crowd(a, config, k),
    };
    if let Some(n) = a.humans.filter(|n| *n != 1) {
        return Err(format!(
            "--humans {n}: person `{person}` is one person; --humans is for the crowd kinds \
             (--person crowd or walkers)"
        ));
    }
    if a.first_episode.is_some() || a.per_episode {
        return Err(format!(
            "--first-episode and --per-episode are for the crowd kinds (--person crowd or \
             walkers), not `{person}`"
        ));
    }
    let steps = a.steps.unwrap_or(10_000);
    if config.humans != 1 {
        eprintln!(
            "warning: simulate runs one person: `humans` = {} ignored",
            config.humans
        );
        config.humans = 1;
    }
    let settings = RunSettings {
        steps: steps as usize,
        person,
        goal_reach: a.goal_reach,
        heldout_every: a.heldout_every.unwrap_or(0) as usize,
        ..RunSettings::default()
    };
    let episodes = a.episodes as usize;
    let bar = progress_bar(steps * a.episodes, a.quiet, "steps");
    let start = std::time::Instant::now();
    let runs = run_episodes(&config, &settings, episodes, a.seed, a.threads, &|n| {
        bar.inc(n as u64)
    })
    .map_err(|e| e.to_string())?;
    bar.finish_and_clear();
    let wall = start.elapsed().as_secs_f64();
    let agg = aggregate(&runs, config.safety.d_min);
    let t = &agg.total;
    let strategy = config.explore.strategy.name();
    let uncertainty = config.estimator.uncertainty.name();
    report!(
        a.json,
        "{person} person, {strategy}, {uncertainty} uncertainty, safety {}: {} episode(s) x {steps} steps in {wall:.1} s",
        if config.safety.enabled { "on" } else { "off" },
        agg.episodes,
    );
    report!(
        a.json,
        "  goals reached {}, interventions {}, infeasible steps {}, backstop steps {}",
        t.goals_reached,
        t.interventions,
        t.infeasible_steps,
        t.backstop_steps
    );
    report!(
        a.json,
        "  min distance {:.3} m, steps below d_min {} (episodes {})",
        t.min_distance,
        t.steps_below_d_min,
        agg.episodes_below_d_min
    );
    report!(
        a.json,
        "  ||Sigma_theta|| first {:.3e} max {:.3e} final {:.3e}; lambda_SEA first {:.3} max {:.3} final {:.3}",
        t.sigma_theta_norm.first,
        t.sigma_theta_norm.max,
        t.sigma_theta_norm.last,
        t.lambda_sea.first,
        t.lambda_sea.max,
        t.lambda_sea.last
    );
    report!(
        a.json,
        "  held-out error (final) {:.5}, J gain over risk-neutral {:+.4}",
        t.heldout_error_final,
        t.j_gain
    );
    if let Some(every) = a
        .heldout_every
        .filter(|_| !t.heldout_error_over_time.is_empty())
    {
        let points: Vec<String> = t
            .heldout_error_over_time
            .iter()
            .enumerate()
            .map(|(i, e)| format!("{}: {e:.5}", (i as u64 + 1) * every))
            .collect();
        report!(
            a.json,
            "  held-out error over time (step: error) {}",
            points.join(", ")
        );
    }
    if matches!(person, PersonKind::Walker | PersonKind::Erratic) {
        // The held-out set is rollouts of this person from other starts: a person outside the
        // model class (no goal, or random stops and sprints) gives a large error there.
        report!(
            a.json,
            "  (the {person} person is outside the model class: the held-out error measures how \
             far the learned model is from it on other rollouts, not the run's safety)"
        );
    }
    if a.json {
        let mut v = serde_json::to_value(&agg).map_err(|e| e.to_string())?;
        let extra = serde_json::json!({
            "person": person.name(),
            "strategy": strategy,
            "uncertainty": uncertainty,
            "safety": config.safety.enabled,
            "backstop": config.safety.backstop,
            "seed": a.seed,
            "steps_per_episode": steps,
            "wall_s": wall,
        });
        if let (Some(map), serde_json::Value::Object(more)) = (v.as_object_mut(), extra) {
            map.extend(more);
        }
        // NaN (e.g. j_gain of a risk-neutral run) is not JSON: serde writes it as null.
        println!("{v}");
    }
    Ok(())
}

/// `simulate --person crowd|walkers`: episodes of the crowd suite (`lab::crowd`) on the
/// configuration's monitor, `--humans` people.
fn run_crowd(a: SimulateArgs, mut config: Config, kind: CrowdKind) -> Result<(), String> {
    let n = a.humans.unwrap_or(config.humans);
    if n == 0 || n > MAX_HUMANS {
        return Err(format!(
            "--humans {n}: a crowd is 1 to {MAX_HUMANS} people (MAX_HUMANS, the most one agent \
             guards)"
        ));
    }
    config.humans = n;
    if config.dim != 2 {
        return Err(format!(
            "the crowd suite is planar: the configuration has dim = {}, it needs dim = 2",
            config.dim
        ));
    }
    config.validate().map_err(|e| e.to_string())?;
    let settings = CrowdSettings {
        kind,
        periods: a.steps.map_or(crowd::MAX_PERIODS, |s| s as usize),
        heldout_steps: 0,
    };
    let first = a.first_episode.unwrap_or(0);
    let episodes = a.episodes as usize;
    let bar = progress_bar(a.episodes, a.quiet, "episodes");
    let start = std::time::Instant::now();
    let runs = crowd::run_crowd_episodes(
        &config,
        &settings,
        first,
        episodes,
        a.seed,
        a.threads,
        &|n| bar.inc(n as u64),
    )
    .map_err(|e| e.to_string())?;
    bar.finish_and_clear();
    let wall = start.elapsed().as_secs_f64();
    let d_min = config.safety.d_min;
    let agg = crowd::aggregate(&runs, d_min);
    let strategy = config.explore.strategy.name();
    let uncertainty = config.estimator.uncertainty.name();
    report!(
        a.json,
        "{kind} of {n}, {strategy}, {uncertainty} uncertainty, safety {}: {} episode(s) of at \
         most {} periods in {wall:.1} s",
        if config.safety.enabled { "on" } else { "off" },
        agg.episodes,
        settings.periods
    );
    report!(
        a.json,
        "  goal rate {:.3} ({} of {}), mean steps to goal {:.1}, frozen fraction {:.3} ({} of {} steps)",
        agg.goal_rate,
        agg.goals_reached,
        agg.episodes,
        agg.mean_steps_to_goal,
        agg.frozen_fraction,
        agg.frozen_steps,
        agg.steps
    );
    report!(
        a.json,
        "  min distance {:.3} m (d_min {d_min}), steps below d_min {} (episodes {}, below 0.9 \
         d_min {}), collisions while moving {}",
        agg.min_distance,
        agg.steps_below_d_min,
        agg.episodes_below_d_min,
        agg.episodes_below_0_9_d_min,
        agg.collisions_moving
    );
    report!(
        a.json,
        "  interventions {}, infeasible steps {}, backstop steps {}",
        agg.interventions,
        agg.infeasible_steps,
        agg.backstop_steps
    );
    // The command that replays the worst episode alone.
    let replay = agg.worst_episode.as_ref().map(|w| {
        let mut cmd = format!(
            "safehri simulate --person {kind} --humans {n} --seed {} --first-episode {} \
             --episodes 1 --strategy {strategy} --uncertainty {uncertainty}",
            a.seed, w.episode
        );
        if let Some(path) = &a.config {
            cmd += &format!(" --config {}", path.display());
        }
        if let Some(s) = a.steps {
            cmd += &format!(" --steps {s}");
        }
        cmd
    });
    if let (Some(w), Some(cmd)) = (&agg.worst_episode, &replay) {
        report!(
            a.json,
            "  worst episode {} (min distance {:.3} m): {cmd}",
            w.episode,
            w.min_distance
        );
    }
    if a.json {
        let mut v = serde_json::to_value(&agg).map_err(|e| e.to_string())?;
        let mut extra = serde_json::json!({
            "person": kind.name(),
            "humans": n,
            "strategy": strategy,
            "uncertainty": uncertainty,
            "safety": config.safety.enabled,
            "backstop": config.safety.backstop,
            "d_min": d_min,
            "seed": a.seed,
            "first_episode": first,
            "steps_per_episode": settings.periods,
            "replay_worst": replay,
            "wall_s": wall,
        });
        if a.per_episode {
            extra["runs"] = serde_json::to_value(&runs).map_err(|e| e.to_string())?;
        }
        if let (Some(map), serde_json::Value::Object(more)) = (v.as_object_mut(), extra) {
            map.extend(more);
        }
        println!("{v}");
    }
    Ok(())
}

fn run_explore_study(a: ExploreStudyArgs) -> Result<(), String> {
    let config = match &a.config {
        Some(path) => read_config(path)?,
        None => safehri::Config::default(),
    };
    let defaults = ExplorationStudy::default();
    let settings = ExplorationStudy {
        seeds: a.seeds,
        episodes: a.episodes as usize,
        steps: a.steps as usize,
        people: a.people,
        humans: a.humans as usize,
        same_people: a.same_people,
        objectives: if a.objectives.is_empty() {
            defaults.objectives
        } else {
            a.objectives
        },
        threads: a.threads.max(1),
        heldout_every: a.heldout_every as usize,
        ..defaults
    };
    let t = std::time::Instant::now();
    let rows = safehri::lab::exploration::study(&config, &settings).map_err(|e| e.to_string())?;
    report!(
        a.json,
        "{:>6} {:<7} {:<20} {:>12} {:>12} {:>24} {:>9} {:>13} {:>6} {:>15} {:>13}",
        "seed",
        "person",
        "objective",
        "neutral",
        "seeking",
        "diff (95% CI)",
        "p (Holm)",
        "verdict",
        "goals",
        "min d (m) n/s",
        "< d_min n/s"
    );
    for r in &rows {
        report!(
            a.json,
            "{:>6} {:<7} {:<20} {:>12.3e} {:>12.3e} {:>+10.2e} ({:+.1e}, {:+.1e}) {:>9.3} {:>13} {:>5.1}% {:>7.2} / {:<5.2} {:>6} / {:<6}",
            r.seed,
            r.person,
            r.objective.name(),
            r.heldout_neutral,
            r.heldout_seeking,
            r.mean_diff,
            r.ci95[0],
            r.ci95[1],
            r.p_adjusted,
            format!("{:?}", r.verdict).to_lowercase(),
            100.0 * r.goals_ratio,
            r.min_distance_neutral,
            r.min_distance_seeking,
            r.steps_below_d_min_neutral,
            r.steps_below_d_min_seeking
        );
    }
    if rows.iter().any(|r| !r.over_time.is_empty()) {
        report!(
            a.json,
            "held-out error, seeking - neutral, over time (step: diff):"
        );
        for r in &rows {
            let points: Vec<String> = r
                .over_time
                .iter()
                .map(|c| format!("{}: {:+.1e}", c.step, c.mean_diff))
                .collect();
            report!(
                a.json,
                "{:>6} {:<7} {:<20} {}",
                r.seed,
                r.person,
                r.objective.name(),
                points.join(", ")
            );
        }
    }
    report!(
        a.json,
        "{} ({:.0} s)",
        safehri::lab::exploration::METHOD,
        t.elapsed().as_secs_f64()
    );
    if a.json {
        let v = serde_json::json!({
            "episodes": settings.episodes,
            "steps": settings.steps,
            "seeds": settings.seeds,
            "method": safehri::lab::exploration::METHOD,
            "comparisons": rows,
        });
        println!("{v}");
    }
    Ok(())
}

fn run_bench(a: BenchArgs) -> Result<(), String> {
    let strategies = [
        ("risk_neutral", Strategy::RiskNeutral, a.steps),
        ("risk_seeking", Strategy::RiskSeeking, a.steps / 4),
        ("risk_averse", Strategy::RiskAverse, a.steps / 4),
    ];
    let mut parts = Vec::new();
    for (name, st, n) in strategies {
        let ns = safehri::lab::bench::step_ns(st, n.max(100));
        report!(
            a.json,
            "step {name:<13} median {:>10.0} ns  ({} steps)",
            ns,
            n.max(100)
        );
        parts.push(format!("\"{name}\": {}", ns.round() as u64));
    }
    // The risk-neutral step through the C ABI, on the same scenes.
    #[cfg(feature = "capi")]
    let capi = {
        let n = a.steps.max(100);
        let ns = capi_bench::step_ns_capi(n);
        report!(
            a.json,
            "step {:<13} median {ns:>10.0} ns  ({n} steps, risk_neutral)",
            "via C ABI"
        );
        format!(", \"step_ns_capi\": {}", ns.round() as u64)
    };
    #[cfg(not(feature = "capi"))]
    let capi = String::new();
    let mut mlp_parts = Vec::new();
    for (name, st, n) in strategies {
        let n = (n / 4).max(100);
        let ns = safehri::lab::bench::step_ns_mlp(st, n);
        report!(
            a.json,
            "step {name:<13} median {ns:>10.0} ns  ({n} steps, network model)"
        );
        mlp_parts.push(format!("\"{name}\": {}", ns.round() as u64));
    }
    // The risk-seeking step per objective (one person), both models.
    let mut objective_parts = Vec::new();
    for (model, network) in [("linear", false), ("mlp", true)] {
        let mut row = Vec::new();
        for objective in [
            Objective::SigmaNorm,
            Objective::InformationGain,
            Objective::PredictiveVariance,
        ] {
            let n = if network { a.steps / 16 } else { a.steps / 4 }.max(100);
            let ns = safehri::lab::bench::step_ns_objective(objective, network, n);
            let name = objective.name();
            report!(
                a.json,
                "step {:<13} median {ns:>10.0} ns  ({n} steps, risk_seeking, {model} model)",
                name
            );
            row.push(format!("\"{name}\": {}", ns.round() as u64));
        }
        objective_parts.push(format!("\"{model}\": {{{}}}", row.join(", ")));
    }
    // Crowds: one agent guarding 1 to 128 people (risk-neutral), and 16 exploring.
    let mut crowd_parts = Vec::new();
    for n in [1usize, 4, 16, 64, 128] {
        let steps = (a.steps / 4).max(200);
        let ns = safehri::lab::bench::step_ns_humans(n, Strategy::RiskNeutral, steps);
        report!(
            a.json,
            "step {:<13} median {ns:>10.0} ns  ({steps} steps, risk_neutral)",
            format!("{n} people")
        );
        crowd_parts.push(format!("\"{n}\": {}", ns.round() as u64));
    }
    let steps = (a.steps / 20).max(100);
    let seeking16 = safehri::lab::bench::step_ns_humans(16, Strategy::RiskSeeking, steps);
    report!(
        a.json,
        "step {:<13} median {seeking16:>10.0} ns  ({steps} steps, risk_seeking)",
        "16 people"
    );
    // The compute budget: the worst-case step of the largest configuration validation allows,
    // per model and dimension, measured beside the budget's prediction (safehri::budget).
    let mut worst_parts = Vec::new();
    for (name, model, dim) in [
        ("linear_2d", HumanModelKind::Linear, 2),
        ("linear_3d", HumanModelKind::Linear, 3),
        ("network_2d", HumanModelKind::Mlp, 2),
    ] {
        let c = safehri::lab::bench::largest_allowed(model, dim);
        let shape = c.step_shape();
        let steps = (a.steps / 100).max(30);
        let (median, max) = safehri::lab::bench::step_ns_config(&c, steps);
        let evals = (shape.humans * shape.candidates()) as f64;
        report!(
            a.json,
            "worst {name:<12} {} people, grid {}, {} samples, {} refine: predicted {:.2} ms, \
             measured median {:.2} ms, max {:.2} ms ({steps} steps; {:.0} ns per evaluation)",
            shape.humans,
            shape.grid,
            shape.samples,
            shape.refine,
            shape.predicted_ns() / 1e6,
            median / 1e6,
            max / 1e6,
            median / evals,
        );
        worst_parts.push(format!(
            "\"{name}\": {{\"humans\": {}, \"grid\": {}, \"predicted_ns\": {}, \"median_ns\": {}, \"max_ns\": {}}}",
            shape.humans,
            shape.grid,
            shape.predicted_ns().round() as u64,
            median.round() as u64,
            max.round() as u64
        ));
    }
    if a.json {
        println!(
            "{{\"step_ns\": {{{}}}{capi}, \"step_ns_mlp\": {{{}}}, \"step_ns_objective\": {{{}}}, \"step_ns_humans\": {{{}}}, \"step_ns_humans_seeking_16\": {}, \"worst_case\": {{{}}}}}",
            parts.join(", "),
            mlp_parts.join(", "),
            objective_parts.join(", "),
            crowd_parts.join(", "),
            seeking16.round() as u64,
            worst_parts.join(", ")
        );
    }
    Ok(())
}

fn run_train_mlp(a: TrainArgs) -> Result<(), String> {
    let mut cfg = safehri::lab::TrainConfig::default();
    if let Some(seed) = a.seed {
        cfg.seed = seed;
    }
    if let Some(epochs) = a.epochs {
        cfg.epochs = epochs;
    }
    if let Some(history) = a.history {
        cfg.dataset.history = history;
    }
    let start = std::time::Instant::now();
    let bar = progress_bar(cfg.epochs as u64, a.quiet, "epochs");
    let mut progress = |epoch: usize, train: f64, heldout: f64| {
        bar.set_position(epoch as u64);
        bar.set_message(format!("train loss {train:.5}  held-out loss {heldout:.5}"));
    };
    let weights = safehri::lab::train(&cfg, &mut progress).map_err(|e| e.to_string())?;
    bar.finish_and_clear();
    std::fs::write(&a.out, weights.to_json_pretty())
        .map_err(|e| format!("{}: {e}", a.out.display()))?;
    if !a.quiet {
        eprintln!("trained in {:.1} s", start.elapsed().as_secs_f64());
    }
    println!("{}", a.out.display());
    Ok(())
}

fn run_predict(a: PredictArgs) -> Result<(), String> {
    let config = match &a.config {
        Some(path) => read_config(path)?,
        None => Config::crowd(),
    };
    let rec = a.clock.read(&a.file)?;
    let settings = PredictSettings {
        observe: a.observe,
        horizon: a.horizon,
    };
    let r = predict(&rec, &config, &settings).map_err(|e| e.to_string())?;
    let table = format!(
        "{}: {} people, {} windows of {} + {} positions {:.3} s apart (time scale {})\n  \
         model            ADE {:.3} m  FDE {:.3} m\n  \
         constant velocity ADE {:.3} m  FDE {:.3} m\n  \
         model - cv per person: ADE {:+.4} m [{:+.4}, {:+.4}], FDE {:+.4} m [{:+.4}, {:+.4}] (95%, {} people)\n  \
         one step: error {:.4} m (cv {:.4} m); within 1/2/3 sigma {:.3} / {:.3} / {:.3} \
         (Gaussian 0.393 / 0.865 / 0.989), NLL {:.3}, 3-sigma radius {:.3} m, kappa {:.3} \
         ({} predictions, up to {} people at once)",
        r.file,
        r.people,
        r.windows,
        a.observe,
        a.horizon,
        r.period,
        a.clock.time_scale,
        r.ade,
        r.fde,
        r.cv_ade,
        r.cv_fde,
        r.ade_vs_cv.mean_diff,
        r.ade_vs_cv.ci95[0],
        r.ade_vs_cv.ci95[1],
        r.fde_vs_cv.mean_diff,
        r.fde_vs_cv.ci95[0],
        r.fde_vs_cv.ci95[1],
        r.ade_vs_cv.n,
        r.one_step_error,
        r.cv_one_step_error,
        r.coverage["1"],
        r.coverage["2"],
        r.coverage["3"],
        r.nll,
        r.sigma_radius_3,
        r.kappa,
        r.predictions,
        r.most_in_view,
    );
    if a.json {
        eprintln!("{table}");
        let mut v = serde_json::to_value(&r).map_err(|e| e.to_string())?;
        v["time_scale"] = a.clock.time_scale.into();
        v["frame_dt"] = a.clock.frame_dt.into();
        println!("{v}");
    } else {
        println!("{table}");
    }
    Ok(())
}

fn run_replay(a: ReplayArgs) -> Result<(), String> {
    let config = match &a.config {
        Some(path) => read_config(path)?,
        None => Config::crowd(),
    };
    let rec = a.clock.read(&a.file)?;
    let settings = ReplaySettings {
        first_episode: a.first_episode,
        episodes: a.episodes as usize,
        seed: a.seed,
        max_time: a.max_time,
        threads: a.threads,
        keep_paths: a.svg.is_some(),
    };
    let episodes = replay(&rec, &config, &settings).map_err(|e| e.to_string())?;
    if let Some(dir) = &a.svg {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        for e in &episodes {
            let path = dir.join(format!("episode-{:04}.svg", e.episode));
            std::fs::write(&path, replay_figure(&rec, e, config.safety.d_min))
                .map_err(|err| format!("{}: {err}", path.display()))?;
        }
    }
    let r = replay_aggregate(&rec.name, &episodes);
    let d_min = config.safety.d_min;
    let summary = format!(
        "{}: {} episode(s) of at most {} s, up to {} people in view (time scale {})\n  \
         goals {} of {} ({:.3}), mean time to goal {:.1} s, frozen {:.3} of {} steps\n  \
         min distance {:.3} m (d_min {d_min}), steps below d_min {}, below d_min / 2 while moving \
         {} ({} of them with someone in view for less than 1 s) and standing {}, infeasible \
         steps {}\n  \
         step p50 {:.1} us, p99 {:.1} us{}",
        r.file,
        r.episodes,
        a.max_time,
        r.people_max,
        a.clock.time_scale,
        r.goals_reached,
        r.episodes,
        r.goal_rate,
        r.mean_time_to_goal_s,
        r.frozen_fraction,
        r.steps,
        r.min_distance,
        r.steps_below_d_min,
        r.collisions_moving,
        r.collisions_moving_entering,
        r.collisions_standing,
        r.infeasible_steps,
        r.step_us_p50,
        r.step_us_p99,
        r.worst_episode.map_or(String::new(), |w| format!(
            "\n  closest episode {w}: safehri replay {} --time-scale {} --seed {} \
             --first-episode {w} --episodes 1 --svg DIR",
            a.file.display(),
            a.clock.time_scale,
            a.seed
        )),
    );
    if a.json {
        eprintln!("{summary}");
        let mut v = serde_json::to_value(&r).map_err(|e| e.to_string())?;
        v["time_scale"] = a.clock.time_scale.into();
        v["seed"] = a.seed.into();
        println!("{v}");
    } else {
        println!("{summary}");
    }
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Reproduce(a) => run_reproduce(a),
        Command::Simulate(a) => run_simulate(a),
        Command::Bench(a) => run_bench(a),
        Command::ExploreStudy(a) => run_explore_study(a),
        Command::TrainMlp(a) => run_train_mlp(a),
        Command::Predict(a) => run_predict(a),
        Command::Replay(a) => run_replay(a),
        Command::Config(a) if a.reference => {
            print!("{}", safehri::config::reference::markdown());
            Ok(())
        }
        Command::Config(a) => {
            let c = if a.paper {
                Config::paper()
            } else if a.crowd {
                Config::crowd()
            } else {
                Config::default()
            };
            print!("{}", c.to_toml());
            Ok(())
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}
