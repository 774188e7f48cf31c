//! # safehri-fmu
//!
//! SafeHri.fmu: an FMI 2.0 Co-Simulation FMU over safehri's [`safehri::any_agent::AnyAgent`].
//! A sampled controller: `fmi2DoStep(t, h)` reads the inputs (robot, person and goals at t),
//! runs one agent step and leaves in the outputs the safe control for [t, t+h].
//!
//! Layers: [`variables`] (the contract: names, types, start values from `Config::default()`),
//! [`model_description`] (modelDescription.xml and its GUID), `instance` (state machine and
//! values), `ffi` (the 34 `fmi2*` entry points, panic boundary). No math here.
//! `cargo xtask fmu` builds the cdylib and packs `target/fmu/SafeHri.fmu`.

pub mod ffi;
pub mod instance;
pub mod model_description;
pub mod types;
mod uri;
pub mod variables;

pub use model_description::{documentation_html, guid, model_description_xml};

#[cfg(test)]
mod tests;
