//! People come and go: the `human[i].present` inputs (an absent slot's NaN inputs are not
//! read, it reports nobody, whoever takes it next starts from the prior), presence in FMU
//! states, every crowd size to `FMU_MAX_HUMANS` with the linear model at the defaults, and the
//! field report replayed through the FMU (one jump in one track must not disable the monitor).

use super::crowds::set_text;
use super::*;
use crate::ffi::*;
use crate::types::*;
use safehri::dynamics::DoubleIntegrator;
use safehri::output::HUMAN_CHANNELS;
use safehri_fmu::types::Kind;
use safehri_fmu::variables::{Slot, FMU_MAX_HUMANS, LAYOUT, VARIABLES};

pub(super) fn set_bool(c: Fmi2Component, name: &str, b: bool) -> Fmi2Status {
    let r = vr(name);
    let v = b as Fmi2Boolean;
    // SAFETY: `c` is NULL or live; the pointers are NULL or live locals of the counts given.
    unsafe { fmi2SetBoolean(c, &r, 1, &v) }
}

pub(super) fn get_bool(c: Fmi2Component, name: &str) -> bool {
    let r = vr(name);
    let mut v: Fmi2Boolean = -1;
    // SAFETY: `c` is NULL or live; the pointers are NULL or live locals of the counts given.
    assert_eq!(unsafe { fmi2GetBoolean(c, &r, 1, &mut v) }, FMI2_OK);
    assert!(v == 0 || v == 1, "fmi2Boolean {v}");
    v == 1
}

/// The six Real inputs of slot `i` (1-based): position, velocity, goal.
pub(super) fn slot_inputs(i: usize) -> Vec<String> {
    ["x", "y", "vx", "vy"]
        .iter()
        .map(|a| format!("human[{i}].{a}"))
        .chain(["x", "y"].iter().map(|a| format!("human_goal[{i}].{a}")))
        .collect()
}

/// Sets the robot (state and goal) and the people of slots 1, 2, ... (6 values each).
pub(super) fn set_scene(c: Fmi2Component, robot: &[f64; 4], people: &[[f64; 6]]) -> Fmi2Status {
    let mut names: Vec<String> = ["robot.x", "robot.y", "robot.vx", "robot.vy"]
        .iter()
        .chain(&["robot_goal.x", "robot_goal.y"])
        .map(|s| s.to_string())
        .collect();
    let mut values = robot.to_vec();
    values.extend([8.0, 0.0]);
    for (p, person) in people.iter().enumerate() {
        names.extend(slot_inputs(p + 1));
        values.extend(person);
    }
    let refs: Vec<&str> = names.iter().map(String::as_str).collect();
    set_reals(c, &refs, &values)
}

pub(super) fn do_step(c: Fmi2Component, k: usize) -> Fmi2Status {
    // SAFETY: `c` is NULL or live; the pointers are NULL or live locals of the counts given.
    unsafe { fmi2DoStep(c, k as f64 * 0.1, 0.1, 1) }
}

/// Every per-person Real output of slot `i` (1-based).
pub(super) fn slot_outputs(i: usize) -> Vec<String> {
    VARIABLES
        .iter()
        .filter(|v| v.kind == Kind::Real && v.name.contains(&format!("[{i}]")))
        .filter(|v| matches!(v.slot, Slot::Output(_)))
        .map(|v| v.name.clone())
        .collect()
}

pub(super) fn reals(c: Fmi2Component, names: &[String]) -> Vec<f64> {
    let refs: Vec<&str> = names.iter().map(String::as_str).collect();
    let (s, v) = get_reals(c, &refs);
    assert_eq!(s, FMI2_OK);
    v
}

/// A person walking across at constant velocity, at step k.
pub(super) fn walker(x0: f64, y0: f64, vx: f64, vy: f64, k: usize) -> [f64; 6] {
    let t = k as f64 * 0.1;
    [
        x0 + vx * t,
        y0 + vy * t,
        vx,
        vy,
        x0 + 10.0 * vx,
        y0 + 10.0 * vy,
    ]
}

const NOBODY: [f64; 6] = [
    f64::NAN,
    f64::INFINITY,
    f64::NAN,
    f64::NEG_INFINITY,
    0.0,
    f64::NAN,
];

