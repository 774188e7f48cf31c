//! `SafeHriAgent`: create, free, step, reset, strategy and safety switches, sizes.

use super::boundary::{
    check_ptr, get_mut, get_name, get_ref, get_slice, guard, guard_void, guard_with, put, CResult,
    Failure,
};
use super::config::SafeHriConfig;
use super::SafeHriStatus::{self, *};
use super::{SAFEHRI_ALL_HUMANS, SAFEHRI_COVARIANCE_LEN, SAFEHRI_MAX_POS, SAFEHRI_MAX_STATE};
use crate::any_agent::{AnyAgent, FlatHuman, FlatInput, FlatOutput};
use crate::config::Strategy;
use std::ffi::c_char;

/// A safehri agent (opaque): the human-model estimator, the exploration strategy and the
/// safety monitor of one robot, planar or spatial as its configuration says. Create it with
/// `safehri_agent_new` or `safehri_agent_new_from_state`, release it with `safehri_agent_free`.
pub struct SafeHriAgent {
    pub(crate) agent: AnyAgent,
    /// Step-level outputs of the latest step (for `safehri_output_value`).
    pub(crate) last: FlatOutput,
    /// Presence of each slot (`safehri_agent_set_present`), one flag per person, passed to
    /// every step: an input the handle holds, not part of the agent's saved state. Sized at
    /// construction (and restore), all present.
    pub(crate) present: Vec<bool>,
    /// Whose goal is known (`safehri_agent_set_goal_known`), one flag per person, passed to
    /// every step like `present`: an input the handle holds, not part of the agent's saved
    /// state. Sized at construction (and restore), every goal known.
    pub(crate) goal_known: Vec<bool>,
    /// Set when a panic was caught inside a call on this agent.
    pub(crate) poisoned: bool,
    /// Test hook: the next step panics inside the boundary (see `debug_arm_panic`).
    #[cfg(feature = "test-hooks")]
    pub(crate) panic_armed: bool,
}

impl SafeHriAgent {
    pub(crate) fn new(agent: AnyAgent) -> Self {
        SafeHriAgent {
            present: vec![true; agent.humans()],
            goal_known: vec![true; agent.humans()],
            agent,
            last: FlatOutput::default(),
            poisoned: false,
            #[cfg(feature = "test-hooks")]
            panic_armed: false,
        }
    }
}

/// Runs `body` on a live agent behind the panic boundary. A poisoned agent is refused (unless
/// `allow_poisoned`), and a panic in `body` poisons it.
///
/// # Safety
/// `agent` is NULL or a live agent not used by another thread.
#[inline(always)]
pub(crate) unsafe fn with_agent<F>(
    func: &'static str,
    agent: *mut SafeHriAgent,
    allow_poisoned: bool,
    body: F,
) -> SafeHriStatus
where
    F: FnOnce(&mut SafeHriAgent) -> CResult,
{
    guard_with(
        func,
        // SAFETY: `agent` is NULL or a live agent not used by another thread (the contract);
        // `get_mut` refuses NULL and misaligned.
        || unsafe {
            let a = get_mut(agent, "agent")?;
            if a.poisoned && !allow_poisoned {
                return Err(Failure::new(
                    SAFEHRI_STATUS_WRONG_ORDER,
                    "this agent hit an internal error: call safehri_agent_reset or \
                     safehri_agent_restore before using it again",
                ));
            }
            body(a)
        },
        // SAFETY: as above; the panicking body's borrow of the agent has ended (the panic
        // unwound out of it).
        || unsafe {
            if let Some(a) = agent.as_mut() {
                a.poisoned = true;
            }
        },
    )
}

/// Read-only variant of `with_agent`.
///
/// # Safety
/// `agent` is NULL or a live agent not written by another thread.
#[inline(always)]
pub(crate) unsafe fn with_agent_ref<F>(
    func: &'static str,
    agent: *const SafeHriAgent,
    body: F,
) -> SafeHriStatus
where
    F: FnOnce(&SafeHriAgent) -> CResult,
{
    // SAFETY: `agent` is NULL or a live agent not written by another thread (the contract);
    // `get_ref` refuses NULL and misaligned.
    guard(func, || unsafe {
        let a = get_ref(agent, "agent")?;
        if a.poisoned {
            return Err(Failure::new(
                SAFEHRI_STATUS_WRONG_ORDER,
                "this agent hit an internal error: call safehri_agent_reset or \
                 safehri_agent_restore before using it again",
            ));
        }
        body(a)
    })
}

