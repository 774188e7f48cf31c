//! Report files of `safehri reproduce`: summary.json, table.md (Table I and the hypothesis
//! checks) and the SVG figures (Fig. 3 metric grid, Fig. 4 trajectories, Fig. 6 influence).

use crate::config::{Strategy, Uncertainty};
use crate::lab::experiments::{RunResult, RunSummary, Summary, STRATEGIES, UNCERTAINTIES};
use crate::lab::svg::{figure, Cell, Heatmap, Panel, Path, PathPanel, Series};
use std::fmt::Write as _;
use std::path::{Path as FsPath, PathBuf};

/// Name used in files and tables (the configuration spelling).
pub fn strategy_name(s: Strategy) -> &'static str {
    s.name()
}

/// Name used in files and tables (the configuration spelling).
pub fn uncertainty_name(u: Uncertainty) -> &'static str {
    u.name()
}

fn find<'a>(
    s: &'a Summary,
    model: &str,
    u: Uncertainty,
    st: Strategy,
    safety: bool,
    gamma: f64,
) -> Option<&'a RunSummary> {
    s.runs.iter().find(|r| {
        r.model == model
            && r.uncertainty == u
            && r.strategy == st
            && r.safety == safety
            && r.gamma == gamma
    })
}

/// `model` of the linear runs in summary.json.
const LINEAR: &str = "linear";
/// `model` of the network runs in summary.json.
const NETWORK: &str = "mlp";

/// Table I of the paper (interventions, safety on), mean +- SD: (seeking, averse, neutral).
pub const PAPER_TABLE_I: [(&str, [(f64, f64); 3]); 4] = [
    ("intrinsic", [(4.6, 0.2), (4.6, 0.3), (5.2, 1.7)]),
    ("interactive", [(19.7, 2.3), (0.9, 0.09), (6.3, 2.0)]),
    ("full", [(13.2, 3.5), (4.5, 0.7), (7.0, 1.4)]),
    ("neural network", [(7.2, 1.3), (4.6, 2.5), (4.2, 1.8)]),
];

const TABLE_ORDER: [Strategy; 3] = [
    Strategy::RiskSeeking,
    Strategy::RiskAverse,
    Strategy::RiskNeutral,
];

/// A Table I row: its label, the runs' model and uncertainty, the paper's (mean, SD) triple.
type TableRow<'a> = (String, &'a str, Uncertainty, [(f64, f64); 3]);

/// table.md: our Table I beside the paper's, other per-run numbers, and the hypothesis checks.
pub fn table_md(s: &Summary) -> String {
    let g = s.settings.gamma;
    let mut t = String::new();
    let _ = writeln!(
        t,
        "# Table I: safety interventions per episode (mean ± SD, safety on)\n"
    );
    let _ = writeln!(
        t,
        "{} episodes x {} steps, gamma = {}, seed {}.\n",
        s.settings.episodes, s.settings.steps, g, s.settings.seed
    );
    let _ = writeln!(t, "| | risk-seeking | risk-averse | risk-neutral | paper: seeking | paper: averse | paper: neutral |");
    let _ = writeln!(t, "|---|---|---|---|---|---|---|");
    // One row per uncertainty type (linear model), then the network model's, as in Table I.
    let mut rows: Vec<TableRow> = UNCERTAINTIES
        .iter()
        .zip(PAPER_TABLE_I.iter())
        .map(|(u, (_, paper))| {
            (
                format!("{} uncertainty", uncertainty_name(*u)),
                LINEAR,
                *u,
                *paper,
            )
        })
        .collect();
    if s.runs.iter().any(|r| r.model == NETWORK) {
        rows.push((
            "neural network dynamics".into(),
            NETWORK,
            Uncertainty::Full,
            PAPER_TABLE_I[3].1,
        ));
    }
    for (name, model, u, paper) in rows {
        let mut row = format!("| {name} |");
        for st in TABLE_ORDER {
            match find(s, model, u, st, true, g) {
                Some(r) => {
                    let _ = write!(
                        row,
                        " {:.1} ± {:.1} |",
                        r.interventions_mean, r.interventions_sd
                    );
                }
                None => row.push_str(" – |"),
            }
        }
        for (m, sd) in paper {
            let _ = write!(row, " {m} ± {sd} |");
        }
        let _ = writeln!(t, "{row}");
    }
    let _ = writeln!(t, "\n# Per run\n");
    let _ = writeln!(
        t,
        "| model | uncertainty | strategy | safety | gamma | interventions | final held-out err | final runtime err | min distance | steps d < d_min | infeasible steps | mean distance |"
    );
    let _ = writeln!(t, "|---|---|---|---|---|---|---|---|---|---|---|---|");
    for r in &s.runs {
        let _ = writeln!(
            t,
            "| {} | {} | {} | {} | {} | {:.1} ± {:.1} | {:.4} | {:.4} | {:.2} | {} | {} | {:.2} |",
            r.model,
            uncertainty_name(r.uncertainty),
            strategy_name(r.strategy),
            if r.safety { "on" } else { "off" },
            r.gamma,
            r.interventions_mean,
            r.interventions_sd,
            r.final_heldout_error,
            r.final_runtime_error,
            r.min_distance,
            r.collision_steps,
            r.infeasible_steps,
            r.mean_distance
        );
    }
    let _ = writeln!(
        t,
        "\n# Hypotheses (final held-out error = mean over the last 10 steps)\n"
    );
    for line in hypothesis_lines(s) {
        let _ = writeln!(t, "- {line}");
    }
    t
}

