//! Fuzzy adaptive PID (paper §4.1, Eq. 7, Table 1): a [`PidCore`] whose gains a fuzzy scheduler
//! moves every sample.
//!
//! ```text
//! E  = clamp(−Ke·e,  ±3)     EC = clamp(−Kec·ė, ±3)      (e = Fc − f0, ė filtered, see below)
//! [ΔKp, ΔKi, ΔKd] = defuzz(Mamdani(rules, E, EC))          each in [−3, 3]
//! Kp = max(0, Kp0 + K_Δp·ΔKp)·s   Ki = max(0, Ki0 + K_Δi·ΔKi)·s   Kd = max(0, Kd0 + K_Δd·ΔKd)·s
//! u  = PidCore::update(e, Kp, Ki, Kd) = −(Kp e + Ki I + Kd D)           (s = gain_scale)
//! ```
//!
//! ## Sign handling
//! The rule tables (Liu Jinkun's and the paper's Table 1) are written for the textbook error
//! `r − y` (positive when the output is *below* the set-point). The paper's error is
//! `e = Fc − f0 = y − r`. The scheduler therefore feeds the tables `E = Ke·(f0 − Fc) = −Ke·e`
//! and `EC = −Kec·ė`, so every rule keeps its textbook meaning (e.g. "E = PB, EC = PB": the
//! force is far below target and falling further). The PID itself keeps the crate convention
//! `u = −(Kp e + …)`; only the scheduler's inputs are negated. For the symmetric parts of the
//! tables this makes no difference; for the asymmetric ones (ΔKd, and all of the improved ΔKp)
//! it does, and the tests pin it down.
//!
//! The error rate ė is the PID's own filtered derivative `D_k` for this sample
//! ([`PidCore::peek_derivative`]), so the scheduler and the D term see the same ė.

pub mod membership;
pub mod query;
pub mod rules;
pub mod scheduler;

pub use membership::{smf, trimf, zmf, MembershipKind, Mf};
pub use query::{QueryTable, DEFAULT_QUERY_TABLE_N};
pub use rules::{format_rule_table, parse_rule_rows, parse_rule_table, RuleBase, RuleTable, Term};
pub use scheduler::{Defuzz, FuzzyScheduler, UNIVERSE};

use crate::pid::{check_gain_scale, PidCore};
use crate::{ControlError, ControlInput, Controller, Gains};

/// Configuration of [`FuzzyPid`]. Start from [`FuzzyPidConfig::traditional`] or
/// [`FuzzyPidConfig::improved`]; the two differ only in `rules`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FuzzyPidConfig {
    /// Base proportional gain Kp0, N m per N. Default: the paper's 3.7.
    pub kp0: f64,
    /// Base integral gain Ki0, N m per (N s). Default: the paper's 7.5.
    pub ki0: f64,
    /// Base derivative gain Kd0, N m s per N. Default: the paper's 0.0049.
    pub kd0: f64,
    /// K_Δp of Eq. 7, N m per N per unit of ΔKp. Default 0.37 = 0.1·Kp0, so ΔKp ∈ [−3, 3]
    /// moves Kp by at most ±30 % of Kp0.
    pub k_dp: f64,
    /// K_Δi of Eq. 7, N m per (N s) per unit of ΔKi. Default 0.75 = 0.1·Ki0 (±30 %).
    pub k_di: f64,
    /// K_Δd of Eq. 7, N m s per N per unit of ΔKd. Default 0.00049 = 0.1·Kd0 (±30 %).
    pub k_dd: f64,
    /// Quantisation factor Ke of the error, 1/N (E = −Ke·e). Default 0.1: the universe edge
    /// |E| = 3 is reached at |e| = 30 N, about two standard deviations of the contact force
    /// at 200 km/h (σ ≈ 10–20 N).
    pub ke: f64,
    /// Quantisation factor Kec of the error rate, s/N (EC = −Kec·ė). Default 0.003: |EC| = 3 at
    /// |ė| = 1000 N/s, the largest filtered rates of a 200 km/h run.
    pub kec: f64,
    /// The three rule tables.
    pub rules: RuleBase,
    /// Membership functions (the same set for E, EC and the outputs).
    pub membership: MembershipKind,
    /// Defuzzification.
    pub defuzz: Defuzz,
    /// Use the precomputed [`QueryTable`] instead of full inference each sample.
    pub use_query_table: bool,
    /// Query-table grid size per axis (default 61: spacing 0.1).
    pub query_table_n: usize,
    /// Derivative filter time constant Tf, s. Default 0.003 (3 Ts at the default 1 kHz,
    /// as [`crate::pid::PidParams::paper`]).
    pub derivative_filter_s: f64,
    /// Torque limit, N m (`None`: unlimited); anti-windup as in [`crate::pid`].
    pub output_limit_nm: Option<f64>,
    /// Factor on the scheduled gains (dimensionless, `>= 0`).
    pub gain_scale: f64,
}

