//! # safehri-fmi3
//!
//! SafeHri3.fmu: the FMI 3.0 Co-Simulation glue over the version-neutral instance of
//! `safehri-fmu`, beside the FMI 2.0 one (`safehri-fmi2`). The people are arrays whose one
//! dimension is the structural parameter `humans` (`human.x` is FMI 2.0's `human[i].x` for
//! i = 1..humans); robot inputs, outputs and parameters are the same scalars under the same
//! names. Every function of fmi3FunctionTypes.h is exported and none aborts: what the FMU does
//! not have (event mode, clocks, Model Exchange, Scheduled Execution) is refused with a message.
//!
//! Modules, one FMI 3.0 concern each: [`types`] (the C types), [`calls`] (mode names and the
//! allowed-state table), [`variables`] (the arrays over the neutral scalar table), `ffi` (the
//! entry points), [`model_description`] (modelDescription.xml and its instantiationToken),
//! [`documentation`] (the generated variable table). No math and no model state here.

// Every unsafe block says why it holds (as in the FMI 2.0 glue).
#![warn(clippy::undocumented_unsafe_blocks)]

pub mod calls;
pub mod documentation;
pub mod ffi;
pub mod model_description;
pub mod types;
pub mod variables;

#[cfg(test)]
mod tests;
