//! One error type for the whole crate; its codes are the C ABI's status codes, all in one
//! table (`status_table!`).

use std::fmt;

/// The status codes: one row per code, the library's errors (2 to 99, with the `Error` variant
/// and the Python exception that carry them) and the C boundary's own (0, 100 to 199). Values
/// are fixed forever; new codes are only ever added. Everything else is generated from these
/// rows: `Error::code`, `Error::python_exception`, [`STATUS_TABLE`], and in the C ABI
/// `SafeHriStatus::ALL`, its names and its `From<&Error>`. The C enum itself stays literal
/// source for cbindgen; the C ABI checks it against these rows when it compiles (a code, a
/// variant or a meaning that differs fails there).
///
/// Called with the name of a macro that takes the rows
/// `code NAME (Variant => PythonException)?: "meaning";`.
#[rustfmt::skip] // keeps the meanings' continuation lines indented
macro_rules! status_table {
    ($then:ident) => {
        $then! {
            0 SAFEHRI_STATUS_OK: "Success.";
            2 SAFEHRI_STATUS_INVALID_CONFIG (InvalidConfig => ConfigError):
                "A configuration value is out of range; the message names the field (dotted path).";
            3 SAFEHRI_STATUS_INVALID_INPUT (InvalidInput => InputError):
                "A per-step input or a parameter array is not finite, has the wrong length or is \
 otherwise invalid (also: the external strategy stepped without a reference); the \
 message names the input.";
            4 SAFEHRI_STATUS_PARSE (Parse => ConfigError):
                "Configuration text (TOML or JSON) could not be parsed, or is not UTF-8.";
            5 SAFEHRI_STATUS_STATE (State => StateError):
                "Saved state bytes are truncated, corrupt or of another version.";
            6 SAFEHRI_STATUS_SOLVER (Solver => SolverError):
                "The QP solver failed in a way the fallback could not absorb.";
            7 SAFEHRI_STATUS_WEIGHTS (Weights => ConfigError):
                "The network human model's weights file is missing, of another version or \
 malformed.";
            8 SAFEHRI_STATUS_NUMERICAL (Numerical => NumericalError):
                "A step produced a non-finite value (an intermediate or an output); the agent is \
 as it was before the call (ABI 3).";
            100 SAFEHRI_STATUS_NULL_POINTER: "A required pointer argument was NULL.";
            101 SAFEHRI_STATUS_BUFFER_TOO_SMALL:
                "The caller's buffer is too small; the required size was written to the size \
 argument.";
            102 SAFEHRI_STATUS_WRONG_ORDER:
                "The call is not allowed in the handle's current state: using an agent after it \
 reported `SAFEHRI_STATUS_PANIC`, before `safehri_agent_reset` or \
 `safehri_agent_restore`.";
            103 SAFEHRI_STATUS_INVALID_ARGUMENT:
                "An argument has a value outside its domain (unknown enum value, unknown config \
 path, index out of range, misaligned pointer).";
            199 SAFEHRI_STATUS_PANIC:
                "An internal error (a Rust panic) was caught at the boundary. An agent that \
 reports it refuses further calls with `SAFEHRI_STATUS_WRONG_ORDER` until it is \
 reset or restored.";
        }
    };
}
#[allow(unused_imports)] // used by the C ABI, which is a feature
pub(crate) use status_table;

/// One row of the status table.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct StatusRow {
    /// The numeric code (`Error::code`, the C status value).
    pub code: i32,
    /// The C name, e.g. `SAFEHRI_STATUS_PARSE`.
    pub c_name: &'static str,
    /// The `Error` variant with this code (None: a code of the C boundary only).
    pub error: Option<&'static str>,
    /// The exception class of `safehri.errors` that Python raises for it (None: boundary only).
    pub python_exception: Option<&'static str>,
    /// What it means (the doc text of the C enum value).
    pub meaning: &'static str,
}

/// `Some("name")` for a present name, `None` for an absent one.
macro_rules! name_or_none {
    () => {
        None
    };
    ($name:ident) => {
        Some(stringify!($name))
    };
}

