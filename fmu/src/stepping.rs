//! DoStep on an instance, whatever the standard. The FMU is a sampled controller: the agent steps at the sample
//! instants start_time + k dt, from the inputs at that instant, and its outputs hold until the
//! next one. A communication step h must divide dt (h = dt / n, within 1e-6 dt), so that every
//! sample instant is a communication point; between two of them DoStep only advances the
//! time.

use crate::instance::Instance;
use crate::logging::number;
use crate::variables::*;
use safehri::any_agent::{AnyAgent, FlatInput, FlatOutput};
use safehri::config::Strategy;
use safehri::output::{HUMAN_CHANNELS, STEP_CHANNELS};

/// Relative tolerance (times dt) on step sizes and communication points.
pub const TIME_TOLERANCE: f64 = 1e-6;

impl Instance {
    /// DoStep(t, h): at a sample instant one agent step from the inputs at t; in between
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
                .ok_or("no agent: ExitInitializationMode has not run")?;
            let humans = agent.humans();
            // An absent slot's inputs are not read, nor are the goal inputs of a slot whose
            // goal is unknown; what is read must be numbers (NaN and infinities are accepted
            // when set, as "no data"). Checked before anything changes.
            for p in (0..humans).filter(|p| m.present[*p]) {
                let first = IN_HUMANS + HUMAN_INPUTS * p;
                // The state's four values, then the goal's two.
                let read = if m.goal_known[p] { HUMAN_INPUTS } else { 4 };
                if let Some(i) = (first..first + read).find(|i| !m.inputs[*i].is_finite()) {
                    let remedy = if i - first < 4 {
                        format!("`human[{}].present` = false while nobody is there", p + 1)
                    } else {
                        format!(
                            "`human_goal[{}].known` = false when nobody knows the goal",
                            p + 1
                        )
                    };
                    return Err(format!(
                        "input `{}` is {} but slot {} is present: set a number, or {remedy}",
                        input_name(i),
                        number(m.inputs[i]),
                        p + 1,
                    ));
                }
            }
            // A slot whose person id changed holds another person: its model restarts.
            for i in 0..humans {
                if m.ids[i] != m.last_ids[i] {
                    agent.reset_human(i).map_err(|e| e.to_string())?;
                    m.last_ids[i] = m.ids[i];
                }
            }
            let input = FlatInput {
                present: &m.present[..humans],
                goal_known: &m.goal_known[..humans],
                robot: &m.inputs[IN_ROBOT..IN_ROBOT + 4],
                robot_goal: &m.inputs[IN_ROBOT_GOAL..IN_ROBOT_GOAL + 2],
                // Person slots are [x, y, vx, vy, goal x, goal y], one after the other: the
                // first `humans` of them are the agent's flat input.
                humans: &m.inputs[IN_HUMANS..IN_HUMANS + HUMAN_INPUTS * humans],
                external_reference: (strategy == Strategy::External)
                    .then(|| &m.inputs[IN_U_REF..IN_U_REF + 2]),
            };
            let out = agent.step(&input).map_err(|e| e.to_string())?;
            write_outputs(&mut m.outputs, &out, agent);
            m.samples += 1;
        }
        m.time = t + h;
        if self.log.flags.events {
            let m = &self.model;
            let u = format!(
                "({}, {})",
                number(m.outputs[LAYOUT.step_at("u", 0)]),
                number(m.outputs[LAYOUT.step_at("u", 1)])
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

/// Every channel of the output contract into the output array (`LAYOUT`); the slots of people
/// beyond `humans` stay 0.
fn write_outputs(o: &mut [f64], f: &FlatOutput, agent: &AnyAgent) {
    let layout = &*LAYOUT;
    for (c, at) in STEP_CHANNELS.iter().zip(&layout.step) {
        if let Some(at) = at {
            for k in 0..c.shape.len(DIM) {
                o[at + k] = (c.read)(f, k);
            }
        }
    }
    for p in 0..agent.humans() {
        let Some(h) = agent.human(p) else { continue };
        let block = layout.humans_start + p * layout.per_human;
        for (c, at) in HUMAN_CHANNELS.iter().zip(&layout.human) {
            if let Some(at) = at {
                for k in 0..c.shape.len(DIM) {
                    o[block + at + k] = (c.read)(&h, k);
                }
            }
        }
    }
}