impl FuzzyPidConfig {
    /// The traditional fuzzy PID: Liu Jinkun's tables, his membership functions, MATLAB's
    /// 101-point centroid, the paper's PID as base, the documented K_Δ, Ke, Kec.
    pub fn traditional() -> Self {
        FuzzyPidConfig {
            kp0: 3.7,
            ki0: 7.5,
            kd0: 0.0049,
            k_dp: 0.37,
            k_di: 0.75,
            k_dd: 0.00049,
            ke: 0.1,
            kec: 0.003,
            rules: RuleBase::traditional(),
            membership: MembershipKind::LiuJinkun,
            defuzz: Defuzz::Centroid101,
            use_query_table: false,
            query_table_n: DEFAULT_QUERY_TABLE_N,
            derivative_filter_s: 0.003,
            output_limit_nm: None,
            gain_scale: 1.0,
        }
    }

    /// The paper's improved fuzzy PID: as [`FuzzyPidConfig::traditional`] with Table 1.
    pub fn improved() -> Self {
        FuzzyPidConfig {
            rules: RuleBase::improved(),
            ..Self::traditional()
        }
    }

    fn validate(&self) -> Result<(), ControlError> {
        let nonneg = [
            ("control.kp0", self.kp0),
            ("control.ki0", self.ki0),
            ("control.kd0", self.kd0),
            ("control.k_dp", self.k_dp),
            ("control.k_di", self.k_di),
            ("control.k_dd", self.k_dd),
            ("control.ke", self.ke),
            ("control.kec", self.kec),
        ];
        for (name, v) in nonneg {
            ControlError::check_nonneg(name, v)?;
        }
        check_gain_scale(self.gain_scale)
    }
}

/// The fuzzy adaptive PID controller (Eq. 7).
#[derive(Debug, Clone, PartialEq)]
pub struct FuzzyPid {
    cfg: FuzzyPidConfig,
    scheduler: FuzzyScheduler,
    table: Option<QueryTable>,
    core: PidCore,
    gains: Gains,
    delta: [f64; 3],
}

impl FuzzyPid {
    /// Validates `cfg` (errors name `control.<field>`) and builds the scheduler (and the query
    /// table when `use_query_table`) for sample period `sample_time_s` (s, `> 0`).
    pub fn try_new(cfg: FuzzyPidConfig, sample_time_s: f64) -> Result<Self, ControlError> {
        cfg.validate()?;
        let core = PidCore::try_new(sample_time_s, cfg.derivative_filter_s, cfg.output_limit_nm)?;
        let scheduler = FuzzyScheduler::new(cfg.rules, cfg.membership, cfg.defuzz);
        let table = if cfg.use_query_table {
            Some(QueryTable::build(&scheduler, cfg.query_table_n)?)
        } else {
            None
        };
        let mut f = FuzzyPid {
            cfg,
            scheduler,
            table,
            core,
            gains: Gains::default(),
            delta: [0.0; 3],
        };
        f.reset();
        Ok(f)
    }

    /// The scheduled gains and `[ΔKp, ΔKi, ΔKd]` for error `e` (N, `Fc − f0`) and error rate
    /// `edot` (N/s), without touching the state.
    #[inline]
    pub fn schedule(&self, e: f64, edot: f64) -> (Gains, [f64; 3]) {
        let (big_e, big_ec) = self.table_inputs(e, edot);
        let d = match &self.table {
            Some(t) => t.lookup(big_e, big_ec),
            None => self.scheduler.infer(big_e, big_ec),
        };
        let c = &self.cfg;
        let s = c.gain_scale;
        let g = Gains {
            kp: (c.kp0 + c.k_dp * d[0]).max(0.0) * s,
            ki: (c.ki0 + c.k_di * d[1]).max(0.0) * s,
            kd: (c.kd0 + c.k_dd * d[2]).max(0.0) * s,
        };
        (g, d)
    }

    /// The table inputs `(E, EC) = (−Ke·e, −Kec·ė)` clamped to [−3, 3] (see the sign handling
    /// in the module docs).
    #[inline]
    pub fn table_inputs(&self, e: f64, edot: f64) -> (f64, f64) {
        (
            scheduler::clamp_universe(-self.cfg.ke * e),
            scheduler::clamp_universe(-self.cfg.kec * edot),
        )
    }

    /// `[ΔKp, ΔKi, ΔKd]` of the last step.
    pub fn delta(&self) -> [f64; 3] {
        self.delta
    }

    /// The configuration.
    pub fn config(&self) -> &FuzzyPidConfig {
        &self.cfg
    }

    /// The scheduler (full inference, rule surfaces).
    pub fn scheduler(&self) -> &FuzzyScheduler {
        &self.scheduler
    }

    /// The query table, if one is in use.
    pub fn query_table(&self) -> Option<&QueryTable> {
        self.table.as_ref()
    }

    /// The PID states.
    pub fn core(&self) -> &PidCore {
        &self.core
    }
}

impl Controller for FuzzyPid {
    #[inline]
    fn step(&mut self, input: &ControlInput) -> f64 {
        let e = input.error_n;
        let edot = self.core.peek_derivative(e);
        let (g, d) = self.schedule(e, edot);
        self.gains = g;
        self.delta = d;
        self.core.update(e, g)
    }

    /// Zero PID states; the reported gains return to those scheduled at `e = 0, ė = 0`.
    fn reset(&mut self) {
        self.core.reset();
        let (g, d) = self.schedule(0.0, 0.0);
        self.gains = g;
        self.delta = d;
    }

    /// The scheduled gains of the last step (after clamping at 0 and `gain_scale`).
    fn gains(&self) -> Option<Gains> {
        Some(self.gains)
    }
}
