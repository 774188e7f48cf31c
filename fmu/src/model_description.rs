//! modelDescription.xml, generated from the variable table and `Config::default()` (one source
//! of truth), and its GUID: a 128-bit FNV-1a hash of the description's own text (with the GUID
//! and generationDateAndTime attributes blank), so any change of a variable, a start value, a
//! bound or a capability changes it, and rebuilding the same model does not. The binary
//! computes the same GUID at fmi2Instantiate and refuses any other.

use crate::logging::LOG_CATEGORIES;
use crate::variables::{
    start_value, Causality, Kind, Slot, Value, Var, Variability, UNITS, VARIABLES,
};
use safehri::config::Config;
use std::fmt::Write;
use std::time::{Duration, SystemTime, UNIX_EPOCH};

/// modelIdentifier: the binary's name and the FMU's.
pub const MODEL_IDENTIFIER: &str = "SafeHri";
/// The FMU's version (the crate's).
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
/// The authors, as in the copyright notice.
pub const AUTHOR: &str = "The safehri developers";
/// The copyright attribute.
pub const COPYRIGHT: &str = "Copyright (c) The safehri developers";
/// The license attribute (the crate's SPDX expression; LICENSE-MIT and LICENSE-APACHE).
pub const LICENSE: &str = env!("CARGO_PKG_LICENSE");
/// Default stop time of the DefaultExperiment (s).
pub const DEFAULT_STOP_TIME: f64 = 20.0;

const GUID_PLACEHOLDER: &str = "@GUID@";
const DATE_PLACEHOLDER: &str = "@DATE@";

fn fnv1a_128(bytes: &[u8]) -> u128 {
    const OFFSET: u128 = 0x6c62272e07bb014262b821756295c58d;
    const PRIME: u128 = 0x0000000001000000000000000000013B;
    bytes
        .iter()
        .fold(OFFSET, |h, b| (h ^ *b as u128).wrapping_mul(PRIME))
}

fn format_guid(h: u128) -> String {
    let hex = format!("{h:032x}");
    format!(
        "{{{}-{}-{}-{}-{}}}",
        &hex[0..8],
        &hex[8..12],
        &hex[12..16],
        &hex[16..20],
        &hex[20..32]
    )
}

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

/// The causality attribute.
pub fn causality_name(c: Causality) -> &'static str {
    match c {
        Causality::Parameter => "parameter",
        Causality::Input => "input",
        Causality::Output => "output",
    }
}

/// The variability attribute.
pub fn variability_name(v: Variability) -> &'static str {
    match v {
        Variability::Fixed => "fixed",
        Variability::Tunable => "tunable",
        Variability::Discrete => "discrete",
        Variability::Continuous => "continuous",
    }
}

/// The FMI `initial` attribute written for a variable (inputs have none).
pub fn initial(v: &Var) -> Option<&'static str> {
    match v.causality {
        Causality::Input => None,
        // Parameters: their start values.
        Causality::Parameter => Some("exact"),
        // Outputs: computed by the FMU (zero until the first fmi2DoStep), so not settable
        // and without a start value.
        Causality::Output => Some("calculated"),
    }
}

fn scalar_variable(out: &mut String, vr: usize, v: &Var) {
    let _ = write!(
        out,
        "    <ScalarVariable name=\"{}\" valueReference=\"{vr}\" description=\"{}\" causality=\"{}\" variability=\"{}\"",
        xml_escape(&v.name),
        xml_escape(&v.description),
        causality_name(v.causality),
        variability_name(v.variability),
    );
    if let Some(i) = initial(v) {
        let _ = write!(out, " initial=\"{i}\"");
    }
    out.push_str(">\n");
    let _ = write!(out, "      <{}", v.kind.name());
    if let Some(u) = v.unit {
        let _ = write!(out, " unit=\"{}\"", xml_escape(u));
    }
    let (min, max) = v.bounds();
    if let Some(m) = min {
        let _ = write!(out, " min=\"{}\"", bound_text(v.kind, m));
    }
    if let Some(m) = max {
        let _ = write!(out, " max=\"{}\"", bound_text(v.kind, m));
    }
    if let Some(s) = start_value(v) {
        let _ = write!(out, " start=\"{}\"", value_text(s));
    }
    if v.slot == Slot::ConfigText {
        // The `config` text starts empty: the defaults.
        out.push_str(" start=\"\"");
    }
    out.push_str("/>\n    </ScalarVariable>\n");
}

