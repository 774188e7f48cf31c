//! The compute budget of one step: its worst-case cost follows from the settings, so that
//! validation can refuse settings whose step could overrun a control period.
//!
//! The step is dominated by the exploring strategies' search (and a strategy can be switched
//! at run time, so every configuration is costed as exploring): the objective is evaluated at
//! `candidates` controls (the anchor, `grid`^dim grid points, `samples` random points, and
//! 2 dim points per `refine` round), each for every person. One evaluation costs a fixed
//! number of nanoseconds per model (the linear model's features and five P x P products; the
//! network model's forward pass on top), measured by `safehri bench` on the development
//! machine (2 cores shared with other builds) and rounded up. In 3D with two people or more
//! the reported reachable-set size is a grid estimate whose cost grows with the people. So
//!
//!   predicted = BASE + humans (PER_PERSON + candidates x per_evaluation(model, dim))
//!               [+ REACHABLE_3D + humans REACHABLE_3D_PER_PERSON in 3D] ns,
//!
//! and validation refuses a configuration whose prediction exceeds `STEP_BUDGET_NS`, 4 ms of
//! the 10 ms no step may take: the rest is the margin a shared, loaded machine needs (the
//! largest allowed configurations measured 1.5 to 2.5 times their prediction under the load
//! of other builds; docs/robustness.md).

use crate::config::codes::HumanModelKind;

/// What the cost of a step depends on (the configuration's settings; this module reads no
/// configuration, only its codes, so that the configuration can ask it).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct StepShape {
    /// People guarded.
    pub humans: usize,
    /// Position dimension.
    pub dim: usize,
    /// Grid points per control axis.
    pub grid: usize,
    /// Random candidates.
    pub samples: usize,
    /// Pattern-search rounds.
    pub refine: usize,
    /// The human model.
    pub model: HumanModelKind,
}

/// The largest predicted worst-case step a configuration may have (ns): 4 of the 10 ms bound,
/// the rest a margin for a loaded or slower machine.
pub const STEP_BUDGET_NS: f64 = 4.0e6;

/// Fixed cost of a step (ns): validation, the monitor's set-up, the reachable set.
pub const BASE_NS: f64 = 5.0e3;

/// Cost per person outside the search (ns): estimator update, prediction, the person's rows
/// of the QP (the network model's forward pass is counted as one more evaluation).
pub const PER_PERSON_NS: f64 = 6.0e3;

/// The reported reachable-set size in 3D with two people or more is a 48^3-point estimate
/// (`safety::reachable`): this much (ns) plus `REACHABLE_3D_PER_PERSON_NS` per person.
pub const REACHABLE_3D_NS: f64 = 5.0e5;

/// See `REACHABLE_3D_NS`.
pub const REACHABLE_3D_PER_PERSON_NS: f64 = 2.0e5;

impl StepShape {
    /// Cost of one objective evaluation for one person (ns), by model and dimension.
    pub fn per_evaluation_ns(&self) -> f64 {
        match (self.model, self.dim) {
            // P = D features: far fewer products than the linear model's P = 4D.
            (HumanModelKind::ConstantVelocity, 2) => 150.0,
            (HumanModelKind::ConstantVelocity, _) => 300.0,
            (HumanModelKind::Linear, 2) => 350.0,
            (HumanModelKind::Linear, _) => 900.0,
            (HumanModelKind::Mlp, _) => 12_000.0,
        }
    }

    /// Objective evaluations per person of one exploring step.
    pub fn candidates(&self) -> usize {
        1 + self.grid.saturating_pow(self.dim as u32) + self.samples + 2 * self.dim * self.refine
    }

    /// The predicted worst-case cost of one step (ns).
    pub fn predicted_ns(&self) -> f64 {
        let per_eval = self.per_evaluation_ns();
        // The network also runs once per person for the observed step.
        let forward = if self.model == HumanModelKind::Mlp {
            per_eval
        } else {
            0.0
        };
        let evals = self.candidates() as f64;
        let people = self.humans as f64;
        let reachable = if self.dim == 3 && self.humans >= 2 {
            REACHABLE_3D_NS + people * REACHABLE_3D_PER_PERSON_NS
        } else {
            0.0
        };
        BASE_NS + reachable + people * (PER_PERSON_NS + forward + evals * per_eval)
    }

    /// Why this shape is over the budget, if it is.
    pub fn over_budget(&self) -> Option<String> {
        let ns = self.predicted_ns();
        if ns <= STEP_BUDGET_NS {
            return None;
        }
        Some(format!(
            "the worst-case step would take about {:.1} ms ({} people x {} candidate controls \
             x {:.0} ns with the {} model in {} dimensions), over the budget of {:.1} ms: reduce \
             explore.grid (grid^dim points), explore.samples, explore.refine or humans",
            ns / 1e6,
            self.humans,
            self.candidates(),
            self.per_evaluation_ns(),
            self.model.name(),
            self.dim,
            STEP_BUDGET_NS / 1e6
        ))
    }
}