/// Sizes of an agent's arrays, from its configuration (`safehri_agent_dims`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SafeHriDims {
    /// Position dimension D: 2 (planar) or 3 (spatial).
    pub dim: usize,
    /// Length of a state [position; velocity]: 2D (robot, one human).
    pub state_len: usize,
    /// Number of humans the agent expects every step.
    pub humans: usize,
    /// Values per human in `SafeHriObservation.humans`: its state (2D) then its goal (D).
    pub human_len: usize,
    /// Rows N = 2D of theta.
    pub theta_rows: usize,
    /// Columns P = 4D of theta.
    pub theta_cols: usize,
    /// Entries of Sigma_theta: (N P)^2.
    pub sigma_theta_len: usize,
}

/// The observation of one step. Every array is read during the call only and belongs to the
/// caller; each length must match the agent (see `SafeHriDims`).
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct SafeHriObservation {
    /// Robot state x_R(k) = [position; velocity]: `state_len` values.
    pub robot: *const f64,
    /// Number of values at `robot`.
    pub robot_len: usize,
    /// Robot goal position x_G^R(k): `dim` values.
    pub robot_goal: *const f64,
    /// Number of values at `robot_goal`.
    pub robot_goal_len: usize,
    /// Per human, its state (2D values) then its goal position (D values): `humans *
    /// human_len` values. The values of a slot marked absent (`safehri_agent_set_present`)
    /// are not read: they may be anything, NaN included (ABI 4); nor are the goal values of a
    /// slot whose goal is marked unknown (`safehri_agent_set_goal_known`, ABI 5).
    pub humans: *const f64,
    /// Number of values at `humans`.
    pub humans_len: usize,
    /// The caller's reference u_ref (`dim` values) for the external strategy, or NULL (then
    /// `external_reference_len` must be 0). Required when the strategy is external, ignored
    /// otherwise.
    pub external_reference: *const f64,
    /// Number of values at `external_reference`.
    pub external_reference_len: usize,
}

/// What one step produced. Arrays hold `dim` (position-sized) or 2D (state-sized) values;
/// entries past them are 0. Human-specific fields refer to human 0. With nobody present
/// (every slot marked absent) `phi` is -inf and `distance` +inf.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SafeHriOutput {
    /// Position dimension D of the agent.
    pub dim: u32,
    /// The monitor changed the reference this step.
    pub intervention: bool,
    /// No control satisfied every constraint; `u` is the fallback of `safety.fallback` (the
    /// least violation for one person).
    pub infeasible: bool,
    /// Always 0 (explicit padding: the struct has no implicit padding, so outputs compare
    /// bytewise with memcmp).
    pub reserved: [u8; 2],
    /// Safe control u*(k) to apply over [k, k+1).
    pub u: [f64; SAFEHRI_MAX_POS],
    /// The reference u_ref before the monitor.
    pub reference: [f64; SAFEHRI_MAX_POS],
    /// Largest safety index phi over the humans (> 0: outside the safe set).
    pub phi: f64,
    /// Smallest robot-human distance.
    pub distance: f64,
    /// lambda_SEA (uncertainty margin) of the most critical human.
    pub lambda_sea: f64,
    /// Interventions since creation or reset.
    pub interventions: u64,
    /// Steps since creation or reset, this one included.
    pub steps: u64,
    /// Predicted state x_H(k+1|k) of human 0.
    pub predicted: [f64; SAFEHRI_MAX_STATE],
    /// Covariance Sigma_H(k+1) of that prediction, row-major 2D x 2D in the first (2D)^2
    /// entries (row r, column c at index r * 2D + c).
    pub covariance: [f64; SAFEHRI_COVARIANCE_LEN],
    /// |x_H(k) - x_H(k|k-1)| of human 0 (0 at the first step).
    pub prediction_error: f64,
    /// ||Sigma_theta|| of human 0 (parameter uncertainty).
    pub theta_uncertainty: f64,
    /// Size of the safe one-step reachable set.
    pub reachable_set: f64,
    /// J(u_ref) for the exploring strategies, NaN otherwise.
    pub objective: f64,
}

impl SafeHriOutput {
    /// The frozen C layout of the contract's step-level outputs and person 0's (src/output.rs):
    /// the one translation, checked channel by channel by a test.
    #[inline]
    pub(crate) fn fill(&mut self, f: &FlatOutput, h: &FlatHuman) {
        self.dim = f.dim as u32;
        self.intervention = f.intervention;
        self.infeasible = f.infeasible;
        self.reserved = [0; 2];
        self.u = f.u;
        self.reference = f.reference;
        self.phi = f.phi;
        self.distance = f.distance;
        self.lambda_sea = f.lambda_sea;
        self.interventions = f.interventions;
        self.steps = f.steps;
        self.predicted = h.predicted;
        self.covariance = h.covariance;
        self.prediction_error = h.prediction_error;
        self.theta_uncertainty = h.theta_uncertainty;
        self.reachable_set = f.reachable_set;
        self.objective = f.objective;
    }

