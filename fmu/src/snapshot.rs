//! FMU states, whatever the standard: GetFMUState / SetFMUState keep an in-memory copy of the
//! model; SerializeFMUState writes it as versioned bytes without pointers: `SHFM`, the layout
//! version (u16, little endian), the token (GUID), then a postcard payload with the mode, the times,
//! the sample count, the parameters, inputs (presence and goal-known flags included) and
//! outputs and the agent's own versioned bytes, then a CRC-32 (little endian) of everything
//! before it: corrupted bytes are refused before they are decoded, and what decodes is
//! checked for consistency.

use crate::instance::{Instance, Model};
use crate::mode::Mode;
use crate::parameters::Params;
use crate::variables::{n_outputs, person_of_input, FMU_MAX_HUMANS, N_INPUTS};
use safehri::any_agent::AnyAgent;
use serde::{Deserialize, Serialize};

/// Magic bytes of a serialized FMU state.
pub const STATE_MAGIC: &[u8; 4] = b"SHFM";
/// Layout version of a serialized FMU state; bumped on any change. 5: the closing CRC-32;
/// 6: `FMU_MAX_HUMANS` person slots (32, from 8) and their presence inputs; 7: the
/// goal-known inputs (`human_goal[i].known`); 8: the version-neutral modes (FMI 2.0 and FMI
/// 3.0 save the same model); 9: the agent's configuration has `explore.horizon`.
pub const STATE_VERSION: u16 = 9;
/// Bytes of the closing checksum.
const CHECKSUM: usize = 4;
/// Tag of an in-memory FMU state (detects foreign pointers).
pub const SAVED_TAG: u64 = 0x5348_5249_5354_4154;

/// An FMU state (what fmi2FMUstate and fmi3FMUState point to).
#[derive(Clone, Debug)]
pub struct SavedState {
    /// `SAVED_TAG`.
    pub tag: u64,
    /// The model at the time of GetFMUState.
    pub model: Model,
}

impl SavedState {
    /// A state holding a copy of `model`.
    pub fn of(model: &Model) -> Self {
        SavedState {
            tag: SAVED_TAG,
            model: model.clone(),
        }
    }
}

/// Serialized form of `Model` (the agent as its own versioned bytes).
#[derive(Serialize, Deserialize)]
struct SavedModel {
    mode: Mode,
    start_time: f64,
    time: f64,
    samples: u64,
    params: Params,
    inputs: Vec<f64>,
    outputs: Vec<f64>,
    ids: Vec<i32>,
    last_ids: Vec<i32>,
    present: Vec<bool>,
    goal_known: Vec<bool>,
    agent: Option<Vec<u8>>,
}

impl Instance {
    /// The serialized form of a saved state.
    pub fn serialize(&self, s: &SavedState) -> Vec<u8> {
        let m = &s.model;
        let saved = SavedModel {
            mode: m.mode,
            start_time: m.start_time,
            time: m.time,
            samples: m.samples,
            params: m.params.clone(),
            inputs: m.inputs.clone(),
            outputs: m.outputs.clone(),
            ids: m.ids.clone(),
            last_ids: m.last_ids.clone(),
            present: m.present.clone(),
            goal_known: m.goal_known.clone(),
            agent: m.agent.as_ref().map(|a| a.to_bytes()),
        };
        let mut out = Vec::with_capacity(8 * 1024);
        out.extend_from_slice(STATE_MAGIC);
        out.extend_from_slice(&STATE_VERSION.to_le_bytes());
        out.extend_from_slice(self.token.as_bytes());
        out.extend_from_slice(&postcard::to_allocvec(&saved).expect("FMU state serializes"));
        let crc = crc32fast::hash(&out);
        out.extend_from_slice(&crc.to_le_bytes());
        out
    }

