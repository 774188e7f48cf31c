//! FMU states: get/set/serialize round trips and refused bytes.

use super::*;
use crate::ffi::*;
use crate::types::*;
use safehri_fmu::mode::Mode;
use std::ptr;

#[test]
fn state_get_set_and_serialize_continue_bit_identically() {
    let a = instantiate(None);
    assert_eq!(set_int(a, "strategy", 1), FMI2_OK);
    initialize(a);
    run_steps(a, 0, 5);
    let mut s: Fmi2FmuState = ptr::null_mut();
    let mut bytes = Vec::new();
    // SAFETY: `c` is NULL or live; the pointers are NULL or live locals of the counts given.
    unsafe {
        assert_eq!(fmi2GetFMUstate(a, &mut s), FMI2_OK);
        let mut size = 0usize;
        assert_eq!(fmi2SerializedFMUstateSize(a, s, &mut size), FMI2_OK);
        bytes.resize(size, 0u8);
        assert_eq!(
            fmi2SerializeFMUstate(a, s, bytes.as_mut_ptr() as *mut Fmi2Byte, size),
            FMI2_OK
        );
    }
    let reference = run_steps(a, 5, 10);
    // The in-memory state, in the same instance.
    // SAFETY: `c` is NULL or live; the pointers are NULL or live locals of the counts given.
    unsafe { assert_eq!(fmi2SetFMUstate(a, s), FMI2_OK) };
    assert_eq!(run_steps(a, 5, 10), reference);
    // The serialized bytes, in a fresh instance (mode and time come with them).
    let b = instantiate(None);
    let mut t: Fmi2FmuState = ptr::null_mut();
    // SAFETY: `c` is NULL or live; the pointers are NULL or live locals of the counts given.
    unsafe {
        assert_eq!(
            fmi2DeSerializeFMUstate(b, bytes.as_ptr() as *const Fmi2Byte, bytes.len(), &mut t),
            FMI2_OK
        );
        assert_eq!(fmi2SetFMUstate(b, t), FMI2_OK);
    }
    assert_eq!(inst(b).model.mode, Mode::Stepping);
    assert!((inst(b).model.time - 0.5).abs() < 1e-12);
    assert_eq!(get_int(b, "strategy"), 1);
    assert_eq!(run_steps(b, 5, 10), reference);
    // Corrupt, truncated and foreign bytes are refused.
    let mut broken = bytes.clone();
    broken[4] = 99;
    let mut u: Fmi2FmuState = ptr::null_mut();
    // SAFETY: `c` is NULL or live; the pointers are NULL or live locals of the counts given.
    // Nothing freed is used afterwards.
    unsafe {
        assert_eq!(
            fmi2DeSerializeFMUstate(b, broken.as_ptr() as *const Fmi2Byte, broken.len(), &mut u),
            FMI2_ERROR
        );
        assert_eq!(fmi2Reset(b), FMI2_OK);
        assert_eq!(
            fmi2DeSerializeFMUstate(
                b,
                bytes.as_ptr() as *const Fmi2Byte,
                bytes.len() - 3,
                &mut u
            ),
            FMI2_ERROR
        );
        assert!(u.is_null());
        assert_eq!(fmi2Reset(b), FMI2_OK);
        let mut too_small = [0 as Fmi2Byte; 8];
        assert_eq!(
            fmi2SerializeFMUstate(a, s, too_small.as_mut_ptr(), 8),
            FMI2_ERROR
        );
        assert_eq!(fmi2Reset(a), FMI2_OK);
        assert_eq!(fmi2FreeFMUstate(a, &mut s), FMI2_OK);
        assert_eq!(fmi2FreeFMUstate(b, &mut t), FMI2_OK);
        fmi2FreeInstance(a);
        fmi2FreeInstance(b);
    }
}

/// A directory with the FMU's resources (the built-in weights as resources/mlp_weights.json)
/// and its file URI.
fn resources_dir() -> (tempfile::TempDir, String) {
    let dir = tempfile::Builder::new()
        .prefix("safehri resources ")
        .tempdir()
        .unwrap();
    std::fs::write(
        dir.path().join(safehri_fmu::instance::WEIGHTS_FILE),
        safehri::estimate::network::DEFAULT_WEIGHTS_JSON,
    )
    .unwrap();
    let uri = format!("file://{}", dir.path().display()).replace(' ', "%20");
    (dir, uri)
}

