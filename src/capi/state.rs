//! Saving and restoring an agent's whole state into caller buffers, and reading and setting
//! the estimated parameters theta and their covariance Sigma_theta.

use super::agent::{with_agent, with_agent_ref, SafeHriAgent};
use super::boundary::{get_slice, get_slice_mut, guard, put, CResult, Failure};
use super::SafeHriStatus::{self, *};
use crate::any_agent::AnyAgent;

/// Copies `values` into the caller's `buf` of `len` doubles.
///
/// # Safety
/// `buf` is NULL or valid for writes of `len` doubles.
unsafe fn write_values(values: &[f64], buf: *mut f64, len: usize, what: &str) -> CResult {
    if len < values.len() {
        return Err(Failure::new(
            SAFEHRI_STATUS_BUFFER_TOO_SMALL,
            format!(
                "`{what}` needs {} values, the buffer has {len}",
                values.len()
            ),
        ));
    }
    // SAFETY: `buf` is NULL or valid for writes of `len` doubles (the contract);
    // `get_slice_mut` refuses NULL and misaligned.
    let out = unsafe { get_slice_mut(buf, len, what) }?;
    out[..values.len()].copy_from_slice(values);
    Ok(())
}

fn human_index(a: &AnyAgent, human: usize) -> CResult {
    let n = a.config().humans;
    if human < n {
        Ok(())
    } else {
        Err(Failure::new(
            SAFEHRI_STATUS_INVALID_ARGUMENT,
            format!("human index {human} out of range (the agent has {n})"),
        ))
    }
}

/// Writes the size in bytes of the agent's saved state to `*len`. The size can change as the
/// agent steps: query it right before `safehri_agent_save`.
///
/// # Safety
/// `agent` is NULL or a live agent; `len` is NULL or valid for writes.
#[no_mangle]
pub unsafe extern "C" fn safehri_agent_state_size(
    agent: *const SafeHriAgent,
    len: *mut usize,
) -> SafeHriStatus {
    // SAFETY: the caller's contract: `agent` is NULL or a live agent; `len` is NULL or valid for
    // writes.
    unsafe {
        with_agent_ref("safehri_agent_state_size", agent, |a| {
            put(len, "len", a.agent.to_bytes().len())
        })
    }
}

/// Saves the whole state (configuration, models, covariances, random generator, counters)
/// into the caller's `buf` of `capacity` bytes and its size into `*len`. With `buf` NULL or
/// too small: `SAFEHRI_STATUS_BUFFER_TOO_SMALL`, `*len` still set (the size query). The bytes
/// hold no pointers; restoring them and stepping gives bit-identical outputs. They are the
/// core agent's state only: presence and known goals (`safehri_agent_set_present`,
/// `safehri_agent_set_goal_known`) are inputs the handle holds and are not in them.
///
/// # Safety
/// `agent` is NULL or a live agent; `buf` is NULL or valid for writes of `capacity` bytes;
/// `len` is NULL or valid for writes.
#[no_mangle]
pub unsafe extern "C" fn safehri_agent_save(
    agent: *const SafeHriAgent,
    buf: *mut u8,
    capacity: usize,
    len: *mut usize,
) -> SafeHriStatus {
    // SAFETY: the caller's contract: `agent` is NULL or a live agent; `buf` is NULL or valid for
    // writes of `capacity` bytes; `len` is NULL or valid for writes.
    unsafe {
        with_agent_ref("safehri_agent_save", agent, |a| {
            let bytes = a.agent.to_bytes();
            put(len, "len", bytes.len())?;
            if buf.is_null() || capacity < bytes.len() {
                return Err(Failure::new(
                    SAFEHRI_STATUS_BUFFER_TOO_SMALL,
                    format!(
                        "the state needs {} bytes, the buffer has {capacity}",
                        bytes.len()
                    ),
                ));
            }
            get_slice_mut(buf, bytes.len(), "buf")?.copy_from_slice(&bytes);
            Ok(())
        })
    }
}

/// Replaces the agent's whole state with saved bytes (of either dimension: the agent takes the
/// saved configuration). On failure (`SAFEHRI_STATUS_STATE`: truncated, corrupt, other
/// version) nothing changes. Also clears the effect of an internal error. Every slot is
/// present and every goal known afterwards (neither is in the saved bytes: see
/// `safehri_agent_set_present` and `safehri_agent_set_goal_known`).
///
/// # Safety
/// `agent` is NULL or a live agent not used by another thread; `buf` is NULL or valid for
/// reads of `len` bytes.
#[no_mangle]
pub unsafe extern "C" fn safehri_agent_restore(
    agent: *mut SafeHriAgent,
    buf: *const u8,
    len: usize,
) -> SafeHriStatus {
    // SAFETY: the caller's contract: `agent` is NULL or a live agent not used by another thread;
    // `buf` is NULL or valid for reads of `len` bytes.
    unsafe {
        with_agent("safehri_agent_restore", agent, true, |a| {
            let restored = AnyAgent::from_bytes(get_slice(buf, len, "buf")?)?;
            *a = SafeHriAgent::new(restored);
            Ok(())
        })
    }
}