    /// All zeros (what a caller's fresh struct holds).
    #[cfg(test)]
    pub(crate) fn zeroed() -> Self {
        SafeHriOutput {
            dim: 0,
            intervention: false,
            infeasible: false,
            reserved: [0; 2],
            u: [0.0; SAFEHRI_MAX_POS],
            reference: [0.0; SAFEHRI_MAX_POS],
            phi: 0.0,
            distance: 0.0,
            lambda_sea: 0.0,
            interventions: 0,
            steps: 0,
            predicted: [0.0; SAFEHRI_MAX_STATE],
            covariance: [0.0; SAFEHRI_COVARIANCE_LEN],
            prediction_error: 0.0,
            theta_uncertainty: 0.0,
            reachable_set: 0.0,
            objective: 0.0,
        }
    }
}

/// What the latest step produced for one person (see `safehri_agent_human_output`). Arrays
/// hold 2D (state-sized) values; entries past them are 0.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SafeHriHumanOutput {
    /// Predicted state x_H(k+1|k).
    pub predicted: [f64; SAFEHRI_MAX_STATE],
    /// Standard deviations of the prediction (sqrt of the diagonal of Sigma_H(k+1)).
    pub predicted_std: [f64; SAFEHRI_MAX_STATE],
    /// Sigma_H(k+1), row-major 2D x 2D in the first (2D)^2 entries.
    pub covariance: [f64; SAFEHRI_COVARIANCE_LEN],
    /// |x_H(k) - x_H(k|k-1)| (0 at the first step).
    pub prediction_error: f64,
    /// ||Sigma_theta|| (parameter uncertainty).
    pub theta_uncertainty: f64,
    /// Safety index phi with respect to this person.
    pub phi: f64,
    /// Robot-person distance.
    pub distance: f64,
    /// lambda_SEA with respect to this person.
    pub lambda_sea: f64,
}

impl From<&FlatHuman> for SafeHriHumanOutput {
    fn from(h: &FlatHuman) -> Self {
        SafeHriHumanOutput {
            predicted: h.predicted,
            predicted_std: h.predicted_std,
            covariance: h.covariance,
            prediction_error: h.prediction_error,
            theta_uncertainty: h.theta_uncertainty,
            phi: h.phi,
            distance: h.distance,
            lambda_sea: h.lambda_sea,
        }
    }
}

/// Creates an agent from a configuration (copied: `config` may be freed afterwards) into
/// `*out`; `*out` is NULL on failure.
///
/// # Safety
/// `config` is NULL or a live config; `out` is NULL or valid for writes of a pointer.
#[no_mangle]
pub unsafe extern "C" fn safehri_agent_new(
    config: *const SafeHriConfig,
    out: *mut *mut SafeHriAgent,
) -> SafeHriStatus {
    // SAFETY: the caller's contract: `config` is NULL or a live config; `out` is NULL or valid for
    // writes of a pointer.
    guard("safehri_agent_new", || unsafe {
        put(out, "out", std::ptr::null_mut())?;
        let config = get_ref(config, "config")?;
        let agent = crate::files::agent_for(config.inner.clone())?;
        *out = Box::into_raw(Box::new(SafeHriAgent::new(agent)));
        Ok(())
    })
}

/// Releases an agent; NULL is accepted and ignored.
///
/// # Safety
/// `agent` is NULL or a pointer from safehri that has not been freed yet.
#[no_mangle]
pub unsafe extern "C" fn safehri_agent_free(agent: *mut SafeHriAgent) {
    // SAFETY: the caller's contract: `agent` is NULL or a pointer from safehri that has not been
    // freed yet.
    guard_void("safehri_agent_free", || unsafe {
        if !agent.is_null() {
            drop(Box::from_raw(agent));
        }
    })
}

/// Writes the sizes of the agent's arrays to `*out`.
///
/// # Safety
/// `agent` is NULL or a live agent; `out` is NULL or valid for writes.
#[no_mangle]
pub unsafe extern "C" fn safehri_agent_dims(
    agent: *const SafeHriAgent,
    out: *mut SafeHriDims,
) -> SafeHriStatus {
    // SAFETY: the caller's contract: `agent` is NULL or a live agent; `out` is NULL or valid for
    // writes.
    unsafe {
        with_agent_ref("safehri_agent_dims", agent, |a| {
            put(out, "out", dims(&a.agent))
        })
    }
}

pub(crate) fn dims(a: &AnyAgent) -> SafeHriDims {
    let d = a.dim();
    let (rows, cols) = a.theta_shape();
    SafeHriDims {
        dim: d,
        state_len: 2 * d,
        humans: a.config().humans,
        human_len: 3 * d,
        theta_rows: rows,
        theta_cols: cols,
        sigma_theta_len: (rows * cols) * (rows * cols),
    }
}

