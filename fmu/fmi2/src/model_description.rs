//! modelDescription.xml, generated from the variable table and `Config::default()` (one source
//! of truth), and its GUID: a 128-bit FNV-1a hash of the description's own text (with the GUID
//! and generationDateAndTime attributes blank), so any change of a variable, a start value, a
//! bound or a capability changes it, and rebuilding the same model does not. The binary
//! computes the same GUID at fmi2Instantiate and refuses any other.

use safehri_fmu::description::*;
use safehri_fmu::text::{bound_text, value_text, xml_escape};
use safehri_fmu::types::Kind;
use safehri_fmu::variables::{start_value, Causality, Slot, Var, Variability, VARIABLES};
use std::fmt::Write;

/// modelIdentifier: the binary's name and the FMU's.
pub const MODEL_IDENTIFIER: &str = "SafeHri";

/// The FMI 2.0 type element of a variable of `kind`.
pub fn type_name(kind: Kind) -> &'static str {
    match kind {
        Kind::Real => "Real",
        Kind::Integer => "Integer",
        Kind::Boolean => "Boolean",
        Kind::String => "String",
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
    let _ = write!(out, "      <{}", type_name(v.kind));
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
    write_shared_sections(&mut s, "");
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
    static GUID: std::sync::LazyLock<String> =
        std::sync::LazyLock::new(|| token_of(&render(TOKEN_PLACEHOLDER, DATE_PLACEHOLDER)));
    GUID.clone()
}

/// modelDescription.xml of this build, generated at `generated` (xs:dateTime text, as
/// `generation_date_and_time` gives).
pub fn model_description_xml(generated: &str) -> String {
    render(&guid(), &xml_escape(generated))
}

#[cfg(test)]
mod tests {
    use super::*;
    use safehri::config::Config;
    use safehri_fmu::text::real_text;
    use safehri_fmu::variables::UNITS;

    #[test]
    fn guid_is_a_stable_hash_of_the_content_but_not_of_the_date() {
        let a = guid();
        assert_eq!(a, guid());
        assert_eq!(a.len(), 38);
        assert!(a.starts_with('{') && a.ends_with('}'));
        let xml = model_description_xml("2024-01-02T03:04:05Z");
        assert!(xml.contains(&format!("guid=\"{a}\"")));
        assert!(xml.contains("generationDateAndTime=\"2024-01-02T03:04:05Z\""));
        assert!(!xml.contains(TOKEN_PLACEHOLDER) && !xml.contains(DATE_PLACEHOLDER));
        // Another date, the same GUID; a one-byte change of the content, another hash.
        assert!(model_description_xml("2030-01-01T00:00:00Z").contains(&a));
        let other = token_of(&render("@GUID!", DATE_PLACEHOLDER));
        assert_ne!(a, other);
    }

    /// The GUID against an independent value: the hash of the written XML with
    /// its GUID and date put back to the placeholders (python-demo/tests/test_fmu.py does the
    /// same on the packed FMU, with its own hash).
    #[test]
    fn guid_is_the_fnv1a_128_of_the_written_description() {
        let date = "2024-01-02T03:04:05Z";
        let xml = model_description_xml(date);
        let g = guid();
        let blank = xml
            .replacen(
                &format!("guid=\"{g}\""),
                &format!("guid=\"{TOKEN_PLACEHOLDER}\""),
                1,
            )
            .replacen(
                &format!("generationDateAndTime=\"{date}\""),
                &format!("generationDateAndTime=\"{DATE_PLACEHOLDER}\""),
                1,
            );
        assert_ne!(blank, xml);
        assert_eq!(token_of(&blank), g);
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
