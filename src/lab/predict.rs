//! `safehri predict`: the human model on a recording of real people, causally. One agent
//! guards everyone in view (the robot far away), frame by frame in time order, so its model
//! adapts online on everyone seen so far and nothing after the current frame. Scored on the
//! benchmark's windows (8 observed and 12 predicted positions of one person, frames exactly
//! one period apart): the 12 positions rolled forward from the last observed state by the
//! model as it stood at that frame, beside the constant-velocity guess (the last observed
//! velocity carried forward); and the calibration of the one-step prediction the safety
//! monitor uses (the position block of the reported Sigma_H).
//!
//! A person enters the agent at their second consecutive sample (a tracker needs two positions
//! for a velocity, v(k) = (p(k) - p(k-1)) / period) and leaves it at the end of their segment;
//! each arrival takes a free slot, restarted (`Agent::reset_human`).

use crate::agent::{Agent, HumanObservation, Observation};
use crate::config::{Config, HumanModelKind};
use crate::error::{Error, Result};
use crate::lab::recording::Recording;
use crate::lab::slots::{check_recording, Slots};
use crate::lab::stats::{clustered_mean, Paired};
use nalgebra::{Matrix2, SVector, Vector2, Vector4};
use serde::Serialize;
use std::collections::BTreeMap;

/// Window lengths.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PredictSettings {
    /// Observed positions per window (8 in the benchmark).
    pub observe: usize,
    /// Predicted positions per window (12 in the benchmark).
    pub horizon: usize,
}

impl Default for PredictSettings {
    fn default() -> Self {
        PredictSettings {
            observe: 8,
            horizon: 12,
        }
    }
}

/// What `safehri predict` reports (its last JSON line).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PredictReport {
    /// The recording's name.
    pub file: String,
    /// People in the recording.
    pub people: usize,
    /// Windows scored.
    pub windows: usize,
    /// Average displacement error of the model over the windows (m).
    pub ade: f64,
    /// Final displacement error of the model (m).
    pub fde: f64,
    /// Average displacement error of constant velocity (m).
    pub cv_ade: f64,
    /// Final displacement error of constant velocity (m).
    pub cv_fde: f64,
    /// The model's ADE minus constant velocity's over the windows (`ade - cv_ade`), with a 95%
    /// interval clustered by person (`stats::clustered_mean`: the windows of one person
    /// overlap and are not independent; people are); `n` counts the people.
    pub ade_vs_cv: Paired,
    /// The same for FDE.
    pub fde_vs_cv: Paired,
    /// Fraction of next positions within 1, 2 and 3 standard deviations (2-D Mahalanobis
    /// distance under the position block of Sigma_H); a Gaussian gives 0.393, 0.865, 0.989.
    pub coverage: BTreeMap<String, f64>,
    /// Mean negative log-likelihood of the next position under N(prediction, Sigma_H's
    /// position block) (nats).
    pub nll: f64,
    /// Mean 3-sigma radius 3 det(Sigma)^(1/4) of the one-step ellipse (m): what the coverage
    /// costs.
    pub sigma_radius_3: f64,
    /// One-step predictions scored.
    pub predictions: usize,
    /// Mean one-step position error of the model (m).
    pub one_step_error: f64,
    /// Mean one-step position error of constant velocity (m).
    pub cv_one_step_error: f64,
    /// Seconds between frames (frame_dt times time_scale): the agent's period here.
    pub period: f64,
    /// Most people in the agent at once.
    pub most_in_view: usize,
    /// The coverage scale kappa at the end (1 when `estimator.coverage` is off).
    pub kappa: f64,
}

/// Runs the model through the recording (see the module doc). `config.dt` is replaced by the
/// recording's period and `config.humans` by the most people in view at once.
pub fn predict(rec: &Recording, config: &Config, s: &PredictSettings) -> Result<PredictReport> {
    if s.observe < 2 || s.horizon < 1 {
        return Err(Error::input(
            "windows",
            format!(
                "needs at least 2 observed and 1 predicted positions, got {} and {}",
                s.observe, s.horizon
            ),
        ));
    }
    let frames = Frames::of(rec);
    let most = frames.most_in_view();
    check_recording(&rec.name, config.dim, most)?;
    let mut c = config.clone();
    c.dt = rec.period;
    c.humans = most.max(1);
    match c.model {
        HumanModelKind::Linear => run::<8>(rec, &frames, c, s),
        HumanModelKind::ConstantVelocity => run::<2>(rec, &frames, c, s),
        HumanModelKind::Mlp => run::<{ crate::nn::LAST_HIDDEN + 1 }>(rec, &frames, c, s),
    }
}

