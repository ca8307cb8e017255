//! Helpers shared by the FMU's test files (each includes this module with `mod common;`).

use pcs_sim::scenario::Scenario;
use pcsim_fmu::model;
use std::path::PathBuf;

/// A fresh resources folder `<temp>/pcsim-fmu-<test file>-<pid>-<tag>` holding the scenario of
/// the overrides `sets`, as `pcsim fmu` writes it into the FMU.
pub fn resources(tag: &str, sets: &[(&str, &str)]) -> PathBuf {
    let test = env!("CARGO_CRATE_NAME");
    let dir = std::env::temp_dir().join(format!("pcsim-fmu-{test}-{}-{tag}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let s = Scenario::from_toml_with_overrides(None, sets).unwrap();
    std::fs::write(dir.join(model::SCENARIO_FILE), s.to_commented_toml()).unwrap();
    dir
}
