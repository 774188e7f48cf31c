//! `safehri replay`: a robot crosses a recorded scene among its real people, who do not react
//! to it (they were recorded without it: the hardest case, nobody steps aside). Each episode
//! draws, from its own seeded generator (`long_run::episode_rng`), a start time in the
//! recording and a start and goal on opposite sides of the scene's walkable area (the middle
//! 80% of the box the people walked in), away from anyone there at the start; the agent
//! guards everyone in view (a person keeps their slot while in view; an arrival takes a free
//! slot, restarted; nobody's goal is known), and the episode ends at the goal or after
//! `max_time`. The people's motion is the recording's, resampled at the agent's period
//! (`Recording::states_at`: positions interpolated, velocities the slopes).

use crate::agent::{Agent, HumanObservation, Observation};
use crate::any_agent::{with_agent, AnyAgent};
use crate::config::Config;
use crate::dynamics::DoubleIntegrator;
use crate::error::{Error, Result};
use crate::lab::crowd::{StepFlags, Tally, FROZEN_SPEED};
use crate::lab::long_run::{episode_rng, run_indexed};
use crate::lab::recording::{PersonState, Recording};
use crate::lab::slots::{check_recording, Slots};
use nalgebra::{SVector, Vector2, Vector4};
use rand::Rng;
use serde::Serialize;

/// What a replay runs.
#[derive(Clone, Debug, PartialEq)]
pub struct ReplaySettings {
    /// Index of the first episode (episodes first..first + episodes).
    pub first_episode: u64,
    /// Episodes.
    pub episodes: usize,
    /// Seed of the episodes' draws.
    pub seed: u64,
    /// Longest episode (s).
    pub max_time: f64,
    /// Worker threads (the results do not depend on it; the step times do a little).
    pub threads: usize,
    /// Keep the robot's and the people's paths (for figures).
    pub keep_paths: bool,
}

impl Default for ReplaySettings {
    fn default() -> Self {
        ReplaySettings {
            first_episode: 0,
            episodes: 20,
            seed: 0,
            max_time: 60.0,
            threads: 1,
            keep_paths: false,
        }
    }
}

/// One episode.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ReplayEpisode {
    /// Its index (with the seed, all it takes to run it again).
    pub episode: u64,
    /// Where in the recording it starts (s).
    pub start_time: f64,
    /// The robot's start and goal (m).
    pub start: [f64; 2],
    /// The robot's goal (m).
    pub goal: [f64; 2],
    /// Control periods run.
    pub steps: usize,
    /// The robot came within GOAL_RADIUS of its goal.
    pub goal_reached: bool,
    /// Seconds to the goal (None if not reached).
    pub time_to_goal_s: Option<f64>,
    /// Smallest robot-person distance (m).
    pub min_distance: f64,
    /// Steps where someone was closer than d_min.
    pub steps_below_d_min: u64,
    /// Steps closer than d_min / 2 while the robot moved faster than FROZEN_SPEED.
    pub collisions_moving: u64,
    /// Steps closer than d_min / 2 with the robot standing (someone walked into it).
    pub collisions_standing: u64,
    /// Of `collisions_moving`, the steps whose closest person had been in view for less than a
    /// second: people who came into view next to the robot (where the annotation of their
    /// track begins), whom no monitor could have seen coming.
    pub collisions_moving_entering: u64,
    /// Steps where no control satisfied every constraint.
    pub infeasible_steps: u64,
    /// Steps slower than FROZEN_SPEED away from the goal.
    pub frozen_steps: u64,
    /// Most people in view at once.
    pub people_max: usize,
    /// Nanoseconds of each agent step.
    #[serde(skip)]
    pub step_ns: Vec<u64>,
    /// The robot's positions, one per period (with `keep_paths`).
    #[serde(skip)]
    pub robot_path: Vec<[f64; 2]>,
    /// Per person in the recording: their positions during the episode (NaN while out of
    /// view), with `keep_paths`.
    #[serde(skip)]
    pub people_paths: Vec<Vec<[f64; 2]>>,
    /// Where the robot and the closest person were at the closest approach.
    #[serde(skip)]
    pub closest: ([f64; 2], [f64; 2]),
}