/// One control period: adapts the human models, predicts, chooses the reference and filters
/// it through the safety monitor; writes the result to `*out`. On failure nothing changed and
/// `*out` is untouched: `SAFEHRI_STATUS_NULL_POINTER` for a NULL array,
/// `SAFEHRI_STATUS_INVALID_INPUT` for a wrong length, a NaN or an infinity in the robot's
/// inputs or a present person's (the message names the input, for example `human[2].state`),
/// or a missing reference under the external strategy. The slots marked absent with
/// `safehri_agent_set_present` are skipped (their values in `obs.humans` are not read), and
/// so are the goal values of the slots whose goal is marked unknown with
/// `safehri_agent_set_goal_known`.
///
/// # Safety
/// `agent` is NULL or a live agent not used by another thread; `obs` is NULL or points to an
/// observation whose non-NULL arrays hold their stated lengths; `out` is NULL or valid for
/// writes.
#[no_mangle]
pub unsafe extern "C" fn safehri_agent_step(
    agent: *mut SafeHriAgent,
    obs: *const SafeHriObservation,
    out: *mut SafeHriOutput,
) -> SafeHriStatus {
    // SAFETY: the caller's contract: `agent` is NULL or a live agent not used by another thread;
    // `obs` is NULL or points to an observation whose non-NULL arrays hold their stated lengths;
    // `out` is NULL or valid for writes.
    unsafe {
        with_agent("safehri_agent_step", agent, false, |a| {
            let obs = get_ref(obs, "obs")?;
            // Checked before stepping so that a bad `out` changes nothing.
            check_ptr(out, "out")?;
            let external_reference = if obs.external_reference.is_null() {
                if obs.external_reference_len != 0 {
                    return Err(Failure::new(
                        SAFEHRI_STATUS_NULL_POINTER,
                        "`obs.external_reference` is NULL but its length is not 0",
                    ));
                }
                None
            } else {
                Some(get_slice(
                    obs.external_reference,
                    obs.external_reference_len,
                    "obs.external_reference",
                )?)
            };
            let input = FlatInput {
                present: &a.present,
                goal_known: &a.goal_known,
                robot: get_slice(obs.robot, obs.robot_len, "obs.robot")?,
                robot_goal: get_slice(obs.robot_goal, obs.robot_goal_len, "obs.robot_goal")?,
                humans: get_slice(obs.humans, obs.humans_len, "obs.humans")?,
                external_reference,
            };
            #[cfg(feature = "test-hooks")]
            if a.panic_armed {
                a.panic_armed = false;
                panic!("test hook: forced panic inside safehri_agent_step");
            }
            // On error `a.last` and `*out` are untouched.
            a.last = a.agent.step(&input)?;
            let first = a.agent.human(0).unwrap_or_default();
            (*out).fill(&a.last, &first);
            Ok(())
        })
    }
}

/// Restarts person `index`'s model from the prior (as at creation), for example when another
/// person takes that slot; the other people and the counters keep their state. The slot's
/// presence (`safehri_agent_set_present`) is unchanged. `SAFEHRI_STATUS_INVALID_INPUT` for an
/// index out of range.
///
/// # Safety
/// `agent` is NULL or a live agent not used by another thread.
#[no_mangle]
pub unsafe extern "C" fn safehri_agent_reset_human(
    agent: *mut SafeHriAgent,
    index: u32,
) -> SafeHriStatus {
    // SAFETY: the caller's contract: `agent` is NULL or a live agent not used by another thread.
    unsafe {
        with_agent("safehri_agent_reset_human", agent, false, |a| {
            a.agent.reset_human(index as usize)?;
            Ok(())
        })
    }
}

fn slot(a: &SafeHriAgent, index: u32) -> CResult<usize> {
    let i = index as usize;
    if i < a.present.len() {
        Ok(i)
    } else {
        Err(Failure::new(
            SAFEHRI_STATUS_INVALID_ARGUMENT,
            format!(
                "person {index} out of range (the agent guards {})",
                a.present.len()
            ),
        ))
    }
}