#[test]
fn network_model_state_round_trips_into_the_same_and_a_second_instance() {
    let (dir, uri) = resources_dir();
    let log = Log::default();
    let a = instantiate_at(
        Some(&log),
        "nn-a",
        &crate::guid(),
        FMI2_CO_SIMULATION,
        Some(&uri),
    );
    assert_eq!(set_int(a, "human_model", 1), FMI2_OK);
    assert_eq!(set_int(a, "strategy", 1), FMI2_OK);
    initialize(a);
    assert!(matches!(
        inst(a).model.agent.as_ref().unwrap(),
        safehri::any_agent::AnyAgent::PlanarMlp(_)
    ));
    run_steps(a, 0, 5);
    let (mut s, bytes) = save(a);
    // No absolute path in the state: the weights were read at initialization.
    let path = dir.path().to_string_lossy().into_owned();
    assert!(
        !bytes.windows(path.len()).any(|w| w == path.as_bytes()),
        "the serialized state holds the resource path"
    );
    assert!(!bytes.windows(16).any(|w| w == b"mlp_weights.json"));
    let reference = run_steps(a, 5, 10);
    // Restored into the same instance, from the in-memory state and from the bytes.
    // SAFETY: `c` is NULL or live; the pointers are NULL or live locals of the counts given.
    unsafe { assert_eq!(fmi2SetFMUstate(a, s), FMI2_OK) };
    assert_eq!(run_steps(a, 5, 10), reference);
    assert_eq!(restore(a, &bytes), FMI2_OK, "{:?}", log.errors());
    assert_eq!(run_steps(a, 5, 10), reference);
    // Into a second instance whose resources are elsewhere (here: none at all).
    let b = instantiate_at(Some(&log), "nn-b", &crate::guid(), FMI2_CO_SIMULATION, None);
    assert_eq!(restore(b, &bytes), FMI2_OK, "{:?}", log.errors());
    assert_eq!(get_int(b, "human_model"), 1);
    assert_eq!(get_int(b, "strategy"), 1);
    assert_eq!(run_steps(b, 5, 10), reference);
    assert!(log.errors().is_empty(), "{:?}", log.errors());
    // SAFETY: `c` is NULL or live; the pointers are NULL or live locals of the counts given.
    // Nothing freed is used afterwards.
    unsafe {
        assert_eq!(fmi2FreeFMUstate(a, &mut s), FMI2_OK);
        fmi2FreeInstance(a);
        fmi2FreeInstance(b);
    }
}

#[test]
fn network_weights_are_read_from_the_resources() {
    let (dir, uri) = resources_dir();
    std::fs::write(
        dir.path().join(safehri_fmu::instance::WEIGHTS_FILE),
        "{\"format\": 1",
    )
    .unwrap();
    let log = Log::default();
    let c = instantiate_at(
        Some(&log),
        "nn",
        &crate::guid(),
        FMI2_CO_SIMULATION,
        Some(&uri),
    );
    assert_eq!(set_int(c, "human_model", 1), FMI2_OK);
    // SAFETY: `c` is NULL or live; the pointers are NULL or live locals of the counts given.
    unsafe {
        assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), FMI2_OK);
        assert_eq!(fmi2EnterInitializationMode(c), FMI2_OK);
        assert_eq!(fmi2ExitInitializationMode(c), FMI2_ERROR);
    }
    let msg = log.last_error();
    assert!(
        msg.contains("resources/mlp_weights.json") && msg.contains("truncated"),
        "{msg}"
    );
    // SAFETY: the instance is live and not used afterwards.
    unsafe { fmi2FreeInstance(c) };
}

