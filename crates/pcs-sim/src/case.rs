//! A case of a grid of runs (a sweep, the paper's study): a controller, where the delay sits and
//! how long it is, and the scenario they make; and its result row, the one layout of every
//! `results.csv` ([`HEADER`]).
//!
//! The row format ([`CaseResult::to_record`], [`CaseResult::from_record`]) writes floats in
//! Rust's shortest round-trip form, so a row read back is bit-identical to the row written:
//! resumed and merged sweeps reproduce the unsharded `results.csv` byte for byte. Every column,
//! with its unit, is described in `docs/outputs.md`.

use crate::run::{Recording, RunOutput};
use crate::scenario::{ControllerKind, Scenario};
use crate::verdict::Verdict;
use serde::{Deserialize, Serialize};

/// Where the delay of a case sits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DelayMode {
    /// No delay (the 0 ms point of every mode, and the uncontrolled run): τs = τa = 0.
    None,
    /// The delay is on the sensor (input): τs = d, τa = 0.
    Sensor,
    /// The delay is on the actuator (output): τs = 0, τa = d.
    Actuator,
    /// The delay is on both sides: τs = τa = d (a loop delay of 2d).
    Both,
}

impl DelayMode {
    /// The three delayed modes, in table order (the paper's Tables 2, 3, 4).
    pub const MODES: [DelayMode; 3] = [DelayMode::Sensor, DelayMode::Actuator, DelayMode::Both];

    /// Every mode, `none` first.
    pub const ALL: [DelayMode; 4] = [
        DelayMode::None,
        DelayMode::Sensor,
        DelayMode::Actuator,
        DelayMode::Both,
    ];

    /// The name used in spec files and in the `delay_mode` column.
    pub fn name(self) -> &'static str {
        match self {
            DelayMode::None => "none",
            DelayMode::Sensor => "sensor",
            DelayMode::Actuator => "actuator",
            DelayMode::Both => "both",
        }
    }

    /// The mode of a name written by [`DelayMode::name`].
    pub fn parse(s: &str) -> Option<DelayMode> {
        DelayMode::ALL.into_iter().find(|m| m.name() == s)
    }

    /// The (sensor, actuator) delays of a delay `d_ms` in this mode, ms.
    pub fn delays_ms(self, d_ms: f64) -> (f64, f64) {
        match self {
            DelayMode::None => (0.0, 0.0),
            DelayMode::Sensor => (d_ms, 0.0),
            DelayMode::Actuator => (0.0, d_ms),
            DelayMode::Both => (d_ms, d_ms),
        }
    }
}

/// One case of a grid: its position, controller, delay mode and delays, and the validated
/// scenario they make on the grid's base scenario (or the validation error, which names the
/// field).
#[derive(Debug, Clone, PartialEq)]
pub struct Case {
    /// Position in the grid (0 = the uncontrolled baseline).
    pub index: usize,
    /// The controller.
    pub controller: ControllerKind,
    /// Where the delay sits.
    pub delay_mode: DelayMode,
    /// Sensor delay τs, ms.
    pub sensor_delay_ms: f64,
    /// Actuator delay τa, ms.
    pub actuator_delay_ms: f64,
    /// What the run records (a figure needs [`Recording::Full`]).
    pub recording: Recording,
    /// The scenario of the case, or why it is invalid.
    pub scenario: Result<Scenario, String>,
}

impl Case {
    /// The case `index` of `controller` with a delay `delay_ms` in `mode` on `base`:
    /// `control.controller`, `control.sensor_delay_ms` and `control.actuator_delay_ms` set and
    /// the scenario validated (minimal recording).
    pub fn new(
        index: usize,
        base: &Scenario,
        controller: ControllerKind,
        mode: DelayMode,
        delay_ms: f64,
    ) -> Case {
        let (sensor_delay_ms, actuator_delay_ms) = mode.delays_ms(delay_ms);
        let mut s = base.clone();
        s.control.controller = controller;
        s.control.sensor_delay_ms = sensor_delay_ms;
        s.control.actuator_delay_ms = actuator_delay_ms;
        let scenario = match s.validate() {
            Ok(()) => Ok(s),
            Err(e) => Err(e.to_string()),
        };
        Case {
            index,
            controller,
            delay_mode: mode,
            sensor_delay_ms,
            actuator_delay_ms,
            recording: Recording::Minimal,
            scenario,
        }
    }