/// Marks slot `index` (0-based, below `SafeHriDims.humans`) as holding a person (`present`
/// true, the default) or empty, from the next step on (ABI 4). Presence is an input the
/// handle holds: every later `safehri_agent_step` uses it until it is set again. An absent
/// slot is neither guarded nor adapted on: its values in `SafeHriObservation.humans` are not
/// read (NaN is fine; the array keeps its full length), its outputs
/// (`safehri_agent_human_output`) report phi = -inf and distance = +inf, and at the first
/// step it is absent its model restarts from the prior, so whoever takes the slot next
/// starts afresh (marking a slot absent and present again with no step in between is no
/// absence: `safehri_agent_reset_human` restarts a slot explicitly). With nobody present the
/// step's phi is -inf and its distance +inf. Presence is not part of the saved state
/// (`safehri_agent_save` holds the core agent's bytes only): `safehri_agent_reset`,
/// `safehri_agent_restore` and `safehri_agent_new_from_state` make every slot present, as
/// does creation. `SAFEHRI_STATUS_INVALID_ARGUMENT` for an index out of range (nothing
/// changes).
///
/// # Safety
/// `agent` is NULL or a live agent not used by another thread.
#[no_mangle]
pub unsafe extern "C" fn safehri_agent_set_present(
    agent: *mut SafeHriAgent,
    index: u32,
    present: bool,
) -> SafeHriStatus {
    // SAFETY: the caller's contract: `agent` is NULL or a live agent not used by another thread.
    unsafe {
        with_agent("safehri_agent_set_present", agent, false, |a| {
            let i = slot(a, index)?;
            a.present[i] = present;
            Ok(())
        })
    }
}

/// Writes the presence of slot `index` (see `safehri_agent_set_present`) to `*out` (ABI 4).
/// `SAFEHRI_STATUS_INVALID_ARGUMENT` for an index out of range.
///
/// # Safety
/// `agent` is NULL or a live agent; `out` is NULL or valid for writes.
#[no_mangle]
pub unsafe extern "C" fn safehri_agent_get_present(
    agent: *const SafeHriAgent,
    index: u32,
    out: *mut bool,
) -> SafeHriStatus {
    // SAFETY: the caller's contract: `agent` is NULL or a live agent; `out` is NULL or valid for
    // writes.
    unsafe {
        with_agent_ref("safehri_agent_get_present", agent, |a| {
            let i = slot(a, index)?;
            put(out, "out", a.present[i])
        })
    }
}

/// Marks the goal of the person in slot `index` (0-based, below `SafeHriDims.humans`) as
/// known (`known` true, the default) or unknown, from the next step on (ABI 5). Like presence
/// it is an input the handle holds: every later `safehri_agent_step` uses it until it is set
/// again. A person whose goal is unknown (a passer-by, a tracked pedestrian) has no goal term
/// in the model: the features see the goal where the person is (p_H - g = 0), so their
/// prediction is the one with the goal set to their own position, and the goal block of
/// theta is neither used for them nor learned from them. The slot's goal values in
/// `SafeHriObservation.humans` are not read (NaN is fine; the array keeps its full length);
/// its state values are read and checked as before. The flag is the slot's, not the
/// person's: it stays as set when the slot is absent, restarted or taken by someone else.
/// It is not part of the saved state: `safehri_agent_reset`, `safehri_agent_restore` and
/// `safehri_agent_new_from_state` make every goal known, as does creation.
/// `SAFEHRI_STATUS_INVALID_ARGUMENT` for an index out of range (nothing changes).
///
/// # Safety
/// `agent` is NULL or a live agent not used by another thread.
#[no_mangle]
pub unsafe extern "C" fn safehri_agent_set_goal_known(
    agent: *mut SafeHriAgent,
    index: u32,
    known: bool,
) -> SafeHriStatus {
    // SAFETY: the caller's contract: `agent` is NULL or a live agent not used by another thread.
    unsafe {
        with_agent("safehri_agent_set_goal_known", agent, false, |a| {
            let i = slot(a, index)?;
            a.goal_known[i] = known;
            Ok(())
        })
    }
}

/// Writes whether the goal of slot `index` is known (see `safehri_agent_set_goal_known`) to
/// `*out` (ABI 5). `SAFEHRI_STATUS_INVALID_ARGUMENT` for an index out of range.
///
/// # Safety
/// `agent` is NULL or a live agent; `out` is NULL or valid for writes.
#[no_mangle]
pub unsafe extern "C" fn safehri_agent_get_goal_known(
    agent: *const SafeHriAgent,
    index: u32,
    out: *mut bool,
) -> SafeHriStatus {
    // SAFETY: the caller's contract: `agent` is NULL or a live agent; `out` is NULL or valid for
    // writes.
    unsafe {
        with_agent_ref("safehri_agent_get_goal_known", agent, |a| {
            let i = slot(a, index)?;
            put(out, "out", a.goal_known[i])
        })
    }
}

/// Writes the latest step's outputs for person `index` (0-based, below `SafeHriDims.humans`)
/// to `*out`. Before the first step the values are the initial ones (zero prediction, infinite
/// distance); a slot absent at the latest step reports phi = -inf and distance = +inf.
/// `SAFEHRI_STATUS_INVALID_ARGUMENT` for an index out of range.
///
/// # Safety
/// `agent` is NULL or a live agent; `out` is NULL or valid for writes.
#[no_mangle]
pub unsafe extern "C" fn safehri_agent_human_output(
    agent: *const SafeHriAgent,
    index: u32,
    out: *mut SafeHriHumanOutput,
) -> SafeHriStatus {
    // SAFETY: the caller's contract: `agent` is NULL or a live agent; `out` is NULL or valid for
    // writes.
    unsafe {
        with_agent_ref("safehri_agent_human_output", agent, |a| {
            check_ptr(out, "out")?;
            let h = a.agent.human(index as usize).ok_or_else(|| {
                Failure::new(
                    SAFEHRI_STATUS_INVALID_ARGUMENT,
                    format!(
                        "person {index} out of range (the agent guards {})",
                        a.agent.humans()
                    ),
                )
            })?;
            *out = SafeHriHumanOutput::from(&h);
            Ok(())
        })
    }
}

