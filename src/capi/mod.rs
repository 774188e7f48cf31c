//! The C ABI: opaque handles (`SafeHriConfig`, `SafeHriAgent`), a `SafeHriStatus` from every
//! fallible call, a panic boundary on every entry point, and `safehri_last_error` for the text.
//! `include/safehri.h` is generated from these sources by cbindgen (see `cbindgen.toml` and
//! `tests/header.rs`). The layer only translates and validates pointers: the math lives in
//! `AnyAgent` and below.
//!
//! Rules of the ABI (also in the header and the README):
//! - the caller owns every buffer it passes; the library never keeps a caller pointer past
//!   the call, and what it allocates is released only by a `safehri_*_free` function;
//! - a failed call changes nothing (except the last-error text), and the handle stays usable;
//! - `safehri_last_error` is per thread: the message of the latest failed call on the calling
//!   thread. The library has no process-wide mutable state;
//! - a handle may move between threads but must not be used by two threads at once; distinct
//!   handles are independent;
//! - changes are additive: existing functions, structs, fields and status values never
//!   change; `SAFEHRI_ABI_VERSION` counts additions.

// Every unsafe block of the C boundary says why it holds.
#![warn(clippy::undocumented_unsafe_blocks)]

mod agent;
mod boundary;
mod config;
mod state;

pub use agent::*;
pub use boundary::SafeHriStatus;
pub use config::*;
pub use state::*;

use boundary::guard_void;
use std::ffi::c_char;

/// Version of the C ABI: 1 for the first release, incremented when functions, types or status
/// values are added (nothing is ever removed or changed). 2: per-person outputs
/// (`SafeHriHumanOutput`, `safehri_agent_human_output`) and `safehri_output_value`.
/// 3: `SAFEHRI_STATUS_NUMERICAL`, integrity-checked saved state (version 3 bytes).
/// 4: presence per slot (`safehri_agent_set_present`, `safehri_agent_get_present`) and
/// `SAFEHRI_MAX_HUMANS`. 5: people whose goal is unknown (`safehri_agent_set_goal_known`,
/// `safehri_agent_get_goal_known`).
pub const SAFEHRI_ABI_VERSION: u32 = 5;

/// Largest number of people (slots) one agent guards: the largest `humans` of a
/// configuration, and of `SafeHriDims.humans` (ABI 4; the limit was 32 before).
pub const SAFEHRI_MAX_HUMANS: usize = 128;

/// `human` argument of `safehri_output_value` for the step-level value of a channel name that
/// is also per-person (for example "distance", the smallest).
pub const SAFEHRI_ALL_HUMANS: u32 = u32::MAX;

/// Largest position dimension D (spatial agents): the length of the position-sized arrays of
/// `SafeHriOutput`.
pub const SAFEHRI_MAX_POS: usize = 3;

/// Largest state dimension 2D (spatial agents): the length of the state-sized arrays of
/// `SafeHriOutput`.
pub const SAFEHRI_MAX_STATE: usize = 6;

/// Length of `SafeHriOutput.covariance`: SAFEHRI_MAX_STATE * SAFEHRI_MAX_STATE.
pub const SAFEHRI_COVARIANCE_LEN: usize = 36;

const _: () = assert!(
    SAFEHRI_MAX_HUMANS == crate::config::MAX_HUMANS
        && SAFEHRI_MAX_POS == crate::any_agent::MAX_POS
        && SAFEHRI_MAX_STATE == crate::any_agent::MAX_STATE
        && SAFEHRI_COVARIANCE_LEN == SAFEHRI_MAX_STATE * SAFEHRI_MAX_STATE
);

/// Reference strategy of an agent (paper Section VI), for `safehri_agent_set_strategy`.
#[repr(C)]
#[allow(non_camel_case_types)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SafeHriStrategy {
    /// u_ref = -K (x_R - x_G^R).
    SAFEHRI_STRATEGY_RISK_NEUTRAL = 0,
    /// u_ref maximises the parameter uncertainty ||Sigma_theta(k+2)|| (explores).
    SAFEHRI_STRATEGY_RISK_SEEKING = 1,
    /// u_ref minimises ||Sigma_theta(k+2)||.
    SAFEHRI_STRATEGY_RISK_AVERSE = 2,
    /// u_ref comes from the caller in `SafeHriObservation.external_reference` every step.
    SAFEHRI_STRATEGY_EXTERNAL = 3,
}

