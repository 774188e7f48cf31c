//! The crowd suite (`safehri simulate --person crowd|walkers --humans N`, src/lab/crowd.rs):
//! the social force keeps people apart (and without it they meet), walkers ignore the robot
//! (and the crowd does not), the metrics add up on hand-made logs, episodes are the same
//! whatever the thread count and can be replayed one by one, a step allocates nothing, and
//! without the monitor the crowd does come closer than d_min (so the suite can tell).

use nalgebra::{Vector2, Vector4};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use safehri::config::{Config, Strategy};
use safehri::lab::crowd::{
    aggregate, run_crowd_episode, run_crowd_episodes, Crowd, CrowdAggregate, CrowdKind,
    CrowdSettings, StepFlags, Tally, FROZEN_SPEED, MAX_PERIODS,
};
use std::process::Command;

mod common;
use common::allocations;

fn distance(a: &Vector4<f64>, b: &Vector4<f64>) -> f64 {
    Vector2::new(a[0] - b[0], a[1] - b[1]).norm()
}

/// Two crowd people walking at each other along y = 0 (0.2 m off the same line), no robot:
/// the smallest distance between them over 15 s (0.55 m with the push, 0.2 m without).
fn head_on(push_strength: f64) -> f64 {
    let mut c = Crowd::new(CrowdKind::Crowd, 0.1);
    c.push_strength = push_strength;
    c.add(Vector4::new(-5.0, 0.1, 0.0, 0.0), Vector2::new(5.0, 0.1));
    c.add(Vector4::new(5.0, -0.1, 0.0, 0.0), Vector2::new(-5.0, -0.1));
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut closest = f64::INFINITY;
    for _ in 0..150 {
        c.step(None, &mut rng);
        closest = closest.min(distance(&c.states[0], &c.states[1]));
    }
    closest
}

#[test]
fn the_social_force_keeps_people_walking_head_on_apart_and_without_it_they_meet() {
    let with = head_on(safehri::lab::crowd::PUSH_STRENGTH);
    let without = head_on(0.0);
    assert!(with > 0.5, "with the push: {with}");
    assert!(without < 0.25, "without the push: {without}");
}

/// Steps a crowd of `kind` 300 times with the robot at `robot(k)` (or absent) and returns the
/// states at every step.
fn trajectory(
    kind: CrowdKind,
    robot: impl Fn(usize, &Crowd) -> Option<Vector2<f64>>,
) -> Vec<Vec<Vector4<f64>>> {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut c = Crowd::draw(kind, 8, 2.0, 0.1, &mut rng).unwrap();
    let mut out = Vec::new();
    for k in 0..300 {
        let r = robot(k, &c);
        c.step(r.as_ref(), &mut rng);
        out.push(c.states.clone());
    }
    out
}

#[test]
fn walkers_ignore_the_robot_and_the_crowd_does_not() {
    // The robot right next to person 0, wherever that is, or crossing the area; or no robot.
    let next_to = |_: usize, c: &Crowd| Some(Vector2::new(c.states[0][0] + 0.3, c.states[0][1]));
    let crossing = |k: usize, _: &Crowd| Some(Vector2::new(-9.0 + 0.06 * k as f64, 0.0));
    let alone = trajectory(CrowdKind::Walkers, |_, _| None);
    assert_eq!(trajectory(CrowdKind::Walkers, next_to), alone);
    assert_eq!(trajectory(CrowdKind::Walkers, crossing), alone);
    // They do walk (and turn around at the edges).
    let moved = distance(&alone[0][0], &alone[299][0]);
    assert!(moved > 1.0 || alone.iter().any(|s| s[0][3] * alone[0][0][3] < 0.0));
    // The crowd, on the same draws, is pushed by the robot.
    let crowd_alone = trajectory(CrowdKind::Crowd, |_, _| None);
    assert_ne!(trajectory(CrowdKind::Crowd, next_to), crowd_alone);
}

