//! People whose goal nobody knows: the `human_goal[i].known` inputs (appended after every
//! other variable, so that no earlier value reference moved), an unknown goal's NaN inputs not
//! read, its person predicted as with the goal where they stand, the flags in FMU states, and
//! a state of the previous layout (version 6) refused clearly.

use super::crowds::set_text;
use super::presence::{do_step, get_bool, reals, set_bool, set_scene, slot_outputs, walker};
use super::*;
use crate::ffi::*;
use crate::types::*;
use safehri_fmu::types::Kind;
use safehri_fmu::variables::{Slot, FMU_MAX_HUMANS, GOAL_KNOWN_START, VARIABLES};

/// The nominal model as the prior, so that a goal pulls from the first step on.
const NOMINAL: &str = "[estimator]\ninitial = { scaled = 1.0 }\n";

fn known(i: usize) -> String {
    format!("human_goal[{i}].known")
}

/// A two-slot instance on the nominal prior.
fn pair(log: &Log, name: &str) -> Fmi2Component {
    let c = instantiate_with(Some(log), name, &crate::guid(), FMI2_CO_SIMULATION);
    assert_eq!(set_text(c, NOMINAL), FMI2_OK, "{:?}", log.errors());
    assert_eq!(set_int(c, "humans", 2), FMI2_OK);
    initialize(c);
    c
}

#[test]
fn every_slot_has_a_goal_known_input_after_every_earlier_variable() {
    // The release before the goal flags, at its value references (docs/fmu.md of that release).
    for (name, vr_then) in [
        ("humans", 48),
        ("config", 53),
        ("human[1].x", 54),
        ("human_goal[32].y", 245),
        ("human_id[1]", 246),
        ("human[1].present", 278),
        ("human[32].present", 309),
        ("backstop_phi", 316),
        ("human_pred[1].x", 317),
        ("distance[1]", 328),
        ("lambda_sea[32]", 732),
    ] {
        assert_eq!(vr(name), vr_then, "{name}");
    }
    assert_eq!(GOAL_KNOWN_START, 733);
    assert_eq!(VARIABLES.len(), GOAL_KNOWN_START + FMU_MAX_HUMANS);
    assert!(VARIABLES[..GOAL_KNOWN_START]
        .iter()
        .all(|v| !matches!(v.slot, Slot::GoalKnown(_))));
    for i in 1..=FMU_MAX_HUMANS {
        let r = vr(&known(i));
        assert_eq!(r as usize, GOAL_KNOWN_START + i - 1, "{}", known(i));
        let v = &VARIABLES[r as usize];
        assert_eq!(v.slot, Slot::GoalKnown(i - 1));
        assert_eq!((v.kind, v.start), (Kind::Boolean, Some(1.0)));
    }
    assert!(vr_of(&known(FMU_MAX_HUMANS + 1)).is_none());
    // Declared as a discrete Boolean input starting true.
    let xml = crate::model_description::model_description_xml("2026-01-01T00:00:00Z");
    let at = xml
        .find(&format!("name=\"{}\"", known(FMU_MAX_HUMANS)))
        .expect("declared");
    let var = &xml[at..at + xml[at..].find("</ScalarVariable>").unwrap()];
    assert!(
        var.contains("causality=\"input\"")
            && var.contains("variability=\"discrete\"")
            && var.contains("<Boolean start=\"true\"/>"),
        "{var}"
    );
    // The variable set changed, so the GUID did (the release before had this one).
    assert_ne!(crate::guid(), "{8418bdb4-2952-2fa9-16c8-00ddedf55f75}");
}

