//! fmi2DoStep on an instance: one agent step from the inputs at t; the outputs then hold the
//! control for [t, t+h].

use crate::instance::Instance;
use crate::logging::number;
use crate::variables::*;
use safehri::config::Strategy;
use safehri::dynamic::{FlatInput, FlatOutput};

impl Instance {
    /// fmi2DoStep(t, h): one agent step from the inputs at t; the outputs then hold the control
    /// for [t, t+h].
    pub fn do_step(&mut self, t: f64, h: f64) -> Result<(), String> {
        let m = &mut self.model;
        let dt = m.params.config.dt;
        let tol = 1e-6 * dt;
        if !(h.is_finite() && h > 0.0) {
            return Err(format!(
                "communicationStepSize h = {} must be > 0",
                number(h)
            ));
        }
        if (h - dt).abs() > tol {
            return Err(format!(
                "communicationStepSize h = {} must equal the control period dt = {} \
                 (within {}): the FMU is a sampled controller",
                number(h),
                number(dt),
                number(tol)
            ));
        }
        if !t.is_finite() || (t - m.time).abs() > tol {
            return Err(format!(
                "currentCommunicationPoint t = {} does not match the FMU's time {} (within {})",
                number(t),
                number(m.time),
                number(tol)
            ));
        }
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
        m.time = t + h;
        let (time, u) = (m.time, [m.outputs[OUT_U], m.outputs[OUT_U + 1]]);
        if self.log.flags.events {
            self.log.event(&format!(
                "step to t = {}: u = ({}, {})",
                number(time),
                number(u[0]),
                number(u[1])
            ));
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
