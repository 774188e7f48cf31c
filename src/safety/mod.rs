//! Safety monitor: the safe set algorithm (paper Section III-C) with the 3-sigma robust
//! constraint and the QP projection of the reference control.

pub mod active_set;
pub mod backstop;
pub mod belief;
pub mod fallback;
pub mod index;
pub mod monitor;
pub mod qp;
pub mod reachable;

pub use index::{Halfspace, IndexParams, SafetyEval};
pub use monitor::{MonitorReport, SafetyMonitor};