#[test]
fn goal_known_round_trips_through_set_and_get_boolean_all_or_nothing() {
    let log = Log::default();
    let c = pair(&log, "flags");
    for i in 1..=FMU_MAX_HUMANS {
        assert!(get_bool(c, &known(i)), "{} starts true", known(i));
    }
    // A batch of several.
    let vrs = [vr(&known(2)), vr(&known(7)), vr(&known(FMU_MAX_HUMANS))];
    let values: [Fmi2Boolean; 3] = [0, 0, 0];
    // SAFETY: `c` is live; the pointers are live locals of the counts given.
    let s = unsafe { fmi2SetBoolean(c, vrs.as_ptr(), 3, values.as_ptr()) };
    assert_eq!(s, FMI2_OK);
    let mut got: [Fmi2Boolean; 3] = [-1; 3];
    // SAFETY: as above.
    let s = unsafe { fmi2GetBoolean(c, vrs.as_ptr(), 3, got.as_mut_ptr()) };
    assert_eq!(s, FMI2_OK);
    assert_eq!(got, [0, 0, 0]);
    assert!(get_bool(c, &known(1)) && get_bool(c, &known(3)));
    assert!(!inst(c).model.goal_known[1]);
    // A batch with a bad value reference applies nothing.
    let vrs = [vr(&known(1)), u32::MAX];
    // SAFETY: as above.
    let s = unsafe { fmi2SetBoolean(c, vrs.as_ptr(), 2, [0, 0].as_ptr()) };
    assert_eq!(s, FMI2_ERROR);
    assert!(
        log.last_error().contains("unknown value reference"),
        "{}",
        log.last_error()
    );
    assert!(inst(c).model.goal_known[0], "nothing applied");
    // SAFETY: `c` is live; fmi2Reset leaves the Error state.
    unsafe { assert_eq!(fmi2Reset(c), FMI2_OK) };
    initialize(c);
    for i in 1..=FMU_MAX_HUMANS {
        assert!(
            get_bool(c, &known(i)),
            "{} true again after fmi2Reset",
            known(i)
        );
    }
    assert_eq!(set_bool(c, &known(2), false), FMI2_OK);
    assert!(!get_bool(c, &known(2)));
    assert_eq!(set_bool(c, &known(2), true), FMI2_OK);
    assert!(get_bool(c, &known(2)));
    // SAFETY: the instance is live and not used afterwards.
    unsafe { fmi2FreeInstance(c) };
}

/// Slot 2's goal unknown with NaN and infinite goal inputs: every step is accepted, and every
/// output is the one of an instance given that person's own position as their goal; an
/// instance given a goal far away predicts otherwise (so the comparison can tell).
#[test]
fn an_unknown_goal_with_nan_inputs_steps_and_predicts_as_the_goal_at_the_person() {
    let log = Log::default();
    let unknown = pair(&log, "unknown");
    let here = pair(&log, "here");
    let far = pair(&log, "far");
    assert_eq!(set_bool(unknown, &known(2), false), FMI2_OK);
    let dynamics = safehri::dynamics::DoubleIntegrator::<2, 4>::new(0.1);
    let mut robot = safehri::nalgebra::Vector4::new(-4.0, 0.2, 0.0, 0.0);
    let outputs: Vec<String> = slot_outputs(2)
        .into_iter()
        .chain(slot_outputs(1))
        .chain(["u.x", "u.y", "phi", "distance", "reference.x"].map(String::from))
        .collect();
    let (mut differs, mut intervened) = (0, false);
    for k in 0..50 {
        let a = walker(3.0, -2.0, 0.0, 0.7, k);
        let b = walker(1.5, 3.0, -0.4, -0.6, k);
        let mut nan_goal = b;
        nan_goal[4..].copy_from_slice(&[f64::NAN, f64::INFINITY]);
        let mut at_person = b;
        at_person[4..].copy_from_slice(&[b[0], b[1]]);
        let mut far_goal = b;
        far_goal[4..].copy_from_slice(&[-9.0, -9.0]);
        let r = [robot[0], robot[1], robot[2], robot[3]];
        assert_eq!(set_scene(unknown, &r, &[a, nan_goal]), FMI2_OK);
        assert_eq!(set_scene(here, &r, &[a, at_person]), FMI2_OK);
        assert_eq!(set_scene(far, &r, &[a, far_goal]), FMI2_OK);
        for c in [unknown, here, far] {
            assert_eq!(do_step(c, k), FMI2_OK, "step {k}: {:?}", log.errors());
        }
        let got = reals(unknown, &outputs);
        assert!(got.iter().all(|x| !x.is_nan()), "step {k}: {got:?}");
        assert_eq!(got, reals(here, &outputs), "step {k}");
        let pred = |c| reals(c, &["human_pred[2].x".into(), "human_pred[2].y".into()]);
        differs += (pred(unknown) != pred(far)) as usize;
        intervened |= get_bool(unknown, "safety_active");
        let (_, u) = get_reals(unknown, &["u.x", "u.y"]);
        robot = dynamics.step(&robot, &safehri::nalgebra::Vector2::new(u[0], u[1]));
    }
    assert!(
        differs > 40,
        "a far goal pulls the prediction ({differs} of 50)"
    );
    assert!(intervened, "the scene makes the monitor act");
    assert!(log.errors().is_empty(), "{:?}", log.errors());
    // SAFETY: the instances are live and not used afterwards.
    unsafe {
        for c in [unknown, here, far] {
            fmi2FreeInstance(c);
        }
    }
}

