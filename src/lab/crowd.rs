//! The crowd suite: the robot crosses a 16 m x 10 m area full of people, as in the field report
//! of issue 22 (`safehri simulate --person crowd|walkers --humans N`).
//!
//! - Scene: the area is x in [-8, 8], y in [-5, 5]; the robot starts at rest at (-9, 0) and
//!   its goal is (9, 0). N people start at random places in the area, at least d_min + 0.5 m
//!   from the robot's start and `PERSON_SPACING` from each other.
//! - `crowd`: social-force people (Helbing-style). Each walks to a goal on the far side of the
//!   area (so it crosses the robot's path) at `DESIRED_SPEED`, relaxing its velocity with time
//!   constant `RELAXATION`, and is pushed away from the robot and from every other person by
//!   `push(d)` = 2.5 exp((0.6 - d) / 0.8) m/s^2 along the line between them; acceleration
//!   capped at `CROWD_ACCEL`, speed at `CROWD_TOP_SPEED`, a little seeded velocity noise. A
//!   person reaching its goal gets a new one on the other side.
//! - `walkers`: people who walk straight across the robot's path (constant velocity of 1.0 to
//!   1.4 m/s, within 15 degrees of the y axis), reacting to nobody; at the edge of the band
//!   |y| <= `WALKER_EDGE` they turn around and walk back along the same line (re-entering at
//!   the other edge would make people appear from nowhere next to a robot that dodged out of
//!   the area: no monitor could keep them out).
//! - The agent sees every person's state and a goal: a crowd person's true goal; for a walker,
//!   the point `WALKER_GOAL_AHEAD` ahead along its walking direction.
//! - An episode lasts at most `MAX_PERIODS` control periods and ends when the robot comes
//!   within `GOAL_RADIUS` of its goal. Its metrics are those of `CrowdEpisode`, aggregated by
//!   `aggregate` into `CrowdAggregate`.

use crate::agent::{Agent, HumanObservation, Observation};
use crate::any_agent::{with_agent, AnyAgent};
use crate::config::Config;
use crate::dynamics::DoubleIntegrator;
use crate::error::{Error, Result};
use crate::gaussian::standard_normal;
use crate::lab::long_run::{episode_rng, run_indexed};
use crate::lab::people::PersonKind;
use nalgebra::{SVector, Vector2, Vector4};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// Who the robot meets in a run: one person of the long runs' kinds, or a crowd of the
/// configuration's `humans` people (`--person` of `simulate` and `explore-study`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Subject {
    /// One person (`long_run`).
    One(PersonKind),
    /// A crowd (this suite).
    Crowd(CrowdKind),
}

impl Subject {
    /// Its name, as parsed.
    pub fn name(self) -> &'static str {
        match self {
            Subject::One(k) => k.name(),
            Subject::Crowd(k) => k.name(),
        }
    }
}

impl FromStr for Subject {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        if let Ok(k) = s.parse::<PersonKind>() {
            return Ok(Subject::One(k));
        }
        if let Ok(k) = s.parse::<CrowdKind>() {
            return Ok(Subject::Crowd(k));
        }
        let names: Vec<_> = PersonKind::ALL
            .iter()
            .map(|k| k.name())
            .chain(CrowdKind::ALL.iter().map(|k| k.name()))
            .collect();
        Err(format!(
            "unknown person `{s}` (one of: {})",
            names.join(", ")
        ))
    }
}

