//! FMU states: get/set/serialize round trips and refused bytes.

use super::*;
use crate::ffi::*;
use crate::state_machine::Mode;
use crate::types::*;
use std::ptr;

#[test]
fn state_get_set_and_serialize_continue_bit_identically() {
    let a = instantiate(None);
    assert_eq!(set_int(a, "strategy", 1), FMI2_OK);
    initialize(a);
    run_steps(a, 0, 5);
    let mut s: Fmi2FmuState = ptr::null_mut();
    let mut bytes = Vec::new();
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
    unsafe { assert_eq!(fmi2SetFMUstate(a, s), FMI2_OK) };
    assert_eq!(run_steps(a, 5, 10), reference);
    // The serialized bytes, in a fresh instance (mode and time come with them).
    let b = instantiate(None);
    let mut t: Fmi2FmuState = ptr::null_mut();
    unsafe {
        assert_eq!(
            fmi2DeSerializeFMUstate(b, bytes.as_ptr() as *const Fmi2Byte, bytes.len(), &mut t),
            FMI2_OK
        );
        assert_eq!(fmi2SetFMUstate(b, t), FMI2_OK);
    }
    assert_eq!(inst(b).model.mode, Mode::StepComplete);
    assert!((inst(b).model.time - 0.5).abs() < 1e-12);
    assert_eq!(get_int(b, "strategy"), 1);
    assert_eq!(run_steps(b, 5, 10), reference);
    // Corrupt, truncated and foreign bytes are refused.
    let mut broken = bytes.clone();
    broken[4] = 99;
    let mut u: Fmi2FmuState = ptr::null_mut();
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
        dir.path().join(crate::instance::WEIGHTS_FILE),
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
        dir.path().join(crate::instance::WEIGHTS_FILE),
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
    unsafe { fmi2FreeInstance(c) };
}
