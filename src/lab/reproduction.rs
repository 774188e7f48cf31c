//! The paper's reproduction: every run of the grid (`experiments::run_grid`), then the paper's
//! claims checked on them (`claims::check`); and the confirmation of the claims the episodes
//! did not settle, on more episodes (`confirm`).

use crate::error::{Error, Result};
use crate::lab::claims;
use crate::lab::experiments::{run_grid, ExperimentSettings, RunResult, Summary};
use crate::lab::stats::{Claim, Verdict};
use serde::{Deserialize, Serialize};

/// Runs the grid and checks the claims; `progress(done, total, label)` is called after each run.
pub fn reproduce(
    s: &ExperimentSettings,
    progress: &(dyn Fn(usize, usize, &str) + Sync),
) -> Result<(Summary, Vec<RunResult>)> {
    let (mut summary, results) = run_grid(s, progress)?;
    summary.claims = claims::check(&summary);
    Ok((summary, results))
}

/// Below this p-value (before the family's adjustment) an inconclusive claim is unsettled:
/// its data lean one way and more episodes may decide it.
pub const UNSETTLED_P: f64 = 0.2;

/// Whether `c` is a claim the episodes did not settle: inconclusive, its runs not identical,
/// and its p-value before adjustment below `UNSETTLED_P`.
pub fn unsettled(c: &Claim) -> bool {
    c.verdict == Verdict::Inconclusive && c.note.is_empty() && c.p_value < UNSETTLED_P
}

/// One unsettled claim at the first pass's episodes and at the confirmation's.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Confirmed {
    /// The claim as the first pass found it.
    pub before: Claim,
    /// The same comparison on the confirmation's episodes, adjusted with its regime's family
    /// there.
    pub after: Claim,
}

/// `reproduce --confirm N`: the unsettled claims checked again on more episodes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Confirmation {
    /// Episodes of the first pass.
    pub episodes_before: usize,
    /// Episodes of the confirmation (its first `episodes_before` are the first pass's: the
    /// episodes are seeded by their index).
    pub episodes: usize,
    /// The regimes run again (those with an unsettled claim).
    pub regimes: Vec<String>,
    /// Every unsettled claim, before and after.
    pub claims: Vec<Confirmed>,
}

/// Runs the regimes of `first` that have unsettled claims again on `episodes` episodes and
/// checks their claims anew, each regime's claims one family as in the first pass (so a
/// settled claim of those regimes counts in the adjustment as before). `first` must come from
/// `reproduce(s, ..)`.
pub fn confirm(
    s: &ExperimentSettings,
    first: &Summary,
    episodes: usize,
    progress: &(dyn Fn(usize, usize, &str) + Sync),
) -> Result<Confirmation> {
    if episodes <= s.episodes {
        return Err(Error::config(
            "confirm",
            format!(
                "the confirmation needs more episodes than the first pass ({}), got {episodes}",
                s.episodes
            ),
        ));
    }
    let open: Vec<&Claim> = first.claims.iter().filter(|c| unsettled(c)).collect();
    let regimes: Vec<String> = s
        .regimes
        .iter()
        .map(|r| r.name.clone())
        .filter(|name| open.iter().any(|c| &c.regime == name))
        .collect();
    let mut confirmation = Confirmation {
        episodes_before: s.episodes,
        episodes,
        regimes: regimes.clone(),
        claims: Vec::new(),
    };
    if open.is_empty() {
        return Ok(confirmation);
    }
    let again = ExperimentSettings {
        episodes,
        regimes: s
            .regimes
            .iter()
            .filter(|r| regimes.contains(&r.name))
            .cloned()
            .collect(),
        ..s.clone()
    };
    let (summary, _) = reproduce(&again, progress)?;
    for before in open {
        let same = |c: &&Claim| {
            (
                &c.id,
                &c.regime,
                &c.uncertainty,
                &c.safety,
                c.objective,
                &c.compared,
            ) == (
                &before.id,
                &before.regime,
                &before.uncertainty,
                &before.safety,
                before.objective,
                &before.compared,
            )
        };
        let after = summary.claims.iter().find(same).ok_or_else(|| {
            Error::Numerical(format!(
                "the confirmation has no claim {} ({}, {}): `first` is not of these settings",
                before.id, before.regime, before.compared
            ))
        })?;
        confirmation.claims.push(Confirmed {
            before: before.clone(),
            after: after.clone(),
        });
    }
    Ok(confirmation)
}
