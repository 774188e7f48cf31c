//! Experiments (filled next).
