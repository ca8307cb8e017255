//! An `--out` that cannot be made is refused naming it, before any work (exit code 1, nothing
//! computed first), and `pcsim beyond`'s own options are checked with their value and range.

mod common;

use std::time::Instant;

/// `--out` under a file: every command names the directory it cannot make and the file in its
/// way (identify, surface and plot said only "Not a directory", and run, analyze, reproduce,
/// beyond and readings named no file; fmu said "File exists"); readings says so before its runs
/// (it ran the whole grid first).
#[test]
fn an_out_under_a_file_is_named() {
    let d = common::scratch("under-a-file");
    let file = d.join("afile");
    std::fs::write(&file, "not a directory").unwrap();
    let under = file.join("x");
    let under = under.to_string_lossy().into_owned();
    let fmu = format!("{under}.fmu");
    let svg = file.join("x").join("p.svg").to_string_lossy().into_owned();
    let trace = common::write(
        &d,
        "trace.csv",
        "position_m,contact_force_filtered_n\n0,1\n1,2\n",
    );
    let trace = trace.to_string_lossy().into_owned();
    // Every command names the file that stands where a directory must be made.
    let named = format!(
        "creating {under}: {} exists and is not a directory",
        file.display()
    );
    let is_file = format!("{} exists and is not a directory", file.display());
    let cases: Vec<(Vec<&str>, String)> = vec![
        (
            [&["run"], &common::SIX_SPANS[..], &["--out", &under]].concat(),
            named.clone(),
        ),
        (
            [&["analyze"], &common::SIX_SPANS[..], &["--out", &under]].concat(),
            named.clone(),
        ),
        (
            [&["identify"], &common::SIX_SPANS[..], &["--out", &under]].concat(),
            named.clone(),
        ),
        (vec!["surface", "--out", &under], named.clone()),
        (
            vec!["plot", "--trace", &trace, "--out", &svg],
            format!("creating {under}: {is_file}"),
        ),
        (vec!["fmu", "--out", &fmu], is_file.clone()),
        (
            vec!["readings", "--quick", "--out", &under],
            format!("{under}: {is_file}"),
        ),
        (vec!["reproduce", "--quick", "--out", &under], named.clone()),
        (vec!["beyond", "--quick", "--out", &under], named.clone()),
    ];
    for (args, want) in cases {
        let t0 = Instant::now();
        let o = common::pcsim(&args);
        let err = String::from_utf8_lossy(&o.stderr);
        println!("pcsim {}: {}", args[0], err.trim());
        assert_eq!(o.status.code(), Some(1), "{args:?}: {err}");
        assert!(err.contains(&want), "{args:?}: {want:?} not in {err}");
        // Refused before the work: the readings' grid takes minutes.
        assert!(t0.elapsed().as_secs() < 60, "{args:?} worked first");
    }
}

/// `--pid-budget 0` (a search of no runs) or above 1000 (a search that would not end in a day),
/// and `--pid-budget` with `--quick` (which searches with
/// its own 16 runs: the budget was silently not used) are refused, as are a torque limit that is
/// not a positive number or above 1e6 N m and more than 1000 learning trips (they were said to
/// come from a `--set` the user never wrote, after the plant's response was measured).
#[test]
fn beyond_options_are_checked() {
    let d = common::scratch("beyond");
    let out = d.join("out").to_string_lossy().into_owned();
    for (args, want) in [
        (
            vec!["beyond", "--pid-budget", "0"],
            "--pid-budget = 0 is out of range: must be 1 to 1000 runs",
        ),
        (
            vec!["beyond", "--pid-budget", "100000000000000"],
            "--pid-budget = 100000000000000 is out of range: must be 1 to 1000 runs",
        ),
        (
            vec!["beyond", "--quick", "--pid-budget", "30"],
            "--pid-budget = 30 is not used with --quick",
        ),
        (
            vec!["beyond", "--torque-limit-nm", "nan"],
            "--torque-limit-nm = NaN is out of range: must be finite, > 0 and <= 1e6 N m",
        ),
        (
            vec!["beyond", "--torque-limit-nm", "2e6"],
            "--torque-limit-nm = 2000000 is out of range: must be finite, > 0 and <= 1e6 N m",
        ),
        (
            vec!["beyond", "--trips", "1001"],
            "--trips = 1001 is out of range: must be an integer in 0..=1000",
        ),
    ] {
        let mut a = args.clone();
        a.extend(["--out", &out]);
        let o = common::pcsim(&a);
        let err = String::from_utf8_lossy(&o.stderr);
        println!("pcsim {}: {}", args[1..].join(" "), err.trim());
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(want), "{want:?} not in {err}");
        assert!(!std::path::Path::new(&out).exists(), "{args:?} made --out");
    }
}
