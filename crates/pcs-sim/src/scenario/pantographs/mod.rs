//! The pantograph models of the scenario, one file each, and the one table that registers them.
//!
//! A model's file here holds its whole scenario face: its presets' values and sources, its rows
//! of the field table ([`crate::scenario::schema::FIELDS`]) and its sections' docs, its checks
//! that relate keys, and its builder from the scenario (user units become SI there), with its
//! tests; the model itself (its equations, state and linearisation) is `pcs-model`'s
//! (`pcs_model::pantograph`, one file and one line of its `models!` table). It implements
//! [`ModelEntry`] for a unit struct `Entry`. The [`pantographs!`] table below then generates,
//! from one line per model, [`PantographPreset`] (every preset of every model, with its scenario
//! name, in [`PantographPreset::ALL`] and [`PantographPreset::NAMES`]), [`PantographConfig`] (the
//! common keys of `[pantograph]` and the fields the line names), the field table's and the
//! template's parts of the models ([`FIELD_PARTS`], [`SECTION_PARTS`]), the presets' sources and
//! lines of `pcsim presets`, the checks ([`check`], [`check_plant`]) and the build dispatch
//! ([`build`]).

use crate::scenario::schema::Field;
use crate::scenario::{Scenario, ScenarioError};
use crate::SimError;
use pcs_model::pantograph::Pantograph;
use serde::{Deserialize, Serialize};

/// A pantograph model's scenario face, implemented by the `Entry` of its file.
pub trait ModelEntry {
    /// Its rows of the field table, in template order (empty: no key of its own).
    const FIELDS: &'static [Field] = &[];
    /// Its sections with what each is, in template order (`(dotted section, doc)`).
    const SECTIONS: &'static [(&'static str, &'static str)] = &[];
    /// Where the values of its preset `p` come from.
    fn source(p: PantographPreset) -> &'static str;
    /// The lines of `pcsim presets` under its preset `p`'s name and source.
    fn describe(p: PantographPreset, out: &mut String);
    /// Its keys left as they are when the scenario's preset is another model's (the first one
    /// set is the error); run before the chosen model's [`ModelEntry::check`].
    fn check_unset(_s: &Scenario) -> Result<(), ScenarioError> {
        Ok(())
    }
    /// Its checks that relate keys (each key's own range is the field table's), when the
    /// scenario's preset is one of its own.
    fn check(_s: &Scenario) -> Result<(), ScenarioError> {
        Ok(())
    }
    /// What the plant needs of the whole scenario with this model (where the control acts, the
    /// loads), when the preset is one of its own; returns the head's mass, kg, which the
    /// time-step limit takes.
    fn check_plant(s: &Scenario) -> Result<f64, ScenarioError>;
    /// Builds it from a validated scenario whose preset is one of its own.
    fn build(s: &Scenario) -> Result<Pantograph, SimError>;
}

/// The pantograph table: generates [`PantographPreset`], [`PantographConfig`], the models' rows
/// of the field table, the presets' sources and lines, the checks and the build dispatch from
/// one line per model:
/// `module [Preset = "scenario-name", ...] { field: Type, ... };`
/// (each preset with its doc; the braces only for a model with keys of its own, which become
/// fields of `[pantograph]` with their attributes; the first preset of the first line is the
/// default).
/// A model's own section left as it is (`value` equal to its default) when the scenario's
/// preset is another model's: the first key set (`section.key`) is the error, which names the
/// `owner` preset that takes it. For [`ModelEntry::check_unset`].
pub(crate) fn section_unset<T: Serialize + PartialEq + Default>(
    s: &Scenario,
    section: &str,
    owner: &str,
    value: &T,
) -> Result<(), ScenarioError> {
    if *value == T::default() {
        return Ok(());
    }
    let key = crate::scenario::validate::first_difference(value, &T::default());
    // The value as set (a number as the other messages show it).
    let shown = match toml::Value::try_from(value)
        .ok()
        .as_ref()
        .and_then(|t| t.get(&key))
    {
        Some(toml::Value::Float(x)) => crate::scenario::validate::show(*x),
        Some(v) => v.to_string(),
        None => "(set)".into(),
    };
    Err(ScenarioError::field(
        &format!("{section}.{key}"),
        shown,
        format!(
            "only for pantograph.preset = \"{owner}\", not for pantograph.preset = \"{}\" \
             (remove it, or choose the {owner} preset)",
            s.pantograph.preset.name()
        ),
    ))
}

