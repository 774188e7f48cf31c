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
