//! The native part of the `pcsim` Python package (`pcsim._pcsim`): whole runs, a session stepped
//! one controller sample at a time by Python code, the cases of a sweep one at a time, the
//! scenario template and the presets. The Python modules of the package (`python/pcsim`) wrap
//! these into the public API; the scenario argument is resolved there (a path, TOML text, a dict,
//! overrides) and arrives here as a path, a text and `KEY=VALUE` pairs.
//!
//! Errors: bad input raises `pcsim.ScenarioError` (a `ValueError`, with the field, value and
//! range when the error names them), a run that stops early `pcsim.NumericalError` (from the
//! Python layer for whole runs, from here for a session), misuse of a session
//! `pcsim.SessionError`. The exception classes are defined in Python (`pcsim._errors`).

use numpy::{PyArray1, PyReadonlyArray1};
use pcs_control::{ControlInput, Controller};
use pcs_model::catenary::{Catenary, CatenaryParams};
use pcs_model::plant::Plant;
use pcs_sim::case::{Case, CaseResult, HEADER};
use pcs_sim::run::{self, Recording, RunOutput, RunRecorder};
use pcs_sim::scenario::{Scenario, ScenarioError};
use pcs_sim::session::{Observer, Session, StepView};
use pcs_sim::sweep::{self, SweepError, SweepSpec};
use pcs_sim::{build, SimError};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;
use std::sync::{Arc, Mutex};
use std::time::Instant;

// ---------------------------------------------------------------------------------------------
// Errors

/// An exception of `pcsim._errors` built with `args`.
fn py_error<'py, A: pyo3::call::PyCallArgs<'py>>(py: Python<'py>, class: &str, args: A) -> PyErr {
    let made = py
        .import("pcsim._errors")
        .and_then(|m| m.getattr(class))
        .and_then(|c| c.call1(args));
    match made {
        Ok(e) => PyErr::from_value(e),
        Err(e) => e,
    }
}

/// `pcsim.ScenarioError(message, field, value, range)`: the message and, when the error names
/// one, the field, its value and the valid range.
fn bad_input(py: Python<'_>, msg: String, field: Option<(&str, &str, &str)>) -> PyErr {
    let (f, v, r) = match field {
        Some((f, v, r)) => (Some(f), Some(v), Some(r)),
        None => (None, None, None),
    };
    py_error(py, "ScenarioError", (msg, f, v, r))
}

/// `pcsim.ScenarioError` of an error type whose `Field` variant names a field, its value and the
/// valid range (the scenario's and the sweep spec's errors).
macro_rules! field_error {
    ($py:expr, $e:expr, $ty:ident) => {{
        let e = $e;
        let field = match e {
            $ty::Field {
                field,
                value,
                range,
            } => Some((field.as_str(), value.as_str(), range.as_str())),
            _ => None,
        };
        bad_input($py, e.to_string(), field)
    }};
}

/// `pcsim.ScenarioError` of a scenario error.
fn scenario_error(py: Python<'_>, e: &ScenarioError) -> PyErr {
    field_error!(py, e, ScenarioError)
}

/// The Python exception of a simulation error: a numerical failure or the pantograph on its
/// stop is `NumericalError`, a session used out of turn `SessionError`, anything else bad input
/// (`ScenarioError`, naming the field where the error does).
fn sim_error(py: Python<'_>, e: &SimError) -> PyErr {
    if let Some(kind) = e.failure_kind() {
        let msg = pcs_sim::verdict::failure_message(e);
        return py_error(
            py,
            "NumericalError",
            (msg, kind.name(), f64::NAN, f64::NAN, py.None()),
        );
    }
    match e {
        SimError::Scenario(se) => scenario_error(py, se),
        SimError::Session(m) => py_error(py, "SessionError", (m.as_str(),)),
        SimError::Model(pcs_model::ModelError::OutOfRange { name, value, range })
        | SimError::Control(pcs_control::ControlError::OutOfRange { name, value, range }) => {
            let field = (name.as_str(), value.as_str(), range.as_str());
            bad_input(py, e.to_string(), Some(field))
        }
        _ => bad_input(py, e.to_string(), None),
    }
}

/// `pcsim.ScenarioError` of a sweep spec's error.
fn sweep_error(py: Python<'_>, e: &SweepError) -> PyErr {
    field_error!(py, e, SweepError)
}

// ---------------------------------------------------------------------------------------------
// Scenarios

