//! # safehri-fmu
//!
//! The version-neutral FMU instance over safehri's [`safehri::any_agent::AnyAgent`], shared by
//! the FMI 2.0 glue (`safehri-fmi2`, SafeHri.fmu) and the FMI 3.0 glue (`safehri-fmi3`,
//! SafeHri3.fmu), in the way the modelica Reference-FMUs keep the model apart from each
//! standard's functions. A sampled controller: DoStep(t, h) reads the inputs (robot, people
//! and goals at t), runs one agent step and leaves in the outputs the safe control for
//! [t, t+h].
//!
//! Modules, one concern each, none naming a standard in its types: [`variables`] and
//! [`parameters`] (the contract: names, types, bounds, start values from
//! `Config::default()`), [`types`] (values), [`mode`] (the modes), [`instance`] (an instance
//! and its lifecycle), [`values`] (get/set), [`stepping`] (DoStep), [`snapshot`] (FMU states),
//! [`logging`] (the importer's logger behind a sink), [`description`] and [`text`] (what both
//! model descriptions state and how they write values). No math here, and no C entry point:
//! those are the glue crates'.

pub mod boundary;
pub mod description;
pub mod instance;
pub mod logging;
pub mod mode;
pub mod parameters;
pub mod snapshot;
pub mod stepping;
pub mod text;
pub mod types;
pub mod values;
pub mod variables;
