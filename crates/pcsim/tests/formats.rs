//! `pcsim run --trace none|csv|npz|mat`, `--trace-every`, and the `.npz`/`.mat` files through
//! the binary: the files hold the CSV's values to the bit (read back here with small readers of
//! the two containers; `tests/python/check_formats.py` reads them with numpy and scipy), the
//! same run gives the same bytes, contradictory options are refused with nothing written, and
//! a run without a trace writes summary.json only.

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

/// A 6-span line (statistics over the middle 4).
const SMALL: [&str; 8] = common::SIX_SPANS;

struct Out {
    code: i32,
    stderr: String,
}

fn pcsim(args: &[&str]) -> Out {
    let o = common::command().args(args).output().expect("pcsim starts");
    Out {
        code: o.status.code().unwrap_or(-1),
        stderr: String::from_utf8_lossy(&o.stderr).into_owned(),
    }
}

fn run_into(out: &Path, extra: &[&str]) -> Out {
    let mut a = vec!["run", "--out", out.to_str().unwrap()];
    a.extend_from_slice(&SMALL);
    a.extend_from_slice(extra);
    pcsim(&a)
}

fn files(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .map(|rd| {
            rd.map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

fn summary(dir: &Path) -> serde_json::Value {
    common::read_json(&dir.join("summary.json"))
}

/// The columns of a CSV, parsed (Rust's parser rounds correctly, so a round-trip float comes
/// back to its bits).
fn csv_columns(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let mut cols = vec![Vec::new(); header.len()];
    for l in lines {
        for (k, f) in l.split(',').enumerate() {
            cols[k].push(f.parse::<f64>().unwrap());
        }
    }
    (header, cols)
}

/// A value of a `.npz` member.
#[derive(Debug, Clone, PartialEq)]
enum Npy {
    F64(Vec<f64>, bool),
    I64(Vec<i64>, bool),
    Bool(Vec<bool>, bool),
    Text(Vec<String>, bool),
}

/// Members of a stored zip, by name (through the central directory).
fn unzip(z: &[u8]) -> BTreeMap<String, Vec<u8>> {
    let u16_at = |i: usize| u16::from_le_bytes([z[i], z[i + 1]]) as usize;
    let u32_at = |i: usize| u32::from_le_bytes(z[i..i + 4].try_into().unwrap()) as usize;
    let u64_at = |i: usize| u64::from_le_bytes(z[i..i + 8].try_into().unwrap()) as usize;
    let e = z.len() - 22;
    assert_eq!(u32_at(e), 0x0605_4b50, "end record");
    let (mut n, mut cd) = (u16_at(e + 10), u32_at(e + 16));
    if cd == 0xFFFF_FFFF {
        let r = u64_at(e - 20 + 8);
        n = u64_at(r + 32);
        cd = u64_at(r + 48);
    }
    let mut out = BTreeMap::new();
    let mut p = cd;
    for _ in 0..n {
        assert_eq!(u32_at(p), 0x0201_4b50);
        assert_eq!(u16_at(p + 10), 0, "stored");
        let mut size = u32_at(p + 24);
        let (nl, xl) = (u16_at(p + 28), u16_at(p + 30));
        let mut off = u32_at(p + 42);
        let name = String::from_utf8(z[p + 46..p + 46 + nl].to_vec()).unwrap();
        let mut x = p + 46 + nl + 4;
        if size == 0xFFFF_FFFF {
            size = u64_at(x);
            x += 16;
        }
        if off == 0xFFFF_FFFF {
            off = u64_at(x);
        }
        let d = off + 30 + u16_at(off + 26) + u16_at(off + 28);
        out.insert(name, z[d..d + size].to_vec());
        p += 46 + nl + xl;
    }
    out
}

fn npy(b: &[u8]) -> Npy {
    assert_eq!(&b[..8], b"\x93NUMPY\x01\x00");
    let hl = u16::from_le_bytes([b[8], b[9]]) as usize;
    assert_eq!((10 + hl) % 64, 0);
    let h = std::str::from_utf8(&b[10..10 + hl]).unwrap();
    let descr = h.split('\'').nth(3).unwrap().to_string();
    let scalar = h.contains("'shape': ()");
    let data = &b[10 + hl..];
    let words = || data.chunks(8).map(|c| <[u8; 8]>::try_from(c).unwrap());
    match descr.as_str() {
        "<f8" => Npy::F64(words().map(f64::from_le_bytes).collect(), scalar),
        "<i8" => Npy::I64(words().map(i64::from_le_bytes).collect(), scalar),
        "|b1" => Npy::Bool(data.iter().map(|&x| x != 0).collect(), scalar),
        d if d.starts_with("<U") => {
            let w: usize = d[2..].parse().unwrap();
            let texts = if w == 0 {
                vec![]
            } else {
                data.chunks(4 * w)
                    .map(|c| {
                        c.chunks(4)
                            .map(|u| u32::from_le_bytes(u.try_into().unwrap()))
                            .filter(|&u| u != 0)
                            .map(|u| char::from_u32(u).unwrap())
                            .collect()
                    })
                    .collect()
            };
            Npy::Text(texts, scalar)
        }
        d => panic!("unexpected descr {d}"),
    }
}

fn read_npz(path: &Path) -> BTreeMap<String, Npy> {
    unzip(&std::fs::read(path).unwrap())
        .into_iter()
        .map(|(k, v)| (k.trim_end_matches(".npy").to_string(), npy(&v)))
        .collect()
}

/// The doubles of a `.mat` variable (a numeric matrix), by walking the file's elements.
fn mat_doubles(bytes: &[u8], want: &str) -> Option<Vec<f64>> {
    let u32_at = |i: usize| u32::from_le_bytes(bytes[i..i + 4].try_into().unwrap()) as usize;
    let mut p = 128;
    while p < bytes.len() {
        let size = u32_at(p + 4);
        let body = p + 8;
        let nl = u32_at(body + 36);
        let name = std::str::from_utf8(&bytes[body + 40..body + 40 + nl]).unwrap();
        if name == want && u32_at(body + 8) & 0xFF == 6 {
            let d = body + 40 + nl.div_ceil(8) * 8;
            assert_eq!(u32_at(d), 9, "miDOUBLE");
            let n = u32_at(d + 4) / 8;
            return Some(
                (0..n)
                    .map(|i| {
                        f64::from_le_bytes(bytes[d + 8 + 8 * i..d + 16 + 8 * i].try_into().unwrap())
                    })
                    .collect(),
            );
        }
        p = body + size;
    }
    None
}

/// Same value: bits equal, any NaN equal to any NaN, +0 equal to −0 (the CSV writes both `0`).
fn same(a: f64, b: f64) -> bool {
    (a.is_nan() && b.is_nan()) || (a == 0.0 && b == 0.0) || a.to_bits() == b.to_bits()
}

/// The run of `npz_and_mat_hold_the_csv_and_the_summary`, twice: a controller with gains.
const PID: [&str; 4] = [
    "--set",
    "control.controller=pid",
    "--set",
    "control.gain_scale=0.1",
];

#[test]
fn npz_and_mat_hold_the_csv_and_the_summary() {
    let d = common::scratch("all");
    let out = d.join("out");
    // Every 3rd step.
    let r = run_into(
        &out,
        &[&["--trace", "mat,csv,npz", "--trace-every", "3"], &PID[..]].concat(),
    );
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert_eq!(
        files(&out),
        [
            "spans.csv",
            "spans.svg",
            "summary.json",
            "trace.csv",
            "trace.mat",
            "trace.npz"
        ]
    );
    let s = summary(&out);
    assert_eq!(
        s["trace"]["files"],
        serde_json::json!(["trace.csv", "trace.npz", "trace.mat"])
    );
    assert_eq!(s["trace"]["every"], 3);
    assert_eq!(s["scenario"]["output"]["trace_every"], 3);
    let (header, cols) = csv_columns(&out.join("trace.csv"));
    assert_eq!(s["trace"]["rows"], cols[0].len());
    assert_eq!(cols[0].len() as u64, s["steps"].as_u64().unwrap() / 3 + 1);
    assert!(header.contains(&"kp_nm_per_n".to_string()));
    let z = read_npz(&out.join("trace.npz"));
    let mat = std::fs::read(out.join("trace.mat")).unwrap();
    for (h, c) in header.iter().zip(&cols) {
        let Npy::F64(v, false) = &z[h] else {
            panic!("{h}: {:?}", z[h])
        };
        assert_eq!(v.len(), c.len(), "{h}");
        assert!(v.iter().zip(c).all(|(a, b)| same(*a, *b)), "npz {h}");
        let m = mat_doubles(&mat, h).unwrap_or_else(|| panic!("mat {h}"));
        assert!(m
            .iter()
            .zip(c)
            .all(|(a, b)| a.to_bits() == b.to_bits() || same(*a, *b)));
        assert_eq!(m.len(), c.len(), "mat {h}");
    }
    assert_eq!(z["columns"], Npy::Text(header.clone(), false));
    // Every summary.json key but the timings is a variable (failure, trace and scenario spelt
    // out), and nothing else is.
    let obj = s.as_object().unwrap();
    let skip = [
        "wall_s",
        "mode_build_s",
        "total_wall_s",
        "failure",
        "trace",
        "scenario",
    ];
    let mut want: Vec<String> = obj
        .keys()
        .filter(|k| !skip.contains(&k.as_str()))
        .cloned()
        .collect();
    want.extend(header.iter().cloned());
    for k in [
        "columns",
        "failure_kind",
        "failure_time_s",
        "failure_position_m",
        "failure_message",
        "trace_every",
        "scenario",
    ] {
        want.push(k.into());
    }
    want.sort();
    let got: Vec<String> = z.keys().cloned().collect();
    assert_eq!(got, want);
    // serde_json's own float parser may be an ulp off: the numbers are read from the text.
    let text = std::fs::read_to_string(out.join("summary.json")).unwrap();
    let number = |k: &str| -> f64 {
        let at = text.find(&format!("\n  \"{k}\": ")).unwrap() + k.len() + 7;
        let end = text[at..].find([',', '\n']).unwrap();
        text[at..at + end].parse().unwrap()
    };
    for (k, v) in obj.iter().filter(|(k, _)| !skip.contains(&k.as_str())) {
        let ok = match (&z[k], v) {
            (Npy::F64(x, true), serde_json::Value::Number(_)) => same(x[0], number(k)),
            (Npy::F64(x, true), serde_json::Value::Null) => !x[0].is_finite(),
            (Npy::I64(x, true), serde_json::Value::Number(n)) => Some(x[0]) == n.as_i64(),
            (Npy::Bool(x, true), serde_json::Value::Bool(b)) => x[0] == *b,
            (Npy::Text(x, true), serde_json::Value::String(t)) => x[0] == *t,
            _ => false,
        };
        assert!(ok, "{k}: npz {:?}, summary.json {v}", z[k]);
    }
    // The scenario text is the scenario that was run.
    let Npy::Text(t, true) = &z["scenario"] else {
        panic!()
    };
    let back = pcs_sim::scenario::Scenario::from_toml_str(&t[0]).unwrap();
    let json: pcs_sim::scenario::Scenario = serde_json::from_value(s["scenario"].clone()).unwrap();
    assert_eq!(back, json);
    assert_eq!(z["failure_kind"], Npy::Text(vec![String::new()], true));
    // The same run gives the same bytes (no date, no wall time in the binary files).
    let out2 = d.join("out2");
    let r2 = run_into(
        &out2,
        &[
            &["--trace", "npz,mat", "--set", "output.trace_every=3"],
            &PID[..],
        ]
        .concat(),
    );
    assert_eq!(r2.code, 0, "{}", r2.stderr);
    for f in ["trace.npz", "trace.mat"] {
        assert_eq!(
            std::fs::read(out.join(f)).unwrap(),
            std::fs::read(out2.join(f)).unwrap(),
            "{f} differs between two runs"
        );
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_stopped_run_writes_every_format_whole() {
    let d = common::scratch("stopped");
    let out = d.join("out");
    let r = pcsim(&[
        "run",
        "--out",
        out.to_str().unwrap(),
        "--trace",
        "csv,npz,mat",
        "--set",
        "pantograph.preset=multibody",
        "--set",
        "control.controller=pid",
        "--set",
        "control.sensor_delay_ms=20",
    ]);
    assert_eq!(r.code, 4, "{}", r.stderr);
    let s = summary(&out);
    assert_eq!(s["verdict"], "diverged");
    let z = read_npz(&out.join("trace.npz"));
    let (_, cols) = csv_columns(&out.join("trace.csv"));
    let Npy::F64(t, false) = &z["time_s"] else {
        panic!()
    };
    assert_eq!(t.len(), cols[0].len());
    let fail_t = s["failure"]["time_s"].as_f64().unwrap();
    assert!(
        *t.last().unwrap() < fail_t,
        "the trace ends before the failure"
    );
    assert_eq!(z["failure_kind"], Npy::Text(vec!["end-stop".into()], true));
    assert_eq!(z["verdict"], Npy::Text(vec!["diverged".into()], true));
    let Npy::F64(sd, true) = &z["std_n"] else {
        panic!()
    };
    assert!(sd[0].is_nan());
    let mat = std::fs::read(out.join("trace.mat")).unwrap();
    assert_eq!(mat_doubles(&mat, "failure_time_s").unwrap(), [fail_t]);
    assert!(mat_doubles(&mat, "lower_arm_angle_rad").unwrap().len() == t.len());
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn no_trace_writes_the_summary_only_and_removes_stale_traces() {
    let d = common::scratch("none");
    let out = d.join("out");
    assert_eq!(run_into(&out, &["--trace", "csv,npz"]).code, 0);
    let with = summary(&out);
    let spans_with = std::fs::read_to_string(out.join("spans.csv")).unwrap();
    let r = run_into(&out, &["--trace", "none"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert_eq!(files(&out), ["spans.csv", "spans.svg", "summary.json"]);
    // The force span by span is the same without a trace; only the uplift (read from the
    // trace's wire height) is missing.
    let spans_without = std::fs::read_to_string(out.join("spans.csv")).unwrap();
    let cut = |t: &str| -> Vec<String> {
        t.lines()
            .map(|l| l.rsplit_once(',').unwrap().0.to_string())
            .collect()
    };
    assert_eq!(cut(&spans_with), cut(&spans_without));
    assert!(spans_without.lines().skip(1).all(|l| l.ends_with(",NaN")));
    assert!(spans_with
        .lines()
        .skip(1)
        .any(|l| !l.ends_with(",NaN") && l.contains(",1,")));
    assert!(std::fs::read_to_string(out.join("spans.svg"))
        .unwrap()
        .contains("no trace recorded"));
    assert!(r.stderr.contains("removed") && r.stderr.contains("trace.csv"));
    let without = summary(&out);
    assert_eq!(
        without["trace"],
        serde_json::json!({"files": [], "rows": 0, "every": 1})
    );
    // The statistics do not depend on what is recorded.
    for k in [
        "std_n",
        "mean_n",
        "max_n",
        "growth_ratio",
        "max_support_uplift_mm",
    ] {
        assert_eq!(with[k], without[k], "{k}");
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn bad_trace_options_are_refused_with_nothing_written() {
    let d = common::scratch("bad");
    let cases: [(&[&str], &str); 5] = [
        (&["--trace", "xlsx"], "--trace = \"xlsx\""),
        (&["--trace", "none,csv"], "none, or a comma-separated list"),
        (&["--trace", "none", "--trace-every", "4"], "--trace none"),
        (
            &["--trace-every", "4", "--set", "output.trace_every=2"],
            "contradicts --set output.trace_every=2",
        ),
        (&["--trace-every", "0"], "output.trace_every"),
    ];
    for (i, (args, msg)) in cases.iter().enumerate() {
        let out = d.join(format!("out{i}"));
        let mut a = vec!["run", "--out", out.to_str().unwrap()];
        a.extend_from_slice(args);
        let r = pcsim(&a);
        assert_eq!(r.code, 2, "{args:?}: {}", r.stderr);
        assert!(r.stderr.contains(msg), "{args:?}: {}", r.stderr);
        assert!(!out.exists(), "{args:?} wrote {}", out.display());
    }
    // The same value twice is no contradiction.
    let out = d.join("same");
    let r = run_into(
        &out,
        &["--trace-every", "2", "--set", "output.trace_every=2"],
    );
    assert_eq!(r.code, 0, "{}", r.stderr);
    let r = pcsim(&[
        "sweep",
        "--out",
        d.join("sw").to_str().unwrap(),
        "--format",
        "pdf",
    ]);
    assert_eq!(r.code, 2);
    assert!(r.stderr.contains("--format = \"pdf\""), "{}", r.stderr);
    let _ = std::fs::remove_dir_all(&d);
}

/// The Zip64 structures (written for members or archives of 4 GiB and more) as numpy reads
/// them, forced on a small archive; skipped without the project's venv (scripts/python-env.sh).
#[test]
fn zip64_archives_load_in_numpy() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let py = std::env::var_os("PCSIM_VENV")
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join("target/venv"))
        .join("bin/python");
    let d = common::scratch("zip64");
    let col = [1.0, -0.0, f64::NAN, f64::NEG_INFINITY, 1e-300];
    let mut ds = pcsim::formats::Dataset::new();
    ds.push(
        "x",
        pcsim::formats::Data::Floats(std::borrow::Cow::Borrowed(&col)),
    )
    .push("s", pcsim::formats::Data::Text("σ ok".into()));
    let mut bytes = Vec::new();
    pcsim::formats::npz::write_npz_forcing_zip64(&mut bytes, &ds).unwrap();
    let p = d.join("z.npz");
    std::fs::write(&p, &bytes).unwrap();
    assert_eq!(read_npz(&p)["s"], Npy::Text(vec!["σ ok".into()], true));
    if !py.exists() {
        eprintln!(
            "skipped: no venv at {} (scripts/python-env.sh)",
            py.display()
        );
        return;
    }
    let code = "import sys, numpy as np\n\
                d = np.load(sys.argv[1])\n\
                x = d['x']\n\
                assert [v.hex() for v in x.tolist()[:2]] == ['0x1.0000000000000p+0', '-0x0.0p+0']\n\
                assert np.isnan(x[2]) and x[3] == -np.inf and x[4] == 1e-300\n\
                assert str(d['s']) == 'σ ok'\n";
    let o = Command::new(&py)
        .args(["-c", code, p.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "numpy: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn sweeps_write_the_results_table_in_the_formats_asked_for() {
    let d = common::scratch("sweep");
    let spec = common::spec_file(
        &d,
        "controllers = [\"pid\"]\nmodes = [\"sensor\"]\ndelays_ms = [0, 20]\n\
         set = [\"control.gain_scale=0.1\"]\n",
    );
    let out = d.join("sw");
    let sweep = |formats: &str| {
        let mut a = vec![
            "sweep",
            "--spec",
            spec.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--format",
            formats,
        ];
        a.extend_from_slice(&SMALL);
        pcsim(&a)
    };
    let r = sweep("npz,mat");
    assert_eq!(r.code, 0, "{}", r.stderr);
    let listed = files(&out);
    for f in ["results.csv", "results.mat", "results.npz"] {
        assert!(listed.contains(&f.to_string()), "{listed:?}");
    }
    let rows = pcsim::commands::sweep::read_rows(&out.join("results.csv")).unwrap();
    let z = read_npz(&out.join("results.npz"));
    let names: Vec<&str> = z.keys().map(String::as_str).collect();
    let mut header = pcs_sim::case::HEADER.to_vec();
    header.sort();
    assert_eq!(names, header);
    assert_eq!(
        z["case"],
        Npy::I64(rows.iter().map(|r| r.case as i64).collect(), false)
    );
    let Npy::F64(sd, false) = &z["std_n"] else {
        panic!()
    };
    assert!(sd.iter().zip(&rows).all(|(a, r)| same(*a, r.std_n)));
    assert_eq!(
        z["verdict"],
        Npy::Text(
            rows.iter().map(|r| r.verdict.name().to_string()).collect(),
            false
        )
    );
    let mat = std::fs::read(out.join("results.mat")).unwrap();
    assert_eq!(
        mat_doubles(&mat, "case_index").unwrap(),
        rows.iter().map(|r| r.case as f64).collect::<Vec<_>>()
    );
    assert!(
        mat_doubles(&mat, "case").is_none(),
        "`case` is a MATLAB keyword"
    );
    // The next sweep into the directory without them removes the earlier binary tables.
    let r = sweep("csv");
    assert_eq!(r.code, 0, "{}", r.stderr);
    let listed = files(&out);
    assert!(!listed
        .iter()
        .any(|f| f.starts_with("results.") && f != "results.csv"));
    let _ = std::fs::remove_dir_all(&d);
}