#[test]
fn a_robot_standing_still_is_frozen_at_every_step_and_never_collides_while_moving() {
    let start = Vector4::new(-9.0, 0.0, 0.0, 0.0);
    // Someone 0.8 m away (closer than d_min / 2 = 1) for the whole episode.
    let people = [
        Vector4::new(-9.0, 0.8, 0.0, 0.0),
        Vector4::new(3.0, 3.0, 1.0, 0.0),
    ];
    let mut t = Tally::new(2.0, 7);
    for k in 0..MAX_PERIODS {
        let flags = StepFlags {
            infeasible: k % 3 == 0,
            intervention: true,
            backstop: k < 10,
        };
        assert!(!t.record(&start, &people, flags));
    }
    let r = t.into_report();
    assert_eq!(r.episode, 7);
    assert_eq!(r.steps, MAX_PERIODS);
    assert_eq!(r.frozen_steps, MAX_PERIODS as u64);
    assert!(!r.goal_reached);
    assert!((r.min_distance - 0.8).abs() < 1e-12);
    assert_eq!(r.steps_below_d_min, MAX_PERIODS as u64);
    assert_eq!(r.collisions_moving, 0);
    assert_eq!(r.infeasible_steps, 100);
    assert_eq!(r.interventions, MAX_PERIODS as u64);
    assert_eq!(r.backstop_steps, 10);
    assert_eq!(r.robot_travel, 0.0);
}

#[test]
fn a_robot_reaching_its_goal_ends_the_episode_and_counts_by_hand() {
    // The robot at 1.2 m/s along y = 0 (x = -9 + 0.12 k after step k), past someone standing
    // at (0, 0.7): below d_min (2 m) while |x| < 1.8735 (steps 60..=90, 31 steps), below
    // d_min / 2 while |x| < 0.714 (steps 70..=80, 11 steps); within 0.5 m of (9, 0) at step
    // 146 (x = 8.52).
    let people = [Vector4::new(0.0, 0.7, 0.0, 0.0)];
    let mut t = Tally::new(2.0, 0);
    let mut ended = None;
    for k in 1..=MAX_PERIODS {
        let x = Vector4::new(-9.0 + 0.12 * k as f64, 0.0, 1.2, 0.0);
        if t.record(&x, &people, StepFlags::default()) {
            ended = Some(k);
            break;
        }
    }
    assert_eq!(ended, Some(146));
    let r = t.report().clone();
    assert!(r.goal_reached);
    assert_eq!(r.steps, 146);
    assert_eq!(r.frozen_steps, 0);
    assert_eq!(r.steps_below_d_min, 31);
    assert_eq!(r.collisions_moving, 11);
    assert!((r.min_distance - 0.7).abs() < 1e-9, "{}", r.min_distance);
    assert!((r.robot_travel - 146.0 * 0.12).abs() < 1e-9);
    // Aggregated with the frozen robot's episode.
    let mut frozen = Tally::new(2.0, 1);
    let far = [Vector4::new(0.0, 4.0, 0.0, 0.0)];
    for _ in 0..MAX_PERIODS {
        frozen.record(
            &Vector4::new(-9.0, 0.0, 0.5 * FROZEN_SPEED, 0.0),
            &far,
            StepFlags::default(),
        );
    }
    let a = aggregate(&[r, frozen.into_report()], 2.0);
    assert_eq!(a.episodes, 2);
    assert_eq!(a.steps, 146 + MAX_PERIODS);
    assert_eq!(a.goals_reached, 1);
    assert_eq!(a.goal_rate, 0.5);
    assert_eq!(a.mean_steps_to_goal, 146.0);
    assert_eq!(a.frozen_steps, MAX_PERIODS as u64);
    assert!((a.frozen_fraction - 300.0 / 446.0).abs() < 1e-12);
    assert_eq!((a.episodes_below_d_min, a.episodes_below_0_9_d_min), (1, 1));
    let worst = a.worst_episode.unwrap();
    assert_eq!(
        (worst.episode, worst.steps, worst.goal_reached),
        (0, 146, true)
    );
    assert!((a.min_distance - 0.7).abs() < 1e-9);
}

fn crowd_config(humans: usize, strategy: Strategy) -> Config {
    let mut c = Config {
        humans,
        ..Config::default()
    };
    c.explore.strategy = strategy;
    c
}

#[test]
fn episodes_do_not_depend_on_the_thread_count_and_replay_one_by_one() {
    for (kind, strategy) in [
        (CrowdKind::Crowd, Strategy::RiskNeutral),
        (CrowdKind::Walkers, Strategy::RiskSeeking),
    ] {
        let c = crowd_config(6, strategy);
        let s = CrowdSettings::new(kind);
        let one = run_crowd_episodes(&c, &s, 0, 8, 3, 1, &|_| {}).unwrap();
        let three = run_crowd_episodes(&c, &s, 0, 8, 3, 3, &|_| {}).unwrap();
        assert_eq!(one, three);
        let json = |runs| serde_json::to_string(&aggregate(runs, 2.0)).unwrap();
        assert_eq!(json(&one), json(&three));
        // Episode 5 alone, and episodes 4.. from an offset, are those of the whole run.
        assert_eq!(run_crowd_episode(&c, &s, 3, 5).unwrap(), one[5]);
        assert_eq!(
            run_crowd_episodes(&c, &s, 4, 2, 3, 2, &|_| {}).unwrap(),
            one[4..6]
        );
        // Episodes differ from each other, and with the seed.
        assert!(one
            .windows(2)
            .any(|w| w[0].min_distance != w[1].min_distance));
        let other = run_crowd_episodes(&c, &s, 0, 8, 4, 1, &|_| {}).unwrap();
        assert_ne!(json(&one), json(&other));
    }
}