#[test]
fn an_absent_slot_with_nan_inputs_steps_and_reports_nobody() {
    let log = Log::default();
    let two = instantiate_with(Some(&log), "two", &crate::guid(), FMI2_CO_SIMULATION);
    let one = instantiate(None);
    assert_eq!(set_int(two, "humans", 2), FMI2_OK);
    initialize(two);
    initialize(one);
    assert!(get_bool(two, "human[2].present"), "present by default");
    // Garbage first, then the flag (the order an importer sets Reals and Booleans in is its
    // own): the flag is what counts at the step.
    let robot = |k: usize| [-4.0 + 0.08 * k as f64, 0.2, 0.8, 0.0];
    let a = |k| walker(1.0, 2.0, -0.3, -0.5, k);
    let mut intervened = false;
    for k in 0..30 {
        assert_eq!(set_scene(two, &robot(k), &[a(k), NOBODY]), FMI2_OK);
        if k == 0 {
            assert_eq!(set_bool(two, "human[2].present", false), FMI2_OK);
        }
        assert_eq!(set_scene(one, &robot(k), &[a(k)]), FMI2_OK);
        assert_eq!(do_step(two, k), FMI2_OK, "{:?}", log.errors());
        assert_eq!(do_step(one, k), FMI2_OK);
        // Nobody in slot 2: the instance guards person 1 exactly as the one-person instance.
        let step = ["u.x", "u.y", "phi", "distance"].map(String::from);
        assert_eq!(reals(two, &step), reals(one, &step), "step {k}");
        assert_eq!(reals(two, &slot_outputs(1)), reals(one, &slot_outputs(1)));
        let r = reals(two, &["phi[2]".into(), "distance[2]".into()]);
        assert_eq!(r, [f64::NEG_INFINITY, f64::INFINITY], "step {k}");
        intervened |= get_bool(one, "safety_active");
    }
    assert!(intervened, "close enough for the monitor to act");
    assert!(!get_bool(two, "human[2].present"));
    // Nobody at all: phi = -inf, distance = +inf, nothing to avoid.
    assert_eq!(set_bool(two, "human[1].present", false), FMI2_OK);
    assert_eq!(set_scene(two, &robot(30), &[NOBODY, NOBODY]), FMI2_OK);
    assert_eq!(do_step(two, 30), FMI2_OK, "{:?}", log.errors());
    let r = reals(two, &["phi".into(), "distance".into()]);
    assert_eq!(r, [f64::NEG_INFINITY, f64::INFINITY]);
    assert!(!get_bool(two, "safety_active") && !get_bool(two, "infeasible"));
    // SAFETY: the instances are live and not used afterwards.
    unsafe {
        fmi2FreeInstance(two);
        fmi2FreeInstance(one);
    }
}

#[test]
fn a_present_slot_with_nan_inputs_is_refused_at_the_step_naming_the_input() {
    let log = Log::default();
    let c = instantiate_with(Some(&log), "nan", &crate::guid(), FMI2_CO_SIMULATION);
    assert_eq!(set_int(c, "humans", 2), FMI2_OK);
    initialize(c);
    let robot = [-4.0, 0.0, 0.5, 0.0];
    assert_eq!(
        set_scene(c, &robot, &[walker(1.0, 2.0, 0.0, -0.5, 0), NOBODY]),
        FMI2_OK,
        "a person's NaN is accepted when set"
    );
    let (samples, agent) = (
        inst(c).model.samples,
        inst(c).model.agent.as_ref().unwrap().to_bytes(),
    );
    assert_eq!(do_step(c, 0), FMI2_ERROR);
    let msg = log.last_error();
    assert!(
        msg.contains("`human[2].x`") && msg.contains("NaN") && msg.contains("human[2].present"),
        "{msg}"
    );
    assert_eq!(inst(c).model.samples, samples, "nothing stepped");
    assert_eq!(inst(c).model.agent.as_ref().unwrap().to_bytes(), agent);
    // Slots beyond `humans` are not read at all.
    // SAFETY: `c` is NULL or live; the pointers are NULL or live locals of the counts given.
    unsafe { assert_eq!(fmi2Reset(c), FMI2_OK) };
    initialize(c);
    let last = format!("human[{FMU_MAX_HUMANS}].vy");
    assert_eq!(set_reals(c, &[&last], &[f64::NAN]), FMI2_OK);
    assert_eq!(
        set_scene(c, &robot, &[walker(1.0, 2.0, 0.0, -0.5, 0)]),
        FMI2_OK
    );
    assert_eq!(do_step(c, 0), FMI2_OK, "{:?}", log.errors());
    // A finite value out of range is still refused when set, in any slot; so is the robot's NaN.
    assert_eq!(set_reals(c, &[&last], &[2e6]), FMI2_ERROR);
    assert!(log
        .last_error()
        .contains(&format!("`{last}` must be within")));
    // SAFETY: `c` is NULL or live; the pointers are NULL or live locals of the counts given.
    unsafe { assert_eq!(fmi2Reset(c), FMI2_OK) };
    initialize(c);
    assert_eq!(set_reals(c, &["robot.x"], &[f64::NAN]), FMI2_ERROR);
    assert!(log.last_error().contains("`robot.x` must be finite"));
    // SAFETY: the instance is live and not used afterwards.
    unsafe { fmi2FreeInstance(c) };
}

