//! The paper's whole study: every controller against sensor, actuator and combined
//! delays on the paper's plant, run in parallel in a deterministic order, and the paper's claims
//! C1–C10 evaluated from the results.
//!
//! The plant is [`base_scenario`]: the default scenario with the multibody pantograph (torque on
//! the lower-arm hinge), `hu2025-case2`, 200 km/h, f0 = 108.8 N. The grid is
//! [`STUDY_CONTROLLERS`] × [`DelayMode::MODES`] × the delays; a delay of 0 ms is the same run in
//! every mode, so it is run once per controller with [`DelayMode::None`], and the uncontrolled
//! run once. The catenary is built once and shared by every run, and the plant models the
//! controllers need (DMC's step response, the repetitive controller's frequency response) are
//! identified once ([`run::Models`]).
//!
//! Beyond the paper, the grid has a column for the repetitive controller
//! ([`ControllerKind::Repetitive`], `docs/beyond.md`); the claims C1–C10 are about the
//! paper's controllers only ([`PAPER_CONTROLLERS`]).
//!
//! No I/O here: [`run_study`] returns the results and [`evaluate_claims`] the claims; the `pcsim
//! reproduce` command writes the files. The criteria of the claims are in [`evaluate_claims`] and
//! `docs/reproduce.md`.

use crate::cache::DiskCache;
pub use crate::case::{Case, CaseResult, DelayMode};
use crate::grid::{Grid, Progress};
use crate::identify::StepResponse;
use crate::run::{self, Models, Recording};
use crate::scenario::{ControllerKind, PantographPreset, Scenario};
use crate::verdict::Verdict;
use crate::{build, SimError};
use pcs_model::catenary::Catenary;
use std::sync::Arc;
use std::time::Instant;

/// The controllers of the study, in table order: the paper's ([`PAPER_CONTROLLERS`]), then the
/// repetitive controller (beyond the paper).
pub const STUDY_CONTROLLERS: [ControllerKind; 6] = [
    ControllerKind::None,
    ControllerKind::Pid,
    ControllerKind::FuzzyPid,
    ControllerKind::ImprovedFuzzyPid,
    ControllerKind::DmcFuzzyPid,
    ControllerKind::Repetitive,
];

/// The paper's controllers (and no control), the subject of the claims C1–C10.
pub const PAPER_CONTROLLERS: [ControllerKind; 5] = [
    ControllerKind::None,
    ControllerKind::Pid,
    ControllerKind::FuzzyPid,
    ControllerKind::ImprovedFuzzyPid,
    ControllerKind::DmcFuzzyPid,
];

/// The delays of the full study (the paper's Tables 2–4), ms.
pub const FULL_DELAYS_MS: [f64; 7] = [0.0, 5.0, 10.0, 15.0, 20.0, 25.0, 30.0];

/// The delays of `--quick`, ms.
pub const QUICK_DELAYS_MS: [f64; 4] = [0.0, 10.0, 20.0, 30.0];

/// The delays (ms) whose PID runs are drawn in Figs. 5–7.
pub const FIGURE_DELAYS_MS: [f64; 3] = [10.0, 20.0, 30.0];

/// The delay of the paper's §4.3 comparison (Figs. 13–15, claims C5, C7, C8), ms in each of the
/// sensor and the actuator.
pub const HEADLINE_DELAY_MS: f64 = 20.0;

/// The delays of a study: the paper's controllers (the claims' grid) and the repetitive
/// controller may run on different delays.
#[derive(Debug, Clone, PartialEq)]
pub struct StudyGrid {
    /// Delays of the paper's controllers, ms (0 is always run once per controller).
    pub delays_ms: Vec<f64>,
    /// Delays of the repetitive controller, ms.
    pub repetitive_delays_ms: Vec<f64>,
    /// Whether the repetitive controller runs at all (its 0 ms run included).
    pub repetitive: bool,
}

impl StudyGrid {
    /// The full study: every controller on [`FULL_DELAYS_MS`].
    pub fn full() -> StudyGrid {
        StudyGrid {
            delays_ms: FULL_DELAYS_MS.to_vec(),
            repetitive_delays_ms: FULL_DELAYS_MS.to_vec(),
            repetitive: true,
        }
    }

    /// `--quick`: the paper's controllers still on [`FULL_DELAYS_MS`] (the claims are judged on
    /// the paper's full grid), the repetitive controller, whose runs cost most, on
    /// [`QUICK_DELAYS_MS`].
    pub fn quick() -> StudyGrid {
        StudyGrid {
            delays_ms: FULL_DELAYS_MS.to_vec(),
            repetitive_delays_ms: QUICK_DELAYS_MS.to_vec(),
            repetitive: true,
        }
    }

    /// Every controller on the same delays.
    pub fn uniform(delays_ms: &[f64]) -> StudyGrid {
        StudyGrid {
            delays_ms: delays_ms.to_vec(),
            repetitive_delays_ms: delays_ms.to_vec(),
            repetitive: true,
        }
    }

    /// The paper's controllers alone on [`FULL_DELAYS_MS`] (the claims' grid), no repetitive
    /// controller.
    pub fn paper() -> StudyGrid {
        StudyGrid {
            delays_ms: FULL_DELAYS_MS.to_vec(),
            repetitive_delays_ms: Vec::new(),
            repetitive: false,
        }
    }
}

/// The paper's plant: the default scenario with `pantograph.preset = multibody` (torque on the
/// lower-arm hinge), `hu2025-case2` at 200 km/h, f0 = 108.8 N.
pub fn base_scenario() -> Scenario {
    let mut s = Scenario::default();
    s.pantograph.preset = PantographPreset::Multibody;
    s
}

/// Whether a grid point's trace is drawn in a figure (and so is recorded in full): the
/// uncontrolled run; PID at 0 ms and at [`FIGURE_DELAYS_MS`] in each mode (Figs. 3–7); the two
/// fuzzy PIDs at 0 ms (Fig. 10); PID, improved fuzzy PID, DMC-Fuzzy-PID and the repetitive
/// controller at [`HEADLINE_DELAY_MS`] in both (Figs. 13, 15).
pub fn needs_full_trace(controller: ControllerKind, mode: DelayMode, delay_ms: f64) -> bool {
    use ControllerKind as K;
    let zero = mode == DelayMode::None;
    match controller {
        K::None => true,
        K::Pid => {
            zero || FIGURE_DELAYS_MS.contains(&delay_ms)
                || (mode == DelayMode::Both && delay_ms == HEADLINE_DELAY_MS)
        }
        K::FuzzyPid => zero,
        // DMC-Fuzzy-PID keeps its 0 ms trace too: Fig. 15 falls back to it when the 20 + 20 ms
        // run does not stand.
        K::ImprovedFuzzyPid | K::DmcFuzzyPid => {
            zero || (mode == DelayMode::Both && delay_ms == HEADLINE_DELAY_MS)
        }
        K::Repetitive => mode == DelayMode::Both && delay_ms == HEADLINE_DELAY_MS,
        // DMC and the controllers outside the paper's figures.
        _ => false,
    }
}

fn positive_unique(delays_ms: &[f64]) -> Vec<f64> {
    let mut delays: Vec<f64> = Vec::new();
    for &d in delays_ms {
        if d > 0.0 && !delays.contains(&d) {
            delays.push(d);
        }
    }
    delays
}

/// The cases of a study on `base`, in a fixed order: for each controller of
/// [`STUDY_CONTROLLERS`], its 0 ms run, then each mode of [`DelayMode::MODES`] and each positive
/// delay of its part of the grid in the order given (the uncontrolled controller only once).
/// Non-positive and repeated delays are skipped. Case 0 is the uncontrolled run.
pub fn cases(base: &Scenario, grid: &StudyGrid) -> Vec<Case> {
    let paper = positive_unique(&grid.delays_ms);
    let rep = positive_unique(&grid.repetitive_delays_ms);
    let mut v: Vec<Case> = Vec::new();
    let push = |v: &mut Vec<Case>, c, m, d| {
        let case = Case::new(v.len(), base, c, m, d);
        let rec = if needs_full_trace(c, m, d) {
            Recording::Full
        } else {
            Recording::Minimal
        };
        v.push(case.recording(rec));
    };
    for &c in &STUDY_CONTROLLERS {
        if c == ControllerKind::Repetitive && !grid.repetitive {
            continue;
        }
        push(&mut v, c, DelayMode::None, 0.0);
        if c == ControllerKind::None {
            continue;
        }
        let delays = if c == ControllerKind::Repetitive {
            &rep
        } else {
            &paper
        };
        for &m in &DelayMode::MODES {
            for &d in delays {
                push(&mut v, c, m, d);
            }
        }
    }
    v
}

