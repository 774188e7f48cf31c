//! The functions of what this FMU does not have, each refused with the reason (fmi3Error and
//! a message; an empty list is OK where the function takes one): event mode (hasEventMode =
//! false: no events, no clocks), clocks, Model Exchange (Co-Simulation only), Scheduled
//! Execution. None aborts the host.
#![allow(non_snake_case, clippy::missing_safety_doc, clippy::too_many_arguments)]

use super::{out_ptr, run};
use crate::calls::Call;
use crate::types::*;

const NO_EVENT_MODE: &str = "this FMU has no event mode (hasEventMode = false: it has no \
                             events and no clocks; after fmi3ExitInitializationMode it is in \
                             Step Mode)";
const NO_CLOCKS: &str = "this FMU has no clocks";
const NO_MODEL_EXCHANGE: &str = "this FMU implements Co-Simulation only (no Model Exchange)";

/// Refuses with `why` unless `empty` (a call with nothing to do).
///
/// # Safety
/// `c` is NULL or a live instance.
unsafe fn refuse(c: Fmi3Instance, call: Call, name: &str, empty: bool, why: &str) -> Fmi3Status {
    // SAFETY: forwarded (the contract).
    unsafe {
        run(c, call, name, |_| {
            if empty {
                Ok(FMI3_OK)
            } else {
                Err(why.to_string())
            }
        })
    }
}