/// Positions by period index: `at[k]` lists (person, position) of the people sampled at k.
struct Frames {
    at: Vec<Vec<(usize, Vector2<f64>)>>,
}

impl Frames {
    fn of(rec: &Recording) -> Frames {
        let mut at = vec![Vec::new(); rec.periods];
        for (p, track) in rec.people.iter().enumerate() {
            for &(k, pos) in &track.samples {
                at[k].push((p, pos));
            }
        }
        Frames { at }
    }

    /// Position of `person` at period k, if sampled.
    fn position(&self, rec: &Recording, person: usize, k: usize) -> Option<Vector2<f64>> {
        let samples = &rec.people[person].samples;
        samples
            .binary_search_by_key(&k, |s| s.0)
            .ok()
            .map(|i| samples[i].1)
    }

    /// People with a velocity at k (sampled at k and k - 1), the agent's people then.
    fn in_view(
        &self,
        rec: &Recording,
        k: usize,
    ) -> impl Iterator<Item = (usize, Vector4<f64>)> + '_ {
        let period = rec.period;
        let prev: Vec<(usize, Vector2<f64>)> = if k == 0 {
            Vec::new()
        } else {
            self.at[k - 1].clone()
        };
        self.at[k].iter().filter_map(move |&(p, pos)| {
            prev.iter().find(|(q, _)| *q == p).map(|(_, before)| {
                let v = (pos - before) / period;
                (p, Vector4::new(pos[0], pos[1], v[0], v[1]))
            })
        })
    }

    fn most_in_view(&self) -> usize {
        (0..self.at.len())
            .map(|k| {
                if k == 0 {
                    return 0;
                }
                self.at[k]
                    .iter()
                    .filter(|(p, _)| self.at[k - 1].iter().any(|(q, _)| q == p))
                    .count()
            })
            .max()
            .unwrap_or(0)
    }
}

/// A one-step prediction: the model's mean and position covariance, constant velocity's mean.
type OneStep = (Vector2<f64>, Matrix2<f64>, Vector2<f64>);

/// Sums of the one-step calibration.
#[derive(Default)]
struct Calibration {
    n: usize,
    within: [usize; 3],
    nll: f64,
    radius: f64,
    error: f64,
    cv_error: f64,
}

impl Calibration {
    fn add(
        &mut self,
        truth: &Vector2<f64>,
        mean: &Vector2<f64>,
        sigma: &Matrix2<f64>,
        cv: &Vector2<f64>,
    ) {
        let r = truth - mean;
        let det = sigma.determinant();
        let m2 = match sigma.cholesky() {
            Some(ch) => r.dot(&ch.solve(&r)),
            None => f64::INFINITY,
        };
        self.n += 1;
        for (w, s) in self.within.iter_mut().zip([1.0, 4.0, 9.0]) {
            if m2 <= s {
                *w += 1;
            }
        }
        self.nll += 0.5 * m2 + 0.5 * det.max(f64::MIN_POSITIVE).ln() + std::f64::consts::TAU.ln();
        self.radius += 3.0 * det.max(0.0).sqrt().sqrt();
        self.error += r.norm();
        self.cv_error += (truth - cv).norm();
    }
}

