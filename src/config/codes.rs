//! The settings' enums and their one table of integer codes and spellings (`codes!`): what
//! the C ABI, the FMU parameters, the reports and Python translate from (never redefine). A
//! room below the rest of the configuration, so that the compute budget can name the human
//! model the configuration asks it about.

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

/// The integer code and the configuration spelling of every value of a settings enum: the one
/// table the C ABI, the FMU, the reports and Python translate from (never redefine).
macro_rules! codes {
    ($ty:ident { $($variant:ident = $code:literal, $name:literal;)+ }) => {
        impl $ty {
            /// Every value, in code order.
            pub const ALL: &'static [$ty] = &[$($ty::$variant),+];

            /// The integer code (C ABI, FMU parameters).
            pub fn code(self) -> i32 {
                match self {
                    $($ty::$variant => $code,)+
                }
            }

            /// The value of an integer code.
            pub fn from_code(code: i32) -> Option<Self> {
                match code {
                    $($code => Some($ty::$variant),)+
                    _ => None,
                }
            }

            /// The spelling in configuration text.
            pub fn name(self) -> &'static str {
                match self {
                    $($ty::$variant => $name,)+
                }
            }
        }

        impl std::fmt::Display for $ty {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(self.name())
            }
        }

        impl std::str::FromStr for $ty {
            type Err = Error;
            fn from_str(s: &str) -> Result<Self> {
                $ty::ALL.iter().copied().find(|v| v.name() == s).ok_or_else(|| {
                    let names: Vec<&str> = $ty::ALL.iter().map(|v| v.name()).collect();
                    Error::Parse(format!(
                        "unknown {} `{s}` (one of: {})",
                        stringify!($ty).to_lowercase(),
                        names.join(", ")
                    ))
                })
            }
        }
    };
}

/// The robot's model of the person.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum HumanModelKind {
    /// Analytic features (potential-field model class), paper Sections V to VII.
    Linear,
    /// A trained network whose last layer is adapted online, paper Section VIII (planar only).
    Mlp,
    /// The constant-velocity person (`human::constant_velocity`): varphi = v_H, no goal and no
    /// robot term; the baseline recorded pedestrians are measured against.
    ConstantVelocity,
}

/// Which blocks of theta the robot estimates (paper Section V, "Types of uncertainties").
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Uncertainty {
    /// Only the robot-independent block (terms in x_H and the goal).
    Intrinsic,
    /// Only the robot-dependent block (terms in x_R).
    Interactive,
    /// Both blocks.
    Full,
}

/// How the reference control is chosen (paper Section VI).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Strategy {
    /// u_ref = -K (x_R - x_G^R).
    RiskNeutral,
    /// u_ref = argmax_u ||Sigma_theta(k+2)|| (eq. risk_seeking).
    RiskSeeking,
    /// u_ref = argmin_u ||Sigma_theta(k+2)|| (eq. risk_averse).
    RiskAverse,
    /// u_ref given by the caller each step.
    External,
}

/// Matrix norm used in the exploration objective J(u) = ||Sigma_theta(k+2)||.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CovNorm {
    /// Frobenius norm.
    Frobenius,
    /// Trace (the nuclear norm of a PSD matrix).
    Trace,
}

/// How the parameter drift Delta theta = theta(k+1) - theta(k) enters Sigma_theta.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Drift {
    /// Zero-mean drift (a random walk of variance d_theta^2 per step and parameter) with each
    /// parameter's variance capped at `sigma_cap` times its prior: Sigma_theta stays bounded
    /// over any horizon whatever the excitation (docs/design.md, "Bounded uncertainty").
    Bounded,
    /// The paper's deterministic drift d_theta (eq. msee_theta exactly): E\[theta_tilde\] grows
    /// by d_theta every step, so Sigma_theta grows quadratically in unexcited directions.
    Paper,
}

/// What the exploring strategies maximize (risk-seeking) or minimize (risk-averse).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Objective {
    /// The paper's J(u) = ||Sigma_theta(k+2)|| (eqs. risk_seeking, risk_averse). Whether more
    /// excitation raises or lowers it depends on W, F(0) and Sigma_theta(0) (docs/reproduce.md).
    SigmaNorm,
    /// The expected information gain of the next observation about theta,
    /// log det(I + Phi(k+1) Sigma_theta(k+1) Phi(k+1)^T W^-1): it always grows with excitation.
    InformationGain,
    /// The expected reduction of the person's predictive variance, sum_j tr(Phi_j Sigma_theta
    /// Phi_j^T), at the regressors of the next `explore.horizon` states the model predicts
    /// for them (the robot on its risk-neutral path): a V-optimal design criterion aimed at
    /// what the held-out error measures.
    PredictiveVariance,
}

/// What the monitor applies when no control satisfies every constraint (several people whose
/// constraints conflict; `safety::fallback`). One person: always the least violation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Fallback {
    /// The control that violates the largest constraint least (min over the box of the largest
    /// violation), every person alike.
    LeastViolation,
    /// The people closing in first, by time to collision: the longest prefix of that order
    /// that can be defended is, exactly; the others get the least violation left.
    ImminentFirst,
    /// The backstop rows of people not closing in are dropped, then the least violation.
    DropReceding,
    /// The control (of a grid over the box) whose smallest distance to anyone over the next
    /// second is largest, people walking on as predicted and as observed.
    MaxMinMargin,
}

codes!(Fallback {
    LeastViolation = 0, "least_violation";
    ImminentFirst = 1, "imminent_first";
    DropReceding = 2, "drop_receding";
    MaxMinMargin = 3, "max_min_margin";
});

/// Whose data an estimator learns from (`estimator.pooling`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Pooling {
    /// Each person's own estimator, learned from that person alone (the paper).
    Person,
    /// One estimator for everyone the agent guards: every present person's transition updates
    /// it and every person is predicted with it (people whose individual model cannot be
    /// learned in the few seconds they are in view, such as passers-by).
    Crowd,
}

codes!(Pooling {
    Person = 0, "person";
    Crowd = 1, "crowd";
});

codes!(HumanModelKind {
    Linear = 0, "linear";
    Mlp = 1, "mlp";
    ConstantVelocity = 2, "constant_velocity";
});

codes!(Uncertainty {
    Intrinsic = 0, "intrinsic";
    Interactive = 1, "interactive";
    Full = 2, "full";
});

codes!(Objective {
    SigmaNorm = 0, "sigma_norm";
    InformationGain = 1, "information_gain";
    PredictiveVariance = 2, "predictive_variance";
});

/// The risk-neutral reference (`explore.neutral`), also the exploring strategies' anchor.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Neutral {
    /// The paper's feedback u = -K (x_R - x_G^R), straight at the goal.
    Feedback,
    /// The same feedback towards a velocity target that keeps clear of the people's predicted
    /// paths over `explore.detour_horizon` (`explore::detour`); the paper's where it is clear.
    Detour,
}

codes!(Neutral {
    Feedback = 0, "feedback";
    Detour = 1, "detour";
});

codes!(Strategy {
    RiskNeutral = 0, "risk_neutral";
    RiskSeeking = 1, "risk_seeking";
    RiskAverse = 2, "risk_averse";
    External = 3, "external";
});
