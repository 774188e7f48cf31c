//! One FMU instance: the FMI 2.0 Co-Simulation state machine, the variable values and the
//! agent. No math here: a step is `AnyAgent::step`. Every operation returns `Err(message)`
//! instead of a status for failures; `ffi` logs the message, returns fmi2Error and moves the
//! instance to the Error state.

use crate::model_description::guid;
use crate::types::*;
use crate::variables::*;
use safehri::agent::INPUT_LIMIT;
use safehri::any_agent::{AnyAgent, FlatInput, FlatOutput};
use safehri::config::{HumanModelKind, Strategy};
use serde::{Deserialize, Serialize};
use std::ffi::{c_char, CStr, CString};
use std::path::PathBuf;

/// States of the FMI 2.0 Co-Simulation state machine that an instance can be in (the FMU
/// never runs asynchronously, so stepInProgress is never entered; fatal is not used: a caught
/// panic leads to Error, from which fmi2Reset rebuilds the instance).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Mode {
    /// After fmi2Instantiate or fmi2Reset.
    Instantiated,
    /// Between fmi2EnterInitializationMode and fmi2ExitInitializationMode.
    InitializationMode,
    /// Ready for fmi2DoStep.
    StepComplete,
    /// A step failed (not entered by this FMU; listed for the call table).
    StepFailed,
    /// A step was canceled (not entered by this FMU).
    StepCanceled,
    /// After fmi2Terminate.
    Terminated,
    /// After any fmi2Error: only fmi2Reset, fmi2FreeInstance and fmi2SetFMUstate lead out.
    Error,
}

const fn bit(m: Mode) -> u8 {
    1 << (m as u8)
}

const I: u8 = bit(Mode::Instantiated);
const N: u8 = bit(Mode::InitializationMode);
const C: u8 = bit(Mode::StepComplete);
const F: u8 = bit(Mode::StepFailed);
const X: u8 = bit(Mode::StepCanceled);
const T: u8 = bit(Mode::Terminated);
const E: u8 = bit(Mode::Error);

const ALL_MODES: [Mode; 7] = [
    Mode::Instantiated,
    Mode::InitializationMode,
    Mode::StepComplete,
    Mode::StepFailed,
    Mode::StepCanceled,
    Mode::Terminated,
    Mode::Error,
];

/// Every fmi2 function that takes an instance.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[allow(missing_docs)]
pub enum Call {
    SetDebugLogging,
    FreeInstance,
    SetupExperiment,
    EnterInitializationMode,
    ExitInitializationMode,
    Terminate,
    Reset,
    GetReal,
    GetInteger,
    GetBoolean,
    GetString,
    SetReal,
    SetInteger,
    SetBoolean,
    SetString,
    GetFmuState,
    SetFmuState,
    FreeFmuState,
    SerializedFmuStateSize,
    SerializeFmuState,
    DeSerializeFmuState,
    GetDirectionalDerivative,
    SetRealInputDerivatives,
    GetRealOutputDerivatives,
    DoStep,
    CancelStep,
    GetStatus,
    GetRealStatus,
    GetIntegerStatus,
    GetBooleanStatus,
    GetStringStatus,
}

