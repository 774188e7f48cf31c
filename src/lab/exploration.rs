//! The exploration study (`safehri explore-study`, docs/exploration.md): does a risk-seeking
//! robot end a long run with a better model of the person than a risk-neutral one, and what
//! does its task pay for it?
//!
//! For each seed set s, person kind p and objective o, episode i is the long run
//! `long_run::run_episode(config, settings, s, i)` once with the risk-neutral reference and once
//! risk-seeking with objective o: the same scene, person and agent seed (paired). Per pair the
//! difference of the final held-out error (seeking minus neutral: negative is a gain). The
//! comparison's interval is the percentile bootstrap of the mean difference and its p-value
//! the sign-flip permutation test (`stats::paired_resampled`: both hold for heavy-tailed
//! differences); the p-values of one seed set's comparisons (people x objectives) are one
//! family, adjusted by Holm's method. A verdict is `holds` (seeking learns better) or
//! `contradicted` only where the adjusted p is below 0.05 and the interval excludes zero on
//! that side.

use crate::config::{Config, Objective, Strategy};
use crate::error::Result;
use crate::lab::crowd::{run_crowd_episode, CrowdEpisode, CrowdSettings, Subject, HELDOUT_STEPS};
use crate::lab::long_run::{run_episode, run_indexed, RunReport, RunSettings};
use crate::lab::people::PersonKind;
use crate::lab::stats::{adjusted_verdict, holm, paired_resampled, Expect, Verdict};
use serde::Serialize;

/// What the study runs.
#[derive(Clone, Debug)]
pub struct StudySettings {
    /// Disjoint seed sets (each a `run_episode` seed; episodes 0 .. `episodes` of each).
    pub seeds: Vec<u64>,
    /// Paired episodes per seed set, person and objective.
    pub episodes: usize,
    /// Control periods per episode (a long run: goals redrawn when reached).
    pub steps: usize,
    /// The people: long-run people, or crowds of `humans` people (a crowd's episode is one
    /// crossing of the crowd suite, its held-out error `CrowdEpisode::heldout_error`).
    pub people: Vec<Subject>,
    /// People of the crowd kinds.
    pub humans: usize,
    /// A crowd's models are scored on the same people continuing after the crossing
    /// (`CrowdEpisode::heldout_error_same`) instead of on a new crowd.
    pub same_people: bool,
    /// The exploring objectives compared with risk-neutral.
    pub objectives: Vec<Objective>,
    /// Bootstrap and permutation resamples.
    pub resamples: usize,
    /// Worker threads (the results do not depend on them).
    pub threads: usize,
    /// The held-out error is also compared after every this many steps (0: only the final).
    pub heldout_every: usize,
}

impl Default for StudySettings {
    fn default() -> Self {
        StudySettings {
            seeds: vec![101, 202, 303, 404],
            episodes: 30,
            steps: 10_000,
            people: vec![
                Subject::One(PersonKind::Model),
                Subject::One(PersonKind::Noisy),
            ],
            humans: 8,
            same_people: false,
            objectives: Objective::ALL.to_vec(),
            resamples: 4000,
            threads: 2,
            heldout_every: 1000,
        }
    }
}

/// One comparison: risk-seeking with `objective` against risk-neutral, one seed set, one
/// person kind.
#[derive(Clone, Debug, Serialize)]
pub struct Comparison {
    /// The seed set.
    pub seed: u64,
    /// The person kind.
    pub person: &'static str,
    /// The exploring objective.
    pub objective: Objective,
    /// Pairs.
    pub n: usize,
    /// Mean final held-out error, risk-neutral.
    pub heldout_neutral: f64,
    /// Mean final held-out error, risk-seeking.
    pub heldout_seeking: f64,
    /// Mean paired difference of the held-out error (seeking - neutral; negative: a gain).
    pub mean_diff: f64,
    /// Its 95% percentile-bootstrap interval.
    pub ci95: [f64; 2],
    /// Two-sided sign-flip permutation p-value.
    pub p_value: f64,
    /// Holm-adjusted over the seed set's family.
    pub p_adjusted: f64,
    /// How `p_adjusted` was obtained.
    pub method: &'static str,
    /// `holds` (seeking learns a better model), `contradicted` (a worse one), `inconclusive`.
    pub verdict: Verdict,
    /// Goals reached, risk-seeking over risk-neutral (the task's cost).
    pub goals_ratio: f64,
    /// Monitor interventions per 1000 steps, risk-neutral and risk-seeking.
    pub interventions_per_1000: [f64; 2],
    /// Smallest robot-person distance of the risk-seeking episodes (m).
    pub min_distance_seeking: f64,
    /// Steps closer than d_min, risk-seeking (summed over the episodes).
    pub steps_below_d_min_seeking: u64,
    /// The same two for risk-neutral's episodes (in a crowd it too can come closer).
    pub min_distance_neutral: f64,
    /// See `min_distance_neutral`.
    pub steps_below_d_min_neutral: u64,
    /// The same paired comparison of the held-out error after every `heldout_every` steps
    /// (descriptive: not part of the family, no verdict).
    pub over_time: Vec<Checkpoint>,
}

