//! # safehri-fmi2
//!
//! SafeHri.fmu: the FMI 2.0 Co-Simulation glue over the version-neutral instance of
//! `safehri-fmu`. A sampled controller: `fmi2DoStep(t, h)` reads the inputs (robot, person
//! and goals at t), runs one agent step and leaves in the outputs the safe control for
//! [t, t+h].
//!
//! Modules, one FMI 2.0 concern each: [`types`] (the C types), [`calls`] (the standard's mode
//! names and the allowed-state table), `ffi` (the 34 `fmi2*` entry points, the logger and the
//! panic boundary), [`model_description`] (modelDescription.xml and its GUID),
//! [`documentation`] (the generated variable tables), `resource_uri` (fmuResourceLocation).
//! No math and no model state here: that is the instance's.
//! `cargo xtask fmu` builds the cdylib and packs `target/fmu/SafeHri.fmu`.

// Every unsafe block (the C boundary in `ffi`, the importer's logger, the tests calling the
// entry points) says why it holds. In the source rather than in Cargo.toml: `[lints]` there is
// `workspace = true`, which takes no other keys.
#![warn(clippy::undocumented_unsafe_blocks)]

pub mod calls;
pub mod documentation;
pub mod ffi;
pub mod model_description;
mod resource_uri;
pub mod types;

pub use documentation::documentation_html;
pub use model_description::{guid, model_description_xml};

#[cfg(test)]
mod tests;
