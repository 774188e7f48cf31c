//! How values are written in model descriptions, documentation and messages: the shortest
//! text that parses back exactly, and XML escaping. Both standards' descriptions use these.

use crate::types::{Kind, Value};

/// Escapes text for an XML attribute.
pub fn xml_escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for ch in s.chars() {
        match ch {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c => out.push(c),
        }
    }
    out
}

/// A Real as the model description (and every message) writes it: the shortest text that
/// parses back exactly, with a decimal point or an exponent (0.1, 2.0, 1000000000.0, 5e-324).
pub fn real_text(x: f64) -> String {
    if !x.is_finite() {
        crate::logging::number(x)
    } else if x.fract() == 0.0 && x.abs() < 1e16 {
        format!("{x:.1}")
    } else if (1e-4..1e16).contains(&x.abs()) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

/// A value as the model description writes it (shortest text that parses back exactly).
pub fn value_text(v: Value) -> String {
    match v {
        Value::Real(x) => real_text(x),
        Value::Integer(i) => i.to_string(),
        Value::Boolean(b) => b.to_string(),
    }
}

/// A bound of a variable of `kind` as the model description writes it.
pub fn bound_text(kind: Kind, x: f64) -> String {
    match kind {
        Kind::Integer => format!("{}", x as i64),
        _ => real_text(x),
    }
}

/// A bound as the documentation tables write it: the smallest value of a setting that must
/// be > 0 (`safehri::config::SETTING_MIN`) says so.
pub fn bound_label(v: &crate::variables::Var, x: Option<f64>) -> String {
    match x {
        None => String::new(),
        Some(m) if m == safehri::config::SETTING_MIN => format!("{} (> 0)", bound_text(v.kind, m)),
        Some(m) => bound_text(v.kind, m),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reals_are_written_exactly_and_readably() {
        for (x, text) in [
            (0.1, "0.1"),
            (2.0, "2.0"),
            (1e9, "1000000000.0"),
            (5e-324, "5e-324"),
            (1e-4, "0.0001"),
            (0.997, "0.997"),
            (-1e6, "-1000000.0"),
            (3e20, "3e20"),
        ] {
            assert_eq!(real_text(x), text);
            assert_eq!(real_text(x).parse::<f64>().unwrap(), x);
        }
        assert_eq!(xml_escape("a<b & \"c\""), "a&lt;b &amp; &quot;c&quot;");
    }
}