impl fmt::Display for Subject {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Half the area's length (m): it spans x in [-AREA_X, AREA_X].
pub const AREA_X: f64 = 8.0;
/// Half the area's width (m): it spans y in [-AREA_Y, AREA_Y].
pub const AREA_Y: f64 = 5.0;
/// Where the robot starts, at rest.
pub const ROBOT_START: [f64; 2] = [-9.0, 0.0];
/// The robot's goal.
pub const ROBOT_GOAL: [f64; 2] = [9.0, 0.0];
/// The robot within this distance of its goal (m) has reached it and the episode ends.
pub const GOAL_RADIUS: f64 = 0.5;
/// Control periods of an episode at most (30 s at dt = 0.1 s).
pub const MAX_PERIODS: usize = 300;
/// The robot slower than this (m/s) away from its goal is frozen.
pub const FROZEN_SPEED: f64 = 0.05;
/// People start at least this far apart (m).
pub const PERSON_SPACING: f64 = 0.8;
/// People start at least d_min + this far from the robot's start (m).
pub const START_CLEARANCE: f64 = 0.5;

/// The crowd's desired walking speed (m/s).
pub const DESIRED_SPEED: f64 = 1.2;
/// The crowd's relaxation time (s): acceleration (v_des e_goal - v) / RELAXATION.
pub const RELAXATION: f64 = 0.5;
/// Strength A of the social push (m/s^2 at distance PUSH_RANGE).
pub const PUSH_STRENGTH: f64 = 2.5;
/// Range r of the social push (m): two radii of 0.3 m.
pub const PUSH_RANGE: f64 = 0.6;
/// Decay length B of the social push (m).
pub const PUSH_DECAY: f64 = 0.8;
/// The crowd's top speed (m/s), below the backstop's `human.v_max` (1.8 m/s by default).
pub const CROWD_TOP_SPEED: f64 = 1.6;
/// The crowd's acceleration limit (m/s^2).
pub const CROWD_ACCEL: f64 = 4.0;
/// Standard deviation of the crowd's velocity noise per step and axis (m/s).
pub const CROWD_NOISE_STD: f64 = 0.01;
/// Goals are drawn on the far side of the area, |y| in this range.
pub const GOAL_BAND: (f64, f64) = (3.5, AREA_Y);

/// The walkers' speeds are drawn in this range (m/s).
pub const WALKER_SPEEDS: (f64, f64) = (1.0, 1.4);
/// The walkers' headings are within this angle of the y axis (rad, 15 degrees).
pub const WALKER_HEADING: f64 = 15.0 * std::f64::consts::PI / 180.0;
/// A walker reaching |y| = WALKER_EDGE turns around (m).
pub const WALKER_EDGE: f64 = 6.0;
/// The goal the agent is told about for a walker lies this far ahead along its walking
/// direction (m): at the nominal gains (k1_p = 0.25, k1_v = 1) a person 5 m from its goal
/// walks at 1.25 m/s, the walkers' speed.
pub const WALKER_GOAL_AHEAD: f64 = 5.0;

/// The social push at distance `d` (m/s^2): PUSH_STRENGTH exp((PUSH_RANGE - d) / PUSH_DECAY).
pub fn push(d: f64) -> f64 {
    PUSH_STRENGTH * ((PUSH_RANGE - d) / PUSH_DECAY).exp()
}

/// Which crowd.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CrowdKind {
    /// Social-force people walking across the area, avoiding the robot and each other.
    Crowd,
    /// People walking straight across at constant velocity, reacting to nobody.
    Walkers,
}

impl CrowdKind {
    /// Every kind.
    pub const ALL: [CrowdKind; 2] = [CrowdKind::Crowd, CrowdKind::Walkers];

    /// The command-line name.
    pub fn name(self) -> &'static str {
        match self {
            CrowdKind::Crowd => "crowd",
            CrowdKind::Walkers => "walkers",
        }
    }
}

impl fmt::Display for CrowdKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for CrowdKind {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        CrowdKind::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| format!("unknown crowd `{s}` (one of: crowd, walkers)"))
    }
}

/// The people of one episode: states [p; v] and goals, stepped together.
#[derive(Clone, Debug, PartialEq)]
pub struct Crowd {
    /// Which crowd.
    pub kind: CrowdKind,
    /// Time step (s).
    pub dt: f64,
    /// A of the social push (PUSH_STRENGTH; 0 turns the push off, for comparisons).
    pub push_strength: f64,
    /// Each person's state [p; v].
    pub states: Vec<Vector4<f64>>,
    /// Each person's goal (the crowd's; a walker's is unused: see `observed_goal`).
    pub goals: Vec<Vector2<f64>>,
    /// Scratch: the accelerations of a step (all computed before anyone moves).
    accel: Vec<Vector2<f64>>,
}

fn position(x: &Vector4<f64>) -> Vector2<f64> {
    Vector2::new(x[0], x[1])
}

fn velocity(x: &Vector4<f64>) -> Vector2<f64> {
    Vector2::new(x[2], x[3])
}

/// A goal on the far side of the area from height `y` (either side from y = 0).
fn far_goal<R: Rng>(y: f64, rng: &mut R) -> Vector2<f64> {
    let side = if y > 0.0 || (y == 0.0 && rng.random::<bool>()) {
        -1.0
    } else {
        1.0
    };
    Vector2::new(
        rng.random_range(-AREA_X..=AREA_X),
        side * rng.random_range(GOAL_BAND.0..=GOAL_BAND.1),
    )
}

/// `v` scaled down to norm `top` if longer.
fn cap(v: Vector2<f64>, top: f64) -> Vector2<f64> {
    let n = v.norm();
    if n > top {
        v * (top / n)
    } else {
        v
    }
}

impl Crowd {
    /// An empty crowd of `kind` stepping every `dt` (add people with `add`).
    pub fn new(kind: CrowdKind, dt: f64) -> Self {
        Crowd {
            kind,
            dt,
            push_strength: PUSH_STRENGTH,
            states: Vec::new(),
            goals: Vec::new(),
            accel: Vec::new(),
        }
    }

    /// Adds a person at state `x` heading for `goal`.
    pub fn add(&mut self, x: Vector4<f64>, goal: Vector2<f64>) {
        self.states.push(x);
        self.goals.push(goal);
        self.accel.push(Vector2::zeros());
    }

