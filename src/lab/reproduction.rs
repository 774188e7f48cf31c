//! The paper's reproduction: every run of the grid (`experiments::run_grid`), then the paper's
//! claims checked on them (`claims::check`).

use crate::error::Result;
use crate::lab::claims;
use crate::lab::experiments::{run_grid, ExperimentSettings, RunResult, Summary};

/// Runs the grid and checks the claims; `progress(done, total, label)` is called after each run.
pub fn reproduce(
    s: &ExperimentSettings,
    progress: &(dyn Fn(usize, usize, &str) + Sync),
) -> Result<(Summary, Vec<RunResult>)> {
    let (mut summary, results) = run_grid(s, progress)?;
    summary.claims = claims::check(&summary);
    Ok((summary, results))
}