#[test]
fn an_episode_allocates_nothing_per_step() {
    let c = crowd_config(16, Strategy::RiskSeeking);
    let count = |periods: usize| {
        let s = CrowdSettings {
            kind: CrowdKind::Crowd,
            periods,
            heldout_steps: 0,
        };
        let before = allocations();
        let r = run_crowd_episode(&c, &s, 0, 0).unwrap();
        // Neither run can reach the goal 18 m away.
        assert_eq!(r.steps, periods);
        allocations() - before
    };
    assert_eq!(count(10), count(60));
}

#[test]
fn without_the_monitor_the_crowd_comes_closer_than_d_min_and_with_it_less() {
    let d_min = Config::default().safety.d_min;
    for kind in CrowdKind::ALL {
        let on = crowd_config(8, Strategy::RiskNeutral);
        let mut off = on.clone();
        off.safety.enabled = false;
        let s = CrowdSettings::new(kind);
        let a_on = aggregate(
            &run_crowd_episodes(&on, &s, 0, 24, 11, 2, &|_| {}).unwrap(),
            d_min,
        );
        let a_off = aggregate(
            &run_crowd_episodes(&off, &s, 0, 24, 11, 2, &|_| {}).unwrap(),
            d_min,
        );
        assert!(a_off.episodes_below_d_min > 0, "{kind}: {a_off:?}");
        assert!(
            a_off.steps_below_d_min > 2 * a_on.steps_below_d_min,
            "{kind}: off {} on {}",
            a_off.steps_below_d_min,
            a_on.steps_below_d_min
        );
        assert_eq!(a_off.interventions, 0);
        assert!(a_on.interventions > 0 && a_on.goals_reached > 0);
    }
}

fn simulate(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_safehri"))
        .arg("simulate")
        .args(args)
        .arg("--quiet")
        .output()
        .unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// The JSON of `--json` without the wall time: stdout holds that one line and nothing else.
fn json_line(stdout: &str) -> serde_json::Value {
    assert_eq!(stdout.lines().count(), 1, "stdout of --json: {stdout}");
    let mut v: serde_json::Value = serde_json::from_str(stdout.trim_end()).unwrap();
    v.as_object_mut().unwrap().remove("wall_s");
    v
}

#[test]
fn every_json_flag_prints_only_json_on_stdout_and_the_summary_on_stderr() {
    // `safehri ... --json | jq` works: one line of JSON on stdout, the text on stderr.
    let run = |args: &[&str]| {
        let out = Command::new(env!("CARGO_BIN_EXE_safehri"))
            .args(args)
            .output()
            .unwrap();
        assert!(out.status.success(), "{args:?}");
        let (stdout, stderr) = (
            String::from_utf8(out.stdout).unwrap(),
            String::from_utf8(out.stderr).unwrap(),
        );
        json_line(&stdout);
        stderr
    };
    let one = [
        "simulate",
        "--episodes",
        "1",
        "--steps",
        "200",
        "--quiet",
        "--json",
    ];
    assert!(run(&one).contains("min distance"));
    let crowd = [
        "simulate",
        "--person",
        "walkers",
        "--humans",
        "3",
        "--episodes",
        "1",
    ];
    assert!(run(&[&crowd[..], &["--quiet", "--json"]].concat()).contains("min distance"));
    assert!(run(&["bench", "--steps", "200", "--json"]).contains("median"));
    // Without --json the same summary is on stdout.
    let out = Command::new(env!("CARGO_BIN_EXE_safehri"))
        .args(&one[..one.len() - 1])
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&out.stdout).contains("min distance"));
}