/// What `safehri replay` reports (its last JSON line, with `file`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ReplayReport {
    /// The recording's name.
    pub file: String,
    /// Episodes run.
    pub episodes: usize,
    /// Most people in view at once in any episode.
    pub people_max: usize,
    /// Episodes that reached the goal.
    pub goals_reached: usize,
    /// goals_reached / episodes.
    pub goal_rate: f64,
    /// Mean seconds to the goal over the episodes that reached it.
    pub mean_time_to_goal_s: f64,
    /// Smallest robot-person distance (m).
    pub min_distance: f64,
    /// Steps closer than d_min.
    pub steps_below_d_min: u64,
    /// Steps closer than d_min / 2 while the robot moved.
    pub collisions_moving: u64,
    /// Steps closer than d_min / 2 with the robot standing.
    pub collisions_standing: u64,
    /// Of `collisions_moving`, steps whose closest person came into view less than 1 s before.
    pub collisions_moving_entering: u64,
    /// Steps without a control satisfying every constraint.
    pub infeasible_steps: u64,
    /// Steps slower than FROZEN_SPEED away from the goal.
    pub frozen_steps: u64,
    /// frozen_steps / steps.
    pub frozen_fraction: f64,
    /// Control periods run.
    pub steps: usize,
    /// Median agent step (microseconds).
    pub step_us_p50: f64,
    /// 99th percentile of the agent step (microseconds).
    pub step_us_p99: f64,
    /// The episode that came closest to someone.
    pub worst_episode: Option<u64>,
}

/// Episodes `first..first + episodes` of the recording under `config` (planar; `humans` is
/// set to the most people in view at once).
pub fn replay(rec: &Recording, config: &Config, s: &ReplaySettings) -> Result<Vec<ReplayEpisode>> {
    if !(s.max_time.is_finite() && s.max_time > config.dt) {
        return Err(Error::input(
            "max_time",
            format!(
                "must be finite and longer than dt = {}, got {}",
                config.dt, s.max_time
            ),
        ));
    }
    let most = rec.most_at_once();
    check_recording(&rec.name, config.dim, most)?;
    let mut c = config.clone();
    c.humans = most.max(1);
    c.validate()?;
    run_indexed(s.episodes, s.threads, &|i| {
        let episode = s.first_episode + i as u64;
        let mut rng = episode_rng(s.seed, episode);
        let mut ci = c.clone();
        ci.seed = rng.random();
        let draw = Draw::new(rec, ci.safety.d_min, s.max_time, &mut rng);
        let mut agent = AnyAgent::new(ci)?;
        with_agent!(&mut agent, a => run_episode(a.as_mut(), rec, &draw, episode, s))
    })
}

/// An episode's start time, start and goal.
struct Draw {
    t0: f64,
    start: Vector2<f64>,
    goal: Vector2<f64>,
}

impl Draw {
    fn new(rec: &Recording, d_min: f64, max_time: f64, rng: &mut rand_chacha::ChaCha8Rng) -> Draw {
        let (lo, hi) = rec.bounds();
        let span = hi - lo;
        let mut people = Vec::new();
        let mut last = None;
        // Up to 50 draws for a start nobody stands within 2 d_min of; then the last one.
        for _ in 0..50 {
            let latest = (rec.duration() - max_time).max(0.0);
            let t0 = rng.random::<f64>() * latest;
            let horizontal = rng.random::<bool>();
            let flip = rng.random::<bool>();
            let (a, b) = (rng.random::<f64>(), rng.random::<f64>());
            let along = |u: f64, i: usize| lo[i] + span[i] * (0.2 + 0.6 * u);
            let (mut start, mut goal) = if horizontal {
                (
                    Vector2::new(lo[0] + 0.1 * span[0], along(a, 1)),
                    Vector2::new(hi[0] - 0.1 * span[0], along(b, 1)),
                )
            } else {
                (
                    Vector2::new(along(a, 0), lo[1] + 0.1 * span[1]),
                    Vector2::new(along(b, 0), hi[1] - 0.1 * span[1]),
                )
            };
            if flip {
                std::mem::swap(&mut start, &mut goal);
            }
            rec.states_at(t0, &mut people);
            let clear = people
                .iter()
                .all(|p| (p.position - start).norm() >= 2.0 * d_min);
            last = Some(Draw { t0, start, goal });
            if clear {
                break;
            }
        }
        last.expect("at least one draw")
    }
}