    /// Draws `n` people of `kind` in the area: at least `d_min + START_CLEARANCE` from the
    /// robot's start and `PERSON_SPACING` from each other; the crowd at rest with a goal on
    /// the far side, the walkers at their walking velocity.
    pub fn draw<R: Rng>(
        kind: CrowdKind,
        n: usize,
        d_min: f64,
        dt: f64,
        rng: &mut R,
    ) -> Result<Self> {
        let mut crowd = Crowd::new(kind, dt);
        crowd.states.reserve(n);
        let start = Vector2::new(ROBOT_START[0], ROBOT_START[1]);
        for _ in 0..n {
            let mut placed = None;
            for _ in 0..100_000 {
                let p = Vector2::new(
                    rng.random_range(-AREA_X..=AREA_X),
                    rng.random_range(-AREA_Y..=AREA_Y),
                );
                let clear = (p - start).norm() >= d_min + START_CLEARANCE
                    && crowd
                        .states
                        .iter()
                        .all(|q| (p - position(q)).norm() >= PERSON_SPACING);
                if clear {
                    placed = Some(p);
                    break;
                }
            }
            let Some(p) = placed else {
                return Err(Error::config(
                    "humans",
                    format!(
                        "no room for {n} people {PERSON_SPACING} m apart in the crowd's area \
                         away from the robot's start (d_min = {d_min})"
                    ),
                ));
            };
            match kind {
                CrowdKind::Crowd => {
                    let goal = far_goal(p.y, rng);
                    crowd.add(Vector4::new(p.x, p.y, 0.0, 0.0), goal);
                }
                CrowdKind::Walkers => {
                    let v = Self::walker_velocity(rng);
                    crowd.add(Vector4::new(p.x, p.y, v.x, v.y), p);
                }
            }
        }
        Ok(crowd)
    }

    /// A walker's velocity: speed in WALKER_SPEEDS, up or down the y axis within WALKER_HEADING.
    fn walker_velocity<R: Rng>(rng: &mut R) -> Vector2<f64> {
        let speed = rng.random_range(WALKER_SPEEDS.0..=WALKER_SPEEDS.1);
        let angle = rng.random_range(-WALKER_HEADING..=WALKER_HEADING);
        let side = if rng.random::<bool>() { 1.0 } else { -1.0 };
        Vector2::new(speed * angle.sin(), side * speed * angle.cos())
    }

    /// People in the crowd.
    pub fn len(&self) -> usize {
        self.states.len()
    }

    /// No people.
    pub fn is_empty(&self) -> bool {
        self.states.is_empty()
    }

    /// The goal the robot is told about for person `i`: the crowd's true goal; a point
    /// WALKER_GOAL_AHEAD ahead along a walker's direction.
    pub fn observed_goal(&self, i: usize) -> Vector2<f64> {
        let x = &self.states[i];
        match self.kind {
            CrowdKind::Crowd => self.goals[i],
            CrowdKind::Walkers => {
                let v = velocity(x);
                let n = v.norm();
                if n < 1e-12 {
                    position(x)
                } else {
                    position(x) + v * (WALKER_GOAL_AHEAD / n)
                }
            }
        }
    }

    /// Social-force acceleration of crowd person `i` (m/s^2), capped at CROWD_ACCEL: the
    /// drive (DESIRED_SPEED e_goal - v) / RELAXATION plus `push` from every other person and
    /// from the robot at `robot` (when there is one), each along the line from them to `i`.
    pub fn acceleration(&self, i: usize, robot: Option<&Vector2<f64>>) -> Vector2<f64> {
        let x = &self.states[i];
        let p = position(x);
        let to_goal = self.goals[i] - p;
        let dist = to_goal.norm();
        let desired = if dist > 1e-12 {
            to_goal * (DESIRED_SPEED / dist)
        } else {
            Vector2::zeros()
        };
        let mut a = (desired - velocity(x)) / RELAXATION;
        let away = |from: Vector2<f64>| {
            let off = p - from;
            let d = off.norm();
            if d > 1e-12 {
                off * (self.push_strength * ((PUSH_RANGE - d) / PUSH_DECAY).exp() / d)
            } else {
                Vector2::zeros()
            }
        };
        for (j, other) in self.states.iter().enumerate() {
            if j != i {
                a += away(position(other));
            }
        }
        if let Some(r) = robot {
            a += away(*r);
        }
        cap(a, CROWD_ACCEL)
    }

    /// Person `i`'s state after one period without the crowd's noise (the robot at
    /// `robot`): the held-out error's target.
    pub fn next_mean(&self, i: usize, robot: Option<&Vector2<f64>>) -> Vector4<f64> {
        let (x, dt) = (&self.states[i], self.dt);
        match self.kind {
            CrowdKind::Crowd => {
                let a = self.acceleration(i, robot);
                let p = position(x) + velocity(x) * dt + a * (0.5 * dt * dt);
                let v = cap(velocity(x) + a * dt, CROWD_TOP_SPEED);
                Vector4::new(p.x, p.y, v.x, v.y)
            }
            CrowdKind::Walkers => walker_next(x, dt),
        }
    }

