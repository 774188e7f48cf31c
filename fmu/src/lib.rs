//! # safehri-fmu
//!
//! SafeHri.fmu: an FMI 2.0 Co-Simulation FMU over safehri's [`safehri::any_agent::AnyAgent`].
//! A sampled controller: `fmi2DoStep(t, h)` reads the inputs (robot, person and goals at t),
//! runs one agent step and leaves in the outputs the safe control for [t, t+h].
//!
//! Modules, one FMI concern each: [`variables`] and [`parameters`] (the contract: names,
//! types, bounds, start values from `Config::default()`), [`model_description`]
//! (modelDescription.xml and its GUID), [`documentation`] (the generated variable tables), [`state_machine`] (modes and the allowed-state table),
//! [`instance`] (an instance and its lifecycle), [`values`] (get/set), [`stepping`]
//! (fmi2DoStep), [`snapshot`] (FMU states), [`logging`] (the importer's logger), `ffi` (the 34
//! `fmi2*` entry points and the panic boundary). No math here.
//! `cargo xtask fmu` builds the cdylib and packs `target/fmu/SafeHri.fmu`.

// Every unsafe block (the C boundary in `ffi`, the importer's logger, the tests calling the
// entry points) says why it holds. In the source rather than in Cargo.toml: `[lints]` there is
// `workspace = true`, which takes no other keys.
#![warn(clippy::undocumented_unsafe_blocks)]

pub mod documentation;
pub mod ffi;
pub mod instance;
pub mod logging;
pub mod model_description;
pub mod parameters;
mod resource_uri;
pub mod snapshot;
pub mod state_machine;
pub mod stepping;
pub mod types;
pub mod values;
pub mod variables;

pub use documentation::documentation_html;
pub use model_description::{guid, model_description_xml};

#[cfg(test)]
mod tests;