/// The zero-gain PID verification case (index `index`): PID without delay with Kp = Ki = Kd = 0,
/// which must give the uncontrolled run bit for bit.
pub fn zero_gain_case(base: &Scenario, index: usize) -> Case {
    let mut b = base.clone();
    b.control.kp = 0.0;
    b.control.ki = 0.0;
    b.control.kd = 0.0;
    Case::new(index, &b, ControllerKind::Pid, DelayMode::None, 0.0)
}

/// The results of a study.
#[derive(Debug, Clone)]
pub struct Study {
    /// The plant and numerics every case starts from.
    pub base: Scenario,
    /// The positive delays of the paper's controllers, ms, in order (the claims' grid).
    pub delays_ms: Vec<f64>,
    /// The positive delays of the repetitive controller, ms, in order.
    pub repetitive_delays_ms: Vec<f64>,
    /// One result per case of [`cases`], in that order.
    pub results: Vec<CaseResult>,
    /// The zero-gain PID verification run ([`zero_gain_case`]), not a point of the grid.
    pub verification: CaseResult,
    /// Identified DMC step responses for the figure: (label, sensor delay ms, actuator delay ms,
    /// response), at 0 ms and at [`HEADLINE_DELAY_MS`] + [`HEADLINE_DELAY_MS`].
    pub step_responses: Vec<(String, f64, f64, StepResponse)>,
    /// The catenary every run shared (for further runs on the same line).
    pub catenary: Arc<Catenary>,
    /// The plant models identified once and shared by every run (DMC step response without
    /// delay, repetitive frequency response).
    pub models: Models,
    /// Number of catenary modes.
    pub modes: usize,
    /// Wall time of building the catenary (its modes), s.
    pub catenary_wall_s: f64,
    /// Wall time of the runs (after the catenary), s.
    pub runs_wall_s: f64,
}

/// Sum of the time-loop wall times of the runs, s.
pub fn loop_wall_s(results: &[CaseResult]) -> f64 {
    results.iter().map(|r| r.wall_s).sum()
}

impl Study {
    /// The grid point (controller, mode, delay); a delay of 0 (or mode `None`) is the shared
    /// 0 ms run. `None` if the grid does not contain it.
    pub fn get(
        &self,
        controller: ControllerKind,
        mode: DelayMode,
        delay_ms: f64,
    ) -> Option<&CaseResult> {
        let (mode, delay_ms) =
            if delay_ms == 0.0 || mode == DelayMode::None || controller == ControllerKind::None {
                (DelayMode::None, 0.0)
            } else {
                (mode, delay_ms)
            };
        self.results.iter().find(|r| {
            r.controller == controller && r.delay_mode == mode && r.delay_ms() == delay_ms
        })
    }

    /// σ at a grid point as the claims, tables and figures see it: its value only when the
    /// run's verdict is `ok`.
    pub fn sigma(&self, controller: ControllerKind, mode: DelayMode, delay_ms: f64) -> Sigma {
        match self.get(controller, mode, delay_ms) {
            None => Sigma::Missing,
            Some(r) => Sigma::of(r),
        }
    }

    /// The uncontrolled run.
    pub fn uncontrolled(&self) -> Option<&CaseResult> {
        self.get(ControllerKind::None, DelayMode::None, 0.0)
    }

    /// The zero-gain PID verification run.
    pub fn zero_gain_pid(&self) -> &CaseResult {
        &self.verification
    }

    /// The grid results.
    pub fn grid(&self) -> impl Iterator<Item = &CaseResult> {
        self.results.iter()
    }

    /// Change of σ against the uncontrolled run, %, for a σ in N (NaN if the uncontrolled run
    /// has no `ok` σ).
    pub fn change_pct(&self, std_n: f64) -> f64 {
        match self.uncontrolled().and_then(|r| r.ok_std_n()) {
            Some(s0) => 100.0 * (std_n - s0) / s0,
            None => f64::NAN,
        }
    }

    /// The claims C1–C10 evaluated on this study's grid of the paper's controllers.
    pub fn claims(&self) -> Vec<Claim> {
        let delays: Vec<f64> = std::iter::once(0.0)
            .chain(self.delays_ms.iter().copied())
            .collect();
        evaluate_claims(&|c, m, d| self.sigma(c, m, d), &delays)
    }
}

/// σ at one grid point, as the claims see it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Sigma {
    /// The run's verdict is `ok`, with this σ, N.
    Value(f64),
    /// The run's verdict is not `ok` (its σ, if any, is not a measurement).
    NotOk(Verdict),
    /// The point is not in the grid.
    Missing,
}

impl Sigma {
    /// σ of a result row: its value when the verdict is `ok`, the verdict otherwise.
    pub fn of(r: &CaseResult) -> Sigma {
        match r.ok_std_n() {
            Some(v) => Sigma::Value(v),
            None => Sigma::NotOk(r.verdict),
        }
    }

    /// The value, if the run's verdict is `ok`.
    pub fn value(self) -> Option<f64> {
        match self {
            Sigma::Value(v) => Some(v),
            _ => None,
        }
    }

    /// Whether the point was run and its verdict is not `ok`.
    pub fn is_not_ok(self) -> bool {
        matches!(self, Sigma::NotOk(_))
    }

    /// The value with a run that is not `ok` counted as +∞ (for "grows with the delay"
    /// comparisons); `None` only for a missing point.
    fn ordered(self) -> Option<f64> {
        match self {
            Sigma::Value(v) => Some(v),
            Sigma::NotOk(_) => Some(f64::INFINITY),
            Sigma::Missing => None,
        }
    }
}

