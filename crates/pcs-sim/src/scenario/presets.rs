//! Catenary presets as data, with their sources, and the text of `pcsim presets` (the
//! pantograph presets are in their models' files, `super::pantographs`).
//!
//! Every value here is copied from its source's tables; `tests/scenario.rs` checks each number
//! against those tables, so a typo here fails a test. Each preset's `source()` names its primary
//! source with the kind (journal, thesis, standard) and year, or says that none is established.

use super::PantographPreset;
use pcs_model::catenary::CatenaryProperties;
use serde::{Deserialize, Serialize};

/// A named rigid-catenary parameter set (`catenary.preset`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CatenaryPreset {
    /// Hu et al., Eng. Struct. 343 (2025) 121221, case 1: stiff suspension.
    #[serde(rename = "hu2025-case1")]
    Hu2025Case1,
    /// Hu et al., Eng. Struct. 343 (2025) 121221, case 2 (the default).
    #[default]
    #[serde(rename = "hu2025-case2")]
    Hu2025Case2,
    /// Chen Long, PhD thesis, Southwest Jiaotong University, 2024.
    #[serde(rename = "chen2024")]
    Chen2024,
}

impl CatenaryPreset {
    /// Every catenary preset, in the order `pcsim presets` lists them.
    pub const ALL: [CatenaryPreset; 3] = [
        CatenaryPreset::Hu2025Case1,
        CatenaryPreset::Hu2025Case2,
        CatenaryPreset::Chen2024,
    ];

    /// The name used in scenario files.
    pub fn name(self) -> &'static str {
        match self {
            CatenaryPreset::Hu2025Case1 => "hu2025-case1",
            CatenaryPreset::Hu2025Case2 => "hu2025-case2",
            CatenaryPreset::Chen2024 => "chen2024",
        }
    }

    /// The preset's physical values; the support mass, the joints and the Rayleigh damping
    /// are the same in every preset (the model's default line's).
    pub fn values(self) -> CatenaryProperties {
        let (span_m, rho_a_kg_per_m, ei_n_m2, k_eq_n_per_m) = match self {
            CatenaryPreset::Hu2025Case1 => (8.0, 8.1, 1.7e5, 6.7e7),
            CatenaryPreset::Hu2025Case2 => (8.5, 7.1, 2.7e5, 6.0e5),
            CatenaryPreset::Chen2024 => (8.0, 7.25, 2.69e5, 6.0e4),
        };
        CatenaryProperties {
            span_m,
            rho_a_kg_per_m,
            ei_n_m2,
            k_eq_n_per_m,
            ..CatenaryProperties::default()
        }
    }

    /// Where the values come from.
    pub fn source(self) -> &'static str {
        match self {
            CatenaryPreset::Hu2025Case1 => {
                "journal: Hu et al., Engineering Structures 343 (2025) 121221, case 1 (cited \
                 as the primary source; the values were not checked against the paper here)"
            }
            CatenaryPreset::Hu2025Case2 => {
                "journal: Hu et al., Engineering Structures 343 (2025) 121221, case 2 (cited \
                 as the primary source; the values were not checked against the paper here)"
            }
            CatenaryPreset::Chen2024 => {
                "thesis: Chen Long, PhD thesis, Southwest Jiaotong University (2024) (cited as \
                 the primary source; the values were not checked against the thesis here)"
            }
        }
    }
}

/// The text of `pcsim presets`: every preset with its values and source.
pub fn presets_table() -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(s, "Catenary presets (catenary.preset)");
    let _ = writeln!(
        s,
        "  {:<14} {:>8} {:>10} {:>10} {:>12} {:>7} {:>9} {:>9} {:>9} {:>8}  source",
        "name",
        "span_m",
        "rhoA_kg/m",
        "EI_N_m2",
        "k_eq_N/m",
        "m_eq_kg",
        "joint_kg",
        "joint_m",
        "alpha_1/s",
        "beta_s"
    );
    for p in CatenaryPreset::ALL {
        let v = p.values();
        let default = if p == CatenaryPreset::default() {
            " (default)"
        } else {
            ""
        };
        let _ = writeln!(
            s,
            "  {:<14} {:>8} {:>10} {:>10e} {:>12e} {:>7} {:>9} {:>9} {:>9} {:>8e}  {}{}",
            p.name(),
            v.span_m,
            v.rho_a_kg_per_m,
            v.ei_n_m2,
            v.k_eq_n_per_m,
            v.m_eq_kg,
            v.joint_mass_kg,
            v.joint_spacing_m,
            v.rayleigh_alpha_per_s,
            v.rayleigh_beta_s,
            p.source(),
            default
        );
    }
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "Pantograph presets (pantograph.preset; lumped: index 1 = head, the last on the roof)"
    );
    for p in PantographPreset::ALL {
        let default = if p == PantographPreset::default() {
            " (default)"
        } else {
            ""
        };
        let _ = writeln!(s, "  {}{}: {}", p.name(), default, p.source());
        p.describe(&mut s);
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_match_serde_names() {
        for p in CatenaryPreset::ALL {
            let v = toml::Value::try_from(p).unwrap();
            assert_eq!(v.as_str(), Some(p.name()));
        }
        for p in PantographPreset::ALL {
            let v = toml::Value::try_from(p).unwrap();
            assert_eq!(v.as_str(), Some(p.name()));
        }
    }

    #[test]
    fn table_lists_every_preset_and_source() {
        let t = presets_table();
        for p in CatenaryPreset::ALL {
            assert!(t.contains(p.name()) && t.contains(p.source()));
        }
        for p in PantographPreset::ALL {
            assert!(t.contains(p.name()) && t.contains(p.source()));
        }
        assert!(t.contains("53415.8 / 6754.2 / 40687"));
    }
}