#[test]
fn the_cli_runs_the_crowd_suite_the_same_on_any_threads_and_replays_the_worst_episode() {
    let base = [
        "--person",
        "walkers",
        "--humans",
        "5",
        "--episodes",
        "6",
        "--json",
    ];
    let (ok1, out1, err1) = simulate(&[&base[..], &["--threads", "1"]].concat());
    let (ok2, out2, _) = simulate(&[&base[..], &["--threads", "2"]].concat());
    assert!(ok1 && ok2, "{err1}");
    let (a, b) = (json_line(&out1), json_line(&out2));
    assert_eq!(a, b);
    for key in [
        "frozen_steps",
        "goals_reached",
        "min_distance",
        "steps_below_d_min",
        "infeasible_steps",
        "collisions_moving",
        "episodes",
        "episodes_below_0_9_d_min",
        "frozen_fraction",
        "goal_rate",
        "worst_episode",
        "steps",
        "interventions",
        "seed",
        "strategy",
        "person",
    ] {
        assert!(a.get(key).is_some(), "no `{key}` in {a}");
    }
    assert_eq!(a["humans"], 5);
    // The replay command of the worst episode gives its distance.
    let replay = a["replay_worst"].as_str().unwrap();
    let args: Vec<&str> = replay.split(' ').skip(2).collect();
    let (ok, out, err) = simulate(&[&args[..], &["--json"]].concat());
    assert!(ok, "{replay}: {err}");
    let r = json_line(&out);
    assert_eq!(r["episodes"], 1);
    assert_eq!(r["min_distance"], a["worst_episode"]["min_distance"]);
    // --per-episode lists the episodes the aggregate sums.
    let (ok, out, err) = simulate(&[&base[..], &["--per-episode"]].concat());
    assert!(ok, "{err}");
    let p = json_line(&out);
    let runs = p["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 6);
    let steps: u64 = runs.iter().map(|r| r["steps"].as_u64().unwrap()).sum();
    assert_eq!(p["steps"].as_u64(), Some(steps));
    let worst = a["worst_episode"]["episode"].as_u64().unwrap() as usize;
    assert_eq!(runs[worst]["min_distance"], a["min_distance"]);
}

#[test]
fn the_cli_refuses_crowds_it_cannot_run() {
    let (ok, _, err) = simulate(&["--person", "crowd", "--humans", "129"]);
    assert!(!ok && err.contains("128"), "{err}");
    let (ok, _, err) = simulate(&["--person", "crowd", "--humans", "0"]);
    assert!(!ok && err.contains("--humans"), "{err}");
    let (ok, _, err) = simulate(&["--person", "erratic", "--humans", "4"]);
    assert!(!ok && err.contains("crowd"), "{err}");
    let (ok, _, err) = simulate(&["--person", "model", "--first-episode", "3"]);
    assert!(!ok && err.contains("crowd"), "{err}");
    let path = std::env::temp_dir().join(format!("crowd-suite-{}.toml", std::process::id()));
    std::fs::write(&path, "dim = 3\n").unwrap();
    let (ok, _, err) = simulate(&[
        "--person",
        "crowd",
        "--humans",
        "3",
        "--config",
        path.to_str().unwrap(),
    ]);
    std::fs::remove_file(&path).ok();
    assert!(!ok && err.contains("dim"), "{err}");
    let (ok, _, err) = simulate(&["--person", "crowds"]);
    assert!(!ok && err.contains("walkers"), "{err}");
    // One-person kinds still run.
    let (ok, out, err) = simulate(&["--person", "walker", "--steps", "50", "--json"]);
    assert!(ok, "{err}");
    assert_eq!(json_line(&out)["person"], "walker");
}

/// The same 60 episodes of 8 risk-neutral people of `kind` (seed 23, not used in tuning) on
/// the defaults changed by `edit`, aggregated: what the paired design tests compare.
fn eight_people(kind: CrowdKind, edit: impl Fn(&mut Config)) -> CrowdAggregate {
    let mut c = crowd_config(8, Strategy::RiskNeutral);
    edit(&mut c);
    let runs = run_crowd_episodes(&c, &CrowdSettings::new(kind), 0, 60, 23, 2, &|_| {}).unwrap();
    aggregate(&runs, c.safety.d_min)
}

/// The default fallback earns its place: on the same episodes (a seed not used in tuning),
/// keeping the most distance over the next second keeps the crowd farther and collides less
/// while moving than the least violation of every row alike and than imminent-first, for both
/// kinds of people. On the paper's reference, which drives into the crowd and leaves the
/// fallback much to do (the detour avoids most of the conflicts: the next test).
#[test]
fn the_default_fallback_beats_the_others_on_the_same_episodes() {
    use safehri::config::{Fallback, Neutral};
    for kind in CrowdKind::ALL {
        let run = |fallback: Fallback| {
            eight_people(kind, |c| {
                c.explore.neutral = Neutral::Feedback;
                c.safety.fallback = fallback;
            })
        };
        assert_eq!(Config::default().safety.fallback, Fallback::MaxMinMargin);
        let chosen = run(Fallback::MaxMinMargin);
        let first = run(Fallback::ImminentFirst);
        assert!(
            chosen.collisions_moving <= first.collisions_moving,
            "{kind}"
        );
        assert!(chosen.steps_below_d_min < first.steps_below_d_min, "{kind}");
        let (a, b) = (chosen, run(Fallback::LeastViolation));
        assert!(b.infeasible_steps > 0, "{kind}: the crowd's rows conflict");
        assert!(
            a.collisions_moving < b.collisions_moving,
            "{kind}: collisions while moving {} vs {}",
            a.collisions_moving,
            b.collisions_moving
        );
        assert!(
            a.steps_below_d_min < b.steps_below_d_min,
            "{kind}: steps below d_min {} vs {}",
            a.steps_below_d_min,
            b.steps_below_d_min
        );
        assert!(
            a.min_distance >= b.min_distance,
            "{kind}: {} vs {}",
            a.min_distance,
            b.min_distance
        );
    }
}

/// The default reference earns its place: on the same 60 episodes of 8 people (a seed not
/// used in tuning), going around the people's predicted paths reaches at least as many goals
/// among the crowd as driving straight at the goal (and about as many among walkers), with
/// fewer infeasible steps and fewer interventions, for both kinds of people. (Steps below
/// d_min are fewer too over 1000 episodes, docs/safety.md, but 60 episodes are too few to
/// tell: one episode's approach dominates them.)
#[test]
fn the_detour_reaches_more_goals_with_fewer_conflicts_than_the_papers_reference() {
    use safehri::config::Neutral;
    assert_eq!(Config::default().explore.neutral, Neutral::Detour);
    for kind in CrowdKind::ALL {
        let run = |neutral: Neutral| eight_people(kind, |c| c.explore.neutral = neutral);
        let (detour, paper) = (run(Neutral::Detour), run(Neutral::Feedback));
        // Among the crowd the detour gets through where the straight path is blocked; the
        // walkers' stream leaves few gaps wide enough, so there the goals stay within noise
        // (1000 episodes: +0.5%, interval -1.3 to +2.3%, docs/safety.md).
        let slack = match kind {
            CrowdKind::Crowd => 0,
            CrowdKind::Walkers => 3,
        };
        assert!(
            detour.goals_reached + slack >= paper.goals_reached,
            "{kind}: goals {} vs {}",
            detour.goals_reached,
            paper.goals_reached
        );
        assert!(
            detour.infeasible_steps < paper.infeasible_steps,
            "{kind}: infeasible {} vs {}",
            detour.infeasible_steps,
            paper.infeasible_steps
        );
        assert!(
            detour.interventions < paper.interventions,
            "{kind}: interventions {} vs {}",
            detour.interventions,
            paper.interventions
        );
    }
}

/// The held-out error of a crossing scores the final models on another crowd without
/// disturbing the episode: the same episode with and without it, finite, and a function of
/// the models (another after one period of learning), for both kinds.
#[test]
fn the_held_out_crossing_scores_the_models_without_changing_the_episode() {
    for kind in CrowdKind::ALL {
        let c = crowd_config(6, Strategy::RiskNeutral);
        let plain = run_crowd_episode(&c, &CrowdSettings::new(kind), 3, 2).unwrap();
        let measured = CrowdSettings {
            heldout_steps: safehri::lab::crowd::HELDOUT_STEPS,
            ..CrowdSettings::new(kind)
        };
        let mut r = run_crowd_episode(&c, &measured, 3, 2).unwrap();
        let heldout = r.heldout_error.take().expect("measured");
        let same = r.heldout_error_same.take().expect("measured with it");
        assert!(
            same.is_finite() && same > 0.0 && same != heldout,
            "{kind}: {same}"
        );
        assert_eq!(plain.heldout_error, None);
        assert_eq!(r, plain, "{kind}");
        assert!(heldout.is_finite() && heldout > 0.0, "{kind}: {heldout}");
        // One period of learning only: the prior's error on the same held-out crossing.
        let prior = CrowdSettings {
            periods: 1,
            ..measured
        };
        let early = run_crowd_episode(&c, &prior, 3, 2)
            .unwrap()
            .heldout_error
            .expect("measured");
        // It reads the models: after one period (nearly the prior) it differs. (Not
        // necessarily larger: a crowd is outside the model class, and slot i's model, adapted
        // to one person among others' pushes, can predict a new person worse than the prior:
        // docs/exploration.md.)
        assert!(
            (heldout - early).abs() > 1e-3 * early,
            "{kind}: {heldout} vs {early}"
        );
    }
}