impl Call {
    /// The C name.
    pub fn name(self) -> &'static str {
        match self {
            Call::SetDebugLogging => "fmi2SetDebugLogging",
            Call::FreeInstance => "fmi2FreeInstance",
            Call::SetupExperiment => "fmi2SetupExperiment",
            Call::EnterInitializationMode => "fmi2EnterInitializationMode",
            Call::ExitInitializationMode => "fmi2ExitInitializationMode",
            Call::Terminate => "fmi2Terminate",
            Call::Reset => "fmi2Reset",
            Call::GetReal => "fmi2GetReal",
            Call::GetInteger => "fmi2GetInteger",
            Call::GetBoolean => "fmi2GetBoolean",
            Call::GetString => "fmi2GetString",
            Call::SetReal => "fmi2SetReal",
            Call::SetInteger => "fmi2SetInteger",
            Call::SetBoolean => "fmi2SetBoolean",
            Call::SetString => "fmi2SetString",
            Call::GetFmuState => "fmi2GetFMUstate",
            Call::SetFmuState => "fmi2SetFMUstate",
            Call::FreeFmuState => "fmi2FreeFMUstate",
            Call::SerializedFmuStateSize => "fmi2SerializedFMUstateSize",
            Call::SerializeFmuState => "fmi2SerializeFMUstate",
            Call::DeSerializeFmuState => "fmi2DeSerializeFMUstate",
            Call::GetDirectionalDerivative => "fmi2GetDirectionalDerivative",
            Call::SetRealInputDerivatives => "fmi2SetRealInputDerivatives",
            Call::GetRealOutputDerivatives => "fmi2GetRealOutputDerivatives",
            Call::DoStep => "fmi2DoStep",
            Call::CancelStep => "fmi2CancelStep",
            Call::GetStatus => "fmi2GetStatus",
            Call::GetRealStatus => "fmi2GetRealStatus",
            Call::GetIntegerStatus => "fmi2GetIntegerStatus",
            Call::GetBooleanStatus => "fmi2GetBooleanStatus",
            Call::GetStringStatus => "fmi2GetStringStatus",
        }
    }

    /// The allowed-state table (FMI 2.0 Co-Simulation state machine; in Error only the calls
    /// that leave it, plus fmi2FreeFMUstate and fmi2SetDebugLogging, which change no model state).
    pub fn allowed(self) -> u8 {
        match self {
            Call::SetDebugLogging | Call::FreeInstance | Call::Reset => I | N | C | F | X | T | E,
            Call::SetupExperiment | Call::EnterInitializationMode => I,
            Call::ExitInitializationMode => N,
            Call::Terminate => C | F | X,
            Call::GetReal | Call::GetInteger | Call::GetBoolean | Call::GetString => {
                N | C | F | X | T
            }
            Call::SetReal | Call::SetInteger | Call::SetBoolean | Call::SetString => I | N | C,
            Call::GetFmuState
            | Call::SerializedFmuStateSize
            | Call::SerializeFmuState
            | Call::DeSerializeFmuState => I | N | C | F | X | T,
            Call::SetFmuState | Call::FreeFmuState => I | N | C | F | X | T | E,
            Call::GetDirectionalDerivative => N | C | F | X | T,
            Call::SetRealInputDerivatives => I | N | C,
            Call::GetRealOutputDerivatives => C | F | X | T,
            Call::DoStep => C,
            // Only in stepInProgress, which this FMU never enters (no asynchronous steps).
            Call::CancelStep => 0,
            Call::GetStatus
            | Call::GetRealStatus
            | Call::GetIntegerStatus
            | Call::GetBooleanStatus
            | Call::GetStringStatus => C | F | X | T,
        }
    }

    /// Whether the call is allowed in `m`; otherwise the message to log.
    pub fn check(self, m: Mode) -> Result<(), String> {
        let mask = self.allowed();
        if mask & bit(m) != 0 {
            return Ok(());
        }
        let allowed: Vec<String> = ALL_MODES
            .iter()
            .filter(|s| mask & bit(**s) != 0)
            .map(|s| format!("{s:?}"))
            .collect();
        Err(format!(
            "illegal call sequence: not allowed in state {m:?} (allowed in: {})",
            if allowed.is_empty() {
                "none: this FMU never runs a step asynchronously".to_string()
            } else {
                allowed.join(", ")
            }
        ))
    }
}

/// Everything a saved FMU state holds: the whole model (state-machine mode and time included).
#[derive(Clone, Debug)]
pub struct Model {
    /// State-machine mode.
    pub mode: Mode,
    /// startTime of fmi2SetupExperiment.
    pub start_time: f64,
    /// The FMU's time: the next fmi2DoStep must start here.
    pub time: f64,
    /// Parameter values.
    pub params: Params,
    /// Input values.
    pub inputs: [f64; N_INPUTS],
    /// Output values (Booleans 0/1).
    pub outputs: [f64; N_OUTPUTS],
    /// The agent, from fmi2ExitInitializationMode on.
    pub agent: Option<AnyAgent>,
}

