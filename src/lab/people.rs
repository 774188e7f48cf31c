//! The people of the experiments: a suite of simulated persons, inside and outside the
//! robot's model class, for long runs and safety campaigns.
//!
//! - `model`: the potential-field person of eq. u_H_sim (exactly in the model class), process
//!   noise of variance 1e-4 per state entry.
//! - `noisy`: the same person with 100 times the process noise (1e-2).
//! - `erratic`: walks towards a goal, and at random times (on average every 1.5 s) stops,
//!   turns to a random heading or sprints; speeds up to 1.7 m/s, acceleration up to 4 m/s^2.
//! - `walker`: walks straight at the robot at 1.5 m/s (acceleration up to 4 m/s^2).
//!
//! The erratic person and the walker are outside the model class; all but `model`/`noisy`
//! stay slower than the robot's 2 m/s, the backstop's assumption (`human.v_max` = 1.8 m/s).

use crate::config::HumanParams;
use crate::dynamics::DoubleIntegrator;
use crate::gaussian::standard_normal;
use crate::lab::potential_field::PotentialFieldHuman;
use nalgebra::SVector;
use rand::Rng;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// Which person of the suite.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PersonKind {
    /// The potential-field person (the model class), noise 1e-4.
    Model,
    /// The potential-field person with noise 1e-2.
    Noisy,
    /// Stops, turns and sprints at random.
    Erratic,
    /// Walks straight at the robot at 1.5 m/s.
    Walker,
}

impl PersonKind {
    /// Every kind, in the order of the tables.
    pub const ALL: [PersonKind; 4] = [
        PersonKind::Model,
        PersonKind::Noisy,
        PersonKind::Erratic,
        PersonKind::Walker,
    ];

    /// The config-style name.
    pub fn name(self) -> &'static str {
        match self {
            PersonKind::Model => "model",
            PersonKind::Noisy => "noisy",
            PersonKind::Erratic => "erratic",
            PersonKind::Walker => "walker",
        }
    }

    /// Whether this person is always slower than `speed` (m/s).
    pub fn slower_than(self, speed: f64) -> bool {
        match self {
            PersonKind::Model | PersonKind::Noisy => false,
            PersonKind::Erratic => ERRATIC_SPRINT < speed,
            PersonKind::Walker => WALKER_SPEED < speed,
        }
    }
}

impl fmt::Display for PersonKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for PersonKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        PersonKind::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| {
                let names: Vec<_> = PersonKind::ALL.iter().map(|k| k.name()).collect();
                format!("unknown person `{s}` (one of: {})", names.join(", "))
            })
    }
}

/// Process noise of the model-class person (variance per state entry).
pub const MODEL_NOISE: f64 = 1e-4;
/// Process noise of the noisy person.
pub const NOISY_NOISE: f64 = 1e-2;
/// The erratic person's sprint speed (m/s).
pub const ERRATIC_SPRINT: f64 = 1.7;
/// The walker's speed (m/s).
pub const WALKER_SPEED: f64 = 1.5;
/// Acceleration limit of the erratic person and the walker (m/s^2).
pub const PERSON_ACCEL: f64 = 4.0;
/// Mean time between the erratic person's decisions (s).
pub const ERRATIC_DWELL: f64 = 1.5;
/// Small velocity noise of the out-of-class people (variance per velocity entry).
const MOTION_NOISE: f64 = 1e-4;

/// What the erratic person is doing.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Mode<const D: usize> {
    /// Towards the goal at this speed.
    Walk(f64),
    /// Standing.
    Stop,
    /// Along a fixed direction at this speed.
    Heading(SVector<f64, D>, f64),
}

/// One simulated person.
#[derive(Clone, Debug, PartialEq)]
pub struct Person<const D: usize, const N: usize> {
    /// Which kind.
    pub kind: PersonKind,
    field: PotentialFieldHuman<D, N>,
    model: DoubleIntegrator<D, N>,
    mode: Mode<D>,
}