fn run_episode<const D: usize, const N: usize, const P: usize>(
    agent: &mut Agent<D, N, P>,
    rec: &Recording,
    draw: &Draw,
    episode: u64,
    s: &ReplaySettings,
) -> Result<ReplayEpisode> {
    let c = agent.config().clone();
    let (dt, d_min, humans) = (c.dt, c.safety.d_min, c.humans);
    let robot = DoubleIntegrator::<D, N>::new(dt);
    let mut x_r = SVector::<f64, N>::zeros();
    x_r[0] = draw.start[0];
    x_r[1] = draw.start[1];
    let goal = SVector::<f64, D>::from_fn(|i, _| draw.goal[i]);
    let mut tally = Tally::between(d_min, episode, draw.start, draw.goal);
    let mut slots = Slots::new(rec.people.len(), humans);
    let mut observed = vec![HumanObservation::<D, N>::absent(); humans];
    let mut people: Vec<PersonState> = Vec::with_capacity(humans);
    let mut next: Vec<Vector4<f64>> = Vec::with_capacity(humans);
    // The period each person in view came into view (None while out of view).
    let mut since: Vec<Option<usize>> = vec![None; rec.people.len()];
    let mut out = ReplayEpisode {
        episode,
        start_time: draw.t0,
        start: [draw.start[0], draw.start[1]],
        goal: [draw.goal[0], draw.goal[1]],
        steps: 0,
        goal_reached: false,
        time_to_goal_s: None,
        min_distance: f64::INFINITY,
        steps_below_d_min: 0,
        collisions_moving: 0,
        collisions_standing: 0,
        collisions_moving_entering: 0,
        infeasible_steps: 0,
        frozen_steps: 0,
        people_max: 0,
        step_ns: Vec::new(),
        robot_path: Vec::new(),
        people_paths: if s.keep_paths {
            vec![Vec::new(); rec.people.len()]
        } else {
            Vec::new()
        },
        closest: ([f64::NAN; 2], [f64::NAN; 2]),
    };
    let periods = (s.max_time / dt).round() as usize;
    for k in 0..periods {
        let t = draw.t0 + k as f64 * dt;
        rec.states_at(t, &mut people);
        out.people_max = out.people_max.max(people.len());
        // Who left frees their slot; who arrived takes a free one, restarted.
        slots.leave(
            |p| people.iter().any(|q| q.person == p),
            |slot, p| {
                since[p] = None;
                observed[slot] = HumanObservation::absent();
            },
        );
        for q in &people {
            let (slot, arrived) = slots.take(q.person);
            if arrived {
                since[q.person] = Some(k);
                agent.reset_human(slot)?;
            }
            let x = SVector::<f64, N>::from_fn(|i, _| match i {
                0 | 1 => q.position[i],
                _ => q.velocity[i - 2],
            });
            observed[slot] = HumanObservation::without_goal(x);
        }
        let started = std::time::Instant::now();
        let step = agent.step(&Observation {
            robot: x_r,
            robot_goal: goal,
            humans: &observed,
            external_reference: None,
        })?;
        out.step_ns.push(started.elapsed().as_nanos() as u64);
        x_r = robot.step(&x_r, &step.u);
        // Judged on the states after the step: the robot where u took it, the people where
        // the recording has them a period later.
        rec.states_at(t + dt, &mut people);
        next.clear();
        next.extend(
            people
                .iter()
                .map(|q| Vector4::new(q.position[0], q.position[1], q.velocity[0], q.velocity[1])),
        );
        let planar = Vector4::new(x_r[0], x_r[1], x_r[2], x_r[3]);
        let p_r = Vector2::new(x_r[0], x_r[1]);
        let speed = Vector2::new(x_r[2], x_r[3]).norm();
        if let Some(q) = people.iter().min_by(|a, b| {
            (a.position - p_r)
                .norm()
                .total_cmp(&(b.position - p_r).norm())
        }) {
            let d = (q.position - p_r).norm();
            if d < out.min_distance {
                out.closest = ([p_r[0], p_r[1]], [q.position[0], q.position[1]]);
            }
            if d < 0.5 * d_min && speed <= FROZEN_SPEED {
                out.collisions_standing += 1;
            }
            // Someone new a period later has no slot yet: they entered at k + 1.
            let entered = since[q.person].unwrap_or(k + 1);
            if d < 0.5 * d_min && speed > FROZEN_SPEED && ((k + 1 - entered) as f64) * dt < 1.0 {
                out.collisions_moving_entering += 1;
            }
        }
        if s.keep_paths {
            out.robot_path.push([p_r[0], p_r[1]]);
            for path in out.people_paths.iter_mut() {
                path.push([f64::NAN; 2]);
            }
            for q in &people {
                *out.people_paths[q.person].last_mut().expect("pushed") =
                    [q.position[0], q.position[1]];
            }
        }
        let flags = StepFlags {
            infeasible: step.infeasible,
            intervention: step.intervention,
            backstop: step.backstop_phi >= 0.0,
        };
        let reached = tally.record(&planar, &next, flags);
        let r = tally.report();
        out.min_distance = r.min_distance;
        if reached {
            out.time_to_goal_s = Some((k + 1) as f64 * dt);
            break;
        }
    }
    let r = tally.into_report();
    out.steps = r.steps;
    out.goal_reached = r.goal_reached;
    out.steps_below_d_min = r.steps_below_d_min;
    out.collisions_moving = r.collisions_moving;
    out.infeasible_steps = r.infeasible_steps;
    out.frozen_steps = r.frozen_steps;
    Ok(out)
}

