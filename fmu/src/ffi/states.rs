//! FMU states: get, set, free, serialize, deserialize.
#![allow(non_snake_case, clippy::missing_safety_doc)]

use super::{out_ptr, run, slice, slice_mut};
use crate::snapshot::{SavedState, SAVED_TAG};
use crate::state_machine::Call;
use crate::types::*;
use std::ptr;

/// The saved state behind `s`, or an error for NULL or a pointer that is not a state of this
/// FMU (its tag is checked).
///
/// # Safety
/// `s` is NULL or an fmi2FMUstate of this FMU not yet freed, not used elsewhere during `'a`.
unsafe fn saved<'a>(s: Fmi2FmuState) -> Result<&'a mut SavedState, String> {
    let p = s as *mut SavedState;
    // SAFETY: `p` is not NULL (checked first) and, by the contract, points to a live state.
    if p.is_null() || unsafe { (*p).tag } != SAVED_TAG {
        Err("FMUstate is NULL or not a state of this FMU".into())
    } else {
        // SAFETY: as above, and the tag says it is one of ours; the caller gives exclusive use.
        Ok(unsafe { &mut *p })
    }
}

/// fmi2GetFMUstate: a new state, or the given one overwritten.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetFMUstate(c: Fmi2Component, state: *mut Fmi2FmuState) -> Fmi2Status {
    // SAFETY: `c` is NULL or a live fmi2Component (the FMI 2.0 contract, see the `ffi` module's #
    // Safety); `state` is NULL (refused) or points to an fmi2FMUstate that is NULL or one of this
    // FMU's states (`saved` checks the tag).
    unsafe {
        run(c, Call::GetFmuState, |inst| {
            let slot = out_ptr(state, "FMUstate")?;
            if slot.is_null() {
                let s = Box::new(SavedState::of(&inst.model));
                *slot = Box::into_raw(s) as Fmi2FmuState;
            } else {
                saved(*slot)?.model = inst.model.clone();
            }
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
            inst.model = saved(state)?.model.clone();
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
            let slot = out_ptr(state, "FMUstate")?;
            if slot.is_null() {
                return Ok(FMI2_OK);
            }
            let s = saved(*slot)?;
            s.tag = 0;
            drop(Box::from_raw(s as *mut SavedState));
            *slot = ptr::null_mut();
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
            let s = saved(state)?;
            *out_ptr(size, "size")? = inst.serialize(s).len();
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
            let bytes = inst.serialize(saved(state)?);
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
            let slot = out_ptr(state, "FMUstate")?;
            let restored = inst.deserialize(bytes)?;
            if slot.is_null() {
                *slot = Box::into_raw(Box::new(restored)) as Fmi2FmuState;
            } else {
                *saved(*slot)? = restored;
            }
            Ok(FMI2_OK)
        })
    }
}