/// The scenario of a path, a TOML text (or the defaults) and overrides, as `pcsim run
/// [--scenario FILE] [--set KEY=VALUE]...` builds it.
fn load(
    path: Option<&str>,
    text: Option<&str>,
    sets: &[(String, String)],
) -> Result<Scenario, ScenarioError> {
    match (path, text) {
        (Some(p), _) => Scenario::load_with_overrides(Some(Path::new(p)), sets),
        (None, t) => Scenario::from_toml_with_overrides(t, sets),
    }
}

fn load_py(
    py: Python<'_>,
    path: Option<&str>,
    text: Option<&str>,
    sets: &[(String, String)],
) -> PyResult<Scenario> {
    load(path, text, sets).map_err(|e| scenario_error(py, &e))
}

/// The scenario as TOML: with comments on every key (the `pcsim scenario` template) or plain.
#[pyfunction]
#[pyo3(signature = (path=None, text=None, sets=Vec::new(), commented=true))]
fn scenario_toml(
    py: Python<'_>,
    path: Option<&str>,
    text: Option<&str>,
    sets: Vec<(String, String)>,
    commented: bool,
) -> PyResult<String> {
    let s = load_py(py, path, text, &sets)?;
    Ok(if commented {
        s.to_commented_toml()
    } else {
        pcsim::formats::tables::scenario_toml(&s)
    })
}

/// Every preset with its values and source, as JSON text (`pcsim presets` as data), and the
/// CLI's table.
#[pyfunction]
fn presets_json() -> (String, String) {
    use pcs_sim::scenario::{CatenaryPreset, PantographPreset};
    let catenary: serde_json::Map<String, serde_json::Value> = CatenaryPreset::ALL
        .iter()
        .map(|&p| {
            let v = p.values();
            (
                p.name().to_string(),
                serde_json::json!({
                    "span_m": v.span_m,
                    "rho_a_kg_per_m": v.rho_a_kg_per_m,
                    "ei_n_m2": v.ei_n_m2,
                    "k_eq_n_per_m": v.k_eq_n_per_m,
                    "m_eq_kg": v.m_eq_kg,
                    "joint_mass_kg": v.joint_mass_kg,
                    "joint_spacing_m": v.joint_spacing_m,
                    "rayleigh_alpha_per_s": v.rayleigh_alpha_per_s,
                    "rayleigh_beta_s": v.rayleigh_beta_s,
                    "default": p == CatenaryPreset::default(),
                    "source": p.source(),
                }),
            )
        })
        .collect();
    let pantograph: serde_json::Map<String, serde_json::Value> = PantographPreset::ALL
        .iter()
        .map(|&p| {
            let mut o = serde_json::json!({
                // The model as the scenario and `pcsim presets` spell names ("one-mass"), not
                // its module's name in the pantograph table ("one_mass").
                "model": p.model().replace('_', "-"),
                "default": p == PantographPreset::default(),
                "source": p.source(),
            });
            if let Some(l) = p.lumped() {
                o["masses_kg"] = serde_json::json!(l.masses_kg);
                o["stiffness_n_per_m"] = serde_json::json!(l.stiffness_n_per_m);
                o["damping_n_s_per_m"] = serde_json::json!(l.damping_n_s_per_m);
            }
            (p.name().to_string(), o)
        })
        .collect();
    let doc = serde_json::json!({ "catenary": catenary, "pantograph": pantograph });
    (doc.to_string(), pcs_sim::scenario::presets_table())
}

// ---------------------------------------------------------------------------------------------
// Catenaries: one per parameter set and process (the modes are the expensive part of a run).

type CatenaryCache = Mutex<Vec<(CatenaryParams, Arc<Catenary>)>>;
static CATENARIES: CatenaryCache = Mutex::new(Vec::new());
/// Catenaries kept per process (the last used).
const CACHED_CATENARIES: usize = 4;

/// The catenary of `p`, built once per process for the last few parameter sets. The modes of a
/// parameter set are the same bits however often they are built, so the cache changes no result.
fn catenary(p: CatenaryParams) -> Result<Arc<Catenary>, pcs_model::ModelError> {
    if let Ok(cache) = CATENARIES.lock() {
        if let Some((_, c)) = cache.iter().find(|(q, _)| *q == p) {
            return Ok(c.clone());
        }
    }
    let c = Arc::new(build::catenary_of(p.clone())?);
    // What went wrong with the cache of modes (an entry that could not be written, a corrupt
    // one) is said on stderr, as the command line says it; the model is the same either way.
    if let Some(store) = pcs_sim::cache::mode_store_if_made() {
        for w in store.take_warnings() {
            eprintln!("warning: {w}");
        }
    }
    if let Ok(mut cache) = CATENARIES.lock() {
        if cache.len() >= CACHED_CATENARIES {
            cache.remove(0);
        }
        cache.push((p, c.clone()));
    }
    Ok(c)
}

