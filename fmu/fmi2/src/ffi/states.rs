//! FMU states: get, set, free, serialize, deserialize.
#![allow(non_snake_case, clippy::missing_safety_doc)]

use super::{out_ptr, run, slice, slice_mut};
use crate::calls::Call;
use crate::types::*;
use safehri_fmu::snapshot::handles;

/// fmi2GetFMUstate: a new state, or the given one overwritten.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetFMUstate(c: Fmi2Component, state: *mut Fmi2FmuState) -> Fmi2Status {
    // SAFETY: `c` is NULL or a live fmi2Component (the FMI 2.0 contract, see the `ffi` module's #
    // Safety); `state` is NULL (refused) or points to an fmi2FMUstate that is NULL or one of this
    // FMU's states (`saved` checks the tag).
    unsafe {
        run(c, Call::GetFmuState, |inst| {
            handles::get(inst, out_ptr(state, "FMUstate")?)?;
            Ok(FMI2_OK)
        })
    }
}

/// fmi2SetFMUstate: also leaves the Error state.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetFMUstate(c: Fmi2Component, state: Fmi2FmuState) -> Fmi2Status {
    // SAFETY: `c` is NULL or a live fmi2Component (the FMI 2.0 contract, see the `ffi` module's #
    // Safety); `state` is NULL or a state of this FMU (`saved` checks NULL and the tag).
    unsafe {
        run(c, Call::SetFmuState, |inst| {
            handles::set(inst, state)?;
            Ok(FMI2_OK)
        })
    }
}

/// fmi2FreeFMUstate: frees *state and sets it to NULL (NULL is a no-op).
#[no_mangle]
pub unsafe extern "C" fn fmi2FreeFMUstate(
    c: Fmi2Component,
    state: *mut Fmi2FmuState,
) -> Fmi2Status {
    // SAFETY: `c` is NULL or a live fmi2Component (the FMI 2.0 contract, see the `ffi` module's #
    // Safety); `state` is NULL (refused) or points to an fmi2FMUstate that is NULL or a state of
    // this FMU, allocated by fmi2GetFMUstate/fmi2DeSerializeFMUstate (a Box) and not freed yet.
    unsafe {
        run(c, Call::FreeFmuState, |_| {
            handles::free(out_ptr(state, "FMUstate")?)?;
            Ok(FMI2_OK)
        })
    }
}

/// fmi2SerializedFMUstateSize.
#[no_mangle]
pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
    c: Fmi2Component,
    state: Fmi2FmuState,
    size: *mut usize,
) -> Fmi2Status {
    // SAFETY: `c` is NULL or a live fmi2Component (the FMI 2.0 contract, see the `ffi` module's #
    // Safety); `state` is a state of this FMU (`saved` checks NULL and the tag); `size` is NULL
    // (refused) or valid for writes.
    unsafe {
        run(c, Call::SerializedFmuStateSize, |inst| {
            *out_ptr(size, "size")? = handles::serialized(inst, state)?.len();
            Ok(FMI2_OK)
        })
    }
}

/// fmi2SerializeFMUstate: versioned bytes, no pointers (mode and time included).
#[no_mangle]
pub unsafe extern "C" fn fmi2SerializeFMUstate(
    c: Fmi2Component,
    state: Fmi2FmuState,
    serialized: *mut Fmi2Byte,
    size: usize,
) -> Fmi2Status {
    // SAFETY: `c` is NULL or a live fmi2Component (the FMI 2.0 contract, see the `ffi` module's #
    // Safety); `state` is a state of this FMU (`saved` checks NULL and the tag); `serialized` holds
    // `size` bytes (only the first `bytes.len() <= size` are written).
    unsafe {
        run(c, Call::SerializeFmuState, |inst| {
            let bytes = handles::serialized(inst, state)?;
            if size < bytes.len() {
                return Err(format!(
                    "buffer of {size} bytes is too small for {} (see fmi2SerializedFMUstateSize)",
                    bytes.len()
                ));
            }
            let out = slice_mut(serialized as *mut u8, bytes.len(), "serializedState")?;
            out.copy_from_slice(&bytes);
            Ok(FMI2_OK)
        })
    }
}

/// fmi2DeSerializeFMUstate.
#[no_mangle]
pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
    c: Fmi2Component,
    serialized: *const Fmi2Byte,
    size: usize,
    state: *mut Fmi2FmuState,
) -> Fmi2Status {
    // SAFETY: `c` is NULL or a live fmi2Component (the FMI 2.0 contract, see the `ffi` module's #
    // Safety); `serialized` holds `size` bytes; `state` is NULL (refused) or points to an
    // fmi2FMUstate that is NULL or a state of this FMU.
    unsafe {
        run(c, Call::DeSerializeFmuState, |inst| {
            let bytes = slice(serialized as *const u8, size, "serializedState")?;
            handles::deserialize(inst, bytes, out_ptr(state, "FMUstate")?)?;
            Ok(FMI2_OK)
        })
    }
}