    /// The same case recording `recording`.
    pub fn recording(mut self, recording: Recording) -> Case {
        self.recording = recording;
        self
    }

    /// The delay of the case in each delayed element, ms (0 for [`DelayMode::None`]).
    pub fn delay_ms(&self) -> f64 {
        self.sensor_delay_ms.max(self.actuator_delay_ms)
    }
}

/// The result of one case: the row of `results.csv` ([`HEADER`]), and for a case that recorded
/// its full trace, the run itself.
#[derive(Debug, Clone)]
pub struct CaseResult {
    /// Case index (0 = the baseline).
    pub case: usize,
    /// The controller.
    pub controller: ControllerKind,
    /// Where the delay sits.
    pub delay_mode: DelayMode,
    /// Sensor delay τs, ms.
    pub sensor_delay_ms: f64,
    /// Actuator delay τa, ms.
    pub actuator_delay_ms: f64,
    /// The run's verdict ([`crate::verdict`]).
    pub verdict: Verdict,
    /// Mean of the 20 Hz low-pass contact force over the window, N (NaN if the run did not
    /// complete).
    pub mean_n: f64,
    /// σ of the 20 Hz low-pass contact force, N (a measurement only when the verdict is `ok`).
    pub std_n: f64,
    /// σ of the raw contact force, N.
    pub std_raw_n: f64,
    /// Change of σ (`std_n`) against the baseline (case 0), 100 (σ − σ₀)/σ₀, %. NaN until
    /// [`finalize`] and when either run did not complete.
    pub change_pct: f64,
    /// Percentage of the window's samples with loss of contact, %.
    pub contact_loss_pct: f64,
    /// Maximum of the low-pass force in the window, N.
    pub max_n: f64,
    /// Minimum of the low-pass force in the window, N.
    pub min_n: f64,
    /// RMS of the applied control torque over the window, N m.
    pub torque_rms_nm: f64,
    /// Growth ratio of the run: σ of the window's last third over its first third.
    pub growth_ratio: f64,
    /// Empty for an `ok` row; otherwise why the verdict is not `ok` (the failure's message for
    /// `diverged`, the error for `invalid`).
    pub reason: String,
    /// Wall-clock time of the run's time loop, s (0 when not run here; not written).
    pub wall_s: f64,
    /// The run, for a case that recorded its full trace (not written; `None` when read back).
    pub run: Option<Box<RunOutput>>,
    /// For a controller that learned over trips before the run: the σ (20 Hz, simulated force)
    /// of the best learning trip of each speed band it learned, lowest and highest over the
    /// bands, N: the learning-trip figure beside the run's held-out σ (not written; `None` for
    /// the other controllers and when read back).
    pub learning_best_std_n: Option<(f64, f64)>,
    /// With several pantographs (`[[train.pantographs]]`): each pantograph's row, the leading
    /// one first (its figures are also the row's own); empty with one pantograph and for a case
    /// that could not be built. Not in `results.csv`: a sweep writes them to `pantographs.csv`
    /// ([`PANTOGRAPH_HEADER`]).
    pub pantographs: Vec<PantographRow>,
}

/// One pantograph's figures in a case with several ([`CaseResult::pantographs`]): the row of
/// `pantographs.csv` ([`PANTOGRAPH_HEADER`]).
#[derive(Debug, Clone, PartialEq)]
pub struct PantographRow {
    /// Case index.
    pub case: usize,
    /// Its number along the train, 1 for the leading one.
    pub pantograph: usize,
    /// Distance behind the leading pantograph, m.
    pub offset_m: f64,
    /// Its verdict.
    pub verdict: Verdict,
    /// Mean of its 20 Hz force over the window (by its own position), N.
    pub mean_n: f64,
    /// σ of its 20 Hz force, N.
    pub std_n: f64,
    /// σ of its raw force, N.
    pub std_raw_n: f64,
    /// Share of the window with loss of contact, %.
    pub contact_loss_pct: f64,
    /// Maximum of its 20 Hz force, N.
    pub max_n: f64,
    /// Minimum of its 20 Hz force, N.
    pub min_n: f64,
    /// RMS of the torque applied on it over the window, N m.
    pub torque_rms_nm: f64,
    /// Its growth ratio.
    pub growth_ratio: f64,
    /// Empty for `ok`; otherwise why its verdict is not `ok`.
    pub reason: String,
}