/// The report of `episodes` of recording `file`.
pub fn aggregate(file: &str, episodes: &[ReplayEpisode]) -> ReplayReport {
    let mut ns: Vec<u64> = episodes
        .iter()
        .flat_map(|e| e.step_ns.iter().copied())
        .collect();
    ns.sort_unstable();
    let quantile = |q: f64| {
        if ns.is_empty() {
            return f64::NAN;
        }
        let i = ((ns.len() - 1) as f64 * q).round() as usize;
        ns[i] as f64 / 1e3
    };
    let reached: Vec<f64> = episodes.iter().filter_map(|e| e.time_to_goal_s).collect();
    let steps: usize = episodes.iter().map(|e| e.steps).sum();
    let frozen: u64 = episodes.iter().map(|e| e.frozen_steps).sum();
    let sum = |f: fn(&ReplayEpisode) -> u64| episodes.iter().map(f).sum::<u64>();
    let worst = episodes
        .iter()
        .min_by(|a, b| a.min_distance.total_cmp(&b.min_distance));
    ReplayReport {
        file: file.to_string(),
        episodes: episodes.len(),
        people_max: episodes.iter().map(|e| e.people_max).max().unwrap_or(0),
        goals_reached: reached.len(),
        goal_rate: reached.len() as f64 / episodes.len().max(1) as f64,
        mean_time_to_goal_s: if reached.is_empty() {
            f64::NAN
        } else {
            reached.iter().sum::<f64>() / reached.len() as f64
        },
        min_distance: worst.map_or(f64::INFINITY, |w| w.min_distance),
        steps_below_d_min: sum(|e| e.steps_below_d_min),
        collisions_moving: sum(|e| e.collisions_moving),
        collisions_standing: sum(|e| e.collisions_standing),
        collisions_moving_entering: sum(|e| e.collisions_moving_entering),
        infeasible_steps: sum(|e| e.infeasible_steps),
        frozen_steps: frozen,
        frozen_fraction: frozen as f64 / steps.max(1) as f64,
        steps,
        step_us_p50: quantile(0.5),
        step_us_p99: quantile(0.99),
        worst_episode: worst.map(|w| w.episode),
    }
}

