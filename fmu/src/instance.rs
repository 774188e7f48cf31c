//! One FMU instance: what fmi2Instantiate creates (its logger, GUID and resource directory)
//! and the model that FMU states save, with the lifecycle operations (setup, initialization,
//! reset). Values are in `values`, stepping in `stepping`, snapshots in `snapshot`. Every
//! operation returns `Err(message)` for failures; `ffi` logs the message, returns fmi2Error
//! and moves the instance to the Error state.

use crate::logging::{number, Logger};
use crate::model_description::guid;
use crate::parameters::{strategy_name, Params};
use crate::state_machine::Mode;
use crate::types::*;
use crate::variables::*;
use safehri::config::HumanModelKind;
use safehri::dynamic::AnyAgent;
use std::ffi::CString;
use std::path::PathBuf;

/// Tag of a live instance.
pub const INSTANCE_TAG: u64 = 0x5348_5249_494e_5354;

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

/// One FMU instance.
pub struct Instance {
    /// `INSTANCE_TAG` while alive.
    pub tag: u64,
    /// The importer's logger, the instance name and the categories in force.
    pub log: Logger,
    /// The GUID of this build.
    pub guid: String,
    /// The decoded fmuResourceLocation, if any.
    pub resources: Option<PathBuf>,
    /// The model (what FMU states save).
    pub model: Model,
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
            log: Logger::new(callbacks, name, logging_on),
            guid: guid(),
            resources,
            model: Model::new(),
        }
    }

    /// fmi2SetupExperiment.
    pub fn setup_experiment(&mut self, start: f64) -> Result<(), String> {
        if !start.is_finite() {
            return Err(format!("startTime must be finite, got {}", number(start)));
        }
        self.model.start_time = start;
        self.model.time = start;
        Ok(())
    }

    /// fmi2EnterInitializationMode.
    pub fn enter_initialization(&mut self) {
        self.model.mode = Mode::InitializationMode;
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
        self.log.event(&format!(
            "initialized at t = {} with dt = {}, strategy {}, safety {}",
            number(self.model.time),
            number(p.config.dt),
            strategy_name(p.config.explore.strategy),
            if p.config.safety.enabled { "on" } else { "off" }
        ));
        Ok(())
    }

    /// fmi2Terminate.
    pub fn terminate(&mut self) {
        self.model.mode = Mode::Terminated;
    }

    /// fmi2Reset: as just instantiated (log settings kept).
    pub fn reset(&mut self) {
        self.model = Model::new();
    }
}