// ---------------------------------------------------------------------------------------------
// Results

/// The summary document of a run, as `summary.json` has it (the same keys: the CLI's summary
/// with `total_wall_s` and `mode_build_s`), as JSON text. No file is written, so the trace's
/// `files` list is empty; `rows` is the rows of the trace handed over.
fn summary_json(
    s: &Scenario,
    r: &RunOutput,
    rows: usize,
    controller: Option<&str>,
    build_s: f64,
    total_s: f64,
) -> PyResult<String> {
    let ts = pcsim::common::TraceSummary {
        files: Vec::new(),
        rows,
        every: s.output.trace_every,
    };
    let doc = pcsim::common::summary(s, r, ts);
    let mut v = serde_json::to_value(&doc)
        .map_err(|e| PyValueError::new_err(format!("serialising the summary: {e}")))?;
    v["total_wall_s"] = serde_json::json!(total_s);
    v["mode_build_s"] = serde_json::json!(build_s);
    if let Some(c) = controller {
        v["controller"] = serde_json::json!(c);
    }
    Ok(v.to_string())
}

/// The trace columns of a run, in `trace.csv`'s order, each moved into a NumPy array (the
/// vector's buffer is handed over, not copied).
fn trace_arrays<'py>(
    py: Python<'py>,
    r: &mut RunOutput,
) -> PyResult<(Vec<&'static str>, Bound<'py, PyDict>)> {
    let names: Vec<&'static str> = pcsim::formats::tables::trace_columns(r)
        .iter()
        .map(|(n, _)| *n)
        .collect();
    let (t, pantographs) = (&mut r.trace, &mut r.pantographs);
    let n = t.time_s.len().min(t.pantograph.contact_force_n.len());
    let gains = std::mem::take(&mut t.gains);
    let d = PyDict::new(py);
    for &name in &names {
        let mut v: Vec<f64> = match name {
            "time_s" => std::mem::take(&mut t.time_s),
            "position_m" => std::mem::take(&mut t.pantograph.position_m),
            "contact_force_n" => std::mem::take(&mut t.pantograph.contact_force_n),
            "contact_force_filtered_n" => {
                std::mem::take(&mut t.pantograph.contact_force_filtered_n)
            }
            "head_displacement_m" => std::mem::take(&mut t.pantograph.head_displacement_m),
            "wire_displacement_m" => std::mem::take(&mut t.pantograph.wire_displacement_m),
            "control_torque_nm" => std::mem::take(&mut t.pantograph.control_torque_nm),
            "controller_input_n" => std::mem::take(&mut t.controller_input_n),
            "lower_arm_angle_rad" => std::mem::take(&mut t.lower_arm_angle_rad),
            "kp_nm_per_n" => gains.iter().map(|g| g[0]).collect(),
            "ki_nm_per_n_s" => gains.iter().map(|g| g[1]).collect(),
            "kd_nm_s_per_n" => gains.iter().map(|g| g[2]).collect(),
            // A pantograph's forces on the two rails of an overlap span (k = 1, 2, …).
            other
                if other.starts_with("contact_force_ending_rail")
                    || other.starts_with("contact_force_starting_rail") =>
            {
                let at = pcsim::formats::tables::RAIL_COLUMNS
                    .iter()
                    .enumerate()
                    .find_map(|(k, c)| c.iter().position(|&c| c == other).map(|j| (k, j)));
                let rails = at.and_then(|(k, j)| {
                    let tp = match k {
                        0 => &t.pantograph,
                        _ => &pantographs.get(k)?.trace,
                    };
                    Some(tp.rail_forces_n.iter().map(|f| f[j]).collect())
                });
                match rails {
                    Some(v) => v,
                    None => {
                        return Err(PyValueError::new_err(format!(
                            "trace column `{other}` has no array"
                        )))
                    }
                }
            }
            // A trailing pantograph's column (pantograph k = 2, 3, …: `contact_force_k_n`, …).
            other => {
                let at = pcsim::formats::tables::PANTOGRAPH_COLUMNS
                    .iter()
                    .enumerate()
                    .skip(1)
                    .find_map(|(k, c)| c.iter().position(|&c| c == other).map(|j| (k, j)));
                let column = at.and_then(|(k, j)| {
                    pantographs
                        .get_mut(k)?
                        .trace
                        .columns_mut()
                        .into_iter()
                        .nth(j)
                });
                match column {
                    Some(c) => std::mem::take(c),
                    None => {
                        return Err(PyValueError::new_err(format!(
                            "trace column `{other}` has no array"
                        )))
                    }
                }
            }
        };
        v.truncate(n);
        d.set_item(name, PyArray1::from_vec(py, v))?;
    }
    Ok((names, d))
}