/// The library version ("MAJOR.MINOR.PATCH"), a static NUL-terminated string (never NULL, not
/// to be freed).
#[no_mangle]
pub extern "C" fn safehri_version() -> *const c_char {
    concat!(env!("CARGO_PKG_VERSION"), "\0").as_ptr().cast()
}

/// The ABI version this library implements (`SAFEHRI_ABI_VERSION` of its header). A program
/// built against header version V runs with any library whose ABI version is >= V.
#[no_mangle]
pub extern "C" fn safehri_abi_version() -> u32 {
    SAFEHRI_ABI_VERSION
}

/// The message of the latest failed safehri call on the calling thread ("" if none failed
/// yet), a NUL-terminated string owned by the library: valid until the next failed call on
/// this thread, not to be freed. Successful calls leave it unchanged. Never NULL.
#[no_mangle]
pub extern "C" fn safehri_last_error() -> *const c_char {
    let mut p: *const c_char = c"".as_ptr();
    guard_void("safehri_last_error", || p = boundary::last_error_ptr());
    p
}

/// The name of a status value (for example "SAFEHRI_STATUS_NULL_POINTER"), a static
/// NUL-terminated string; "SAFEHRI_STATUS_UNKNOWN" for a value that is not a status.
#[no_mangle]
pub extern "C" fn safehri_status_name(status: i32) -> *const c_char {
    SafeHriStatus::ALL
        .iter()
        .find(|s| **s as i32 == status)
        .map_or("SAFEHRI_STATUS_UNKNOWN\0", |s| s.name())
        .as_ptr()
        .cast()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error::Error;

    #[test]
    fn core_error_codes_are_the_status_values() {
        let errors = [
            Error::InvalidConfig {
                field: "f".into(),
                reason: "r".into(),
            },
            Error::InvalidInput {
                what: "w".into(),
                reason: "r".into(),
            },
            Error::Parse("p".into()),
            Error::State("s".into()),
            Error::Solver("q".into()),
            Error::Weights("w".into()),
            Error::Numerical("n".into()),
        ];
        for e in &errors {
            assert_eq!(SafeHriStatus::from(e) as i32, e.code(), "{e}");
        }
    }

    #[test]
    fn status_names_are_distinct_and_match_their_values() {
        let mut seen = std::collections::HashSet::new();
        for s in SafeHriStatus::ALL {
            let name = s.name();
            assert!(name.ends_with('\0') && name.starts_with("SAFEHRI_STATUS_"));
            assert!(seen.insert(s as i32), "duplicate value {}", s as i32);
            // SAFETY: safehri_status_name returns a static NUL-terminated string.
            let c = unsafe { std::ffi::CStr::from_ptr(safehri_status_name(s as i32)) };
            assert_eq!(c.to_str().unwrap(), name.trim_end_matches('\0'));
        }
        // SAFETY: as above.
        let c = unsafe { std::ffi::CStr::from_ptr(safehri_status_name(42)) };
        assert_eq!(c.to_str().unwrap(), "SAFEHRI_STATUS_UNKNOWN");
    }

    /// The C enum's values are the code table of `config::Strategy` (one definition).
    #[test]
    fn strategy_values_are_the_config_codes() {
        use crate::config::Strategy;
        let pairs = [
            (
                SafeHriStrategy::SAFEHRI_STRATEGY_RISK_NEUTRAL,
                Strategy::RiskNeutral,
            ),
            (
                SafeHriStrategy::SAFEHRI_STRATEGY_RISK_SEEKING,
                Strategy::RiskSeeking,
            ),
            (
                SafeHriStrategy::SAFEHRI_STRATEGY_RISK_AVERSE,
                Strategy::RiskAverse,
            ),
            (
                SafeHriStrategy::SAFEHRI_STRATEGY_EXTERNAL,
                Strategy::External,
            ),
        ];
        assert_eq!(pairs.len(), Strategy::ALL.len());
        for (c, s) in pairs {
            assert_eq!(c as i32, s.code());
        }
    }
}