#[test]
fn a_slot_taken_again_starts_from_the_prior() {
    let c = instantiate(None);
    assert_eq!(set_int(c, "humans", 2), FMI2_OK);
    initialize(c);
    let robot = |k: usize| [-6.0 + 0.05 * k as f64, 0.0, 0.5, 0.0];
    let a = |k| walker(3.0, 4.0, 0.0, -0.5, k);
    let b = |k| walker(-3.0, -4.0, 0.3, 0.4, k);
    for k in 0..30 {
        assert_eq!(set_scene(c, &robot(k), &[a(k), b(k)]), FMI2_OK);
        assert_eq!(do_step(c, k), FMI2_OK);
    }
    let learned = reals(c, &slot_outputs(2));
    // b leaves for one period; then c takes the slot.
    assert_eq!(set_bool(c, "human[2].present", false), FMI2_OK);
    assert_eq!(set_scene(c, &robot(30), &[a(30), NOBODY]), FMI2_OK);
    assert_eq!(do_step(c, 30), FMI2_OK);
    assert_eq!(set_bool(c, "human[2].present", true), FMI2_OK);
    // From then on slot 2 is exactly a fresh one-person instance's person 1.
    let fresh = instantiate(None);
    initialize(fresh);
    let newcomer = |k| walker(1.0, 3.0, 0.0, -0.8, k);
    for k in 31..50 {
        assert_eq!(set_scene(c, &robot(k), &[a(k), newcomer(k)]), FMI2_OK);
        assert_eq!(do_step(c, k), FMI2_OK);
        assert_eq!(set_scene(fresh, &robot(k), &[newcomer(k)]), FMI2_OK);
        assert_eq!(do_step(fresh, k - 31), FMI2_OK);
        assert_eq!(
            reals(c, &slot_outputs(2)),
            reals(fresh, &slot_outputs(1)),
            "{k}"
        );
        if k == 31 {
            let e = reals(
                c,
                &["prediction_error[2]".into(), "prediction_error[1]".into()],
            );
            assert!(e[0] == 0.0 && e[1] > 0.0, "no residual yet: {e:?}");
        }
    }
    assert_ne!(reals(c, &slot_outputs(2)), learned);
    // SAFETY: the instances are live and not used afterwards.
    unsafe {
        fmi2FreeInstance(c);
        fmi2FreeInstance(fresh);
    }
}