/// The parts of a `pcsim.RunResult`: the summary (JSON text), the column names in order, the
/// arrays.
fn result_parts<'py>(
    py: Python<'py>,
    s: &Scenario,
    mut r: RunOutput,
    controller: Option<&str>,
    build_s: f64,
    total_s: f64,
) -> PyResult<Bound<'py, PyTuple>> {
    let rows = r
        .trace
        .time_s
        .len()
        .min(r.trace.pantograph.contact_force_n.len());
    let summary = summary_json(s, &r, rows, controller, build_s, total_s)?;
    // A run that recorded only what its statistics need hands over no trace.
    let (names, arrays) = if rows == 0 {
        (Vec::new(), PyDict::new(py))
    } else {
        trace_arrays(py, &mut r)?
    };
    PyTuple::new(
        py,
        [
            summary.into_pyobject(py)?.into_any(),
            PyList::new(py, names)?.into_any(),
            arrays.into_any(),
        ],
    )
}

/// A whole run of a scenario with its built-in controller, as `pcsim run` does it, with the GIL
/// released. Returns the parts of a result (a run that stopped early too: its summary says so).
#[pyfunction]
#[pyo3(signature = (path=None, text=None, sets=Vec::new(), trace=true))]
fn run_builtin<'py>(
    py: Python<'py>,
    path: Option<&str>,
    text: Option<&str>,
    sets: Vec<(String, String)>,
    trace: bool,
) -> PyResult<Bound<'py, PyTuple>> {
    let s = load_py(py, path, text, &sets)?;
    let recording = if trace {
        Recording::Full
    } else {
        Recording::Minimal
    };
    let out = py.detach(|| {
        let t0 = Instant::now();
        let cat = catenary(build::catenary_params(&s)).map_err(SimError::from)?;
        let build_s = t0.elapsed().as_secs_f64();
        let r = run::attempt(&s, cat, recording, &run::Models::default())?;
        Ok::<_, SimError>((r, build_s, t0.elapsed().as_secs_f64()))
    });
    let (r, build_s, total_s) = out.map_err(|e| sim_error(py, &e))?;
    result_parts(py, &s, r, None, build_s, total_s)
}

// ---------------------------------------------------------------------------------------------
// Sessions

/// What the controller sees at one sample.
#[pyclass(module = "pcsim", frozen, get_all)]
#[derive(Debug, Clone, Copy)]
pub struct Observation {
    /// The measured contact-force error `Fc − f0` after the anti-alias filter, the sensor noise
    /// and the sensor delay, N.
    error_n: f64,
    /// The measured (delayed) contact force `f0 + error_n`, N.
    force_n: f64,
    /// The time of the sample instant, s.
    time_s: f64,
    /// The pantograph's position along the line at the sample instant, m.
    position_m: f64,
    /// The sample's index (0 at the start of the run).
    sample: u64,
}

#[pymethods]
impl Observation {
    fn __repr__(&self) -> String {
        format!(
            "Observation(error_n={}, force_n={}, time_s={}, position_m={}, sample={})",
            self.error_n, self.force_n, self.time_s, self.position_m, self.sample
        )
    }
}

/// The controller a session's recorder sees for a torque that comes from outside (no scheduled
/// gains).
struct External;

impl Controller for External {
    fn step(&mut self, _input: &ControlInput) -> f64 {
        0.0
    }
    fn reset(&mut self) {}
}

/// The contact force over the plant steps of the last sample.
#[derive(Debug, Clone, Copy, Default)]
struct SampleWatch {
    min_force_n: f64,
    steps: u32,
}

impl Observer for SampleWatch {
    #[inline]
    fn step(&mut self, v: &StepView<'_>) {
        self.min_force_n = if self.steps == 0 {
            v.state.force_n
        } else {
            self.min_force_n.min(v.state.force_n)
        };
        self.steps += 1;
    }
}

/// A copy of a session's state (the plant, the delay lines, the filters, the noise generator and
/// the recording so far): give it back to `Session.set_state` to roll the session back.
#[pyclass(module = "pcsim", frozen)]
pub struct SessionState {
    state: pcs_sim::session::SessionState,
    recorder: RunRecorder,
    sample: u64,
}