    /// A saved state from its serialized form; refuses other versions, other models and
    /// inconsistent contents.
    pub fn deserialize(&self, bytes: &[u8]) -> Result<SavedState, String> {
        let head = 4 + 2 + self.token.len();
        if bytes.len() < head || &bytes[..4] != STATE_MAGIC {
            return Err("not a serialized SafeHri state (bad magic or too short)".into());
        }
        let version = u16::from_le_bytes([bytes[4], bytes[5]]);
        if version < STATE_VERSION {
            let what = if version == 8 {
                "version 8: no `explore.horizon` in the agent's configuration"
            } else if version == 7 {
                "version 7: FMI 2.0 modes"
            } else if version == 6 {
                "version 6: no `human_goal[i].known` inputs"
            } else {
                "version 5 and before: 8 person slots, no presence inputs"
            };
            return Err(format!(
                "serialized state version {version}, this FMU reads {STATE_VERSION}: states \
                 serialized by an earlier release ({what}) cannot be restored; run the \
                 scenario again with this release"
            ));
        }
        if version != STATE_VERSION {
            return Err(format!(
                "serialized state version {version}, this FMU reads {STATE_VERSION} (states \
                 serialized by a later release cannot be restored)"
            ));
        }
        if &bytes[6..head] != self.token.as_bytes() {
            return Err("serialized state is from another model or standard (its token, the GUID or instantiationToken, differs)".into());
        }
        if bytes.len() < head + CHECKSUM {
            return Err("serialized state is truncated (no checksum)".into());
        }
        let (body, tail) = bytes.split_at(bytes.len() - CHECKSUM);
        let stored = u32::from_le_bytes([tail[0], tail[1], tail[2], tail[3]]);
        if stored != crc32fast::hash(body) {
            return Err("serialized state is corrupt (checksum mismatch)".into());
        }
        let (saved, rest): (SavedModel, &[u8]) = postcard::take_from_bytes(&body[head..])
            .map_err(|e| format!("corrupt serialized state: {e}"))?;
        if !rest.is_empty() {
            return Err(format!("{} trailing bytes in serialized state", rest.len()));
        }
        let agent = saved
            .agent
            .as_deref()
            .map(AnyAgent::from_bytes)
            .transpose()
            .map_err(|e| e.to_string())?;
        if saved.mode == Mode::Error || saved.mode.has_agent() != agent.is_some() {
            return Err(format!(
                "serialized state is inconsistent (mode {:?})",
                saved.mode
            ));
        }
        if let Some(a) = &agent {
            if a.config() != &saved.params.config {
                return Err(
                    "serialized state is inconsistent (agent and parameters differ)".into(),
                );
            }
        }
        saved
            .params
            .config
            .validate()
            .map_err(|e| format!("serialized state: {e}"))?;
        if saved.inputs.len() != N_INPUTS
            || saved.outputs.len() != n_outputs()
            || saved.ids.len() != FMU_MAX_HUMANS
            || saved.last_ids.len() != FMU_MAX_HUMANS
            || saved.present.len() != FMU_MAX_HUMANS
            || saved.goal_known.len() != FMU_MAX_HUMANS
        {
            return Err(format!(
                "serialized state has {} inputs, {} outputs and {} person slots, this FMU \
                 {N_INPUTS}, {} and {FMU_MAX_HUMANS}",
                saved.inputs.len(),
                saved.outputs.len(),
                saved.present.len(),
                n_outputs()
            ));
        }
        // Outputs may be NaN or infinite where the contract says so (objective, backstop_phi,
        // an absent slot's phi and distance); a person's inputs may be "no data" (checked at
        // the step if the slot is present), the robot's may not.
        let finite = saved
            .inputs
            .iter()
            .enumerate()
            .all(|(i, x)| x.is_finite() || person_of_input(i).is_some())
            && saved.time.is_finite()
            && saved.start_time.is_finite()
            && saved.time >= saved.start_time;
        if !finite {
            return Err(
                "serialized state holds non-finite values or a time before its start".into(),
            );
        }
        // The agent counts the samples it stepped (it may also have been reset with the FMU).
        if let Some(a) = &agent {
            let steps = a.steps();
            if steps > saved.samples {
                return Err(format!(
                    "serialized state is inconsistent ({steps} agent steps in {} samples)",
                    saved.samples
                ));
            }
        }
        let model = Model {
            mode: saved.mode,
            start_time: saved.start_time,
            time: saved.time,
            samples: saved.samples,
            params: saved.params,
            inputs: saved.inputs,
            outputs: saved.outputs,
            ids: saved.ids,
            last_ids: saved.last_ids,
            present: saved.present,
            goal_known: saved.goal_known,
            agent,
        };
        // The time lies in the sample period that ends at the next sample instant.
        let (next, dt) = (model.next_sample(), model.params.config.dt);
        if model.time > next + 1e-6 * dt || (model.samples > 0 && model.time < next - dt) {
            return Err("serialized state is inconsistent (time and samples differ)".into());
        }
        Ok(SavedState {
            tag: SAVED_TAG,
            model,
        })
    }
}