/// The first of a model's presets (a helper of [`pantographs!`]).
macro_rules! first_preset {
    ($first:ident $(, $rest:ident)*) => {
        PantographPreset::$first
    };
}

macro_rules! pantographs {
    ($(
        $module:ident [$($(#[$pdoc:meta])* $preset:ident = $pname:literal),+ $(,)?]
            $({ $($(#[$fattr:meta])* $field:ident : $Field:ty),+ $(,)? })?;
    )+) => {
        $(pub mod $module;)+

        /// A named pantograph (`pantograph.preset`); the first is the default.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
        pub enum PantographPreset {
            $($($(#[$pdoc])* #[serde(rename = $pname)] $preset,)+)+
        }

        impl Default for PantographPreset {
            fn default() -> Self {
                PantographPreset::ALL[0]
            }
        }

        impl PantographPreset {
            /// Every pantograph preset, in the order `pcsim presets` lists them.
            pub const ALL: [PantographPreset; [$($($pname),+),+].len()] =
                [$($(PantographPreset::$preset),+),+];

            /// The names used in scenario files, in the order of [`PantographPreset::ALL`].
            pub const NAMES: [&'static str; [$($($pname),+),+].len()] = [$($($pname),+),+];

            /// The first preset of each model, in table order: one pantograph per model (the
            /// analysis test checks each model's linearisation on it).
            pub const MODELS: [PantographPreset; [$(stringify!($module)),+].len()] =
                [$(first_preset!($($preset),+)),+];

            /// The name used in scenario files.
            pub fn name(self) -> &'static str {
                Self::NAMES[self as usize]
            }

            /// Where the values come from.
            pub fn source(self) -> &'static str {
                match self {
                    $($(PantographPreset::$preset)|+ => <$module::Entry as ModelEntry>::source(self),)+
                }
            }

            /// The name of its model: its module in the pantograph table (`"lumped"`,
            /// `"multibody"`, ...).
            pub fn model(self) -> &'static str {
                match self {
                    $($(PantographPreset::$preset)|+ => stringify!($module),)+
                }
            }

            /// Its model's own sections (`(dotted section, doc)`; none for a model whose keys
            /// are `[pantograph]`'s).
            pub fn sections(self) -> &'static [(&'static str, &'static str)] {
                match self {
                    $($(PantographPreset::$preset)|+ => <$module::Entry as ModelEntry>::SECTIONS,)+
                }
            }

            /// Its lines of `pcsim presets` under its name and source.
            pub fn describe(self, out: &mut String) {
                match self {
                    $($(PantographPreset::$preset)|+ => <$module::Entry as ModelEntry>::describe(self, out),)+
                }
            }
        }

        /// The field table's rows of each model, in table order.
        pub const FIELD_PARTS: &[&[Field]] = &[$(<$module::Entry as ModelEntry>::FIELDS),+];

        /// The sections of each model, in table order.
        pub const SECTION_PARTS: &[&[(&str, &str)]] =
            &[$(<$module::Entry as ModelEntry>::SECTIONS),+];

        /// The keys of every other model than the preset's left unset (in table order), then
        /// the preset's model's checks that relate keys. A model's own sections apply to every
        /// pantograph of the train, so they are not refused when a trailing entry of
        /// `train.pantographs` takes one of its presets (that entry's scenario runs the model's
        /// checks); keys of `[pantograph]` itself (the lumped arrays) are the leading one's.
        pub fn check(s: &Scenario) -> Result<(), ScenarioError> {
            $(
                let is_own = |p: PantographPreset| matches!(p, $(PantographPreset::$preset)|+);
                let behind = !<$module::Entry as ModelEntry>::SECTIONS.is_empty()
                    && s.train.pantographs.iter().skip(1).filter_map(|e| e.preset).any(is_own);
                if !is_own(s.pantograph.preset) && !behind {
                    <$module::Entry as ModelEntry>::check_unset(s)?;
                }
            )+
            match s.pantograph.preset {
                $($(PantographPreset::$preset)|+ => <$module::Entry as ModelEntry>::check(s),)+
            }
        }

        /// What the plant needs of the scenario with the preset's model; returns the head's
        /// mass, kg.
        pub fn check_plant(s: &Scenario) -> Result<f64, ScenarioError> {
            match s.pantograph.preset {
                $($(PantographPreset::$preset)|+ => <$module::Entry as ModelEntry>::check_plant(s),)+
            }
        }

        /// Builds the pantograph of the scenario's preset (`pantograph.preset`).
        pub fn build(s: &Scenario) -> Result<Pantograph, SimError> {
            match s.pantograph.preset {
                $($(PantographPreset::$preset)|+ => <$module::Entry as ModelEntry>::build(s),)+
            }
        }

        /// `[pantograph]`: a preset, the static uplift, and the keys of each model of the
        /// pantograph table.
        #[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
        #[serde(deny_unknown_fields, default)]
        pub struct PantographConfig {
            /// The pantograph model.
            pub preset: PantographPreset,
            /// Static uplift force, N (absent: the target f0 = 70 + 0.00097 v²).
            #[serde(skip_serializing_if = "Option::is_none")]
            pub uplift_n: Option<f64>,
            $($($(
                $(#[$fattr])*
                pub $field: $Field,
            )+)?)+
        }
    };
}

pantographs! {
    lumped [
        /// DSA250 three-mass lumped model (the default for now).
        Dsa250 = "dsa250",
        /// DSA380 three-mass lumped model.
        Dsa380 = "dsa380",
        /// TSG18F three-mass lumped model.
        Tsg18f = "tsg18f",
        /// The EN 50318:2002 two-mass reference pantograph.
        En50318 = "en50318",
    ] {
        /// Lumped masses from head down, kg (absent: the preset's).
        #[serde(skip_serializing_if = "Option::is_none")]
        masses_kg: Option<Vec<f64>>,
        /// Lumped stiffnesses, N/m (absent: the preset's).
        #[serde(skip_serializing_if = "Option::is_none")]
        stiffness_n_per_m: Option<Vec<f64>>,
        /// Lumped dampings, N s/m (absent: the preset's).
        #[serde(skip_serializing_if = "Option::is_none")]
        damping_n_s_per_m: Option<Vec<f64>>,
    };
    multibody [
        /// The paper's multibody frame (§2.1, Eq. 1); its parameters live in `pcs-model`.
        Multibody = "multibody",
    ] {
        /// `[pantograph.multibody]`: every parameter of the multibody pantograph (paper §2.1,
        /// Eq. 1), used with `preset = "multibody"`: the model's own design type, whose
        /// defaults are the documented DSA250-class design of `docs/multibody.md`. The
        /// air-spring uplift is `pantograph.uplift_n` (less the aerodynamic force on the head).
        multibody: MultibodyDesign,
    };
    one_mass [
        /// A head on a spring and a damper to the roof.
        OneMass = "one-mass",
    ] {
        /// `[pantograph.one_mass]`: the one-mass pantograph's mass, spring and damper.
        one_mass: pcs_model::pantograph::one_mass::OneMassDesign,
    };
}

// `[pantograph.multibody]` is the model's design type, read through pcs-model's `serde` feature.
use pcs_model::pantograph::multibody::MultibodyDesign;

#[cfg(test)]
mod tests {
    use super::*;

    /// The serde name of every preset is its name in the table.
    #[test]
    fn serde_names_are_the_table_names() {
        for (p, n) in PantographPreset::ALL.iter().zip(PantographPreset::NAMES) {
            assert_eq!(toml::Value::try_from(p).unwrap().as_str(), Some(n));
            assert_eq!(p.name(), n);
        }
        assert_eq!(PantographPreset::default(), PantographPreset::Dsa250);
        assert_eq!(PantographPreset::En50318.model(), "lumped");
        assert_eq!(PantographPreset::Multibody.model(), "multibody");
        assert_eq!(PantographPreset::OneMass.model(), "one_mass");
    }
}