/// Reads value `index` of the output channel called `channel` (the names of
/// docs/outputs.md: step-level channels such as "u", "backstop_phi", "objective_neutral", and
/// per-person channels such as "human_pred", "distance", for person `human`) of the latest
/// step into `*out`. A name that is both (for example "distance": the smallest, or person
/// `human`'s) reads the per-person value when `human` is not `SAFEHRI_ALL_HUMANS`.
/// `SAFEHRI_STATUS_INVALID_ARGUMENT` for an unknown (or non-UTF-8) channel or an index out
/// of range.
///
/// # Safety
/// `agent` is NULL or a live agent; `channel` is NULL or a NUL-terminated string; `out` is
/// NULL or valid for writes.
#[no_mangle]
pub unsafe extern "C" fn safehri_output_value(
    agent: *const SafeHriAgent,
    channel: *const c_char,
    human: u32,
    index: u32,
    out: *mut f64,
) -> SafeHriStatus {
    // SAFETY: the caller's contract: `agent` is NULL or a live agent; `channel` is NULL or a
    // NUL-terminated string; `out` is NULL or valid for writes.
    unsafe {
        with_agent_ref("safehri_output_value", agent, |a| {
            let name = get_name(channel, "channel")?;
            check_ptr(out, "out")?;
            let dim = a.agent.dim();
            let bad = |what: String| Failure::new(SAFEHRI_STATUS_INVALID_ARGUMENT, what);
            let per_human =
                crate::output::human_channel(name).filter(|_| human != SAFEHRI_ALL_HUMANS);
            let value = if let Some(c) = per_human {
                let h = a.agent.human(human as usize).ok_or_else(|| {
                    bad(format!(
                        "person {human} out of range (the agent guards {})",
                        a.agent.humans()
                    ))
                })?;
                let len = c.shape.len(dim);
                if index as usize >= len {
                    return Err(bad(format!("`{name}` has {len} values, index {index}")));
                }
                (c.read)(&h, index as usize)
            } else if let Some(c) = crate::output::step_channel(name) {
                let len = c.shape.len(dim);
                if index as usize >= len {
                    return Err(bad(format!("`{name}` has {len} values, index {index}")));
                }
                (c.read)(&a.last, index as usize)
            } else {
                return Err(bad(format!(
                    "no output channel `{name}` (see docs/outputs.md)"
                )));
            };
            *out = value;
            Ok(())
        })
    }
}

/// Returns the agent to the state right after its creation, with the configuration in force
/// (strategy and safety switches included). Also clears the effect of an internal error.
/// Every slot is present again and every goal known, as at creation
/// (`safehri_agent_set_present`, `safehri_agent_set_goal_known`): a caller whose scene still
/// has empty slots or unknown goals marks them again before the next step.
///
/// # Safety
/// `agent` is NULL or a live agent not used by another thread.
#[no_mangle]
pub unsafe extern "C" fn safehri_agent_reset(agent: *mut SafeHriAgent) -> SafeHriStatus {
    // SAFETY: the caller's contract: `agent` is NULL or a live agent not used by another thread.
    unsafe {
        with_agent("safehri_agent_reset", agent, true, |a| {
            // The agent's own reset (its template: no weights file is read again).
            let mut fresh = a.agent.clone();
            fresh.reset();
            *a = SafeHriAgent::new(fresh);
            Ok(())
        })
    }
}

/// Chooses the reference strategy (a `SafeHriStrategy` value) from the next step on.
/// `SAFEHRI_STATUS_INVALID_ARGUMENT` for any other value.
///
/// # Safety
/// `agent` is NULL or a live agent not used by another thread.
#[no_mangle]
pub unsafe extern "C" fn safehri_agent_set_strategy(
    agent: *mut SafeHriAgent,
    strategy: i32,
) -> SafeHriStatus {
    // SAFETY: the caller's contract: `agent` is NULL or a live agent not used by another thread.
    unsafe {
        with_agent("safehri_agent_set_strategy", agent, false, |a| {
            let s = Strategy::from_code(strategy).ok_or_else(|| {
                Failure::new(
                    SAFEHRI_STATUS_INVALID_ARGUMENT,
                    format!("{strategy} is not a SafeHriStrategy value (0 to 3)"),
                )
            })?;
            a.agent.set_strategy(s);
            Ok(())
        })
    }
}

