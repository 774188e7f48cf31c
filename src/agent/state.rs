//! The agent's state as bytes: magic, version, D, P, the postcard payload, a CRC-32; and the
//! restore, which refuses bytes that are corrupt, of another layout, or outside the validity
//! rule (`validity`): a restored agent is one its configuration could have reached.

use super::validity::{check_model, check_track};
use super::Agent;
use crate::config::Pooling;
use crate::error::{Error, Result};

/// Magic bytes and version of the saved state.
const STATE_MAGIC: &[u8; 4] = b"SHRI";
/// Version of the saved-state layout; bumped on any change. 3: a CRC-32 of everything before
/// it closes the bytes. 5: `explore.horizon` in the configuration.
pub const STATE_VERSION: u16 = 5;
/// Bytes before the payload: magic (4), version (2), D (1), P (1).
pub const STATE_HEADER: usize = 8;
/// Bytes after the payload: the CRC-32 (IEEE, little endian) of the header and the payload.
pub const STATE_CHECKSUM: usize = 4;

/// The header of a saved agent state: what `from_bytes` checks before the payload, and what
/// `AnyAgent` dispatches on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct StateHeader {
    /// Layout version.
    pub version: u16,
    /// Position dimension D.
    pub dim: usize,
    /// Features per human P (the linear and the network model differ).
    pub features: usize,
}

impl StateHeader {
    /// Reads the header of `bytes` (magic, then version, D and P); errors on a short or
    /// foreign buffer or another version.
    pub fn peek(bytes: &[u8]) -> Result<StateHeader> {
        let Some(head) = bytes.get(..STATE_HEADER) else {
            return Err(Error::State(format!(
                "not a safehri state ({} bytes, shorter than its {STATE_HEADER}-byte header)",
                bytes.len()
            )));
        };
        if &head[..4] != STATE_MAGIC {
            return Err(Error::State("not a safehri state (bad magic)".into()));
        }
        let version = u16::from_le_bytes([head[4], head[5]]);
        if version != STATE_VERSION {
            return Err(Error::State(format!(
                "state version {version}, this build reads {STATE_VERSION} (states saved by \
                 another release cannot be restored: save them again with this one)"
            )));
        }
        Ok(StateHeader {
            version,
            dim: head[6] as usize,
            features: head[7] as usize,
        })
    }

    pub(super) fn write(&self, out: &mut Vec<u8>) {
        out.extend_from_slice(STATE_MAGIC);
        out.extend_from_slice(&self.version.to_le_bytes());
        out.push(self.dim as u8);
        out.push(self.features as u8);
    }
}

impl<const D: usize, const N: usize, const P: usize> Agent<D, N, P> {
    /// Checks what a checksum cannot: that decoded bytes describe an agent its configuration
    /// could have reached (counters, models, covariances, reports within the step's limits),
    /// so that a state crafted or corrupted before it was checksummed cannot make a step
    /// non-finite or index out of bounds.
    fn check_restored(&mut self) -> std::result::Result<(), String> {
        if self.interventions > self.steps {
            return Err(format!(
                "{} interventions in {} steps",
                self.interventions, self.steps
            ));
        }
        let (fresh, exact) = self.template.model.restore_reference(&self.config)?;
        if exact && self.template.model != fresh {
            return Err("the prior model disagrees with its configuration".into());
        }
        for (i, t) in std::iter::once(&mut *self.template)
            .chain(&mut self.tracks)
            .enumerate()
        {
            check_track(t, &fresh).map_err(|e| match i {
                0 => format!("prior: {e}"),
                _ => format!("person {}: {e}", i - 1),
            })?;
        }
        let pooled = self.config.estimator.pooling == Pooling::Crowd;
        match &mut self.crowd {
            Some(c) if pooled => {
                check_model(&mut c.model, &fresh).map_err(|e| format!("crowd model: {e}"))?;
                if !c.residual.is_consistent() {
                    return Err("crowd model: inconsistent residual covariance".into());
                }
            }
            None if !pooled => {}
            _ => return Err("the crowd model disagrees with estimator.pooling".into()),
        }
        if !self.calibration.is_consistent() {
            return Err("coverage scale kappa outside [1, 1000]".into());
        }
        Ok(())
    }

    /// The whole state as versioned bytes (no pointers): magic, version, dimension D, feature
    /// count P, payload, CRC-32.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(4096);
        StateHeader {
            version: STATE_VERSION,
            dim: D,
            features: P,
        }
        .write(&mut out);
        let payload = postcard::to_allocvec(self).expect("agent state always serializes");
        out.extend_from_slice(&payload);
        let crc = crc32fast::hash(&out);
        out.extend_from_slice(&crc.to_le_bytes());
        out
    }

    /// Restores an agent saved by `to_bytes`; continuing it is bit-identical to the original.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self> {
        let header = StateHeader::peek(bytes)?;
        if header.dim != D {
            return Err(Error::State(format!(
                "state is {}-dimensional, this agent is {D}-dimensional",
                header.dim
            )));
        }
        if header.features != P {
            return Err(Error::State(format!(
                "state has {} features per human, this agent has {P} (linear and network models differ)",
                header.features
            )));
        }
        // A CRC-32 detects every single-bit flip and burst of up to 32 bits: corrupted bytes
        // are refused before anything is decoded.
        let Some(body_len) = bytes.len().checked_sub(STATE_CHECKSUM) else {
            return Err(Error::State("truncated state (no checksum)".into()));
        };
        let (body, tail) = bytes.split_at(body_len);
        if body_len < STATE_HEADER {
            return Err(Error::State("truncated state (no payload)".into()));
        }
        let stored = u32::from_le_bytes([tail[0], tail[1], tail[2], tail[3]]);
        let actual = crc32fast::hash(body);
        if stored != actual {
            return Err(Error::State(format!(
                "corrupt state: checksum {stored:08x} does not match its contents ({actual:08x})"
            )));
        }
        let (mut agent, rest): (Self, &[u8]) = postcard::take_from_bytes(&body[STATE_HEADER..])
            .map_err(|e| Error::State(format!("corrupt payload: {e}")))?;
        if !rest.is_empty() {
            return Err(Error::State(format!("{} trailing bytes", rest.len())));
        }
        agent
            .config
            .validate()
            .map_err(|e| Error::State(format!("saved config invalid: {e}")))?;
        if agent.tracks.len() != agent.config.humans || agent.config.dim != D {
            return Err(Error::State(
                "saved humans or dimension disagree with its config".into(),
            ));
        }
        agent
            .check_restored()
            .map_err(|e| Error::State(format!("inconsistent state: {e}")))?;
        agent.build_scratch();
        Ok(agent)
    }
}
