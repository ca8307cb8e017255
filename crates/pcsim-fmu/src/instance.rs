//! One FMU instance in safe Rust: the FMI 2.0 co-simulation state machine around a
//! [`Session`] (the loop of Fig. 1 stepped one controller sample at a time). The C functions
//! ([`crate::ffi`]) only convert arguments and call these methods; every error here is a
//! message for the importer's logger.

use crate::model::{self, vr, Causality, Kind};
use pcs_control::filter::Butterworth;
use pcs_sim::scenario::{Scenario, ScenarioError};
use pcs_sim::session::{Observer, Session, SessionState, StepView};
use pcs_sim::{build, run, SimError};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The FMI state an instance is in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// After `fmi2Instantiate` or `fmi2Reset`.
    Instantiated,
    /// Between `fmi2EnterInitializationMode` and `fmi2ExitInitializationMode`.
    Initialization,
    /// Stepping.
    StepComplete,
    /// After `fmi2Terminate`.
    Terminated,
    /// After an error: only getters, `fmi2Reset` and `fmi2FreeInstance`.
    Error,
}

/// What a call returns besides its values: a status and an optional message for the logger.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// `fmi2OK`.
    Ok,
    /// `fmi2Warning` with a message.
    Warning(String),
    /// `fmi2Discard` with a message.
    Discard(String),
    /// `fmi2Error` with a message.
    Error(String),
}

/// The parameters of an instance.
#[derive(Debug, Clone, PartialEq)]
pub struct Params {
    /// km/h.
    pub speed_kmh: f64,
    /// ms.
    pub sensor_delay_ms: f64,
    /// ms.
    pub actuator_delay_ms: f64,
    /// N m, 0 = none.
    pub torque_limit_nm: f64,
    /// The scenario file: a name in `resources/` or a path.
    pub scenario: String,
}

/// Watches every plant step for the FMU's outputs: the statistics filter, the window
/// statistics (Welford's running mean and variance), contact loss. Plain data: part of the FMU
/// state.
#[derive(Debug, Clone)]
struct Watch {
    filter: Butterworth,
    filtered: f64,
    window: (f64, f64),
    in_window: bool,
    n: u64,
    mean: f64,
    m2: f64,
    mean_raw: f64,
    m2_raw: f64,
    lost: u64,
    lost_in_step: bool,
}

impl Watch {
    fn new(filter: Butterworth, window: (f64, f64), force_n: f64, position_m: f64) -> Watch {
        let mut w = Watch {
            filter,
            filtered: 0.0,
            window,
            in_window: false,
            n: 0,
            mean: 0.0,
            m2: 0.0,
            mean_raw: 0.0,
            m2_raw: 0.0,
            lost: 0,
            lost_in_step: false,
        };
        // As the run's statistics filter: from the steady state of the first sample.
        w.filter.reset_to(force_n);
        w.see(force_n, position_m);
        w.lost_in_step = false;
        w
    }

    #[inline]
    fn see(&mut self, f: f64, x: f64) {
        let g = self.filter.filter(f);
        self.filtered = g;
        let lost = f <= 0.0;
        self.lost_in_step |= lost;
        self.in_window = x >= self.window.0 && x < self.window.1;
        if self.in_window {
            self.n += 1;
            let n = self.n as f64;
            let d = g - self.mean;
            self.mean += d / n;
            self.m2 += d * (g - self.mean);
            let d = f - self.mean_raw;
            self.mean_raw += d / n;
            self.m2_raw += d * (f - self.mean_raw);
            self.lost += lost as u64;
        }
    }

    fn std(m2: f64, n: u64) -> f64 {
        if n == 0 {
            0.0
        } else {
            (m2 / n as f64).max(0.0).sqrt()
        }
    }
}

impl Observer for Watch {
    #[inline]
    fn step(&mut self, v: &StepView<'_>) {
        self.see(v.state.force_n, v.state.position_m);
    }
}

/// A built plant and its loop.
#[derive(Debug, Clone)]
struct Sim {
    scenario: Scenario,
    session: Session,
    watch: Watch,
    /// Plant steps per sample.
    sps: u64,
    /// Ts, s.
    ts: f64,
    /// f0, N.
    f0: f64,
}

