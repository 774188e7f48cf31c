//! The FMI 3.0 modelDescription.xml, generated from the same variable table and
//! `Config::default()` as the FMI 2.0 one, with the per-person variables as arrays of
//! dimension `humans`; and its instantiationToken (the hash of the description, as the FMI
//! 2.0 GUID). The binary computes the same token at instantiation and refuses any other.

use crate::variables::{Elements, Var3, HUMANS_VR, VARIABLES3};
use safehri::config::Config;
use safehri_fmu::description::*;
use safehri_fmu::text::{bound_text, value_text, xml_escape};
use safehri_fmu::types::Value;
use safehri_fmu::variables::{start_value, Causality, Slot, Variability, UNITS};
use std::fmt::Write;

/// modelIdentifier: the binary's name (SafeHri3.so) and the FMU's.
pub const MODEL_IDENTIFIER: &str = "SafeHri3";

/// The variability attribute (FMI 3.0 allows continuous for Float64 only; the others are
/// discrete, as the table has them).
fn variability(v: &Var3) -> &'static str {
    match v.first.map(|f| f.variability) {
        None => "continuous",
        Some(Variability::Fixed) => "fixed",
        Some(Variability::Tunable) => "tunable",
        Some(Variability::Discrete) => "discrete",
        Some(Variability::Continuous) => "continuous",
    }
}

/// The `initial` attribute (inputs and the independent variable have none).
pub fn initial(v: &Var3) -> Option<&'static str> {
    match v.first.map(|f| f.causality) {
        Some(Causality::Parameter) => Some("exact"),
        Some(Causality::Output) => Some("calculated"),
        _ => None,
    }
}

/// The start value's text: one value for a scalar, the first `humans` (its start value)
/// elements' values for an array.
pub fn start_text(v: &Var3) -> Option<String> {
    let first = v.first?;
    let text = |x: Value| match x {
        Value::Boolean(b) => b.to_string(),
        other => value_text(other),
    };
    let humans = Config::default().humans;
    match &v.elements {
        Elements::Time => None,
        Elements::Scalar(_) => start_value(first).map(text),
        Elements::PerPerson(refs) => {
            let values: Option<Vec<String>> = refs[..humans]
                .iter()
                .map(|i| start_value(&safehri_fmu::variables::VARIABLES[*i as usize]).map(text))
                .collect();
            values.map(|vs| vs.join(" "))
        }
    }
}

fn variable(out: &mut String, vr: usize, v: &Var3) {
    let _ = write!(
        out,
        "    <{} name=\"{}\" valueReference=\"{vr}\" description=\"{}\" causality=\"{}\" variability=\"{}\"",
        v.ty.name(),
        xml_escape(&v.name),
        xml_escape(&v.description),
        v.causality(),
        variability(v),
    );
    if let Some(i) = initial(v) {
        let _ = write!(out, " initial=\"{i}\"");
    }
    if let Some(f) = v.first {
        if let Some(u) = f.unit {
            let _ = write!(out, " declaredType=\"{}\"", xml_escape(&unit_type(u)));
        }
        let (min, max) = f.bounds();
        if let Some(m) = min {
            let _ = write!(out, " min=\"{}\"", bound_text(f.kind, m));
        }
        if let Some(m) = max {
            let _ = write!(out, " max=\"{}\"", bound_text(f.kind, m));
        }
    }
    let is_text = v.first.is_some_and(|f| f.slot == Slot::ConfigText);
    match start_text(v) {
        Some(s) if !is_text => {
            let _ = write!(out, " start=\"{}\"", xml_escape(&s));
        }
        _ => {}
    }
    if is_text {
        // The `config` text starts empty: the defaults.
        out.push_str(">\n      <Start value=\"\"/>\n");
        let _ = writeln!(out, "    </{}>", v.ty.name());
    } else if v.is_array() {
        let _ = writeln!(
            out,
            ">\n      <Dimension valueReference=\"{}\"/>",
            *HUMANS_VR
        );
        let _ = writeln!(out, "    </{}>", v.ty.name());
    } else {
        out.push_str("/>\n");
    }
}

/// The Float64Type that carries unit `u` (units go through TypeDefinitions, as in the
/// modelica Reference-FMUs: importers that read no `unit` on a variable, rust-fmi among them,
/// take the declared type's).
fn unit_type(u: &str) -> String {
    format!("Float64 in {u}")
}

/// TypeDefinitions: one Float64Type per unit of UnitDefinitions.
fn type_definitions() -> String {
    let mut s = String::from("  <TypeDefinitions>\n");
    for (unit, _) in UNITS {
        let _ = writeln!(
            s,
            "    <Float64Type name=\"{}\" unit=\"{}\"/>",
            xml_escape(&unit_type(unit)),
            xml_escape(unit)
        );
    }
    s.push_str("  </TypeDefinitions>\n");
    s
}

