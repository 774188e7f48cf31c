//! The base types of the variables as Rust values (`Kind`, `Value`), below the variables and
//! the parameters that both use them. Each standard's glue maps them to its own C types
//! (FMI 2.0 Real/Integer/Boolean, FMI 3.0 Float64/Int32/UInt64/Boolean).

/// Base type of a variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// A double.
    Real,
    /// A 32-bit integer (person ids, codes, counts).
    Integer,
    /// A Boolean.
    Boolean,
    /// A text (the `config` parameter).
    String,
}

impl Kind {
    /// The kind's name in messages ("Real", "Integer", ...).
    pub fn name(self) -> &'static str {
        match self {
            Kind::Real => "Real",
            Kind::Integer => "Integer",
            Kind::Boolean => "Boolean",
            Kind::String => "String",
        }
    }
}

/// A typed value.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Value {
    /// A double.
    Real(f64),
    /// A 32-bit integer.
    Integer(i32),
    /// A Boolean.
    Boolean(bool),
}

impl Value {
    /// The value's type.
    pub fn kind(self) -> Kind {
        match self {
            Value::Real(_) => Kind::Real,
            Value::Integer(_) => Kind::Integer,
            Value::Boolean(_) => Kind::Boolean,
        }
    }
}