/// A known goal's NaN is refused at the step, naming the input and the flag that would excuse
/// it; an unknown goal does not excuse a NaN in the person's state; nothing steps.
#[test]
fn a_known_goal_with_nan_is_refused_at_the_step_naming_the_flag() {
    let log = Log::default();
    let c = pair(&log, "nan");
    let robot = [-4.0, 0.0, 0.5, 0.0];
    let a = walker(1.0, 2.0, 0.0, -0.5, 0);
    let mut b = walker(2.0, -2.0, 0.0, 0.5, 0);
    b[5] = f64::NAN;
    assert_eq!(
        set_scene(c, &robot, &[a, b]),
        FMI2_OK,
        "NaN accepted when set"
    );
    let agent = inst(c).model.agent.as_ref().unwrap().to_bytes();
    assert_eq!(do_step(c, 0), FMI2_ERROR);
    let msg = log.last_error();
    assert!(
        msg.contains("`human_goal[2].y` is NaN")
            && msg.contains("slot 2 is present")
            && msg.contains("`human_goal[2].known` = false"),
        "{msg}"
    );
    assert_eq!(inst(c).model.samples, 0, "nothing stepped");
    assert_eq!(inst(c).model.agent.as_ref().unwrap().to_bytes(), agent);
    // SAFETY: `c` is live; fmi2Reset leaves the Error state.
    unsafe { assert_eq!(fmi2Reset(c), FMI2_OK) };
    assert_eq!(set_text(c, NOMINAL), FMI2_OK);
    assert_eq!(set_int(c, "humans", 2), FMI2_OK);
    initialize(c);
    assert_eq!(set_bool(c, &known(2), false), FMI2_OK);
    b[1] = f64::INFINITY;
    assert_eq!(set_scene(c, &robot, &[a, b]), FMI2_OK);
    assert_eq!(do_step(c, 0), FMI2_ERROR);
    let msg = log.last_error();
    assert!(
        msg.contains("`human[2].y` is Inf") && msg.contains("`human[2].present` = false"),
        "{msg}"
    );
    // The state fixed, the unknown goal's NaN is not read.
    b[1] = -2.0;
    // SAFETY: `c` is live; fmi2Reset leaves the Error state.
    unsafe { assert_eq!(fmi2Reset(c), FMI2_OK) };
    assert_eq!(set_int(c, "humans", 2), FMI2_OK);
    initialize(c);
    assert_eq!(set_bool(c, &known(2), false), FMI2_OK);
    assert_eq!(set_scene(c, &robot, &[a, b]), FMI2_OK);
    assert_eq!(do_step(c, 0), FMI2_OK, "{:?}", log.errors());
    // SAFETY: the instance is live and not used afterwards.
    unsafe { fmi2FreeInstance(c) };
}