    /// One period: every person moves (the crowd on the positions before anyone moved, pushed
    /// by the robot at `robot` when given; the walkers ignore it). Randomness from `rng`: the
    /// crowd's noise and new goals (the walkers draw nothing). Allocates nothing.
    pub fn step<R: Rng>(&mut self, robot: Option<&Vector2<f64>>, rng: &mut R) {
        let dt = self.dt;
        match self.kind {
            CrowdKind::Crowd => {
                for i in 0..self.states.len() {
                    self.accel[i] = self.acceleration(i, robot);
                }
                for i in 0..self.states.len() {
                    let x = &mut self.states[i];
                    let a = self.accel[i];
                    let mut v = velocity(x) + a * dt;
                    let p = position(x) + velocity(x) * dt + a * (0.5 * dt * dt);
                    v.x += CROWD_NOISE_STD * standard_normal(rng);
                    v.y += CROWD_NOISE_STD * standard_normal(rng);
                    let v = cap(v, CROWD_TOP_SPEED);
                    *x = Vector4::new(p.x, p.y, v.x, v.y);
                    if (p - self.goals[i]).norm() < GOAL_RADIUS {
                        self.goals[i] = far_goal(p.y, rng);
                    }
                }
            }
            CrowdKind::Walkers => {
                for x in self.states.iter_mut() {
                    *x = walker_next(x, dt);
                }
            }
        }
    }
}

/// What an episode runs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CrowdSettings {
    /// Which crowd (its size is the configuration's `humans`).
    pub kind: CrowdKind,
    /// Control periods at most (the episode ends earlier at the goal).
    pub periods: usize,
    /// Periods of the held-out crossing that scores the final models
    /// (`CrowdEpisode::heldout_error`; 0: not measured).
    #[serde(default)]
    pub heldout_steps: usize,
}

impl CrowdSettings {
    /// An episode of `kind` of at most MAX_PERIODS periods, no held-out error.
    pub fn new(kind: CrowdKind) -> Self {
        CrowdSettings {
            kind,
            periods: MAX_PERIODS,
            heldout_steps: 0,
        }
    }
}

/// Periods of the held-out crossing `explore-study` scores crowd models on.
pub const HELDOUT_STEPS: usize = 100;

/// A walker one period on: straight on, mirrored at the band's edge (walking back the way it
/// came).
fn walker_next(x: &Vector4<f64>, dt: f64) -> Vector4<f64> {
    let mut x = *x;
    x[0] += dt * x[2];
    x[1] += dt * x[3];
    if x[1].abs() > WALKER_EDGE && x[3] * x[1] > 0.0 {
        let edge = x[1].signum() * WALKER_EDGE;
        x[0] -= 2.0 * (x[1] - edge) * x[2] / x[3];
        x[1] = 2.0 * edge - x[1];
        x[2] = -x[2];
        x[3] = -x[3];
    }
    x
}

/// What one episode produced. Every count is over the steps run, each judged on the states
/// after the step.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CrowdEpisode {
    /// Episode index (with the run's seed, all it takes to replay it).
    pub episode: u64,
    /// Control periods run.
    pub steps: usize,
    /// The robot came within GOAL_RADIUS of its goal (which ended the episode).
    pub goal_reached: bool,
    /// Steps where the robot was slower than FROZEN_SPEED away from its goal.
    pub frozen_steps: u64,
    /// Smallest robot-person distance (m).
    pub min_distance: f64,
    /// Steps where someone was closer than d_min.
    pub steps_below_d_min: u64,
    /// Steps where the monitor found no control satisfying every constraint.
    pub infeasible_steps: u64,
    /// Steps where the monitor changed the reference.
    pub interventions: u64,
    /// Steps where the backstop's index was non-negative.
    pub backstop_steps: u64,
    /// Steps where someone was closer than d_min / 2 while the robot moved faster than
    /// FROZEN_SPEED.
    pub collisions_moving: u64,
    /// Distance travelled by the robot (m).
    pub robot_travel: f64,
    /// Mean 1-step error of the final models (slot i's on person i) on a held-out crossing:
    /// another crowd of the same kind and size, the robot on its risk-neutral feedback from
    /// the start towards the goal without the monitor, targets the noise-free next states
    /// (as the long runs' held-out error); None (and not written) unless measured.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub heldout_error: Option<f64>,
    /// The same people continuing: the final models on this episode's crowd over the next
    /// `heldout_steps` periods after it ended, the robot on its feedback from where it
    /// stopped (measured with `heldout_error`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub heldout_error_same: Option<f64>,
}

/// What the agent said about a step, for `Tally::record`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepFlags {
    /// `StepOutput::infeasible`.
    pub infeasible: bool,
    /// `StepOutput::intervention`.
    pub intervention: bool,
    /// The backstop's index was non-negative.
    pub backstop: bool,
}

