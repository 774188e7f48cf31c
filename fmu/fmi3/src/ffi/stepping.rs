//! fmi3DoStep, the dependency inquiries and the derivatives (not provided).
#![allow(non_snake_case, clippy::missing_safety_doc, clippy::too_many_arguments)]

use super::{out_ptr, run};
use crate::calls::Call;
use crate::types::*;
use crate::variables::by_vr3;

/// fmi3DoStep: one agent step at a sample instant, the held control in between (the
/// communication step must divide dt). No events, no early return: eventHandlingNeeded,
/// terminateSimulation and earlyReturn are false and lastSuccessfulTime is t + h.
#[no_mangle]
pub unsafe extern "C" fn fmi3DoStep(
    instance: Fmi3Instance,
    current_communication_point: f64,
    communication_step_size: f64,
    _no_set_fmu_state_prior_to_current_point: Fmi3Boolean,
    event_handling_needed: *mut Fmi3Boolean,
    terminate_simulation: *mut Fmi3Boolean,
    early_return: *mut Fmi3Boolean,
    last_successful_time: *mut f64,
) -> Fmi3Status {
    // SAFETY: the FMI 3.0 contract; the four output pointers are NULL (refused) or valid.
    unsafe {
        run(instance, Call::DoStep, "fmi3DoStep", |inst| {
            let event = out_ptr(event_handling_needed, "eventHandlingNeeded")?;
            let terminate = out_ptr(terminate_simulation, "terminateSimulation")?;
            let early = out_ptr(early_return, "earlyReturn")?;
            let last = out_ptr(last_successful_time, "lastSuccessfulTime")?;
            inst.do_step(current_communication_point, communication_step_size)?;
            (*event, *terminate, *early) = (0, 0, 0);
            *last = inst.model.time;
            Ok(FMI3_OK)
        })
    }
}

/// fmi3GetNumberOfVariableDependencies: 0 for every variable (no output depends on an input
/// at the same communication point; the model description says the same).
#[no_mangle]
pub unsafe extern "C" fn fmi3GetNumberOfVariableDependencies(
    instance: Fmi3Instance,
    vr: Fmi3ValueReference,
    n_dependencies: *mut usize,
) -> Fmi3Status {
    // SAFETY: the FMI 3.0 contract; `n_dependencies` is NULL (refused) or valid.
    unsafe {
        run(
            instance,
            Call::GetNumberOfVariableDependencies,
            "fmi3GetNumberOfVariableDependencies",
            |_| {
                by_vr3(vr).ok_or_else(|| format!("unknown value reference {vr}"))?;
                *out_ptr(n_dependencies, "nDependencies")? = 0;
                Ok(FMI3_OK)
            },
        )
    }
}

/// fmi3GetVariableDependencies: no variable has dependencies (nDependencies must be 0).
#[no_mangle]
pub unsafe extern "C" fn fmi3GetVariableDependencies(
    instance: Fmi3Instance,
    dependent: Fmi3ValueReference,
    _element_indices_of_dependent: *mut usize,
    _independents: *mut Fmi3ValueReference,
    _element_indices_of_independents: *mut usize,
    _dependency_kinds: *mut Fmi3DependencyKind,
    n_dependencies: usize,
) -> Fmi3Status {
    // SAFETY: the FMI 3.0 contract (nothing is written: there are no dependencies).
    unsafe {
        run(
            instance,
            Call::GetVariableDependencies,
            "fmi3GetVariableDependencies",
            |_| {
                by_vr3(dependent).ok_or_else(|| format!("unknown value reference {dependent}"))?;
                if n_dependencies == 0 {
                    Ok(FMI3_OK)
                } else {
                    Err(format!(
                        "nDependencies = {n_dependencies}, but the variable has none \
                     (fmi3GetNumberOfVariableDependencies gives 0)"
                    ))
                }
            },
        )
    }
}

/// The body of the derivative functions: not provided; empty lists are OK.
///
/// # Safety
/// `c` is NULL or a live instance.
unsafe fn not_provided(
    c: Fmi3Instance,
    call: Call,
    name: &str,
    empty: bool,
    why: &str,
) -> Fmi3Status {
    // SAFETY: forwarded (the contract).
    unsafe {
        run(c, call, name, |_| {
            if empty {
                Ok(FMI3_OK)
            } else {
                Err(format!("not provided ({why})"))
            }
        })
    }
}

/// fmi3GetDirectionalDerivative: not provided (providesDirectionalDerivatives = false).
#[no_mangle]
pub unsafe extern "C" fn fmi3GetDirectionalDerivative(
    instance: Fmi3Instance,
    _unknowns: *const Fmi3ValueReference,
    n_unknowns: usize,
    _knowns: *const Fmi3ValueReference,
    n_knowns: usize,
    _seed: *const f64,
    _n_seed: usize,
    _sensitivity: *mut f64,
    _n_sensitivity: usize,
) -> Fmi3Status {
    // SAFETY: the FMI 3.0 contract (nothing is read or written).
    unsafe {
        not_provided(
            instance,
            Call::GetDirectionalDerivative,
            "fmi3GetDirectionalDerivative",
            n_unknowns == 0 && n_knowns == 0,
            "providesDirectionalDerivatives = false",
        )
    }
}

/// fmi3GetAdjointDerivative: not provided (providesAdjointDerivatives = false).
#[no_mangle]
pub unsafe extern "C" fn fmi3GetAdjointDerivative(
    instance: Fmi3Instance,
    _unknowns: *const Fmi3ValueReference,
    n_unknowns: usize,
    _knowns: *const Fmi3ValueReference,
    n_knowns: usize,
    _seed: *const f64,
    _n_seed: usize,
    _sensitivity: *mut f64,
    _n_sensitivity: usize,
) -> Fmi3Status {
    // SAFETY: the FMI 3.0 contract (nothing is read or written).
    unsafe {
        not_provided(
            instance,
            Call::GetAdjointDerivative,
            "fmi3GetAdjointDerivative",
            n_unknowns == 0 && n_knowns == 0,
            "providesAdjointDerivatives = false",
        )
    }
}

/// fmi3GetOutputDerivatives: not provided (maxOutputDerivativeOrder = 0); empty is OK.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetOutputDerivatives(
    instance: Fmi3Instance,
    _vr: *const Fmi3ValueReference,
    nvr: usize,
    _orders: *const i32,
    _values: *mut f64,
    _n_values: usize,
) -> Fmi3Status {
    // SAFETY: the FMI 3.0 contract (nothing is read or written).
    unsafe {
        not_provided(
            instance,
            Call::GetOutputDerivatives,
            "fmi3GetOutputDerivatives",
            nvr == 0,
            "maxOutputDerivativeOrder = 0",
        )
    }
}
