//! At the C ABI: values beyond the limits are refused and change nothing, corrupted
//! state bytes are refused, non-UTF-8 names are invalid arguments (as the header says).

use safehri::capi::*;
use std::ffi::CStr;
use std::ptr;
use SafeHriStatus::*;

fn last_error() -> String {
    unsafe { CStr::from_ptr(safehri_last_error()) }
        .to_string_lossy()
        .into_owned()
}

fn new_agent() -> *mut SafeHriAgent {
    let (mut cfg, mut agent) = (ptr::null_mut(), ptr::null_mut());
    unsafe {
        assert_eq!(safehri_config_new_default(&mut cfg), SAFEHRI_STATUS_OK);
        assert_eq!(safehri_agent_new(cfg, &mut agent), SAFEHRI_STATUS_OK);
        safehri_config_free(cfg);
    }
    agent
}

fn save(agent: *const SafeHriAgent) -> Vec<u8> {
    let mut len = 0;
    unsafe {
        assert_eq!(safehri_agent_state_size(agent, &mut len), SAFEHRI_STATUS_OK);
        let mut buf = vec![0u8; len];
        assert_eq!(
            safehri_agent_save(agent, buf.as_mut_ptr(), len, &mut len),
            SAFEHRI_STATUS_OK
        );
        buf
    }
}

fn step(agent: *mut SafeHriAgent) -> (SafeHriStatus, SafeHriOutput) {
    let robot = [-3.0, 0.2, 0.5, 0.0];
    let goal = [4.0, 0.0];
    let human = [1.0, 0.5, 0.0, 0.2, -4.0, 3.0];
    let obs = SafeHriObservation {
        robot: robot.as_ptr(),
        robot_len: 4,
        robot_goal: goal.as_ptr(),
        robot_goal_len: 2,
        humans: human.as_ptr(),
        humans_len: 6,
        external_reference: ptr::null(),
        external_reference_len: 0,
    };
    // SAFETY: plain old data; all-zero bytes are a valid value.
    let mut out: SafeHriOutput = unsafe { std::mem::zeroed() };
    let s = unsafe { safehri_agent_step(agent, &obs, &mut out) };
    (s, out)
}

/// The reproductions: theta = 1e155 and Sigma_theta x 1e300 used to be accepted and
/// give infinite outputs with status OK.
#[test]
fn huge_theta_and_sigma_theta_are_refused_and_change_nothing() {
    let agent = new_agent();
    assert_eq!(step(agent).0, SAFEHRI_STATUS_OK);
    let mut dims: SafeHriDims = unsafe { std::mem::zeroed() };
    unsafe { assert_eq!(safehri_agent_dims(agent, &mut dims), SAFEHRI_STATUS_OK) };
    let before = save(agent);
    let n = dims.theta_rows * dims.theta_cols;
    for huge in [1e155, 1.7e308] {
        let theta = vec![huge; n];
        let s = unsafe { safehri_agent_set_theta(agent, 0, theta.as_ptr(), n) };
        assert_eq!(s, SAFEHRI_STATUS_INVALID_INPUT);
        assert!(last_error().contains("within"), "{}", last_error());
    }
    let mut sigma = vec![0.0; dims.sigma_theta_len];
    unsafe {
        assert_eq!(
            safehri_agent_get_sigma_theta(agent, 0, sigma.as_mut_ptr(), sigma.len()),
            SAFEHRI_STATUS_OK
        );
    }
    sigma.iter_mut().for_each(|v| *v *= 1e300);
    let s = unsafe { safehri_agent_set_sigma_theta(agent, 0, sigma.as_ptr(), sigma.len()) };
    assert_eq!(s, SAFEHRI_STATUS_INVALID_INPUT);
    assert_eq!(save(agent), before, "a refused value changed the agent");
    let (s, out) = step(agent);
    assert_eq!(s, SAFEHRI_STATUS_OK);
    assert!(out.prediction_error.is_finite() && out.theta_uncertainty.is_finite());
    unsafe { safehri_agent_free(agent) };
}

#[test]
fn corrupted_state_bytes_are_refused_and_change_nothing() {
    let agent = new_agent();
    assert_eq!(step(agent).0, SAFEHRI_STATUS_OK);
    let bytes = save(agent);
    let mut flipped = bytes.clone();
    flipped[bytes.len() / 3] ^= 0x10;
    let target = new_agent();
    let before = save(target);
    let s = unsafe { safehri_agent_restore(target, flipped.as_ptr(), flipped.len()) };
    assert_eq!(s, SAFEHRI_STATUS_STATE);
    assert!(last_error().contains("checksum"), "{}", last_error());
    assert_eq!(save(target), before);
    let mut out = ptr::null_mut();
    let s = unsafe { safehri_agent_new_from_state(flipped.as_ptr(), flipped.len(), &mut out) };
    assert_eq!(s, SAFEHRI_STATUS_STATE);
    assert!(out.is_null());
    unsafe {
        assert_eq!(
            safehri_agent_restore(target, bytes.as_ptr(), bytes.len()),
            SAFEHRI_STATUS_OK
        );
        safehri_agent_free(agent);
        safehri_agent_free(target);
    }
}

/// The header documents SAFEHRI_STATUS_INVALID_ARGUMENT for a path that names no field; a
/// path that is not UTF-8 names none (it used to be SAFEHRI_STATUS_PARSE).
#[test]
fn non_utf8_names_are_invalid_arguments() {
    let bad = b"d\xffmin\0";
    let mut cfg = ptr::null_mut();
    let mut v = 0.0;
    unsafe {
        assert_eq!(safehri_config_new_default(&mut cfg), SAFEHRI_STATUS_OK);
        let path = bad.as_ptr().cast();
        assert_eq!(
            safehri_config_get_number(cfg, path, &mut v),
            SAFEHRI_STATUS_INVALID_ARGUMENT
        );
        assert_eq!(
            safehri_config_set_number(cfg, path, 1.0),
            SAFEHRI_STATUS_INVALID_ARGUMENT
        );
        assert!(last_error().contains("UTF-8"));
        // Config *text* that is not UTF-8 stays a parse error.
        let mut out = ptr::null_mut();
        assert_eq!(
            safehri_config_from_toml(bad.as_ptr().cast(), &mut out),
            SAFEHRI_STATUS_PARSE
        );
        safehri_config_free(cfg);
        let agent = new_agent();
        assert_eq!(step(agent).0, SAFEHRI_STATUS_OK);
        assert_eq!(
            safehri_output_value(agent, bad.as_ptr().cast(), SAFEHRI_ALL_HUMANS, 0, &mut v),
            SAFEHRI_STATUS_INVALID_ARGUMENT
        );
        safehri_agent_free(agent);
    }
    let name = unsafe { CStr::from_ptr(safehri_status_name(8)) };
    assert_eq!(name.to_str().unwrap(), "SAFEHRI_STATUS_NUMERICAL");
}
