//! Report files of `safehri reproduce`: summary.json, table.md (Table I and the hypothesis
//! checks) and the SVG figures (Fig. 3 metric grid, Fig. 4 trajectories, Fig. 6 influence).

use crate::config::{Config, Objective, Strategy, Uncertainty};
use crate::lab::claims::PAPER_TABLE_I;
use crate::lab::experiments::{RunKey, RunResult, RunSummary, Summary, STRATEGIES, UNCERTAINTIES};
use crate::lab::stats::Verdict;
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

/// One regime of a summary: what a table or figure of that regime reads.
pub struct View<'a> {
    /// The summary.
    pub s: &'a Summary,
    /// The regime's index.
    pub index: usize,
    /// The regime's name.
    pub regime: &'a str,
    /// The regime's base configuration.
    pub base: &'a Config,
}

impl<'a> View<'a> {
    /// The view of regime `index`.
    pub fn of(s: &'a Summary, index: usize) -> Self {
        let r = &s.settings.regimes[index];
        View {
            s,
            index,
            regime: &r.name,
            base: &r.base,
        }
    }
}

/// The run of the view's regime with the paper's objective.
fn find<'a>(
    v: &View<'a>,
    model: &str,
    u: Uncertainty,
    st: Strategy,
    safety: bool,
    gamma: f64,
) -> Option<&'a RunSummary> {
    v.s.run(&RunKey {
        regime: v.regime,
        model,
        uncertainty: u,
        strategy: st,
        objective: Objective::SigmaNorm,
        safety,
        gamma,
    })
}

/// `model` of the linear runs in summary.json.
const LINEAR: &str = "linear";
/// `model` of the network runs in summary.json.
const NETWORK: &str = "mlp";

const TABLE_ORDER: [Strategy; 3] = [
    Strategy::RiskSeeking,
    Strategy::RiskAverse,
    Strategy::RiskNeutral,
];

/// A Table I row: its label, the runs' model and uncertainty, the paper's (mean, SD) triple.
type TableRow<'a> = (String, &'a str, Uncertainty, [(f64, f64); 3]);