fn verdict(b: bool) -> &'static str {
    if b {
        "holds"
    } else {
        "does not hold"
    }
}

/// One line per hypothesis check, computed from the runs.
pub fn hypothesis_lines(s: &Summary) -> Vec<String> {
    let g = s.settings.gamma;
    let h = |u, st, safety| {
        find(s, LINEAR, u, st, safety, g)
            .map(|r| r.final_heldout_error)
            .unwrap_or(f64::NAN)
    };
    let mut out = Vec::new();
    for u in UNCERTAINTIES {
        for safety in [true, false] {
            let (seek, neu) = (
                h(u, Strategy::RiskSeeking, safety),
                h(u, Strategy::RiskNeutral, safety),
            );
            out.push(format!(
                "H1 ({} uncertainty, safety {}): risk-seeking held-out {:.4} vs risk-neutral {:.4}: {}",
                uncertainty_name(u),
                if safety { "on" } else { "off" },
                seek,
                neu,
                verdict(seek < neu)
            ));
        }
    }
    for u in UNCERTAINTIES {
        for st in STRATEGIES {
            let (on, off) = (h(u, st, true), h(u, st, false));
            out.push(format!(
                "H2 ({} uncertainty, {}): held-out with safety {:.4} vs without {:.4}: {}",
                uncertainty_name(u),
                strategy_name(st),
                on,
                off,
                verdict(on > off)
            ));
        }
    }
    let gain = |u| {
        let neu = h(u, Strategy::RiskNeutral, false);
        neu - h(u, Strategy::RiskSeeking, false).min(h(u, Strategy::RiskAverse, false))
    };
    let gains: Vec<f64> = UNCERTAINTIES.iter().map(|u| gain(*u)).collect();
    let best = gains
        .iter()
        .copied()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(i, _)| i);
    out.push(format!(
        "H3: held-out gain of the best exploring strategy over risk-neutral (safety off): intrinsic {:.4}, interactive {:.4}, full {:.4}: {}",
        gains[0],
        gains[1],
        gains[2],
        verdict(best == Some(1))
    ));
    for u in UNCERTAINTIES {
        let d = |st| {
            find(s, LINEAR, u, st, false, g)
                .map(|r| r.mean_distance)
                .unwrap_or(f64::NAN)
        };
        out.push(format!(
            "Regime ({} uncertainty, safety off): mean robot-human distance seeking {:.2}, averse {:.2}, neutral {:.2}",
            uncertainty_name(u),
            d(Strategy::RiskSeeking),
            d(Strategy::RiskAverse),
            d(Strategy::RiskNeutral)
        ));
    }
    if s.runs.iter().any(|r| r.model == NETWORK) {
        let run = |st, safety| find(s, NETWORK, Uncertainty::Full, st, safety, g);
        let h = |st, safety| {
            run(st, safety)
                .map(|r| r.final_heldout_error)
                .unwrap_or(f64::NAN)
        };
        for safety in [false, true] {
            let (seek, avers, neu) = (
                h(Strategy::RiskSeeking, safety),
                h(Strategy::RiskAverse, safety),
                h(Strategy::RiskNeutral, safety),
            );
            out.push(format!(
                "Network (Section VIII, safety {}): held-out seeking {:.4}, averse {:.4}, neutral {:.4}: risk-seeking best {}; risk-averse worst {}",
                if safety { "on" } else { "off" },
                seek,
                avers,
                neu,
                verdict(seek < avers && seek < neu),
                verdict(avers > seek && avers > neu)
            ));
        }
        let cost = |st| h(st, true) - h(st, false);
        let costs: Vec<f64> = STRATEGIES.iter().map(|st| cost(*st)).collect();
        let seeking_most = costs[1] > costs[0] && costs[1] > costs[2];
        out.push(format!(
            "Network: cost of safety in held-out error (on - off): neutral {:+.4}, seeking {:+.4}, averse {:+.4}: largest for risk-seeking {}",
            costs[0],
            costs[1],
            costs[2],
            verdict(seeking_most)
        ));
        if let Some(r) = run(Strategy::RiskNeutral, false) {
            let min = r
                .heldout_error
                .iter()
                .copied()
                .fold(f64::INFINITY, f64::min);
            let last = r.heldout_error.last().copied().unwrap_or(f64::NAN);
            out.push(format!(
                "Network: held-out error creeping up (risk-neutral, safety off): minimum {min:.4} over the episode, {last:.4} at its end: {}",
                verdict(last > min * 1.05)
            ));
        }
    }
    out
}