/// The metrics of an episode, accumulated step by step.
#[derive(Clone, Debug, PartialEq)]
pub struct Tally {
    d_min: f64,
    goal: Vector2<f64>,
    last: Vector2<f64>,
    report: CrowdEpisode,
}

impl Tally {
    /// Episode `episode` of a robot starting at ROBOT_START with goal ROBOT_GOAL, minimum
    /// distance `d_min`.
    pub fn new(d_min: f64, episode: u64) -> Self {
        Self::between(
            d_min,
            episode,
            Vector2::new(ROBOT_START[0], ROBOT_START[1]),
            Vector2::new(ROBOT_GOAL[0], ROBOT_GOAL[1]),
        )
    }

    /// Episode `episode` of a robot starting at `start` with goal `goal` (`replay`).
    pub fn between(d_min: f64, episode: u64, start: Vector2<f64>, goal: Vector2<f64>) -> Self {
        Tally {
            d_min,
            goal,
            last: start,
            report: CrowdEpisode {
                episode,
                steps: 0,
                goal_reached: false,
                frozen_steps: 0,
                min_distance: f64::INFINITY,
                steps_below_d_min: 0,
                infeasible_steps: 0,
                interventions: 0,
                backstop_steps: 0,
                collisions_moving: 0,
                robot_travel: 0.0,
                heldout_error: None,
                heldout_error_same: None,
            },
        }
    }

    /// Counts a step that ended with the robot at `robot` and the people at `people`; true
    /// when the robot has reached its goal (the episode ends).
    pub fn record(
        &mut self,
        robot: &Vector4<f64>,
        people: &[Vector4<f64>],
        flags: StepFlags,
    ) -> bool {
        let r = &mut self.report;
        let p = position(robot);
        let speed = velocity(robot).norm();
        let d = people
            .iter()
            .map(|x| (p - position(x)).norm())
            .fold(f64::INFINITY, f64::min);
        let reached = (p - self.goal).norm() < GOAL_RADIUS;
        r.steps += 1;
        r.robot_travel += (p - self.last).norm();
        self.last = p;
        r.min_distance = r.min_distance.min(d);
        r.steps_below_d_min += (d < self.d_min) as u64;
        r.collisions_moving += (d < 0.5 * self.d_min && speed > FROZEN_SPEED) as u64;
        r.frozen_steps += (!reached && speed < FROZEN_SPEED) as u64;
        r.infeasible_steps += flags.infeasible as u64;
        r.interventions += flags.intervention as u64;
        r.backstop_steps += flags.backstop as u64;
        r.goal_reached |= reached;
        reached
    }

    /// The metrics so far.
    pub fn report(&self) -> &CrowdEpisode {
        &self.report
    }

    /// The metrics.
    pub fn into_report(self) -> CrowdEpisode {
        self.report
    }
}

fn to_state<const N: usize>(x: &Vector4<f64>) -> SVector<f64, N> {
    SVector::from_fn(|i, _| x[i])
}

fn to_planar<const N: usize>(x: &SVector<f64, N>) -> Vector4<f64> {
    Vector4::from_fn(|i, _| x[i])
}

/// Runs `agent` (planar, its `humans` people) through one episode of `settings` drawn from
/// `rng`; the crowd's randomness comes from `rng` too. The per-step loop allocates nothing:
/// every buffer is sized when the crowd is drawn.
pub fn run_crowd<const D: usize, const N: usize, const P: usize>(
    agent: &mut Agent<D, N, P>,
    settings: &CrowdSettings,
    episode: u64,
    rng: &mut ChaCha8Rng,
) -> Result<CrowdEpisode> {
    if D != 2 {
        return Err(Error::config(
            "dim",
            format!("the crowd suite is planar (dim = 2), got dim = {D}"),
        ));
    }
    let c = agent.config();
    let (dt, d_min, humans) = (c.dt, c.safety.d_min, c.humans);
    // The held-out crowd from a stream of its own, fixed before the episode (whose draws
    // depend on the robot's path), as the long runs' held-out rollouts.
    let mut heldout_rng = rng.clone();
    heldout_rng.set_stream(HELDOUT_STREAM);
    let mut crowd = Crowd::draw(settings.kind, humans, d_min, dt, rng)?;
    let robot = DoubleIntegrator::<D, N>::new(dt);
    let start = Vector4::new(ROBOT_START[0], ROBOT_START[1], 0.0, 0.0);
    let mut x_r = to_state::<N>(&start);
    let g_r = SVector::<f64, D>::from_fn(|i, _| ROBOT_GOAL[i]);
    let mut observed = vec![HumanObservation::<D, N>::absent(); humans];
    let mut tally = Tally::new(d_min, episode);
    for _ in 0..settings.periods {
        for (i, o) in observed.iter_mut().enumerate() {
            let g = crowd.observed_goal(i);
            *o = HumanObservation::new(
                to_state::<N>(&crowd.states[i]),
                SVector::from_fn(|k, _| g[k]),
            );
        }
        let out = agent.step(&Observation {
            robot: x_r,
            robot_goal: g_r,
            humans: &observed,
            external_reference: None,
        })?;
        crowd.step(Some(&Vector2::new(x_r[0], x_r[1])), rng);
        x_r = robot.step(&x_r, &out.u);
        let flags = StepFlags {
            infeasible: out.infeasible,
            intervention: out.intervention,
            backstop: out.backstop_phi >= 0.0,
        };
        if tally.record(&to_planar(&x_r), &crowd.states, flags) {
            break;
        }
    }
    let mut report = tally.into_report();
    if settings.heldout_steps > 0 {
        let mut other = Crowd::draw(settings.kind, humans, d_min, dt, &mut heldout_rng)?;
        let start = to_state::<N>(&Vector4::new(ROBOT_START[0], ROBOT_START[1], 0.0, 0.0));
        let steps = settings.heldout_steps;
        report.heldout_error = Some(score_models(
            agent,
            &mut other,
            start,
            steps,
            &mut heldout_rng,
        ));
        report.heldout_error_same = Some(score_models(
            agent,
            &mut crowd,
            x_r,
            steps,
            &mut heldout_rng,
        ));
    }
    Ok(report)
}

