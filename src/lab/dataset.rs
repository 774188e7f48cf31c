//! Offline training data: trajectories of the simulated potential-field person (gamma = 50 by
//! default, so the online person, gamma = 30, needs adaptation) beside a robot that covers the
//! states the agent will visit.
//!
//! Each trajectory starts from a `Scene::draw` (`SceneSettings::default()`: both at rest in
//! [-10, 10]^2, at least 5 m apart). The robot (double integrator, `RobotConfig::default()`:
//! u_max 10, v_max 2, k_p 1.5, k_v 1.7, every control clamped to `control_box`) switches
//! between three modes in segments of 10..=40 steps:
//!
//! * goal-directed (probability 0.3): `risk_neutral` toward its goal, redrawn when reached
//!   (within 0.5 m) as in the episodes;
//! * exploratory (0.3): a uniform random acceleration in [-u_max, u_max]^2, redrawn every
//!   3..=8 steps;
//! * approaching the person (0.4): `risk_neutral` toward the point at a standoff distance
//!   s ~ U[0.5, 3] m from the person on the robot's side, re-aimed every step (so the robot
//!   comes close, including inside d_min = 2, where the person reacts most).
//!
//! The person's goal is redrawn when reached within 0.5 m. Sample k (k = 0..T-1) is the
//! input window of `History` after pushing (x_H(k), x_R(k), g(k)) (padded at the start as at
//! run time) with label x_H(k+1) - x_H(k); the noise-free label (the person's mean
//! next state) is kept for evaluation. Trajectory t draws from `ChaCha8Rng::seed_from_u64(seed)`
//! on stream t, so a trajectory does not depend on how many others are generated.

use crate::config::{HumanParams, RobotConfig};
use crate::dynamics::{control_box, DoubleIntegrator};
use crate::explore::risk_neutral;
use crate::lab::potential_field::PotentialFieldHuman;
use crate::lab::scene::{Scene, SceneSettings};
use crate::nn::input::{input_len, History, DEFAULT_HISTORY};
use nalgebra::{SVector, Vector2, Vector4};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::ops::Range;

/// How the training set is generated.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DatasetConfig {
    /// Number of trajectories.
    pub trajectories: usize,
    /// Steps per trajectory T (samples per trajectory).
    pub steps: usize,
    /// gamma of the simulated person.
    pub gamma: f64,
    /// Past steps H in the input window.
    pub history: usize,
    /// Seed of the scenes, robot motions and person noise.
    pub seed: u64,
    /// Time step (s).
    pub dt: f64,
    /// Variance of the person's process noise per state entry.
    pub human_noise_var: f64,
}

impl Default for DatasetConfig {
    fn default() -> Self {
        DatasetConfig {
            trajectories: 200,
            steps: 100,
            gamma: 50.0,
            history: DEFAULT_HISTORY,
            seed: 0,
            dt: 0.1,
            human_noise_var: 1e-4,
        }
    }
}

/// Samples in row-major arrays.
#[derive(Clone, Debug, PartialEq)]
pub struct Dataset {
    /// Position dimension (2).
    pub dim: usize,
    /// Past steps H.
    pub history: usize,
    /// Input length (`input_len(dim, history)`).
    pub input_len: usize,
    /// Output length (2 dim).
    pub output_len: usize,
    /// Inputs, `len() x input_len`.
    pub inputs: Vec<f64>,
    /// Observed displacements x_H(k+1) - x_H(k), `len() x output_len`.
    pub labels: Vec<f64>,
    /// Noise-free displacements (the person's mean next state minus x_H(k)).
    pub clean_labels: Vec<f64>,
    /// Sample range of each trajectory.
    pub trajectories: Vec<Range<usize>>,
}

impl Dataset {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.labels.len() / self.output_len.max(1)
    }

    /// Whether there are no samples.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Input of sample i.
    pub fn input(&self, i: usize) -> &[f64] {
        &self.inputs[i * self.input_len..(i + 1) * self.input_len]
    }

    /// Label of sample i.
    pub fn label(&self, i: usize) -> &[f64] {
        &self.labels[i * self.output_len..(i + 1) * self.output_len]
    }

    /// Noise-free label of sample i.
    pub fn clean_label(&self, i: usize) -> &[f64] {
        &self.clean_labels[i * self.output_len..(i + 1) * self.output_len]
    }
}