impl<const D: usize, const N: usize> Person<D, N> {
    /// A person of `kind`; the potential-field kinds use `params` as their gains.
    pub fn new(kind: PersonKind, params: &HumanParams, dt: f64) -> Self {
        let noise = match kind {
            PersonKind::Noisy => NOISY_NOISE,
            _ => MODEL_NOISE,
        };
        Person {
            kind,
            field: PotentialFieldHuman::new(params.clone(), dt, noise),
            model: DoubleIntegrator::new(dt),
            mode: Mode::Walk(1.0),
        }
    }

    /// The goal the robot is told about: the person's drawn goal, which the walker ignores
    /// (it walks at the robot instead: the robot's model is wrong about it).
    pub fn observed_goal(&self, goal: &SVector<f64, D>, _x_r: &SVector<f64, N>) -> SVector<f64, D> {
        *goal
    }

    /// The next state: (noise-free, with noise). Random decisions and noise come from `rng`.
    pub fn step<R: Rng>(
        &mut self,
        x_h: &SVector<f64, N>,
        x_r: &SVector<f64, N>,
        goal: &SVector<f64, D>,
        rng: &mut R,
    ) -> (SVector<f64, N>, SVector<f64, N>) {
        match self.kind {
            PersonKind::Model | PersonKind::Noisy => {
                let mean = self.field.next_mean(x_h, x_r, goal);
                let mut noisy = mean;
                for v in noisy.iter_mut() {
                    *v += self.field.noise_std * standard_normal(rng);
                }
                (mean, noisy)
            }
            PersonKind::Erratic => {
                let dt = self.model.dt;
                if rng.random::<f64>() < dt / ERRATIC_DWELL {
                    self.mode = match rng.random_range(0..4) {
                        0 => Mode::Stop,
                        1 => Mode::Heading(random_unit::<D, _>(rng), rng.random_range(0.5..1.3)),
                        2 => Mode::Walk(ERRATIC_SPRINT),
                        _ => Mode::Walk(rng.random_range(0.5..1.3)),
                    };
                }
                let desired = match self.mode {
                    Mode::Stop => SVector::zeros(),
                    Mode::Walk(speed) => towards::<D, N>(x_h, goal, speed, 1.0),
                    Mode::Heading(dir, speed) => dir * speed,
                };
                self.track(x_h, &desired, rng)
            }
            PersonKind::Walker => {
                let target = SVector::<f64, D>::from_fn(|i, _| x_r[i]);
                // No slowing down: it walks into the robot.
                let desired = towards::<D, N>(x_h, &target, WALKER_SPEED, 0.0);
                self.track(x_h, &desired, rng)
            }
        }
    }

    /// Accelerates towards `desired` velocity within PERSON_ACCEL, plus a little noise on the
    /// velocity (never above the kind's top speed).
    fn track<R: Rng>(
        &self,
        x_h: &SVector<f64, N>,
        desired: &SVector<f64, D>,
        rng: &mut R,
    ) -> (SVector<f64, N>, SVector<f64, N>) {
        let dt = self.model.dt;
        let v = SVector::<f64, D>::from_fn(|i, _| x_h[D + i]);
        let mut a = (desired - v) / dt;
        let norm = a.norm();
        if norm > PERSON_ACCEL {
            a *= PERSON_ACCEL / norm;
        }
        let mean = self.model.step(x_h, &a);
        let top = match self.kind {
            PersonKind::Walker => WALKER_SPEED,
            _ => ERRATIC_SPRINT,
        };
        let mut noisy = mean;
        let std = MOTION_NOISE.sqrt();
        for i in 0..D {
            noisy[D + i] += std * standard_normal(rng);
        }
        let vn = SVector::<f64, D>::from_fn(|i, _| noisy[D + i]);
        if vn.norm() > top {
            for i in 0..D {
                noisy[D + i] *= top / vn.norm();
            }
        }
        (mean, noisy)
    }
}

