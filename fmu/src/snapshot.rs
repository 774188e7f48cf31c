//! FMU states: fmi2GetFMUstate / fmi2SetFMUstate keep an in-memory copy of the model;
//! fmi2SerializeFMUstate writes it as versioned bytes without pointers: `SHFM`, the layout
//! version (u16, little endian), the GUID, then a postcard payload with the mode, the times,
//! the sample count, the parameters, inputs and outputs and the agent's own versioned bytes.

use crate::instance::{Instance, Model};
use crate::parameters::Params;
use crate::state_machine::Mode;
use crate::variables::{N_INPUTS, N_OUTPUTS};
use safehri::any_agent::AnyAgent;
use serde::{Deserialize, Serialize};

/// Magic bytes of a serialized FMU state.
pub const STATE_MAGIC: &[u8; 4] = b"SHFM";
/// Layout version of a serialized FMU state; bumped on any change.
pub const STATE_VERSION: u16 = 3;
/// Tag of an in-memory FMU state (detects foreign pointers).
pub const SAVED_TAG: u64 = 0x5348_5249_5354_4154;

/// An FMU state (what fmi2FMUstate points to).
#[derive(Clone, Debug)]
pub struct SavedState {
    /// `SAVED_TAG`.
    pub tag: u64,
    /// The model at the time of fmi2GetFMUstate.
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
    inputs: [f64; N_INPUTS],
    outputs: [f64; N_OUTPUTS],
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
            inputs: m.inputs,
            outputs: m.outputs,
            agent: m.agent.as_ref().map(|a| a.to_bytes()),
        };
        let mut out = Vec::with_capacity(8 * 1024);
        out.extend_from_slice(STATE_MAGIC);
        out.extend_from_slice(&STATE_VERSION.to_le_bytes());
        out.extend_from_slice(self.guid.as_bytes());
        out.extend_from_slice(&postcard::to_allocvec(&saved).expect("FMU state serializes"));
        out
    }

    /// A saved state from its serialized form; refuses other versions, other models and
    /// inconsistent contents.
    pub fn deserialize(&self, bytes: &[u8]) -> Result<SavedState, String> {
        let head = 4 + 2 + self.guid.len();
        if bytes.len() < head || &bytes[..4] != STATE_MAGIC {
            return Err("not a serialized SafeHri state (bad magic or too short)".into());
        }
        let version = u16::from_le_bytes([bytes[4], bytes[5]]);
        if version != STATE_VERSION {
            return Err(format!(
                "serialized state version {version}, this FMU reads {STATE_VERSION}"
            ));
        }
        if &bytes[6..head] != self.guid.as_bytes() {
            return Err("serialized state is from another model (GUID differs)".into());
        }
        let (saved, rest): (SavedModel, &[u8]) = postcard::take_from_bytes(&bytes[head..])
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
                "serialized state is inconsistent (mode {})",
                saved.mode.name()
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
        let finite = saved
            .inputs
            .iter()
            .chain(&saved.outputs)
            .all(|x| x.is_finite())
            && saved.time.is_finite()
            && saved.start_time.is_finite();
        if !finite {
            return Err("serialized state holds non-finite values".into());
        }
        let model = Model {
            mode: saved.mode,
            start_time: saved.start_time,
            time: saved.time,
            samples: saved.samples,
            params: saved.params,
            inputs: saved.inputs,
            outputs: saved.outputs,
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
