//! `pcsim fmu`: the plant of a scenario as an FMI 2.0 Co-Simulation FMU (docs/fmu.md).
//!
//! The FMU is a zip of `modelDescription.xml` (from [`pcsim_fmu::model`]), the FMU binary
//! `binaries/linux64/pcsim_plant.so` and `resources/scenario.toml` (the scenario with the
//! `--set` overrides applied, as commented TOML). The binary is the `pcsim-fmu` crate's
//! library, which `cargo build --release` builds next to the `pcsim` executable; `pcsim fmu`
//! takes it from there (or from `--binary`).

use crate::common::{CliError, ScenarioArgs};
use crate::formats::zip::StoredZip;
use anyhow::Context;
use pcsim_fmu::model;
use std::path::{Path, PathBuf};

/// Options of `pcsim fmu`.
#[derive(Debug, clap::Args)]
pub struct FmuArgs {
    /// The scenario the FMU is built with (written to its resources).
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// The FMU file to write (e.g. pantograph.fmu).
    #[arg(long)]
    pub out: PathBuf,
    /// The FMU binary (Linux: libpcsim_fmu.so); by default the one next to the pcsim
    /// executable, where `cargo build --release` puts it.
    #[arg(long, value_name = "FILE")]
    pub binary: Option<PathBuf>,
}

/// The file name of the FMU binary as cargo builds it.
const LIB_NAME: &str = "libpcsim_fmu.so";

fn find_binary(given: Option<&Path>) -> Result<PathBuf, CliError> {
    if let Some(p) = given {
        if p.is_file() {
            return Ok(p.to_path_buf());
        }
        return Err(CliError::Input(format!(
            "--binary {}: no such file (the FMU binary is {LIB_NAME}, built by `cargo build \
             --release`)",
            p.display()
        )));
    }
    let exe = std::env::current_exe().context("locating the pcsim executable")?;
    let dir = exe.parent().unwrap_or(Path::new("."));
    let p = dir.join(LIB_NAME);
    if p.is_file() {
        Ok(p)
    } else {
        Err(CliError::Other(anyhow::anyhow!(
            "the FMU binary {LIB_NAME} is not next to the pcsim executable (in {}): build it \
             with `cargo build --release` (it builds pcsim and the FMU binary together) or \
             name it with --binary FILE",
            dir.display()
        )))
    }
}

/// Writes the FMU.
pub fn fmu(a: &FmuArgs) -> Result<(), CliError> {
    let s = a.scenario.load()?;
    if s.pantograph_count() > 1 {
        return Err(CliError::Input(format!(
            "scenario field `train.pantographs` = {} entries is out of range: the FMU is the plant \
             of one pantograph with its sensor and actuator; run a scenario with several \
             pantographs with `pcsim run`",
            s.train.pantographs.len()
        )));
    }
    if a.out.extension() != Some(std::ffi::OsStr::new("fmu")) {
        return Err(CliError::Input(format!(
            "--out {}: an FMU file name ends in .fmu",
            a.out.display()
        )));
    }
    let lib_path = find_binary(a.binary.as_deref())?;
    let lib = std::fs::read(&lib_path)
        .with_context(|| format!("reading the FMU binary {}", lib_path.display()))?;
    if !lib.starts_with(b"\x7fELF") {
        return Err(CliError::Input(format!(
            "{} is not a Linux shared library (ELF)",
            lib_path.display()
        )));
    }
    let description = model::model_description(&s);
    let scenario = format!(
        "# The scenario of this FMU (written by pcsim fmu). The FMU's parameters speed_kmh,\n\
         # sensor_delay_ms, actuator_delay_ms and torque_limit_nm override the keys they name.\n\n{}",
        s.to_commented_toml()
    );
    if let Some(dir) = a.out.parent().filter(|d| !d.as_os_str().is_empty()) {
        crate::io::ensure_dir(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    crate::io::atomic_write_with(&a.out, |w| {
        let mut zip = StoredZip::new(w, false);
        zip.add_bytes("modelDescription.xml", description.as_bytes())?;
        zip.add_bytes(
            &format!("binaries/linux64/{}.so", model::MODEL_IDENTIFIER),
            &lib,
        )?;
        zip.add_bytes(
            &format!("resources/{}", model::SCENARIO_FILE),
            scenario.as_bytes(),
        )?;
        zip.finish()
    })
    .with_context(|| format!("writing {}", a.out.display()))?;
    println!(
        "wrote {} (FMI 2.0 Co-Simulation, Ts = {} s, stop time {} s, binary {})",
        a.out.display(),
        s.sample_time_s(),
        model::stop_time_s(&s),
        lib_path.display()
    );
    Ok(())
}
