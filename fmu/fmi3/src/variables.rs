//! The FMI 3.0 variables: the version-neutral scalar table (`safehri_fmu::variables`) with
//! the per-person scalars grouped into arrays whose one dimension is the structural parameter
//! `humans`, and without the first release's aliases. The naming rule: FMI 2.0's
//! `human[i].x` is element i of FMI 3.0's `human.x` (the name without the index); where that
//! name is already a step-level output (`phi`, `distance`, `lambda_sea`), the per-person array
//! is `human.` + the name (`human.phi`, `human.distance`, `human.lambda_sea`). Value reference
//! 0 is the independent variable `time`; the others follow in the scalar table's order.

use safehri_fmu::types::Kind;
use safehri_fmu::variables::{Causality, Var, VARIABLES};
use std::collections::BTreeMap;
use std::sync::LazyLock;

/// The FMI 3.0 type of a variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Type3 {
    /// fmi3Float64.
    Float64,
    /// fmi3Int32.
    Int32,
    /// fmi3UInt64 (the structural parameter `humans`).
    UInt64,
    /// fmi3Boolean.
    Boolean,
    /// fmi3String.
    String,
}

impl Type3 {
    /// The type's element name in the model description (and in messages).
    pub fn name(self) -> &'static str {
        match self {
            Type3::Float64 => "Float64",
            Type3::Int32 => "Int32",
            Type3::UInt64 => "UInt64",
            Type3::Boolean => "Boolean",
            Type3::String => "String",
        }
    }
}

/// What an FMI 3.0 variable holds.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Elements {
    /// The FMU's time (the independent variable).
    Time,
    /// One scalar of the neutral table (its position there).
    Scalar(u32),
    /// One scalar per person slot (their positions in the neutral table); the first
    /// `humans` are the array's elements.
    PerPerson(Vec<u32>),
}

/// One FMI 3.0 variable.
#[derive(Clone, Debug)]
pub struct Var3 {
    /// Its name.
    pub name: String,
    /// Its FMI 3.0 type.
    pub ty: Type3,
    /// The scalar it stands for (for an array: person slot 1's), whose causality,
    /// variability, unit, bounds and start value it has.
    pub first: Option<&'static Var>,
    /// Its description.
    pub description: String,
    /// Where its values are.
    pub elements: Elements,
}

impl Var3 {
    /// The FMI 3.0 causality attribute.
    pub fn causality(&self) -> &'static str {
        match (self.first, &self.elements) {
            (None, _) => "independent",
            (Some(v), _) if v.stem == "humans" => "structuralParameter",
            (Some(v), _) => match v.causality {
                Causality::Parameter => "parameter",
                Causality::Input => "input",
                Causality::Output => "output",
            },
        }
    }

    /// Whether this is an array over the person slots.
    pub fn is_array(&self) -> bool {
        matches!(self.elements, Elements::PerPerson(_))
    }
}

fn type_of(v: &Var) -> Type3 {
    match v.kind {
        Kind::Real => Type3::Float64,
        Kind::Integer if v.stem == "humans" => Type3::UInt64,
        Kind::Integer => Type3::Int32,
        Kind::Boolean => Type3::Boolean,
        Kind::String => Type3::String,
    }
}

/// The FMI 3.0 name of the array of per-person scalars named `stem` (the rule above).
pub fn array_name(stem: &str) -> String {
    let clashes = VARIABLES
        .iter()
        .any(|v| v.person.is_none() && !v.legacy_alias && v.name == stem);
    if clashes {
        format!("human.{stem}")
    } else {
        stem.to_string()
    }
}

/// Person slot 1's description, said of every element.
fn array_description(first: &Var) -> String {
    let d = first
        .description
        .replace("Person 1 ", "Each person's ")
        .replace("(person 1)", "(one element per person)")
        .replace("slot 1", "slot i")
        .replace("[1]", "[i]");
    format!("{d} (element i: person slot i; FMI 2.0 names it with [i])")
}