#[derive(Clone, Copy)]
enum Mode {
    Goal,
    Explore { u: Vector2<f64>, left: usize },
    Approach { standoff: f64 },
}

fn uniform_point<R: Rng>(rng: &mut R, world: f64) -> Vector2<f64> {
    Vector2::new(
        rng.random_range(-world..=world),
        rng.random_range(-world..=world),
    )
}

fn random_accel<R: Rng>(rng: &mut R, u_max: f64) -> Vector2<f64> {
    Vector2::new(
        rng.random_range(-u_max..=u_max),
        rng.random_range(-u_max..=u_max),
    )
}

fn draw_mode<R: Rng>(rng: &mut R, u_max: f64) -> Mode {
    let p: f64 = rng.random();
    if p < 0.3 {
        Mode::Goal
    } else if p < 0.6 {
        Mode::Explore {
            u: random_accel(rng, u_max),
            left: rng.random_range(3..=8),
        }
    } else {
        Mode::Approach {
            standoff: rng.random_range(0.5..3.0),
        }
    }
}

/// Generates the dataset (deterministic for `cfg`).
pub fn generate(cfg: &DatasetConfig) -> Dataset {
    const D: usize = 2;
    let settings = SceneSettings::default();
    let robot = RobotConfig::default();
    let human = PotentialFieldHuman::<D, 4>::new(
        HumanParams {
            gamma: cfg.gamma,
            ..HumanParams::default()
        },
        cfg.dt,
        cfg.human_noise_var,
    );
    let robot_model = DoubleIntegrator::<D, 4>::new(cfg.dt);
    let n_in = input_len(D, cfg.history);
    let total = cfg.trajectories * cfg.steps;
    let mut data = Dataset {
        dim: D,
        history: cfg.history,
        input_len: n_in,
        output_len: 2 * D,
        inputs: vec![0.0; total * n_in],
        labels: Vec::with_capacity(total * 2 * D),
        clean_labels: Vec::with_capacity(total * 2 * D),
        trajectories: Vec::with_capacity(cfg.trajectories),
    };
    let mut hist = History::new(D, cfg.history);
    let mut sample = 0;
    for t in 0..cfg.trajectories {
        let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
        rng.set_stream(t as u64);
        let scene = Scene::<D, 4>::draw(&settings, &mut rng);
        let (mut x_r, mut x_h) = (scene.robot, scene.human);
        let (mut g_r, mut g_h) = (scene.robot_goal, scene.human_goal);
        hist.clear();
        let start = sample;
        let mut mode = draw_mode(&mut rng, robot.u_max);
        let mut segment_left: usize = rng.random_range(10..=40);
        for _ in 0..cfg.steps {
            hist.push(x_h.as_slice(), x_r.as_slice(), g_h.as_slice());
            hist.write_input(&mut data.inputs[sample * n_in..(sample + 1) * n_in]);
            // Robot control of this step.
            if segment_left == 0 {
                mode = draw_mode(&mut rng, robot.u_max);
                segment_left = rng.random_range(10..=40);
            }
            segment_left -= 1;
            let u_raw: Vector2<f64> = match &mut mode {
                Mode::Goal => risk_neutral::<D, 4>(&x_r, &g_r, robot.k_p, robot.k_v),
                Mode::Explore { u, left } => {
                    if *left == 0 {
                        *u = random_accel(&mut rng, robot.u_max);
                        *left = rng.random_range(3..=8);
                    }
                    *left -= 1;
                    *u
                }
                Mode::Approach { standoff } => {
                    let p_h = x_h.fixed_rows::<D>(0).into_owned();
                    let away = x_r.fixed_rows::<D>(0) - p_h;
                    let n = away.norm();
                    let dir = if n > 1e-9 {
                        away / n
                    } else {
                        Vector2::new(1.0, 0.0)
                    };
                    let target: SVector<f64, D> = p_h + dir * *standoff;
                    risk_neutral::<D, 4>(&x_r, &target, robot.k_p, robot.k_v)
                }
            };
            let (lo, hi) = control_box::<D, 4>(&x_r, cfg.dt, robot.u_max, robot.v_max);
            let u = Vector2::new(u_raw[0].clamp(lo[0], hi[0]), u_raw[1].clamp(lo[1], hi[1]));
            // Person and robot move.
            let mean: Vector4<f64> = human.next_mean(&x_h, &x_r, &g_h);
            let next_h = human.step(&x_h, &x_r, &g_h, &mut rng);
            data.labels.extend((next_h - x_h).iter());
            data.clean_labels.extend((mean - x_h).iter());
            x_h = next_h;
            x_r = robot_model.step(&x_r, &u);
            sample += 1;
            if (x_h.fixed_rows::<D>(0) - g_h).norm() < settings.goal_radius {
                g_h = uniform_point(&mut rng, settings.world);
            }
            if (x_r.fixed_rows::<D>(0) - g_r).norm() < settings.goal_radius {
                g_r = uniform_point(&mut rng, settings.world);
            }
        }
        data.trajectories.push(start..sample);
    }
    data
}