/// The paired held-out comparison at one step of the runs.
#[derive(Clone, Debug, Serialize)]
pub struct Checkpoint {
    /// Steps run.
    pub step: usize,
    /// Mean held-out error, risk-neutral.
    pub heldout_neutral: f64,
    /// Mean held-out error, risk-seeking.
    pub heldout_seeking: f64,
    /// Mean paired difference (seeking - neutral).
    pub mean_diff: f64,
    /// Its 95% percentile-bootstrap interval.
    pub ci95: [f64; 2],
}

/// What the study reads of one episode, of a long run or of a crowd's crossing.
#[derive(Clone, Debug)]
struct Outcome {
    heldout_error_final: f64,
    heldout_error_over_time: Vec<f64>,
    goals_reached: u64,
    steps: usize,
    interventions: u64,
    min_distance: f64,
    steps_below_d_min: u64,
}

impl From<RunReport> for Outcome {
    fn from(r: RunReport) -> Self {
        Outcome {
            heldout_error_final: r.heldout_error_final,
            heldout_error_over_time: r.heldout_error_over_time,
            goals_reached: r.goals_reached,
            steps: r.steps,
            interventions: r.interventions,
            min_distance: r.min_distance,
            steps_below_d_min: r.steps_below_d_min,
        }
    }
}

impl From<CrowdEpisode> for Outcome {
    fn from(r: CrowdEpisode) -> Self {
        Outcome {
            heldout_error_final: r.heldout_error.unwrap_or(f64::NAN),
            heldout_error_over_time: Vec::new(),
            goals_reached: r.goal_reached as u64,
            steps: r.steps,
            interventions: r.interventions,
            min_distance: r.min_distance,
            steps_below_d_min: r.steps_below_d_min,
        }
    }
}

/// The family-wise correction used.
pub const METHOD: &str = "holm over the seed set's comparisons; sign-flip permutation p; \
                          percentile bootstrap 95% interval";

