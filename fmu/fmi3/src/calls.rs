//! The FMI 3.0 Co-Simulation state machine over the version-neutral modes: the standard's
//! name of each mode and one table that names every fmi3 function taking an instance and the
//! modes it is allowed in (after the allowed-state masks of the FMI reference FMUs). `ffi::run`
//! checks it before every call. This FMU has no event mode (hasEventMode = false), no clocks,
//! no intermediate updates and no Model Exchange or Scheduled Execution interface: the
//! functions of those are allowed by the table and refused by their bodies, which say why.

use safehri_fmu::mode::Mode;

/// The mode's name in the FMI 3.0 standard.
pub fn mode_name(mode: Mode) -> &'static str {
    match mode {
        Mode::Instantiated => "Instantiated",
        Mode::Configuration => "Configuration Mode",
        Mode::Initialization => "Initialization Mode",
        Mode::Stepping => "Step Mode",
        Mode::Terminated => "Terminated",
        Mode::Error => "Error",
    }
}

const I: u8 = Mode::Instantiated.bit();
const K: u8 = Mode::Configuration.bit();
const N: u8 = Mode::Initialization.bit();
const S: u8 = Mode::Stepping.bit();
const T: u8 = Mode::Terminated.bit();
const E: u8 = Mode::Error.bit();
const ANY: u8 = I | K | N | S | T | E;
/// Every mode but Error: the calls that are refused (by their bodies) anyway.
const LIVE: u8 = I | K | N | S | T;

safehri_fmu::allowed_state_table! {
    mode_name;
    SetDebugLogging => "fmi3SetDebugLogging", ANY;
    FreeInstance => "fmi3FreeInstance", ANY;
    EnterInitializationMode => "fmi3EnterInitializationMode", I;
    ExitInitializationMode => "fmi3ExitInitializationMode", N;
    EnterEventMode => "fmi3EnterEventMode", LIVE;
    Terminate => "fmi3Terminate", S;
    Reset => "fmi3Reset", ANY;
    GetValues => "fmi3Get{VariableType}", I | K | N | S | T;
    SetValues => "fmi3Set{VariableType}", I | K | N | S;
    GetClock => "fmi3GetClock", LIVE;
    SetClock => "fmi3SetClock", LIVE;
    GetNumberOfVariableDependencies => "fmi3GetNumberOfVariableDependencies", LIVE;
    GetVariableDependencies => "fmi3GetVariableDependencies", LIVE;
    GetFmuState => "fmi3GetFMUState", LIVE;
    SetFmuState => "fmi3SetFMUState", ANY;
    FreeFmuState => "fmi3FreeFMUState", ANY;
    SerializedFmuStateSize => "fmi3SerializedFMUStateSize", LIVE;
    SerializeFmuState => "fmi3SerializeFMUState", LIVE;
    DeserializeFmuState => "fmi3DeserializeFMUState", LIVE;
    GetDirectionalDerivative => "fmi3GetDirectionalDerivative", N | S | T;
    GetAdjointDerivative => "fmi3GetAdjointDerivative", N | S | T;
    EnterConfigurationMode => "fmi3EnterConfigurationMode", I;
    ExitConfigurationMode => "fmi3ExitConfigurationMode", K;
    Clocks => "fmi3{Get,Set}{Interval,Shift}{Decimal,Fraction}", LIVE;
    EvaluateDiscreteStates => "fmi3EvaluateDiscreteStates", LIVE;
    UpdateDiscreteStates => "fmi3UpdateDiscreteStates", LIVE;
    ModelExchange => "fmi3 Model Exchange function", LIVE;
    EnterStepMode => "fmi3EnterStepMode", LIVE;
    GetOutputDerivatives => "fmi3GetOutputDerivatives", S | T;
    DoStep => "fmi3DoStep", S;
    ActivateModelPartition => "fmi3ActivateModelPartition", LIVE;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_is_in_call_order_and_error_is_left_only_by_reset_free_and_set_state() {
        for (i, (call, name, _)) in CALL_TABLE.iter().enumerate() {
            assert_eq!(*call as usize, i, "{name}");
            assert!(name.starts_with("fmi3"));
        }
        let from_error: Vec<&str> = CALL_TABLE
            .iter()
            .filter(|(c, _, _)| c.allowed_in(Mode::Error))
            .map(|(_, n, _)| *n)
            .collect();
        assert_eq!(
            from_error,
            [
                "fmi3SetDebugLogging",
                "fmi3FreeInstance",
                "fmi3Reset",
                "fmi3SetFMUState",
                "fmi3FreeFMUState"
            ]
        );
        assert_eq!(
            Call::DoStep.check(Mode::Instantiated).unwrap_err(),
            "illegal call sequence: not allowed in state Instantiated (allowed in: Step Mode)"
        );
    }
}