/// A copy of everything that changes while stepping (`fmi2GetFMUstate`).
#[derive(Debug, Clone)]
pub struct Saved {
    session: SessionState,
    watch: Watch,
    torque_nm: f64,
    end_reached: bool,
    mode: Mode,
}

/// One FMU instance.
#[derive(Debug)]
pub struct Instance {
    /// Instance name as the importer gave it.
    pub name: String,
    resources: Option<PathBuf>,
    start: Params,
    params: Params,
    torque_nm: f64,
    mode: Mode,
    sim: Option<Sim>,
    built_for: Option<Params>,
    end_reached: bool,
    /// String values handed out by `fmi2GetString`, kept alive until the next call.
    pub strings: Vec<std::ffi::CString>,
}

/// The scenario keys of the parameters, for messages.
fn parameter_of_key(key: &str) -> Option<&'static str> {
    Some(match key {
        "train.speed_kmh" => "speed_kmh",
        "control.sensor_delay_ms" => "sensor_delay_ms",
        "control.actuator_delay_ms" => "actuator_delay_ms",
        "control.torque_limit_nm" => "torque_limit_nm",
        _ => return None,
    })
}

/// Ratio tolerance of communication points and step sizes against the sample grid.
const GRID_TOL: f64 = 1e-6;

impl Instance {
    /// A new instance; `resources` is the FMU's `resources` folder (from the resource URI).
    /// Reads the scenario there for the parameters' start values.
    pub fn new(name: &str, resources: Option<PathBuf>) -> Result<Instance, String> {
        let mut start = Params {
            speed_kmh: 0.0,
            sensor_delay_ms: 0.0,
            actuator_delay_ms: 0.0,
            torque_limit_nm: 0.0,
            scenario: model::SCENARIO_FILE.to_string(),
        };
        let mut inst = Instance {
            name: name.to_string(),
            resources,
            params: start.clone(),
            start: start.clone(),
            torque_nm: 0.0,
            mode: Mode::Instantiated,
            sim: None,
            built_for: None,
            end_reached: false,
            strings: Vec::new(),
        };
        let s = inst.load_file(&start.scenario)?;
        let [a, b, c, d] = model::parameter_starts(&s);
        start.speed_kmh = a;
        start.sensor_delay_ms = b;
        start.actuator_delay_ms = c;
        start.torque_limit_nm = d;
        inst.params = start.clone();
        inst.start = start;
        Ok(inst)
    }