fn render(guid: &str, generated: &str) -> String {
    let c = Config::default();
    let mut s = String::with_capacity(24 * 1024);
    s.push_str("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    let _ = writeln!(
        s,
        "<fmiModelDescription fmiVersion=\"2.0\" modelName=\"{MODEL_IDENTIFIER}\" guid=\"{guid}\" \
description=\"safehri: safe exploration of human models during human-robot interaction (sampled controller, one agent step per control period dt)\" \
author=\"{AUTHOR}\" version=\"{VERSION}\" copyright=\"{}\" license=\"{}\" \
generationTool=\"safehri-fmu {VERSION}\" generationDateAndTime=\"{generated}\" \
variableNamingConvention=\"structured\" numberOfEventIndicators=\"0\">",
        xml_escape(COPYRIGHT),
        xml_escape(LICENSE)
    );
    let _ = writeln!(
        s,
        "  <CoSimulation modelIdentifier=\"{MODEL_IDENTIFIER}\" needsExecutionTool=\"false\" \
canHandleVariableCommunicationStepSize=\"false\" canInterpolateInputs=\"false\" maxOutputDerivativeOrder=\"0\" \
canRunAsynchronuously=\"false\" canBeInstantiatedOnlyOncePerProcess=\"false\" canNotUseMemoryManagementFunctions=\"true\" \
canGetAndSetFMUstate=\"true\" canSerializeFMUstate=\"true\" providesDirectionalDerivative=\"false\"/>"
    );
    s.push_str("  <UnitDefinitions>\n");
    for (name, base) in UNITS {
        let exponents: String = base
            .iter()
            .map(|(unit, e)| format!(" {unit}=\"{e}\""))
            .collect();
        let _ = writeln!(
            s,
            "    <Unit name=\"{}\">\n      <BaseUnit{exponents}/>\n    </Unit>",
            xml_escape(name)
        );
    }
    s.push_str("  </UnitDefinitions>\n  <LogCategories>\n");
    for (name, description) in LOG_CATEGORIES {
        let _ = writeln!(
            s,
            "    <Category name=\"{name}\" description=\"{}\"/>",
            xml_escape(description)
        );
    }
    s.push_str("  </LogCategories>\n");
    let _ = writeln!(
        s,
        "  <DefaultExperiment startTime=\"0.0\" stopTime=\"{}\" stepSize=\"{}\"/>",
        real_text(DEFAULT_STOP_TIME),
        real_text(c.dt)
    );
    s.push_str("  <ModelVariables>\n");
    for (vr, v) in VARIABLES.iter().enumerate() {
        let _ = writeln!(s, "    <!-- index {} -->", vr + 1);
        scalar_variable(&mut s, vr, v);
    }
    // Outputs change only in fmi2DoStep: setting an input changes no output at the same
    // communication point (no direct feedthrough), hence empty dependencies. Every output has
    // initial="calculated", so each is also an initial unknown, depending on nothing (zero
    // until the first step).
    s.push_str("  </ModelVariables>\n  <ModelStructure>\n");
    for section in ["Outputs", "InitialUnknowns"] {
        let _ = writeln!(s, "    <{section}>");
        for (k, v) in VARIABLES.iter().enumerate() {
            if v.causality == Causality::Output {
                let _ = writeln!(s, "      <Unknown index=\"{}\" dependencies=\"\"/>", k + 1);
            }
        }
        let _ = writeln!(s, "    </{section}>");
    }
    s.push_str("  </ModelStructure>\n</fmiModelDescription>\n");
    s
}

/// The GUID of this build's model description (computed once: the description of 32 person
/// slots is long, and every fmi2Instantiate checks the GUID).
pub fn guid() -> String {
    static GUID: std::sync::LazyLock<String> = std::sync::LazyLock::new(|| {
        format_guid(fnv1a_128(
            render(GUID_PLACEHOLDER, DATE_PLACEHOLDER).as_bytes(),
        ))
    });
    GUID.clone()
}

/// generationDateAndTime: `SOURCE_DATE_EPOCH` (seconds since 1970, for reproducible
/// archives) when it is set, otherwise now; UTC, to the second.
pub fn generation_date_and_time() -> String {
    date_and_time(std::env::var("SOURCE_DATE_EPOCH").ok().as_deref())
}

/// The time `epoch` (seconds since 1970, as text) names, or now when it is None or not a
/// number; UTC, to the second.
fn date_and_time(epoch: Option<&str>) -> String {
    let when = epoch
        .and_then(|s| s.trim().parse::<u64>().ok())
        .map(|secs| UNIX_EPOCH + Duration::from_secs(secs))
        .unwrap_or_else(SystemTime::now);
    humantime::format_rfc3339_seconds(when).to_string()
}

