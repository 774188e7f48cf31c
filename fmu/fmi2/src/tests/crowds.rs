//! Several people in one instance: every person's inputs reach the agent, every person's
//! outputs come back under its number, person 1 keeps its first-release names, and the
//! `config` text sets anything while explicit parameters win.

use super::*;
use crate::ffi::*;
use crate::types::*;
use safehri::any_agent::{AnyAgent, FlatInput};
use safehri::config::Config;

pub(super) fn set_text(c: Fmi2Component, text: &str) -> Fmi2Status {
    let r = vr("config");
    let t = std::ffi::CString::new(text).unwrap();
    let p = t.as_ptr();
    // SAFETY: `c` is NULL or live; the pointers are NULL or live locals of the counts given.
    unsafe { fmi2SetString(c, &r, 1, &p) }
}

fn get_text(c: Fmi2Component) -> String {
    let r = vr("config");
    let mut p: Fmi2String = std::ptr::null();
    // SAFETY: `c` is NULL or live; the pointers are NULL or live locals of the counts given.
    assert_eq!(unsafe { fmi2GetString(c, &r, 1, &mut p) }, FMI2_OK);
    // SAFETY: the pointer comes from the FMU or the test and is a NUL-terminated string.
    unsafe { std::ffi::CStr::from_ptr(p) }
        .to_str()
        .unwrap()
        .to_string()
}

/// Person p's [x, y, vx, vy, goal x, goal y] at step k: three people crossing the robot's path.
fn person(p: usize, k: usize) -> [f64; 6] {
    let t = k as f64 * 0.1;
    let x0 = [1.0, 3.0, -1.5][p];
    [x0 - 0.2 * t, 3.0 - 0.6 * t + p as f64, -0.2, -0.6, x0, -6.0]
}

#[test]
fn three_people_in_one_instance_match_the_agent_person_by_person() {
    let c = instantiate(None);
    assert_eq!(set_int(c, "humans", 3), FMI2_OK);
    initialize(c);
    let mut agent = AnyAgent::new(Config {
        humans: 3,
        ..Config::default()
    })
    .unwrap();
    let mut smallest = f64::INFINITY;
    for k in 0..25 {
        let robot = [-4.0 + 0.7 * k as f64 * 0.1, 0.0, 0.7, 0.0];
        let mut names = vec![
            "robot.x",
            "robot.y",
            "robot.vx",
            "robot.vy",
            "robot_goal.x",
            "robot_goal.y",
        ];
        let mut values = vec![robot[0], robot[1], robot[2], robot[3], 6.0, 0.0];
        let mut flat = Vec::new();
        let labels: Vec<Vec<String>> = (0..3)
            .map(|p| {
                ["x", "y", "vx", "vy"]
                    .iter()
                    .map(|a| format!("human[{}].{a}", p + 1))
                    .chain(
                        ["x", "y"]
                            .iter()
                            .map(|a| format!("human_goal[{}].{a}", p + 1)),
                    )
                    .collect()
            })
            .collect();
        for (p, person_labels) in labels.iter().enumerate() {
            for (l, v) in person_labels.iter().zip(person(p, k)) {
                names.push(l);
                values.push(v);
            }
            flat.extend(person(p, k));
        }
        // Slots beyond `humans` are ignored: garbage there changes nothing.
        names.push("human[5].x");
        values.push(123.0);
        assert_eq!(set_reals(c, &names, &values), FMI2_OK);
        if k == 15 {
            // Another person takes slot 3: its model restarts (here and in the reference).
            assert_eq!(set_int(c, "human_id[3]", 77), FMI2_OK);
            agent.reset_human(2).unwrap();
        }
        // SAFETY: `c` is NULL or live; the pointers are NULL or live locals of the counts given.
        assert_eq!(unsafe { fmi2DoStep(c, k as f64 * 0.1, 0.1, 1) }, FMI2_OK);
        let want = agent
            .step(&FlatInput {
                present: &[],
                goal_known: &[],
                robot: &robot,
                robot_goal: &[6.0, 0.0],
                humans: &flat,
                external_reference: None,
            })
            .unwrap();
        let (_, u) = get_reals(c, &["u.x", "u.y", "distance", "lambda_sea", "backstop_phi"]);
        assert_eq!(u[..2], want.u[..2], "step {k}");
        assert_eq!(u[2], want.distance);
        assert_eq!(u[3], want.lambda_sea);
        assert_eq!(u[4], want.backstop_phi);
        for p in 0..3 {
            let h = agent.human(p).unwrap();
            let i = p + 1;
            let names: Vec<String> = ["x", "y", "vx", "vy"]
                .iter()
                .map(|a| format!("human_pred[{i}].{a}"))
                .chain(
                    ["x", "y", "vx", "vy"]
                        .iter()
                        .map(|a| format!("human_pred_std[{i}].{a}")),
                )
                .chain([
                    format!("distance[{i}]"),
                    format!("phi[{i}]"),
                    format!("prediction_error[{i}]"),
                ])
                .collect();
            let refs: Vec<&str> = names.iter().map(String::as_str).collect();
            let (s, got) = get_reals(c, &refs);
            assert_eq!(s, FMI2_OK);
            assert_eq!(got[..4], h.predicted[..4], "person {i}");
            assert_eq!(got[4..8], h.predicted_std[..4]);
            assert_eq!(
                (got[8], got[9], got[10]),
                (h.distance, h.phi, h.prediction_error)
            );
            smallest = smallest.min(h.distance);
        }
        if k == 15 {
            let (_, e) = get_reals(c, &["prediction_error[3]", "prediction_error[1]"]);
            assert!(
                e[0] == 0.0 && e[1] > 0.0,
                "the restarted slot has no residual yet: {e:?}"
            );
        }
        // Person 1 under the first release's names.
        let (_, old) = get_reals(
            c,
            &["human_pred.x", "human_pred_std.vy", "prediction_error"],
        );
        let (_, new) = get_reals(
            c,
            &[
                "human_pred[1].x",
                "human_pred_std[1].vy",
                "prediction_error[1]",
            ],
        );
        assert_eq!(old, new);
        // Unused slots report 0.
        let (_, unused) = get_reals(c, &["human_pred[4].x", "distance[8]"]);
        assert_eq!(unused, [0.0, 0.0]);
    }
    assert!(
        smallest < 4.0,
        "the people come near the robot ({smallest})"
    );
    // SAFETY: the instance is live and not used afterwards.
    unsafe { fmi2FreeInstance(c) };
}