    /// The state.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    fn scenario_path(&self, name: &str) -> Result<PathBuf, String> {
        let p = Path::new(name);
        if p.is_absolute() {
            return Ok(p.to_path_buf());
        }
        match &self.resources {
            Some(dir) => Ok(dir.join(p)),
            None => Err(format!(
                "parameter `scenario` = \"{name}\" is a relative name but the importer gave no \
                 resource location (fmuResourceLocation); give an absolute path"
            )),
        }
    }

    /// Reads and validates a scenario file (without the parameters).
    fn load_file(&self, name: &str) -> Result<Scenario, String> {
        let path = self.scenario_path(name)?;
        Scenario::load(&path).map_err(|e| format!("parameter `scenario`: {e}"))
    }

    /// The scenario with the parameters applied and validated; a bad value is named by its
    /// parameter, value and range.
    fn scenario(&self) -> Result<Scenario, String> {
        let p = &self.params;
        let mut s = self.load_file(&p.scenario)?;
        s.train.speed_kmh = p.speed_kmh;
        s.control.sensor_delay_ms = p.sensor_delay_ms;
        s.control.actuator_delay_ms = p.actuator_delay_ms;
        s.control.torque_limit_nm = (p.torque_limit_nm != 0.0).then_some(p.torque_limit_nm);
        s.validate().map_err(|e| match &e {
            ScenarioError::Field {
                field,
                value,
                range,
            } => match parameter_of_key(field) {
                Some(name) => format!(
                    "parameter `{name}` = {value} is out of range: {range} (scenario field \
                     `{field}`{})",
                    if name == "torque_limit_nm" {
                        "; 0 = no limit"
                    } else {
                        ""
                    }
                ),
                None => format!(
                    "the scenario with these parameters is invalid: {e} (speed_kmh = {}, \
                     sensor_delay_ms = {}, actuator_delay_ms = {}, torque_limit_nm = {})",
                    p.speed_kmh, p.sensor_delay_ms, p.actuator_delay_ms, p.torque_limit_nm
                ),
            },
            _ => format!("the scenario is invalid: {e}"),
        })?;
        Ok(s)
    }

    /// Builds the plant and its session for the current parameters (unless already built for
    /// them).
    fn ensure_built(&mut self) -> Result<(), String> {
        if self.sim.is_some() && self.built_for.as_ref() == Some(&self.params) {
            return Ok(());
        }
        self.sim = None;
        self.built_for = None;
        let s = self.scenario()?;
        if s.pantograph_count() > 1 {
            return Err(format!(
                "scenario field `train.pantographs` = {} entries is out of range: the FMU is the \
                 plant of one pantograph with its sensor and actuator; a scenario with several \
                 pantographs runs with `pcsim run`",
                s.train.pantographs.len()
            ));
        }
        let err = |e: SimError| format!("building the plant failed: {e}");
        let plant = Arc::new(build::plant(&s, build::catenary(&s).map_err(err)?).map_err(err)?);
        let session = Session::new(plant, run::loop_config(&s)).map_err(err)?;
        let filter = s
            .stats
            .metrics()
            .filter(1.0 / s.dt_s())
            .map_err(|e| format!("the statistics filter: {e}"))?;
        let st = session.plant_state();
        let watch = Watch::new(filter, s.stats_window_m(), st.force_n, st.position_m);
        self.sim = Some(Sim {
            sps: s.steps_per_sample() as u64,
            ts: s.sample_time_s(),
            f0: s.target_force_n(),
            scenario: s,
            session,
            watch,
        });
        self.built_for = Some(self.params.clone());
        Ok(())
    }

    /// `fmi2SetupExperiment`: the line starts at t = 0.
    pub fn setup_experiment(&mut self, start_time: f64) -> Outcome {
        if self.mode != Mode::Instantiated {
            return self.misuse("fmi2SetupExperiment", "after fmi2Instantiate or fmi2Reset");
        }
        if start_time != 0.0 {
            return Outcome::Error(format!(
                "fmi2SetupExperiment: startTime = {start_time} s; the plant starts at t = 0 \
                 (the pantograph at train.start_m), so startTime must be 0"
            ));
        }
        Outcome::Ok
    }

    fn misuse(&self, call: &str, when: &str) -> Outcome {
        Outcome::Error(format!(
            "{call} is allowed only {when}; the instance is in mode {:?}",
            self.mode
        ))
    }

    /// `fmi2EnterInitializationMode`.
    pub fn enter_initialization(&mut self) -> Outcome {
        if self.mode != Mode::Instantiated {
            return self.misuse(
                "fmi2EnterInitializationMode",
                "after fmi2Instantiate or fmi2Reset",
            );
        }
        self.mode = Mode::Initialization;
        Outcome::Ok
    }

    /// `fmi2ExitInitializationMode`: validates the parameters and builds the plant.
    pub fn exit_initialization(&mut self) -> Outcome {
        if self.mode != Mode::Initialization {
            return self.misuse(
                "fmi2ExitInitializationMode",
                "in initialization mode (after fmi2EnterInitializationMode)",
            );
        }
        match self.ensure_built() {
            Ok(()) => {
                self.mode = Mode::StepComplete;
                self.end_reached = false;
                Outcome::Ok
            }
            Err(m) => {
                self.mode = Mode::Error;
                Outcome::Error(format!("fmi2ExitInitializationMode: {m}"))
            }
        }
    }

    /// `fmi2Terminate`.
    pub fn terminate(&mut self) -> Outcome {
        if self.mode != Mode::StepComplete {
            return self.misuse("fmi2Terminate", "after initialization, while stepping");
        }
        self.mode = Mode::Terminated;
        Outcome::Ok
    }

    /// `fmi2Reset`: back to the state after `fmi2Instantiate`, parameters at their start values.
    pub fn reset(&mut self) -> Outcome {
        self.params = self.start.clone();
        self.torque_nm = 0.0;
        self.sim = None;
        self.built_for = None;
        self.end_reached = false;
        self.mode = Mode::Instantiated;
        Outcome::Ok
    }

    fn check_set(&self, v: &model::Var) -> Result<(), String> {
        match v.causality {
            Causality::Parameter => match self.mode {
                Mode::Instantiated | Mode::Initialization => Ok(()),
                _ => Err(format!(
                    "parameter `{}` is fixed: it can be set only before \
                     fmi2ExitInitializationMode (the instance is in mode {:?})",
                    v.name, self.mode
                )),
            },
            Causality::Input => match self.mode {
                Mode::Instantiated | Mode::Initialization | Mode::StepComplete => Ok(()),
                _ => Err(format!(
                    "input `{}` cannot be set in mode {:?}",
                    v.name, self.mode
                )),
            },
            _ => Err(format!(
                "`{}` (value reference {}) is an output or a calculated parameter and cannot \
                 be set",
                v.name, v.vr
            )),
        }
    }

    fn var(vr: u32, kind: Kind) -> Result<&'static model::Var, String> {
        match model::variable(vr) {
            Some(v) if v.kind == kind => Ok(v),
            Some(v) => Err(format!(
                "value reference {vr} is `{}` of type {:?}, not {kind:?}",
                v.name, v.kind
            )),
            None => Err(format!("no variable has value reference {vr}")),
        }
    }

    /// `fmi2SetReal` of one variable.
    pub fn set_real(&mut self, vr: u32, x: f64) -> Result<(), String> {
        let v = Self::var(vr, Kind::Real)?;
        self.check_set(v)?;
        if !x.is_finite() {
            return Err(format!("`{}` = {x} is not a finite number", v.name));
        }
        let p = &mut self.params;
        match vr {
            vr::SPEED_KMH => p.speed_kmh = x,
            vr::SENSOR_DELAY_MS => p.sensor_delay_ms = x,
            vr::ACTUATOR_DELAY_MS => p.actuator_delay_ms = x,
            vr::TORQUE_LIMIT_NM => p.torque_limit_nm = x,
            vr::TORQUE_NM => self.torque_nm = x,
            _ => return Err(format!("`{}` cannot be set", v.name)),
        }
        Ok(())
    }

    /// `fmi2SetString` of one variable.
    pub fn set_string(&mut self, vr: u32, x: &str) -> Result<(), String> {
        let v = Self::var(vr, Kind::String)?;
        self.check_set(v)?;
        self.params.scenario = x.to_string();
        Ok(())
    }

    /// `fmi2SetInteger`/`fmi2SetBoolean`: no such variable can be set.
    pub fn set_other(&mut self, vr: u32, kind: Kind) -> Result<(), String> {
        let v = Self::var(vr, kind)?;
        self.check_set(v)?;
        Err(format!("`{}` cannot be set", v.name))
    }

    /// The built simulation for a getter of an output or calculated parameter: built on demand
    /// in initialization mode (with the parameters as they are then).
    fn sim_for_get(&mut self, v: &model::Var) -> Result<&Sim, String> {
        match self.mode {
            Mode::Instantiated => {
                return Err(format!(
                    "`{}` is available from initialization mode on \
                     (fmi2EnterInitializationMode)",
                    v.name
                ))
            }
            Mode::Initialization => self.ensure_built()?,
            _ => {}
        }
        self.sim.as_ref().ok_or_else(|| {
            format!(
                "`{}` is not available: the plant was not built (fmi2ExitInitializationMode \
                 failed)",
                v.name
            )
        })
    }

    /// `fmi2GetReal` of one variable.
    pub fn get_real(&mut self, vr: u32) -> Result<f64, String> {
        let v = Self::var(vr, Kind::Real)?;
        let p = &self.params;
        match vr {
            vr::SPEED_KMH => return Ok(p.speed_kmh),
            vr::SENSOR_DELAY_MS => return Ok(p.sensor_delay_ms),
            vr::ACTUATOR_DELAY_MS => return Ok(p.actuator_delay_ms),
            vr::TORQUE_LIMIT_NM => return Ok(p.torque_limit_nm),
            vr::TORQUE_NM => return Ok(self.torque_nm),
            _ => {}
        }
        let sim = self.sim_for_get(v)?;
        let st = sim.session.plant_state();
        let w = &sim.watch;
        let e = sim.session.observe().error_n;
        Ok(match vr {
            vr::CONTACT_FORCE_N => e + sim.f0,
            vr::FORCE_ERROR_N => e,
            vr::CONTACT_FORCE_TRUE_N => st.force_n,
            vr::CONTACT_FORCE_FILTERED_N => w.filtered,
            vr::POSITION_M => st.position_m,
            vr::HEAD_DISPLACEMENT_M => sim.session.plant().head_height_m(st),
            vr::WIRE_DISPLACEMENT_M => st.wire_height_m,
            vr::APPLIED_TORQUE_NM => sim.session.applied_torque_nm(),
            vr::WINDOW_MEAN_N => w.mean,
            vr::WINDOW_STD_N => Watch::std(w.m2, w.n),
            vr::WINDOW_STD_RAW_N => Watch::std(w.m2_raw, w.n),
            vr::WINDOW_CONTACT_LOSS_PCT => {
                if w.n == 0 {
                    0.0
                } else {
                    100.0 * w.lost as f64 / w.n as f64
                }
            }
            vr::TARGET_FORCE_N => sim.f0,
            vr::WINDOW_START_M => w.window.0,
            vr::WINDOW_END_M => w.window.1,
            vr::SAMPLE_TIME_S => sim.ts,
            _ => return Err(format!("`{}` has no value", v.name)),
        })
    }

    /// `fmi2GetInteger` of one variable.
    pub fn get_integer(&mut self, vr: u32) -> Result<i32, String> {
        let v = Self::var(vr, Kind::Integer)?;
        let sim = self.sim_for_get(v)?;
        match vr {
            vr::WINDOW_SAMPLES => Ok(sim.watch.n.min(i32::MAX as u64) as i32),
            _ => Err(format!("`{}` has no value", v.name)),
        }
    }

    /// `fmi2GetBoolean` of one variable.
    pub fn get_boolean(&mut self, vr: u32) -> Result<bool, String> {
        let v = Self::var(vr, Kind::Boolean)?;
        let sim = self.sim_for_get(v)?;
        match vr {
            vr::CONTACT_LOSS => Ok(sim.watch.lost_in_step),
            vr::IN_WINDOW => Ok(sim.watch.in_window),
            _ => Err(format!("`{}` has no value", v.name)),
        }
    }

    /// `fmi2GetString` of one variable.
    pub fn get_string(&self, vr: u32) -> Result<String, String> {
        Self::var(vr, Kind::String)?;
        Ok(self.params.scenario.clone())
    }

    /// The plant's time, s (0 before the plant is built).
    pub fn time_s(&self) -> f64 {
        self.sim
            .as_ref()
            .map_or(0.0, |s| s.session.plant_state().time_s)
    }

    /// Whether the pantograph reached the end of the line (`fmi2Terminated` status).
    pub fn end_reached(&self) -> bool {
        self.end_reached
    }

    /// `fmi2DoStep`: `h` must be a whole number of sample periods Ts and `t` the instance's
    /// time; the input torque is held over the step (it enters the actuator delay line at each
    /// of the step's samples).
    pub fn do_step(&mut self, t: f64, h: f64) -> Outcome {
        if self.mode != Mode::StepComplete {
            return self.misuse("fmi2DoStep", "after fmi2ExitInitializationMode");
        }
        let Some(sim) = self.sim.as_mut() else {
            return Outcome::Error("fmi2DoStep: the plant was not built".into());
        };
        if self.end_reached || sim.session.done() {
            return Outcome::Error(format!(
                "fmi2DoStep at t = {t} s: the pantograph has reached the end of the line at \
                 t = {} s; the instance takes no more steps (fmi2Reset starts again)",
                sim.session.plant_state().time_s
            ));
        }
        let ts = sim.ts;
        let now = sim.session.plant_state().time_s;
        if !((t - now).abs() <= GRID_TOL * ts) {
            return Outcome::Error(format!(
                "fmi2DoStep: currentCommunicationPoint = {t} s, but the instance is at \
                 t = {now} s (steps must follow each other; roll back with fmi2SetFMUstate)"
            ));
        }
        let n = (h / ts).round();
        if !(n >= 1.0 && (h - n * ts).abs() <= GRID_TOL * ts) {
            return Outcome::Error(format!(
                "fmi2DoStep: communicationStepSize = {h} s is not a whole positive number of \
                 controller sample periods Ts = {ts} s (the sensor and actuator are sampled at \
                 Ts; use stepSize = k * Ts)"
            ));
        }
        sim.watch.lost_in_step = false;
        let u = self.torque_nm;
        for _ in 0..n as u64 {
            if sim.session.done() {
                break;
            }
            if let Err(e) = sim.session.step(u, &mut sim.watch) {
                self.mode = Mode::Error;
                let at = match sim.session.failure() {
                    Some(f) => format!(
                        "the run stopped at t = {:.6} s, x = {:.3} m: {}",
                        f.time_s,
                        f.position_m,
                        f.message()
                    ),
                    None => e.to_string(),
                };
                return Outcome::Error(format!("fmi2DoStep from t = {t} s: {at}"));
            }
        }
        // The line's last sample may be shorter than Ts; a step that reaches the end is
        // discarded past it.
        if sim.session.done() {
            let reached = sim.session.plant_state().time_s;
            let whole = sim.session.plant_state().step % sim.sps == 0;
            let wanted = t + h;
            if reached + GRID_TOL * ts < wanted || !whole {
                self.end_reached = true;
                return Outcome::Discard(format!(
                    "fmi2DoStep: the pantograph reached the end of the line at t = {reached} s \
                     (x = {:.3} m) before the end of the step at t = {wanted} s; the outputs \
                     are those at the end of the line",
                    sim.session.plant_state().position_m
                ));
            }
        }
        Outcome::Ok
    }

    /// `fmi2GetFMUstate`: a copy of everything that changes while stepping.
    pub fn save(&self) -> Result<Saved, String> {
        let sim = self.sim.as_ref().ok_or_else(|| {
            "fmi2GetFMUstate: there is no state before fmi2ExitInitializationMode".to_string()
        })?;
        Ok(Saved {
            session: sim.session.state().clone(),
            watch: sim.watch.clone(),
            torque_nm: self.torque_nm,
            end_reached: self.end_reached,
            mode: self.mode,
        })
    }

    /// `fmi2SetFMUstate`: restores a copy taken by [`Instance::save`] from an instance of the
    /// same parameters.
    pub fn restore(&mut self, s: &Saved) -> Result<(), String> {
        let sim = self.sim.as_mut().ok_or_else(|| {
            "fmi2SetFMUstate: the instance has no plant (before fmi2ExitInitializationMode)"
                .to_string()
        })?;
        if !matches!(s.mode, Mode::StepComplete | Mode::Terminated) {
            return Err(format!(
                "fmi2SetFMUstate: the state was taken in mode {:?}",
                s.mode
            ));
        }
        sim.session
            .set_state(&s.session)
            .map_err(|e| format!("fmi2SetFMUstate: {e}"))?;
        sim.watch.clone_from(&s.watch);
        self.torque_nm = s.torque_nm;
        self.end_reached = s.end_reached;
        self.mode = s.mode;
        Ok(())
    }

    /// The scenario the plant was built with (after fmi2ExitInitializationMode).
    pub fn built_scenario(&self) -> Option<&Scenario> {
        self.sim.as_ref().map(|s| &s.scenario)
    }
}