#[pymethods]
impl SessionState {
    /// The time of the state's sample instant, s.
    #[getter]
    fn time_s(&self) -> f64 {
        self.state.plant.time_s
    }
    fn __repr__(&self) -> String {
        format!(
            "SessionState(sample={}, time_s={})",
            self.sample, self.state.plant.time_s
        )
    }
}

/// The closed loop of a scenario stepped one controller sample at a time by Python code (see
/// the Python docs of `pcsim.Session`).
#[pyclass(module = "pcsim", name = "Session", subclass)]
pub struct PySession {
    scenario: Scenario,
    session: Session<Arc<Plant>>,
    recorder: RunRecorder,
    watch: SampleWatch,
    sample: u64,
    build_s: f64,
    created: Instant,
    first_step: Option<Instant>,
    last_step: Option<Instant>,
}

impl PySession {
    fn check_torque(py: Python<'_>, u: f64) -> PyResult<()> {
        if u.is_finite() {
            Ok(())
        } else {
            Err(py_error(
                py,
                "ScenarioError",
                (
                    format!("torque_nm = {u} is out of range: finite (N m)"),
                    Some("torque_nm"),
                    Some(u.to_string()),
                    Some("finite (N m)"),
                ),
            ))
        }
    }

    /// One sample with torque `u` (checked finite).
    #[inline]
    fn advance(&mut self, u: f64) -> Result<(), SimError> {
        let now = Instant::now();
        self.first_step.get_or_insert(now);
        let input = self.session.observe();
        self.recorder.sample(&input, u, &External);
        self.watch = SampleWatch::default();
        let r = self
            .session
            .step(u, &mut (&mut self.recorder, &mut self.watch));
        self.sample += 1;
        self.last_step = Some(Instant::now());
        r
    }

    /// The Python error of a failed step: the run's failure (with when and where) or misuse.
    fn step_error(&self, py: Python<'_>, e: &SimError) -> PyErr {
        match self.session.failure() {
            Some(f) => py_error(
                py,
                "NumericalError",
                (
                    f.message(),
                    f.kind.name(),
                    f.time_s,
                    f.position_m,
                    py.None(),
                ),
            ),
            None => sim_error(py, e),
        }
    }

    fn observation(&self) -> Observation {
        let i = self.session.observe();
        Observation {
            error_n: i.error_n,
            force_n: i.error_n + self.session.config().target_n,
            time_s: i.time_s,
            position_m: i.position_m,
            sample: self.sample,
        }
    }

    fn output(&self) -> Result<RunOutput, SimError> {
        let wall = match (self.first_step, self.last_step) {
            (Some(a), Some(b)) => (b - a).as_secs_f64(),
            _ => 0.0,
        };
        self.recorder
            .clone()
            .finish(&self.scenario, &self.session, wall)
    }
}

#[pymethods]
impl PySession {
    #[new]
    #[pyo3(signature = (path=None, text=None, sets=Vec::new(), trace=true))]
    fn new(
        py: Python<'_>,
        path: Option<&str>,
        text: Option<&str>,
        sets: Vec<(String, String)>,
        trace: bool,
    ) -> PyResult<Self> {
        let s = load_py(py, path, text, &sets)?;
        let created = Instant::now();
        if s.pantograph_count() > 1 {
            let e = SimError::field(
                "train.pantographs",
                format!("{} entries", s.train.pantographs.len()),
                "a session steps one pantograph's loop: several pantographs run as a whole run \
                 (pcsim.run without a controller callable), not in a session",
            );
            return Err(sim_error(py, &e));
        }
        let built = py.detach(|| {
            let cat = catenary(build::catenary_params(&s)).map_err(SimError::from)?;
            let plant = Arc::new(build::plant(&s, cat)?);
            Session::new(plant, run::loop_config(&s))
        });
        let session = built.map_err(|e| sim_error(py, &e))?;
        let recording = if trace {
            Recording::Full
        } else {
            Recording::Minimal
        };
        let recorder = RunRecorder::new(&s, &session, &External, recording);
        Ok(PySession {
            scenario: s,
            session,
            recorder,
            watch: SampleWatch::default(),
            sample: 0,
            build_s: created.elapsed().as_secs_f64(),
            created,
            first_step: None,
            last_step: None,
        })
    }

    /// What the controller sees at the current sample.
    fn observe(&self, py: Python<'_>) -> PyResult<Observation> {
        if self.session.done() {
            return Err(py_error(
                py,
                "SessionError",
                ("the session is done: there is nothing more to observe",),
            ));
        }
        Ok(self.observation())
    }