/// Table I of one regime beside the paper's.
fn table_i(t: &mut String, v: &View<'_>) {
    let g = v.s.settings.gamma;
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
    if v.s
        .runs
        .iter()
        .any(|r| r.model == NETWORK && r.regime == v.regime)
    {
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
            match find(v, model, u, st, true, g) {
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
}

/// Verdicts at a glance: per claim and regime, how many of its comparisons (uncertainty x
/// safety x objective x strategy) hold, are contradicted, or are inconclusive.
fn glance(t: &mut String, s: &Summary) {
    let ids = ["H1", "H2", "H3", "table1_order", "nn_order", "influence"];
    let mut head = String::from("| claim |");
    let mut rule = String::from("|---|");
    for r in &s.regimes {
        let _ = write!(head, " {} |", r.name);
        rule.push_str("---|");
    }
    let _ = writeln!(
        t,
        "Verdicts at a glance (holds / contradicted / inconclusive comparisons):\n\n{head}\n{rule}"
    );
    for id in ids {
        let mut row = format!("| {id} |");
        for r in &s.regimes {
            let count = |v: Verdict| {
                s.claims
                    .iter()
                    .filter(|c| c.id == id && c.regime == r.name && c.verdict == v)
                    .count()
            };
            let _ = write!(
                row,
                " {} / {} / {} |",
                count(Verdict::Holds),
                count(Verdict::Contradicted),
                count(Verdict::Inconclusive)
            );
        }
        let _ = writeln!(t, "{row}");
    }
    t.push('\n');
}

/// The regime's safety outcome as it is: over its runs with safety on, the steps closer than
/// d_min and the episodes that had any.
fn safety_outcome(t: &mut String, v: &View) {
    let on: Vec<_> =
        v.s.runs
            .iter()
            .filter(|r| r.regime == v.regime && r.safety)
            .collect();
    let steps: u64 = on.iter().map(|r| r.collision_steps).sum();
    let d_min = v.base.safety.d_min;
    let episodes = on
        .iter()
        .flat_map(|r| r.episode_min_distance.iter())
        .filter(|d| **d < d_min)
        .count();
    let total_episodes: usize = on.iter().map(|r| r.episode_min_distance.len()).sum();
    let closest = on
        .iter()
        .map(|r| r.min_distance)
        .fold(f64::INFINITY, f64::min);
    let _ = writeln!(
        t,
        "Safety on, {} runs: {steps} steps closer than d_min = {d_min} m, in {episodes} of \
         {total_episodes} episodes; closest approach {closest:.2} m.\n",
        on.len()
    );
}

fn verdict_name(v: Verdict) -> &'static str {
    match v {
        Verdict::Holds => "holds",
        Verdict::Contradicted => "**contradicted**",
        Verdict::Inconclusive => "inconclusive",
    }
}

/// table.md: per regime Table I beside the paper's and the claims with their verdicts; then
/// every run's numbers.
pub fn table_md(s: &Summary) -> String {
    let mut t = String::new();
    let _ = writeln!(
        t,
        "# Reproduction: {} episodes x {} steps per run, gamma = {}, seed {}\n",
        s.settings.episodes, s.settings.steps, s.settings.gamma, s.settings.seed
    );
    let _ = writeln!(
        t,
        "Every run of a regime uses the same episodes (seeds in summary.json `episode_seeds`), so the \
         claims are paired comparisons: mean difference, its 95% interval (percentile bootstrap), \
         the sign-flip permutation p-value and that p adjusted by Holm's method over the regime's \
         claims; a claim holds or is contradicted only where the interval excludes zero and the \
         adjusted p is below 0.05.\n"
    );
    glance(&mut t, s);
    for (i, r) in s.regimes.iter().enumerate() {
        let v = View::of(s, i);
        let _ = writeln!(
            t,
            "# Regime `{}` ({}: F(0) W = {:.3e}, 2 lambda Sigma_theta(0) = {:.3e})\n",
            r.name, r.j_regime, r.f0_w, r.two_lambda_sigma0
        );
        safety_outcome(&mut t, &v);
        let _ = writeln!(
            t,
            "Table I, safety interventions per episode (mean ± SD, safety on):\n"
        );
        table_i(&mut t, &v);
        let _ = writeln!(
            t,
            "\n| claim | uncertainty | safety | objective | compared | n | mean diff | 95% interval | p | p (Holm) | verdict | paper | note |"
        );
        let _ = writeln!(t, "|---|---|---|---|---|---|---|---|---|---|---|---|---|");
        for c in s.claims.iter().filter(|c| c.regime == r.name) {
            let _ = writeln!(
                t,
                "| {} | {} | {} | {} | {} | {} | {:+.3e} | [{:+.3e}, {:+.3e}] | {:.3} | {:.3} | {} | {} | {} |",
                c.id,
                c.uncertainty,
                c.safety,
                c.objective,
                c.compared,
                c.n,
                c.mean_diff,
                c.ci95[0],
                c.ci95[1],
                c.p_value,
                c.p_adjusted,
                verdict_name(c.verdict),
                c.paper,
                c.note
            );
        }
        let _ = writeln!(t);
    }
    let _ = writeln!(t, "# Per run\n");
    let _ = writeln!(
        t,
        "| regime | model | uncertainty | strategy | objective | safety | gamma | interventions | final held-out err | final runtime err | min distance | steps d < d_min | infeasible steps | mean distance |"
    );
    let _ = writeln!(
        t,
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for r in &s.runs {
        let _ = writeln!(
            t,
            "| {} | {} | {} | {} | {} | {} | {} | {:.1} ± {:.1} | {:.4} | {:.4} | {:.2} | {} | {} | {:.2} |",
            r.regime,
            r.model,
            uncertainty_name(r.uncertainty),
            strategy_name(r.strategy),
            r.objective,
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
    t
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
        "{}, safety {}",
        strategy_name(st),
        if safety { "on (dashed)" } else { "off" }
    )
}

#[allow(clippy::too_many_arguments)]
fn metric_panel(
    s: &View<'_>,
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
    // Strategies that give the same curve would hide each other: say so in the title.
    // (With safety on and off alike: unguarded interventions are zero for every strategy.)
    let overlap = [false, true].iter().all(|&on| {
        let same: Vec<&Series> = series.iter().filter(|x| x.dashed == on).collect();
        same.windows(2).all(|w| w[0].y == w[1].y)
    }) && series.len() > 2;
    Panel {
        title: if overlap {
            format!("{title} (strategies equal)")
        } else {
            title.into()
        },
        x_label: format!("step (t_s = {} s)", s.base.dt),
        y_label: y_label.into(),
        series,
        log_y: false,
    }
}

/// The three metrics of Fig. 3 and the Section VIII figure: name, axis label (with units) and
/// curve picker.
fn metric_rows() -> [(&'static str, &'static str, Box<SeriesPick>); 3] {
    [
        (
            "runtime error",
            "|x_H - x_H(k|k-1)| [m, m/s]",
            Box::new(|r: &RunSummary| (r.runtime_error.clone(), Some(r.runtime_error_se.clone()))),
        ),
        (
            "held-out error",
            "mean 1-step error [m, m/s]",
            Box::new(|r: &RunSummary| (r.heldout_error.clone(), Some(r.heldout_error_se.clone()))),
        ),
        (
            "interventions (cumulative)",
            "interventions [count]",
            Box::new(|r: &RunSummary| (r.interventions_cumulative.clone(), None)),
        ),
    ]
}

/// Fig. 3: rows runtime error, held-out error, cumulative interventions; columns uncertainty.
pub fn fig_metrics(s: &View<'_>) -> String {
    let g = s.s.settings.gamma;
    let mut cells = Vec::new();
    let rows = metric_rows();
    for (name, axis, pick) in rows.iter() {
        for u in UNCERTAINTIES {
            let title = format!("{} uncertainty: {}", uncertainty_name(u), name);
            cells.push(Cell::Lines(metric_panel(
                s,
                LINEAR,
                u,
                g,
                &title,
                axis,
                pick.as_ref(),
            )));
        }
    }
    figure(
        &format!(
            "Fig. 3: metrics over time (mean ± standard error over episodes; regime {})",
            s.regime
        ),
        3,
        3,
        420.0,
        300.0,
        &cells,
    )
}

/// Fig. 4: one episode under interactive uncertainty for each strategy, without (top) and with
/// (bottom) the safety monitor: the episode where the unguarded risk-neutral robot comes
/// closest to the person (the paths cross: the monitor at work).
pub fn fig_trajectories(s: &View<'_>, results: &[RunResult]) -> String {
    let g = s.s.settings.gamma;
    let d_min = s.base.safety.d_min;
    let run = |st: Strategy, safety: bool| {
        results.iter().find(|r| {
            r.spec.regime == s.index
                && r.spec.objective == Objective::SigmaNorm
                && r.spec.model == crate::config::HumanModelKind::Linear
                && r.spec.uncertainty == Uncertainty::Interactive
                && r.spec.strategy == st
                && r.spec.safety == safety
                && r.spec.gamma == g
        })
    };
    let closest = |l: &crate::lab::episode::EpisodeLog| {
        l.distance.iter().copied().fold(f64::INFINITY, f64::min)
    };
    let episode = run(Strategy::RiskNeutral, false)
        .and_then(|r| {
            r.logs
                .iter()
                .enumerate()
                .min_by(|a, b| closest(a.1).total_cmp(&closest(b.1)))
                .map(|(i, _)| i)
        })
        .unwrap_or(0);
    let mut cells = Vec::new();
    for safety in [false, true] {
        for st in STRATEGIES {
            let Some(log) = run(st, safety).and_then(|r| r.logs.get(episode)) else {
                cells.push(Cell::Empty);
                continue;
            };
            let pts = |p: &Vec<[f64; 3]>| p.iter().map(|q| [q[0], q[1]]).collect::<Vec<_>>();
            // Circle of radius d_min around the person at the closest approach.
            let (k_min, d) =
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
                    "{}, safety {}: closest {:.2} m",
                    strategy_name(st),
                    if safety { "on" } else { "off" },
                    d
                ),
                paths: vec![
                    Path {
                        // The legend explains the path markers (paths_cell draws them).
                        label: "robot (hollow dot: start, filled dot: end, cross: goals; the person's too)"
                            .into(),
                        points: pts(&log.robot_path),
                        color: 0,
                        dashed: false,
                    },
                    Path {
                        label: "person".into(),
                        points: pts(&log.human_path),
                        color: 3,
                        dashed: true,
                    },
                ],
                circles: vec![([hp[0], hp[1]], d_min)],
                goals: log
                    .robot_goals
                    .iter()
                    .map(|g| ([g[0], g[1]], 0))
                    .chain(log.human_goals.iter().map(|g| ([g[0], g[1]], 3)))
                    .collect(),
                bounds: None,
            }));
        }
    }
    figure(
        &format!(
            "Fig. 4: episode {episode} (where the paths cross), interactive uncertainty, regime {} (circle: d_min around the person at the closest approach)",
            s.regime
        ),
        2,
        3,
        380.0,
        380.0,
        &cells,
    )
}

