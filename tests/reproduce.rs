//! `reproduce` is deterministic (same seed, same bytes, whatever the thread count), its
//! comparisons are paired (every strategy of a regime on the same episodes, whose seeds do not
//! overlap between master seeds), and its summary.json carries the documented fields: regimes,
//! episode seeds, runs with their regime, and claims whose verdicts follow their intervals.

use safehri::lab::experiments::ExperimentSettings;
use safehri::lab::report::write_all;
use safehri::lab::reproduce;

fn run(threads: usize, seed: u64, dir: &std::path::Path) -> Vec<(String, Vec<u8>)> {
    let s = ExperimentSettings {
        episodes: 2,
        steps: 25,
        heldout_rollouts: 2,
        heldout_steps: 30,
        threads,
        seed,
        ..Default::default()
    };
    let (summary, results) = reproduce(&s, &|_, _, _| {}).unwrap();
    let files = write_all(dir, &summary, &results).unwrap();
    files
        .iter()
        .map(|p| {
            (
                p.file_name().unwrap().to_string_lossy().into_owned(),
                std::fs::read(p).unwrap(),
            )
        })
        .collect()
}

#[test]
fn same_seed_same_bytes_and_documented_fields() {
    let base = std::env::temp_dir().join(format!("safehri-reproduce-{}", std::process::id()));
    let a = run(1, 3, &base.join("a"));
    let b = run(2, 3, &base.join("b"));
    assert_eq!(a.len(), 6);
    for ((na, fa), (nb, fb)) in a.iter().zip(&b) {
        assert_eq!(na, nb);
        assert!(fa == fb, "{na} differs between runs");
    }
    let c = run(2, 4, &base.join("c"));
    assert!(a[0].1 != c[0].1, "another seed must give another summary");

    let summary: serde_json::Value = serde_json::from_slice(&a[0].1).unwrap();
    let regimes: Vec<&str> = summary["regimes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["name"].as_str().unwrap())
        .collect();
    assert_eq!(regimes, ["default", "noise_dominated", "paper"]);
    for r in summary["regimes"].as_array().unwrap() {
        let j = r["j_regime"].as_str().unwrap();
        assert!(
            j == "excitation_lowers_j" || j == "excitation_raises_j",
            "{j}"
        );
    }

    // Episode seeds: one per episode, distinct, and disjoint from the next master seed's.
    let seeds = |v: &serde_json::Value| -> Vec<u64> {
        v["episode_seeds"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_u64().unwrap())
            .collect()
    };
    let other: serde_json::Value = serde_json::from_slice(&c[0].1).unwrap();
    let (sa, sc) = (seeds(&summary), seeds(&other));
    assert_eq!(sa.len(), 2);
    assert!(sa[0] != sa[1]);
    assert!(
        sa.iter().all(|x| !sc.contains(x)),
        "seeds 3 and 4 share an episode"
    );

    let runs = summary["runs"].as_array().unwrap();
    // Per regime: uncertainty (3) x (neutral + seeking and averse per objective (3)) x safety,
    // the gamma = 70 influence runs (3 x 2), the network runs (3 x 2) except in `paper`,
    // whose t_s differs from the network's training.
    let per_regime = 3 * 7 * 2 + 6;
    assert_eq!(runs.len(), 3 * per_regime + 2 * 6);
    for name in &regimes {
        let n = runs.iter().filter(|r| r["regime"] == *name).count();
        let expected = if *name == "paper" {
            per_regime
        } else {
            per_regime + 6
        };
        assert_eq!(n, expected, "runs of {name}");
    }
    assert_eq!(runs.iter().filter(|r| r["model"] == "mlp").count(), 12);
    for key in [
        "regime",
        "objective",
        "model",
        "uncertainty",
        "strategy",
        "safety",
        "gamma",
        "interventions_mean",
        "interventions_sd",
        "runtime_error",
        "heldout_error",
        "runtime_error_se",
        "heldout_error_se",
        "reachable_set",
        "min_distance",
        "collision_steps",
        "episode_final_heldout_error",
        "episode_interventions",
        "episode_min_distance",
        "goals_mean",
    ] {
        assert!(runs.iter().all(|r| r.get(key).is_some()), "missing {key}");
    }
    // A count per episode (these episodes are too short to reach a goal; 100-step ones do).
    let goals: Vec<f64> = runs
        .iter()
        .map(|r| r["goals_mean"].as_f64().unwrap())
        .collect();
    assert!(
        goals.iter().all(|g| g.is_finite() && *g >= 0.0),
        "{goals:?}"
    );
    assert!(runs.iter().any(|r| r["strategy"] == "risk_seeking"
        && r["uncertainty"] == "interactive"
        && r["objective"] == "information_gain"
        && r["safety"] == true));
    assert_eq!(runs[0]["model"], "linear");
    assert_eq!(runs[0]["runtime_error"].as_array().unwrap().len(), 25);

    // Paired: without safety and under intrinsic uncertainty every strategy keeps the
    // reference, so on the same episodes the runs agree episode by episode.
    let intrinsic_off: Vec<_> = runs
        .iter()
        .filter(|r| {
            r["regime"] == "default"
                && r["uncertainty"] == "intrinsic"
                && r["safety"] == false
                && r["gamma"] == 30.0
        })
        .collect();
    assert_eq!(intrinsic_off.len(), 7);
    for r in &intrinsic_off {
        assert_eq!(
            r["episode_final_heldout_error"],
            intrinsic_off[0]["episode_final_heldout_error"]
        );
    }

    // One claim by hand: H1, default regime, interactive uncertainty, safety on, the paper's
    // objective, is the mean of seeking minus neutral final held-out error per episode.
    let run_of = |strategy: &str, objective: &str| {
        runs.iter()
            .find(|r| {
                r["regime"] == "default"
                    && r["model"] == "linear"
                    && r["uncertainty"] == "interactive"
                    && r["strategy"] == strategy
                    && r["objective"] == objective
                    && r["safety"] == true
                    && r["gamma"] == 30.0
            })
            .unwrap()["episode_final_heldout_error"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect::<Vec<_>>()
    };
    let (seeking, neutral) = (
        run_of("risk_seeking", "sigma_norm"),
        run_of("risk_neutral", "sigma_norm"),
    );
    let by_hand = (seeking[0] - neutral[0] + seeking[1] - neutral[1]) / 2.0;
    let h1 = summary["claims"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| {
            c["id"] == "H1"
                && c["regime"] == "default"
                && c["uncertainty"] == "interactive"
                && c["safety"] == "on"
                && c["objective"] == "sigma_norm"
        })
        .unwrap();
    assert!((h1["mean_diff"].as_f64().unwrap() - by_hand).abs() <= 1e-15 + 1e-12 * by_hand.abs());

    // Claims: the documented fields, every id, and verdicts that follow the interval and the
    // family-adjusted p.
    let claims = summary["claims"].as_array().unwrap();
    for id in ["H1", "H2", "H3", "table1_order", "nn_order", "influence"] {
        assert!(claims.iter().any(|c| c["id"] == id), "no claim {id}");
    }
    for c in claims {
        for key in [
            "regime",
            "uncertainty",
            "safety",
            "compared",
            "n",
            "mean_diff",
            "ci95",
            "p_value",
            "p_adjusted",
            "method",
            "verdict",
        ] {
            assert!(c.get(key).is_some(), "claim without {key}: {c}");
        }
        let lo = c["ci95"][0].as_f64().unwrap_or(f64::NEG_INFINITY);
        let hi = c["ci95"][1].as_f64().unwrap_or(f64::INFINITY);
        let excludes_zero = lo > 0.0 || hi < 0.0;
        let (p, q) = (
            c["p_value"].as_f64().unwrap(),
            c["p_adjusted"].as_f64().unwrap(),
        );
        assert!(p <= q && q <= 1.0, "p {p}, adjusted {q}");
        assert_eq!(c["method"], safehri::lab::claims::METHOD);
        let verdict = c["verdict"].as_str().unwrap();
        assert_eq!(
            verdict != "inconclusive",
            excludes_zero && q < 0.05,
            "verdict {verdict} with interval [{lo}, {hi}], adjusted p {q}"
        );
        assert_eq!(c["n"], 2);
    }
    let table = String::from_utf8(a[1].1.clone()).unwrap();
    assert!(table.contains("| interactive uncertainty |"));
    assert!(table.contains("| neural network dynamics |"));
    assert!(a[2].1.starts_with(b"<svg"));
    std::fs::remove_dir_all(&base).ok();
}

/// `confirm` checks exactly the unsettled claims again, on more episodes whose first ones
/// are the first pass's, each against the same comparison; with too few episodes it refuses.
#[test]
fn the_confirmation_reruns_the_unsettled_claims_on_more_episodes() {
    use safehri::lab::reproduction::{confirm, unsettled};
    let s = ExperimentSettings {
        episodes: 4,
        steps: 25,
        heldout_rollouts: 2,
        heldout_steps: 30,
        threads: 2,
        seed: 5,
        regimes: vec![safehri::lab::experiments::Regime::default_regime()],
        ..Default::default()
    };
    let (first, _) = reproduce(&s, &|_, _, _| {}).unwrap();
    let open: Vec<_> = first.claims.iter().filter(|c| unsettled(c)).collect();
    assert!(!open.is_empty(), "4 episodes settle nothing");
    for c in &open {
        assert_eq!(c.verdict, safehri::lab::stats::Verdict::Inconclusive);
        assert!(c.p_value < 0.2 && c.note.is_empty());
    }
    let c = confirm(&s, &first, 8, &|_, _, _| {}).unwrap();
    assert_eq!((c.episodes_before, c.episodes), (4, 8));
    assert_eq!(c.regimes, ["default"]);
    assert_eq!(c.claims.len(), open.len());
    for (x, before) in c.claims.iter().zip(&open) {
        assert_eq!(&x.before, *before);
        assert_eq!(
            (
                &x.after.id,
                &x.after.compared,
                &x.after.uncertainty,
                &x.after.safety
            ),
            (
                &x.before.id,
                &x.before.compared,
                &x.before.uncertainty,
                &x.before.safety
            )
        );
        assert_eq!(x.after.n, 8);
    }
    // The first four of the eight episodes are the first pass's (seeded by index).
    let again = ExperimentSettings {
        episodes: 8,
        ..s.clone()
    };
    let (longer, _) = reproduce(&again, &|_, _, _| {}).unwrap();
    for (a, b) in first.runs.iter().zip(&longer.runs) {
        assert_eq!(
            a.episode_final_heldout_error[..],
            b.episode_final_heldout_error[..4]
        );
    }
    let refused = confirm(&s, &first, 4, &|_, _, _| {})
        .unwrap_err()
        .to_string();
    assert!(refused.contains("more episodes"), "{refused}");
}
