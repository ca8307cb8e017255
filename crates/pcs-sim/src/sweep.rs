//! Sweeps: controllers × delay mode × delay over one base scenario, run in parallel,
//! deterministic whatever the thread count, shardable and resumable.
//!
//! A [`SweepSpec`] (TOML, `deny_unknown_fields`) lists the controllers, the delay modes and the
//! delays; [`cases`] expands it over a base [`Scenario`] into a fixed list of [`Case`]s:
//!
//! 1. case 0: the uncontrolled baseline (`controller = none`, no delay), always, once;
//! 2. then, for each controller in the spec's order (a `none` in the list is the baseline and is
//!    not repeated): its zero-delay case once (if `0` is among the delays), then for each mode in
//!    the spec's order, for each non-zero delay in the spec's order, one case.
//!
//! [`run_cases`] runs them on the grid runner ([`crate::grid`], a pool of its own), building
//! each distinct catenary once (cases whose [`build::catenary_params`] are equal share one), and
//! returns one [`CaseResult`] per case in case order, so the rows do not depend on the thread count or on scheduling. Every row has
//! the run's verdict ([`crate::verdict`]); a case that fails validation is `invalid`, one that
//! stops early `diverged`, both with NaN statistics and the reason in `reason`; nothing panics.
//! `change_pct` is the change of σ against the baseline (case 0) of the same plant, filled in by
//! [`finalize`].
//!
//! Sharding and resuming are the grid's ([`run_on`] with [`shard_grid`]): shard K/N runs the
//! cases whose index i has i mod N = K − 1, and the baseline (case 0) in every shard, so each
//! shard's rows are complete on their own; [`merge`]
//! drops the duplicate baselines (they must be identical) and restores case order.
//!
//! The row format is the one of every `results.csv` ([`crate::case`]): a row read back is
//! bit-identical to the row written, so resumed and merged sweeps reproduce the unsharded
//! `results.csv` byte for byte.
//! File handling (case files, resume, progress bar) is in the `pcsim sweep` command; the user
//! guide is `docs/sweeps.md`.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;
use std::sync::Arc;

use pcs_model::catenary::{Catenary, CatenaryParams};
use serde::{Deserialize, Serialize};

use crate::build;
use crate::grid::{Grid, JobObserver, Progress};
use crate::run;
use crate::scenario::{parse_set, ControllerKind, Scenario};
use crate::verdict::Verdict;

pub use crate::case::{
    finalize, format_value, Case, CaseResult, DelayMode, CHANGE_PCT_COLUMN, HEADER,
};

/// The default delays of a sweep, ms (0, 5, …, 30 ms).
pub const DEFAULT_DELAYS_MS: [f64; 7] = [0.0, 5.0, 10.0, 15.0, 20.0, 25.0, 30.0];

/// Largest delay a spec may list, ms. Each millisecond is a delay-line slot per sample; a
/// second of delay is already far beyond any useful loop.
pub const MAX_DELAY_MS: f64 = 1000.0;

/// Errors of reading a sweep spec, reading result rows and merging shards.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SweepError {
    /// The spec is not valid TOML, has an unknown key or a value of the wrong type.
    #[error("invalid sweep spec: {message}")]
    Spec {
        /// What is wrong, with the key and, for file input, the position.
        message: String,
    },
    /// A spec value is out of range.
    #[error("sweep spec field `{field}` = {value} is out of range: {range}")]
    Field {
        /// The key as the user writes it, e.g. `delays_ms[2]`.
        field: String,
        /// The offending value, formatted.
        value: String,
        /// The valid range in words.
        range: String,
    },
    /// A file could not be read.
    #[error("cannot read `{path}`: {message}")]
    Io {
        /// The path as given.
        path: String,
        /// The operating system's message.
        message: String,
    },
    /// A result row is malformed.
    #[error("bad sweep result row: {message}")]
    Row {
        /// What is wrong, naming the column.
        message: String,
    },
    /// Shards do not fit together.
    #[error("cannot merge sweep shards: {message}")]
    Merge {
        /// What is wrong.
        message: String,
    },
}

impl SweepError {
    fn field(field: impl Into<String>, value: impl std::fmt::Display, range: &str) -> Self {
        SweepError::Field {
            field: field.into(),
            value: value.to_string(),
            range: range.to_string(),
        }
    }
}