macro_rules! error_impls {
    ($($code:literal $c_name:ident $(($variant:ident => $py:ident))?: $meaning:literal;)+) => {
        /// Every status code, in code order.
        pub const STATUS_TABLE: &[StatusRow] = &[$(StatusRow {
            code: $code,
            c_name: stringify!($c_name),
            error: name_or_none!($($variant)?),
            python_exception: name_or_none!($($py)?),
            meaning: $meaning,
        }),+];

        impl Error {
            /// Stable numeric code of this error (0 is reserved for success).
            pub fn code(&self) -> i32 {
                match self {
                    $($(Error::$variant { .. } => $code,)?)+
                }
            }

            /// The name of the exception class of `safehri.errors` that Python raises for it.
            pub fn python_exception(&self) -> &'static str {
                match self {
                    $($(Error::$variant { .. } => stringify!($py),)?)+
                }
            }
        }
    };
}
status_table!(error_impls);

/// Everything that can go wrong in safehri. Every variant leaves the instance usable.
#[derive(Debug, Clone, PartialEq)]
pub enum Error {
    /// A configuration value is out of range or malformed; `field` names it (dotted path).
    InvalidConfig {
        /// The setting, as a dotted path (`safety.d_min`).
        field: String,
        /// What is wrong with its value.
        reason: String,
    },
    /// A per-step input is not finite or has the wrong length; `what` names it.
    InvalidInput {
        /// The input (`robot`, `human[1].state[2]`).
        what: String,
        /// What is wrong with it.
        reason: String,
    },
    /// Config text (TOML/JSON) could not be parsed.
    Parse(String),
    /// Saved state bytes are truncated, of another version or of another configuration.
    State(String),
    /// The QP solver failed in a way the fallback could not absorb.
    Solver(String),
    /// A neural-network weights file is malformed, of another version or of another shape.
    Weights(String),
    /// A step produced a non-finite intermediate or output (a net under the input and setting
    /// limits that should make this impossible); the agent is left as it was before the step.
    Numerical(String),
}

impl Error {
    pub(crate) fn config(field: &str, reason: impl Into<String>) -> Self {
        Error::InvalidConfig {
            field: field.to_string(),
            reason: reason.into(),
        }
    }

    pub(crate) fn input(what: impl Into<String>, reason: impl Into<String>) -> Self {
        Error::InvalidInput {
            what: what.into(),
            reason: reason.into(),
        }
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::InvalidConfig { field, reason } => {
                write!(f, "invalid config `{field}`: {reason}")
            }
            Error::InvalidInput { what, reason } => write!(f, "invalid input `{what}`: {reason}"),
            Error::Parse(m) => write!(f, "cannot parse config: {m}"),
            Error::State(m) => write!(f, "cannot restore state: {m}"),
            Error::Solver(m) => write!(f, "QP solver failed: {m}"),
            Error::Weights(m) => write!(f, "invalid MLP weights: {m}"),
            Error::Numerical(m) => write!(f, "numerical failure: {m}"),
        }
    }
}

impl std::error::Error for Error {}

/// Result alias used throughout the crate.
pub type Result<T> = std::result::Result<T, Error>;

#[cfg(test)]
mod tests {
    use super::*;

    /// One error of every variant.
    fn one_of_each() -> [Error; 7] {
        [
            Error::config("f", "r"),
            Error::input("w", "r"),
            Error::Parse("p".into()),
            Error::State("s".into()),
            Error::Solver("q".into()),
            Error::Weights("w".into()),
            Error::Numerical("n".into()),
        ]
    }

    #[test]
    fn the_status_table_has_each_code_once_in_its_range_and_in_order() {
        for w in STATUS_TABLE.windows(2) {
            assert!(w[0].code < w[1].code, "{:?} then {:?}", w[0], w[1]);
        }
        for row in STATUS_TABLE {
            let range = if row.error.is_some() {
                2..=99
            } else if row.code == 0 {
                0..=0
            } else {
                100..=199
            };
            assert!(range.contains(&row.code), "{row:?}");
            assert!(row.c_name.starts_with("SAFEHRI_STATUS_"), "{row:?}");
            assert_eq!(
                row.error.is_some(),
                row.python_exception.is_some(),
                "{row:?}"
            );
            assert!(row.meaning.ends_with('.'), "{row:?}");
        }
    }

    #[test]
    fn every_error_has_its_row() {
        for e in one_of_each() {
            let row = STATUS_TABLE.iter().find(|r| r.code == e.code()).unwrap();
            let variant = format!("{e:?}");
            assert!(
                variant.starts_with(row.error.unwrap()),
                "{variant} vs {row:?}"
            );
            assert_eq!(Some(e.python_exception()), row.python_exception);
        }
        let rows = STATUS_TABLE.iter().filter(|r| r.error.is_some()).count();
        assert_eq!(rows, one_of_each().len());
    }
}