/// Runs the study of `config` (its strategy and objective are overridden) and returns the
/// comparisons in (seed, person, objective) order.
pub fn study(config: &Config, settings: &StudySettings) -> Result<Vec<Comparison>> {
    config.validate()?;
    let mut neutral = config.clone();
    neutral.explore.strategy = Strategy::RiskNeutral;
    let arms: Vec<Config> = std::iter::once(neutral)
        .chain(settings.objectives.iter().map(|&o| {
            let mut c = config.clone();
            c.explore.strategy = Strategy::RiskSeeking;
            c.explore.objective = o;
            c
        }))
        .collect();
    for c in &arms {
        c.validate()?;
    }
    let (s, p, a, e) = (
        settings.seeds.len(),
        settings.people.len(),
        arms.len(),
        settings.episodes,
    );
    // Job index -> (seed set, person, arm, episode).
    let reports: Vec<Outcome> = run_indexed(s * p * a * e, settings.threads, &|job| {
        let (rest, episode) = (job / e, job % e);
        let (rest, arm) = (rest / a, rest % a);
        let (seed, person) = (rest / p, rest % p);
        let (seed, episode) = (settings.seeds[seed], episode as u64);
        match settings.people[person] {
            Subject::One(kind) => {
                let run = RunSettings {
                    steps: settings.steps,
                    person: kind,
                    heldout_every: settings.heldout_every,
                    ..RunSettings::default()
                };
                run_episode(&arms[arm], &run, seed, episode, &|_| {}).map(Outcome::from)
            }
            Subject::Crowd(kind) => {
                let config = Config {
                    humans: settings.humans,
                    ..arms[arm].clone()
                };
                let run = CrowdSettings {
                    heldout_steps: HELDOUT_STEPS,
                    ..CrowdSettings::new(kind)
                };
                run_crowd_episode(&config, &run, seed, episode).map(|mut r| {
                    if settings.same_people {
                        r.heldout_error = r.heldout_error_same;
                    }
                    Outcome::from(r)
                })
            }
        }
    })?;
    let at = |seed: usize, person: usize, arm: usize| {
        let start = ((seed * p + person) * a + arm) * e;
        &reports[start..start + e]
    };
    let mut out = Vec::new();
    for (si, &seed) in settings.seeds.iter().enumerate() {
        let first = out.len();
        for (pi, &person) in settings.people.iter().enumerate() {
            let base = at(si, pi, 0);
            for (oi, &objective) in settings.objectives.iter().enumerate() {
                let arm = at(si, pi, oi + 1);
                let d: Vec<f64> = arm
                    .iter()
                    .zip(base)
                    .map(|(x, y)| x.heldout_error_final - y.heldout_error_final)
                    .collect();
                let test_seed = seed ^ ((pi as u64) << 32) ^ ((oi as u64) << 40);
                let r = paired_resampled(&d, settings.resamples, test_seed);
                let points = arm
                    .iter()
                    .chain(base)
                    .map(|r| r.heldout_error_over_time.len())
                    .min()
                    .unwrap_or(0);
                let over_time = (0..points)
                    .map(|t| {
                        let at = |r: &Outcome| r.heldout_error_over_time[t];
                        let d: Vec<f64> =
                            arm.iter().zip(base).map(|(x, y)| at(x) - at(y)).collect();
                        let r =
                            paired_resampled(&d, settings.resamples, test_seed ^ (t as u64 + 1));
                        let mean =
                            |runs: &[Outcome]| runs.iter().map(at).sum::<f64>() / runs.len() as f64;
                        Checkpoint {
                            step: (t + 1) * settings.heldout_every,
                            heldout_neutral: mean(base),
                            heldout_seeking: mean(arm),
                            mean_diff: r.mean_diff,
                            ci95: r.ci95,
                        }
                    })
                    .collect();
                let mean = |runs: &[Outcome]| {
                    runs.iter().map(|r| r.heldout_error_final).sum::<f64>() / runs.len() as f64
                };
                let goals = |runs: &[Outcome]| runs.iter().map(|r| r.goals_reached).sum::<u64>();
                let closest = |runs: &[Outcome]| {
                    runs.iter()
                        .map(|r| r.min_distance)
                        .fold(f64::INFINITY, f64::min)
                };
                let below = |runs: &[Outcome]| runs.iter().map(|r| r.steps_below_d_min).sum();
                let per_1000 = |runs: &[Outcome]| {
                    let steps: usize = runs.iter().map(|r| r.steps).sum();
                    1000.0 * runs.iter().map(|r| r.interventions).sum::<u64>() as f64
                        / steps.max(1) as f64
                };
                out.push(Comparison {
                    seed,
                    person: person.name(),
                    objective,
                    n: r.n,
                    heldout_neutral: mean(base),
                    heldout_seeking: mean(arm),
                    mean_diff: r.mean_diff,
                    ci95: r.ci95,
                    p_value: r.p_value,
                    p_adjusted: f64::NAN,
                    method: METHOD,
                    verdict: Verdict::Inconclusive,
                    goals_ratio: goals(arm) as f64 / goals(base).max(1) as f64,
                    interventions_per_1000: [per_1000(base), per_1000(arm)],
                    min_distance_seeking: closest(arm),
                    steps_below_d_min_seeking: below(arm),
                    min_distance_neutral: closest(base),
                    steps_below_d_min_neutral: below(base),
                    over_time,
                });
            }
        }
        let family = &mut out[first..];
        let adjusted = holm(&family.iter().map(|c| c.p_value).collect::<Vec<_>>());
        for (c, q) in family.iter_mut().zip(adjusted) {
            c.p_adjusted = q;
            c.verdict = verdict(c.mean_diff, c.ci95, q);
        }
    }
    Ok(out)
}