fn run<const P: usize>(
    rec: &Recording,
    frames: &Frames,
    config: Config,
    s: &PredictSettings,
) -> Result<PredictReport> {
    let humans = config.humans;
    let period = rec.period;
    let mut agent = Agent::<2, 4, P>::new(config)?;
    // The robot far away: its features vanish and no constraint is active.
    let robot = Vector4::new(1e5, 1e5, 0.0, 0.0);
    let robot_goal = Vector2::new(1e5, 1e5);
    let mut slots = Slots::new(rec.people.len(), humans);
    let mut observations = vec![HumanObservation::<2, 4>::absent(); humans];
    // The one-step prediction of each person made at the previous frame.
    let mut pending: Vec<Option<OneStep>> = vec![None; rec.people.len()];
    let mut cal = Calibration::default();
    // Per person: sums of (model - cv) ADE and FDE over their windows, and their count.
    let mut per_person = vec![(0.0, 0.0, 0usize); rec.people.len()];
    let (mut ade, mut fde, mut cv_ade, mut cv_fde, mut windows) = (0.0, 0.0, 0.0, 0.0, 0usize);
    let mut most_in_view = 0;
    for k in 0..rec.periods {
        let now: Vec<(usize, Vector4<f64>)> = frames.in_view(rec, k).collect();
        // Score last frame's one-step predictions.
        for &(p, x) in &now {
            if let Some((mean, sigma, cv)) = pending[p].take() {
                cal.add(&x.fixed_rows::<2>(0).into_owned(), &mean, &sigma, &cv);
            }
        }
        pending.iter_mut().for_each(|q| *q = None);
        // Who left frees their slot; who arrived takes a free one, restarted.
        slots.leave(
            |p| now.iter().any(|(q, _)| *q == p),
            |slot, _| observations[slot] = HumanObservation::absent(),
        );
        for &(p, x) in &now {
            let (slot, arrived) = slots.take(p);
            if arrived {
                agent.reset_human(slot)?;
            }
            observations[slot] = HumanObservation::without_goal(x);
        }
        most_in_view = most_in_view.max(now.len());
        agent
            .step(&Observation {
                robot,
                robot_goal,
                humans: &observations,
                external_reference: None,
            })
            .map_err(|e| match e {
                Error::Numerical(m) => Error::Numerical(format!("{} at period {k}: {m}", rec.name)),
                other => other,
            })?;
        for &(p, x) in &now {
            let slot = slots.slot(p).expect("placed above");
            let report = agent.human(slot).expect("slot in range");
            let pos = x.fixed_rows::<2>(0).into_owned();
            let vel = x.fixed_rows::<2>(2).into_owned();
            pending[p] = Some((
                report.predicted.fixed_rows::<2>(0).into_owned(),
                report.covariance.fixed_view::<2, 2>(0, 0).into_owned(),
                pos + vel * period,
            ));
            // A window ends its observation here if this person has s.observe positions up to
            // k and s.horizon after it, every one a period apart.
            if k + 1 < s.observe {
                continue;
            }
            let first = k + 1 - s.observe;
            let future: Option<Vec<Vector2<f64>>> = (k + 1..=k + s.horizon)
                .map(|j| frames.position(rec, p, j))
                .collect();
            let observed = (first..k).all(|j| frames.position(rec, p, j).is_some());
            let (Some(future), true) = (future, observed) else {
                continue;
            };
            let mut model = agent.model(slot).expect("slot in range").clone();
            let mut state = x;
            let (mut e, mut e_cv) = (0.0, 0.0);
            let (mut last, mut last_cv) = (0.0, 0.0);
            for (j, truth) in future.iter().enumerate() {
                let here: SVector<f64, 2> = state.fixed_rows::<2>(0).into_owned();
                let phi = model.regressor(&state, &robot, &here);
                state = model.predict(&state, &phi);
                last = (state.fixed_rows::<2>(0) - truth).norm();
                last_cv = (pos + vel * (period * (j + 1) as f64) - truth).norm();
                e += last;
                e_cv += last_cv;
            }
            let h = s.horizon as f64;
            ade += e / h;
            cv_ade += e_cv / h;
            fde += last;
            cv_fde += last_cv;
            windows += 1;
            let pp = &mut per_person[p];
            pp.0 += (e - e_cv) / h;
            pp.1 += last - last_cv;
            pp.2 += 1;
        }
    }
    let w = windows.max(1) as f64;
    let n = cal.n.max(1) as f64;
    let counts: Vec<f64> = per_person.iter().map(|pp| pp.2 as f64).collect();
    let ade_d: Vec<f64> = per_person.iter().map(|pp| pp.0).collect();
    let fde_d: Vec<f64> = per_person.iter().map(|pp| pp.1).collect();
    let coverage = ["1", "2", "3"]
        .iter()
        .zip(cal.within)
        .map(|(k, c)| (k.to_string(), c as f64 / n))
        .collect();
    Ok(PredictReport {
        file: rec.name.clone(),
        people: rec.people.len(),
        windows,
        ade: ade / w,
        fde: fde / w,
        cv_ade: cv_ade / w,
        cv_fde: cv_fde / w,
        ade_vs_cv: clustered_mean(&ade_d, &counts),
        fde_vs_cv: clustered_mean(&fde_d, &counts),
        coverage,
        nll: cal.nll / n,
        sigma_radius_3: cal.radius / n,
        predictions: cal.n,
        one_step_error: cal.error / n,
        cv_one_step_error: cal.cv_error / n,
        period,
        most_in_view,
        kappa: agent.coverage_scale(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::MAX_HUMANS;
    use crate::lab::recording::RecordingOptions;
    use std::collections::HashMap;

    fn shared(name: &str) -> (Recording, String) {
        let path = format!("{}/tests/data/eth-ucy/{name}", env!("CARGO_MANIFEST_DIR"));
        let text = std::fs::read_to_string(&path).unwrap();
        let rec = Recording::read(std::path::Path::new(&path), &RecordingOptions::default());
        (rec.unwrap(), text)
    }

    /// Constant velocity's ADE and FDE and the number of windows, straight from the file's
    /// rows: per person, runs of 20 positions whose frames step by 10.
    fn cv_from_rows(text: &str) -> (f64, f64, usize) {
        let mut by: HashMap<i64, Vec<(i64, f64, f64)>> = HashMap::new();
        for line in text.lines().filter(|l| !l.trim().is_empty()) {
            let v: Vec<f64> = line
                .split_whitespace()
                .map(|x| x.parse().unwrap())
                .collect();
            by.entry(v[1] as i64)
                .or_default()
                .push((v[0] as i64, v[2], v[3]));
        }
        let (mut ade, mut fde, mut n) = (0.0, 0.0, 0);
        for rows in by.values_mut() {
            rows.sort_by_key(|r| r.0);
            for w in rows.windows(20) {
                if w[19].0 - w[0].0 != 190 {
                    continue;
                }
                let (vx, vy) = (w[7].1 - w[6].1, w[7].2 - w[6].2);
                let mut e = 0.0;
                let mut last = 0.0;
                for j in 1..=12 {
                    let (px, py) = (w[7].1 + vx * j as f64, w[7].2 + vy * j as f64);
                    last = ((px - w[7 + j].1).powi(2) + (py - w[7 + j].2).powi(2)).sqrt();
                    e += last;
                }
                ade += e / 12.0;
                fde += last;
                n += 1;
            }
        }
        (ade / n as f64, fde / n as f64, n)
    }

    /// On two recorded scenes with the crowd preset: the windows and constant velocity's errors
    /// are those computed from the rows directly; the model is no worse than constant velocity
    /// (its interval clustered by person below zero on zara01) and its 3-sigma ellipse holds at
    /// least 98% of next positions, with a radius that stays a fraction of a metre.
    #[test]
    fn the_crowd_model_beats_constant_velocity_on_recorded_people() {
        for name in ["crowds_zara01.txt", "uni_examples.txt"] {
            let (rec, text) = shared(name);
            let r = predict(&rec, &Config::crowd(), &PredictSettings::default()).unwrap();
            let (cv_ade, cv_fde, n) = cv_from_rows(&text);
            assert_eq!(r.windows, n, "{name}");
            assert!(
                (r.cv_ade - cv_ade).abs() < 1e-9,
                "{name}: {} vs {cv_ade}",
                r.cv_ade
            );
            assert!(
                (r.cv_fde - cv_fde).abs() < 1e-9,
                "{name}: {} vs {cv_fde}",
                r.cv_fde
            );
            assert!(r.ade <= r.cv_ade && r.fde <= r.cv_fde, "{name}: {r:?}");
            assert!((r.ade_vs_cv.mean_diff - (r.ade - r.cv_ade)).abs() < 1e-9);
            assert!(r.coverage["3"] >= 0.98, "{name}: {:?}", r.coverage);
            assert!(r.coverage["1"] < r.coverage["2"] && r.coverage["2"] < r.coverage["3"]);
            assert!(r.sigma_radius_3 < 0.5, "{name}: {}", r.sigma_radius_3);
            if name == "crowds_zara01.txt" {
                assert!(r.ade_vs_cv.ci95[1] < 0.0, "{:?}", r.ade_vs_cv);
            }
        }
    }

    /// Without calibration the same model's ellipse holds far fewer: the coverage is the
    /// calibration's doing, not the model's; with the paper's per-person estimator from its
    /// hold prior the model is worse than constant velocity (what the issue saw).
    #[test]
    fn calibration_and_pooling_are_what_make_it_work() {
        let (rec, _) = shared("crowds_zara01.txt");
        let mut c = Config::crowd();
        c.estimator.coverage = 0.0;
        let r = predict(&rec, &c, &PredictSettings::default()).unwrap();
        assert!(r.coverage["3"] < 0.97, "{:?}", r.coverage);
        assert_eq!(r.kappa, 1.0);
        let d = predict(&rec, &Config::default(), &PredictSettings::default()).unwrap();
        assert!(d.ade > d.cv_ade, "{d:?}");
    }

    /// A recording with more people at once than one agent guards is refused, naming the limit.
    #[test]
    fn too_many_people_at_once_is_refused() {
        let mut text = String::new();
        for f in [0, 10] {
            for p in 0..(MAX_HUMANS + 1) {
                text += &format!("{f}\t{p}\t{}\t0.0\n", p as f64 + f as f64 * 0.01);
            }
        }
        let rec = Recording::parse("many.txt", &text, &RecordingOptions::default()).unwrap();
        let e = predict(&rec, &Config::crowd(), &PredictSettings::default()).unwrap_err();
        assert!(e.to_string().contains("MAX_HUMANS"), "{e}");
    }
}
