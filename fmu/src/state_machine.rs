//! The FMI 2.0 Co-Simulation state machine: the modes an instance can be in and one table
//! that names every fmi2 function taking an instance and the modes it is allowed in (in the
//! spirit of the allowed-state masks of the FMI reference FMUs). `ffi::run` checks it before
//! every call.

use serde::{Deserialize, Serialize};

/// States of the FMI 2.0 Co-Simulation state machine that an instance can be in (the FMU
/// never runs asynchronously, so stepInProgress is never entered; fatal is not used: a caught
/// panic leads to Error, from which fmi2Reset rebuilds the instance).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Mode {
    /// After fmi2Instantiate or fmi2Reset.
    Instantiated,
    /// Between fmi2EnterInitializationMode and fmi2ExitInitializationMode.
    InitializationMode,
    /// Ready for fmi2DoStep.
    StepComplete,
    /// A step failed (not entered by this FMU; listed for the call table).
    StepFailed,
    /// A step was canceled (not entered by this FMU).
    StepCanceled,
    /// After fmi2Terminate.
    Terminated,
    /// After any fmi2Error: only fmi2Reset, fmi2FreeInstance and fmi2SetFMUstate lead out.
    Error,
}

/// Every mode, in declaration order.
pub const ALL_MODES: [Mode; 7] = [
    Mode::Instantiated,
    Mode::InitializationMode,
    Mode::StepComplete,
    Mode::StepFailed,
    Mode::StepCanceled,
    Mode::Terminated,
    Mode::Error,
];

impl Mode {
    /// The state's name in the FMI 2.0 standard.
    pub fn name(self) -> &'static str {
        match self {
            Mode::Instantiated => "instantiated",
            Mode::InitializationMode => "initializationMode",
            Mode::StepComplete => "stepComplete",
            Mode::StepFailed => "stepFailed",
            Mode::StepCanceled => "stepCanceled",
            Mode::Terminated => "terminated",
            Mode::Error => "error",
        }
    }

    const fn bit(self) -> u8 {
        1 << (self as u8)
    }

    /// A running agent exists in this mode (from fmi2ExitInitializationMode on).
    pub fn has_agent(self) -> bool {
        matches!(
            self,
            Mode::StepComplete | Mode::StepFailed | Mode::StepCanceled | Mode::Terminated
        )
    }
}

const I: u8 = Mode::Instantiated.bit();
const N: u8 = Mode::InitializationMode.bit();
const C: u8 = Mode::StepComplete.bit();
const F: u8 = Mode::StepFailed.bit();
const X: u8 = Mode::StepCanceled.bit();
const T: u8 = Mode::Terminated.bit();
const E: u8 = Mode::Error.bit();
const ANY: u8 = I | N | C | F | X | T | E;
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
    Terminate => "fmi2Terminate", C | F | X;
    Reset => "fmi2Reset", ANY;
    GetReal => "fmi2GetReal", N | C | F | X | T;
    GetInteger => "fmi2GetInteger", N | C | F | X | T;
    GetBoolean => "fmi2GetBoolean", N | C | F | X | T;
    GetString => "fmi2GetString", N | C | F | X | T;
    SetReal => "fmi2SetReal", I | N | C;
    SetInteger => "fmi2SetInteger", I | N | C;
    SetBoolean => "fmi2SetBoolean", I | N | C;
    SetString => "fmi2SetString", I | N | C;
    GetFmuState => "fmi2GetFMUstate", I | N | C | F | X | T;
    SetFmuState => "fmi2SetFMUstate", ANY;
    FreeFmuState => "fmi2FreeFMUstate", ANY;
    SerializedFmuStateSize => "fmi2SerializedFMUstateSize", I | N | C | F | X | T;
    SerializeFmuState => "fmi2SerializeFMUstate", I | N | C | F | X | T;
    DeSerializeFmuState => "fmi2DeSerializeFMUstate", I | N | C | F | X | T;
    GetDirectionalDerivative => "fmi2GetDirectionalDerivative", N | C | F | X | T;
    SetRealInputDerivatives => "fmi2SetRealInputDerivatives", I | N | C;
    GetRealOutputDerivatives => "fmi2GetRealOutputDerivatives", C | F | X | T;
    DoStep => "fmi2DoStep", C;
    CancelStep => "fmi2CancelStep", NEVER;
    GetStatus => "fmi2GetStatus", C | F | X | T;
    GetRealStatus => "fmi2GetRealStatus", C | F | X | T;
    GetIntegerStatus => "fmi2GetIntegerStatus", C | F | X | T;
    GetBooleanStatus => "fmi2GetBooleanStatus", C | F | X | T;
    GetStringStatus => "fmi2GetStringStatus", C | F | X | T;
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
        if self.allowed_in(mode) {
            return Ok(());
        }
        let allowed: Vec<&str> = ALL_MODES
            .iter()
            .filter(|m| self.allowed_in(**m))
            .map(|m| m.name())
            .collect();
        Err(format!(
            "illegal call sequence: not allowed in state {} (allowed in: {})",
            mode.name(),
            if allowed.is_empty() {
                "none: this FMU never runs a step asynchronously".to_string()
            } else {
                allowed.join(", ")
            }
        ))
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
            .check(Mode::StepComplete)
            .unwrap_err()
            .contains("never runs a step asynchronously"));
        assert!(Call::Reset.check(Mode::Error).is_ok());
    }
}