#[test]
fn presence_is_part_of_the_fmu_state() {
    let a = instantiate(None);
    assert_eq!(set_int(a, "humans", 2), FMI2_OK);
    initialize(a);
    let robot = |k: usize| [-5.0 + 0.05 * k as f64, 0.0, 0.5, 0.0];
    let p1 = |k| walker(1.0, 2.0, -0.2, -0.5, k);
    let p2 = |k| walker(2.0, -2.0, 0.0, 0.5, k);
    for k in 0..5 {
        assert_eq!(set_scene(a, &robot(k), &[p1(k), p2(k)]), FMI2_OK);
        assert_eq!(do_step(a, k), FMI2_OK);
    }
    assert_eq!(set_bool(a, "human[2].present", false), FMI2_OK);
    assert_eq!(set_scene(a, &robot(5), &[p1(5), NOBODY]), FMI2_OK);
    let (mut s, bytes) = save(a);
    let run = |c: Fmi2Component| -> Vec<Vec<f64>> {
        (5..12)
            .map(|k| {
                if k == 8 {
                    assert_eq!(set_bool(c, "human[2].present", true), FMI2_OK);
                }
                let second = if k < 8 { NOBODY } else { p2(k) };
                if k > 5 {
                    assert_eq!(set_scene(c, &robot(k), &[p1(k), second]), FMI2_OK);
                }
                assert_eq!(do_step(c, k), FMI2_OK);
                let mut out = reals(c, &slot_outputs(2));
                out.extend(reals(c, &["u.x".into(), "u.y".into()]));
                out
            })
            .collect()
    };
    let reference = run(a);
    assert!(reference[0].contains(&f64::INFINITY) && !reference[6].contains(&f64::INFINITY));
    // SAFETY: `a` is live and `s` one of its states.
    assert_eq!(unsafe { fmi2SetFMUstate(a, s) }, FMI2_OK);
    assert!(!get_bool(a, "human[2].present"), "the saved flag is back");
    assert_eq!(run(a), reference);
    // Serialized, into another instance.
    let b = instantiate(None);
    assert_eq!(restore(b, &bytes), FMI2_OK);
    assert!(!get_bool(b, "human[2].present") && get_bool(b, "human[1].present"));
    // No NaN among these outputs (an infinity equals itself).
    assert_eq!(run(b), reference);
    // SAFETY: the instances are live; nothing freed is used afterwards.
    unsafe {
        assert_eq!(fmi2FreeFMUstate(a, &mut s), FMI2_OK);
        fmi2FreeInstance(a);
        fmi2FreeInstance(b);
    }
}

/// A serialized state of the previous layout (version 5: 8 slots, no presence) is refused with
/// a message that says why.
#[test]
fn a_state_of_the_previous_layout_is_refused_clearly() {
    let log = Log::default();
    let c = instantiate_with(Some(&log), "old", &crate::guid(), FMI2_CO_SIMULATION);
    initialize(c);
    step(c, 0);
    let (mut s, mut bytes) = save(c);
    bytes[4..6].copy_from_slice(&5u16.to_le_bytes());
    let n = bytes.len() - 4;
    let crc = crc32fast::hash(&bytes[..n]);
    bytes[n..].copy_from_slice(&crc.to_le_bytes());
    assert_eq!(restore(c, &bytes), FMI2_ERROR);
    let msg = log.last_error();
    assert!(
        msg.contains("version 5") && msg.contains("8 person slots"),
        "{msg}"
    );
    // SAFETY: `c` is live and `s` one of its states; nothing freed is used afterwards.
    unsafe {
        assert_eq!(fmi2SetFMUstate(c, s), FMI2_OK, "usable after the refusal");
        assert_eq!(fmi2FreeFMUstate(c, &mut s), FMI2_OK);
        fmi2FreeInstance(c);
    }
}

