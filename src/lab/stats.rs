//! Paired comparisons with a verdict: the mean difference of paired samples, its 95%
//! confidence interval and two-sided p-value from Student's t (statrs), and the verdict the
//! interval carries (a claim holds or is contradicted only where the interval excludes zero);
//! exact (Clopper-Pearson) intervals of a rate, for the safety campaigns.

use crate::config::Objective;
use serde::{Deserialize, Serialize};
use statrs::distribution::{Beta, ContinuousCDF, StudentsT};

/// What a claim predicts about the mean difference.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Expect {
    /// The difference is negative (the first is lower).
    Negative,
    /// The difference is positive.
    Positive,
}

/// Whether the data carry the claim.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// The interval excludes zero on the predicted side.
    Holds,
    /// The interval excludes zero on the other side.
    Contradicted,
    /// The interval contains zero (or there are too few pairs).
    Inconclusive,
}

impl Verdict {
    /// The name summary.json writes.
    pub fn name(self) -> &'static str {
        match self {
            Verdict::Holds => "holds",
            Verdict::Contradicted => "contradicted",
            Verdict::Inconclusive => "inconclusive",
        }
    }
}

/// A paired comparison.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Paired {
    /// Number of pairs.
    pub n: usize,
    /// Mean of the differences.
    pub mean_diff: f64,
    /// 95% confidence interval of the mean difference (paired t).
    pub ci95: [f64; 2],
    /// Two-sided p-value of "mean difference = 0".
    pub p_value: f64,
}

/// The paired t comparison of the differences `d` (first minus second of each pair).
pub fn paired(d: &[f64]) -> Paired {
    let n = d.len();
    let mean = d.iter().sum::<f64>() / n.max(1) as f64;
    if n < 2 {
        return Paired::undetermined(n, mean);
    }
    let var = d.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (n - 1) as f64;
    let se = (var / n as f64).sqrt();
    let t = StudentsT::new(0.0, 1.0, (n - 1) as f64).expect("n > 1 degrees of freedom");
    let q = t.inverse_cdf(0.975);
    if se == 0.0 {
        // Every pair has the same difference: the interval is that point.
        return Paired {
            n,
            mean_diff: mean,
            ci95: [mean, mean],
            p_value: if mean == 0.0 { 1.0 } else { 0.0 },
        };
    }
    let stat = mean / se;
    Paired {
        n,
        mean_diff: mean,
        ci95: [mean - q * se, mean + q * se],
        p_value: 2.0 * (1.0 - t.cdf(stat.abs())),
    }
}

/// The mean of per-unit differences pooled over clusters: cluster i contributed `sums[i]`
/// (the sum of its units' differences) over `counts[i]` units. The mean is sum(sums) /
/// sum(counts) (every unit weighs the same), its 95% interval from the cluster-robust (CR1)
/// standard error se^2 = G / (G - 1) sum_i (sums_i - mean counts_i)^2 / (sum counts)^2 with
/// Student's t on G - 1 degrees of freedom, G the clusters with a unit. Units within a cluster
/// may be correlated; clusters are taken as independent. `n` is G.
pub fn clustered_mean(sums: &[f64], counts: &[f64]) -> Paired {
    let clusters: Vec<(f64, f64)> = sums
        .iter()
        .zip(counts)
        .filter(|(_, c)| **c > 0.0)
        .map(|(s, c)| (*s, *c))
        .collect();
    let g = clusters.len();
    let total: f64 = clusters.iter().map(|c| c.1).sum();
    let mean = clusters.iter().map(|c| c.0).sum::<f64>() / total.max(f64::MIN_POSITIVE);
    if g < 2 {
        return Paired::undetermined(g, if g == 0 { 0.0 } else { mean });
    }
    let gf = g as f64;
    let ss: f64 = clusters.iter().map(|(s, c)| (s - mean * c).powi(2)).sum();
    let se = (gf / (gf - 1.0) * ss).sqrt() / total;
    let t = StudentsT::new(0.0, 1.0, gf - 1.0).expect("g > 1 degrees of freedom");
    if se == 0.0 {
        return Paired {
            n: g,
            mean_diff: mean,
            ci95: [mean, mean],
            p_value: if mean == 0.0 { 1.0 } else { 0.0 },
        };
    }
    let q = t.inverse_cdf(0.975);
    Paired {
        n: g,
        mean_diff: mean,
        ci95: [mean - q * se, mean + q * se],
        p_value: 2.0 * (1.0 - t.cdf((mean / se).abs())),
    }
}

