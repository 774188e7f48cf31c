//! The FMI 2.0 Co-Simulation state machine over the version-neutral modes: the standard's
//! name of each mode and one table that names every fmi2 function taking an instance and the
//! modes it is allowed in (in the spirit of the allowed-state masks of the FMI reference
//! FMUs). `ffi::run` checks it before every call. This FMU never enters stepFailed or
//! stepCanceled (a step is atomic) nor stepInProgress (no asynchronous steps).

use safehri_fmu::mode::{check_allowed, Mode};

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

macro_rules! call_table {
    ($($call:ident => $name:literal, $modes:expr;)*) => {
        /// Every fmi2 function that takes an instance.
        #[derive(Clone, Copy, Debug, PartialEq, Eq)]
        #[allow(missing_docs)]
        pub enum Call {
            $($call,)*
        }

        /// The allowed-state table: per call (in `Call` order) its C name and the modes it is
        /// allowed in. In Error only the calls that leave it are allowed, plus
        /// fmi2FreeFMUstate and fmi2SetDebugLogging, which change no model state.
        pub const CALL_TABLE: &[(Call, &str, u8)] = &[
            $((Call::$call, $name, $modes),)*
        ];
    };
}

call_table! {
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

impl Call {
    fn row(self) -> &'static (Call, &'static str, u8) {
        &CALL_TABLE[self as usize]
    }

    /// The C name.
    pub fn name(self) -> &'static str {
        self.row().1
    }

    /// Whether the call is allowed in `mode`.
    pub fn allowed_in(self, mode: Mode) -> bool {
        self.row().2 & mode.bit() != 0
    }

    /// Whether the call is allowed in `mode`; otherwise the message to log.
    pub fn check(self, mode: Mode) -> Result<(), String> {
        check_allowed(self.row().2, mode, mode_name)
    }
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