/// Picks a curve and its optional band from a run.
type SeriesPick = dyn Fn(&RunSummary) -> (Vec<f64>, Option<Vec<f64>>);

fn steps_axis(n: usize) -> Vec<f64> {
    (0..n).map(|k| k as f64).collect()
}

fn color(st: Strategy) -> usize {
    match st {
        Strategy::RiskNeutral => 0,
        Strategy::RiskSeeking => 1,
        Strategy::RiskAverse => 2,
        Strategy::External => 3,
    }
}

fn label(st: Strategy, safety: bool) -> String {
    format!(
        "{} ({})",
        strategy_name(st),
        if safety {
            "safe, dashed"
        } else {
            "unsafe, solid"
        }
    )
}

#[allow(clippy::too_many_arguments)]
fn metric_panel(
    s: &Summary,
    model: &str,
    u: Uncertainty,
    gamma: f64,
    title: &str,
    y_label: &str,
    pick: &SeriesPick,
) -> Panel {
    let mut series = Vec::new();
    for st in STRATEGIES {
        for safety in [false, true] {
            if let Some(r) = find(s, model, u, st, safety, gamma) {
                let (y, band) = pick(r);
                series.push(Series {
                    label: label(st, safety),
                    x: steps_axis(y.len()),
                    y,
                    band,
                    color: color(st),
                    dashed: safety,
                });
            }
        }
    }
    Panel {
        title: title.into(),
        x_label: "step".into(),
        y_label: y_label.into(),
        series,
        log_y: false,
    }
}