/// The SVG figure of an episode run with `keep_paths`: the robot's path, every person's path
/// while in view during the episode, the start and goal, and a d_min circle around the
/// closest person at the closest approach (axes in metres).
pub fn figure(rec: &Recording, e: &ReplayEpisode, d_min: f64) -> String {
    use crate::lab::svg::{figure, Cell, Path, PathPanel};
    let mut paths = vec![Path {
        label: "robot".into(),
        points: e.robot_path.clone(),
        color: 0,
        dashed: false,
    }];
    let mut labelled = false;
    for person in &e.people_paths {
        if person.iter().all(|p| !p[0].is_finite()) {
            continue;
        }
        paths.push(Path {
            label: if labelled {
                String::new()
            } else {
                "people (recorded)".into()
            },
            points: person.clone(),
            color: 3,
            dashed: true,
        });
        labelled = true;
    }
    paths.push(Path {
        label: "goal".into(),
        points: vec![e.goal, e.goal],
        color: 2,
        dashed: false,
    });
    let (lo, hi) = rec.bounds();
    let title = format!(
        "{} episode {} from t = {:.1} s: {}, closest {:.2} m (d_min {d_min} m; x, y in m)",
        rec.name,
        e.episode,
        e.start_time,
        match e.time_to_goal_s {
            Some(t) => format!("goal in {t:.1} s"),
            None => "goal not reached".into(),
        },
        e.min_distance
    );
    let panel = PathPanel {
        title,
        paths,
        circles: vec![(e.closest.1, d_min), (e.closest.1, 0.5 * d_min)],
        goals: Vec::new(),
        bounds: Some([lo[0] - 1.0, hi[0] + 1.0, lo[1] - 1.0, hi[1] + 1.0]),
    };
    figure("", 1, 1, 720.0, 560.0, &[Cell::Paths(panel)])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lab::recording::RecordingOptions;

    fn uni() -> Recording {
        let path = format!(
            "{}/tests/data/eth-ucy/uni_examples.txt",
            env!("CARGO_MANIFEST_DIR")
        );
        Recording::read(std::path::Path::new(&path), &RecordingOptions::default()).unwrap()
    }

    /// Episodes are their seed's and index's alone: the same on one thread or two and when run
    /// alone; each starts away from everyone, ends at its goal or at max_time, and its counts
    /// add up in the report.
    #[test]
    fn episodes_are_reproducible_and_add_up() {
        let rec = uni();
        let mut s = ReplaySettings {
            episodes: 6,
            seed: 3,
            max_time: 30.0,
            ..ReplaySettings::default()
        };
        let one = replay(&rec, &Config::crowd(), &s).unwrap();
        s.threads = 2;
        let two = replay(&rec, &Config::crowd(), &s).unwrap();
        let strip = |v: &[ReplayEpisode]| -> Vec<String> {
            v.iter()
                .map(|e| serde_json::to_string(e).unwrap())
                .collect()
        };
        assert_eq!(strip(&one), strip(&two));
        let alone = replay(
            &rec,
            &Config::crowd(),
            &ReplaySettings {
                first_episode: 4,
                episodes: 1,
                ..s.clone()
            },
        )
        .unwrap();
        assert_eq!(strip(&one[4..5]), strip(&alone));
        let dt = Config::crowd().dt;
        for e in &one {
            assert!(e.steps <= (30.0 / dt).round() as usize);
            assert_eq!(e.goal_reached, e.time_to_goal_s.is_some());
            if let Some(t) = e.time_to_goal_s {
                assert!((t - e.steps as f64 * dt).abs() < 1e-9);
            }
            assert!(e.min_distance.is_finite() && e.people_max > 0);
            assert!((Vector2::from(e.start) - Vector2::from(e.goal)).norm() > 3.0);
        }
        let r = aggregate(&rec.name, &one);
        assert_eq!(r.steps, one.iter().map(|e| e.steps).sum::<usize>());
        assert_eq!(
            r.goals_reached,
            one.iter().filter(|e| e.goal_reached).count()
        );
        let worst = one
            .iter()
            .map(|e| e.min_distance)
            .fold(f64::INFINITY, f64::min);
        assert_eq!(r.min_distance, worst);
        assert!(r.step_us_p50 > 0.0 && r.step_us_p99 >= r.step_us_p50);
    }

    /// The figure draws the robot's path and the people's, with units in its title.
    #[test]
    fn the_figure_shows_the_robot_and_the_people() {
        let rec = uni();
        let s = ReplaySettings {
            episodes: 1,
            max_time: 10.0,
            keep_paths: true,
            ..ReplaySettings::default()
        };
        let e = &replay(&rec, &Config::crowd(), &s).unwrap()[0];
        assert_eq!(e.robot_path.len(), e.steps);
        let svg = figure(&rec, e, 1.0);
        assert!(
            svg.starts_with("<svg") && svg.contains("robot"),
            "{}",
            &svg[..200]
        );
        assert!(svg.contains("people (recorded)") && svg.contains("in m"));
    }
}
