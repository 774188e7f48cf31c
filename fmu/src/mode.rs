//! The modes an instance can be in, whatever the standard: each glue names them in its
//! standard's spelling and keeps its own allowed-state table over them.

use serde::{Deserialize, Serialize};

/// The modes of an instance. The FMU never runs a step asynchronously and has no events, so
/// the standards' stepInProgress, stepFailed, stepCanceled (FMI 2.0), eventMode,
/// intermediateUpdateMode and reconfigurationMode (FMI 3.0) are never entered; a caught panic
/// leads to Error, from which Reset rebuilds the instance.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Mode {
    /// After instantiation or Reset.
    Instantiated,
    /// Structural parameters may change (FMI 3.0's configuration mode).
    Configuration,
    /// Between EnterInitializationMode and ExitInitializationMode.
    Initialization,
    /// Ready for DoStep (FMI 2.0 stepComplete, FMI 3.0 stepMode).
    Stepping,
    /// After Terminate.
    Terminated,
    /// After any error: only Reset, FreeInstance and SetFMUState lead out.
    Error,
}

/// Every mode, in declaration order.
pub const ALL_MODES: [Mode; 6] = [
    Mode::Instantiated,
    Mode::Configuration,
    Mode::Initialization,
    Mode::Stepping,
    Mode::Terminated,
    Mode::Error,
];

impl Mode {
    /// The mode's bit in an allowed-state mask (`1 << index`).
    pub const fn bit(self) -> u8 {
        1 << (self as u8)
    }

    /// A running agent exists in this mode (from ExitInitializationMode on).
    pub fn has_agent(self) -> bool {
        matches!(self, Mode::Stepping | Mode::Terminated)
    }

    /// Parameters of variability fixed (and the `config` text) may be set.
    pub fn before_initialization_ends(self) -> bool {
        matches!(
            self,
            Mode::Instantiated | Mode::Configuration | Mode::Initialization
        )
    }
}

/// Whether a call allowed in the modes of `mask` (`Mode::bit`s) may run in `mode`; otherwise
/// the message to log, with the modes in the standard's spelling (`name_of`).
pub fn check_allowed(
    mask: u8,
    mode: Mode,
    name_of: fn(Mode) -> &'static str,
) -> Result<(), String> {
    if mask & mode.bit() != 0 {
        return Ok(());
    }
    let allowed: Vec<&str> = ALL_MODES
        .iter()
        .filter(|m| mask & m.bit() != 0)
        .map(|m| name_of(*m))
        .collect();
    Err(format!(
        "illegal call sequence: not allowed in state {} (allowed in: {})",
        name_of(mode),
        if allowed.is_empty() {
            "none: this FMU never runs a step asynchronously".to_string()
        } else {
            allowed.join(", ")
        }
    ))
}

/// A standard's allowed-state table: `allowed_state_table!(mode_name; Call => "C name",
/// modes; ...)` defines `Call` (one variant per function taking an instance), `CALL_TABLE`
/// (per call, in `Call` order, its C name and the `Mode::bit`s it is allowed in) and
/// `Call::{name, allowed_in, check}`, the refusal naming the modes with `mode_name`. Each glue
/// writes its rows; the mechanism is this one.
#[macro_export]
macro_rules! allowed_state_table {
    ($mode_name:path; $($call:ident => $name:literal, $modes:expr;)*) => {
        /// Every function of the standard that takes an instance.
        #[derive(Clone, Copy, Debug, PartialEq, Eq)]
        #[allow(missing_docs)]
        pub enum Call {
            $($call,)*
        }

        /// The allowed-state table: per call (in `Call` order) its C name and the modes it is
        /// allowed in. In Error only the calls that leave it are allowed, plus FreeFMUState
        /// and SetDebugLogging, which change no model state.
        pub const CALL_TABLE: &[(Call, &str, u8)] = &[
            $((Call::$call, $name, $modes),)*
        ];

        impl Call {
            fn row(self) -> &'static (Call, &'static str, u8) {
                &CALL_TABLE[self as usize]
            }

            /// The C name.
            pub fn name(self) -> &'static str {
                self.row().1
            }

            /// Whether the call is allowed in `mode`.
            pub fn allowed_in(self, mode: $crate::mode::Mode) -> bool {
                self.row().2 & mode.bit() != 0
            }

            /// Whether the call is allowed in `mode`; otherwise the message to log.
            pub fn check(self, mode: $crate::mode::Mode) -> Result<(), String> {
                $crate::mode::check_allowed(self.row().2, mode, $mode_name)
            }
        }
    };
}
