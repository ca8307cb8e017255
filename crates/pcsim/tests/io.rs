//! Safe file output: atomic writes never leave partial files, temporaries are cleaned, CSV
//! quoting and float formatting.

mod common;

use common::entries;
use pcsim::io::*;
use std::io;
use std::path::PathBuf;

#[test]
fn atomic_write_creates_and_replaces() {
    let d = common::scratch("replace");
    let p = d.join("a.txt");
    atomic_write(&p, b"first").unwrap();
    atomic_write(&p, b"second").unwrap();
    assert_eq!(std::fs::read(&p).unwrap(), b"second");
    assert_eq!(entries(&d), vec!["a.txt"]);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn an_interrupted_write_leaves_nothing_behind() {
    let d = common::scratch("interrupt");
    let p = d.join("results.csv");
    // The writer fails after writing half of the content.
    let err = atomic_write_with(&p, |w| {
        w.write_all(b"controller,std_n\nPID,")?;
        w.flush()?;
        Err(io::Error::other("simulated failure mid-way"))
    })
    .unwrap_err();
    assert_eq!(err.to_string(), "simulated failure mid-way");
    assert!(!p.exists(), "partial file at the final name");
    assert!(entries(&d).is_empty(), "temporary left: {:?}", entries(&d));

    // An existing file is left untouched by a failed rewrite.
    atomic_write(&p, b"good\n").unwrap();
    let _ = atomic_write_with(&p, |w| {
        w.write_all(b"bad")?;
        Err(io::Error::other("boom"))
    });
    assert_eq!(std::fs::read(&p).unwrap(), b"good\n");
    assert_eq!(entries(&d), vec!["results.csv"]);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_bad_csv_row_is_an_error_and_no_file() {
    let d = common::scratch("badrow");
    let p = d.join("trace.csv");
    let rows = vec![vec![0.0, 1.0], vec![0.001]];
    let e = write_csv(
        &p,
        &["time_s", "contact_force_n"],
        rows,
        FloatFormat::RoundTrip,
    )
    .unwrap_err();
    assert_eq!(e.kind(), io::ErrorKind::InvalidInput);
    assert_eq!(e.to_string(), "CSV row 1 has 1 fields, the header has 2");
    assert!(entries(&d).is_empty());
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn csv_numbers_and_quoting() {
    let d = common::scratch("csv");
    let p = d.join("trace.csv");
    let n = write_csv(
        &p,
        &["time_s", "force, filtered_n"],
        vec![
            vec![0.0, 108.8],
            vec![0.1 + 0.2, f64::NAN],
            vec![-0.0, 1e-7],
        ],
        FloatFormat::RoundTrip,
    )
    .unwrap();
    assert_eq!(n, 3);
    assert_eq!(
        std::fs::read_to_string(&p).unwrap(),
        "time_s,\"force, filtered_n\"\n0,108.8\n0.30000000000000004,NaN\n0,0.0000001\n"
    );
    write_csv(
        &p,
        &["x_m"],
        vec![vec![2.0 / 3.0], vec![-1e-9]],
        FloatFormat::Fixed(3),
    )
    .unwrap();
    assert_eq!(std::fs::read_to_string(&p).unwrap(), "x_m\n0.667\n0.000\n");

    let q = d.join("results.csv");
    write_csv_records(
        &q,
        &["controller", "note"],
        vec![vec!["PID", "say \"hi\""], vec!["fuzzy-pid", "a\nb"]],
    )
    .unwrap();
    assert_eq!(
        std::fs::read_to_string(&q).unwrap(),
        "controller,note\nPID,\"say \"\"hi\"\"\"\nfuzzy-pid,\"a\nb\"\n"
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn json_is_pretty_and_atomic() {
    let d = common::scratch("json");
    let p = d.join("claims.json");
    #[derive(serde::Serialize)]
    struct Claim {
        id: &'static str,
        holds: bool,
    }
    write_json(
        &p,
        &[Claim {
            id: "C1",
            holds: true,
        }],
    )
    .unwrap();
    let s = std::fs::read_to_string(&p).unwrap();
    assert_eq!(
        s,
        "[\n  {\n    \"id\": \"C1\",\n    \"holds\": true\n  }\n]\n"
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn ensure_dir_and_output_dir() {
    let d = common::scratch("outdir");
    let f = d.join("file");
    std::fs::write(&f, b"x").unwrap();
    assert!(ensure_dir(&f).is_err());
    ensure_dir(&d.join("a").join("b")).unwrap();
    assert!(d.join("a").join("b").is_dir());

    let out = OutputDir::new(d.join("run")).unwrap();
    out.write("figures/fig03.svg", b"<svg/>").unwrap();
    out.write_csv(
        "tables/table2.csv",
        &["delay_ms"],
        vec![vec![5.0]],
        FloatFormat::RoundTrip,
    )
    .unwrap();
    out.write_json("claims.json", &vec![1, 2]).unwrap();
    out.write("figures/fig03.svg", b"<svg></svg>").unwrap();
    assert!(out.write("../escape.txt", b"no").is_err());
    assert!(out.write(d.join("abs.txt"), b"no").is_err());
    assert_eq!(
        out.written(),
        vec![
            PathBuf::from("claims.json"),
            PathBuf::from("figures/fig03.svg"),
            PathBuf::from("tables/table2.csv")
        ]
    );
    assert_eq!(
        std::fs::read(d.join("run/figures/fig03.svg")).unwrap(),
        b"<svg></svg>"
    );
    assert!(!d.join("escape.txt").exists());
    let _ = std::fs::remove_dir_all(&d);
}
