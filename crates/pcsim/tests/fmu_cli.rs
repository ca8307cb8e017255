//! `pcsim fmu`: the archive holds the model description, the binary and the scenario; bad
//! options are refused before anything is written.

use std::path::PathBuf;
use std::process::Command;

fn pcsim() -> Command {
    common::command()
}

mod common;
use common::scratch as tmp;

/// The names of a zip's members, read from its central directory.
fn members(z: &[u8]) -> Vec<String> {
    let u16_at = |i: usize| u16::from_le_bytes([z[i], z[i + 1]]) as usize;
    let u32_at = |i: usize| u32::from_le_bytes(z[i..i + 4].try_into().unwrap()) as usize;
    let e = z.len() - 22;
    assert_eq!(u32_at(e), 0x0605_4b50);
    let (n, mut p) = (u16_at(e + 10), u32_at(e + 16));
    let mut out = Vec::new();
    for _ in 0..n {
        let (nl, xl, cl) = (u16_at(p + 28), u16_at(p + 30), u16_at(p + 32));
        out.push(String::from_utf8(z[p + 46..p + 46 + nl].to_vec()).unwrap());
        p += 46 + nl + xl + cl;
    }
    out
}

#[test]
fn writes_the_fmu_with_its_three_parts() {
    let d = tmp("ok");
    let out = d.join("p.fmu");
    let lib = PathBuf::from(env!("CARGO_BIN_EXE_pcsim")).with_file_name("libpcsim_fmu.so");
    let r = pcsim()
        .args(["fmu", "--set", "train.speed_kmh=250", "--binary"])
        .arg(&lib)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    if !lib.is_file() {
        // `cargo test` of this crate alone does not build the FMU binary; `cargo build
        // --release` does (CI runs it first and sets PCSIM_REQUIRE_FMU_BINARY). Without it the
        // error names the command.
        assert!(
            std::env::var_os("PCSIM_REQUIRE_FMU_BINARY").is_none(),
            "{} is missing: run `cargo build --release` first",
            lib.display()
        );
        eprintln!(
            "skipped: no {} (run `cargo build --release`)",
            lib.display()
        );
        assert_eq!(r.status.code(), Some(2));
        assert!(String::from_utf8_lossy(&r.stderr).contains("cargo build --release"));
        return;
    }
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let z = std::fs::read(&out).unwrap();
    assert_eq!(
        members(&z),
        [
            "modelDescription.xml",
            "binaries/linux64/pcsim_plant.so",
            "resources/scenario.toml"
        ]
    );
    let text = String::from_utf8_lossy(&z);
    assert!(text.contains(r#"<Real unit="km/h" start="250.0"/>"#));
    assert!(text.contains("speed_kmh = 250"));
}

#[test]
fn bad_options_are_refused_before_writing() {
    let d = tmp("bad");
    for (args, want) in [
        (vec!["--out", "x.zip"], "ends in .fmu"),
        (
            vec!["--out", "x.fmu", "--binary", "/nonexistent/lib.so"],
            "no such file",
        ),
        (
            vec!["--out", "x.fmu", "--set", "train.speed_kmh=-1"],
            "train.speed_kmh",
        ),
    ] {
        let r = pcsim()
            .arg("fmu")
            .args(&args)
            .current_dir(&d)
            .output()
            .unwrap();
        assert_eq!(r.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&r.stderr);
        assert!(err.contains(want), "{args:?}: {err}");
    }
    assert_eq!(std::fs::read_dir(&d).unwrap().count(), 0, "nothing written");
}