fn render(token: &str, generated: &str) -> String {
    let mut s = String::with_capacity(64 * 1024);
    s.push_str("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    let _ = writeln!(
        s,
        "<fmiModelDescription fmiVersion=\"3.0\" modelName=\"{MODEL_IDENTIFIER}\" instantiationToken=\"{token}\" \
description=\"safehri: safe exploration of human models during human-robot interaction (sampled controller, one agent step per control period dt; the people as arrays of dimension humans)\" \
author=\"{AUTHOR}\" version=\"{VERSION}\" copyright=\"{}\" license=\"{}\" \
generationTool=\"safehri-fmi3 {VERSION}\" generationDateAndTime=\"{generated}\" \
variableNamingConvention=\"structured\">",
        xml_escape(COPYRIGHT),
        xml_escape(LICENSE)
    );
    let _ = writeln!(
        s,
        "  <CoSimulation modelIdentifier=\"{MODEL_IDENTIFIER}\" needsExecutionTool=\"false\" \
canBeInstantiatedOnlyOncePerProcess=\"false\" canGetAndSetFMUState=\"true\" canSerializeFMUState=\"true\" \
providesDirectionalDerivatives=\"false\" providesAdjointDerivatives=\"false\" providesPerElementDependencies=\"false\" \
canHandleVariableCommunicationStepSize=\"false\" maxOutputDerivativeOrder=\"0\" providesIntermediateUpdate=\"false\" \
mightReturnEarlyFromDoStep=\"false\" canReturnEarlyAfterIntermediateUpdate=\"false\" hasEventMode=\"false\" \
providesEvaluateDiscreteStates=\"false\"/>"
    );
    write_shared_sections(&mut s, &type_definitions());
    s.push_str("  <ModelVariables>\n");
    for (vr, v) in VARIABLES3.iter().enumerate() {
        variable(&mut s, vr, v);
    }
    // Outputs change only in fmi3DoStep: no output depends on an input at the same
    // communication point, hence empty dependencies; each is an initial unknown (calculated).
    s.push_str("  </ModelVariables>\n  <ModelStructure>\n");
    for element in ["Output", "InitialUnknown"] {
        for (vr, v) in VARIABLES3.iter().enumerate() {
            if v.causality() == "output" {
                let _ = writeln!(
                    s,
                    "    <{element} valueReference=\"{vr}\" dependencies=\"\"/>"
                );
            }
        }
    }
    s.push_str("  </ModelStructure>\n</fmiModelDescription>\n");
    s
}

/// The instantiationToken of this build's model description (computed once).
pub fn instantiation_token() -> String {
    static TOKEN: std::sync::LazyLock<String> =
        std::sync::LazyLock::new(|| token_of(&render(TOKEN_PLACEHOLDER, DATE_PLACEHOLDER)));
    TOKEN.clone()
}

/// modelDescription.xml of this build, generated at `generated` (xs:dateTime text).
pub fn model_description_xml(generated: &str) -> String {
    render(&instantiation_token(), &xml_escape(generated))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_token_is_the_hash_of_the_written_description_and_not_of_its_date() {
        let date = "2024-01-02T03:04:05Z";
        let xml = model_description_xml(date);
        let t = instantiation_token();
        assert!(xml.contains(&format!("instantiationToken=\"{t}\"")));
        assert!(model_description_xml("2030-01-01T00:00:00Z").contains(&t));
        let blank = xml
            .replacen(&t, TOKEN_PLACEHOLDER, 1)
            .replacen(date, DATE_PLACEHOLDER, 1);
        assert_eq!(token_of(&blank), t);
    }

    #[test]
    fn arrays_have_the_humans_dimension_and_one_start_value_per_default_person() {
        let xml = model_description_xml("2024-01-02T03:04:05Z");
        let humans = format!("<Dimension valueReference=\"{}\"/>", *HUMANS_VR);
        let arrays = VARIABLES3.iter().filter(|v| v.is_array()).count();
        assert_eq!(xml.matches(&humans).count(), arrays);
        assert!(arrays >= 20, "{arrays} arrays");
        assert!(xml.contains("<UInt64 name=\"humans\""));
        assert!(xml.contains("causality=\"structuralParameter\""));
        assert!(xml.contains("name=\"human.y\""));
        assert_eq!(Config::default().humans, 1);
        let y = VARIABLES3.iter().find(|v| v.name == "human.y").unwrap();
        assert_eq!(start_text(y).as_deref(), Some("3.0"));
        assert!(xml.contains("<Float64 name=\"time\" valueReference=\"0\""));
    }
}