/// The columns of `pantographs.csv`, in order: one row per pantograph of each case of a sweep
/// whose train has several.
pub const PANTOGRAPH_HEADER: [&str; 14] = [
    "case",
    "pantograph",
    "offset_m",
    "verdict",
    "stable",
    "mean_n",
    "std_n",
    "std_raw_n",
    "contact_loss_pct",
    "max_n",
    "min_n",
    "torque_rms_nm",
    "growth_ratio",
    "reason",
];

impl PantographRow {
    /// The row's fields as text, in [`PANTOGRAPH_HEADER`] order (floats by [`format_value`]).
    pub fn to_record(&self) -> Vec<String> {
        let f = format_value;
        vec![
            self.case.to_string(),
            self.pantograph.to_string(),
            f(self.offset_m),
            self.verdict.name().to_string(),
            self.verdict.is_ok().to_string(),
            f(self.mean_n),
            f(self.std_n),
            f(self.std_raw_n),
            f(self.contact_loss_pct),
            f(self.max_n),
            f(self.min_n),
            f(self.torque_rms_nm),
            f(self.growth_ratio),
            self.reason.clone(),
        ]
    }

    /// Reads a row written by [`PantographRow::to_record`] (an empty number is NaN).
    pub fn from_record<S: AsRef<str>>(fields: &[S]) -> Result<PantographRow, RowError> {
        let f = Fields::new(fields, &PANTOGRAPH_HEADER)?;
        let verdict = f.verdict_and_stable(3, 4)?;
        Ok(PantographRow {
            case: f.get(0).parse().map_err(|_| f.bad(0, "a case index"))?,
            pantograph: match f.get(1).parse() {
                Ok(k) if k >= 1 => k,
                _ => return Err(f.bad(1, "a pantograph number, 1 or more")),
            },
            offset_m: f.num(2)?,
            verdict,
            mean_n: f.num(5)?,
            std_n: f.num(6)?,
            std_raw_n: f.num(7)?,
            contact_loss_pct: f.num(8)?,
            max_n: f.num(9)?,
            min_n: f.num(10)?,
            torque_rms_nm: f.num(11)?,
            growth_ratio: f.num(12)?,
            reason: f.get(13).to_string(),
        })
    }
}

/// The columns of `results.csv`, in order (units in the names: `_n` newton, `_ms`
/// millisecond, `_pct` percent, `_nm` newton metre).
pub const HEADER: [&str; 17] = [
    "case",
    "controller",
    "delay_mode",
    "sensor_delay_ms",
    "actuator_delay_ms",
    "verdict",
    "stable",
    "mean_n",
    "std_n",
    "std_raw_n",
    "change_pct",
    "contact_loss_pct",
    "max_n",
    "min_n",
    "torque_rms_nm",
    "growth_ratio",
    "reason",
];

/// Column index of `change_pct` in [`HEADER`].
pub const CHANGE_PCT_COLUMN: usize = 10;

/// Errors of reading a result row.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("bad result row: {message}")]
pub struct RowError {
    /// What is wrong, naming the column.
    pub message: String,
}

/// A float as written in a row: Rust's shortest round-trip form, `0` for ±0, `NaN`, `inf`,
/// `-inf`.
pub fn format_value(v: f64) -> String {
    if v == 0.0 {
        "0".to_string()
    } else {
        format!("{v}")
    }
}

fn parse_value(col: &str, s: &str) -> Result<f64, RowError> {
    if s.is_empty() {
        return Ok(f64::NAN);
    }
    s.parse::<f64>().map_err(|_| RowError {
        message: format!("column `{col}` = {s:?} is not a number"),
    })
}

/// A row's fields read against its header: the count checked once, each field by its column,
/// errors naming the column and the value.
struct Fields<'a, S> {
    fields: &'a [S],
    header: &'a [&'a str],
}