/// What a sweep runs (`--spec FILE`). Every key is optional.
///
/// ```toml
/// controllers = ["pid", "dmc-fuzzy-pid"]
/// modes = ["sensor", "actuator", "both"]
/// delays_ms = [0, 10, 20]
/// set = ["train.speed_kmh=250"]
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SweepSpec {
    /// Controllers, in row order (default: none, pid, fuzzy-pid, improved-fuzzy-pid,
    /// dmc-fuzzy-pid). `none` is the baseline, which every sweep runs once as case 0.
    pub controllers: Vec<ControllerKind>,
    /// Delay modes, in row order (default: sensor, actuator, both).
    pub modes: Vec<DelayMode>,
    /// Delays, ms, in row order; each must be a multiple of `control.sample_time_ms` (a case
    /// whose delay is not is an error row). Default 0, 5, …, 30.
    pub delays_ms: Vec<f64>,
    /// Scenario overrides `KEY=VALUE` applied to every case before the command line's `--set`
    /// (which win).
    pub set: Vec<String>,
}

impl Default for SweepSpec {
    fn default() -> Self {
        SweepSpec {
            controllers: vec![
                ControllerKind::None,
                ControllerKind::Pid,
                ControllerKind::FuzzyPid,
                ControllerKind::ImprovedFuzzyPid,
                ControllerKind::DmcFuzzyPid,
            ],
            modes: DelayMode::MODES.to_vec(),
            delays_ms: DEFAULT_DELAYS_MS.to_vec(),
            set: Vec::new(),
        }
    }
}

impl SweepSpec {
    /// Parses and validates a spec from TOML text.
    pub fn from_toml_str(text: &str) -> Result<SweepSpec, SweepError> {
        let spec: SweepSpec = toml::from_str(text).map_err(|e| SweepError::Spec {
            message: e.to_string().trim_end().to_string(),
        })?;
        spec.validate()?;
        Ok(spec)
    }