impl Paired {
    /// Too few pairs to say anything: the whole line as the interval, p = 1.
    fn undetermined(n: usize, mean_diff: f64) -> Paired {
        Paired {
            n,
            mean_diff,
            ci95: [f64::NEG_INFINITY, f64::INFINITY],
            p_value: 1.0,
        }
    }

    /// The verdict for a claim that predicts `expect` (`interval_verdict` of `ci95`).
    pub fn verdict(&self, expect: Expect) -> Verdict {
        interval_verdict(self.ci95, expect)
    }
}

/// The verdict of the interval `ci95` for a claim that predicts `expect`: `holds` or
/// `contradicted` where it excludes zero on that side or the other, else `inconclusive`.
pub fn interval_verdict(ci95: [f64; 2], expect: Expect) -> Verdict {
    let [lo, hi] = ci95;
    let (below, above) = (hi < 0.0, lo > 0.0);
    match expect {
        Expect::Negative if below => Verdict::Holds,
        Expect::Negative if above => Verdict::Contradicted,
        Expect::Positive if above => Verdict::Holds,
        Expect::Positive if below => Verdict::Contradicted,
        _ => Verdict::Inconclusive,
    }
}

/// `interval_verdict` of a comparison in a family: `inconclusive` unless its p adjusted for
/// the family is below 0.05 (NaN counts as not).
pub fn adjusted_verdict(ci95: [f64; 2], expect: Expect, p_adjusted: f64) -> Verdict {
    if p_adjusted.is_nan() || p_adjusted >= 0.05 {
        Verdict::Inconclusive
    } else {
        interval_verdict(ci95, expect)
    }
}

/// One checked claim.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Claim {
    /// `H1`, `H2`, `H3`, `table1_order`, `nn_order` or `influence`.
    pub id: String,
    /// The regime.
    pub regime: String,
    /// The uncertainty type (or the two compared, for H3).
    pub uncertainty: String,
    /// `on`, `off`, or `on - off` (H2, influence).
    pub safety: String,
    /// The exploring strategies' objective.
    pub objective: Objective,
    /// What is compared (the paired difference).
    pub compared: String,
    /// What the paper says.
    pub paper: String,
    /// The sign the claim predicts for the difference.
    pub expected: Expect,
    /// Pairs (episodes).
    pub n: usize,
    /// Mean paired difference.
    pub mean_diff: f64,
    /// Its 95% confidence interval (the percentile bootstrap of the mean difference).
    pub ci95: [f64; 2],
    /// Two-sided p-value (the sign-flip permutation test).
    pub p_value: f64,
    /// `p_value` adjusted for the family of the regime's claims (`method`).
    #[serde(default = "not_adjusted")]
    pub p_adjusted: f64,
    /// How `ci95`, `p_value` and `p_adjusted` were obtained.
    #[serde(default)]
    pub method: String,
    /// `holds`, `contradicted` or `inconclusive`: `holds` or `contradicted` only where the
    /// interval excludes zero and `p_adjusted` is below 0.05.
    pub verdict: Verdict,
    /// Why a verdict is what it is where the numbers alone do not say (empty otherwise).
    pub note: String,
}

/// `p_adjusted` of a claim read from a summary written before it existed.
fn not_adjusted() -> f64 {
    f64::NAN
}

/// The exact (Clopper-Pearson) two-sided interval of a rate at `confidence` (for example
/// 0.95) from `k` events in `n` trials: [0, 1] for n = 0. It covers the true rate with at
/// least that probability whatever the rate, also for k = 0 (where a normal approximation
/// claims a zero-width interval).
pub fn clopper_pearson(k: u64, n: u64, confidence: f64) -> [f64; 2] {
    if n == 0 || k > n || !(confidence > 0.0 && confidence < 1.0) {
        return [0.0, 1.0];
    }
    let alpha = 1.0 - confidence;
    let (k, n) = (k as f64, n as f64);
    let quantile = |a: f64, b: f64, p: f64| {
        Beta::new(a, b)
            .map(|d| d.inverse_cdf(p))
            .unwrap_or(f64::NAN)
    };
    let lo = if k == 0.0 {
        0.0
    } else {
        quantile(k, n - k + 1.0, alpha / 2.0)
    };
    let hi = if k == n {
        1.0
    } else {
        quantile(k + 1.0, n - k, 1.0 - alpha / 2.0)
    };
    [lo, hi]
}

