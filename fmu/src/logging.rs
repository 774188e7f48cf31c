//! Logging through the importer's fmi2CallbackLogger: printf-style, so always called with
//! "%s" and the message as its argument, with the importer's componentEnvironment; a NULL
//! logger is tolerated. Three categories (logEvents, logStatusWarning, logStatusError),
//! switched by fmi2SetDebugLogging. Also the FMU's own spelling of numbers in messages.

use crate::types::*;
use std::ffi::{CStr, CString};

/// The log categories, in the order of the model description.
pub const LOG_CATEGORIES: [(&str, &str); 3] = [
    ("logEvents", "Calls, initialization and steps"),
    ("logStatusWarning", "Warnings"),
    (
        "logStatusError",
        "Errors: rejected calls and values, each naming the function or variable",
    ),
];

/// Which categories are logged.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LogFlags {
    /// logEvents.
    pub events: bool,
    /// logStatusWarning.
    pub warnings: bool,
    /// logStatusError.
    pub errors: bool,
}

/// The importer's logger, the instance name it is called with and the categories in force
/// (all copied at fmi2Instantiate: the importer's struct and strings may be temporary).
#[derive(Clone, Debug)]
pub struct Logger {
    /// The importer's callbacks.
    pub callbacks: Fmi2CallbackFunctions,
    /// The instance name.
    pub name: CString,
    /// The categories in force.
    pub flags: LogFlags,
}

/// Calls the importer's logger (if any) with "%s" and `message` (interior NULs replaced).
pub fn log_with(
    callbacks: &Fmi2CallbackFunctions,
    name: &CStr,
    status: Fmi2Status,
    category: &CStr,
    message: &str,
) {
    if let Some(logger) = callbacks.logger {
        let text = CString::new(message.replace('\0', " ")).unwrap_or_default();
        // SAFETY: the importer's logger, called with valid NUL-terminated strings and a
        // "%s" format that consumes exactly the one string argument passed.
        unsafe {
            logger(
                callbacks.component_environment,
                name.as_ptr(),
                status,
                category.as_ptr(),
                c"%s".as_ptr(),
                text.as_ptr(),
            )
        }
    }
}

impl Logger {
    /// A logger with events on iff `logging_on`; warnings and errors on.
    pub fn new(callbacks: Fmi2CallbackFunctions, name: CString, logging_on: bool) -> Self {
        Logger {
            callbacks,
            name,
            flags: LogFlags {
                events: logging_on,
                warnings: true,
                errors: true,
            },
        }
    }

    /// Logs an event (category logEvents) if that category is on.
    pub fn event(&self, message: &str) {
        if self.flags.events {
            log_with(&self.callbacks, &self.name, FMI2_OK, c"logEvents", message);
        }
    }

    /// Logs a warning (category logStatusWarning) if that category is on.
    pub fn warning(&self, message: &str) {
        if self.flags.warnings {
            log_with(
                &self.callbacks,
                &self.name,
                FMI2_WARNING,
                c"logStatusWarning",
                message,
            );
        }
    }

    /// Logs an error (category logStatusError) if that category is on.
    pub fn error(&self, message: &str) {
        if self.flags.errors {
            log_with(
                &self.callbacks,
                &self.name,
                FMI2_ERROR,
                c"logStatusError",
                message,
            );
        }
    }

    /// fmi2SetDebugLogging: the named categories, or all of them when none is named.
    pub fn set_debug_logging(&mut self, on: bool, categories: &[&str]) -> Fmi2Status {
        if categories.is_empty() {
            self.flags = LogFlags {
                events: on,
                warnings: on,
                errors: on,
            };
            return FMI2_OK;
        }
        let mut status = FMI2_OK;
        for c in categories {
            match *c {
                "logEvents" => self.flags.events = on,
                "logStatusWarning" => self.flags.warnings = on,
                "logStatusError" => self.flags.errors = on,
                other => {
                    self.warning(&format!(
                        "fmi2SetDebugLogging: unknown log category \"{other}\" (known: logEvents, logStatusWarning, logStatusError)"
                    ));
                    status = FMI2_WARNING;
                }
            }
        }
        status
    }
}

/// A number as the FMU writes it in messages: the shortest text that reads back exactly,
/// in exponent form outside [1e-4, 1e15); NaN, Inf and -Inf for the special values.
pub fn number(x: f64) -> String {
    if x.is_nan() {
        "NaN".into()
    } else if x.is_infinite() {
        if x > 0.0 { "Inf" } else { "-Inf" }.into()
    } else if x == 0.0 || (1e-4..1e15).contains(&x.abs()) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

#[cfg(test)]
mod tests {
    use super::number;

    #[test]
    fn numbers_read_back_exactly_and_specials_have_names() {
        for x in [
            0.0,
            0.1,
            0.30000000000000004,
            -2.5,
            1e-7,
            3e20,
            1e-4,
            123456.0,
        ] {
            assert_eq!(number(x).parse::<f64>().unwrap(), x, "{x}");
        }
        assert_eq!(number(0.1), "0.1");
        assert_eq!(number(1e-7), "1e-7");
        assert_eq!(number(2e6), "2000000");
        assert_eq!(number(f64::NAN), "NaN");
        assert_eq!(number(f64::NEG_INFINITY), "-Inf");
    }
}
