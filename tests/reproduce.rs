//! `reproduce` is deterministic (same seed, same bytes, whatever the thread count) and its
//! summary.json carries the documented field names.

use safehri::lab::experiments::{reproduce, ExperimentSettings};
use safehri::lab::report::write_all;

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
    let runs = summary["runs"].as_array().unwrap();
    assert_eq!(
        runs.len(),
        18 + 6 + 6,
        "grid (3 x 3 x 2), the gamma = 70 influence runs, the network runs"
    );
    assert_eq!(runs.iter().filter(|r| r["model"] == "mlp").count(), 6);
    for key in [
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
    ] {
        assert!(runs.iter().all(|r| r.get(key).is_some()), "missing {key}");
    }
    assert!(runs.iter().any(|r| r["strategy"] == "risk_seeking"
        && r["uncertainty"] == "interactive"
        && r["safety"] == true));
    assert_eq!(runs[0]["model"], "linear");
    assert_eq!(runs[0]["runtime_error"].as_array().unwrap().len(), 25);
    let table = String::from_utf8(a[1].1.clone()).unwrap();
    assert!(table.contains("| interactive uncertainty |"));
    assert!(table.contains("| neural network dynamics |"));
    assert!(a[2].1.starts_with(b"<svg"));
    std::fs::remove_dir_all(&base).ok();
}
