//! `safehri`: reproduce the paper's experiments, benchmark the step, print the default config.

use safehri::config::Strategy;
use safehri::sim::experiments::{reproduce, ExperimentSettings};
use safehri::sim::report;
use safehri::Config;
use std::path::PathBuf;
use std::process::ExitCode;

const USAGE: &str = "usage:
  safehri reproduce [--out DIR] [--seed N] [--episodes N] [--steps N] [--config FILE.toml] [--quiet]
      runs the paper's grid and influence study; writes summary.json, table.md and SVG figures
      (default DIR: results)
  safehri bench [--json] [--steps N]
      median nanoseconds of one Agent step per strategy (full uncertainty, safety on, one human)
  safehri train-mlp [--out FILE] [--seed N] [--epochs N] [--history N] [--quiet]
      trains the network human model (paper Section VIII) on the gamma = 50 person and writes
      its weights file (default FILE: mlp.json; the built-in one is assets/mlp_default.json,
      made with the default seed)
  safehri config
      prints the default configuration as TOML";

fn value<T: std::str::FromStr>(args: &[String], i: &mut usize, flag: &str) -> Result<T, String> {
    *i += 1;
    let v = args.get(*i).ok_or(format!("{flag} needs a value"))?;
    v.parse().map_err(|_| format!("{flag}: cannot parse `{v}`"))
}

fn run_reproduce(args: &[String]) -> Result<(), String> {
    let mut s = ExperimentSettings::default();
    let mut out = PathBuf::from("results");
    let mut quiet = false;
    let mut i = 0;
    while i < args.len() {
        match args[i].as_str() {
            "--out" => out = PathBuf::from(value::<String>(args, &mut i, "--out")?),
            "--seed" => s.seed = value(args, &mut i, "--seed")?,
            "--episodes" => s.episodes = value(args, &mut i, "--episodes")?,
            "--steps" => s.steps = value(args, &mut i, "--steps")?,
            "--config" => {
                let path: String = value(args, &mut i, "--config")?;
                let text = std::fs::read_to_string(&path).map_err(|e| format!("{path}: {e}"))?;
                s.base = Config::from_toml(&text).map_err(|e| format!("{path}: {e}"))?;
            }
            "--quiet" => quiet = true,
            other => return Err(format!("unknown argument `{other}`\n{USAGE}")),
        }
        i += 1;
    }
    if s.episodes == 0 || s.steps == 0 {
        return Err("--episodes and --steps must be at least 1".into());
    }
    let start = std::time::Instant::now();
    let progress = |done: usize, total: usize, label: &str| {
        if !quiet {
            eprintln!("[{done:>2}/{total}] {label}");
        }
    };
    let (summary, results) = reproduce(&s, &progress).map_err(|e| e.to_string())?;
    let files = report::write_all(&out, &summary, &results)
        .map_err(|e| format!("{}: {e}", out.display()))?;
    if !quiet {
        eprintln!("done in {:.1} s", start.elapsed().as_secs_f64());
    }
    for f in files {
        println!("{}", f.display());
    }
    Ok(())
}

fn run_bench(args: &[String]) -> Result<(), String> {
    let mut json = false;
    let mut steps = 20_000usize;
    let mut i = 0;
    while i < args.len() {
        match args[i].as_str() {
            "--json" => json = true,
            "--steps" => steps = value(args, &mut i, "--steps")?,
            other => return Err(format!("unknown argument `{other}`\n{USAGE}")),
        }
        i += 1;
    }
    let strategies = [
        ("risk_neutral", Strategy::RiskNeutral, steps),
        ("risk_seeking", Strategy::RiskSeeking, steps / 4),
        ("risk_averse", Strategy::RiskAverse, steps / 4),
    ];
    let mut parts = Vec::new();
    for (name, st, n) in strategies {
        let ns = safehri::bench::step_ns(st, n.max(100));
        println!(
            "step {name:<13} median {:>10.0} ns  ({} steps)",
            ns,
            n.max(100)
        );
        parts.push(format!("\"{name}\": {}", ns.round() as u64));
    }
    // The risk-neutral step through the C ABI, on the same scenes.
    #[cfg(feature = "capi")]
    let capi = {
        let n = steps.max(100);
        let ns = safehri::bench::step_ns_capi(n);
        println!(
            "step {:<13} median {ns:>10.0} ns  ({n} steps, risk_neutral)",
            "via C ABI"
        );
        format!(", \"step_ns_capi\": {}", ns.round() as u64)
    };
    #[cfg(not(feature = "capi"))]
    let capi = String::new();
    let mut mlp_parts = Vec::new();
    for (name, st, n) in strategies {
        let n = (n / 4).max(100);
        let ns = safehri::bench::step_ns_mlp(st, n);
        println!("step {name:<13} median {ns:>10.0} ns  ({n} steps, network model)");
        mlp_parts.push(format!("\"{name}\": {}", ns.round() as u64));
    }
    if json {
        println!(
            "{{\"step_ns\": {{{}}}{capi}, \"step_ns_mlp\": {{{}}}}}",
            parts.join(", "),
            mlp_parts.join(", ")
        );
    }
    Ok(())
}

fn run_train_mlp(args: &[String]) -> Result<(), String> {
    let mut cfg = safehri::nn::TrainConfig::default();
    let mut out = PathBuf::from("mlp.json");
    let mut quiet = false;
    let mut i = 0;
    while i < args.len() {
        match args[i].as_str() {
            "--out" => out = PathBuf::from(value::<String>(args, &mut i, "--out")?),
            "--seed" => cfg.seed = value(args, &mut i, "--seed")?,
            "--epochs" => cfg.epochs = value(args, &mut i, "--epochs")?,
            "--history" => cfg.dataset.history = value(args, &mut i, "--history")?,
            "--quiet" => quiet = true,
            other => return Err(format!("unknown argument `{other}`\n{USAGE}")),
        }
        i += 1;
    }
    let start = std::time::Instant::now();
    let epochs = cfg.epochs;
    let mut progress = |epoch: usize, train: f64, heldout: f64| {
        if !quiet {
            let done = (epoch * 30) / epochs.max(1);
            eprintln!(
                "[{}{}] epoch {epoch:>3}/{epochs}  train loss {train:.5}  held-out loss {heldout:.5}",
                "#".repeat(done),
                ".".repeat(30 - done)
            );
        }
    };
    let weights = safehri::nn::train(&cfg, &mut progress).map_err(|e| e.to_string())?;
    std::fs::write(&out, weights.to_json_pretty())
        .map_err(|e| format!("{}: {e}", out.display()))?;
    if !quiet {
        eprintln!("trained in {:.1} s", start.elapsed().as_secs_f64());
    }
    println!("{}", out.display());
    Ok(())
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let result = match args.first().map(String::as_str) {
        Some("reproduce") => run_reproduce(&args[1..]),
        Some("bench") => run_bench(&args[1..]),
        Some("train-mlp") => run_train_mlp(&args[1..]),
        Some("config") => {
            print!("{}", Config::default().to_toml());
            Ok(())
        }
        Some("--help") | Some("-h") | Some("help") => {
            println!("{USAGE}");
            Ok(())
        }
        _ => Err(USAGE.to_string()),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}