fn build() -> Vec<Var3> {
    // The scalars of each per-person stem, by slot, in one pass over the table.
    let mut slots: BTreeMap<&str, Vec<u32>> = BTreeMap::new();
    for (i, v) in VARIABLES.iter().enumerate() {
        if let Some(p) = v.person {
            let refs = slots.entry(v.stem.as_str()).or_default();
            assert_eq!(refs.len(), p, "{}: slots in order", v.name);
            refs.push(i as u32);
        }
    }
    let mut out = vec![Var3 {
        name: "time".into(),
        ty: Type3::Float64,
        first: None,
        description: "Simulation time".into(),
        elements: Elements::Time,
    }];
    for (i, v) in VARIABLES.iter().enumerate() {
        if v.legacy_alias {
            continue;
        }
        match v.person {
            None => out.push(Var3 {
                name: v.name.clone(),
                ty: type_of(v),
                first: Some(v),
                description: v.description.clone(),
                elements: Elements::Scalar(i as u32),
            }),
            Some(0) => out.push(Var3 {
                name: array_name(&v.stem),
                ty: type_of(v),
                first: Some(v),
                description: array_description(v),
                elements: Elements::PerPerson(slots[v.stem.as_str()].clone()),
            }),
            Some(_) => {}
        }
    }
    out
}

/// Every FMI 3.0 variable, in value-reference order.
pub static VARIABLES3: LazyLock<Vec<Var3>> = LazyLock::new(build);

/// The value reference of the structural parameter `humans` (the arrays' dimension).
pub static HUMANS_VR: LazyLock<u32> = LazyLock::new(|| vr3_of("humans").expect("humans"));

/// The variable with value reference `vr`.
pub fn by_vr3(vr: u32) -> Option<&'static Var3> {
    VARIABLES3.get(vr as usize)
}

/// The value reference of the FMI 3.0 variable `name`.
pub fn vr3_of(name: &str) -> Option<u32> {
    VARIABLES3
        .iter()
        .position(|v| v.name == name)
        .map(|i| i as u32)
}

#[cfg(test)]
mod tests {
    use super::*;
    use safehri_fmu::variables::{vr_of, FMU_MAX_HUMANS};

    #[test]
    fn every_scalar_but_the_aliases_is_one_variable_or_one_element_and_names_are_unique() {
        let mut seen = vec![0usize; VARIABLES.len()];
        for v in VARIABLES3.iter() {
            match &v.elements {
                Elements::Time => assert_eq!(v.name, "time"),
                Elements::Scalar(i) => seen[*i as usize] += 1,
                Elements::PerPerson(refs) => {
                    assert_eq!(refs.len(), FMU_MAX_HUMANS);
                    for (p, i) in refs.iter().enumerate() {
                        assert_eq!(VARIABLES[*i as usize].person, Some(p), "{}", v.name);
                        seen[*i as usize] += 1;
                    }
                }
            }
        }
        for (i, v) in VARIABLES.iter().enumerate() {
            assert_eq!(seen[i], usize::from(!v.legacy_alias), "{}", v.name);
        }
        let mut names: Vec<&str> = VARIABLES3.iter().map(|v| v.name.as_str()).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), VARIABLES3.len());
    }

    /// The contract users rely on: FMI 2.0's `human[i].x` is element i of `human.x`, and so
    /// on for every per-person variable; the step-level `phi` stays a scalar.
    #[test]
    fn fmi2_indexed_names_are_the_elements_of_the_fmi3_arrays() {
        for (array, fmi2) in [
            ("human.x", "human[3].x"),
            ("human.vy", "human[3].vy"),
            ("human_goal.x", "human_goal[3].x"),
            ("human_goal.y", "human_goal[3].y"),
            ("human_goal.known", "human_goal[3].known"),
            ("human.present", "human[3].present"),
            ("human_id", "human_id[3]"),
            ("human_pred.vx", "human_pred[3].vx"),
            ("human_pred_std.y", "human_pred_std[3].y"),
            ("human.distance", "distance[3]"),
            ("human.phi", "phi[3]"),
            ("prediction_error", "prediction_error[3]"),
        ] {
            let v = by_vr3(vr3_of(array).expect(array)).unwrap();
            let Elements::PerPerson(refs) = &v.elements else {
                panic!("{array} is not an array")
            };
            assert_eq!(Some(refs[2]), vr_of(fmi2), "{array}");
        }
        for scalar in [
            "phi", "distance", "u.x", "robot.x", "dt", "config", "humans",
        ] {
            let v = by_vr3(vr3_of(scalar).expect(scalar)).unwrap();
            assert!(!v.is_array(), "{scalar}");
        }
        assert_eq!(
            by_vr3(*HUMANS_VR).unwrap().causality(),
            "structuralParameter"
        );
        assert_eq!(by_vr3(*HUMANS_VR).unwrap().ty, Type3::UInt64);
        assert!(vr3_of("safety_active").is_none() && vr3_of("human_pred.x").is_some());
    }
}
