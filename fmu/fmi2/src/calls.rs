//! The FMI 2.0 Co-Simulation state machine over the version-neutral modes: the standard's
//! name of each mode and one table that names every fmi2 function taking an instance and the
//! modes it is allowed in (in the spirit of the allowed-state masks of the FMI reference
//! FMUs). `ffi::run` checks it before every call. This FMU never enters stepFailed or
//! stepCanceled (a step is atomic) nor stepInProgress (no asynchronous steps).

use safehri_fmu::mode::Mode;

/// The mode's name in the FMI 2.0 standard (configuration mode is FMI 3.0's and never
/// entered here).
pub fn mode_name(mode: Mode) -> &'static str {
    match mode {
        Mode::Instantiated => "instantiated",
        Mode::Configuration => "configurationMode (FMI 3.0)",
        Mode::Initialization => "initializationMode",
        Mode::Stepping => "stepComplete",
        Mode::Terminated => "terminated",
        Mode::Error => "error",
    }
}

const I: u8 = Mode::Instantiated.bit();
const N: u8 = Mode::Initialization.bit();
const C: u8 = Mode::Stepping.bit();
const T: u8 = Mode::Terminated.bit();
const E: u8 = Mode::Error.bit();
const ANY: u8 = I | N | C | T | E;
/// Never: fmi2CancelStep is allowed only in stepInProgress, which this FMU never enters.
const NEVER: u8 = 0;

safehri_fmu::allowed_state_table! {
    mode_name;
    SetDebugLogging => "fmi2SetDebugLogging", ANY;
    FreeInstance => "fmi2FreeInstance", ANY;
    SetupExperiment => "fmi2SetupExperiment", I;
    EnterInitializationMode => "fmi2EnterInitializationMode", I;
    ExitInitializationMode => "fmi2ExitInitializationMode", N;
    Terminate => "fmi2Terminate", C;
    Reset => "fmi2Reset", ANY;
    GetReal => "fmi2GetReal", N | C | T;
    GetInteger => "fmi2GetInteger", N | C | T;
    GetBoolean => "fmi2GetBoolean", N | C | T;
    GetString => "fmi2GetString", N | C | T;
    SetReal => "fmi2SetReal", I | N | C;
    SetInteger => "fmi2SetInteger", I | N | C;
    SetBoolean => "fmi2SetBoolean", I | N | C;
    SetString => "fmi2SetString", I | N | C;
    GetFmuState => "fmi2GetFMUstate", I | N | C | T;
    SetFmuState => "fmi2SetFMUstate", ANY;
    FreeFmuState => "fmi2FreeFMUstate", ANY;
    SerializedFmuStateSize => "fmi2SerializedFMUstateSize", I | N | C | T;
    SerializeFmuState => "fmi2SerializeFMUstate", I | N | C | T;
    DeSerializeFmuState => "fmi2DeSerializeFMUstate", I | N | C | T;
    GetDirectionalDerivative => "fmi2GetDirectionalDerivative", N | C | T;
    SetRealInputDerivatives => "fmi2SetRealInputDerivatives", I | N | C;
    GetRealOutputDerivatives => "fmi2GetRealOutputDerivatives", C | T;
    DoStep => "fmi2DoStep", C;
    CancelStep => "fmi2CancelStep", NEVER;
    GetStatus => "fmi2GetStatus", C | T;
    GetRealStatus => "fmi2GetRealStatus", C | T;
    GetIntegerStatus => "fmi2GetIntegerStatus", C | T;
    GetBooleanStatus => "fmi2GetBooleanStatus", C | T;
    GetStringStatus => "fmi2GetStringStatus", C | T;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_is_in_call_order_and_names_are_unique() {
        let mut names: Vec<&str> = Vec::new();
        for (i, (call, name, _)) in CALL_TABLE.iter().enumerate() {
            assert_eq!(*call as usize, i, "{name}");
            assert!(name.starts_with("fmi2"));
            names.push(name);
        }
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), CALL_TABLE.len());
        // Error is left only by Reset, FreeInstance and SetFMUstate (plus the two calls that
        // change no model state).
        let from_error: Vec<&str> = CALL_TABLE
            .iter()
            .filter(|(c, _, _)| c.allowed_in(Mode::Error))
            .map(|(_, n, _)| *n)
            .collect();
        assert_eq!(
            from_error,
            [
                "fmi2SetDebugLogging",
                "fmi2FreeInstance",
                "fmi2Reset",
                "fmi2SetFMUstate",
                "fmi2FreeFMUstate"
            ]
        );
    }

    #[test]
    fn refusals_name_the_states_in_the_standards_spelling() {
        let e = Call::DoStep.check(Mode::Instantiated).unwrap_err();
        assert_eq!(
            e,
            "illegal call sequence: not allowed in state instantiated (allowed in: stepComplete)"
        );
        assert!(Call::CancelStep
            .check(Mode::Stepping)
            .unwrap_err()
            .contains("never runs a step asynchronously"));
        assert!(Call::Reset.check(Mode::Error).is_ok());
    }
}