impl<'a, S: AsRef<str>> Fields<'a, S> {
    fn new(fields: &'a [S], header: &'a [&'a str]) -> Result<Self, RowError> {
        if fields.len() != header.len() {
            return Err(RowError {
                message: format!(
                    "{} fields, expected {} ({})",
                    fields.len(),
                    header.len(),
                    header.join(",")
                ),
            });
        }
        Ok(Fields { fields, header })
    }

    fn get(&self, i: usize) -> &str {
        self.fields[i].as_ref()
    }

    fn bad(&self, i: usize, what: &str) -> RowError {
        RowError {
            message: format!(
                "column `{}` = {:?} is not {what}",
                self.header[i],
                self.get(i)
            ),
        }
    }

    /// A number (an empty field is NaN).
    fn num(&self, i: usize) -> Result<f64, RowError> {
        parse_value(self.header[i], self.get(i))
    }

    /// The verdict in column `v` and the `stable` flag in column `st`, which must agree.
    fn verdict_and_stable(&self, v: usize, st: usize) -> Result<Verdict, RowError> {
        let verdict = Verdict::parse(self.get(v))
            .ok_or_else(|| self.bad(v, "ok, contact-loss, growing, diverged or invalid"))?;
        let stable = match self.get(st) {
            "true" => true,
            "false" => false,
            _ => return Err(self.bad(st, "true or false")),
        };
        if stable != verdict.is_ok() {
            return Err(self.bad(st, "true exactly when the verdict is ok"));
        }
        Ok(verdict)
    }
}

impl CaseResult {
    /// The row of `case` with NaN statistics, the verdict and the reason, no run and no wall
    /// time (a case that could not be built: [`Verdict::Invalid`]; the other rows fill in its
    /// statistics).
    pub fn failed(case: &Case, verdict: Verdict, reason: String) -> CaseResult {
        CaseResult {
            case: case.index,
            controller: case.controller,
            delay_mode: case.delay_mode,
            sensor_delay_ms: case.sensor_delay_ms,
            actuator_delay_ms: case.actuator_delay_ms,
            verdict,
            mean_n: f64::NAN,
            std_n: f64::NAN,
            std_raw_n: f64::NAN,
            change_pct: f64::NAN,
            contact_loss_pct: f64::NAN,
            max_n: f64::NAN,
            min_n: f64::NAN,
            torque_rms_nm: f64::NAN,
            growth_ratio: f64::NAN,
            reason,
            wall_s: 0.0,
            run: None,
            learning_best_std_n: None,
            pantographs: Vec::new(),
        }
    }

    /// The row of a run of `case` (completed or stopped early; its verdict decides). The run is
    /// kept when the case recorded its full trace.
    pub fn from_run(case: &Case, out: RunOutput) -> CaseResult {
        let st = &out.stats;
        let a = &out.assessment;
        let reason = match &out.failure {
            Some(f) => f.message(),
            None => a.detail.clone(),
        };
        let row = CaseResult {
            mean_n: st.mean_n,
            std_n: st.std_n,
            std_raw_n: st.std_raw_n,
            contact_loss_pct: st.contact_loss_pct,
            max_n: st.max_n,
            min_n: st.min_n,
            torque_rms_nm: if out.failure.is_some() {
                f64::NAN
            } else {
                out.torque_rms_nm
            },
            growth_ratio: a.growth_ratio,
            wall_s: out.wall_s,
            pantographs: out
                .pantographs
                .iter()
                .enumerate()
                .map(|(k, p)| {
                    let (st, a) = (&p.stats, &p.assessment);
                    PantographRow {
                        case: case.index,
                        pantograph: k + 1,
                        offset_m: p.offset_m,
                        verdict: a.verdict,
                        mean_n: st.mean_n,
                        std_n: st.std_n,
                        std_raw_n: st.std_raw_n,
                        contact_loss_pct: st.contact_loss_pct,
                        max_n: st.max_n,
                        min_n: st.min_n,
                        torque_rms_nm: p.torque_rms_nm,
                        growth_ratio: a.growth_ratio,
                        reason: match &out.failure {
                            Some(f) => f.message(),
                            None => a.detail.clone(),
                        },
                    }
                })
                .collect(),
            learning_best_std_n: out.learned.as_ref().and_then(|l| {
                let best: Vec<f64> = l.best_per_band().iter().map(|b| b.1).collect();
                (!best.is_empty() && !l.trips.is_empty()).then(|| {
                    (
                        best.iter().copied().fold(f64::INFINITY, f64::min),
                        best.iter().copied().fold(f64::NEG_INFINITY, f64::max),
                    )
                })
            }),
            ..CaseResult::failed(case, a.verdict, reason)
        };
        CaseResult {
            run: (case.recording == Recording::Full).then(|| Box::new(out)),
            ..row
        }
    }