/// The stream of an episode's generator its held-out crowd is drawn from.
const HELDOUT_STREAM: u64 = 0x4e1d;

/// Mean 1-step error of `agent`'s models now (slot i's on person i of `crowd`) over `steps`
/// periods of `crowd` from the robot state `x_r`, the robot on its risk-neutral feedback
/// towards its goal without the monitor; targets the noise-free next states.
fn score_models<const D: usize, const N: usize, const P: usize>(
    agent: &Agent<D, N, P>,
    crowd: &mut Crowd,
    mut x_r: SVector<f64, N>,
    steps: usize,
    rng: &mut ChaCha8Rng,
) -> f64 {
    let c = agent.config();
    let (dt, humans) = (c.dt, c.humans);
    // Each slot's model, cloned for its features (the network's read a history).
    let mut models: Vec<_> = (0..humans)
        .filter_map(|i| agent.model(i).cloned())
        .collect();
    let robot = DoubleIntegrator::<D, N>::new(dt);
    let g_r = SVector::<f64, D>::from_fn(|i, _| ROBOT_GOAL[i]);
    let (mut sum, mut n) = (0.0, 0usize);
    for _ in 0..steps {
        let p_r = Vector2::new(x_r[0], x_r[1]);
        for (i, model) in models.iter_mut().enumerate() {
            let x_h = to_state::<N>(&crowd.states[i]);
            let g = crowd.observed_goal(i);
            let phi = model.regressor(&x_h, &x_r, &SVector::from_fn(|k, _| g[k]));
            let next = to_state::<N>(&crowd.next_mean(i, Some(&p_r)));
            sum += (next - model.predict(&x_h, &phi)).norm();
            n += 1;
        }
        let u = crate::explore::risk_neutral_in_box::<D, N>(&x_r, &g_r, &c.robot, dt);
        crowd.step(Some(&p_r), rng);
        x_r = robot.step(&x_r, &u);
    }
    if n > 0 {
        sum / n as f64
    } else {
        f64::NAN
    }
}

/// Episode `episode` of a crowd run of `config` seeded `seed`, alone: the agent's seed, the
/// crowd and its randomness come from `episode_rng(seed, episode)`, so it is the same
/// whatever runs it (`run_crowd_episodes` on any number of threads, a replay).
pub fn run_crowd_episode(
    config: &Config,
    settings: &CrowdSettings,
    seed: u64,
    episode: u64,
) -> Result<CrowdEpisode> {
    let mut rng = episode_rng(seed, episode);
    let mut c = config.clone();
    c.seed = rng.random();
    if c.dim != 2 {
        return Err(Error::config(
            "dim",
            format!("the crowd suite is planar (dim = 2), got dim = {}", c.dim),
        ));
    }
    let mut agent = AnyAgent::new(c)?;
    with_agent!(&mut agent, a => run_crowd(a.as_mut(), settings, episode, &mut rng))
}

/// Episodes `first..first + count` of a crowd run of `config` seeded `seed` on `threads`
/// threads (`long_run::run_indexed`), in order; the result does not depend on the thread
/// count. `progress(1)` after each episode.
pub fn run_crowd_episodes(
    config: &Config,
    settings: &CrowdSettings,
    first: u64,
    count: usize,
    seed: u64,
    threads: usize,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<Vec<CrowdEpisode>> {
    config.validate()?;
    if config.dim != 2 {
        return Err(Error::config(
            "dim",
            format!(
                "the crowd suite is planar (dim = 2), got dim = {}",
                config.dim
            ),
        ));
    }
    run_indexed(count, threads, &|i| {
        let r = run_crowd_episode(config, settings, seed, first + i as u64);
        progress(1);
        r
    })
}

/// The episode that came closest to someone.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WorstEpisode {
    /// Its index: `--seed S --first-episode <episode> --episodes 1` replays it.
    pub episode: u64,
    /// Its smallest robot-person distance (m).
    pub min_distance: f64,
    /// Its steps.
    pub steps: usize,
    /// Whether it reached the goal.
    pub goal_reached: bool,
}