    /// One controller sample with the torque `torque_nm` (N m, positive raises the head).
    fn step(&mut self, py: Python<'_>, torque_nm: f64) -> PyResult<()> {
        Self::check_torque(py, torque_nm)?;
        self.advance(torque_nm).map_err(|e| self.step_error(py, &e))
    }

    /// One sample per torque of `torques`, with the GIL released; returns the error observed
    /// after each sample (N; NaN after the last sample of the line). Stops at the end of the
    /// line (the result is then shorter than `torques`).
    fn step_block<'py>(
        &mut self,
        py: Python<'py>,
        torques: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let u = torques.as_slice()?;
        if let Some(&bad) = u.iter().find(|x| !x.is_finite()) {
            Self::check_torque(py, bad)?;
        }
        if self.session.done() && !u.is_empty() {
            let e = SimError::Session("the session is done: it takes no more steps".into());
            return Err(self.step_error(py, &e));
        }
        let mut seen = Vec::with_capacity(u.len());
        let r = py.detach(|| {
            for &x in u {
                if self.session.done() {
                    break;
                }
                self.advance(x)?;
                seen.push(if self.session.done() {
                    f64::NAN
                } else {
                    self.session.observe().error_n
                });
            }
            Ok::<_, SimError>(())
        });
        r.map_err(|e| self.step_error(py, &e))?;
        Ok(PyArray1::from_vec(py, seen))
    }

    /// Runs `controller(observation) -> torque` to the end of the line (the loop in Rust, the
    /// controller called from it).
    fn drive(&mut self, py: Python<'_>, controller: Bound<'_, PyAny>) -> PyResult<()> {
        while !self.session.done() {
            let obs = Py::new(py, self.observation())?;
            let u: f64 = controller.call1((obs,))?.extract()?;
            Self::check_torque(py, u)?;
            if let Err(e) = self.advance(u) {
                if self.session.failure().is_none() {
                    return Err(self.step_error(py, &e));
                }
            }
        }
        Ok(())
    }

    /// Whether the session has ended (the end of the line, or the run stopped).
    #[getter]
    fn done(&self) -> bool {
        self.session.done()
    }

    /// What stopped the run early (`kind`, `time_s`, `position_m`, `message`), or `None`.
    #[getter]
    fn failure<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        match self.session.failure() {
            None => Ok(None),
            Some(f) => {
                let d = PyDict::new(py);
                d.set_item("kind", f.kind.name())?;
                d.set_item("time_s", f.time_s)?;
                d.set_item("position_m", f.position_m)?;
                d.set_item("message", f.message())?;
                Ok(Some(d))
            }
        }
    }

    /// Samples taken.
    #[getter]
    fn sample(&self) -> u64 {
        self.sample
    }

    /// Samples of the whole line (the session is done after this many).
    #[getter]
    fn samples(&self) -> u64 {
        self.session
            .end_step()
            .div_ceil(self.session.config().steps_per_sample as u64)
    }

    /// Time of the plant, s.
    #[getter]
    fn time_s(&self) -> f64 {
        self.session.plant_state().time_s
    }

    /// Position of the pantograph, m.
    #[getter]
    fn position_m(&self) -> f64 {
        self.session.plant_state().position_m
    }

    /// The true contact force now (not delayed, not filtered, no noise), N.
    #[getter]
    fn contact_force_n(&self) -> f64 {
        self.session.plant_state().force_n
    }

    /// The smallest true contact force over the plant steps of the last sample, N (NaN before
    /// the first step).
    #[getter]
    fn last_sample_min_force_n(&self) -> f64 {
        if self.watch.steps == 0 {
            f64::NAN
        } else {
            self.watch.min_force_n
        }
    }

    /// The torque applied over the last plant step (after the actuator delay, the limit and the
    /// lag), N m.
    #[getter]
    fn applied_torque_nm(&self) -> f64 {
        self.session.applied_torque_nm()
    }

    /// Target force f0, N.
    #[getter]
    fn target_n(&self) -> f64 {
        self.session.config().target_n
    }

    /// Controller sample period Ts, s.
    #[getter]
    fn sample_time_s(&self) -> f64 {
        self.scenario.sample_time_s()
    }

    /// Plant time step, s.
    #[getter]
    fn dt_s(&self) -> f64 {
        self.scenario.dt_s()
    }

    /// The actuator's torque limit, N m (`None`: no limit).
    #[getter]
    fn torque_limit_nm(&self) -> Option<f64> {
        self.session.config().torque_limit_nm
    }

    /// Sensor and actuator delay, samples.
    #[getter]
    fn delay_samples(&self) -> (usize, usize) {
        let c = self.session.config();
        (c.sensor_delay, c.actuator_delay)
    }

    /// Span length, m.
    #[getter]
    fn span_m(&self) -> f64 {
        self.session.plant().catenary().params().properties.span_m
    }

    /// The statistics window, m (start, end).
    #[getter]
    fn stats_window_m(&self) -> (f64, f64) {
        self.scenario.stats_window_m()
    }

    /// The complete scenario as TOML text.
    #[getter]
    fn scenario(&self) -> String {
        pcsim::formats::tables::scenario_toml(&self.scenario)
    }

    /// A copy of the state, for `set_state`.
    fn state(&self) -> SessionState {
        SessionState {
            state: self.session.state().clone(),
            recorder: self.recorder.clone(),
            sample: self.sample,
        }
    }

    /// Restores a state taken from the same session (or one of the same shape); stepping on gives the
    /// same bits as the first time.
    fn set_state(&mut self, py: Python<'_>, state: &SessionState) -> PyResult<()> {
        self.session
            .set_state(&state.state)
            .map_err(|e| sim_error(py, &e))?;
        self.recorder = state.recorder.clone();
        self.sample = state.sample;
        self.watch = SampleWatch::default();
        Ok(())
    }

    /// The parts of the run's result (summary JSON, column names, arrays); `controller` names
    /// the controller in the summary. Only once the session is done.
    #[pyo3(signature = (controller="python"))]
    fn result_parts<'py>(
        &self,
        py: Python<'py>,
        controller: &str,
    ) -> PyResult<Bound<'py, PyTuple>> {
        if !self.session.done() {
            return Err(py_error(
                py,
                "SessionError",
                (format!(
                    "the session is at sample {} of {}: the statistics need the whole line \
                     (step on until `done`)",
                    self.sample,
                    self.samples()
                ),),
            ));
        }
        let r = self.output().map_err(|e| sim_error(py, &e))?;
        let total = self.created.elapsed().as_secs_f64();
        result_parts(py, &self.scenario, r, Some(controller), self.build_s, total)
    }

    fn __repr__(&self) -> String {
        format!(
            "Session(sample={}/{}, time_s={:.4}, position_m={:.3}, done={})",
            self.sample,
            self.samples(),
            self.session.plant_state().time_s,
            self.session.plant_state().position_m,
            self.session.done()
        )
    }
}

