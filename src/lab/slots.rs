//! Recorded people in an agent's person slots (`predict`, `replay`): a person keeps their slot
//! while in view; a slot is freed when its person leaves and taken by the next arrival. The
//! checks both commands make of a recording before they build an agent are here too.

use crate::config::MAX_HUMANS;
use crate::error::{Error, Result};

/// Refuses what one planar agent cannot guard: `dim` other than 2, or more than MAX_HUMANS
/// people in view at once in recording `name`.
pub fn check_recording(name: &str, dim: usize, most: usize) -> Result<()> {
    if dim != 2 {
        return Err(Error::config(
            "dim",
            format!("recordings are planar: needs dim = 2, got {dim}"),
        ));
    }
    if most > MAX_HUMANS {
        return Err(Error::input(
            "recording",
            format!(
                "{name} has {most} people in view at once; one agent guards at most {MAX_HUMANS} \
                 (MAX_HUMANS)"
            ),
        ));
    }
    Ok(())
}

/// Which recorded person holds which slot.
pub struct Slots {
    slot_of: Vec<Option<usize>>,
    holder: Vec<Option<usize>>,
}

impl Slots {
    /// `people` recorded people, `slots` slots, all free.
    pub fn new(people: usize, slots: usize) -> Slots {
        Slots {
            slot_of: vec![None; people],
            holder: vec![None; slots],
        }
    }

    /// Frees the slot of everyone no longer `in_view`, calling `freed(slot, person)` for each.
    pub fn leave(&mut self, in_view: impl Fn(usize) -> bool, mut freed: impl FnMut(usize, usize)) {
        for (slot, h) in self.holder.iter_mut().enumerate() {
            if let Some(p) = *h {
                if !in_view(p) {
                    self.slot_of[p] = None;
                    *h = None;
                    freed(slot, p);
                }
            }
        }
    }

    /// The slot of `person` and whether they took it just now (a free one: the caller
    /// restarts it). Panics when no slot is free: there are as many as people at once.
    pub fn take(&mut self, person: usize) -> (usize, bool) {
        if let Some(slot) = self.slot_of[person] {
            return (slot, false);
        }
        let slot = self
            .holder
            .iter()
            .position(Option::is_none)
            .expect("slots for the most in view at once");
        self.holder[slot] = Some(person);
        self.slot_of[person] = Some(slot);
        (slot, true)
    }

    /// The slot `person` holds, if any.
    pub fn slot(&self, person: usize) -> Option<usize> {
        self.slot_of[person]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A person keeps their slot while in view; a leaver's slot goes to the next arrival.
    #[test]
    fn a_leavers_slot_goes_to_the_next_arrival() {
        let mut s = Slots::new(4, 2);
        assert_eq!(s.take(0), (0, true));
        assert_eq!(s.take(1), (1, true));
        assert_eq!(s.take(0), (0, false));
        let mut freed = Vec::new();
        s.leave(|p| p != 0, |slot, p| freed.push((slot, p)));
        assert_eq!(freed, [(0, 0)]);
        assert_eq!(s.slot(0), None);
        assert_eq!(s.take(3), (0, true));
        assert_eq!(s.slot(1), Some(1));
        assert!(check_recording("r", 3, 1).is_err());
        let e = check_recording("r", 2, MAX_HUMANS + 1).unwrap_err();
        assert!(e.to_string().contains("MAX_HUMANS"), "{e}");
        assert!(check_recording("r", 2, MAX_HUMANS).is_ok());
    }
}