/// modelDescription.xml of this build, generated at `generated` (xs:dateTime text, as
/// `generation_date_and_time` gives).
pub fn model_description_xml(generated: &str) -> String {
    render(&guid(), &xml_escape(generated))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn guid_is_a_stable_hash_of_the_content_but_not_of_the_date() {
        let a = guid();
        assert_eq!(a, guid());
        assert_eq!(a.len(), 38);
        assert!(a.starts_with('{') && a.ends_with('}'));
        let xml = model_description_xml("2024-01-02T03:04:05Z");
        assert!(xml.contains(&format!("guid=\"{a}\"")));
        assert!(xml.contains("generationDateAndTime=\"2024-01-02T03:04:05Z\""));
        assert!(!xml.contains(GUID_PLACEHOLDER) && !xml.contains(DATE_PLACEHOLDER));
        // Another date, the same GUID; a one-byte change of the content, another hash.
        assert!(model_description_xml("2030-01-01T00:00:00Z").contains(&a));
        let other = format_guid(fnv1a_128(render("@GUID!", DATE_PLACEHOLDER).as_bytes()));
        assert_ne!(a, other);
    }

    /// The GUID against independent values: the hash against FNV-1a-128 test vectors
    /// (computed with Python's integers), and the GUID as the hash of the written XML with
    /// its GUID and date put back to the placeholders (python-demo/tests/test_fmu.py does the
    /// same on the packed FMU, with its own hash).
    #[test]
    fn guid_is_the_fnv1a_128_of_the_written_description() {
        assert_eq!(fnv1a_128(b""), 0x6c62272e07bb014262b821756295c58d);
        assert_eq!(fnv1a_128(b"a"), 0xd228cb696f1a8caf78912b704e4a8964);
        assert_eq!(fnv1a_128(b"foobar"), 0x343e1662793c64bf6f0d3597ba446f18);
        assert_eq!(
            format_guid(0x0123456789abcdef0011223344556677),
            "{01234567-89ab-cdef-0011-223344556677}"
        );
        let date = "2024-01-02T03:04:05Z";
        let xml = model_description_xml(date);
        let g = guid();
        let blank = xml
            .replacen(
                &format!("guid=\"{g}\""),
                &format!("guid=\"{GUID_PLACEHOLDER}\""),
                1,
            )
            .replacen(
                &format!("generationDateAndTime=\"{date}\""),
                &format!("generationDateAndTime=\"{DATE_PLACEHOLDER}\""),
                1,
            );
        assert_ne!(blank, xml);
        assert_eq!(format_guid(fnv1a_128(blank.as_bytes())), g);
    }

    #[test]
    fn generation_time_is_utc_to_the_second_and_honours_source_date_epoch() {
        assert_eq!(date_and_time(Some("0")), "1970-01-01T00:00:00Z");
        assert_eq!(date_and_time(Some("1700000000")), "2023-11-14T22:13:20Z");
        for now in [date_and_time(None), date_and_time(Some("soon"))] {
            assert_eq!(now.len(), "2024-01-02T03:04:05Z".len(), "{now}");
            assert!(now.ends_with('Z') && now.as_bytes()[10] == b'T', "{now}");
            assert!(now.as_str() > "2024", "{now}");
        }
    }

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
    }

    #[test]
    fn license_copyright_and_every_unit_used_is_defined() {
        let xml = model_description_xml("2024-01-02T03:04:05Z");
        assert!(xml.contains("license=\"MIT OR Apache-2.0\""));
        assert!(xml.contains("copyright=\"Copyright (c) The safehri developers\""));
        for v in VARIABLES.iter() {
            if let Some(u) = v.unit {
                assert!(UNITS.iter().any(|(n, _)| *n == u), "{}: {u}", v.name);
            }
        }
        for (name, _) in UNITS {
            assert!(
                VARIABLES.iter().any(|v| v.unit == Some(name)),
                "unit {name} is defined but unused"
            );
        }
    }

    #[test]
    fn start_values_in_the_xml_come_from_config_default() {
        let xml = model_description_xml("2024-01-02T03:04:05Z");
        let c = Config::default();
        assert!(
            xml.contains("name=\"dt\" valueReference=\"5\""),
            "dt is vr 5"
        );
        assert!(xml.contains(&format!("start=\"{}\"", real_text(c.safety.k_phi))));
        assert!(xml.contains(&format!("stepSize=\"{}\"", real_text(c.dt))));
        // Outputs: one Unknown each in Outputs and in InitialUnknowns, 1-based indices.
        let n_out = VARIABLES
            .iter()
            .filter(|v| v.causality == Causality::Output)
            .count();
        assert_eq!(xml.matches("<Unknown ").count(), 2 * n_out);
        let first = VARIABLES.iter().position(|v| v.name == "u.x").unwrap();
        assert!(xml.contains(&format!("<Unknown index=\"{}\"", first + 1)));
    }
}
