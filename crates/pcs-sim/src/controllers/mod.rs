//! The controllers of the scenario, one file each, and the one table that registers them.
//!
//! A controller's file holds its whole scenario face: its parameter sections (serde structs with
//! their `Default`, fields of `[control]`), its rows of the field table
//! ([`crate::scenario::schema::FIELDS`]) and its sections' docs, its checks that relate keys,
//! and its builder from the scenario (user units become SI there), with its tests; the algorithm
//! itself is `pcs-control`'s, or lives in the file when nothing else needs it. It implements
//! [`ControllerEntry`] for a unit struct `Entry`. The [`controllers!`] table below then
//! generates, from one line per controller, [`ControllerKind`] (its variant, scenario name and
//! label, in [`ControllerKind::ALL`], [`ControllerKind::NAMES`] and [`ControllerKind::LABELS`]),
//! [`ControlConfig`] (the fixed keys of `[control]` and one field per section the line names),
//! the field table's and the template's sections of the controllers ([`FIELD_PARTS`],
//! [`SECTION_PARTS`]), the cross-key checks ([`check`]) and the build dispatch ([`build`]).

use crate::scenario::schema::Field;
use crate::scenario::{ActsOn, DelayStart, Scenario, ScenarioError};
use crate::SimError;
use pcs_control::line_maps::LineMaps;
use pcs_control::repetitive::ResponsePoint;
use pcs_control::Controller;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// What a controller needs of the plant beyond the scenario, which its caller identifies or
/// learns and hands over ([`Handed`]): building a controller never simulates.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Needs {
    /// Nothing: it can run on each of several pantographs.
    Nothing,
    /// The identified step response (`identify`), and so `[control.dmc]`.
    StepResponse,
    /// The plant's frequency response and, for trip learning, learned line maps (`tuning`,
    /// `learn`).
    FrequencyResponse,
}

/// The models a caller hands to a controller's builder (see [`Needs`]); each `None` unless the
/// controller needs it.
#[derive(Debug, Clone, Copy, Default)]
pub struct Handed<'a> {
    /// The identified step response, N per N m every Ts (the DMC controllers).
    pub step_response: Option<&'a [f64]>,
    /// The plant's torque → force response (the repetitive controller).
    pub response: Option<&'a [ResponsePoint]>,
    /// Learned line maps (the repetitive controller's trip learning).
    pub maps: Option<&'a Arc<LineMaps>>,
}

/// A controller's scenario face, implemented by the `Entry` of its file.
pub trait ControllerEntry {
    /// What it needs handed over beyond the scenario.
    const NEEDS: Needs = Needs::Nothing;
    /// Whether it predicts with the DMC, reading `[control.dmc]`'s prediction and control
    /// horizons (so that their checks apply to it); every `Needs::StepResponse` controller reads
    /// the model horizon.
    const PREDICTS_WITH_DMC: bool = false;
    /// Its rows of the field table, in template order (empty: it has no section of its own).
    const FIELDS: &'static [Field] = &[];
    /// Its sections with what each is, in template order (`(dotted section, doc)`).
    const SECTIONS: &'static [(&'static str, &'static str)] = &[];
    /// Its checks that relate keys (each key's own range is the field table's); run by
    /// [`Scenario::validate`] whatever the controller, in table order.
    fn check(_s: &Scenario) -> Result<(), ScenarioError> {
        Ok(())
    }
    /// Builds it from a validated scenario and what its caller handed over.
    fn build(s: &Scenario, handed: &Handed) -> Result<Box<dyn Controller>, SimError>;
}