#[cfg(test)]
mod tests {
    use super::*;

    fn small(seed: u64) -> DatasetConfig {
        DatasetConfig {
            trajectories: 12,
            seed,
            ..Default::default()
        }
    }

    #[test]
    fn shapes_determinism_and_prefix_property() {
        let a = generate(&small(3));
        assert_eq!(a.len(), 1200);
        assert_eq!(a.input_len, 40);
        assert_eq!(a.inputs.len(), 1200 * 40);
        assert_eq!(a.trajectories.len(), 12);
        assert_eq!(a.trajectories[5], 500..600);
        assert!(a.inputs.iter().chain(&a.labels).all(|v| v.is_finite()));
        assert_eq!(generate(&small(3)), a);
        assert_ne!(generate(&small(4)).labels, a.labels);
        let fewer = generate(&DatasetConfig {
            trajectories: 5,
            ..small(3)
        });
        assert_eq!(fewer.labels[..], a.labels[..500 * 4]);
    }

    #[test]
    fn labels_are_displacements_with_the_stated_noise() {
        let a = generate(&small(1));
        // Noise std 0.01 per entry: the observed and noise-free labels differ by about that.
        let n = a.labels.len() as f64;
        let var: f64 = a
            .labels
            .iter()
            .zip(&a.clean_labels)
            .map(|(x, y)| (x - y) * (x - y))
            .sum::<f64>()
            / n;
        assert!((var - 1e-4).abs() < 1e-5, "noise variance {var}");
        // The newest entry's person position is relative to itself: always 0.
        for i in 0..a.len() {
            let x = a.input(i);
            assert_eq!(&x[30..32], &[0.0, 0.0]);
        }
        // Consecutive samples: the velocity part of the newest entry changes by the label's
        // velocity part (within one trajectory).
        for i in 0..99 {
            let dv = a.input(i + 1)[32] - a.input(i)[32];
            assert!((dv - a.label(i)[2]).abs() < 1e-12);
        }
    }

    #[test]
    fn robot_covers_near_and_far_distances() {
        let a = generate(&DatasetConfig {
            trajectories: 40,
            ..small(2)
        });
        let dists: Vec<f64> = (0..a.len())
            .map(|i| {
                let x = a.input(i);
                (x[34] * x[34] + x[35] * x[35]).sqrt()
            })
            .collect();
        let frac = |f: &dyn Fn(f64) -> bool| {
            dists.iter().filter(|d| f(**d)).count() as f64 / dists.len() as f64
        };
        // Measured for this seed: 5.6 % within 2 m, 14.4 % within 3 m, 40 % beyond 8 m;
        // without the approach mode the 3 m share drops to 7.3 %.
        let (near2, near3, far) = (frac(&|d| d < 2.0), frac(&|d| d < 3.0), frac(&|d| d > 8.0));
        assert!(near2 > 0.045, "fraction within 2 m: {near2}");
        assert!(near3 > 0.11, "fraction within 3 m: {near3}");
        assert!(far > 0.2, "fraction beyond 8 m: {far}");
    }
}