/// FMU states as the importer holds them: opaque pointers to boxed `SavedState`s (tagged, so
/// that a foreign pointer is refused). Both standards' GetFMUState, SetFMUState,
/// FreeFMUState, SerializedFMUStateSize, SerializeFMUState and DeserializeFMUState are these.
pub mod handles {
    use super::{SavedState, SAVED_TAG};
    use crate::instance::Instance;
    use std::ffi::c_void;
    use std::ptr;

    /// The saved state behind `s`, or an error for NULL or a pointer that is not a state of
    /// this FMU (its tag is checked).
    ///
    /// # Safety
    /// `s` is NULL or a state of this FMU not yet freed, not used elsewhere during `'a`.
    pub unsafe fn saved<'a>(s: *mut c_void) -> Result<&'a mut SavedState, String> {
        let p = s as *mut SavedState;
        // SAFETY: `p` is not NULL (checked first) and, by the contract, points to a live state.
        if p.is_null() || unsafe { (*p).tag } != SAVED_TAG {
            Err("FMUState is NULL or not a state of this FMU".into())
        } else {
            // SAFETY: as above, and the tag says it is one of ours; the caller gives exclusive
            // use.
            Ok(unsafe { &mut *p })
        }
    }

    /// GetFMUState: a new state in `*slot` (NULL), or the state there overwritten.
    ///
    /// # Safety
    /// `*slot` is NULL or a state of this FMU not yet freed.
    pub unsafe fn get(inst: &Instance, slot: &mut *mut c_void) -> Result<(), String> {
        if slot.is_null() {
            *slot = Box::into_raw(Box::new(SavedState::of(&inst.model))) as *mut c_void;
        } else {
            // SAFETY: forwarded (the contract).
            unsafe { saved(*slot) }?.model = inst.model.clone();
        }
        Ok(())
    }

    /// SetFMUState: the instance's model becomes the saved one (also out of Error).
    ///
    /// # Safety
    /// `state` is NULL or a state of this FMU not yet freed.
    pub unsafe fn set(inst: &mut Instance, state: *mut c_void) -> Result<(), String> {
        // SAFETY: forwarded (the contract).
        inst.model = unsafe { saved(state) }?.model.clone();
        Ok(())
    }

    /// FreeFMUState: frees `*slot` and sets it to NULL (NULL is a no-op).
    ///
    /// # Safety
    /// `*slot` is NULL or a state of this FMU, allocated here and not freed yet.
    pub unsafe fn free(slot: &mut *mut c_void) -> Result<(), String> {
        if slot.is_null() {
            return Ok(());
        }
        // SAFETY: forwarded (the contract).
        let s = unsafe { saved(*slot) }?;
        s.tag = 0;
        // SAFETY: a Box allocated by `get` or `deserialize` (the tag was ours), not used after.
        drop(unsafe { Box::from_raw(s as *mut SavedState) });
        *slot = ptr::null_mut();
        Ok(())
    }

    /// The serialized bytes of the state at `state`.
    ///
    /// # Safety
    /// `state` is NULL or a state of this FMU not yet freed.
    pub unsafe fn serialized(inst: &Instance, state: *mut c_void) -> Result<Vec<u8>, String> {
        // SAFETY: forwarded (the contract).
        Ok(inst.serialize(unsafe { saved(state) }?))
    }

    /// DeserializeFMUState: a new state in `*slot` (NULL), or the state there overwritten.
    ///
    /// # Safety
    /// `*slot` is NULL or a state of this FMU not yet freed.
    pub unsafe fn deserialize(
        inst: &Instance,
        bytes: &[u8],
        slot: &mut *mut c_void,
    ) -> Result<(), String> {
        let restored = inst.deserialize(bytes)?;
        if slot.is_null() {
            *slot = Box::into_raw(Box::new(restored)) as *mut c_void;
        } else {
            // SAFETY: forwarded (the contract).
            *unsafe { saved(*slot) }? = restored;
        }
        Ok(())
    }
}