impl Model {
    /// As right after fmi2Instantiate: start values everywhere.
    pub fn new() -> Self {
        Model {
            mode: Mode::Instantiated,
            start_time: 0.0,
            time: 0.0,
            params: Params::default(),
            inputs: [0.0; N_INPUTS],
            outputs: [0.0; N_OUTPUTS],
            agent: None,
        }
    }
}

impl Default for Model {
    fn default() -> Self {
        Model::new()
    }
}

/// Serialized form of `Model` (the agent as its own versioned bytes).
#[derive(Serialize, Deserialize)]
struct SavedModel {
    mode: Mode,
    start_time: f64,
    time: f64,
    params: Params,
    inputs: [f64; N_INPUTS],
    outputs: [f64; N_OUTPUTS],
    agent: Option<Vec<u8>>,
}

/// Magic bytes of a serialized FMU state.
pub const STATE_MAGIC: &[u8; 4] = b"SHFM";
/// Layout version of a serialized FMU state; bumped on any change.
pub const STATE_VERSION: u16 = 1;
/// Tag of an in-memory FMU state (detects foreign pointers).
pub const SAVED_TAG: u64 = 0x5348_5249_5354_4154;
/// Tag of a live instance.
pub const INSTANCE_TAG: u64 = 0x5348_5249_494e_5354;

/// An fmi2FMUstate.
#[derive(Clone, Debug)]
pub struct SavedState {
    /// `SAVED_TAG`.
    pub tag: u64,
    /// The model at the time of fmi2GetFMUstate.
    pub model: Model,
}

/// Which log categories are on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LogFlags {
    /// logEvents.
    pub events: bool,
    /// logStatusWarning.
    pub warnings: bool,
    /// logStatusError.
    pub errors: bool,
}

/// One FMU instance.
pub struct Instance {
    /// `INSTANCE_TAG` while alive.
    pub tag: u64,
    /// Copy of instanceName.
    pub name: CString,
    /// Copy of the importer's callbacks.
    pub callbacks: Fmi2CallbackFunctions,
    /// Log categories.
    pub log: LogFlags,
    /// The GUID of this build.
    pub guid: String,
    /// The decoded fmuResourceLocation, if any.
    pub resources: Option<PathBuf>,
    /// The model (what FMU states save).
    pub model: Model,
}

/// Calls the importer's logger, if any, with "%s" and the message as its argument.
pub fn log_with(
    callbacks: &Fmi2CallbackFunctions,
    name: &CStr,
    status: Fmi2Status,
    category: &CStr,
    message: &str,
) {
    if let Some(logger) = callbacks.logger {
        let text = CString::new(message.replace('\0', " ")).unwrap_or_default();
        // SAFETY: the importer gave this logger for this instance; every argument is a valid
        // NUL-terminated string that lives across the call.
        unsafe {
            logger(
                callbacks.component_environment,
                name.as_ptr(),
                status,
                category.as_ptr(),
                c"%s".as_ptr(),
                text.as_ptr(),
            )
        }
    }
}

fn nonfinite(name: &str, v: f64) -> Result<(), String> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(format!(
            "variable `{name}` must be finite, got {v}; nothing was applied"
        ))
    }
}

impl Instance {
    /// A new instance in state Instantiated.
    pub fn new(
        name: CString,
        callbacks: Fmi2CallbackFunctions,
        logging_on: bool,
        resources: Option<PathBuf>,
    ) -> Self {
        Instance {
            tag: INSTANCE_TAG,
            name,
            callbacks,
            log: LogFlags {
                events: logging_on,
                warnings: true,
                errors: true,
            },
            guid: guid(),
            resources,
            model: Model::new(),
        }
    }

    /// Logs an event (category logEvents) if that category is on.
    pub fn event(&self, message: &str) {
        if self.log.events {
            log_with(&self.callbacks, &self.name, FMI2_OK, c"logEvents", message);
        }
    }

    /// Logs a warning (category logStatusWarning) if that category is on.
    pub fn warning(&self, message: &str) {
        if self.log.warnings {
            log_with(
                &self.callbacks,
                &self.name,
                FMI2_WARNING,
                c"logStatusWarning",
                message,
            );
        }
    }