/// Runs the study on `base` over `grid`: builds the catenary once, identifies the plant models
/// once, then every case of [`cases`] and the zero-gain verification on a pool of `jobs` threads
/// (results in case order, identical whatever `jobs`), then the DMC step responses for the
/// figure. Every run gets its verdict; a run that stops early is `diverged` (its reason says
/// why), a case that cannot be built `invalid`; bad input of the base scenario is an error.
/// `progress(done, total)` is called after each run, from worker threads.
pub fn run_study(
    base: &Scenario,
    grid: &StudyGrid,
    jobs: usize,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Study, SimError> {
    run_study_beside(base, grid, jobs, progress, |_, _| ()).map(|(study, ())| study)
}

/// Whether the run of a case of `controller` takes an identified model (the DMC step response,
/// the trip learner's frequency response); the others can run before the identification ends.
fn takes_model(controller: ControllerKind) -> bool {
    use ControllerKind as K;
    !matches!(
        controller,
        K::None | K::Pid | K::FuzzyPid | K::ImprovedFuzzyPid
    )
}

/// As [`run_study`], with other work on the same pool beside the study's runs, so that no
/// thread waits at the end of a phase while work is left: the cases that take no model start
/// beside the identification, and once the models are identified, `beside(catenary, models)`
/// (with the study's catenary and models) runs beside the cases that take them. Returns the
/// study and what `beside` returned; the study is the same to the bit as [`run_study`]'s.
/// `runs_wall_s` of the study is the time from the identification's start to the last case's
/// end, which `beside`'s work overlaps.
pub fn run_study_beside<T: Send>(
    base: &Scenario,
    grid: &StudyGrid,
    jobs: usize,
    progress: &(dyn Fn(usize, usize) + Sync),
    beside: impl FnOnce(Arc<Catenary>, &Models) -> T + Send,
) -> Result<(Study, T), SimError> {
    run_study_cached(base, grid, jobs, progress, None, beside)
}

/// As [`run_study_beside`], with the plant's identified models and the trip learner's learned
/// maps read from `cache` where it holds them and written to it where it does not
/// ([`DiskCache`]): the study is the same to the bit with or without the cache, cold or warm.
pub fn run_study_cached<T: Send>(
    base: &Scenario,
    grid: &StudyGrid,
    jobs: usize,
    progress: &(dyn Fn(usize, usize) + Sync),
    cache: Option<&DiskCache>,
    beside: impl FnOnce(Arc<Catenary>, &Models) -> T + Send,
) -> Result<(Study, T), SimError> {
    if jobs == 0 {
        return Err(SimError::field("--jobs", jobs, "1 or more"));
    }
    base.validate()?;
    let t0 = Instant::now();
    let catenary: Arc<Catenary> = {
        let _t = crate::timeline::span(|| "catenary".into());
        build::catenary(base)?
    };
    let catenary_wall_s = t0.elapsed().as_secs_f64();
    let pool = Grid::threads(jobs);
    let t1 = Instant::now();
    let mut list = cases(base, grid);
    list.push(zero_gain_case(base, list.len()));
    let (free, taking): (Vec<usize>, Vec<usize>) =
        (0..list.len()).partition(|&i| !takes_model(list[i].controller));
    let pick = |ix: &[usize]| ix.iter().map(|&i| list[i].clone()).collect::<Vec<Case>>();
    let (free_list, taking_list) = (pick(&free), pick(&taking));
    let runs = |l: &[Case]| {
        let o = run_owners(l, true);
        (0..l.len()).filter(|&i| o[i] == i).count()
    };
    let total = runs(&free_list) + runs(&taking_list);
    let done = std::sync::atomic::AtomicUsize::new(0);
    let tick = |_: usize, _: usize| {
        let n = done.fetch_add(1, std::sync::atomic::Ordering::SeqCst) + 1;
        progress(n, total);
    };
    let mut runs_end = t1;
    let (models, free_rows, taking_rows, side) = pool.install(|| {
        // One identification of the plant serves every DMC case (the models of different loop
        // delays differ only by their leading zeros, `StepResponse::with_delay`) and every
        // repetitive case (its frequency response does not depend on the delays).
        let (models, free_rows) = rayon::join(
            || {
                let _t = crate::timeline::span(|| "identify".into());
                let identify = || {
                    if grid.repetitive {
                        Models::identify(base, catenary.clone())
                    } else {
                        Models::identify_step_response(base, catenary.clone())
                    }
                };
                match cache {
                    Some(c) => c.models(base, grid.repetitive, identify),
                    None => identify(),
                }
            },
            || {
                run_cases_with(
                    &free_list,
                    &catenary,
                    &Models::default(),
                    &tick,
                    true,
                    cache,
                )
            },
        );
        let models = models?;
        let (taking_rows, side) = rayon::join(
            || {
                let rows = run_cases_with(&taking_list, &catenary, &models, &tick, true, cache);
                (rows, Instant::now())
            },
            || {
                let _t = crate::timeline::span(|| "beside".into());
                beside(catenary.clone(), &models)
            },
        );
        runs_end = runs_end.max(taking_rows.1);
        Ok::<_, SimError>((models, free_rows, taking_rows.0, side))
    })?;
    let mut rows: Vec<Option<CaseResult>> = (0..list.len()).map(|_| None).collect();
    for (i, r) in free.into_iter().zip(free_rows) {
        rows[i] = Some(r);
    }
    for (i, r) in taking.into_iter().zip(taking_rows) {
        rows[i] = Some(r);
    }
    let results: Vec<CaseResult> = rows.into_iter().flatten().collect();
    let mut study = finish_study(base, grid, catenary, models, results)?;
    study.catenary_wall_s = catenary_wall_s;
    study.runs_wall_s = (runs_end - t1).as_secs_f64();
    Ok((study, side))
}

/// Runs the study on `base` over `grid` on a catenary already built for `base` (its line and
/// numerics) and the plant models already identified for it, on the current rayon pool (call it
/// inside [`Grid::install`]): every case of [`cases`] and the zero-gain verification, results in
/// case order. `catenary_wall_s` of the result is 0 and `runs_wall_s` the time of the runs.
pub fn run_study_on(
    base: &Scenario,
    grid: &StudyGrid,
    catenary: Arc<Catenary>,
    models: Models,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Study, SimError> {
    base.validate()?;
    let mut list = cases(base, grid);
    list.push(zero_gain_case(base, list.len()));
    let t1 = Instant::now();
    let results = run_cases(&list, &catenary, &models, progress, true);
    let mut study = finish_study(base, grid, catenary, models, results)?;
    study.runs_wall_s = t1.elapsed().as_secs_f64();
    Ok(study)
}

/// The study of the rows of every case of [`cases`] and the zero-gain verification (last), in
/// case order: the verification set apart, the changes against the baseline, the DMC step
/// responses for the figure. `catenary_wall_s` and `runs_wall_s` are 0.
fn finish_study(
    base: &Scenario,
    grid: &StudyGrid,
    catenary: Arc<Catenary>,
    models: Models,
    mut results: Vec<CaseResult>,
) -> Result<Study, SimError> {
    let model = models
        .step_response
        .clone()
        .ok_or_else(|| SimError::field("study", "no step response", "identified"))?;
    let verification = results
        .pop()
        .ok_or_else(|| SimError::field("study", "no verification run", "run"))?;
    crate::case::finalize(&mut results);
    let mut step_responses = Vec::new();
    for (label, d) in [("no delay", 0.0), ("20 ms + 20 ms", HEADLINE_DELAY_MS)] {
        let (ts, ta) = DelayMode::Both.delays_ms(d);
        let mut s = base.clone();
        s.control.controller = ControllerKind::DmcFuzzyPid;
        s.control.sensor_delay_ms = ts;
        s.control.actuator_delay_ms = ta;
        s.validate()?;
        let sr = model.with_delay(s.sensor_delay_samples() + s.actuator_delay_samples());
        step_responses.push((label.to_string(), d, d, sr));
    }
    Ok(Study {
        base: base.clone(),
        delays_ms: positive_unique(&grid.delays_ms),
        repetitive_delays_ms: positive_unique(&grid.repetitive_delays_ms),
        results,
        verification,
        step_responses,
        modes: catenary.modes(),
        catenary,
        models,
        catenary_wall_s: 0.0,
        runs_wall_s: 0.0,
    })
}

/// The run of a case whose run depends on its delays only through their sum:
/// `Some((its scenario without its delays, τs + τa in samples))` for a case of a controller that is
/// time-invariant, reads only the error and is at rest under a zero error (PID, the two fuzzy
/// PIDs, DMC-Fuzzy-PID with its identified model and the default wiring), on one pantograph,
/// with the static delay-line start; `None` for every other case.
///
/// Why the split does not matter for these: the sensor chain is filter → noise → error →
/// sensor delay line, so with τs = d the controller sees the undelayed loop's error sequence
/// shifted by d samples behind d samples of the line's static fill, an error of exactly 0. A
/// controller at rest (zero states) fed zeros outputs +0.0 and stays at rest (the PID core's
/// `0.0 − v`, the fuzzy gains multiplying zero states, DMC's zero predictions), so its outputs
/// are the undelayed controller's delayed by d samples, with +0.0 before: exactly what an
/// actuator delay line of d samples (filled with torque 0) gives. The torque after the delay
/// lines, and so the whole run (force, position, torque, statistics, verdict, failure time), is
/// the same sequence of the same operations for every split of the same sum; only what the
/// controller saw (a full trace's controller-input column) differs, so a case that records its
/// full trace is always run itself.
pub fn loop_delay_key(case: &Case) -> Option<(Scenario, usize)> {
    use crate::scenario::{DelayStart, DmcFuzzyWiring};
    use ControllerKind as K;
    let s = case.scenario.as_ref().ok()?;
    let shift_invariant = match case.controller {
        K::Pid | K::FuzzyPid | K::ImprovedFuzzyPid => true,
        K::DmcFuzzyPid => {
            s.control.dmc.step_response_csv.is_empty()
                && s.control.dmc.wiring == DmcFuzzyWiring::PredictedError
        }
        _ => false,
    };
    (shift_invariant
        && s.control.controller == case.controller
        && s.train.pantographs.len() <= 1
        && s.train.pantographs.iter().all(|e| e.controller.is_none())
        && s.control.delay_start.unwrap_or_default() == DelayStart::Static)
        .then(|| {
            let mut k = s.clone();
            k.control.sensor_delay_ms = 0.0;
            k.control.actuator_delay_ms = 0.0;
            (k, s.sensor_delay_samples() + s.actuator_delay_samples())
        })
}

/// For each case of `list`, the case whose run gives its row: itself, or with `share` an
/// earlier-run case of the same [`loop_delay_key`] (preferring one that records its full trace
/// and is run anyway). A case that records its full trace always owns its run.
pub fn run_owners(list: &[Case], share: bool) -> Vec<usize> {
    let keys: Vec<Option<(Scenario, usize)>> = list
        .iter()
        .map(|c| if share { loop_delay_key(c) } else { None })
        .collect();
    (0..list.len())
        .map(|i| {
            let Some(k) = &keys[i] else { return i };
            if list[i].recording == Recording::Full {
                return i;
            }
            let same = |j: &usize| keys[*j].as_ref() == Some(k);
            (0..list.len())
                .filter(same)
                .find(|&j| list[j].recording == Recording::Full)
                .or_else(|| (0..list.len()).find(same))
                .unwrap_or(i)
        })
        .collect()
}

/// The row of `case` from the row of the case that owns the same run ([`run_owners`]): its own
/// case, controller and delays, the owner's statistics, verdict and reason, no trace, and no
/// time loop of its own (`wall_s` 0).
fn shared_row(case: &Case, owner: &CaseResult) -> CaseResult {
    CaseResult {
        mean_n: owner.mean_n,
        std_n: owner.std_n,
        std_raw_n: owner.std_raw_n,
        change_pct: owner.change_pct,
        contact_loss_pct: owner.contact_loss_pct,
        max_n: owner.max_n,
        min_n: owner.min_n,
        torque_rms_nm: owner.torque_rms_nm,
        growth_ratio: owner.growth_ratio,
        learning_best_std_n: owner.learning_best_std_n,
        pantographs: owner.pantographs.clone(),
        ..CaseResult::failed(case, owner.verdict, owner.reason.clone())
    }
}

/// Runs the cases of `list` on the current pool and returns one row per case, in case order.
/// With `share`, a case whose run another case makes ([`run_owners`]) is not run again: its
/// row is that run's ([`shared_row`]), the same to the bit as its own run would give. The
/// cases that take longest (the trip learner's, which learn over trips first) start first.
pub fn run_cases(
    list: &[Case],
    catenary: &Arc<Catenary>,
    models: &Models,
    progress: &(dyn Fn(usize, usize) + Sync),
    share: bool,
) -> Vec<CaseResult> {
    run_cases_with(list, catenary, models, progress, share, None)
}

/// The run of one case: [`run::attempt`], for a trip-learning case through `cache` (its
/// learned maps read from it when it holds them, written to it after the learning when not).
fn attempt_case(
    s: &Scenario,
    case: &Case,
    catenary: &Arc<Catenary>,
    models: &Models,
    cache: Option<&DiskCache>,
) -> Result<run::RunOutput, SimError> {
    let learns = s.control.controller == ControllerKind::Repetitive
        && s.control.ilc.learning == crate::scenario::RepetitiveLearning::Trips
        && s.control.ilc.maps_csv.is_empty()
        && models.line_maps.is_none();
    let (Some(cache), Some(response), true) = (cache, &models.frequency_response, learns) else {
        return run::attempt(s, catenary.clone(), case.recording, models);
    };
    if let Some(l) = cache.learned_maps(s, response) {
        let with_maps = Models {
            line_maps: Some(Arc::new(l)),
            ..models.clone()
        };
        return run::attempt(s, catenary.clone(), case.recording, &with_maps);
    }
    let out = run::attempt(s, catenary.clone(), case.recording, models)?;
    if let Some(l) = &out.learned {
        cache.put_learned_maps(s, response, l);
    }
    Ok(out)
}

/// [`run_cases`], the trip learner's cases through `cache` ([`attempt_case`]).
fn run_cases_with(
    list: &[Case],
    catenary: &Arc<Catenary>,
    models: &Models,
    progress: &(dyn Fn(usize, usize) + Sync),
    share: bool,
    cache: Option<&DiskCache>,
) -> Vec<CaseResult> {
    let owners = run_owners(list, share);
    let mut order: Vec<usize> = (0..list.len()).filter(|&i| owners[i] == i).collect();
    // Longest first: the learning controller's cases, then the rest in list order.
    order.sort_by_key(|&i| list[i].controller != ControllerKind::Repetitive);
    let ran: Vec<CaseResult> = Grid::current()
        .run(&order, &Progress(progress), |_, &i| {
            let case = &list[i];
            let _t =
                crate::timeline::span(|| format!("case {} {}", case.controller.name(), case.index));
            match &case.scenario {
                Err(e) => CaseResult::failed(case, Verdict::Invalid, e.clone()),
                Ok(s) => match attempt_case(s, case, catenary, models, cache) {
                    Ok(out) => CaseResult::from_run(case, out),
                    Err(e) => CaseResult::failed(case, Verdict::Invalid, e.to_string()),
                },
            }
        })
        .into_iter()
        .flatten()
        .collect();
    let mut rows: Vec<Option<CaseResult>> = (0..list.len()).map(|_| None).collect();
    for (i, r) in order.into_iter().zip(ran) {
        rows[i] = Some(r);
    }
    let shared: Vec<(usize, CaseResult)> = (0..list.len())
        .filter(|&i| owners[i] != i)
        .filter_map(|i| {
            rows[owners[i]]
                .as_ref()
                .map(|o| (i, shared_row(&list[i], o)))
        })
        .collect();
    for (i, r) in shared {
        rows[i] = Some(r);
    }
    rows.into_iter().flatten().collect()
}

/// The run a case of a shared study needs: the case's scenario with the `[stats]` of `stats`
/// (the statistics are taken again from the recorded run) and the delay-line start written out,
/// except that without a sensor delay the start is dropped: `control.delay_start` enters a run
/// only as the fill of the sensor delay line ([`run::loop_config`]), and a line of zero samples
/// holds nothing (`DelayLine::push` returns its input), so the zero and static starts are then
/// the same run, bit for bit.
pub fn run_key(s: &Scenario, stats: &crate::scenario::StatsConfig) -> Scenario {
    let mut r = s.clone();
    r.stats = stats.clone();
    r.control.delay_start = if s.sensor_delay_samples() == 0 {
        None
    } else {
        Some(s.control.delay_start.unwrap_or_default())
    };
    r
}

/// A run made for a case of a shared study: its key ([`run_key`] and the model set's index), the
/// study that owns it, the run or why it failed.
type MadeRun = ((Scenario, usize), usize, Result<run::RunOutput, String>);

/// As [`run_study_on`], for the study on `base` and on each scenario of `windows` at once:
/// each of `windows` is `base` with other `[stats]` values (another window) and possibly
/// another `control.delay_start`. A case shares the run of an earlier study whose case has the
/// same [`run_key`] (the same run but for the statistics window, or for a delay-line start that
/// cannot matter because there is no sensor delay); only the statistics and verdicts are
/// computed again ([`run::rewindow`]) when the window differs, so each study equals the one
/// [`run_study_on`] gives for it, σ and verdicts to the bit. Every case records only what the
/// statistics need (no figure traces): for searches that draw no figure. The first study is
/// `base`'s, then one per entry of `windows`. For a re-windowed row the torque and
/// support-uplift figures are NaN (they belong to the window of the run's owner).
pub fn run_study_windows(
    base: &Scenario,
    windows: &[Scenario],
    grid: &StudyGrid,
    catenary: Arc<Catenary>,
    models: Models,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Vec<Study>, SimError> {
    let all = vec![models; windows.len() + 1];
    run_study_variants(base, windows, grid, catenary, &all, progress)
}

/// As [`run_study_windows`], with the models of each study (`models[0]` for `base`, then one
/// per entry of `windows`): the DMC step response is identified in a scenario's own statistics
/// window, so another window may have another model. A case of a controller that takes a
/// model (the DMC controllers, the repetitive one) shares a run only between studies whose
/// models are equal; PID, the fuzzy PIDs and the uncontrolled run take none.
pub fn run_study_variants(
    base: &Scenario,
    windows: &[Scenario],
    grid: &StudyGrid,
    catenary: Arc<Catenary>,
    models: &[Models],
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Vec<Study>, SimError> {
    if models.len() != windows.len() + 1 {
        return Err(SimError::field(
            "study windows",
            format!("{} models for {} studies", models.len(), windows.len() + 1),
            "one model set per study",
        ));
    }
    // The first study with the same models as each.
    let model_id: Vec<usize> = (0..models.len())
        .map(|k| (0..=k).find(|&j| models[j] == models[k]).unwrap_or(k))
        .collect();
    base.validate()?;
    for w in windows {
        w.validate()?;
        let mut same = w.clone();
        same.stats = base.stats.clone();
        same.control.delay_start = base.control.delay_start;
        if same != *base {
            return Err(SimError::field(
                "study windows",
                "a scenario that differs from the base outside [stats] and control.delay_start",
                "the base scenario with other [stats] values or another delay-line start",
            ));
        }
    }
    let t1 = Instant::now();
    let minimal = |mut v: Vec<Case>| {
        for c in &mut v {
            c.recording = Recording::Minimal;
        }
        v
    };
    let lists: Vec<Vec<Case>> = std::iter::once(base)
        .chain(windows.iter())
        .map(|b| {
            let mut l = cases(b, grid);
            l.push(zero_gain_case(b, l.len()));
            minimal(l)
        })
        .collect();
    // One plant per window's scenario for the reference runs of the verdicts (the plant does
    // not depend on the controller, the delays or the delay-line start).
    let plants: Vec<pcs_model::plant::Plant> = windows
        .iter()
        .map(|w| build::plant(w, catenary.clone()))
        .collect::<Result<_, _>>()?;
    let rows: Vec<Vec<CaseResult>> = Grid::current()
        .run(&lists[0], &Progress(progress), |i, _| {
            // The runs made for this case: the run key, the study that owns the run, the run.
            let mut made: Vec<MadeRun> = Vec::new();
            let mut v = Vec::with_capacity(lists.len());
            for (k, l) in lists.iter().enumerate() {
                let case = &l[i];
                let s = match &case.scenario {
                    Err(e) => {
                        v.push(CaseResult::failed(case, Verdict::Invalid, e.clone()));
                        continue;
                    }
                    Ok(s) => s,
                };
                use ControllerKind as K;
                let takes_model = !matches!(
                    s.control.controller,
                    K::None | K::Pid | K::FuzzyPid | K::ImprovedFuzzyPid
                );
                let key = (
                    run_key(s, &base.stats),
                    if takes_model { model_id[k] } else { 0 },
                );
                let m = match made.iter().position(|(kk, _, _)| *kk == key) {
                    Some(m) => m,
                    None => {
                        let out = run::attempt(s, catenary.clone(), case.recording, &models[k])
                            .map_err(|e| e.to_string());
                        made.push((key, k, out));
                        made.len() - 1
                    }
                };
                let (_, owner, out) = &made[m];
                let row = match out {
                    Err(e) => CaseResult::failed(case, Verdict::Invalid, e.clone()),
                    Ok(out) => {
                        let owner_stats = match &lists[*owner][i].scenario {
                            Ok(so) => &so.stats,
                            Err(_) => &base.stats,
                        };
                        if *owner == k || s.stats == *owner_stats || out.failure.is_some() {
                            // The same run and window, or a stopped run (it stops in every
                            // window).
                            CaseResult::from_run(case, out.clone())
                        } else {
                            match run::rewindow(out, s, &plants[k - 1]) {
                                Ok((stats, assessment)) => {
                                    let mut o = out.clone();
                                    o.stats = stats;
                                    o.assessment = assessment;
                                    o.torque_rms_nm = f64::NAN;
                                    o.torque_max_nm = f64::NAN;
                                    o.max_support_uplift_mm = f64::NAN;
                                    CaseResult::from_run(case, o)
                                }
                                Err(e) => CaseResult::failed(case, Verdict::Invalid, e.to_string()),
                            }
                        }
                    }
                };
                v.push(row);
            }
            v
        })
        .into_iter()
        .flatten()
        .collect();
    let runs_wall_s = t1.elapsed().as_secs_f64();
    let mut studies = Vec::with_capacity(lists.len());
    for k in 0..lists.len() {
        let b = if k == 0 { base } else { &windows[k - 1] };
        let mut results: Vec<CaseResult> = rows.iter().map(|r| r[k].clone()).collect();
        let verification = results
            .pop()
            .ok_or_else(|| SimError::field("study", "no verification run", "run"))?;
        crate::case::finalize(&mut results);
        studies.push(Study {
            base: b.clone(),
            delays_ms: positive_unique(&grid.delays_ms),
            repetitive_delays_ms: positive_unique(&grid.repetitive_delays_ms),
            results,
            verification,
            step_responses: Vec::new(),
            modes: catenary.modes(),
            catenary: catenary.clone(),
            models: models[k].clone(),
            catenary_wall_s: 0.0,
            runs_wall_s,
        });
    }
    Ok(studies)
}

/// One of the paper's claims, evaluated.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Claim {
    /// Fixed id, `C1` … `C10`.
    pub id: String,
    /// The claim in words.
    pub claim: String,
    /// What the paper reports.
    pub paper: String,
    /// What this study measured.
    pub measured: String,
    /// Whether the claim holds on this study by the criterion in `why`.
    pub holds: bool,
    /// The criterion, and the reason it holds or fails.
    pub why: String,
    /// The delay grid it was judged on: `full` (the paper's 0–30 ms in 5 ms steps), or
    /// `partial: …` naming the delays (then the verdict may differ from the full study's).
    pub grid: String,
}

/// Tolerance of C2's "non-decreasing": σ(next) ≥ (1 − 1 %)·σ(previous).
pub const C2_TOLERANCE: f64 = 0.01;
/// Band of C5, C7, C8 around the paper's change, percentage points.
pub const CHANGE_BAND_PP: f64 = 5.0;
/// Threshold of C1: PID without delay must change σ by at most this, %.
pub const C1_THRESHOLD_PCT: f64 = -10.0;
/// Relative difference above which C10 counts Tables 2 and 3 as different.
pub const C10_RELATIVE: f64 = 1e-9;

fn fmt_sigma(s: Sigma) -> String {
    match s {
        Sigma::Value(v) => format!("{v:.3} N"),
        Sigma::NotOk(v) => v.name().into(),
        Sigma::Missing => "not run".into(),
    }
}

fn change(s: Sigma, s0: Option<f64>) -> Option<f64> {
    match (s.value(), s0) {
        (Some(v), Some(z)) => Some(100.0 * (v - z) / z),
        _ => None,
    }
}

fn fmt_change(c: Option<f64>, s: Sigma) -> String {
    match c {
        Some(c) => format!("{c:+.2} %"),
        None => fmt_sigma(s),
    }
}

/// Whether `delays_ms` hold every delay of the paper's grid ([`FULL_DELAYS_MS`]).
pub fn is_full_grid(delays_ms: &[f64]) -> bool {
    FULL_DELAYS_MS.iter().all(|d| delays_ms.contains(d))
}

/// Evaluates the claims C1–C10 from σ at the grid points. `sigma(controller, mode, delay_ms)`
/// gives σ (the uncontrolled σ at `(None, None, 0)`), a value only for a run whose verdict is
/// `ok`; `delays_ms` are the delays of the grid, 0 included (a grid without every delay of
/// [`FULL_DELAYS_MS`] is marked `partial` in each claim). The criteria (also in each claim's
/// `why` and in `docs/reproduce.md`); "not ok" is a run whose verdict is not `ok`:
///
/// - C1: PID without delay changes σ by ≤ −10 %.
/// - C2: for PID, in each mode, σ is non-decreasing with the delay (each σ ≥ 99 % of the
///   previous one; a run that is not ok counts as σ = ∞) and σ(largest delay) > σ(0).
/// - C3: σ_both(d) > max(σ_sensor(d), σ_actuator(d)) for every d > 0 of the grid (∞ > ∞ is
///   false: if both are not ok nothing shows "worse").
/// - C4: PID reduces σ at 0 ms (R0 = σ_none − σ_pid(0) > 0), and in both single-delay modes at
///   every grid delay ≥ 15 ms at least half of R0 is lost: σ_pid(d) ≥ σ_pid(0) + R0/2.
/// - C5, C7, C8: the measured change at 20 + 20 ms is within ±5 percentage points of the paper's
///   +18.42 %, +1.84 %, −29.49 % (a run that is not ok does not hold).
/// - C6: σ_improved(0) < σ_pid(0) and σ_improved(0) < σ_fuzzy(0).
/// - C9: every controller changes σ by < 0 at 10 ms in every mode.
/// - C10: Tables 2 and 3 differ somewhere: different verdicts, or a relative difference of σ
///   above 1e-9 between two ok runs.
pub fn evaluate_claims(
    sigma: &dyn Fn(ControllerKind, DelayMode, f64) -> Sigma,
    delays_ms: &[f64],
) -> Vec<Claim> {
    use ControllerKind as K;
    use DelayMode as M;
    let n0 = sigma(K::None, M::None, 0.0);
    let s0 = n0.value();
    let pos: Vec<f64> = delays_ms.iter().copied().filter(|&d| d > 0.0).collect();
    let h = HEADLINE_DELAY_MS;
    let (grid, grid_note) = if is_full_grid(delays_ms) {
        ("full".to_string(), String::new())
    } else {
        let list = delays_ms
            .iter()
            .map(|d| format!("{d}"))
            .collect::<Vec<_>>()
            .join(", ");
        (
            format!("partial: {list} ms"),
            format!(" Judged on a partial delay grid ({list} ms): the verdict may differ from the full study."),
        )
    };
    let claim =
        |id: &str, text: &str, paper: &str, measured: String, holds: bool, why: String| Claim {
            id: id.into(),
            claim: text.into(),
            paper: paper.into(),
            measured,
            holds,
            why: why + &grid_note,
            grid: grid.clone(),
        };
    let mut out = Vec::with_capacity(10);

    // C1
    let p0 = sigma(K::Pid, M::None, 0.0);
    let c1 = change(p0, s0);
    out.push(claim(
        "C1",
        "PID without delay reduces the standard deviation of the contact force clearly (Fig. 3).",
        "Fig. 3: \"the contact force of the PCS is significantly reduced by the PID controller\" (no number given)",
        format!(
            "σ uncontrolled {}, PID {}{}",
            fmt_sigma(n0),
            fmt_sigma(p0),
            c1.map(|c| format!(" (change {c:+.2} %)")).unwrap_or_default()
        ),
        c1.is_some_and(|c| c <= C1_THRESHOLD_PCT),
        format!("Holds if PID at 0 ms changes σ by ≤ {C1_THRESHOLD_PCT} %. {}",
            match c1 {
                Some(c) if c <= C1_THRESHOLD_PCT => format!("It changes it by {c:+.2} %."),
                Some(c) => format!("It changes it by {c:+.2} %, so the claim fails on this plant."),
                None if p0.is_not_ok() => format!("The PID run's verdict is `{}`, so it has no σ that could show a reduction: the claim fails on this plant.", fmt_sigma(p0)),
                None if n0.is_not_ok() => format!("The uncontrolled run's verdict is `{}`: there is no reference σ.", fmt_sigma(n0)),
                None => "A run is missing.".into(),
            }),
    ));

    // C2
    let mut c2_ok = !pos.is_empty();
    let mut c2_notes = Vec::new();
    let mut c2_meas = Vec::new();
    let mut all: Vec<f64> = vec![0.0];
    all.extend(&pos);
    for m in M::MODES {
        let seq: Vec<Sigma> = all.iter().map(|&d| sigma(K::Pid, m, d)).collect();
        c2_meas.push(format!(
            "{}: {}",
            m.name(),
            seq.iter()
                .map(|s| match s {
                    Sigma::Value(v) => format!("{v:.2}"),
                    Sigma::NotOk(v) => v.name().into(),
                    Sigma::Missing => "–".into(),
                })
                .collect::<Vec<_>>()
                .join(", ")
        ));
        let ord: Option<Vec<f64>> = seq.iter().map(|s| s.ordered()).collect();
        match ord {
            None => {
                c2_ok = false;
                c2_notes.push(format!("{}: a point is missing", m.name()));
            }
            Some(v) => {
                for i in 1..v.len() {
                    if v[i] < (1.0 - C2_TOLERANCE) * v[i - 1] {
                        c2_ok = false;
                        c2_notes.push(format!(
                            "{}: σ falls from {} at {} ms to {} at {} ms",
                            m.name(),
                            fmt_sigma(seq[i - 1]),
                            all[i - 1],
                            fmt_sigma(seq[i]),
                            all[i]
                        ));
                    }
                }
                let last = *v.last().unwrap_or(&f64::NAN);
                if seq[0].is_not_ok() {
                    c2_ok = false;
                    c2_notes.push(format!(
                        "{}: PID at 0 ms is {}, so there is no σ for the delays to raise",
                        m.name(),
                        fmt_sigma(seq[0])
                    ));
                } else if !(last > v[0]) {
                    c2_ok = false;
                    c2_notes.push(format!(
                        "{}: σ at the largest delay is not above σ at 0 ms",
                        m.name()
                    ));
                }
            }
        }
    }
    out.push(claim(
        "C2",
        "For PID, σ grows with the delay (Figs. 5–8).",
        "Fig. 8: σ rises with the delay from 5 to 30 ms in each mode",
        format!("PID σ (N) at {} ms: {}", all.iter().map(|d| format!("{d}")).collect::<Vec<_>>().join(", "), c2_meas.join("; ")),
        c2_ok,
        format!(
            "Holds if, in each mode, PID's σ is non-decreasing with the delay (each ≥ {} % of the previous; a run whose verdict is not ok counts as σ = ∞, the 0 ms run must be ok) and σ at the largest delay exceeds σ at 0 ms. {}",
            100.0 * (1.0 - C2_TOLERANCE),
            if c2_ok { "It is.".to_string() } else { c2_notes.join("; ") + "." }
        ),
    ));

    // C3
    let mut c3_ok = !pos.is_empty();
    let mut c3_notes = Vec::new();
    for &d in &pos {
        let (ss, sa, sb) = (
            sigma(K::Pid, M::Sensor, d),
            sigma(K::Pid, M::Actuator, d),
            sigma(K::Pid, M::Both, d),
        );
        match (ss.ordered(), sa.ordered(), sb.ordered()) {
            (Some(a), Some(b), Some(c)) if c > a.max(b) => {}
            _ => {
                c3_ok = false;
                c3_notes.push(format!(
                    "{d} ms: both {} vs sensor {}, actuator {}",
                    fmt_sigma(sb),
                    fmt_sigma(ss),
                    fmt_sigma(sa)
                ));
            }
        }
    }
    out.push(claim(
        "C3",
        "Sensor and actuator delay together are worse than either alone (conclusion 1).",
        "Conclusion (1); Figs. 5–8",
        pos.iter().map(|&d| format!("{d} ms: sensor {}, actuator {}, both {}", fmt_sigma(sigma(K::Pid, M::Sensor, d)), fmt_sigma(sigma(K::Pid, M::Actuator, d)), fmt_sigma(sigma(K::Pid, M::Both, d)))).collect::<Vec<_>>().join("; "),
        c3_ok,
        format!(
            "Holds if for PID σ_both(d) > max(σ_sensor(d), σ_actuator(d)) at every delay d > 0 (a run that is not ok = ∞; two such runs are not \"worse\" than each other). {}",
            if c3_ok { "It is.".to_string() } else { format!("Fails at {}.", c3_notes.join("; ")) }
        ),
    ));

    // C4
    let r0 = match (s0, p0.value()) {
        (Some(a), Some(b)) => Some(a - b),
        _ => None,
    };
    let late: Vec<f64> = pos.iter().copied().filter(|&d| d >= 15.0).collect();
    let mut c4_ok = r0.is_some_and(|r| r > 0.0) && !late.is_empty();
    let mut c4_notes = Vec::new();
    if let (Some(r), Some(p)) = (r0, p0.value()) {
        for m in [M::Sensor, M::Actuator] {
            for &d in &late {
                let s = sigma(K::Pid, m, d);
                match s.ordered() {
                    Some(v) if v >= p + r / 2.0 => {}
                    _ => {
                        c4_ok = false;
                        c4_notes.push(format!("{} {d} ms: {}", m.name(), fmt_sigma(s)));
                    }
                }
            }
        }
    }
    out.push(claim(
        "C4",
        "Beyond 10 ms a single (sensor or actuator) delay degrades PID significantly.",
        "§3.3: \"the control performance will be significantly reduced if the delay time exceeds 10 ms\"",
        format!(
            "PID reduction at 0 ms R0 = {}; PID σ at ≥ 15 ms: {}",
            r0.map_or("n/a".into(), |r| format!("{r:.3} N")),
            [M::Sensor, M::Actuator].iter().map(|&m| format!("{}: {}", m.name(), late.iter().map(|&d| fmt_sigma(sigma(K::Pid, m, d))).collect::<Vec<_>>().join(", "))).collect::<Vec<_>>().join("; ")
        ),
        c4_ok,
        format!(
            "Holds if PID reduces σ at 0 ms (R0 = σ_none − σ_pid(0) > 0) and, in both single-delay modes at every delay ≥ 15 ms, at least half of R0 is lost (σ_pid(d) ≥ σ_pid(0) + R0/2; a run that is not ok counts as lost). {}",
            match r0 {
                Some(r) if r <= 0.0 => format!("PID does not reduce σ at 0 ms (R0 = {r:.3} N), so there is no reduction to lose: the claim's premise fails on this plant."),
                None => format!("The 0 ms runs have no σ (uncontrolled {}, PID {}).", fmt_sigma(n0), fmt_sigma(p0)),
                _ if c4_ok => "It is.".into(),
                _ => format!("Less than half is lost at: {}.", c4_notes.join("; ")),
            }
        ),
    ));

    // C5, C7, C8
    let banded = |id: &str, k: K, name: &str, paper_pct: f64, fig: &str| {
        let s = sigma(k, M::Both, h);
        let c = change(s, s0);
        let holds = c.is_some_and(|c| (c - paper_pct).abs() <= CHANGE_BAND_PP);
        claim(
            id,
            &format!("At {h} ms sensor + {h} ms actuator delay {name} changes σ by {paper_pct:+.2} %."),
            &format!("{fig}: {paper_pct:+.2} %"),
            match c {
                Some(c) => format!("σ {} against {} uncontrolled: change {c:+.2} %", fmt_sigma(s), fmt_sigma(n0)),
                None => format!("{} {} (no σ); uncontrolled {}", k.label(), fmt_sigma(s), fmt_sigma(n0)),
            },
            holds,
            format!(
                "Holds if the measured change is within ±{CHANGE_BAND_PP} percentage points of {paper_pct:+.2} % (a run whose verdict is not ok does not hold). {}",
                match c {
                    Some(c) if holds => format!("{c:+.2} % is {:.2} pp away.", (c - paper_pct).abs()),
                    Some(c) => format!("{c:+.2} % is {:.2} pp away.", (c - paper_pct).abs()),
                    None if s.is_not_ok() => format!("The run's verdict is `{}`: it has no σ to compare.", fmt_sigma(s)),
                    None => "The run is missing.".into(),
                }
            ),
        )
    };
    out.push(banded("C5", K::Pid, "PID", 18.42, "§4.3, Fig. 14, Table 4"));

    // C6
    let (pi, fz, im) = (
        p0,
        sigma(K::FuzzyPid, M::None, 0.0),
        sigma(K::ImprovedFuzzyPid, M::None, 0.0),
    );
    let c6 = match (pi.value(), fz.value(), im.value()) {
        (Some(a), Some(b), Some(c)) => c < a && c < b,
        _ => false,
    };
    out.push(claim(
        "C6",
        "Without delay the improved fuzzy PID beats PID and the traditional fuzzy PID (Figs. 10–11).",
        "Figs. 10–11: improved fuzzy PID has the lowest σ of the three",
        format!("σ at 0 ms: PID {}, fuzzy PID {}, improved fuzzy PID {}", fmt_sigma(pi), fmt_sigma(fz), fmt_sigma(im)),
        c6,
        format!(
            "Holds if σ_improved(0) < σ_pid(0) and σ_improved(0) < σ_fuzzy(0). {}",
            if c6 { "It is." } else { "It is not." }
        ),
    ));
    out.push(banded(
        "C7",
        K::ImprovedFuzzyPid,
        "the improved fuzzy PID",
        1.84,
        "§4.3, Fig. 14, Table 4",
    ));
    out.push(banded(
        "C8",
        K::DmcFuzzyPid,
        "DMC-Fuzzy-PID",
        -29.49,
        "§4.3, Fig. 14, Table 4, conclusion 3",
    ));

    // C9
    let ctrl = [K::Pid, K::FuzzyPid, K::ImprovedFuzzyPid, K::DmcFuzzyPid];
    let mut c9_ok = pos.contains(&10.0);
    let mut c9_bad = Vec::new();
    let mut c9_meas = Vec::new();
    for k in ctrl {
        for m in M::MODES {
            let s = sigma(k, m, 10.0);
            let c = change(s, s0);
            c9_meas.push(format!("{} {}: {}", k.name(), m.name(), fmt_change(c, s)));
            if !c.is_some_and(|c| c < 0.0) {
                c9_ok = false;
                c9_bad.push(format!("{} {}", k.name(), m.name()));
            }
        }
    }
    out.push(claim(
        "C9",
        "At 10 ms every controller reduces σ in every delay mode.",
        "§4.3, Tables 2–4: \"the three controllers all reduce the standard deviation\" at 10 ms",
        c9_meas.join("; "),
        c9_ok,
        format!(
            "Holds if every controller (PID, fuzzy PID, improved fuzzy PID, DMC-Fuzzy-PID) changes σ by < 0 at 10 ms in the sensor, actuator and both modes (a run whose verdict is not ok does not reduce). {}",
            if c9_ok { "They all do.".to_string() } else if !pos.contains(&10.0) { "10 ms is not in the grid.".into() } else { format!("Not reduced: {}.", c9_bad.join(", ")) }
        ),
    ));

    // C10
    let mut worst = 0.0f64;
    let mut mismatch = Vec::new();
    let mut compared = 0usize;
    for k in ctrl {
        for &d in &pos {
            let (a, b) = (sigma(k, M::Sensor, d), sigma(k, M::Actuator, d));
            match (a, b) {
                (Sigma::Value(x), Sigma::Value(y)) => {
                    compared += 1;
                    let rel = (x - y).abs() / x.abs().max(y.abs()).max(f64::MIN_POSITIVE);
                    worst = worst.max(rel);
                    if rel > C10_RELATIVE {
                        mismatch.push(format!("{} {d} ms: {x:.6} vs {y:.6} N", k.name()));
                    }
                }
                (Sigma::NotOk(x), Sigma::NotOk(y)) if x == y => compared += 1,
                (Sigma::Missing, _) | (_, Sigma::Missing) => {}
                // Two runs that are not ok, with different verdicts, or one ok and one not.
                _ => mismatch.push(format!(
                    "{} {d} ms: {} vs {}",
                    k.name(),
                    fmt_sigma(a),
                    fmt_sigma(b)
                )),
            }
        }
    }
    let c10 = !mismatch.is_empty();
    out.push(claim(
        "C10",
        "The sensor delay and the actuator delay affect the control differently (Tables 2 and 3 differ).",
        "Tables 2 and 3 print different σ for the same delay",
        format!(
            "{compared} pairs compared; largest relative difference of σ {worst:.3e}; {} verdict or > {C10_RELATIVE:e} mismatches",
            mismatch.len()
        ),
        c10,
        format!(
            "Holds if Tables 2 and 3 differ anywhere by more than {C10_RELATIVE:e} relative (or in stability). {} Why they should not: each controller here is causal and time-invariant (it ignores time and position; the fuzzy scheduler is nonlinear but also time-invariant), and the plant sees only the applied torque sequence u = z^-a C z^-s e. A pure delay commutes with any time-invariant operator when the delay lines start in the state the operator would have produced (error 0, torque 0 at static equilibrium), so a delay of d samples in the sensor or in the actuator gives the same torque sequence, sample for sample, and so the same run. The paper's differing Tables 2 and 3 therefore imply something it does not describe (a time-varying controller, inconsistent initial delay-line contents, or different sampling of the two paths).",
            if c10 { format!("They differ: {}.", mismatch.join("; ")) } else { "They do not: the two tables are identical within this bound.".into() }
        ),
    ));
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use ControllerKind as K;
    use DelayMode as M;

    /// A synthetic grid where every paper claim holds (σ in N, hand-chosen).
    fn paper_like(c: K, m: M, d: f64) -> Sigma {
        let base = 10.0;
        if c == K::None {
            return Sigma::Value(base);
        }
        let at0 = match c {
            K::Pid => 8.0,
            K::FuzzyPid => 7.8,
            K::ImprovedFuzzyPid => 7.5,
            _ => 7.0,
        };
        if d == 0.0 || m == M::None {
            return Sigma::Value(at0);
        }
        let single = at0 + 0.15 * d; // at 10 ms: PID 9.5 < 10; at 15 ms: +2.25 ≥ R0/2 = 1
        let v = match m {
            M::Both => single + 0.04 * d,
            _ => single,
        };
        let v = match (c, m, d) {
            (K::Pid, M::Both, 20.0) => 11.842,
            (K::ImprovedFuzzyPid, M::Both, 20.0) => 10.184,
            (K::DmcFuzzyPid, M::Both, 20.0) => 7.051,
            (K::DmcFuzzyPid, _, _) => at0 - 0.01 * d,
            (_, M::Actuator, _) => v * 1.01,
            _ => v,
        };
        Sigma::Value(v)
    }

    fn holds(sig: &dyn Fn(K, M, f64) -> Sigma, delays: &[f64]) -> Vec<(String, bool)> {
        evaluate_claims(sig, delays)
            .into_iter()
            .map(|c| (c.id, c.holds))
            .collect()
    }

    #[test]
    fn every_claim_holds_on_a_paper_like_grid() {
        let h = holds(&paper_like, &FULL_DELAYS_MS);
        let ids: Vec<&str> = h.iter().map(|(i, _)| i.as_str()).collect();
        assert_eq!(
            ids,
            ["C1", "C2", "C3", "C4", "C5", "C6", "C7", "C8", "C9", "C10"]
        );
        for (id, ok) in &h {
            assert!(ok, "{id} should hold on the paper-like grid");
        }
    }

    #[test]
    fn identical_tables_fail_c10_and_flat_pid_fails_c1_c4() {
        // PID barely changes σ (−5 %: C1 needs ≤ −10 %) and no delay matters.
        let flat = |c: K, m: M, d: f64| match c {
            K::None => Sigma::Value(10.0),
            K::Pid => Sigma::Value(9.5),
            _ => paper_like(c, if m == M::Actuator { M::Sensor } else { m }, d),
        };
        let h: std::collections::BTreeMap<_, _> =
            holds(&flat, &FULL_DELAYS_MS).into_iter().collect();
        assert!(!h["C1"]);
        // Constant σ is non-decreasing, but σ(30) = σ(0): C2 fails on the strict end condition.
        assert!(!h["C2"]);
        assert!(!h["C3"]);
        assert!(!h["C4"]);
        assert!(!h["C5"]); // −5 % is 23.42 pp from +18.42 %
        assert!(!h["C10"]);
        assert!(h["C8"]);
    }

    #[test]
    fn unstable_runs_count_as_infinite_growth_but_never_as_a_matched_number() {
        let unstable_late = |c: K, m: M, d: f64| {
            if c != K::None && d >= 20.0 {
                Sigma::NotOk(Verdict::Diverged)
            } else {
                paper_like(c, m, d)
            }
        };
        let h: std::collections::BTreeMap<_, _> =
            holds(&unstable_late, &FULL_DELAYS_MS).into_iter().collect();
        assert!(h["C2"], "unstable at the end is growth");
        assert!(!h["C3"], "both and single unstable at 20 ms: not worse");
        assert!(h["C4"]);
        assert!(!h["C5"] && !h["C7"] && !h["C8"]);
        // Unstable in one table only is a difference.
        let one_sided = |c: K, m: M, d: f64| {
            if c == K::Pid && m == M::Sensor && d == 30.0 {
                Sigma::NotOk(Verdict::ContactLoss)
            } else {
                paper_like(c, if m == M::Actuator { M::Sensor } else { m }, d)
            }
        };
        let h: std::collections::BTreeMap<_, _> =
            holds(&one_sided, &FULL_DELAYS_MS).into_iter().collect();
        assert!(h["C10"]);
    }

    #[test]
    fn c2_tolerates_one_percent_dips_only() {
        let dip = |pct: f64| {
            move |c: K, m: M, d: f64| {
                if c == K::Pid && m == M::Sensor && d == 10.0 {
                    // 5 ms gives 8.75 N; 10 ms would be 9.5 N, replaced by a dip below 8.75.
                    Sigma::Value(8.75 * (1.0 - pct))
                } else {
                    paper_like(c, m, d)
                }
            }
        };
        let ok: std::collections::BTreeMap<_, _> =
            holds(&dip(0.009), &FULL_DELAYS_MS).into_iter().collect();
        assert!(ok["C2"]);
        let bad: std::collections::BTreeMap<_, _> =
            holds(&dip(0.011), &FULL_DELAYS_MS).into_iter().collect();
        assert!(!bad["C2"]);
    }

    #[test]
    fn c5_band_edges() {
        let at = |pct: f64| {
            move |c: K, m: M, d: f64| {
                if c == K::Pid && m == M::Both && d == 20.0 {
                    Sigma::Value(10.0 * (1.0 + pct / 100.0))
                } else {
                    paper_like(c, m, d)
                }
            }
        };
        let h = |p: f64| evaluate_claims(&at(p), &FULL_DELAYS_MS)[4].holds;
        assert!(h(18.42 + 4.99));
        assert!(h(18.42 - 4.99));
        assert!(!h(18.42 + 5.01));
        assert!(!h(18.42 - 5.01));
    }

    #[test]
    fn cases_cover_the_grid_once_with_full_traces_where_figures_need_them() {
        let base = base_scenario();
        let v = cases(&base, &StudyGrid::uniform(&QUICK_DELAYS_MS));
        // none once; 5 controllers × (1 + 3 modes × 3 delays).
        assert_eq!(v.len(), 1 + 5 * (1 + 9));
        assert!(v.iter().enumerate().all(|(i, c)| c.index == i));
        assert_eq!(v[0].controller, K::None);
        let full: Vec<_> = v
            .iter()
            .filter(|c| c.recording == Recording::Full)
            .collect();
        // none, pid 0, pid 10/20/30 × 3 modes, fuzzy 0, improved 0, dmc 0 (Fig. 15's
        // fallback), improved + dmc + repetitive at 20+20.
        assert_eq!(full.len(), 1 + 1 + 9 + 1 + 1 + 1 + 3);
        let c = v
            .iter()
            .find(|c| c.controller == K::Pid && c.delay_mode == M::Both && c.delay_ms() == 20.0)
            .unwrap();
        assert_eq!((c.sensor_delay_ms, c.actuator_delay_ms), (20.0, 20.0));
        let s = c.scenario.as_ref().unwrap();
        assert_eq!(s.sensor_delay_samples() + s.actuator_delay_samples(), 40);
        assert_eq!(s.pantograph.preset, PantographPreset::Multibody);
        let z = zero_gain_case(&base, 99);
        let zs = z.scenario.as_ref().unwrap();
        assert_eq!(
            (zs.control.kp, zs.control.ki, zs.control.kd),
            (0.0, 0.0, 0.0)
        );
    }

    #[test]
    fn the_quick_grid_keeps_the_paper_controllers_on_the_full_grid() {
        let base = base_scenario();
        let q = cases(&base, &StudyGrid::quick());
        let f = cases(&base, &StudyGrid::full());
        let paper = |v: &[Case]| -> Vec<(K, M, f64)> {
            v.iter()
                .filter(|c| c.controller != K::Repetitive)
                .map(|c| (c.controller, c.delay_mode, c.delay_ms()))
                .collect()
        };
        assert_eq!(paper(&q), paper(&f));
        let reps = |v: &[Case]| v.iter().filter(|c| c.controller == K::Repetitive).count();
        assert_eq!((reps(&q), reps(&f)), (10, 19));
        assert!(is_full_grid(&FULL_DELAYS_MS) && !is_full_grid(&QUICK_DELAYS_MS));
        // A partial grid says so in every claim.
        for c in evaluate_claims(&paper_like, &QUICK_DELAYS_MS) {
            assert!(c.grid.starts_with("partial"), "{}", c.grid);
            assert!(
                c.why.contains("may differ from the full study"),
                "{}",
                c.why
            );
        }
        for c in evaluate_claims(&paper_like, &FULL_DELAYS_MS) {
            assert_eq!(c.grid, "full");
        }
    }
}
