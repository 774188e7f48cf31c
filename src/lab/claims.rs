//! The paper's claims, checked on a reproduction: one entry per claim x regime x uncertainty x
//! safety (and objective), each a paired comparison over the same episodes: the percentile
//! bootstrap interval of the mean difference and the sign-flip permutation p-value
//! (`stats::paired_resampled`: both hold for the heavy-tailed differences of episodes where
//! the paths cross or not), the p-values of one regime's claims adjusted as one family by
//! Holm's method (`p_adjusted`, `method`). A claim holds or is contradicted only where its
//! interval excludes zero and its adjusted p is below 0.05.
//!
//! - `H1` (risk-seeking improves the model): final held-out error, risk-seeking minus
//!   risk-neutral, expected negative.
//! - `H2` (the safety controller lowers the efficiency of adaptation): held-out error with
//!   safety minus without, expected positive, per strategy.
//! - `H3` (exploration helps most under interactive uncertainty): the risk-seeking gain over
//!   risk-neutral (neutral minus seeking held-out error) under interactive uncertainty minus
//!   that under intrinsic (and under full) uncertainty, expected positive.
//! - `table1_order` (Table I): interventions per episode with safety on, risk-seeking (and
//!   risk-averse) minus risk-neutral, expected with the sign of the paper's Table I.
//! - `nn_order` (Section VIII): with the network model, risk-seeking learns the best model
//!   (seeking minus neutral held-out error, negative) and risk-averse the worst (averse minus
//!   neutral, positive).
//! - `influence` (Section IX): the cost of safety for risk-seeking (held-out error on minus off)
//!   is smaller at gamma = 70 than at 30: the cost at 30 minus the cost at 70, positive.

use crate::config::{HumanModelKind, Objective, Strategy, Uncertainty};
use crate::lab::experiments::{RunKey, RunSummary, Summary, UNCERTAINTIES};
use crate::lab::stats::{adjusted_verdict, holm, paired_resampled, Claim, Expect, Verdict};

/// Resamples of the bootstrap and of the permutation test per claim.
pub const RESAMPLES: usize = 10_000;

/// How a claim's interval and p-values are obtained (`Claim::method`).
pub const METHOD: &str = "percentile bootstrap 95% interval; sign-flip permutation p; holm over \
                          the regime's claims";

/// Table I of the paper (interventions, safety on), mean +- SD: (seeking, averse, neutral).
pub const PAPER_TABLE_I: [(&str, [(f64, f64); 3]); 4] = [
    ("intrinsic", [(4.6, 0.2), (4.6, 0.3), (5.2, 1.7)]),
    ("interactive", [(19.7, 2.3), (0.9, 0.09), (6.3, 2.0)]),
    ("full", [(13.2, 3.5), (4.5, 0.7), (7.0, 1.4)]),
    ("neural network", [(7.2, 1.3), (4.6, 2.5), (4.2, 1.8)]),
];

struct Ctx<'a> {
    s: &'a Summary,
    regime: &'a str,
    gamma: f64,
    out: Vec<Claim>,
}

impl<'a> Ctx<'a> {
    fn run(
        &self,
        model: HumanModelKind,
        u: Uncertainty,
        st: Strategy,
        objective: Objective,
        safety: bool,
        gamma: f64,
    ) -> Option<&'a RunSummary> {
        self.s.run(&RunKey {
            regime: self.regime,
            model: model.name(),
            uncertainty: u,
            strategy: st,
            objective,
            safety,
            gamma,
        })
    }

    #[allow(clippy::too_many_arguments)]
    fn push(
        &mut self,
        id: &str,
        uncertainty: String,
        safety: &str,
        objective: Objective,
        compared: String,
        paper: &str,
        expected: Expect,
        d: Vec<f64>,
    ) {
        // A seed of its own per claim of the regime, from its position (deterministic).
        let seed = 0x5afe_0000 ^ self.out.len() as u64;
        let p = paired_resampled(&d, RESAMPLES, seed);
        let note = if !d.is_empty() && d.iter().all(|x| *x == 0.0) {
            if uncertainty == "intrinsic" {
                "identical runs: under intrinsic uncertainty Sigma_H does not depend on the \
                 control, so every strategy keeps the reference"
            } else {
                "identical runs"
            }
        } else {
            ""
        };
        self.out.push(Claim {
            note: note.into(),
            id: id.into(),
            regime: self.regime.into(),
            uncertainty,
            safety: safety.into(),
            objective,
            compared,
            paper: paper.into(),
            expected,
            n: p.n,
            mean_diff: p.mean_diff,
            // Set with `p_adjusted`, once the regime's family is known (`check`).
            verdict: Verdict::Inconclusive,
            ci95: p.ci95,
            p_value: p.p_value,
            p_adjusted: f64::NAN,
            method: METHOD.into(),
        });
    }
}

fn diff(a: &[f64], b: &[f64]) -> Vec<f64> {
    a.iter().zip(b).map(|(x, y)| x - y).collect()
}

fn heldout(r: &RunSummary) -> &[f64] {
    &r.episode_final_heldout_error
}

fn on_off(safety: bool) -> &'static str {
    if safety {
        "on"
    } else {
        "off"
    }
}

/// Every claim, in every regime of `s`.
pub fn check(s: &Summary) -> Vec<Claim> {
    let mut out = Vec::new();
    for regime in &s.settings.regimes {
        let mut c = Ctx {
            s,
            regime: &regime.name,
            gamma: s.settings.gamma,
            out: Vec::new(),
        };
        regime_claims(&mut c);
        let adjusted = holm(&c.out.iter().map(|c| c.p_value).collect::<Vec<_>>());
        for (claim, q) in c.out.iter_mut().zip(adjusted) {
            claim.p_adjusted = q;
            claim.verdict = adjusted_verdict(claim.ci95, claim.expected, q);
        }
        out.extend(c.out);
    }
    out
}