    /// Logs an error (category logStatusError) if that category is on.
    pub fn error(&self, message: &str) {
        if self.log.errors {
            log_with(
                &self.callbacks,
                &self.name,
                FMI2_ERROR,
                c"logStatusError",
                message,
            );
        }
    }

    /// fmi2SetDebugLogging.
    pub fn set_debug_logging(&mut self, on: bool, categories: &[&str]) -> Fmi2Status {
        if categories.is_empty() {
            self.log = LogFlags {
                events: on,
                warnings: on,
                errors: on,
            };
            return FMI2_OK;
        }
        let mut status = FMI2_OK;
        for c in categories {
            match *c {
                "logEvents" => self.log.events = on,
                "logStatusWarning" => self.log.warnings = on,
                "logStatusError" => self.log.errors = on,
                other => {
                    self.warning(&format!(
                        "fmi2SetDebugLogging: unknown log category {other:?} (known: logEvents, logStatusWarning, logStatusError)"
                    ));
                    status = FMI2_WARNING;
                }
            }
        }
        status
    }

    /// fmi2SetupExperiment.
    pub fn setup_experiment(&mut self, start: f64) -> Result<(), String> {
        if !start.is_finite() {
            return Err(format!("startTime must be finite, got {start}"));
        }
        self.model.start_time = start;
        self.model.time = start;
        Ok(())
    }

    /// fmi2ExitInitializationMode: builds the agent from the parameters.
    pub fn exit_initialization(&mut self) -> Result<(), String> {
        let p = &self.model.params;
        let mut config = p.config.clone();
        if p.human_model == 1 {
            // The network model; its weights from resources/ when the FMU ships them (so
            // that they can be replaced), the same built-in weights otherwise.
            config.model = HumanModelKind::Mlp;
            if let Some(file) = self.resources.as_ref().map(|d| d.join("mlp_weights.json")) {
                if file.is_file() {
                    config.network.weights = file.to_string_lossy().into_owned();
                }
            }
        }
        let agent =
            AnyAgent::new(config).map_err(|e| format!("human_model = {}: {e}", p.human_model))?;
        self.model.agent = Some(agent);
        self.model.mode = Mode::StepComplete;
        self.event(&format!(
            "initialized at t = {} with dt = {}, strategy {:?}, safety {}",
            self.model.time,
            p.config.dt,
            p.config.explore.strategy,
            if p.config.safety.enabled { "on" } else { "off" }
        ));
        Ok(())
    }

    /// fmi2Reset: as just instantiated (log settings kept).
    pub fn reset(&mut self) {
        self.model = Model::new();
    }

