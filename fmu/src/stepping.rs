//! fmi2DoStep on an instance. The FMU is a sampled controller: the agent steps at the sample
//! instants start_time + k dt, from the inputs at that instant, and its outputs hold until the
//! next one. A communication step h must divide dt (h = dt / n, within 1e-6 dt), so that every
//! sample instant is a communication point; between two of them fmi2DoStep only advances the
//! time.

use crate::instance::Instance;
use crate::logging::number;
use crate::variables::*;
use safehri::any_agent::{FlatInput, FlatOutput};
use safehri::config::Strategy;

/// Relative tolerance (times dt) on step sizes and communication points.
pub const TIME_TOLERANCE: f64 = 1e-6;

impl Instance {
    /// fmi2DoStep(t, h): at a sample instant one agent step from the inputs at t; in between
    /// the outputs hold. Refuses steps that do not divide dt, a t other than the FMU's time,
    /// and a step that would pass a sample instant.
    pub fn do_step(&mut self, t: f64, h: f64) -> Result<(), String> {
        let m = &mut self.model;
        let dt = m.params.config.dt;
        let tol = TIME_TOLERANCE * dt;
        if !(h.is_finite() && h > 0.0) {
            return Err(format!(
                "communicationStepSize h = {} must be > 0",
                number(h)
            ));
        }
        let n = (dt / h).round();
        if n < 1.0 || (n * h - dt).abs() > tol {
            return Err(format!(
                "communicationStepSize h = {} must divide the control period dt = {} \
                 (h = dt / n for a whole number n, within {TIME_TOLERANCE:e} dt): the agent \
                 steps every dt and holds its control in between",
                number(h),
                number(dt),
            ));
        }
        if !t.is_finite() || (t - m.time).abs() > tol {
            return Err(format!(
                "currentCommunicationPoint t = {} does not match the FMU's time {} (within \
                 {TIME_TOLERANCE:e} dt)",
                number(t),
                number(m.time),
            ));
        }
        let next = m.next_sample();
        let sample_now = (t - next).abs() <= tol;
        let step_end = if sample_now { next + dt } else { next };
        if t + h > step_end + tol {
            return Err(format!(
                "the step from t = {} by h = {} passes the sample instant t = {}: keep h \
                 constant from the start time",
                number(t),
                number(h),
                number(step_end)
            ));
        }
        if sample_now {
            let strategy = m.params.config.explore.strategy;
            let agent = m
                .agent
                .as_mut()
                .ok_or("no agent: fmi2ExitInitializationMode has not run")?;
            let input = FlatInput {
                robot: &m.inputs[IN_ROBOT..IN_ROBOT + 4],
                robot_goal: &m.inputs[IN_ROBOT_GOAL..IN_ROBOT_GOAL + 2],
                // human 0: [x, y, vx, vy, goal_x, goal_y] are contiguous inputs.
                humans: &m.inputs[IN_HUMAN..IN_HUMAN_GOAL + 2],
                external_reference: (strategy == Strategy::External)
                    .then(|| &m.inputs[IN_U_REF..IN_U_REF + 2]),
            };
            let out = agent.step(&input).map_err(|e| e.to_string())?;
            write_outputs(&mut m.outputs, &out);
            m.samples += 1;
        }
        m.time = t + h;
        if self.log.flags.events {
            let m = &self.model;
            let u = format!(
                "({}, {})",
                number(m.outputs[OUT_U]),
                number(m.outputs[OUT_U + 1])
            );
            self.log.event(&if sample_now {
                format!("step to t = {}: u = {u}", number(m.time))
            } else {
                format!(
                    "step to t = {}: holding u = {u} until the sample at t = {}",
                    number(m.time),
                    number(m.next_sample())
                )
            });
        }
        Ok(())
    }
}

fn write_outputs(o: &mut [f64; N_OUTPUTS], f: &FlatOutput) {
    o[OUT_U] = f.u[0];
    o[OUT_U + 1] = f.u[1];
    o[OUT_REFERENCE] = f.reference[0];
    o[OUT_REFERENCE + 1] = f.reference[1];
    o[OUT_PHI] = f.phi;
    o[OUT_DISTANCE] = f.distance;
    let n = 2 * f.dim;
    for k in 0..4 {
        o[OUT_PRED + k] = f.predicted[k];
        o[OUT_PRED_STD + k] = f.covariance[k * n + k].max(0.0).sqrt();
    }
    o[OUT_PREDICTION_ERROR] = f.prediction_error;
    o[OUT_THETA_UNCERTAINTY] = f.theta_uncertainty;
    o[OUT_SAFETY_ACTIVE] = f.intervention as u8 as f64;
    o[OUT_INFEASIBLE] = f.infeasible as u8 as f64;
    o[OUT_INTERVENTIONS] = f.interventions.min(i32::MAX as u64) as f64;
}