/// Turns the safety monitor on (`true`) or off from the next step on; phi and the distance are
/// reported either way.
///
/// # Safety
/// `agent` is NULL or a live agent not used by another thread.
#[no_mangle]
pub unsafe extern "C" fn safehri_agent_set_safety_enabled(
    agent: *mut SafeHriAgent,
    enabled: bool,
) -> SafeHriStatus {
    // SAFETY: the caller's contract: `agent` is NULL or a live agent not used by another thread.
    unsafe {
        with_agent("safehri_agent_set_safety_enabled", agent, false, |a| {
            a.agent.set_safety_enabled(enabled);
            Ok(())
        })
    }
}

/// Writes a copy of the configuration in force (strategy and safety switches included) to
/// `*out`, to be released with `safehri_config_free`.
///
/// # Safety
/// `agent` is NULL or a live agent; `out` is NULL or valid for writes of a pointer.
#[no_mangle]
pub unsafe extern "C" fn safehri_agent_config(
    agent: *const SafeHriAgent,
    out: *mut *mut SafeHriConfig,
) -> SafeHriStatus {
    // SAFETY: the caller's contract: `agent` is NULL or a live agent; `out` is NULL or valid for
    // writes of a pointer.
    unsafe {
        with_agent_ref("safehri_agent_config", agent, |a| {
            put(out, "out", std::ptr::null_mut())?;
            let c = Box::new(SafeHriConfig {
                inner: a.agent.config().clone(),
            });
            *out = Box::into_raw(c);
            Ok(())
        })
    }
}