#[test]
fn every_slot_has_its_variables_at_consecutive_value_references() {
    let n = FMU_MAX_HUMANS;
    assert_eq!(n, 32);
    let per_human = LAYOUT.per_human as u32;
    let stride = |f: &dyn Fn(usize) -> String, by: u32| {
        let first = vr(&f(1));
        for i in 1..=n {
            assert_eq!(vr(&f(i)), first + by * (i as u32 - 1), "{}", f(i));
        }
    };
    stride(&|i| format!("human[{i}].x"), 6);
    stride(&|i| format!("human_goal[{i}].y"), 6);
    stride(&|i| format!("human_id[{i}]"), 1);
    stride(&|i| format!("human[{i}].present"), 1);
    stride(&|i| format!("human_pred[{i}].vy"), per_human);
    stride(&|i| format!("human_pred_std[{i}].x"), per_human);
    stride(&|i| format!("distance[{i}]"), per_human);
    // Inside a slot: x, y, vx, vy, goal x, goal y one after the other.
    for (k, name) in slot_inputs(n).iter().enumerate() {
        assert_eq!(vr(name), vr(&format!("human[{n}].x")) + k as u32);
    }
    // Every output channel of every slot, nothing beyond.
    let channels = HUMAN_CHANNELS
        .iter()
        .filter(|c| c.shape != safehri::output::Shape::Matrix)
        .count();
    assert!(vr_of(&format!("human[{}].x", n + 1)).is_none());
    assert!(vr_of(&format!("distance[{}]", n + 1)).is_none());
    assert!(vr_of(&format!("human[{}].present", n + 1)).is_none());
    let last = slot_outputs(n);
    assert_eq!(last.len(), slot_outputs(1).len());
    assert!(last.len() >= channels && last.contains(&format!("distance[{n}]")));
    // The model description declares each presence input as a Boolean input starting true.
    let xml = crate::model_description::model_description_xml("2026-01-01T00:00:00Z");
    let at = xml
        .find(&format!("name=\"human[{n}].present\""))
        .expect("declared");
    let var = &xml[at..at + xml[at..].find("</ScalarVariable>").unwrap()];
    assert!(
        var.contains("causality=\"input\"")
            && var.contains("variability=\"discrete\"")
            && var.contains("<Boolean start=\"true\"/>"),
        "{var}"
    );
    assert_eq!(
        xml.matches("<ScalarVariable ").count(),
        VARIABLES.len(),
        "one per variable"
    );
}

/// The compute budget admits every crowd the FMU declares with the linear model at the
/// defaults; the network model at the defaults is refused beyond its budget, naming it.
#[test]
fn every_crowd_size_steps_with_the_linear_model_at_the_defaults() {
    let log = Log::default();
    for humans in 1..=FMU_MAX_HUMANS {
        let c = instantiate_with(Some(&log), "crowd", &crate::guid(), FMI2_CO_SIMULATION);
        assert_eq!(set_int(c, "humans", humans as i32), FMI2_OK);
        initialize(c);
        assert_eq!(get_int(c, "human_model"), 0, "linear by default");
        // People on a ring of radius 4 around the robot's path, walking inwards.
        let people: Vec<[f64; 6]> = (0..humans)
            .map(|p| {
                let a = p as f64 * std::f64::consts::TAU / humans as f64;
                [
                    4.0 * a.cos(),
                    4.0 * a.sin(),
                    -0.3 * a.cos(),
                    -0.3 * a.sin(),
                    0.0,
                    0.0,
                ]
            })
            .collect();
        for k in 0..3 {
            assert_eq!(set_scene(c, &[-1.0, 0.0, 0.3, 0.0], &people), FMI2_OK);
            assert_eq!(do_step(c, k), FMI2_OK, "{humans}: {:?}", log.errors());
        }
        let d = reals(c, &[format!("distance[{humans}]")])[0];
        assert!(d.is_finite() && d > 0.0, "{humans}: distance {d}");
        let (_, u) = get_reals(c, &["u.x", "u.y", "phi"]);
        assert!(u.iter().all(|x| x.is_finite()), "{humans}: {u:?}");
        // SAFETY: the instance is live and not used afterwards.
        unsafe { fmi2FreeInstance(c) };
    }
    // The network model at the defaults: refused at the largest crowd, naming the budget.
    let c = instantiate_with(Some(&log), "mlp", &crate::guid(), FMI2_CO_SIMULATION);
    assert_eq!(set_int(c, "humans", FMU_MAX_HUMANS as i32), FMI2_OK);
    assert_eq!(set_int(c, "human_model", 1), FMI2_OK);
    // SAFETY: `c` is NULL or live; the pointers are NULL or live locals of the counts given.
    unsafe {
        assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), FMI2_OK);
        assert_eq!(fmi2EnterInitializationMode(c), FMI2_OK);
        assert_eq!(fmi2ExitInitializationMode(c), FMI2_ERROR);
    }
    let msg = log.last_error();
    assert!(msg.contains("budget") && msg.contains("explore"), "{msg}");
    // ... and admitted with a smaller search (docs/fmu.md: grid = 2, samples <= 3, refine = 0).
    // SAFETY: `c` is NULL or live; the pointers are NULL or live locals of the counts given.
    unsafe { assert_eq!(fmi2Reset(c), FMI2_OK) };
    let text = "[explore]\ngrid = 2\nsamples = 3\nrefine = 0\n";
    assert_eq!(set_text(c, text), FMI2_OK, "{:?}", log.errors());
    assert_eq!(set_int(c, "humans", FMU_MAX_HUMANS as i32), FMI2_OK);
    assert_eq!(set_int(c, "human_model", 1), FMI2_OK);
    initialize(c);
    // SAFETY: the instance is live and not used afterwards.
    unsafe { fmi2FreeInstance(c) };
}