// ---------------------------------------------------------------------------------------------
// Sweeps

/// Plans a sweep as `pcsim sweep` does: the spec (a file, a text or the default), the base
/// scenario with the spec's `set` then the overrides. Returns the spec and the base scenario as
/// TOML texts that rebuild them exactly (checked here), the number of cases and the sweep's
/// fingerprint.
#[pyfunction]
#[pyo3(signature = (spec_path=None, spec_text=None, path=None, text=None, sets=Vec::new()))]
fn sweep_plan(
    py: Python<'_>,
    spec_path: Option<&str>,
    spec_text: Option<&str>,
    path: Option<&str>,
    text: Option<&str>,
    sets: Vec<(String, String)>,
) -> PyResult<(String, String, usize, String)> {
    let spec = match (spec_path, spec_text) {
        (Some(p), _) => SweepSpec::load(Path::new(p)),
        (None, Some(t)) => SweepSpec::from_toml_str(t),
        (None, None) => Ok(SweepSpec::default()),
    }
    .map_err(|e| sweep_error(py, &e))?;
    let mut all = spec.overrides().map_err(|e| sweep_error(py, &e))?;
    all.extend(sets);
    let base = load_py(py, path, text, &all)?;
    let spec_toml = toml::to_string(&spec)
        .map_err(|e| PyValueError::new_err(format!("writing the sweep spec: {e}")))?;
    let base_toml = pcsim::formats::tables::scenario_toml(&base);
    // The workers rebuild both from the texts: they must come back the same.
    let same_spec = SweepSpec::from_toml_str(&spec_toml).is_ok_and(|s| s == spec);
    let same_base = Scenario::from_toml_str(&base_toml).is_ok_and(|s| s == base);
    if !(same_spec && same_base) {
        return Err(PyValueError::new_err(
            "the sweep's spec or base scenario does not survive its TOML form; run it with \
             `pcsim sweep`",
        ));
    }
    let cases = sweep::cases(&spec, &base);
    Ok((
        spec_toml,
        base_toml,
        cases.len(),
        format!("{:016x}", sweep::fingerprint(&cases)),
    ))
}