/// Test hook (Rust only, not exported, `test-hooks` feature only): makes the next `safehri_agent_step` on `agent` panic
/// inside the panic boundary, to exercise `SAFEHRI_STATUS_PANIC`.
///
/// # Safety
/// `agent` is a live agent not used by another thread.
#[cfg(feature = "test-hooks")]
#[doc(hidden)]
pub unsafe fn debug_arm_panic(agent: *mut SafeHriAgent) {
    // SAFETY: `agent` is a live agent not used by another thread (the contract); `as_mut`
    // handles NULL.
    if let Some(a) = unsafe { agent.as_mut() } {
        a.panic_armed = true;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bits(o: &SafeHriOutput) -> Vec<u8> {
        // SAFETY: SafeHriOutput is plain old data without implicit padding.
        unsafe {
            std::slice::from_raw_parts(
                (o as *const SafeHriOutput).cast::<u8>(),
                std::mem::size_of::<SafeHriOutput>(),
            )
        }
        .to_vec()
    }

    /// The frozen C structs hold exactly the contract's channels (src/output.rs): every C field
    /// against the channel of the same meaning, value by value, after real steps.
    #[test]
    fn the_c_structs_are_the_output_contract() {
        use crate::output::{human_channel, step_channel};
        let mut c = crate::Config {
            humans: 2,
            ..crate::Config::default()
        };
        c.explore.strategy = Strategy::RiskSeeking;
        let mut any = AnyAgent::new(c).unwrap();
        let people = [
            1.0, 0.5, -0.3, 0.2, -6.0, 1.0, 6.0, -2.0, 0.0, 0.4, 6.0, 5.0,
        ];
        let mut robot = [-3.0, 0.0, 1.0, 0.0];
        for _ in 0..5 {
            let flat = any
                .step(&FlatInput {
                    present: &[],
                    goal_known: &[],
                    robot: &robot,
                    robot_goal: &[8.0, 1.0],
                    humans: &people,
                    external_reference: None,
                })
                .unwrap();
            robot[0] += 0.1;
            let h0 = any.human(0).unwrap();
            let mut o = SafeHriOutput::zeroed();
            o.fill(&flat, &h0);
            let step = |name: &str, k: usize| (step_channel(name).unwrap().read)(&flat, k);
            let human =
                |name: &str, h: &FlatHuman, k: usize| (human_channel(name).unwrap().read)(h, k);
            assert_eq!(o.dim, 2);
            for k in 0..2 {
                assert_eq!(o.u[k], step("u", k));
                assert_eq!(o.reference[k], step("reference", k));
            }
            assert_eq!(o.phi, step("phi", 0));
            assert_eq!(o.distance, step("distance", 0));
            assert_eq!(o.lambda_sea, step("lambda_sea", 0));
            assert_eq!(o.intervention as u8 as f64, step("intervention", 0));
            assert_eq!(o.infeasible as u8 as f64, step("infeasible", 0));
            assert_eq!(o.interventions as f64, step("interventions", 0));
            assert_eq!(o.steps as f64, step("steps", 0));
            assert_eq!(o.reachable_set, step("reachable_set", 0));
            assert_eq!(o.objective.to_bits(), step("objective", 0).to_bits());
            for k in 0..4 {
                assert_eq!(o.predicted[k], human("human_pred", &h0, k));
            }
            for k in 0..16 {
                assert_eq!(o.covariance[k], human("human_cov", &h0, k));
            }
            assert_eq!(o.prediction_error, human("prediction_error", &h0, 0));
            assert_eq!(o.theta_uncertainty, human("theta_uncertainty", &h0, 0));
            // The per-person struct, for person 1.
            let h1 = any.human(1).unwrap();
            let p = SafeHriHumanOutput::from(&h1);
            for k in 0..4 {
                assert_eq!(p.predicted[k], human("human_pred", &h1, k));
                assert_eq!(p.predicted_std[k], human("human_pred_std", &h1, k));
            }
            assert_eq!(p.covariance[5], human("human_cov", &h1, 5));
            assert_eq!(p.phi, human("phi", &h1, 0));
            assert_eq!(p.distance, human("distance", &h1, 0));
            assert_eq!(p.lambda_sea, human("lambda_sea", &h1, 0));
            assert_eq!(p.prediction_error, human("prediction_error", &h1, 0));
            assert_eq!(p.theta_uncertainty, human("theta_uncertainty", &h1, 0));
            assert!(flat.distance <= p.distance && flat.distance <= h0.distance);
        }
    }

    /// The C step is `AnyAgent::step` with its output filled in: byte for byte, in 3-D and
    /// with several people (tests/capi.rs compares the planar one-person step with the typed
    /// agent), and a refused input leaves `*out` as it was.
    #[test]
    fn the_c_step_is_any_agent_step() {
        for (dim, humans, strategy) in [(2, 3, Strategy::RiskSeeking), (3, 2, Strategy::External)] {
            let mut c = crate::Config {
                dim,
                humans,
                ..crate::Config::default()
            };
            c.explore.strategy = strategy;
            let mut any = AnyAgent::new(c.clone()).unwrap();
            let handle = Box::into_raw(Box::new(SafeHriAgent::new(AnyAgent::new(c).unwrap())));
            let mut robot = vec![0.0; 2 * dim];
            robot[0] = -4.0;
            let goal = vec![4.0; dim];
            let people: Vec<f64> = (0..humans * 3 * dim)
                .map(|k| [1.0, -3.0, 0.0, 0.8, 0.0, 5.0][k % 6] + (k / (3 * dim)) as f64)
                .collect();
            let reference = vec![0.5; dim];
            let obs = |robot: &[f64], robot_len: usize| SafeHriObservation {
                robot: robot.as_ptr(),
                robot_len,
                robot_goal: goal.as_ptr(),
                robot_goal_len: dim,
                humans: people.as_ptr(),
                humans_len: people.len(),
                external_reference: reference.as_ptr(),
                external_reference_len: dim,
            };
            let mut got = SafeHriOutput::zeroed();
            for k in 0..20 {
                let flat = any
                    .step(&FlatInput {
                        present: &[],
                        goal_known: &[],
                        robot: &robot,
                        robot_goal: &goal,
                        humans: &people,
                        external_reference: Some(&reference),
                    })
                    .unwrap();
                let mut want = SafeHriOutput::zeroed();
                want.fill(&flat, &any.human(0).unwrap());
                // SAFETY: the handle is live and every pointer valid for the call.
                let status = unsafe { safehri_agent_step(handle, &obs(&robot, 2 * dim), &mut got) };
                assert_eq!(status, SAFEHRI_STATUS_OK);
                assert_eq!(bits(&got), bits(&want), "dim {dim}, step {k}");
                for i in 0..dim {
                    robot[i] += 0.1 * robot[dim + i];
                    robot[dim + i] += 0.1 * got.u[i];
                }
            }
            let before = bits(&got);
            // SAFETY: as above, with a robot array shorter than its dimension needs.
            let status = unsafe { safehri_agent_step(handle, &obs(&robot, 1), &mut got) };
            assert_eq!(status, SAFEHRI_STATUS_INVALID_INPUT);
            assert_eq!(bits(&got), before);
            // SAFETY: the handle is live and not used afterwards.
            unsafe { safehri_agent_free(handle) };
        }
    }

    #[test]
    fn output_layout_is_stable() {
        // The ABI freezes SafeHriOutput; a change of its size is a breaking change.
        assert_eq!(
            std::mem::size_of::<SafeHriOutput>(),
            8 + 8 * 6 + 8 * 5 + 8 * 42 + 8 * 4
        );
        assert_eq!(std::mem::size_of::<SafeHriObservation>(), 8 * 8);
        assert_eq!(std::mem::size_of::<SafeHriDims>(), 8 * 7);
    }
}
