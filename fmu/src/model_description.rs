//! modelDescription.xml, generated from the variable table and `Config::default()` (one source
//! of truth), and its GUID: a 128-bit FNV-1a hash of the description's own text (with the GUID
//! attribute blank), so any change of a variable, a start value or a capability changes it.
//! The binary computes the same text and GUID at fmi2Instantiate and refuses any other GUID.

use crate::variables::{start_value, Causality, Kind, Value, Var, Variability, VARIABLES};
use safehri::config::Config;
use std::fmt::Write;

/// modelIdentifier: the binary's name and the FMU's.
pub const MODEL_IDENTIFIER: &str = "SafeHri";
/// The FMU's version (the crate's).
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
pub use crate::logging::LOG_CATEGORIES;
/// Default stop time of the DefaultExperiment (s).
pub const DEFAULT_STOP_TIME: f64 = 20.0;

const GUID_PLACEHOLDER: &str = "@GUID@";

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

/// A value as the model description writes it (shortest text that parses back exactly).
pub fn value_text(v: Value) -> String {
    match v {
        Value::Real(x) => format!("{x:?}"),
        Value::Integer(i) => i.to_string(),
        Value::Boolean(b) => b.to_string(),
    }
}

fn kind_name(k: Kind) -> &'static str {
    match k {
        Kind::Real => "Real",
        Kind::Integer => "Integer",
        Kind::Boolean => "Boolean",
    }
}

fn causality_name(c: Causality) -> &'static str {
    match c {
        Causality::Parameter => "parameter",
        Causality::Input => "input",
        Causality::Output => "output",
    }
}

fn variability_name(v: Variability) -> &'static str {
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
        xml_escape(v.name),
        xml_escape(v.description),
        causality_name(v.causality),
        variability_name(v.variability),
    );
    if let Some(i) = initial(v) {
        let _ = write!(out, " initial=\"{i}\"");
    }
    out.push_str(">\n");
    let _ = write!(out, "      <{}", kind_name(v.kind));
    let bound = |x: f64| match v.kind {
        Kind::Integer => format!("{}", x as i64),
        _ => format!("{x:?}"),
    };
    if let Some(u) = v.unit {
        let _ = write!(out, " unit=\"{}\"", xml_escape(u));
    }
    if let Some(m) = v.min {
        let _ = write!(out, " min=\"{}\"", bound(m));
    }
    if let Some(m) = v.max {
        let _ = write!(out, " max=\"{}\"", bound(m));
    }
    if initial(v) != Some("calculated") {
        let _ = write!(out, " start=\"{}\"", value_text(start_value(v)));
    }
    out.push_str("/>\n");
    out.push_str("    </ScalarVariable>\n");
}

