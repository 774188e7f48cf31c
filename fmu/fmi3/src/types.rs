//! The C types of fmi3PlatformTypes.h and fmi3FunctionTypes.h (FMI 3.0): fmi3Float64 =
//! double, fmi3Int32 = int32_t, fmi3UInt64 = uint64_t, fmi3Boolean = bool (one byte, read
//! here as a byte so that a value other than 0 or 1 is not undefined behaviour),
//! fmi3ValueReference = uint32_t, fmi3Status an enum (int).

use std::ffi::{c_char, c_int, c_void};

/// fmi3Instance: the instance handle.
pub type Fmi3Instance = *mut c_void;
/// fmi3InstanceEnvironment: the importer's pointer, passed back to its logger.
pub type Fmi3InstanceEnvironment = *mut c_void;
/// fmi3FMUState: a saved state.
pub type Fmi3FmuState = *mut c_void;
/// fmi3ValueReference.
pub type Fmi3ValueReference = u32;
/// fmi3Boolean (C99 bool: 0 or 1).
pub type Fmi3Boolean = u8;
/// fmi3String.
pub type Fmi3String = *const c_char;
/// fmi3Byte.
pub type Fmi3Byte = u8;
/// fmi3Binary.
pub type Fmi3Binary = *const u8;
/// fmi3Clock (a Boolean).
pub type Fmi3Clock = u8;
/// fmi3Status.
pub type Fmi3Status = c_int;
/// fmi3IntervalQualifier.
pub type Fmi3IntervalQualifier = c_int;
/// fmi3DependencyKind.
pub type Fmi3DependencyKind = c_int;

/// fmi3OK.
pub const FMI3_OK: Fmi3Status = 0;
/// fmi3Warning.
pub const FMI3_WARNING: Fmi3Status = 1;
/// fmi3Discard.
pub const FMI3_DISCARD: Fmi3Status = 2;
/// fmi3Error.
pub const FMI3_ERROR: Fmi3Status = 3;
/// fmi3Fatal.
pub const FMI3_FATAL: Fmi3Status = 4;

/// fmi3LogMessageCallback (not variadic in FMI 3.0).
pub type Fmi3LogMessageCallback =
    unsafe extern "C" fn(Fmi3InstanceEnvironment, Fmi3Status, Fmi3String, Fmi3String);
/// fmi3IntermediateUpdateCallback (never called: providesIntermediateUpdate = false).
pub type Fmi3IntermediateUpdateCallback = Option<
    unsafe extern "C" fn(
        Fmi3InstanceEnvironment,
        f64,
        Fmi3Boolean,
        Fmi3Boolean,
        Fmi3Boolean,
        Fmi3Boolean,
        *mut Fmi3Boolean,
        *mut f64,
    ),
>;
/// fmi3ClockUpdateCallback (Scheduled Execution, not implemented).
pub type Fmi3ClockUpdateCallback = Option<unsafe extern "C" fn(Fmi3InstanceEnvironment)>;
/// fmi3LockPreemptionCallback (Scheduled Execution, not implemented).
pub type Fmi3LockPreemptionCallback = Option<unsafe extern "C" fn()>;
/// fmi3UnlockPreemptionCallback (Scheduled Execution, not implemented).
pub type Fmi3UnlockPreemptionCallback = Option<unsafe extern "C" fn()>;
