//! FMU states: get, set, free, serialize, deserialize (the neutral `snapshot::handles`).
#![allow(non_snake_case, clippy::missing_safety_doc)]

use super::{out_ptr, run, slice, slice_mut};
use crate::calls::Call;
use crate::types::*;
use safehri_fmu::snapshot::handles;

/// fmi3GetFMUState: a new state, or the given one overwritten.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetFMUState(
    instance: Fmi3Instance,
    state: *mut Fmi3FmuState,
) -> Fmi3Status {
    // SAFETY: the FMI 3.0 contract; `state` is NULL (refused) or points to an fmi3FMUState
    // that is NULL or one of this FMU's states (the tag is checked).
    unsafe {
        run(instance, Call::GetFmuState, "fmi3GetFMUState", |inst| {
            handles::get(inst, out_ptr(state, "FMUState")?)?;
            Ok(FMI3_OK)
        })
    }
}

/// fmi3SetFMUState: also leaves the Error state.
#[no_mangle]
pub unsafe extern "C" fn fmi3SetFMUState(
    instance: Fmi3Instance,
    state: Fmi3FmuState,
) -> Fmi3Status {
    // SAFETY: the FMI 3.0 contract; `state` is NULL or a state of this FMU (checked).
    unsafe {
        run(instance, Call::SetFmuState, "fmi3SetFMUState", |inst| {
            handles::set(inst, state)?;
            Ok(FMI3_OK)
        })
    }
}

/// fmi3FreeFMUState: frees *state and sets it to NULL (NULL is a no-op).
#[no_mangle]
pub unsafe extern "C" fn fmi3FreeFMUState(
    instance: Fmi3Instance,
    state: *mut Fmi3FmuState,
) -> Fmi3Status {
    // SAFETY: the FMI 3.0 contract; `state` points to NULL or a state of this FMU not freed.
    unsafe {
        run(instance, Call::FreeFmuState, "fmi3FreeFMUState", |_| {
            handles::free(out_ptr(state, "FMUState")?)?;
            Ok(FMI3_OK)
        })
    }
}

/// fmi3SerializedFMUStateSize.
#[no_mangle]
pub unsafe extern "C" fn fmi3SerializedFMUStateSize(
    instance: Fmi3Instance,
    state: Fmi3FmuState,
    size: *mut usize,
) -> Fmi3Status {
    // SAFETY: the FMI 3.0 contract; `size` is NULL (refused) or valid for writes.
    unsafe {
        run(
            instance,
            Call::SerializedFmuStateSize,
            "fmi3SerializedFMUStateSize",
            |inst| {
                *out_ptr(size, "size")? = handles::serialized(inst, state)?.len();
                Ok(FMI3_OK)
            },
        )
    }
}

/// fmi3SerializeFMUState: versioned bytes, no pointers (mode and time included); the same
/// layout as SafeHri.fmu's, with this FMU's instantiationToken.
#[no_mangle]
pub unsafe extern "C" fn fmi3SerializeFMUState(
    instance: Fmi3Instance,
    state: Fmi3FmuState,
    serialized: *mut Fmi3Byte,
    size: usize,
) -> Fmi3Status {
    // SAFETY: the FMI 3.0 contract; `serialized` holds `size` bytes.
    unsafe {
        run(
            instance,
            Call::SerializeFmuState,
            "fmi3SerializeFMUState",
            |inst| {
                let bytes = handles::serialized(inst, state)?;
                if size < bytes.len() {
                    return Err(format!(
                    "buffer of {size} bytes is too small for {} (see fmi3SerializedFMUStateSize)",
                    bytes.len()
                ));
                }
                slice_mut(serialized, bytes.len(), "serializedState")?.copy_from_slice(&bytes);
                Ok(FMI3_OK)
            },
        )
    }
}

/// fmi3DeserializeFMUState.
#[no_mangle]
pub unsafe extern "C" fn fmi3DeserializeFMUState(
    instance: Fmi3Instance,
    serialized: *const Fmi3Byte,
    size: usize,
    state: *mut Fmi3FmuState,
) -> Fmi3Status {
    // SAFETY: the FMI 3.0 contract; `serialized` holds `size` bytes; `state` points to NULL
    // or a state of this FMU.
    unsafe {
        run(
            instance,
            Call::DeserializeFmuState,
            "fmi3DeserializeFMUState",
            |inst| {
                let bytes = slice(serialized, size, "serializedState")?;
                handles::deserialize(inst, bytes, out_ptr(state, "FMUState")?)?;
                Ok(FMI3_OK)
            },
        )
    }
}