    /// Whether the row's statistics stand (the verdict is `ok`).
    pub fn stable(&self) -> bool {
        self.verdict.is_ok()
    }

    /// σ of the 20 Hz force, N, when the verdict is `ok`.
    pub fn ok_std_n(&self) -> Option<f64> {
        self.verdict.is_ok().then_some(self.std_n)
    }

    /// The delay of the case in each delayed element, ms.
    pub fn delay_ms(&self) -> f64 {
        self.sensor_delay_ms.max(self.actuator_delay_ms)
    }

    /// The row's fields as text, in [`HEADER`] order (floats by [`format_value`]).
    pub fn to_record(&self) -> Vec<String> {
        let f = format_value;
        vec![
            self.case.to_string(),
            self.controller.name().to_string(),
            self.delay_mode.name().to_string(),
            f(self.sensor_delay_ms),
            f(self.actuator_delay_ms),
            self.verdict.name().to_string(),
            self.stable().to_string(),
            f(self.mean_n),
            f(self.std_n),
            f(self.std_raw_n),
            f(self.change_pct),
            f(self.contact_loss_pct),
            f(self.max_n),
            f(self.min_n),
            f(self.torque_rms_nm),
            f(self.growth_ratio),
            self.reason.clone(),
        ]
    }

    /// Reads a row written by [`CaseResult::to_record`] (an empty number is NaN).
    pub fn from_record<S: AsRef<str>>(fields: &[S]) -> Result<CaseResult, RowError> {
        let f = Fields::new(fields, &HEADER)?;
        let verdict = f.verdict_and_stable(5, 6)?;
        Ok(CaseResult {
            case: f.get(0).parse().map_err(|_| f.bad(0, "a case index"))?,
            controller: ControllerKind::ALL
                .into_iter()
                .find(|c| c.name() == f.get(1))
                .ok_or_else(|| f.bad(1, "a controller name"))?,
            delay_mode: DelayMode::parse(f.get(2))
                .ok_or_else(|| f.bad(2, "none, sensor, actuator or both"))?,
            sensor_delay_ms: f.num(3)?,
            actuator_delay_ms: f.num(4)?,
            verdict,
            mean_n: f.num(7)?,
            std_n: f.num(8)?,
            std_raw_n: f.num(9)?,
            change_pct: f.num(10)?,
            contact_loss_pct: f.num(11)?,
            max_n: f.num(12)?,
            min_n: f.num(13)?,
            torque_rms_nm: f.num(14)?,
            growth_ratio: f.num(15)?,
            reason: f.get(16).to_string(),
            wall_s: 0.0,
            run: None,
            learning_best_std_n: None,
            pantographs: Vec::new(),
        })
    }