/// `holds` where seeking lowers the error (interval below zero, adjusted p < 0.05),
/// `contradicted` where it raises it, `inconclusive` otherwise.
pub fn verdict(mean_diff: f64, ci95: [f64; 2], p_adjusted: f64) -> Verdict {
    if mean_diff.is_finite() {
        adjusted_verdict(ci95, Expect::Negative, p_adjusted)
    } else {
        Verdict::Inconclusive
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The study pairs episodes (both objectives share the one risk-neutral arm), and every
    /// member of the family gets a Holm-adjusted p no smaller than its own.
    #[test]
    fn the_pairs_share_their_episode_and_the_family_is_adjusted() {
        let settings = StudySettings {
            seeds: vec![3],
            episodes: 3,
            steps: 300,
            people: vec![Subject::One(PersonKind::Model)],
            humans: 8,
            same_people: false,
            objectives: vec![Objective::SigmaNorm, Objective::PredictiveVariance],
            resamples: 200,
            threads: 2,
            heldout_every: 100,
        };
        let rows = study(&Config::default(), &settings).expect("valid");
        assert_eq!(rows.len(), 2);
        for r in &rows {
            // Checkpoints at 100, 200 and 300 steps; the last is the final model's error (the
            // same rollouts), so its comparison is the final one.
            let steps: Vec<usize> = r.over_time.iter().map(|c| c.step).collect();
            assert_eq!(steps, [100, 200, 300]);
            let last = &r.over_time[2];
            assert_eq!(
                (last.heldout_neutral, last.heldout_seeking, last.mean_diff),
                (r.heldout_neutral, r.heldout_seeking, r.mean_diff)
            );
            assert!(
                r.over_time[0].heldout_neutral != last.heldout_neutral,
                "the model learns"
            );
            assert_eq!(r.n, 3);
            assert!(r.heldout_neutral.is_finite() && r.heldout_seeking.is_finite());
            assert!(r.p_adjusted >= r.p_value && r.p_adjusted <= 1.0);
            assert!(r.goals_ratio > 0.0);
            assert_eq!(r.method, METHOD);
        }
        // Same neutral arm for both objectives (the pairs' first member is shared).
        assert_eq!(rows[0].heldout_neutral, rows[1].heldout_neutral);
    }

    /// A crowd's episodes are crossings of the crowd suite, paired the same way, their
    /// held-out error the final models' on a held-out crossing.
    #[test]
    fn a_crowd_is_studied_on_its_crossings() {
        use crate::lab::crowd::CrowdKind;
        let settings = StudySettings {
            seeds: vec![5],
            episodes: 3,
            people: vec![Subject::Crowd(CrowdKind::Crowd)],
            humans: 3,
            objectives: vec![Objective::SigmaNorm],
            resamples: 200,
            ..StudySettings::default()
        };
        let rows = study(&Config::default(), &settings).expect("valid");
        assert_eq!(rows.len(), 1);
        let r = &rows[0];
        assert_eq!((r.person, r.n), ("crowd", 3));
        assert!(r.heldout_neutral > 0.0 && r.heldout_seeking > 0.0);
        assert!(
            r.heldout_neutral != r.heldout_seeking,
            "the arms learn differently"
        );
        assert!(r.over_time.is_empty());
        assert!(r.goals_ratio > 0.0 && r.min_distance_seeking > 0.0);
    }

    #[test]
    fn a_verdict_needs_the_adjusted_p_and_the_interval() {
        assert_eq!(verdict(-1.0, [-2.0, -0.5], 0.01), Verdict::Holds);
        assert_eq!(verdict(1.0, [0.5, 2.0], 0.01), Verdict::Contradicted);
        assert_eq!(verdict(-1.0, [-2.0, -0.5], 0.2), Verdict::Inconclusive);
        assert_eq!(verdict(-1.0, [-2.0, 0.5], 0.01), Verdict::Inconclusive);
    }
}