fn regime_claims(c: &mut Ctx<'_>) {
    use HumanModelKind::{Linear, Mlp};
    use Strategy::{RiskAverse, RiskNeutral, RiskSeeking};
    let g = c.gamma;
    let sigma = Objective::SigmaNorm;
    let objectives = c.s.settings.objectives.clone();
    // H1.
    for &objective in &objectives {
        for u in UNCERTAINTIES {
            for safety in [true, false] {
                let (Some(seek), Some(neu)) = (
                    c.run(Linear, u, RiskSeeking, objective, safety, g),
                    c.run(Linear, u, RiskNeutral, sigma, safety, g),
                ) else {
                    continue;
                };
                let d = diff(heldout(seek), heldout(neu));
                c.push(
                    "H1",
                    u.name().into(),
                    on_off(safety),
                    objective,
                    format!("final held-out error: risk_seeking ({objective}) - risk_neutral"),
                    "risk-seeking improves the estimated model (lower held-out error)",
                    Expect::Negative,
                    d,
                );
            }
        }
    }
    // H2.
    for u in UNCERTAINTIES {
        for st in [RiskNeutral, RiskSeeking, RiskAverse] {
            let (Some(on), Some(off)) = (
                c.run(Linear, u, st, sigma, true, g),
                c.run(Linear, u, st, sigma, false, g),
            ) else {
                continue;
            };
            let d = diff(heldout(on), heldout(off));
            c.push(
                "H2",
                u.name().into(),
                "on - off",
                sigma,
                format!("final held-out error of {st}: safety on - off"),
                "the safety controller lowers the efficiency of adaptation (higher held-out error)",
                Expect::Positive,
                d,
            );
        }
    }
    // H3.
    for safety in [true, false] {
        let gain = |c: &Ctx<'_>, u| -> Option<Vec<f64>> {
            let seek = c.run(Linear, u, RiskSeeking, sigma, safety, g)?;
            let neu = c.run(Linear, u, RiskNeutral, sigma, safety, g)?;
            Some(diff(heldout(neu), heldout(seek)))
        };
        let Some(inter) = gain(c, Uncertainty::Interactive) else {
            continue;
        };
        for other in [Uncertainty::Intrinsic, Uncertainty::Full] {
            let Some(o) = gain(c, other) else { continue };
            c.push(
                "H3",
                format!("interactive - {}", other.name()),
                on_off(safety),
                sigma,
                format!(
                    "risk-seeking gain in held-out error over risk-neutral: interactive - {}",
                    other.name()
                ),
                "active exploration helps most under interactive uncertainty",
                Expect::Positive,
                diff(&inter, &o),
            );
        }
    }
    // Table I (safety on).
    let table: Vec<(Uncertainty, [(f64, f64); 3])> = UNCERTAINTIES
        .iter()
        .zip(PAPER_TABLE_I.iter())
        .map(|(u, (_, p))| (*u, *p))
        .collect();
    for (u, paper) in table {
        // The paper's order: (seeking, averse, neutral).
        for (st, mean) in [(RiskSeeking, paper[0].0), (RiskAverse, paper[1].0)] {
            let (Some(a), Some(neu)) = (
                c.run(Linear, u, st, sigma, true, g),
                c.run(Linear, u, RiskNeutral, sigma, true, g),
            ) else {
                continue;
            };
            let ints = |r: &RunSummary| -> Vec<f64> {
                r.episode_interventions.iter().map(|v| *v as f64).collect()
            };
            let expected = if mean > paper[2].0 {
                Expect::Positive
            } else {
                Expect::Negative
            };
            c.push(
                "table1_order",
                u.name().into(),
                "on",
                sigma,
                format!("interventions per episode: {st} - risk_neutral"),
                &format!("Table I: {st} {mean} vs risk_neutral {}", paper[2].0),
                expected,
                diff(&ints(a), &ints(neu)),
            );
        }
    }
    // Section VIII.
    for safety in [true, false] {
        let u = Uncertainty::Full;
        let Some(neu) = c.run(Mlp, u, RiskNeutral, sigma, safety, g) else {
            continue;
        };
        for (st, expected, says) in [
            (
                RiskSeeking,
                Expect::Negative,
                "risk-seeking learns the best model",
            ),
            (
                RiskAverse,
                Expect::Positive,
                "risk-averse learns the worst model",
            ),
        ] {
            let Some(r) = c.run(Mlp, u, st, sigma, safety, g) else {
                continue;
            };
            c.push(
                "nn_order",
                u.name().into(),
                on_off(safety),
                sigma,
                format!("network model, final held-out error: {st} - risk_neutral"),
                says,
                expected,
                diff(heldout(r), heldout(neu)),
            );
        }
    }
    // Section IX.
    let gammas = c.s.settings.influence_gammas.clone();
    for &high in gammas.iter().filter(|x| **x > g) {
        let u = Uncertainty::Interactive;
        let cost = |c: &Ctx<'_>, gamma| -> Option<Vec<f64>> {
            let on = c.run(Linear, u, RiskSeeking, sigma, true, gamma)?;
            let off = c.run(Linear, u, RiskSeeking, sigma, false, gamma)?;
            Some(diff(heldout(on), heldout(off)))
        };
        let (Some(low_cost), Some(high_cost)) = (cost(c, g), cost(c, high)) else {
            continue;
        };
        c.push(
            "influence",
            u.name().into(),
            "on - off",
            sigma,
            format!("risk-seeking cost of safety in held-out error: gamma {g} - gamma {high}"),
            "with more influence safety costs risk-seeking less",
            Expect::Positive,
            diff(&low_cost, &high_cost),
        );
    }
}
