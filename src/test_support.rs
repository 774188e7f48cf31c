//! Helpers of the in-crate unit tests (compiled for `cargo test` only).

/// The tests' seeded generator: one step of a 64-bit LCG on `state`, mapped to [-1, 1). The
/// same seed gives the same draws in every test, so their cases are fixed.
pub(crate) fn lcg(state: &mut u64) -> f64 {
    *state = state
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    ((*state >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
}