/// Velocity of magnitude `speed` from `x`'s position towards `target`, slowing down within
/// `slow` metres of it.
fn towards<const D: usize, const N: usize>(
    x: &SVector<f64, N>,
    target: &SVector<f64, D>,
    speed: f64,
    slow: f64,
) -> SVector<f64, D> {
    let off = SVector::<f64, D>::from_fn(|i, _| target[i] - x[i]);
    let d = off.norm();
    if d < 1e-9 {
        return SVector::zeros();
    }
    let factor = if d < slow { d / slow } else { 1.0 };
    off * (speed * factor / d)
}

fn random_unit<const D: usize, R: Rng>(rng: &mut R) -> SVector<f64, D> {
    loop {
        let v = SVector::<f64, D>::from_fn(|_, _| standard_normal(rng));
        if v.norm() > 1e-9 {
            return v / v.norm();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Vector2, Vector4};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn run(kind: PersonKind, steps: usize) -> (f64, f64, Vec<Vector4<f64>>) {
        let mut p = Person::<2, 4>::new(kind, &HumanParams::default(), 0.1);
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut x = Vector4::new(0.0, 0.0, 0.0, 0.0);
        let xr = Vector4::new(8.0, 3.0, 0.0, 0.0);
        let goal = Vector2::new(-9.0, 6.0);
        let (mut top_speed, mut top_accel) = (0.0f64, 0.0f64);
        let mut path = vec![x];
        for _ in 0..steps {
            let (mean, next) = p.step(&x, &xr, &goal, &mut rng);
            let accel = (Vector2::new(mean[2] - x[2], mean[3] - x[3])).norm() / 0.1;
            top_accel = top_accel.max(accel);
            x = next;
            top_speed = top_speed.max(Vector2::new(x[2], x[3]).norm());
            path.push(x);
        }
        (top_speed, top_accel, path)
    }

    #[test]
    fn the_out_of_class_people_respect_their_limits_and_do_what_they_say() {
        let (speed, accel, path) = run(PersonKind::Walker, 300);
        assert!(speed <= WALKER_SPEED + 1e-12 && accel <= PERSON_ACCEL + 1e-9);
        // The walker reaches the (resting) robot and stays on it.
        let end = path.last().unwrap();
        assert!((Vector2::new(end[0], end[1]) - Vector2::new(8.0, 3.0)).norm() < 0.5);
        assert!(path.iter().all(|x| Vector2::new(x[0], x[1]).norm() < 9.6));
        let (speed, accel, path) = run(PersonKind::Erratic, 3000);
        assert!(speed <= ERRATIC_SPRINT + 1e-12 && accel <= PERSON_ACCEL + 1e-9);
        // It does stop and it does sprint.
        let speeds: Vec<f64> = path
            .iter()
            .map(|x| Vector2::new(x[2], x[3]).norm())
            .collect();
        assert!(speeds.iter().filter(|s| **s < 0.05).count() > 30);
        assert!(speeds.iter().filter(|s| **s > 1.6).count() > 30);
        assert!(PersonKind::Erratic.slower_than(2.0) && !PersonKind::Model.slower_than(2.0));
    }

    #[test]
    fn the_noisy_person_is_the_model_person_with_more_noise() {
        let mut a = Person::<2, 4>::new(PersonKind::Model, &HumanParams::default(), 0.1);
        let mut b = Person::<2, 4>::new(PersonKind::Noisy, &HumanParams::default(), 0.1);
        let x = Vector4::new(1.0, 2.0, 0.3, 0.0);
        let xr = Vector4::new(4.0, 2.0, 0.0, 0.0);
        let g = Vector2::new(-3.0, 0.0);
        let (ma, _) = a.step(&x, &xr, &g, &mut ChaCha8Rng::seed_from_u64(1));
        let (mb, nb) = b.step(&x, &xr, &g, &mut ChaCha8Rng::seed_from_u64(1));
        assert_eq!(ma, mb);
        let spread = (nb - mb).norm();
        assert!(spread > 0.02 && spread < 1.0, "{spread}");
        assert_eq!("walker".parse::<PersonKind>().unwrap(), PersonKind::Walker);
        assert!("brave".parse::<PersonKind>().is_err());
    }
}