/// Entry points that only refuse: `name(args) => call, empty-condition, reason`.
macro_rules! refused {
    ($($(#[$doc:meta])* $name:ident($($arg:ident: $ty:ty),*) => $call:ident, $empty:expr, $why:expr;)*) => {$(
        $(#[$doc])*
        #[no_mangle]
        pub unsafe extern "C" fn $name(instance: Fmi3Instance, $($arg: $ty),*) -> Fmi3Status {
            $(let _ = $arg;)*
            // SAFETY: the FMI 3.0 contract (nothing is read or written).
            unsafe { refuse(instance, Call::$call, stringify!($name), $empty, $why) }
        }
    )*};
}

refused! {
    /// fmi3EnterEventMode: refused (no event mode).
    fmi3EnterEventMode() => EnterEventMode, false, NO_EVENT_MODE;
    /// fmi3EvaluateDiscreteStates: refused (no event mode).
    fmi3EvaluateDiscreteStates() => EvaluateDiscreteStates, false, NO_EVENT_MODE;
    /// fmi3EnterStepMode: refused (no event mode: the instance is in Step Mode after
    /// fmi3ExitInitializationMode).
    fmi3EnterStepMode() => EnterStepMode, false, NO_EVENT_MODE;
    /// fmi3UpdateDiscreteStates: refused (no event mode).
    fmi3UpdateDiscreteStates(
        _discrete_states_need_update: *mut Fmi3Boolean,
        _terminate_simulation: *mut Fmi3Boolean,
        _nominals_changed: *mut Fmi3Boolean,
        _values_changed: *mut Fmi3Boolean,
        _next_event_time_defined: *mut Fmi3Boolean,
        _next_event_time: *mut f64
    ) => UpdateDiscreteStates, false, NO_EVENT_MODE;
    /// fmi3GetClock: no clocks (an empty list is OK).
    fmi3GetClock(_vr: *const Fmi3ValueReference, nvr: usize, _values: *mut Fmi3Clock)
        => GetClock, nvr == 0, NO_CLOCKS;
    /// fmi3SetClock: no clocks (an empty list is OK).
    fmi3SetClock(_vr: *const Fmi3ValueReference, nvr: usize, _values: *const Fmi3Clock)
        => SetClock, nvr == 0, NO_CLOCKS;
    /// fmi3GetIntervalDecimal: no clocks (an empty list is OK).
    fmi3GetIntervalDecimal(
        _vr: *const Fmi3ValueReference,
        nvr: usize,
        _intervals: *mut f64,
        _qualifiers: *mut Fmi3IntervalQualifier
    ) => Clocks, nvr == 0, NO_CLOCKS;
    /// fmi3GetIntervalFraction: no clocks (an empty list is OK).
    fmi3GetIntervalFraction(
        _vr: *const Fmi3ValueReference,
        nvr: usize,
        _counters: *mut u64,
        _resolutions: *mut u64,
        _qualifiers: *mut Fmi3IntervalQualifier
    ) => Clocks, nvr == 0, NO_CLOCKS;
    /// fmi3GetShiftDecimal: no clocks (an empty list is OK).
    fmi3GetShiftDecimal(_vr: *const Fmi3ValueReference, nvr: usize, _shifts: *mut f64)
        => Clocks, nvr == 0, NO_CLOCKS;
    /// fmi3GetShiftFraction: no clocks (an empty list is OK).
    fmi3GetShiftFraction(
        _vr: *const Fmi3ValueReference,
        nvr: usize,
        _counters: *mut u64,
        _resolutions: *mut u64
    ) => Clocks, nvr == 0, NO_CLOCKS;
    /// fmi3SetIntervalDecimal: no clocks (an empty list is OK).
    fmi3SetIntervalDecimal(_vr: *const Fmi3ValueReference, nvr: usize, _intervals: *const f64)
        => Clocks, nvr == 0, NO_CLOCKS;
    /// fmi3SetIntervalFraction: no clocks (an empty list is OK).
    fmi3SetIntervalFraction(
        _vr: *const Fmi3ValueReference,
        nvr: usize,
        _counters: *const u64,
        _resolutions: *const u64
    ) => Clocks, nvr == 0, NO_CLOCKS;
    /// fmi3SetShiftDecimal: no clocks (an empty list is OK).
    fmi3SetShiftDecimal(_vr: *const Fmi3ValueReference, nvr: usize, _shifts: *const f64)
        => Clocks, nvr == 0, NO_CLOCKS;
    /// fmi3SetShiftFraction: no clocks (an empty list is OK).
    fmi3SetShiftFraction(
        _vr: *const Fmi3ValueReference,
        nvr: usize,
        _counters: *const u64,
        _resolutions: *const u64
    ) => Clocks, nvr == 0, NO_CLOCKS;
    /// fmi3ActivateModelPartition: refused (Scheduled Execution is not implemented).
    fmi3ActivateModelPartition(_clock_reference: Fmi3ValueReference, _activation_time: f64)
        => ActivateModelPartition, false, "this FMU implements Co-Simulation only (no Scheduled Execution)";
    /// fmi3EnterContinuousTimeMode: refused (Model Exchange).
    fmi3EnterContinuousTimeMode() => ModelExchange, false, NO_MODEL_EXCHANGE;
    /// fmi3CompletedIntegratorStep: refused (Model Exchange).
    fmi3CompletedIntegratorStep(
        _no_set_fmu_state_prior: Fmi3Boolean,
        _enter_event_mode: *mut Fmi3Boolean,
        _terminate_simulation: *mut Fmi3Boolean
    ) => ModelExchange, false, NO_MODEL_EXCHANGE;
    /// fmi3SetTime: refused (Model Exchange; a Co-Simulation FMU's time is DoStep's).
    fmi3SetTime(_time: f64) => ModelExchange, false, NO_MODEL_EXCHANGE;
    /// fmi3SetContinuousStates: no continuous states (an empty list is OK).
    fmi3SetContinuousStates(_x: *const f64, nx: usize) => ModelExchange, nx == 0, NO_MODEL_EXCHANGE;
    /// fmi3GetContinuousStateDerivatives: no continuous states (an empty list is OK).
    fmi3GetContinuousStateDerivatives(_dx: *mut f64, nx: usize)
        => ModelExchange, nx == 0, NO_MODEL_EXCHANGE;
    /// fmi3GetEventIndicators: no event indicators (an empty list is OK).
    fmi3GetEventIndicators(_indicators: *mut f64, n: usize) => ModelExchange, n == 0, NO_MODEL_EXCHANGE;
    /// fmi3GetContinuousStates: no continuous states (an empty list is OK).
    fmi3GetContinuousStates(_x: *mut f64, nx: usize) => ModelExchange, nx == 0, NO_MODEL_EXCHANGE;
    /// fmi3GetNominalsOfContinuousStates: no continuous states (an empty list is OK).
    fmi3GetNominalsOfContinuousStates(_nominals: *mut f64, nx: usize)
        => ModelExchange, nx == 0, NO_MODEL_EXCHANGE;
}

/// fmi3GetNumberOfEventIndicators: 0.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetNumberOfEventIndicators(
    instance: Fmi3Instance,
    n: *mut usize,
) -> Fmi3Status {
    // SAFETY: the FMI 3.0 contract; `n` is NULL (refused) or valid for writes.
    unsafe {
        run(
            instance,
            Call::ModelExchange,
            "fmi3GetNumberOfEventIndicators",
            |_| {
                *out_ptr(n, "nEventIndicators")? = 0;
                Ok(FMI3_OK)
            },
        )
    }
}

/// fmi3GetNumberOfContinuousStates: 0.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetNumberOfContinuousStates(
    instance: Fmi3Instance,
    n: *mut usize,
) -> Fmi3Status {
    // SAFETY: the FMI 3.0 contract; `n` is NULL (refused) or valid for writes.
    unsafe {
        run(
            instance,
            Call::ModelExchange,
            "fmi3GetNumberOfContinuousStates",
            |_| {
                *out_ptr(n, "nContinuousStates")? = 0;
                Ok(FMI3_OK)
            },
        )
    }
}