/// Aggregate of crowd episodes: sums of the counts, the smallest distance, rates.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CrowdAggregate {
    /// Episodes.
    pub episodes: usize,
    /// Control periods run.
    pub steps: usize,
    /// Episodes that reached the goal.
    pub goals_reached: u64,
    /// goals_reached / episodes.
    pub goal_rate: f64,
    /// Mean steps of the episodes that reached the goal (NaN, written null, when none did).
    pub mean_steps_to_goal: f64,
    /// Steps where the robot was frozen (slower than FROZEN_SPEED away from its goal).
    pub frozen_steps: u64,
    /// frozen_steps / steps.
    pub frozen_fraction: f64,
    /// Smallest robot-person distance over every step (m).
    pub min_distance: f64,
    /// Steps where someone was closer than d_min.
    pub steps_below_d_min: u64,
    /// Episodes that came closer than d_min at some step.
    pub episodes_below_d_min: u64,
    /// Episodes that came closer than 0.9 d_min at some step.
    pub episodes_below_0_9_d_min: u64,
    /// Steps where the monitor found no control satisfying every constraint.
    pub infeasible_steps: u64,
    /// Steps where the monitor changed the reference.
    pub interventions: u64,
    /// Steps where the backstop's index was non-negative.
    pub backstop_steps: u64,
    /// Steps where someone was closer than d_min / 2 while the robot moved.
    pub collisions_moving: u64,
    /// Distance travelled by the robot (m).
    pub robot_travel: f64,
    /// The episode of the smallest distance (the first of equals); None without episodes.
    pub worst_episode: Option<WorstEpisode>,
}