/// The row of a result: the columns of `results.csv` ([`HEADER`]) as Python values (`case` an
/// int, `stable` a bool, the names and `reason` str, the rest float).
fn row<'py>(py: Python<'py>, r: &CaseResult) -> PyResult<Bound<'py, PyTuple>> {
    let f = |v: f64| v.into_pyobject(py).map(|o| o.into_any());
    let s = |v: &str| v.into_pyobject(py).map(|o| o.into_any());
    let items = vec![
        r.case.into_pyobject(py)?.into_any(),
        s(r.controller.name())?,
        s(r.delay_mode.name())?,
        f(r.sensor_delay_ms)?,
        f(r.actuator_delay_ms)?,
        s(r.verdict.name())?,
        pyo3::types::PyBool::new(py, r.stable())
            .to_owned()
            .into_any(),
        f(r.mean_n)?,
        f(r.std_n)?,
        f(r.std_raw_n)?,
        f(r.change_pct)?,
        f(r.contact_loss_pct)?,
        f(r.max_n)?,
        f(r.min_n)?,
        f(r.torque_rms_nm)?,
        f(r.growth_ratio)?,
        s(&r.reason)?,
    ];
    debug_assert_eq!(items.len(), HEADER.len());
    PyTuple::new(py, items)
}

fn case_of(spec_toml: &str, base_toml: &str, index: usize) -> Result<Case, String> {
    let spec = SweepSpec::from_toml_str(spec_toml).map_err(|e| e.to_string())?;
    let base = Scenario::from_toml_str(base_toml).map_err(|e| e.to_string())?;
    let mut cases = sweep::cases(&spec, &base);
    if index >= cases.len() {
        return Err(format!(
            "case {index} is out of range: the sweep has {} cases",
            cases.len()
        ));
    }
    Ok(cases.swap_remove(index))
}

/// Runs case `index` of the sweep of `spec_toml` over `base_toml` (from `sweep_plan`), with the
/// GIL released; returns its row (`change_pct` NaN: the caller fills it from case 0). Every
/// failure of the case is a row, as in `pcsim sweep`.
#[pyfunction]
fn sweep_case<'py>(
    py: Python<'py>,
    spec_toml: &str,
    base_toml: &str,
    index: usize,
) -> PyResult<Bound<'py, PyTuple>> {
    let case = case_of(spec_toml, base_toml, index).map_err(PyValueError::new_err)?;
    let r = py.detach(|| {
        let cat = match &case.scenario {
            Ok(s) => match catch_unwind(AssertUnwindSafe(|| catenary(build::catenary_params(s)))) {
                Ok(Ok(c)) => Ok(c),
                Ok(Err(e)) => Err(format!("catenary: {e}")),
                Err(_) => Err("catenary: internal error".to_string()),
            },
            Err(e) => Err(e.clone()),
        };
        sweep::run_case(&case, &cat)
    });
    row(py, &r)
}

// ---------------------------------------------------------------------------------------------

/// The file this extension module was loaded from: the mapping of the process that holds this
/// function's code (`/proc/self/maps`; `None` elsewhere than on Linux).
fn own_library() -> Option<std::path::PathBuf> {
    let at = own_library as fn() -> Option<std::path::PathBuf> as usize;
    let maps = std::fs::read_to_string("/proc/self/maps").ok()?;
    maps.lines().find_map(|l| {
        // address perms offset dev inode path
        let mut f = l.split_whitespace();
        let (a, b) = f.next()?.split_once('-')?;
        let (a, b) = (
            usize::from_str_radix(a, 16).ok()?,
            usize::from_str_radix(b, 16).ok()?,
        );
        let path = f.nth(4)?;
        ((a..b).contains(&at) && path.starts_with('/')).then(|| path.into())
    })
}

#[pymodule]
fn _pcsim(m: &Bound<'_, PyModule>) -> PyResult<()> {
    // The catenary modes kept in the cache as the command line keeps them (PCSIM_CACHE,
    // PCSIM_CACHE_DIR), under the build id of this module's own file.
    pcs_sim::cache::set_mode_store_with(|| {
        let id = pcs_sim::cache::build_id_of(
            &format!("pcsim-py {} library", env!("CARGO_PKG_VERSION")),
            &own_library()?,
        )?;
        pcs_sim::cache::DiskCache::from_env(id)
    });
    m.add_function(wrap_pyfunction!(scenario_toml, m)?)?;
    m.add_function(wrap_pyfunction!(presets_json, m)?)?;
    m.add_function(wrap_pyfunction!(run_builtin, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_plan, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_case, m)?)?;
    m.add_class::<PySession>()?;
    m.add_class::<SessionState>()?;
    m.add_class::<Observation>()?;
    m.add("RESULTS_COLUMNS", HEADER.to_vec())?;
    m.add("VERSION", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