#[test]
fn the_config_text_sets_anything_and_explicit_parameters_win() {
    let log = Log::default();
    let c = instantiate_with(Some(&log), "cfg", &crate::guid(), FMI2_CO_SIMULATION);
    let d = vr("d_min");
    // SAFETY: `c` is NULL or live; the pointers are NULL or live locals of the counts given.
    assert_eq!(unsafe { fmi2SetReal(c, &d, 1, &2.5) }, FMI2_OK);
    let text = "humans = 2\n[safety]\nd_min = 4.0\nbackstop_accel = 4.0\n[explore]\nstrategy = \"risk_seeking\"\n";
    assert_eq!(set_text(c, text), FMI2_OK);
    // SAFETY: `c` is NULL or live; the pointers are NULL or live locals of the counts given.
    unsafe {
        assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), FMI2_OK);
        assert_eq!(fmi2EnterInitializationMode(c), FMI2_OK);
    }
    assert_eq!(get_text(c), text);
    assert_eq!(get_int(c, "humans"), 2);
    assert_eq!(get_int(c, "strategy"), 1);
    let (_, d_min) = get_reals(c, &["d_min"]);
    assert_eq!(d_min, [2.5], "the parameter set explicitly wins");
    // SAFETY: `c` is NULL or live; the pointers are NULL or live locals of the counts given.
    assert_eq!(unsafe { fmi2ExitInitializationMode(c) }, FMI2_OK);
    let a = inst(c).model.agent.as_ref().unwrap();
    assert_eq!(a.config().safety.backstop_accel, 4.0);
    assert_eq!(a.config().humans, 2);
    // The text is fixed after initialization; errors name the field.
    assert_eq!(set_text(c, "seed = 3"), FMI2_ERROR);
    assert!(log.last_error().contains("fixed"), "{}", log.last_error());
    // SAFETY: the instance is live and not used afterwards.
    unsafe { fmi2FreeInstance(c) };
    let c = instantiate_with(Some(&log), "bad", &crate::guid(), FMI2_CO_SIMULATION);
    assert_eq!(set_text(c, "[safety]\nd_min = -2.0\n"), FMI2_ERROR);
    assert!(
        log.last_error().contains("safety.d_min"),
        "{}",
        log.last_error()
    );
    // SAFETY: the instance is live and not used afterwards.
    unsafe { fmi2FreeInstance(c) };
    let c = instantiate_with(Some(&log), "bad2", &crate::guid(), FMI2_CO_SIMULATION);
    let beyond = format!("humans = {}", safehri_fmu::variables::FMU_MAX_HUMANS + 1);
    assert_eq!(set_text(c, &beyond), FMI2_ERROR);
    let slots = format!("{} person slots", safehri_fmu::variables::FMU_MAX_HUMANS);
    assert!(log.last_error().contains(&slots), "{}", log.last_error());
    // SAFETY: the instance is live and not used afterwards.
    unsafe { fmi2FreeInstance(c) };
}