    fn lookup(&self, vr: Fmi2ValueReference, kind: Kind) -> Result<&'static Var, String> {
        let v = by_vr(vr).ok_or_else(|| format!("unknown value reference {vr}"))?;
        if v.kind != kind {
            return Err(format!(
                "variable `{}` (vr {vr}) is {:?}, not {kind:?}",
                v.name, v.kind
            ));
        }
        Ok(v)
    }

    /// The current value of `vr`, which must be of `kind`.
    pub fn get(&self, vr: Fmi2ValueReference, kind: Kind) -> Result<Value, String> {
        let v = self.lookup(vr, kind)?;
        let m = &self.model;
        Ok(match v.slot {
            Slot::Param(p) => p.get(&m.params),
            Slot::Input(i) => Value::Real(m.inputs[i]),
            Slot::Output(i) => match kind {
                Kind::Real => Value::Real(m.outputs[i]),
                Kind::Boolean => Value::Boolean(m.outputs[i] != 0.0),
                Kind::Integer => Value::Integer(m.outputs[i] as i32),
            },
        })
    }

    /// Sets every (vr, value) pair or none: all are checked against a copy first.
    pub fn set(&mut self, pairs: &[(Fmi2ValueReference, Value)]) -> Result<(), String> {
        let mode = self.model.mode;
        let mut params = self.model.params.clone();
        let mut inputs = self.model.inputs;
        let mut outputs = self.model.outputs;
        let mut safety_changed = false;
        for &(vr, value) in pairs {
            let kind = match value {
                Value::Real(_) => Kind::Real,
                Value::Integer(_) => Kind::Integer,
                Value::Boolean(_) => Kind::Boolean,
            };
            let v = self.lookup(vr, kind)?;
            let before_init = matches!(mode, Mode::Instantiated | Mode::InitializationMode);
            if let Value::Real(x) = value {
                nonfinite(v.name, x)?;
            }
            match v.slot {
                Slot::Param(p) => {
                    if v.variability == Variability::Fixed && !before_init {
                        return Err(format!(
                            "parameter `{}` is fixed: set it before fmi2ExitInitializationMode (or after fmi2Reset); nothing was applied",
                            v.name
                        ));
                    }
                    p.set(&mut params, value).map_err(|reason| {
                        format!(
                            "parameter `{}` = {}: {reason}; nothing was applied",
                            v.name,
                            crate::model_description::value_text(value)
                        )
                    })?;
                    safety_changed = true;
                }
                Slot::Input(i) => {
                    if let Value::Real(x) = value {
                        if x.abs() > INPUT_LIMIT {
                            return Err(format!(
                                "variable `{}` must be within +-{INPUT_LIMIT:e}, got {x}; nothing was applied",
                                v.name
                            ));
                        }
                        inputs[i] = x;
                    }
                }
                Slot::Output(i) => {
                    if !before_init {
                        return Err(format!(
                            "output `{}` is computed by fmi2DoStep; it can be set only before initialization ends; nothing was applied",
                            v.name
                        ));
                    }
                    outputs[i] = match value {
                        Value::Real(x) => x,
                        Value::Integer(k) => k as f64,
                        Value::Boolean(b) => b as u8 as f64,
                    };
                }
            }
        }
        if safety_changed {
            if let Some(agent) = self.model.agent.as_mut() {
                // Only tunable parameters can differ here (checked above): the safety block.
                agent
                    .set_safety(params.config.safety.clone())
                    .map_err(|e| format!("{e}; nothing was applied"))?;
            }
        }
        self.model.params = params;
        self.model.inputs = inputs;
        self.model.outputs = outputs;
        Ok(())
    }

    /// fmi2DoStep(t, h): one agent step from the inputs at t; the outputs then hold the control
    /// for [t, t+h].
    pub fn do_step(&mut self, t: f64, h: f64) -> Result<(), String> {
        let m = &mut self.model;
        let dt = m.params.config.dt;
        let tol = 1e-6 * dt;
        if !(h.is_finite() && h > 0.0) {
            return Err(format!("communicationStepSize h = {h} must be > 0"));
        }
        if (h - dt).abs() > tol {
            return Err(format!(
                "communicationStepSize h = {h} must equal the control period dt = {dt} \
                 (within {tol:e}): the FMU is a sampled controller"
            ));
        }
        if !t.is_finite() || (t - m.time).abs() > tol {
            return Err(format!(
                "currentCommunicationPoint t = {t} does not match the FMU's time {} (within {tol:e})",
                m.time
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
        if self.log.events {
            self.event(&format!("step to t = {time}: u = {u:?}"));
        }
        Ok(())
    }

    /// The serialized form of a saved state.
    pub fn serialize(&self, s: &SavedState) -> Vec<u8> {
        let m = &s.model;
        let saved = SavedModel {
            mode: m.mode,
            start_time: m.start_time,
            time: m.time,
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
        let running = matches!(
            saved.mode,
            Mode::StepComplete | Mode::StepFailed | Mode::StepCanceled | Mode::Terminated
        );
        if saved.mode == Mode::Error || running != agent.is_some() {
            return Err(format!(
                "serialized state is inconsistent (mode {:?})",
                saved.mode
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
        Ok(SavedState {
            tag: SAVED_TAG,
            model: Model {
                mode: saved.mode,
                start_time: saved.start_time,
                time: saved.time,
                params: saved.params,
                inputs: saved.inputs,
                outputs: saved.outputs,
                agent,
            },
        })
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

/// Reads a C string argument that may be NULL.
///
/// # Safety
/// `p` is NULL or points to a NUL-terminated string.
pub unsafe fn opt_str<'a>(p: *const c_char) -> Option<&'a CStr> {
    if p.is_null() {
        None
    } else {
        Some(CStr::from_ptr(p))
    }
}