    /// Whether two rows are the same run (every written field but `change_pct`, floats bit for
    /// bit).
    pub fn same_run(&self, other: &CaseResult) -> bool {
        let (mut a, mut b) = (self.to_record(), other.to_record());
        a[CHANGE_PCT_COLUMN].clear();
        b[CHANGE_PCT_COLUMN].clear();
        a == b
    }
}

/// Fills `change_pct` of every row from the baseline row (case 0) among `rows`:
/// 100 (σ − σ₀)/σ₀ for every row with a finite σ (whatever its verdict: the `verdict` column
/// says whether it stands), NaN when the row or the baseline has no σ.
pub fn finalize(rows: &mut [CaseResult]) {
    let base = rows
        .iter()
        .find(|r| r.case == 0 && r.std_n.is_finite() && r.std_n > 0.0)
        .map(|r| r.std_n);
    for r in rows.iter_mut() {
        r.change_pct = match base {
            Some(s0) if r.std_n.is_finite() => 100.0 * (r.std_n - s0) / s0,
            _ => f64::NAN,
        };
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A PID row at 5 + 5 ms with σ = `std_n` (shared with the sweep's tests).
    pub(crate) fn row(case: usize, std_n: f64) -> CaseResult {
        let c = Case::new(
            case,
            &Scenario::default(),
            ControllerKind::Pid,
            DelayMode::Both,
            5.0,
        );
        let mut r = CaseResult::failed(&c, Verdict::Ok, String::new());
        r.std_n = std_n;
        r
    }

    #[test]
    fn change_pct_against_case_zero() {
        let mut rows = vec![row(0, 20.0), row(1, 15.0), row(2, f64::NAN)];
        rows[2].verdict = Verdict::Diverged;
        finalize(&mut rows);
        assert_eq!(rows[0].change_pct, 0.0);
        assert_eq!(rows[1].change_pct, -25.0);
        assert!(rows[2].change_pct.is_nan());
    }

    #[test]
    fn record_round_trip_is_exact() {
        let mut r = row(3, 0.1 + 0.2);
        r.reason = "a, \"quoted\" reason".into();
        r.mean_n = -0.0;
        r.verdict = Verdict::ContactLoss;
        let back = CaseResult::from_record(&r.to_record()).unwrap();
        assert_eq!(back.to_record(), r.to_record());
        assert_eq!(back.std_n.to_bits(), (0.1f64 + 0.2).to_bits());
        assert_eq!(back.verdict, Verdict::ContactLoss);
        assert!(!back.stable());
    }

    #[test]
    fn bad_rows_name_the_column() {
        let mut rec = row(1, 1.0).to_record();
        rec[5] = "stable".into();
        let e = CaseResult::from_record(&rec).unwrap_err().to_string();
        assert!(e.contains("`verdict`"), "{e}");
        let mut rec = row(1, 1.0).to_record();
        rec[6] = "false".into();
        let e = CaseResult::from_record(&rec).unwrap_err().to_string();
        assert!(e.contains("`stable`"), "{e}");
        let e = CaseResult::from_record(&["1", "2"])
            .unwrap_err()
            .to_string();
        assert!(e.contains("expected 17"), "{e}");
    }

    #[test]
    fn pantograph_rows_round_trip_and_name_bad_columns() {
        let r = PantographRow {
            case: 7,
            pantograph: 2,
            offset_m: 31.0,
            verdict: Verdict::ContactLoss,
            mean_n: 108.7,
            std_n: 0.1 + 0.2,
            std_raw_n: f64::NAN,
            contact_loss_pct: 1.35,
            max_n: 150.0,
            min_n: -0.0,
            torque_rms_nm: 0.0,
            growth_ratio: 1.01,
            reason: "a, \"quoted\" reason".into(),
        };
        let back = PantographRow::from_record(&r.to_record()).unwrap();
        assert_eq!(back.to_record(), r.to_record());
        assert_eq!(back.std_n.to_bits(), (0.1f64 + 0.2).to_bits());
        let mut rec = r.to_record();
        rec[4] = "true".into();
        let e = PantographRow::from_record(&rec).unwrap_err().to_string();
        assert!(e.contains("`stable`"), "{e}");
        let mut rec = r.to_record();
        rec[1] = "0".into();
        let e = PantographRow::from_record(&rec).unwrap_err().to_string();
        assert!(e.contains("`pantograph`"), "{e}");
        let e = PantographRow::from_record(&["1"]).unwrap_err().to_string();
        assert!(e.contains("expected 14"), "{e}");
    }

    #[test]
    fn delay_modes() {
        for m in DelayMode::ALL {
            assert_eq!(DelayMode::parse(m.name()), Some(m));
        }
        assert_eq!(DelayMode::Both.delays_ms(20.0), (20.0, 20.0));
        assert_eq!(DelayMode::None.delays_ms(20.0), (0.0, 0.0));
        let c = Case::new(
            4,
            &Scenario::default(),
            ControllerKind::Pid,
            DelayMode::Actuator,
            10.0,
        );
        assert_eq!((c.sensor_delay_ms, c.actuator_delay_ms), (0.0, 10.0));
        assert_eq!(c.delay_ms(), 10.0);
        let s = c.scenario.as_ref().unwrap();
        assert_eq!(s.control.controller, ControllerKind::Pid);
        assert_eq!(s.control.actuator_delay_ms, 10.0);
        let bad = Case::new(
            5,
            &Scenario::default(),
            ControllerKind::Pid,
            DelayMode::Sensor,
            2.5,
        );
        assert!(bad
            .scenario
            .unwrap_err()
            .contains("control.sensor_delay_ms"));
    }
}