/// Aggregates crowd episodes of an agent with minimum distance `d_min`.
pub fn aggregate(runs: &[CrowdEpisode], d_min: f64) -> CrowdAggregate {
    let sum = |f: fn(&CrowdEpisode) -> u64| runs.iter().map(f).sum::<u64>();
    let steps: usize = runs.iter().map(|r| r.steps).sum();
    let goals = runs.iter().filter(|r| r.goal_reached).count() as u64;
    let frozen = sum(|r| r.frozen_steps);
    let ratio = |a: f64, b: f64| if b > 0.0 { a / b } else { f64::NAN };
    let goal_steps: usize = runs
        .iter()
        .filter(|r| r.goal_reached)
        .map(|r| r.steps)
        .sum();
    let worst = runs
        .iter()
        .reduce(|w, r| {
            if r.min_distance < w.min_distance {
                r
            } else {
                w
            }
        })
        .map(|r| WorstEpisode {
            episode: r.episode,
            min_distance: r.min_distance,
            steps: r.steps,
            goal_reached: r.goal_reached,
        });
    CrowdAggregate {
        episodes: runs.len(),
        steps,
        goals_reached: goals,
        goal_rate: ratio(goals as f64, runs.len() as f64),
        mean_steps_to_goal: ratio(goal_steps as f64, goals as f64),
        frozen_steps: frozen,
        frozen_fraction: ratio(frozen as f64, steps as f64),
        min_distance: runs
            .iter()
            .map(|r| r.min_distance)
            .fold(f64::INFINITY, f64::min),
        steps_below_d_min: sum(|r| r.steps_below_d_min),
        episodes_below_d_min: runs.iter().filter(|r| r.min_distance < d_min).count() as u64,
        episodes_below_0_9_d_min: runs.iter().filter(|r| r.min_distance < 0.9 * d_min).count()
            as u64,
        infeasible_steps: sum(|r| r.infeasible_steps),
        interventions: sum(|r| r.interventions),
        backstop_steps: sum(|r| r.backstop_steps),
        collisions_moving: sum(|r| r.collisions_moving),
        robot_travel: runs.iter().map(|r| r.robot_travel).sum(),
        worst_episode: worst,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-12
    }

    #[test]
    fn the_push_has_the_hand_computed_values() {
        assert!(close(push(0.6), 2.5));
        assert!(close(push(1.4), 2.5 * (-1.0f64).exp()));
        assert!(close(push(0.0), 2.5 * 0.75f64.exp()));
        assert!(close(push(2.2), 2.5 * (-2.0f64).exp()));
    }

    #[test]
    fn the_acceleration_is_drive_plus_pushes_by_hand() {
        let mut c = Crowd::new(CrowdKind::Crowd, 0.1);
        // Person 0 at rest at the origin, goal 10 m up: drive 1.2 / 0.5 = 2.4 m/s^2 up.
        c.add(Vector4::new(0.0, 0.0, 0.0, 0.0), Vector2::new(0.0, 10.0));
        // Person 1 at (1.4, 0): pushes person 0 by 2.5 e^-1 = 0.9197 to the left.
        c.add(Vector4::new(1.4, 0.0, 0.0, 0.0), Vector2::new(1.4, -10.0));
        let a = c.acceleration(0, None);
        assert!(close(a.x, -2.5 * (-1.0f64).exp()) && close(a.y, 2.4), "{a}");
        // The robot at (0, -2.2) adds 2.5 e^-2 = 0.3383 up.
        let a = c.acceleration(0, Some(&Vector2::new(0.0, -2.2)));
        assert!(close(a.y, 2.4 + 2.5 * (-2.0f64).exp()), "{a}");
        // Walking at 1 m/s up, the drive is (1.2 - 1) / 0.5 = 0.4.
        c.states[0][3] = 1.0;
        assert!(close(c.acceleration(0, None).y, 0.4));
        // Person 1 is pushed the other way by the same amount; its drive is 2.4 down.
        let b = c.acceleration(1, None);
        assert!(close(b.x, 2.5 * (-1.0f64).exp()) && close(b.y, -2.4), "{b}");
        // A push too large is capped at CROWD_ACCEL.
        c.states[1] = Vector4::new(0.05, 0.0, 0.0, 0.0);
        assert!(close(c.acceleration(0, None).norm(), CROWD_ACCEL));
        // Without the push only the drive is left.
        c.push_strength = 0.0;
        assert!(close(c.acceleration(0, None).x, 0.0));
    }

    #[test]
    fn people_start_apart_and_clear_of_the_robot_and_crowd_goals_are_across() {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        for kind in CrowdKind::ALL {
            let c = Crowd::draw(kind, 64, 2.0, 0.1, &mut rng).unwrap();
            assert_eq!(c.len(), 64);
            let start = Vector2::new(ROBOT_START[0], ROBOT_START[1]);
            for (i, x) in c.states.iter().enumerate() {
                let p = position(x);
                assert!(p.x.abs() <= AREA_X && p.y.abs() <= AREA_Y);
                assert!((p - start).norm() >= 2.5);
                for y in &c.states[..i] {
                    assert!((p - position(y)).norm() >= PERSON_SPACING);
                }
                if kind == CrowdKind::Crowd {
                    assert!(c.goals[i].y * p.y <= 0.0 && c.goals[i].y.abs() >= GOAL_BAND.0);
                } else {
                    let s = velocity(x).norm();
                    assert!((WALKER_SPEEDS.0..=WALKER_SPEEDS.1).contains(&s));
                    assert!(velocity(x).x.abs() <= s * WALKER_HEADING.sin() + 1e-12);
                }
            }
        }
        // No room: an error naming the setting, not an endless loop.
        let err = Crowd::draw(CrowdKind::Crowd, 10, 40.0, 0.1, &mut rng).unwrap_err();
        assert!(err.to_string().contains("humans"), "{err}");
    }

    #[test]
    fn the_crowd_stays_under_its_limits_and_walkers_turn_around() {
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let mut c = Crowd::draw(CrowdKind::Crowd, 16, 2.0, 0.1, &mut rng).unwrap();
        let robot = Vector2::new(0.0, 0.0);
        let mut goals_changed = 0;
        for _ in 0..600 {
            let before = c.clone();
            let goals = c.goals.clone();
            c.step(Some(&robot), &mut rng);
            for (x0, x1) in before.states.iter().zip(&c.states) {
                assert!(velocity(x1).norm() <= CROWD_TOP_SPEED + 1e-12);
                // Acceleration within the cap, plus the noise.
                let dv = (velocity(x1) - velocity(x0)).norm() / 0.1;
                assert!(dv <= CROWD_ACCEL + 1.0, "{dv}");
            }
            goals_changed += goals.iter().zip(&c.goals).filter(|(a, b)| a != b).count();
        }
        assert!(goals_changed > 16, "{goals_changed}");
        let mut w = Crowd::new(CrowdKind::Walkers, 0.1);
        w.add(Vector4::new(1.0, 5.85, 0.5, 1.0), Vector2::zeros());
        let ahead = Vector2::new(0.5, 1.0) * (WALKER_GOAL_AHEAD / 1.25f64.sqrt());
        assert_eq!(w.observed_goal(0), Vector2::new(1.0, 5.85) + ahead);
        w.step(None, &mut rng);
        assert!(close(w.states[0][1], 5.95) && close(w.states[0][0], 1.05));
        // 0.05 m beyond the edge: mirrored to 5.95, back along its line (x 1.10 - 0.05).
        w.step(None, &mut rng);
        let x = w.states[0];
        assert!(close(x[1], 5.95) && close(x[0], 1.05), "{x}");
        assert!(x[2] == -0.5 && x[3] == -1.0, "{x}");
    }
}