fn render(guid: &str) -> String {
    let c = Config::default();
    let mut s = String::with_capacity(16 * 1024);
    s.push_str("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    let _ = writeln!(
        s,
        "<fmiModelDescription fmiVersion=\"2.0\" modelName=\"{MODEL_IDENTIFIER}\" guid=\"{guid}\" \
description=\"safehri: safe exploration of human models during human-robot interaction (sampled controller, one step per control period dt)\" \
author=\"safehri developers\" version=\"{VERSION}\" generationTool=\"safehri-fmu {VERSION}\" \
variableNamingConvention=\"structured\" numberOfEventIndicators=\"0\">"
    );
    let _ = writeln!(
        s,
        "  <CoSimulation modelIdentifier=\"{MODEL_IDENTIFIER}\" needsExecutionTool=\"false\" \
canHandleVariableCommunicationStepSize=\"false\" canInterpolateInputs=\"false\" maxOutputDerivativeOrder=\"0\" \
canRunAsynchronuously=\"false\" canBeInstantiatedOnlyOncePerProcess=\"false\" canNotUseMemoryManagementFunctions=\"true\" \
canGetAndSetFMUstate=\"true\" canSerializeFMUstate=\"true\" providesDirectionalDerivative=\"false\"/>"
    );
    s.push_str("  <UnitDefinitions>\n");
    for (name, base) in [
        ("m", "m=\"1\""),
        ("m/s", "m=\"1\" s=\"-1\""),
        ("m/s2", "m=\"1\" s=\"-2\""),
        ("s", "s=\"1\""),
        ("1/s", "s=\"-1\""),
        ("1/s2", "s=\"-2\""),
    ] {
        let _ = writeln!(
            s,
            "    <Unit name=\"{}\">\n      <BaseUnit {base}/>\n    </Unit>",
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
        "  <DefaultExperiment startTime=\"0.0\" stopTime=\"{DEFAULT_STOP_TIME:?}\" stepSize=\"{:?}\"/>",
        c.dt
    );
    s.push_str("  <ModelVariables>\n");
    for (vr, v) in VARIABLES.iter().enumerate() {
        let _ = writeln!(s, "    <!-- index {} -->", vr + 1);
        scalar_variable(&mut s, vr, v);
    }
    s.push_str("  </ModelVariables>\n  <ModelStructure>\n    <Outputs>\n");
    // Outputs change only in fmi2DoStep: setting an input changes no output at the same
    // communication point (no direct feedthrough), hence empty dependencies.
    for (k, v) in VARIABLES.iter().enumerate() {
        if v.causality == Causality::Output {
            let _ = writeln!(s, "      <Unknown index=\"{}\" dependencies=\"\"/>", k + 1);
        }
    }
    // Every output has initial="calculated": each is an initial unknown, and depends on
    // nothing (zero until the first step).
    s.push_str("    </Outputs>\n    <InitialUnknowns>\n");
    for (k, v) in VARIABLES.iter().enumerate() {
        if v.causality == Causality::Output {
            let _ = writeln!(s, "      <Unknown index=\"{}\" dependencies=\"\"/>", k + 1);
        }
    }
    s.push_str("    </InitialUnknowns>\n  </ModelStructure>\n</fmiModelDescription>\n");
    s
}

/// The GUID of this build's model description.
pub fn guid() -> String {
    format_guid(fnv1a_128(render(GUID_PLACEHOLDER).as_bytes()))
}

/// modelDescription.xml of this build.
pub fn model_description_xml() -> String {
    render(&guid())
}

/// documentation/index.html: the variable table.
pub fn documentation_html() -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>SafeHri.fmu</title></head><body>\n\
<h1>SafeHri.fmu {VERSION}</h1>\n<p>FMI 2.0 Co-Simulation FMU of safehri. A sampled controller: \
fmi2DoStep(t, h) reads the inputs (the states at t), runs one step of the agent, and the outputs \
then hold the control to apply over [t, t+h]. h must equal the parameter dt. GUID {}.</p>\n\
<table border=\"1\"><tr><th>vr</th><th>name</th><th>type</th><th>causality</th><th>variability</th><th>start</th><th>unit</th><th>description</th></tr>",
        guid()
    );
    for (vr, v) in VARIABLES.iter().enumerate() {
        let _ = writeln!(
            s,
            "<tr><td>{vr}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            xml_escape(v.name),
            kind_name(v.kind),
            causality_name(v.causality),
            variability_name(v.variability),
            value_text(start_value(v)),
            v.unit.map(xml_escape).unwrap_or_default(),
            xml_escape(v.description)
        );
    }
    s.push_str("</table>\n</body></html>\n");
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn guid_is_a_stable_hash_of_the_content() {
        let a = guid();
        assert_eq!(a, guid());
        assert_eq!(a.len(), 38);
        assert!(a.starts_with('{') && a.ends_with('}'));
        let xml = model_description_xml();
        assert!(xml.contains(&format!("guid=\"{a}\"")));
        assert!(!xml.contains(GUID_PLACEHOLDER));
        // A one-byte change of the content changes the hash.
        let other = format_guid(fnv1a_128(render("@GUID!").as_bytes()));
        assert_ne!(a, other);
    }

    #[test]
    fn start_values_in_the_xml_come_from_config_default() {
        let xml = model_description_xml();
        let c = Config::default();
        assert!(
            xml.contains("name=\"dt\" valueReference=\"5\""),
            "dt is vr 5"
        );
        assert!(xml.contains(&format!("start=\"{:?}\"", c.safety.k_phi)));
        assert!(xml.contains(&format!("stepSize=\"{:?}\"", c.dt)));
        // Outputs: one Unknown each, 1-based indices.
        let n_out = VARIABLES
            .iter()
            .filter(|v| v.causality == Causality::Output)
            .count();
        assert_eq!(xml.matches("<Unknown ").count(), 2 * n_out);
        let first = VARIABLES.iter().position(|v| v.name == "u.x").unwrap();
        assert!(xml.contains(&format!("<Unknown index=\"{}\"", first + 1)));
    }
}