#[test]
fn goal_known_is_part_of_the_fmu_state() {
    let log = Log::default();
    let a = pair(&log, "a");
    let robot = |k: usize| [-5.0 + 0.05 * k as f64, 0.0, 0.5, 0.0];
    let p1 = |k| walker(1.0, 2.0, -0.2, -0.5, k);
    let p2 = |k| {
        let mut p = walker(2.0, -2.0, 0.0, 0.5, k);
        p[4..].copy_from_slice(&[f64::NAN, f64::NAN]);
        p
    };
    assert_eq!(set_bool(a, &known(2), false), FMI2_OK);
    for k in 0..5 {
        assert_eq!(set_scene(a, &robot(k), &[p1(k), p2(k)]), FMI2_OK);
        assert_eq!(do_step(a, k), FMI2_OK, "{:?}", log.errors());
    }
    let (mut s, bytes) = save(a);
    let run = |c: Fmi2Component| -> Vec<Vec<f64>> {
        (5..12)
            .map(|k| {
                assert_eq!(set_scene(c, &robot(k), &[p1(k), p2(k)]), FMI2_OK);
                assert_eq!(do_step(c, k), FMI2_OK, "{:?}", log.errors());
                let mut out = reals(c, &slot_outputs(2));
                out.extend(reals(c, &["u.x".into(), "u.y".into()]));
                out
            })
            .collect()
    };
    let reference = run(a);
    // Known again in `a`: restoring the state brings the saved flag back.
    assert_eq!(set_bool(a, &known(2), true), FMI2_OK);
    // SAFETY: `a` is live and `s` one of its states.
    assert_eq!(unsafe { fmi2SetFMUstate(a, s) }, FMI2_OK);
    assert!(!get_bool(a, &known(2)), "the saved flag is back");
    assert_eq!(run(a), reference);
    // Serialized, into another instance.
    let b = instantiate(None);
    assert_eq!(restore(b, &bytes), FMI2_OK);
    assert!(!get_bool(b, &known(2)) && get_bool(b, &known(1)));
    assert_eq!(run(b), reference);
    // SAFETY: the instances are live; nothing freed is used afterwards.
    unsafe {
        assert_eq!(fmi2FreeFMUstate(a, &mut s), FMI2_OK);
        fmi2FreeInstance(a);
        fmi2FreeInstance(b);
    }
}

/// A serialized state of the previous layout (version 6: no goal flags) is refused with a
/// message that says why.
#[test]
fn a_state_of_version_6_is_refused_clearly() {
    let log = Log::default();
    let c = instantiate_with(Some(&log), "old", &crate::guid(), FMI2_CO_SIMULATION);
    initialize(c);
    step(c, 0);
    let (mut s, mut bytes) = save(c);
    assert_eq!(
        u16::from_le_bytes([bytes[4], bytes[5]]),
        safehri_fmu::snapshot::STATE_VERSION
    );
    bytes[4..6].copy_from_slice(&6u16.to_le_bytes());
    let n = bytes.len() - 4;
    let crc = crc32fast::hash(&bytes[..n]);
    bytes[n..].copy_from_slice(&crc.to_le_bytes());
    assert_eq!(restore(c, &bytes), FMI2_ERROR);
    let msg = log.last_error();
    assert!(
        msg.contains("version 6")
            && msg.contains(&format!("reads {}", safehri_fmu::snapshot::STATE_VERSION))
            && msg.contains("no `human_goal[i].known` inputs"),
        "{msg}"
    );
    // SAFETY: `c` is live and `s` one of its states; nothing freed is used afterwards.
    unsafe {
        assert_eq!(fmi2SetFMUstate(c, s), FMI2_OK, "usable after the refusal");
        assert_eq!(fmi2FreeFMUstate(c, &mut s), FMI2_OK);
        fmi2FreeInstance(c);
    }
}
