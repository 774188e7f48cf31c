//! Logging through the importer's callback, whatever the standard: a `LogSink` (each glue
//! wraps its standard's logger callback in one) and the three categories in force (logEvents,
//! logStatusWarning, logStatusError), switched by SetDebugLogging. Also the FMU's own
//! spelling of numbers in messages.

/// The log categories, in the order of the model description.
pub const LOG_CATEGORIES: [(&str, &str); 3] = [
    ("logEvents", "Calls, initialization and steps"),
    ("logStatusWarning", "Warnings"),
    (
        "logStatusError",
        "Errors: rejected calls and values, each naming the function or variable",
    ),
];

/// The severity of a message: the status it is logged with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Level {
    /// An event (status OK, category logEvents).
    Event,
    /// A warning (status Warning, category logStatusWarning).
    Warning,
    /// An error (status Error, category logStatusError).
    Error,
}

impl Level {
    /// The category a message of this level is logged under.
    pub fn category(self) -> &'static std::ffi::CStr {
        match self {
            Level::Event => c"logEvents",
            Level::Warning => c"logStatusWarning",
            Level::Error => c"logStatusError",
        }
    }
}

/// Where messages go: the importer's logger in its standard's calling convention.
pub trait LogSink {
    /// Passes one message on (a sink without a logger drops it).
    fn log(&self, level: Level, message: &str);
}

/// A sink that drops everything (no logger given).
pub struct NoLog;

impl LogSink for NoLog {
    fn log(&self, _: Level, _: &str) {}
}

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

/// The importer's sink and the categories in force.
pub struct Logger {
    /// The importer's logger.
    pub sink: Box<dyn LogSink>,
    /// The categories in force.
    pub flags: LogFlags,
}

impl Logger {
    /// A logger with events on iff `logging_on`; warnings and errors on.
    pub fn new(sink: Box<dyn LogSink>, logging_on: bool) -> Self {
        Logger {
            sink,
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
            self.sink.log(Level::Event, message);
        }
    }

    /// Logs a warning (category logStatusWarning) if that category is on.
    pub fn warning(&self, message: &str) {
        if self.flags.warnings {
            self.sink.log(Level::Warning, message);
        }
    }

    /// Logs an error (category logStatusError) if that category is on.
    pub fn error(&self, message: &str) {
        if self.flags.errors {
            self.sink.log(Level::Error, message);
        }
    }

    /// SetDebugLogging: the named categories, or all of them when none is named. An unknown
    /// name is logged as a warning (naming `call`) and makes the result false; the known
    /// ones are applied either way.
    pub fn set_debug_logging(&mut self, call: &str, on: bool, categories: &[&str]) -> bool {
        if categories.is_empty() {
            self.flags = LogFlags {
                events: on,
                warnings: on,
                errors: on,
            };
            return true;
        }
        let mut all_known = true;
        for c in categories {
            match *c {
                "logEvents" => self.flags.events = on,
                "logStatusWarning" => self.flags.warnings = on,
                "logStatusError" => self.flags.errors = on,
                other => {
                    self.warning(&format!(
                        "{call}: unknown log category \"{other}\" (known: logEvents, logStatusWarning, logStatusError)"
                    ));
                    all_known = false;
                }
            }
        }
        all_known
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
