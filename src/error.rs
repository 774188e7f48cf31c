//! One error type for the whole crate; its codes are the C ABI's status codes.

use std::fmt;

/// Everything that can go wrong in safehri. Every variant leaves the instance usable.
#[derive(Debug, Clone, PartialEq)]
pub enum Error {
    /// A configuration value is out of range or malformed; `field` names it (dotted path).
    InvalidConfig { field: String, reason: String },
    /// A per-step input is not finite or has the wrong length; `what` names it.
    InvalidInput { what: String, reason: String },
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
    /// Stable numeric code of this error (0 is reserved for success).
    pub fn code(&self) -> i32 {
        match self {
            Error::InvalidConfig { .. } => 2,
            Error::InvalidInput { .. } => 3,
            Error::Parse(_) => 4,
            Error::State(_) => 5,
            Error::Solver(_) => 6,
            Error::Weights(_) => 7,
            Error::Numerical(_) => 8,
        }
    }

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