    /// Reads, parses and validates a spec file.
    pub fn load(path: &Path) -> Result<SweepSpec, SweepError> {
        let text = std::fs::read_to_string(path).map_err(|e| SweepError::Io {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        Self::from_toml_str(&text).map_err(|e| match e {
            SweepError::Spec { message } => SweepError::Spec {
                message: format!("{}: {message}", path.display()),
            },
            e => e,
        })
    }

    /// Checks the lists: no duplicates, at least one mode and one delay, every delay finite in
    /// [0, [`MAX_DELAY_MS`]] ms, every `set` entry of the form `KEY=VALUE`.
    pub fn validate(&self) -> Result<(), SweepError> {
        for (i, c) in self.controllers.iter().enumerate() {
            if self.controllers[..i].contains(c) {
                return Err(SweepError::field(
                    format!("controllers[{i}]"),
                    c.name(),
                    "each controller at most once",
                ));
            }
        }
        if self.modes.is_empty() {
            return Err(SweepError::field(
                "modes",
                "[]",
                "at least one of \"sensor\", \"actuator\", \"both\"",
            ));
        }
        for (i, m) in self.modes.iter().enumerate() {
            if *m == DelayMode::None {
                return Err(SweepError::field(
                    format!("modes[{i}]"),
                    m.name(),
                    "\"sensor\", \"actuator\" or \"both\" (a delay of 0 ms is run once per controller whatever the modes)",
                ));
            }
            if self.modes[..i].contains(m) {
                return Err(SweepError::field(
                    format!("modes[{i}]"),
                    m.name(),
                    "each mode at most once",
                ));
            }
        }
        if self.delays_ms.is_empty() {
            return Err(SweepError::field("delays_ms", "[]", "at least one delay"));
        }
        for (i, &d) in self.delays_ms.iter().enumerate() {
            let field = format!("delays_ms[{i}]");
            if !(0.0..=MAX_DELAY_MS).contains(&d) {
                return Err(SweepError::field(
                    field,
                    d,
                    &format!("0 to {MAX_DELAY_MS} ms, finite"),
                ));
            }
            if self.delays_ms[..i].contains(&d) {
                return Err(SweepError::field(field, d, "each delay at most once"));
            }
        }
        self.overrides().map(|_| ())
    }

    /// The `set` entries as (key, value) pairs, in order.
    pub fn overrides(&self) -> Result<Vec<(String, String)>, SweepError> {
        self.set
            .iter()
            .enumerate()
            .map(|(i, a)| {
                parse_set(a).map_err(|e| {
                    SweepError::field(format!("set[{i}]"), format!("{a:?}"), &e.to_string())
                })
            })
            .collect()
    }
}

/// The cases of a sweep over `base`, in the order of the module docs: the baseline, then for
/// each controller its zero-delay case and controller × mode × non-zero delay. Each case's
/// scenario is `base` with `control.controller`, `control.sensor_delay_ms` and
/// `control.actuator_delay_ms` set, validated; a case that fails validation keeps the error.
pub fn cases(spec: &SweepSpec, base: &Scenario) -> Vec<Case> {
    let mut out = vec![Case::new(
        0,
        base,
        ControllerKind::None,
        DelayMode::None,
        0.0,
    )];
    for &c in spec
        .controllers
        .iter()
        .filter(|&&c| c != ControllerKind::None)
    {
        if spec.delays_ms.contains(&0.0) {
            out.push(Case::new(out.len(), base, c, DelayMode::None, 0.0));
        }
        for &m in &spec.modes {
            for &d in spec.delays_ms.iter().filter(|&&d| d != 0.0) {
                out.push(Case::new(out.len(), base, c, m, d));
            }
        }
    }
    out
}

/// Runs `cases` on a pool of `threads` threads (0: one per core) and returns their rows in the
/// order of `cases`, `change_pct` filled by [`finalize`] (against case 0 if it is among them).
/// `progress(done, total)` is called after each case, from the worker threads.
pub fn run_cases(
    cases: &[Case],
    threads: usize,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Vec<CaseResult> {
    let mut rows = run_on(cases, &Grid::threads(threads), &Progress(progress));
    finalize(&mut rows);
    rows
}

type SharedCatenary = Result<Arc<Catenary>, String>;

/// As [`run_cases`], on `grid` (its pool, shard, resumed cases and limit: a case's job index
/// is its position in `cases`), with an observer that sees each row as it finishes and can
/// stop the sweep; returns the rows of the cases that ran, in the order of `cases`,
/// `change_pct` NaN (call [`finalize`] on the complete set). Each distinct catenary of the
/// cases that run is built once, before the runs.
pub fn run_on(
    cases: &[Case],
    grid: &Grid,
    observer: &dyn JobObserver<CaseResult>,
) -> Vec<CaseResult> {
    let selected = grid.selected(cases.len());
    grid.install(|| {
        // One catenary per distinct parameter set (modes are the expensive part of a case).
        let mut groups: Vec<(CatenaryParams, Option<SharedCatenary>)> = Vec::new();
        let mut group_of: Vec<Option<usize>> = vec![None; cases.len()];
        for &i in &selected {
            group_of[i] = cases[i].scenario.as_ref().ok().map(|s| {
                let p = build::catenary_params(s);
                match groups.iter().position(|(q, _)| *q == p) {
                    Some(g) => g,
                    None => {
                        groups.push((p, None));
                        groups.len() - 1
                    }
                }
            });
        }
        for (p, cat) in groups.iter_mut() {
            if observer.stop_requested() {
                return Vec::new();
            }
            *cat = Some(build_catenary(p.clone()));
        }
        let no_catenary: SharedCatenary = Err(String::new());
        grid.run(cases, observer, |i, case| {
            let cat = match group_of[i] {
                Some(g) => groups[g].1.as_ref().unwrap_or(&no_catenary),
                None => &no_catenary,
            };
            run_case(case, cat)
        })
        .into_iter()
        .flatten()
        .collect()
    })
}

fn build_catenary(p: CatenaryParams) -> SharedCatenary {
    match catch_unwind(|| crate::build::catenary_of(p)) {
        Ok(Ok(c)) => Ok(Arc::new(c)),
        Ok(Err(e)) => Err(format!("catenary: {e}")),
        Err(panic) => Err(format!("catenary: internal error: {}", panic_text(&panic))),
    }
}

fn panic_text(p: &Box<dyn std::any::Any + Send>) -> String {
    p.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "panic".to_string())
}

/// Runs one case on its (shared) catenary; every failure becomes a row: `invalid` for a case
/// that cannot be built, `diverged` for a run that stopped early (its reason says why).
pub fn run_case(case: &Case, catenary: &Result<Arc<Catenary>, String>) -> CaseResult {
    let s = match &case.scenario {
        Ok(s) => s,
        Err(e) => return CaseResult::failed(case, Verdict::Invalid, e.clone()),
    };
    let cat = match catenary {
        Ok(c) => c.clone(),
        Err(e) => return CaseResult::failed(case, Verdict::Invalid, e.clone()),
    };
    let models = run::Models::default();
    match catch_unwind(AssertUnwindSafe(|| {
        run::attempt(s, cat, case.recording, &models)
    })) {
        Ok(Ok(out)) => CaseResult::from_run(case, out),
        Ok(Err(e)) => CaseResult::failed(case, Verdict::Invalid, e.to_string()),
        Err(p) => CaseResult::failed(
            case,
            Verdict::Invalid,
            format!("internal error: {}", panic_text(&p)),
        ),
    }
}

pub use crate::grid::Shard;

/// The grid of shard `shard` of a sweep on `threads` threads (0: one per core): the cases with
/// index mod N = K − 1, plus the baseline (case 0) in every shard, so each shard's rows are
/// complete on their own.
pub fn shard_grid<'a>(shard: Shard, threads: usize) -> Grid<'a> {
    Grid::threads(threads).shard(shard).in_every_shard(0)
}

/// Reads a shard `K/N` (`--shard K/N`, integers 1 ≤ K ≤ N).
pub fn parse_shard(s: &str) -> Result<Shard, SweepError> {
    let bad = || SweepError::field("--shard", s, "K/N with integers 1 <= K <= N, e.g. 2/8");
    let (k, n) = s.split_once('/').ok_or_else(bad)?;
    let k: usize = k.trim().parse().map_err(|_| bad())?;
    let n: usize = n.trim().parse().map_err(|_| bad())?;
    Shard::new(k, n).ok_or_else(bad)
}

/// Joins shard rows into the `total` rows of the sweep, in case order, `change_pct` recomputed
/// ([`finalize`]). A row seen in several shards (the baseline) must be the same run in each;
/// a missing or out-of-range case is an error naming it.
pub fn merge(parts: Vec<Vec<CaseResult>>, total: usize) -> Result<Vec<CaseResult>, SweepError> {
    let mut slots: Vec<Option<CaseResult>> = vec![None; total];
    for row in parts.into_iter().flatten() {
        let i = row.case;
        let slot = slots.get_mut(i).ok_or_else(|| SweepError::Merge {
            message: format!("case {i} is beyond the sweep's {total} cases"),
        })?;
        match slot {
            Some(prev) if !prev.same_run(&row) => {
                return Err(SweepError::Merge {
                    message: format!(
                        "case {i} differs between shards; were they run with the same spec, \
                         scenario and program?"
                    ),
                })
            }
            Some(_) => {}
            None => *slot = Some(row),
        }
    }
    let missing: Vec<String> = slots
        .iter()
        .enumerate()
        .filter(|(_, r)| r.is_none())
        .map(|(i, _)| i.to_string())
        .collect();
    if !missing.is_empty() {
        let shown = missing
            .iter()
            .take(10)
            .cloned()
            .collect::<Vec<_>>()
            .join(", ");
        return Err(SweepError::Merge {
            message: format!(
                "{} of {total} cases missing (cases {shown}{}); is a shard absent or unfinished?",
                missing.len(),
                if missing.len() > 10 { ", …" } else { "" }
            ),
        });
    }
    let mut rows: Vec<CaseResult> = slots.into_iter().flatten().collect();
    finalize(&mut rows);
    Ok(rows)
}

/// A 64-bit FNV-1a fingerprint of the cases (labels and complete scenarios), to tell whether a
/// directory holds the same sweep when resuming or merging.
pub fn fingerprint(cases: &[Case]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |bytes: &[u8]| {
        for &b in bytes {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
        h ^= 0xff;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    };
    for c in cases {
        eat(c.index.to_string().as_bytes());
        eat(c.controller.name().as_bytes());
        eat(c.delay_mode.name().as_bytes());
        eat(format_value(c.sensor_delay_ms).as_bytes());
        eat(format_value(c.actuator_delay_ms).as_bytes());
        match &c.scenario {
            Ok(s) => eat(toml::to_string(s)
                .unwrap_or_else(|_| format!("{s:?}"))
                .as_bytes()),
            Err(e) => eat(e.as_bytes()),
        }
    }
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(text: &str) -> Result<SweepSpec, SweepError> {
        SweepSpec::from_toml_str(text)
    }

    #[test]
    fn default_spec_case_count_and_order() {
        let cs = cases(&SweepSpec::default(), &Scenario::default());
        // 1 baseline + 4 controllers × (1 zero-delay + 3 modes × 6 non-zero delays).
        assert_eq!(cs.len(), 1 + 4 * (1 + 3 * 6));
        assert!(cs.iter().enumerate().all(|(i, c)| c.index == i));
        assert_eq!(cs[0].controller, ControllerKind::None);
        assert_eq!(cs[1].controller, ControllerKind::Pid);
        assert_eq!(cs[1].delay_mode, DelayMode::None);
        assert_eq!(
            (
                cs[2].delay_mode,
                cs[2].sensor_delay_ms,
                cs[2].actuator_delay_ms
            ),
            (DelayMode::Sensor, 5.0, 0.0)
        );
        assert_eq!(
            (
                cs[8].delay_mode,
                cs[8].sensor_delay_ms,
                cs[8].actuator_delay_ms
            ),
            (DelayMode::Actuator, 0.0, 5.0)
        );
        assert_eq!(
            (
                cs[19].delay_mode,
                cs[19].sensor_delay_ms,
                cs[19].actuator_delay_ms
            ),
            (DelayMode::Both, 30.0, 30.0)
        );
        assert_eq!(cs[20].controller, ControllerKind::FuzzyPid);
        assert_eq!(cs[76].controller, ControllerKind::DmcFuzzyPid);
    }

    #[test]
    fn case_scenarios_carry_controller_and_delays() {
        let cs = cases(&SweepSpec::default(), &Scenario::default());
        for c in &cs {
            let s = c.scenario.as_ref().expect("default cases validate");
            assert_eq!(s.control.controller, c.controller);
            assert_eq!(s.control.sensor_delay_ms, c.sensor_delay_ms);
            assert_eq!(s.control.actuator_delay_ms, c.actuator_delay_ms);
        }
    }

    #[test]
    fn invalid_case_keeps_error_naming_field() {
        let s = spec("controllers = [\"pid\"]\nmodes = [\"sensor\"]\ndelays_ms = [2.5]").unwrap();
        let cs = cases(&s, &Scenario::default());
        assert_eq!(cs.len(), 2);
        let e = cs[1].scenario.as_ref().unwrap_err();
        assert!(e.contains("control.sensor_delay_ms"), "{e}");
        let row = run_case(&cs[1], &Err(String::new()));
        assert!(!row.stable() && row.reason == *e && row.std_n.is_nan());
        assert_eq!(row.verdict, Verdict::Invalid);
    }

    #[test]
    fn spec_errors_name_the_key() {
        let e = spec("delays_ms = [0, -5]").unwrap_err().to_string();
        assert!(e.starts_with("sweep spec field `delays_ms[1]` = -5"), "{e}");
        for (text, key) in [
            ("delay_ms = [1]", "delay_ms"),
            ("modes = [\"sideways\"]", "sideways"),
            ("modes = [\"none\"]", "modes[0]"),
            ("delays_ms = [5, 5]", "delays_ms[1]"),
            ("controllers = [\"pid\", \"pid\"]", "controllers[1]"),
            ("set = [\"nokey\"]", "set[0]"),
        ] {
            let e = spec(text).unwrap_err().to_string();
            assert!(e.contains(key), "{text}: {e}");
        }
        assert!(spec("delays_ms = [0, 5.0, 10]").is_ok());
    }

    #[test]
    fn shard_membership() {
        let s = parse_shard("2/3").unwrap();
        assert_eq!(shard_grid(s, 1).members(8), [0, 1, 4, 7]);
        for bad in ["0/3", "4/3", "3", "a/b", "1/0"] {
            assert!(parse_shard(bad).is_err(), "{bad}");
        }
    }

    use crate::case::tests::row;

    #[test]
    fn merge_checks_duplicates_and_gaps() {
        let m = merge(
            vec![
                vec![row(0, 2.0), row(2, 1.0)],
                vec![row(0, 2.0), row(1, 3.0)],
            ],
            3,
        )
        .unwrap();
        assert_eq!(m.iter().map(|r| r.case).collect::<Vec<_>>(), [0, 1, 2]);
        assert_eq!(m[2].change_pct, -50.0);
        assert!(merge(vec![vec![row(0, 2.0)], vec![row(0, 2.5)]], 1).is_err());
        let e = merge(vec![vec![row(0, 2.0)]], 3).unwrap_err().to_string();
        assert!(e.contains("cases 1, 2"), "{e}");
        assert!(merge(vec![vec![row(5, 2.0)]], 3).is_err());
    }
}