/// The three metrics of Fig. 3 and the Section VIII figure: name and curve picker.
fn metric_rows() -> [(&'static str, Box<SeriesPick>); 3] {
    [
        (
            "runtime error",
            Box::new(|r: &RunSummary| (r.runtime_error.clone(), Some(r.runtime_error_se.clone()))),
        ),
        (
            "held-out error",
            Box::new(|r: &RunSummary| (r.heldout_error.clone(), Some(r.heldout_error_se.clone()))),
        ),
        (
            "interventions (cumulative)",
            Box::new(|r: &RunSummary| (r.interventions_cumulative.clone(), None)),
        ),
    ]
}

/// Fig. 3: rows runtime error, held-out error, cumulative interventions; columns uncertainty.
pub fn fig_metrics(s: &Summary) -> String {
    let g = s.settings.gamma;
    let mut cells = Vec::new();
    let rows = metric_rows();
    for (name, pick) in rows.iter() {
        for u in UNCERTAINTIES {
            let title = format!("{} uncertainty: {}", uncertainty_name(u), name);
            cells.push(Cell::Lines(metric_panel(
                s,
                LINEAR,
                u,
                g,
                &title,
                name,
                pick.as_ref(),
            )));
        }
    }
    figure(
        "Fig. 3: metrics over time (mean ± standard error over episodes)",
        3,
        3,
        420.0,
        300.0,
        &cells,
    )
}

/// Fig. 4: episode 0 under interactive uncertainty for each strategy, without (top) and with
/// (bottom) the safety monitor.
pub fn fig_trajectories(s: &Summary, results: &[RunResult]) -> String {
    let g = s.settings.gamma;
    let d_min = s.settings.base.safety.d_min;
    let mut cells = Vec::new();
    for safety in [false, true] {
        for st in STRATEGIES {
            let r = results.iter().find(|r| {
                r.spec.uncertainty == Uncertainty::Interactive
                    && r.spec.strategy == st
                    && r.spec.safety == safety
                    && r.spec.gamma == g
            });
            let Some(log) = r.and_then(|r| r.logs.first()) else {
                cells.push(Cell::Empty);
                continue;
            };
            let pts = |p: &Vec<[f64; 3]>| p.iter().map(|q| [q[0], q[1]]).collect::<Vec<_>>();
            // Circle of radius d_min around the person at the closest approach.
            let (k_min, _) =
                log.distance
                    .iter()
                    .enumerate()
                    .fold(
                        (0, f64::INFINITY),
                        |acc, (k, d)| if *d < acc.1 { (k, *d) } else { acc },
                    );
            let hp = log.human_path.get(k_min + 1).copied().unwrap_or([0.0; 3]);
            cells.push(Cell::Paths(PathPanel {
                title: format!(
                    "{} ({})",
                    strategy_name(st),
                    if safety {
                        "with safety"
                    } else {
                        "without safety"
                    }
                ),
                paths: vec![
                    Path {
                        label: "robot".into(),
                        points: pts(&log.robot_path),
                        color: 0,
                        dashed: false,
                    },
                    Path {
                        label: "human".into(),
                        points: pts(&log.human_path),
                        color: 3,
                        dashed: true,
                    },
                ],
                circles: vec![([hp[0], hp[1]], d_min)],
                bounds: None,
            }));
        }
    }
    figure(
        "Fig. 4: example trajectories, interactive uncertainty (circle: d_min at closest approach)",
        2,
        3,
        380.0,
        380.0,
        &cells,
    )
}

/// Fig. 6: per gamma, the influence map, held-out error and reachable-set size over time.
pub fn fig_influence(s: &Summary) -> String {
    let mut cells = Vec::new();
    let d_min = s.settings.base.safety.d_min;
    // One colour scale for every map: values capped at the largest influence on the d_min
    // circle, so that what the robot does outside the safe bubble is visible and comparable.
    let cap = s
        .influence
        .iter()
        .map(|m| {
            let person = s.settings.person_with(m.gamma);
            crate::lab::metrics::influence(&person, s.settings.base.dt, [d_min, 0.0])
        })
        .fold(0.0, f64::max);
    for map in &s.influence {
        let capped = map
            .values
            .iter()
            .map(|row| row.iter().map(|v| v.min(cap)).collect())
            .collect();
        cells.push(Cell::Heat(Heatmap {
            title: format!("influence, gamma = {}", map.gamma),
            x_range: (-map.extent, map.extent),
            y_range: (-map.extent, map.extent),
            values: capped,
            circle: Some(([0.0, 0.0], d_min)),
            colorbar_label: format!("|x_H(k+1) change|, capped at {cap:.3}"),
        }));
        let u = Uncertainty::Interactive;
        cells.push(Cell::Lines(metric_panel(
            s,
            LINEAR,
            u,
            map.gamma,
            &format!("held-out error, gamma = {}", map.gamma),
            "held-out error",
            &|r| (r.heldout_error.clone(), Some(r.heldout_error_se.clone())),
        )));
        cells.push(Cell::Lines(metric_panel(
            s,
            LINEAR,
            u,
            map.gamma,
            &format!("reachable set, gamma = {}", map.gamma),
            "volume",
            &|r| (r.reachable_set.clone(), Some(r.reachable_set_se.clone())),
        )));
    }
    let rows = s.influence.len().max(1);
    figure(
        "Fig. 6: influence, held-out error and safe reachable-set size (interactive uncertainty)",
        rows,
        3,
        420.0,
        320.0,
        &cells,
    )
}

/// Section VIII figure: runtime error, held-out error and interventions of the network model.
pub fn fig_network(s: &Summary) -> String {
    let g = s.settings.gamma;
    let rows = metric_rows();
    let cells: Vec<Cell> = rows
        .iter()
        .map(|(name, pick)| {
            Cell::Lines(metric_panel(
                s,
                NETWORK,
                Uncertainty::Full,
                g,
                &format!("network model: {name}"),
                name,
                pick.as_ref(),
            ))
        })
        .collect();
    figure(
        "Section VIII: network human model with last-layer adaptation (mean ± standard error)",
        1,
        3,
        420.0,
        320.0,
        &cells,
    )
}

/// Writes summary.json, table.md and the three figures into `dir`; returns the paths.
pub fn write_all(
    dir: &FsPath,
    s: &Summary,
    results: &[RunResult],
) -> std::io::Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir)?;
    let files = [
        (
            "summary.json",
            serde_json::to_string_pretty(s).map_err(std::io::Error::other)? + "\n",
        ),
        ("table.md", table_md(s)),
        ("fig3_metrics.svg", fig_metrics(s)),
        ("fig4_trajectories.svg", fig_trajectories(s, results)),
        ("fig6_influence.svg", fig_influence(s)),
        ("fig7_network.svg", fig_network(s)),
    ];
    let mut out = Vec::new();
    for (name, text) in files {
        let p = dir.join(name);
        std::fs::write(&p, text)?;
        out.push(p);
    }
    Ok(out)
}