/// The field report through the FMU: two people; slot 2 is parked 1000 m away at t = 3 s (what
/// a tracker without presence flags does) and taken by a new person at t = 5 s, the robot in
/// closed loop. The monitor is feasible in every period from t = 6 s on; with the jump check
/// off (`estimator.jump_distance = 0`) the same replay is not, or keeps the margin inflated,
/// so the check is what the test measures. With the presence flag instead of the parking
/// spot, the same holds.
#[test]
fn one_jump_in_one_track_does_not_disable_the_monitor() {
    let replay = |config: &str, use_presence: bool| {
        let log = Log::default();
        let c = instantiate_with(Some(&log), "field", &crate::guid(), FMI2_CO_SIMULATION);
        assert_eq!(set_text(c, config), FMI2_OK, "{:?}", log.errors());
        assert_eq!(set_int(c, "humans", 2), FMI2_OK);
        initialize(c);
        let dynamics = DoubleIntegrator::<2, 4>::new(0.1);
        let mut robot = safehri::nalgebra::Vector4::new(-6.0, 0.0, 0.0, 0.0);
        let mut a = [4.0, 5.0, 0.0, -0.6, 4.0, -6.0];
        let mut b = [-2.0, -5.0, 0.2, 0.5, 0.0, 5.0];
        let (mut infeasible_late, mut phi_late) = (0, f64::NEG_INFINITY);
        for k in 0..150 {
            if k == 30 {
                if use_presence {
                    assert_eq!(set_bool(c, "human[2].present", false), FMI2_OK);
                    b = NOBODY;
                } else {
                    b[..4].copy_from_slice(&[1000.0, 1000.0, 0.0, 0.0]);
                }
            }
            if k == 50 {
                // The new person appears 3.5 m ahead of the robot, walking across.
                b = [
                    robot[0] + 3.0,
                    robot[1] - 2.0,
                    0.0,
                    0.9,
                    robot[0] + 3.0,
                    6.0,
                ];
                assert_eq!(set_bool(c, "human[2].present", true), FMI2_OK);
            }
            let r = [robot[0], robot[1], robot[2], robot[3]];
            assert_eq!(set_scene(c, &r, &[a, b]), FMI2_OK);
            assert_eq!(do_step(c, k), FMI2_OK, "{:?}", log.errors());
            if k >= 60 {
                infeasible_late += get_bool(c, "infeasible") as usize;
                phi_late = phi_late.max(reals(c, &["phi[2]".into()])[0]);
            }
            let (_, u) = get_reals(c, &["u.x", "u.y"]);
            robot = dynamics.step(&robot, &safehri::nalgebra::Vector2::new(u[0], u[1]));
            for p in [&mut a, &mut b] {
                if p[0].is_finite() && p[0] < 999.0 {
                    p[0] += 0.1 * p[2];
                    p[1] += 0.1 * p[3];
                }
            }
        }
        // SAFETY: the instance is live and not used afterwards.
        unsafe { fmi2FreeInstance(c) };
        (infeasible_late, phi_late)
    };
    let (infeasible, phi) = replay("", false);
    assert_eq!(infeasible, 0, "feasible in every period from t = 6 s on");
    let (infeasible_off, phi_off) = replay("[estimator]\njump_distance = 0.0\n", false);
    assert!(
        infeasible_off > 10 || phi_off > phi + 100.0,
        "without the jump check the margin stays inflated: phi {phi_off} vs {phi}, \
         infeasible {infeasible_off}"
    );
    let (infeasible, _) = replay("[estimator]\njump_distance = 0.0\n", true);
    assert_eq!(
        infeasible, 0,
        "marked absent, the slot restarts without the jump check"
    );
}
