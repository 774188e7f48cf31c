//! One FMU instance, whatever the standard: what instantiation creates (its logger, token and
//! resource directory) and the model that FMU states save, with the lifecycle operations
//! (setup, initialization, reset). Values are in `values`, stepping in `stepping`, snapshots
//! in `snapshot`. Every operation returns `Err(message)` for failures; the glue logs the
//! message, returns its standard's error status and moves the instance to the Error mode.

use crate::logging::{number, LogSink, Logger};
use crate::mode::Mode;
use crate::parameters::{human_model_code, strategy_name, Params};
use crate::variables::*;
use safehri::any_agent::AnyAgent;
use safehri::config::HumanModelKind;
use safehri::estimate::network::default_weights;
use safehri::files::read_weights_from;
use safehri::nn::MlpWeights;
use std::ffi::CString;
use std::path::PathBuf;

/// The network model's weights file in the FMU's resources/.
pub const WEIGHTS_FILE: &str = "mlp_weights.json";

/// Tag of a live instance.
pub const INSTANCE_TAG: u64 = 0x5348_5249_494e_5354;

/// Everything a saved FMU state holds: the whole model (state-machine mode and time included).
#[derive(Clone, Debug)]
pub struct Model {
    /// State-machine mode.
    pub mode: Mode,
    /// The start time (FMI 2.0 fmi2SetupExperiment, FMI 3.0 fmi3EnterInitializationMode).
    pub start_time: f64,
    /// The FMU's time: the next DoStep must start here.
    pub time: f64,
    /// Agent steps taken; the next sample instant is start_time + samples dt.
    pub samples: u64,
    /// Parameter values.
    pub params: Params,
    /// Input values (`N_INPUTS`, allocated once).
    pub inputs: Vec<f64>,
    /// Output values (Booleans 0/1; `n_outputs()`, allocated once).
    pub outputs: Vec<f64>,
    /// Person ids as set (`human_id[i]`).
    pub ids: Vec<i32>,
    /// Person ids at the last sample: a slot whose id changed restarts its model.
    pub last_ids: Vec<i32>,
    /// Presence as set (`human[i].present`; `FMU_MAX_HUMANS`).
    pub present: Vec<bool>,
    /// Whose goal is known, as set (`human_goal[i].known`; `FMU_MAX_HUMANS`).
    pub goal_known: Vec<bool>,
    /// The agent, from ExitInitializationMode on.
    pub agent: Option<AnyAgent>,
}

impl Model {
    /// As right after instantiation: start values everywhere.
    pub fn new() -> Self {
        Model {
            mode: Mode::Instantiated,
            start_time: 0.0,
            time: 0.0,
            samples: 0,
            params: Params::default(),
            inputs: input_starts(),
            outputs: vec![0.0; n_outputs()],
            ids: id_starts(),
            last_ids: id_starts(),
            present: present_starts(),
            goal_known: goal_known_starts(),
            agent: None,
        }
    }
}

impl Model {
    /// The next sample instant: the time of the next agent step.
    pub fn next_sample(&self) -> f64 {
        self.start_time + self.samples as f64 * self.params.config.dt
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
    /// The importer's logger and the categories in force.
    pub log: Logger,
    /// The token of this build's model description (FMI 2.0 guid, FMI 3.0
    /// instantiationToken): saved states carry it.
    pub token: String,
    /// The resource directory, if the importer gave one.
    pub resources: Option<PathBuf>,
    /// The model (what FMU states save).
    pub model: Model,
    /// The strings GetString returned last (valid until the next call).
    pub strings: Vec<CString>,
}

impl Instance {
    /// A new instance in state Instantiated.
    pub fn new(
        sink: Box<dyn LogSink>,
        logging_on: bool,
        resources: Option<PathBuf>,
        token: String,
    ) -> Self {
        Instance {
            tag: INSTANCE_TAG,
            log: Logger::new(sink, logging_on),
            token,
            resources,
            model: Model::new(),
            strings: Vec::new(),
        }
    }

    /// The experiment's start and stop time (FMI 2.0 fmi2SetupExperiment, FMI 3.0
    /// fmi3EnterInitializationMode): a defined stop time must not be before the start time.
    pub fn setup_experiment(&mut self, start: f64, stop: Option<f64>) -> Result<(), String> {
        if !start.is_finite() {
            return Err(format!("startTime must be finite, got {}", number(start)));
        }
        if let Some(stop) = stop {
            if stop.is_nan() || stop < start {
                return Err(format!(
                    "stopTime = {} is before startTime = {}",
                    number(stop),
                    number(start)
                ));
            }
        }
        self.model.start_time = start;
        self.model.time = start;
        Ok(())
    }

    /// EnterInitializationMode.
    pub fn enter_initialization(&mut self) {
        self.model.mode = Mode::Initialization;
    }

    /// The network model's weights: resources/mlp_weights.json when the FMU ships it (so that
    /// it can be replaced), the same built-in weights otherwise. Read here, not through a
    /// path in the configuration, so that no absolute path ends up in the agent's state.
    fn network_weights(&self) -> Result<MlpWeights, String> {
        let file = self.resources.as_ref().map(|d| d.join(WEIGHTS_FILE));
        // Something at that name that is not a regular file (a FIFO, a device, a directory)
        // is refused, not skipped: a misplaced resource should not silently change the model.
        match file.filter(|f| f.symlink_metadata().is_ok()) {
            Some(f) => read_weights_from(&f, &format!("resources/{WEIGHTS_FILE}"))
                .map_err(|e| e.to_string()),
            None => default_weights().map_err(|e| e.to_string()),
        }
    }

    /// ExitInitializationMode: builds the agent from exactly the parameters' configuration
    /// (so that the agent's configuration and the parameters never differ).
    pub fn exit_initialization(&mut self) -> Result<(), String> {
        let config = self.model.params.config.clone();
        let model = human_model_code(config.model);
        // The network model's weights come from the FMU's resources (or are built in).
        let weights = match config.model {
            HumanModelKind::Mlp => Some(self.network_weights()?),
            HumanModelKind::Linear | HumanModelKind::ConstantVelocity => None,
        };
        let agent = match &weights {
            Some(w) => AnyAgent::with_network(config, w),
            None => AnyAgent::new(config),
        }
        .map_err(|e| e.to_string())
        .map_err(|e| format!("human_model = {model}: {e}"))?;
        let p = &self.model.params;
        self.model.agent = Some(agent);
        self.model.mode = Mode::Stepping;
        self.log.event(&format!(
            "initialized at t = {} with dt = {}, strategy {}, safety {}",
            number(self.model.time),
            number(p.config.dt),
            strategy_name(p.config.explore.strategy),
            if p.config.safety.enabled { "on" } else { "off" }
        ));
        Ok(())
    }

    /// Terminate.
    pub fn terminate(&mut self) {
        self.model.mode = Mode::Terminated;
    }

    /// Reset: as just instantiated (log settings kept).
    pub fn reset(&mut self) {
        self.model = Model::new();
    }
}