/// Fig. 6: per gamma, the influence map, held-out error and reachable-set size over time.
pub fn fig_influence(s: &View<'_>) -> String {
    let mut cells = Vec::new();
    let d_min = s.base.safety.d_min;
    let maps: Vec<_> =
        s.s.influence
            .iter()
            .filter(|m| m.regime == s.regime)
            .collect();
    // One colour scale for every map: values capped at the largest influence on the d_min
    // circle, so that what the robot does outside the safe bubble is visible and comparable.
    let cap = maps
        .iter()
        .map(|m| {
            let person = s.s.settings.person_with(s.index, m.gamma);
            crate::lab::metrics::influence(&person, s.base.dt, [d_min, 0.0])
        })
        .fold(0.0, f64::max);
    for map in &maps {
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
            colorbar_label: format!("|x_H(k+1) change| [m, m/s], capped at {cap:.3}"),
        }));
        let u = Uncertainty::Interactive;
        cells.push(Cell::Lines(metric_panel(
            s,
            LINEAR,
            u,
            map.gamma,
            &format!("held-out error, gamma = {}", map.gamma),
            "mean 1-step error [m, m/s]",
            &|r| (r.heldout_error.clone(), Some(r.heldout_error_se.clone())),
        )));
        cells.push(Cell::Lines(metric_panel(
            s,
            LINEAR,
            u,
            map.gamma,
            &format!("reachable set, gamma = {}", map.gamma),
            "size (D-volume of states: m and m/s mixed)",
            &|r| (r.reachable_set.clone(), Some(r.reachable_set_se.clone())),
        )));
    }
    let rows = maps.len().max(1);
    figure(
        &format!(
            "Fig. 6: influence, held-out error and safe reachable-set size (interactive uncertainty; regime {})",
            s.regime
        ),
        rows,
        3,
        420.0,
        320.0,
        &cells,
    )
}

/// Section VIII figure: runtime error, held-out error and interventions of the network model.
pub fn fig_network(s: &View<'_>) -> String {
    let g = s.s.settings.gamma;
    let rows = metric_rows();
    let cells: Vec<Cell> = rows
        .iter()
        .map(|(name, axis, pick)| {
            Cell::Lines(metric_panel(
                s,
                NETWORK,
                Uncertainty::Full,
                g,
                &format!("network model: {name}"),
                axis,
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
    // The figures show the first regime (`default`): the others are in table.md.
    let v = View::of(s, 0);
    let files = [
        (
            "summary.json",
            serde_json::to_string_pretty(s).map_err(std::io::Error::other)? + "\n",
        ),
        ("table.md", table_md(s)),
        ("fig3_metrics.svg", fig_metrics(&v)),
        ("fig4_trajectories.svg", fig_trajectories(&v, results)),
        ("fig6_influence.svg", fig_influence(&v)),
        ("fig7_network.svg", fig_network(&v)),
    ];
    let mut out = Vec::new();
    for (name, text) in files {
        let p = dir.join(name);
        std::fs::write(&p, text)?;
        out.push(p);
    }
    Ok(out)
}