/// Every single-bit flip of a serialized FMU state (one person, two people, the
/// network model) is refused by the closing CRC-32, and a refused state leaves the instance
/// as it was. Re-checksummed (what the checksum alone would not catch), some flips decode:
/// those restore an instance whose next step is OK with finite outputs, or refuse cleanly.
#[test]
fn every_bit_flip_of_a_serialized_state_is_refused() {
    let (_dir, uri) = resources_dir();
    for (name, humans, model, stride) in [
        ("one person", 1, 0, 1),
        ("two people", 2, 0, 1),
        ("network", 1, 1, 13),
    ] {
        let log = Log::default();
        let a = instantiate_at(
            Some(&log),
            name,
            &crate::guid(),
            FMI2_CO_SIMULATION,
            Some(&uri),
        );
        assert_eq!(set_int(a, "humans", humans), FMI2_OK);
        assert_eq!(set_int(a, "human_model", model), FMI2_OK);
        assert_eq!(set_int(a, "strategy", 1), FMI2_OK);
        initialize(a);
        run_steps(a, 0, 4);
        let (mut s, bytes) = save(a);
        // What a refused state must leave alone: the agent and the times (the mode goes to
        // Error, as FMI 2.0 has it after fmi2Error, from which fmi2SetFMUstate recovers).
        let snapshot = |c| {
            let m = &inst(c).model;
            (
                m.agent.as_ref().map(|g| g.to_bytes()),
                m.time,
                m.samples,
                m.inputs.clone(),
            )
        };
        let before = snapshot(a);
        let mut flipped = bytes.clone();
        let mut tried = 0;
        for bit in (0..bytes.len() * 8).step_by(stride) {
            flipped[bit / 8] ^= 1 << (bit % 8);
            assert!(
                inst(a).deserialize(&flipped).is_err(),
                "{name}: bit {bit} accepted"
            );
            flipped[bit / 8] ^= 1 << (bit % 8);
            tried += 1;
        }
        assert!(tried > 1000);
        flipped[bytes.len() / 2] ^= 1;
        assert_eq!(restore(a, &flipped), FMI2_ERROR);
        assert!(
            log.last_error().contains("checksum"),
            "{}",
            log.last_error()
        );
        assert!(
            snapshot(a) == before,
            "{name}: a refused state changed the instance"
        );
        // SAFETY: `c` is NULL or live; the pointers are NULL or live locals of the counts given.
        let back = |c| unsafe { fmi2SetFMUstate(c, s) };
        assert_eq!(back(a), FMI2_OK, "{name}: recovers from the refusal");
        // Without the checksum's protection (re-checksummed flips past the header).
        let head = 6 + crate::guid().len();
        let step_by = stride.max(bytes.len() * 8 / 3000);
        let mut accepted = 0;
        for bit in (head * 8..(bytes.len() - 4) * 8).step_by(step_by) {
            let mut forged = bytes.clone();
            forged[bit / 8] ^= 1 << (bit % 8);
            let n = forged.len() - 4;
            let crc = crc32fast::hash(&forged[..n]);
            forged[n..].copy_from_slice(&crc.to_le_bytes());
            if restore(a, &forged) != FMI2_OK {
                assert_eq!(back(a), FMI2_OK);
                continue;
            }
            accepted += 1;
            // The next step is OK and finite, or an error that leaves the instance usable.
            let _ = set_reals(a, &STATE_INPUTS, &scene(4));
            let t = inst(a).model.time;
            // SAFETY: `c` is NULL or live; the pointers are NULL or live locals of the counts
            // given.
            if unsafe { fmi2DoStep(a, t, 0.1, 1) } == FMI2_OK {
                let (st, out) = get_reals(a, &REAL_OUTPUTS);
                assert_eq!(st, FMI2_OK);
                let objective = REAL_OUTPUTS.iter().position(|n| n.contains("objective"));
                // A flipped presence flag: nobody is guarded, phi = -inf and distance = +inf.
                let nobody = !inst(a).model.present[0];
                for (i, v) in out.iter().enumerate() {
                    let sentinel = Some(i) == objective
                        || REAL_OUTPUTS[i].contains("backstop")
                        || (nobody && ["phi", "distance"].contains(&REAL_OUTPUTS[i]));
                    assert!(
                        v.is_finite() || sentinel,
                        "{name}: bit {bit}: output {} = {v}",
                        REAL_OUTPUTS[i]
                    );
                }
            }
            assert_eq!(back(a), FMI2_OK, "{name}: {:?}", log.errors());
        }
        assert!(accepted > 0, "{name}: re-checksummed, some flips decode");
        // SAFETY: `c` is NULL or live; the pointers are NULL or live locals of the counts given.
        // Nothing freed is used afterwards.
        unsafe {
            assert_eq!(fmi2FreeFMUstate(a, &mut s), FMI2_OK);
            fmi2FreeInstance(a);
        }
    }
}

/// A FIFO or a directory where the weights resource should be is refused at once, naming the
/// resource (it used to be skipped for the built-in weights; read, a FIFO would block).
#[test]
fn a_weights_resource_that_is_not_a_regular_file_is_refused_quickly() {
    let (dir, uri) = resources_dir();
    let path = dir.path().join(safehri_fmu::instance::WEIGHTS_FILE);
    std::fs::remove_file(&path).unwrap();
    let made = std::process::Command::new("mkfifo").arg(&path).status();
    assert!(made.is_ok_and(|s| s.success()), "mkfifo failed");
    let log = Log::default();
    let c = instantiate_at(
        Some(&log),
        "fifo",
        &crate::guid(),
        FMI2_CO_SIMULATION,
        Some(&uri),
    );
    assert_eq!(set_int(c, "human_model", 1), FMI2_OK);
    let start = std::time::Instant::now();
    // SAFETY: `c` is NULL or live; the pointers are NULL or live locals of the counts given.
    unsafe {
        assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), FMI2_OK);
        assert_eq!(fmi2EnterInitializationMode(c), FMI2_OK);
        assert_eq!(fmi2ExitInitializationMode(c), FMI2_ERROR);
    }
    assert!(start.elapsed() < std::time::Duration::from_secs(5));
    let msg = log.last_error();
    assert!(
        msg.contains("resources/mlp_weights.json") && msg.contains("not a regular file"),
        "{msg}"
    );
    // SAFETY: the instance is live and not used afterwards.
    unsafe { fmi2FreeInstance(c) };
}