/// Creates an agent from saved bytes into `*out` (NULL on failure); every slot is present
/// and every goal known.
///
/// # Safety
/// `buf` is NULL or valid for reads of `len` bytes; `out` is NULL or valid for writes of a
/// pointer.
#[no_mangle]
pub unsafe extern "C" fn safehri_agent_new_from_state(
    buf: *const u8,
    len: usize,
    out: *mut *mut SafeHriAgent,
) -> SafeHriStatus {
    // SAFETY: the caller's contract: `buf` is NULL or valid for reads of `len` bytes; `out` is NULL
    // or valid for writes of a pointer.
    guard("safehri_agent_new_from_state", || unsafe {
        put(out, "out", std::ptr::null_mut())?;
        let restored = AnyAgent::from_bytes(get_slice(buf, len, "buf")?)?;
        *out = Box::into_raw(Box::new(SafeHriAgent::new(restored)));
        Ok(())
    })
}

/// Copies theta of human `human` (row-major `theta_rows` x `theta_cols`, see `SafeHriDims`)
/// into the caller's `buf` of `len` doubles (`SAFEHRI_STATUS_BUFFER_TOO_SMALL` if fewer).
///
/// # Safety
/// `agent` is NULL or a live agent; `buf` is NULL or valid for writes of `len` doubles.
#[no_mangle]
pub unsafe extern "C" fn safehri_agent_get_theta(
    agent: *const SafeHriAgent,
    human: usize,
    buf: *mut f64,
    len: usize,
) -> SafeHriStatus {
    // SAFETY: the caller's contract: `agent` is NULL or a live agent; `buf` is NULL or valid for
    // writes of `len` doubles.
    unsafe {
        with_agent_ref("safehri_agent_get_theta", agent, |a| {
            human_index(&a.agent, human)?;
            write_values(&a.agent.theta(human)?, buf, len, "theta")
        })
    }
}

/// Sets theta of human `human` from exactly `theta_rows * theta_cols` finite row-major
/// values; on failure (`SAFEHRI_STATUS_INVALID_INPUT`) nothing changes.
///
/// # Safety
/// `agent` is NULL or a live agent not used by another thread; `values` is NULL or valid for
/// reads of `len` doubles.
#[no_mangle]
pub unsafe extern "C" fn safehri_agent_set_theta(
    agent: *mut SafeHriAgent,
    human: usize,
    values: *const f64,
    len: usize,
) -> SafeHriStatus {
    // SAFETY: the caller's contract: `agent` is NULL or a live agent not used by another thread;
    // `values` is NULL or valid for reads of `len` doubles.
    unsafe {
        with_agent("safehri_agent_set_theta", agent, false, |a| {
            human_index(&a.agent, human)?;
            let v = get_slice(values, len, "values")?;
            a.agent.set_theta(human, v)?;
            Ok(())
        })
    }
}

/// Copies Sigma_theta of human `human` (row-major (N P) x (N P), theta ordered row by row;
/// `sigma_theta_len` values) into the caller's `buf` of `len` doubles.
///
/// # Safety
/// `agent` is NULL or a live agent; `buf` is NULL or valid for writes of `len` doubles.
#[no_mangle]
pub unsafe extern "C" fn safehri_agent_get_sigma_theta(
    agent: *const SafeHriAgent,
    human: usize,
    buf: *mut f64,
    len: usize,
) -> SafeHriStatus {
    // SAFETY: the caller's contract: `agent` is NULL or a live agent; `buf` is NULL or valid for
    // writes of `len` doubles.
    unsafe {
        with_agent_ref("safehri_agent_get_sigma_theta", agent, |a| {
            human_index(&a.agent, human)?;
            write_values(&a.agent.sigma_theta(human)?, buf, len, "sigma_theta")
        })
    }
}

/// Sets Sigma_theta of human `human` from exactly `sigma_theta_len` row-major values. They
/// must be finite, symmetric, positive semi-definite, of the block form the recursion keeps
/// (I_N (x) A + 1 1^T (x) B) and zero on known parameters; otherwise
/// `SAFEHRI_STATUS_INVALID_INPUT` and nothing changes.
///
/// # Safety
/// `agent` is NULL or a live agent not used by another thread; `values` is NULL or valid for
/// reads of `len` doubles.
#[no_mangle]
pub unsafe extern "C" fn safehri_agent_set_sigma_theta(
    agent: *mut SafeHriAgent,
    human: usize,
    values: *const f64,
    len: usize,
) -> SafeHriStatus {
    // SAFETY: the caller's contract: `agent` is NULL or a live agent not used by another thread;
    // `values` is NULL or valid for reads of `len` doubles.
    unsafe {
        with_agent("safehri_agent_set_sigma_theta", agent, false, |a| {
            human_index(&a.agent, human)?;
            let v = get_slice(values, len, "values")?;
            a.agent.set_sigma_theta(human, v)?;
            Ok(())
        })
    }
}