/// The controller table: generates [`ControllerKind`], [`ControlConfig`], the sections' rows of
/// the field table, the checks and the build dispatch from one line per controller:
/// `Variant = "scenario-name", "label" => module { section_field: SectionType, ... };`
/// (the braces only for a controller with sections of its own; the first line is the default).
macro_rules! controllers {
    ($(
        $(#[$doc:meta])*
        $variant:ident = $name:literal, $label:literal => $module:ident
            $({ $($section:ident : $Section:ident),+ $(,)? })?;
    )+) => {
        $(pub mod $module;)+
        $($($(pub use self::$module::$Section;)+)?)+

        /// The controller (`control.controller`); the first is the default.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
        pub enum ControllerKind {
            $($(#[$doc])* #[serde(rename = $name)] $variant,)+
        }

        impl Default for ControllerKind {
            fn default() -> Self {
                ControllerKind::ALL[0]
            }
        }

        impl ControllerKind {
            /// Every controller, in documentation order.
            pub const ALL: [ControllerKind; [$($name),+].len()] = [$(ControllerKind::$variant),+];

            /// The names used in scenario files, in the order of [`ControllerKind::ALL`].
            pub const NAMES: [&'static str; [$($name),+].len()] = [$($name),+];

            /// The names in tables, figures and reports, in the order of [`ControllerKind::ALL`].
            pub const LABELS: [&'static str; [$($name),+].len()] = [$($label),+];

            /// What each needs handed over, in the order of [`ControllerKind::ALL`].
            const NEEDS: [Needs; [$($name),+].len()] =
                [$(<$module::Entry as ControllerEntry>::NEEDS),+];

            /// What this controller needs handed over beyond the scenario.
            pub fn needs(self) -> Needs {
                Self::NEEDS[self as usize]
            }

            /// Whether each predicts with the DMC, in the order of [`ControllerKind::ALL`].
            const PREDICTS_WITH_DMC: [bool; [$($name),+].len()] =
                [$(<$module::Entry as ControllerEntry>::PREDICTS_WITH_DMC),+];

            /// Whether this controller predicts with the DMC (and so reads
            /// `control.dmc.prediction_horizon` and `control.dmc.control_horizon`).
            pub fn predicts_with_dmc(self) -> bool {
                Self::PREDICTS_WITH_DMC[self as usize]
            }
        }

        /// The field table's rows of each controller, in table order.
        pub const FIELD_PARTS: &[&[Field]] = &[$(<$module::Entry as ControllerEntry>::FIELDS),+];

        /// The sections of each controller, in table order.
        pub const SECTION_PARTS: &[&[(&str, &str)]] =
            &[$(<$module::Entry as ControllerEntry>::SECTIONS),+];

        /// Every controller's checks that relate keys, in table order (whatever the controller).
        pub fn check(s: &Scenario) -> Result<(), ScenarioError> {
            $(<$module::Entry as ControllerEntry>::check(s)?;)+
            Ok(())
        }

        /// Builds the scenario's controller (`control.controller`) with what its caller handed
        /// over.
        pub fn build(s: &Scenario, handed: &Handed) -> Result<Box<dyn Controller>, SimError> {
            match s.control.controller {
                $(ControllerKind::$variant => <$module::Entry as ControllerEntry>::build(s, handed),)+
            }
        }

        /// `[control]`: controller, sampling, delays, actuator and sensor, and one field per
        /// section of the controllers' table.
        #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
        #[serde(deny_unknown_fields, default)]
        pub struct ControlConfig {
            /// Which controller runs.
            pub controller: ControllerKind,
            /// Controller sample time Ts, ms.
            pub sample_time_ms: f64,
            /// Sensor (input) delay τs, ms; a multiple of the sample time.
            pub sensor_delay_ms: f64,
            /// Actuator (output) delay τa, ms; a multiple of the sample time.
            pub actuator_delay_ms: f64,
            /// Factor applied to the controller output (dimensionless).
            pub gain_scale: f64,
            /// Proportional gain Kp, N m per N.
            pub kp: f64,
            /// Integral gain Ki, N m per (N s).
            pub ki: f64,
            /// Derivative gain Kd, N m per (N/s).
            pub kd: f64,
            /// Time constant of the derivative's first-order filter, ms (absent: the
            /// controller's default).
            #[serde(skip_serializing_if = "Option::is_none")]
            pub derivative_filter_ms: Option<f64>,
            /// Where the control acts.
            pub acts_on: ActsOn,
            /// Lever converting torque to force on a lumped mass, m (absent: ∂y_head/∂θ of the
            /// multibody model).
            #[serde(skip_serializing_if = "Option::is_none")]
            pub lever_m: Option<f64>,
            /// First-order actuator lag, ms (0: off).
            pub actuator_time_constant_ms: f64,
            /// Saturation of the control torque, N m (absent: off).
            #[serde(skip_serializing_if = "Option::is_none")]
            pub torque_limit_nm: Option<f64>,
            /// Standard deviation of Gaussian sensor noise, N (0: off).
            pub sensor_noise_n: f64,
            /// Seed of the sensor noise.
            pub noise_seed: u64,
            /// Cutoff of the sensor's anti-alias low-pass, Hz (absent: off).
            #[serde(skip_serializing_if = "Option::is_none")]
            pub anti_alias_hz: Option<f64>,
            /// What the sensor delay line holds before its first measurement arrives (absent:
            /// the static state, [`DelayStart::Static`]).
            #[serde(skip_serializing_if = "Option::is_none")]
            pub delay_start: Option<DelayStart>,
            $($($(
                #[doc = concat!("`[control.", stringify!($section), "]`.")]
                pub $section: $Section,
            )+)?)+
        }

        impl Default for ControlConfig {
            fn default() -> Self {
                ControlConfig {
                    controller: ControllerKind::default(),
                    sample_time_ms: 1.0,
                    sensor_delay_ms: 0.0,
                    actuator_delay_ms: 0.0,
                    gain_scale: 1.0,
                    kp: 3.7,
                    ki: 7.5,
                    kd: 0.0049,
                    derivative_filter_ms: None,
                    acts_on: ActsOn::default(),
                    lever_m: None,
                    actuator_time_constant_ms: 0.0,
                    torque_limit_nm: None,
                    sensor_noise_n: 0.0,
                    noise_seed: 1,
                    anti_alias_hz: None,
                    delay_start: None,
                    $($($($section: $Section::default(),)+)?)+
                }
            }
        }
    };
}

controllers! {
    /// No active control (passive pantograph).
    None = "none", "no control" => none;
    /// PID, paper Eq. (6).
    Pid = "pid", "PID" => pid;
    /// Fuzzy adaptive PID with the traditional rule tables.
    FuzzyPid = "fuzzy-pid", "fuzzy PID" => fuzzy_pid { fuzzy: FuzzyConfig };
    /// Fuzzy adaptive PID with the paper's improved ΔKp rules (Table 1).
    ImprovedFuzzyPid = "improved-fuzzy-pid", "improved fuzzy PID" => improved_fuzzy_pid;
    /// Dynamic matrix control, paper Eqs. (8)–(14).
    Dmc = "dmc", "DMC" => dmc { dmc: DmcConfig };
    /// DMC feeding the improved fuzzy PID (paper Fig. 12).
    DmcFuzzyPid = "dmc-fuzzy-pid", "DMC-Fuzzy-PID" => dmc_fuzzy_pid;
    /// Trip-to-trip (or online) learning, beyond the paper (`docs/beyond.md`); settings in
    /// `[control.repetitive]` and `[control.ilc]`.
    Repetitive = "repetitive", "repetitive" => repetitive {
        repetitive: RepetitiveConfig, ilc: IlcConfig
    };
    /// Lead–lag compensator (`pcs_control::lead_lag`); settings in `[control.lead_lag]`.
    LeadLag = "lead-lag", "lead-lag" => lead_lag { lead_lag: LeadLagConfig };
    /// PI around a Smith predictor on the identified step response; settings in `[control.smith]`.
    SmithPi = "smith-pi", "Smith PI" => smith_pi { smith: SmithConfig };
}

impl ControllerKind {
    /// The name used in scenario files.
    pub fn name(self) -> &'static str {
        Self::NAMES[self as usize]
    }

    /// The name in tables, figures and reports.
    pub fn label(self) -> &'static str {
        Self::LABELS[self as usize]
    }

    /// Whether this controller needs the plant's frequency response (and so
    /// `[control.repetitive]`).
    pub fn uses_response(self) -> bool {
        self.needs() == Needs::FrequencyResponse
    }

    /// Whether this controller uses a DMC predictor (and so `[control.dmc]`).
    pub fn uses_dmc(self) -> bool {
        self.needs() == Needs::StepResponse
    }
}

const PER_PANTOGRAPH_COUNT: usize = {
    let mut n = 0;
    let mut i = 0;
    while i < ControllerKind::ALL.len() {
        if matches!(ControllerKind::NEEDS[i], Needs::Nothing) {
            n += 1;
        }
        i += 1;
    }
    n
};

/// The controllers that can run on each of several pantographs: those that need no model of
/// the plant (no identified step or frequency response, no learning trips), in table order.
pub const PER_PANTOGRAPH_CONTROLLERS: [ControllerKind; PER_PANTOGRAPH_COUNT] = {
    let mut out = [ControllerKind::None; PER_PANTOGRAPH_COUNT];
    let (mut i, mut j) = (0, 0);
    while i < ControllerKind::ALL.len() {
        if matches!(ControllerKind::NEEDS[i], Needs::Nothing) {
            out[j] = ControllerKind::ALL[i];
            j += 1;
        }
        i += 1;
    }
    out
};

/// The error of a controller built without the step response or frequency response it needs.
fn missing(kind: ControllerKind, what: &str) -> SimError {
    SimError::field("control.controller", kind.name(), what)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The serde name of every controller is its name in the table.
    #[test]
    fn serde_names_are_the_table_names() {
        for (k, n) in ControllerKind::ALL.iter().zip(ControllerKind::NAMES) {
            assert_eq!(crate::scenario::enum_name(k), n);
            assert_eq!(k.name(), n);
        }
        assert_eq!(ControllerKind::default(), ControllerKind::None);
    }

    /// The controllers that need no model are those the table marks so.
    #[test]
    fn per_pantograph_controllers_need_nothing() {
        for k in ControllerKind::ALL {
            assert_eq!(
                PER_PANTOGRAPH_CONTROLLERS.contains(&k),
                k.needs() == Needs::Nothing,
                "{}",
                k.name()
            );
        }
    }
}