/// A paired comparison that does not lean on normality: the mean difference, its 95%
/// bootstrap interval (percentile, `resamples` resamples of the pairs) and the two-sided
/// p-value of the sign-flip permutation test (under "no difference" each pair's difference is
/// as likely negated: `resamples` random sign patterns, p = (1 + #{|mean*| >= |mean|}) /
/// (1 + resamples)). Both hold for heavy-tailed differences, where Student's t interval is
/// too narrow or too wide. Seeded: the same `seed` gives the same numbers.
pub fn paired_resampled(d: &[f64], resamples: usize, seed: u64) -> Paired {
    use rand::{Rng, SeedableRng};
    let n = d.len();
    let mean = d.iter().sum::<f64>() / n.max(1) as f64;
    if n < 2 || resamples == 0 {
        return Paired::undetermined(n, mean);
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut means: Vec<f64> = (0..resamples)
        .map(|_| (0..n).map(|_| d[rng.random_range(0..n)]).sum::<f64>() / n as f64)
        .collect();
    means.sort_by(f64::total_cmp);
    let at = |q: f64| means[((q * resamples as f64) as usize).min(resamples - 1)];
    // Ties count as extreme (a tolerance for the rounding of equal sums).
    let extreme = mean.abs() * (1.0 - 1e-12);
    let hits = (0..resamples)
        .filter(|_| {
            let flipped: f64 = d
                .iter()
                .map(|x| if rng.random::<bool>() { *x } else { -*x })
                .sum();
            (flipped / n as f64).abs() >= extreme
        })
        .count();
    Paired {
        n,
        mean_diff: mean,
        ci95: [at(0.025), at(0.975)],
        p_value: (1 + hits) as f64 / (1 + resamples) as f64,
    }
}

/// Holm's step-down adjustment of the p-values of one family of tests: the family-wise
/// error stays at most alpha when every test whose adjusted p is below alpha is called
/// significant. p_(i) sorted ascending becomes max_{j <= i} min(1, (m - j + 1) p_(j)).
pub fn holm(p: &[f64]) -> Vec<f64> {
    let m = p.len();
    let mut order: Vec<usize> = (0..m).collect();
    order.sort_by(|&a, &b| p[a].total_cmp(&p[b]));
    let mut adjusted = vec![1.0; m];
    let mut running: f64 = 0.0;
    for (rank, &i) in order.iter().enumerate() {
        running = running.max(((m - rank) as f64 * p[i]).min(1.0));
        adjusted[i] = running;
    }
    adjusted
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Closed forms: k = 0 gives the upper bound 1 - (alpha/2)^(1/n), k = n the lower bound
    /// (alpha/2)^(1/n); a textbook value for k = 5 of n = 20 (0.0866, 0.4910).
    #[test]
    fn clopper_pearson_by_hand() {
        let [lo, hi] = clopper_pearson(0, 100, 0.95);
        assert_eq!(lo, 0.0);
        assert!((hi - (1.0 - 0.025f64.powf(0.01))).abs() < 1e-9, "{hi}");
        let [lo, hi] = clopper_pearson(10, 10, 0.95);
        assert!((lo - 0.025f64.powf(0.1)).abs() < 1e-9 && hi == 1.0, "{lo}");
        let [lo, hi] = clopper_pearson(5, 20, 0.95);
        assert!(
            (lo - 0.0866).abs() < 1e-4 && (hi - 0.4910).abs() < 1e-4,
            "{lo} {hi}"
        );
        assert_eq!(clopper_pearson(0, 0, 0.95), [0.0, 1.0]);
    }

    /// A textbook case: differences 1..=5 have mean 3, sd sqrt(2.5), se sqrt(0.5), and
    /// t_{0.975, 4} = 2.7764451051977987.
    /// Three clusters by hand: sums (1, 2, 6) over counts (1, 2, 3): mean 9 / 6 = 1.5;
    /// residuals 1 - 1.5, 2 - 3, 6 - 4.5 = (-0.5, -1, 1.5), squares 3.5; se^2 = 3/2 * 3.5 / 36,
    /// se = 0.38188; t(2, 0.975) = 4.302653. With one unit per cluster it is the paired t.
    #[test]
    fn clustered_mean_by_hand() {
        let c = clustered_mean(&[1.0, 2.0, 6.0], &[1.0, 2.0, 3.0]);
        assert_eq!(c.n, 3);
        assert!((c.mean_diff - 1.5).abs() < 1e-15);
        let se = (1.5f64 * 3.5 / 36.0).sqrt();
        assert!(
            (c.ci95[0] - (1.5 - 4.302653 * se)).abs() < 1e-5,
            "{:?}",
            c.ci95
        );
        assert!(
            (c.ci95[1] - (1.5 + 4.302653 * se)).abs() < 1e-5,
            "{:?}",
            c.ci95
        );
        // An empty cluster does not count.
        assert_eq!(
            clustered_mean(&[1.0, 2.0, 6.0, 0.0], &[1.0, 2.0, 3.0, 0.0]),
            c
        );
        let d = [0.3, -0.1, 0.4, 0.2, 0.05];
        let (a, b) = (clustered_mean(&d, &[1.0; 5]), paired(&d));
        assert!((a.ci95[0] - b.ci95[0]).abs() < 1e-12 && (a.ci95[1] - b.ci95[1]).abs() < 1e-12);
    }

    #[test]
    fn paired_t_by_hand() {
        let p = paired(&[1.0, 2.0, 3.0, 4.0, 5.0]);
        let half = 2.776_445_105_197_799 * 0.5f64.sqrt();
        assert!((p.mean_diff - 3.0).abs() < 1e-15);
        assert!((p.ci95[0] - (3.0 - half)).abs() < 1e-9 && (p.ci95[1] - (3.0 + half)).abs() < 1e-9);
        // t = 3 / sqrt(0.5) = 4.2426; two-sided p for 4 degrees of freedom = 0.013236.
        assert!((p.p_value - 0.013_236).abs() < 1e-5, "{}", p.p_value);
        assert_eq!(p.verdict(Expect::Positive), Verdict::Holds);
        assert_eq!(p.verdict(Expect::Negative), Verdict::Contradicted);
        let zero = paired(&[1.0, -1.0, 2.0, -2.0]);
        assert_eq!(zero.verdict(Expect::Positive), Verdict::Inconclusive);
        let tie = paired(&[0.0; 10]);
        assert_eq!((tie.ci95, tie.p_value), ([0.0, 0.0], 1.0));
        assert_eq!(tie.verdict(Expect::Negative), Verdict::Inconclusive);
    }

    /// Holm by hand: p = (0.01, 0.04, 0.03, 0.5), m = 4: sorted 0.01, 0.03, 0.04, 0.5 become
    /// 0.04, max(0.04, 0.09), max(0.09, 0.08), max(0.09, 0.5).
    #[test]
    fn holm_multiplies_the_ordered_p_values_and_keeps_them_monotone() {
        let adj = holm(&[0.01, 0.04, 0.03, 0.5]);
        let want = [0.04, 0.09, 0.09, 0.5];
        for (a, w) in adj.iter().zip(want) {
            assert!((a - w).abs() < 1e-12, "{adj:?}");
        }
        assert_eq!(holm(&[0.6, 0.9]), vec![1.0, 1.0]);
    }

    /// On a near-normal sample the bootstrap interval is close to the t interval and both
    /// tests reject "no difference"; the numbers are seeded; on a heavy-tailed sample (one
    /// large negative difference among small positive ones) the bootstrap interval follows the
    /// data's skew instead of the t interval's symmetric spread.
    #[test]
    fn resampled_comparison_agrees_with_t_on_normal_data_and_is_seeded() {
        let mut seed = 11u64;
        // Sums of uniforms: close to normal, mean 0.3.
        let d: Vec<f64> = (0..200)
            .map(|_| {
                0.3 + (0..6)
                    .map(|_| crate::test_support::lcg(&mut seed))
                    .sum::<f64>()
                    / 2.0
            })
            .collect();
        let t = paired(&d);
        let r = paired_resampled(&d, 4000, 1);
        let width = t.ci95[1] - t.ci95[0];
        assert!(
            (r.ci95[0] - t.ci95[0]).abs() < 0.1 * width,
            "{r:?} vs {t:?}"
        );
        assert!(
            (r.ci95[1] - t.ci95[1]).abs() < 0.1 * width,
            "{r:?} vs {t:?}"
        );
        assert!(t.p_value < 1e-4 && r.p_value <= 2.0 / 4001.0, "{t:?} {r:?}");
        assert_eq!(r, paired_resampled(&d, 4000, 1));
        // No difference: a large p.
        let centred: Vec<f64> = d.iter().map(|x| x - t.mean_diff).collect();
        assert!(paired_resampled(&centred, 4000, 2).p_value > 0.5);
        // Heavy tail: 30 differences of 0.01 and one of -5: the t interval spans zero widely,
        // the bootstrap's lower end is the bulk's when the outlier is left out often enough.
        let mut heavy = vec![0.01; 30];
        heavy.push(-5.0);
        let t = paired(&heavy);
        let r = paired_resampled(&heavy, 4000, 3);
        assert!(t.ci95[0] < 0.0 && t.ci95[1] > 0.0);
        assert!(
            r.ci95[1] > t.mean_diff && r.ci95[1] <= 0.01 + 1e-12,
            "{r:?}"
        );
    }
}
