#!/usr/bin/env python3
"""pcsim's .npz and .mat files, opened with the readers users have.

`numpy.load`, `scipy.io.loadmat` and pandas open the trace and results files that pcsim writes,
and every value must be the CSV's to the last bit: floats bit for bit (a NaN is any NaN, and +0
and -0 are one value, since the CSV writes both as `0`), texts character for character, the
statistics equal to summary.json's (whose `null` stands for NaN or an infinity), and the
scenario text must read back to summary.json's scenario.

    python check_formats.py --pcsim target/release/pcsim [--reproduce DIR]

`--reproduce DIR` also checks the results of a `pcsim reproduce --format csv,npz,mat --out DIR`
run. Prints one line per check and closes with `N passed, N failed`; exits 1 if any failed.
Run it with the project's venv: `"$(scripts/python-env.sh)" tests/python/check_formats.py ...`.
"""

import csv
import math
import os
import struct
import sys
import tomllib

import numpy as np
import pandas as pd
import scipy.io as sio

from harness import Failure, check, read_summary, run_pcsim, start

RESULTS_COLUMNS = [
    "case", "controller", "delay_mode", "sensor_delay_ms", "actuator_delay_ms", "verdict",
    "stable", "mean_n", "std_n", "std_raw_n", "change_pct", "contact_loss_pct", "max_n", "min_n",
    "torque_rms_nm", "growth_ratio", "reason",
]
RESULTS_TEXT = {"controller", "delay_mode", "verdict", "reason"}
# summary.json keys that are not variables of a trace file (timings stay in summary.json; the
# others are spelt out: failure_*, trace_every, scenario as text).
SUMMARY_ONLY = {"wall_s", "mode_build_s", "total_wall_s", "failure", "trace", "scenario"}
FAILURE_KEYS = ["kind", "time_s", "position_m", "message"]


def bits(x):
    return struct.unpack("<Q", struct.pack("<d", float(x)))[0]


def same_float(a, b):
    """The same value to the last bit; any NaN equals any NaN; +0 equals -0."""
    a, b = float(a), float(b)
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    if a == 0.0 and b == 0.0:
        return True
    return bits(a) == bits(b)


def read_csv(path):
    """Header and columns of a CSV, as text (parsed exactly by the caller)."""
    with open(path, newline="", encoding="utf-8") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    cols = {h: [r[i] for r in body] for i, h in enumerate(header)}
    return header, cols


def compare_floats(name, texts, values):
    values = np.asarray(values, dtype=np.float64).ravel()
    check(len(texts) == len(values), f"{name}: {len(values)} values, the CSV has {len(texts)}")
    for i, (t, v) in enumerate(zip(texts, values)):
        if not same_float(float(t), v):
            raise Failure(f"{name}[{i}]: {v!r} (bits {bits(v):#018x}), the CSV has {t}")


def mat_text(x):
    """A MATLAB char array as loadmat gives it, as str ('' for 0x0)."""
    x = np.asarray(x)
    if x.size == 0:
        return ""
    check(x.size == 1, f"a char array of {x.size} strings")
    return str(x.ravel()[0])


def mat_scalar(x):
    x = np.asarray(x)
    check(x.shape == (1, 1), f"shape {x.shape}, expected (1, 1)")
    return x[0, 0]


def same_json_value(j, v):
    """A summary.json value against a file's: null is NaN or an infinity."""
    if j is None:
        return isinstance(v, float) and not math.isfinite(v)
    if isinstance(j, bool):
        return isinstance(v, bool) and v == j
    if isinstance(j, int) and isinstance(v, int):
        return j == v
    if isinstance(j, (int, float)):
        return same_float(j, v)
    return j == v


def same_scenario(j, t, path="scenario"):
    """summary.json's scenario (JSON) against the scenario text read as TOML."""
    if isinstance(j, dict):
        check(isinstance(t, dict), f"{path}: not a table in the scenario text")
        keys_j = {k for k, v in j.items() if v is not None or k in t}
        check(keys_j <= set(t), f"{path}: keys {sorted(keys_j - set(t))} missing in the text")
        for k, v in t.items():
            check(k in j, f"{path}.{k}: in the text, not in summary.json")
            same_scenario(j[k], v, f"{path}.{k}")
    elif isinstance(j, list):
        check(isinstance(t, list) and len(j) == len(t), f"{path}: lists differ")
        for i, (a, b) in enumerate(zip(j, t)):
            same_scenario(a, b, f"{path}[{i}]")
    else:
        ok = same_json_value(j, float(t) if isinstance(t, float) else t)
        if not ok and isinstance(j, (int, float)) and isinstance(t, (int, float)):
            ok = same_float(j, t)
        check(ok, f"{path}: {t!r} in the text, {j!r} in summary.json")


def npz_value(a):
    a = np.asarray(a)
    check(a.shape == (), f"shape {a.shape}, expected a scalar ()")
    if a.dtype.kind == "U":
        return str(a)
    if a.dtype.kind == "b":
        return bool(a)
    if a.dtype.kind == "i":
        return int(a)
    return float(a)


def check_trace_dir(d, summary):
    """trace.npz and trace.mat of a run directory against trace.csv and summary.json."""
    header, cols = read_csv(os.path.join(d, "trace.csv"))
    z = np.load(os.path.join(d, "trace.npz"))
    m = sio.loadmat(os.path.join(d, "trace.mat"))
    expected = set(header) | {"columns"}
    expected |= {k for k in summary if k not in SUMMARY_ONLY}
    expected |= {f"failure_{k}" for k in FAILURE_KEYS} | {"trace_every", "scenario"}
    check(set(z.files) == expected, f"npz variables differ: {sorted(set(z.files) ^ expected)}")
    mat_names = {k for k in m if not k.startswith("__")}
    check(mat_names == expected, f"mat variables differ: {sorted(mat_names ^ expected)}")
    check(list(z["columns"]) == header, f"npz columns {list(z['columns'])}, CSV {header}")
    mcols = [mat_text(c) for c in m["columns"].ravel()]
    check(mcols == header, f"mat columns {mcols}, CSV {header}")
    check(m["columns"].shape == (len(header), 1), f"mat columns shape {m['columns'].shape}")
    for h in header:
        check(z[h].dtype == np.float64 and z[h].ndim == 1, f"npz {h}: {z[h].dtype} {z[h].shape}")
        compare_floats(f"npz {h}", cols[h], z[h])
        check(m[h].shape == (len(cols[h]), 1), f"mat {h}: shape {m[h].shape}")
        compare_floats(f"mat {h}", cols[h], m[h])
    for k, j in summary.items():
        if k in SUMMARY_ONLY:
            continue
        zv = npz_value(z[k])
        check(same_json_value(j, zv), f"npz {k} = {zv!r}, summary.json has {j!r}")
        mv = m[k]
        if isinstance(j, str):
            mv = mat_text(mv)
        elif isinstance(j, bool):
            mv = bool(mat_scalar(mv))
            check(m[k].dtype in (np.uint8, np.bool_), f"mat {k}: {m[k].dtype} is not logical")
        else:
            mv = float(mat_scalar(mv))
            if isinstance(j, int):
                check(mv == j, f"mat {k} = {mv!r}, summary.json has {j!r}")
                continue
        check(same_json_value(j, mv), f"mat {k} = {mv!r}, summary.json has {j!r}")
    fail = summary["failure"] or {}
    for k in FAILURE_KEYS:
        j = fail.get(k)
        zv = npz_value(z[f"failure_{k}"])
        mv = m[f"failure_{k}"]
        mv = mat_text(mv) if isinstance(zv, str) else float(mat_scalar(mv))
        if j is None:
            j = "" if isinstance(zv, str) else float("nan")
        check(same_json_value(j, zv) and same_json_value(j, mv), f"failure_{k}: {zv!r} / {mv!r}, summary.json {j!r}")
    check(npz_value(z["trace_every"]) == summary["trace"]["every"], "trace_every")
    check(len(cols[header[0]]) == summary["trace"]["rows"], "rows in summary.json")
    text = npz_value(z["scenario"])
    check(mat_text(m["scenario"]) == text, "the scenario text differs between npz and mat")
    same_scenario(summary["scenario"], tomllib.loads(text))
    # The documented recipes: a DataFrame of the trace, scipy's simplified cells.
    df = pd.DataFrame({c: z[c] for c in z["columns"]})
    check(list(df.columns) == header and len(df) == len(cols[header[0]]), "pandas recipe")
    ms = sio.loadmat(os.path.join(d, "trace.mat"), simplify_cells=True)
    check(list(ms["columns"]) == header, "simplify_cells columns")
    check(ms["verdict"] == summary["verdict"], "simplify_cells verdict")
    return z, m


def check_results(d):
    """results.npz and results.mat of a sweep or study directory against results.csv."""
    header, cols = read_csv(os.path.join(d, "results.csv"))
    check(header == RESULTS_COLUMNS, f"results.csv header {header}")
    n = len(cols["case"])
    z = np.load(os.path.join(d, "results.npz"))
    m = sio.loadmat(os.path.join(d, "results.mat"))
    check(list(z.files) == header, f"npz variables {z.files}")
    mat_names = [k for k in m if not k.startswith("__")]
    expected_mat = ["case_index" if h == "case" else h for h in header]
    check(sorted(mat_names) == sorted(expected_mat), f"mat variables {mat_names}")
    for h in header:
        mh = "case_index" if h == "case" else h
        check(z[h].shape == (n,), f"npz {h}: shape {z[h].shape}")
        check(m[mh].shape == (n, 1), f"mat {mh}: shape {m[mh].shape}")
        if h == "case":
            check(z[h].dtype == np.int64, f"npz case dtype {z[h].dtype}")
            check([int(x) for x in z[h]] == [int(t) for t in cols[h]], "npz case")
            check([float(x) for x in m[mh].ravel()] == [float(t) for t in cols[h]], "mat case")
        elif h == "stable":
            want = [t == "true" for t in cols[h]]
            check(z[h].dtype == np.bool_ and list(map(bool, z[h])) == want, "npz stable")
            check([bool(x) for x in m[mh].ravel()] == want, "mat stable")
        elif h in RESULTS_TEXT:
            check(z[h].dtype.kind == "U", f"npz {h}: {z[h].dtype}")
            check([str(x) for x in z[h]] == cols[h], f"npz {h} texts differ")
            got = [mat_text(c) for c in m[mh].ravel()]
            check(got == cols[h], f"mat {h} texts differ: {got[:3]} vs {cols[h][:3]}")
        else:
            compare_floats(f"npz {h}", cols[h], z[h])
            compare_floats(f"mat {h}", cols[h], m[mh])
    df = pd.DataFrame(dict(np.load(os.path.join(d, "results.npz"))))
    check(list(df.columns) == header and len(df) == n, "pandas recipe for results")
    return z


def main():
    a, pcsim, tmp, cases = start(__doc__, "pcsim-formats-", [
        ("--reproduce", "a `pcsim reproduce --format csv,npz,mat` output directory"),
    ])
    case = cases.case
    summary = read_summary

    def default_run():
        d = os.path.join(tmp, "default")
        run_pcsim(pcsim, ["run", "--trace", "csv,npz,mat", "--out", d])
        s = summary(d)
        check(s["trace"]["files"] == ["trace.csv", "trace.npz", "trace.mat"], "trace files")
        check_trace_dir(d, s)

    def stopped_run():
        # The paper's PID with 20 ms of sensor delay drives the multibody frame onto its stop:
        # exit 4, verdict diverged, every column (lower-arm angle, gains) up to the failure.
        d = os.path.join(tmp, "stopped")
        run_pcsim(pcsim, [
            "run", "--trace", "npz,mat,csv", "--out", d, "--set", "pantograph.preset=multibody",
            "--set", "control.controller=pid", "--set", "control.sensor_delay_ms=20",
        ], code=4)
        s = summary(d)
        check(s["verdict"] == "diverged" and s["failure"]["kind"] == "end-stop", "a stopped run")
        z, _ = check_trace_dir(d, s)
        check("lower_arm_angle_rad" in z.files and "kp_nm_per_n" in z.files, "multibody, gains")
        check(math.isnan(float(z["std_n"])), "a stopped run's σ is NaN")

    def decimated_run_with_inf():
        # Every 7th step, a fuzzy controller, the growth test off (growth_limit = inf: null in
        # summary.json, inf in the files).
        d = os.path.join(tmp, "every7")
        run_pcsim(pcsim, [
            "run", "--trace", "csv,npz,mat", "--trace-every", "7", "--out", d,
            "--set", "control.controller=improved-fuzzy-pid", "--set", "control.gain_scale=0.2",
            "--set", "stats.growth_limit=inf",
        ])
        s = summary(d)
        z, m = check_trace_dir(d, s)
        check(float(z["growth_limit"]) == math.inf and s["growth_limit"] is None, "inf")
        check(float(mat_scalar(m["growth_limit"])) == math.inf, "inf in the mat")
        check(s["trace"]["every"] == 7 and s["trace"]["rows"] == s["steps"] // 7 + 1, "rows")

    def the_check_can_fail():
        # One value moved by one ulp (written back by numpy's own savez) must be caught.
        src = os.path.join(tmp, "every7")
        d = os.path.join(tmp, "tampered")
        os.makedirs(d)
        for f in ("trace.csv", "trace.mat", "summary.json"):
            with open(os.path.join(src, f), "rb") as i, open(os.path.join(d, f), "wb") as o:
                o.write(i.read())
        arrays = dict(np.load(os.path.join(src, "trace.npz")))
        arrays["contact_force_n"][100] = np.nextafter(arrays["contact_force_n"][100], np.inf)
        np.savez(os.path.join(d, "trace.npz"), **arrays)
        try:
            check_trace_dir(d, summary(d))
        except Failure as e:
            check("contact_force_n[100]" in str(e), f"caught, but as {e}")
            return
        raise Failure("a one-ulp change went unnoticed")

    def no_trace():
        d = os.path.join(tmp, "default")  # holds the traces of default_run: they must go
        p = run_pcsim(pcsim, ["run", "--trace", "none", "--out", d])
        left = sorted(f for f in os.listdir(d) if f.startswith("trace."))
        check(left == [], f"stale traces left: {left}")
        s = summary(d)
        check(s["trace"] == {"files": [], "rows": 0, "every": 1}, f"trace {s['trace']}")
        check("removed" in p.stderr, "the removal is said")

    def sweep_and_merge():
        spec = os.path.join(tmp, "spec.toml")
        with open(spec, "w") as f:
            f.write('controllers = ["pid"]\nmodes = ["sensor"]\ndelays_ms = [0, 20]\n'
                    'set = ["pantograph.preset=multibody"]\n')
        whole = os.path.join(tmp, "sweep")
        run_pcsim(pcsim, ["sweep", "--spec", spec, "--out", whole, "--format", "npz,mat"])
        z = check_results(whole)
        check(set(z["verdict"]) >= {"diverged"}, "the sweep has a diverged row (NaN, message)")
        check(any("," in r for r in z["reason"]), "a reason with a comma (quoted in the CSV)")
        shards = []
        for k in (1, 2):
            sd = os.path.join(tmp, f"shard{k}")
            run_pcsim(pcsim, ["sweep", "--spec", spec, "--out", sd, "--shard", f"{k}/2"])
            shards.append(sd)
        merged = os.path.join(tmp, "merged")
        run_pcsim(pcsim, ["merge", "--out", merged, "--format", "csv,mat,npz", *shards])
        zm = check_results(merged)
        for h in z.files:
            a, b = z[h], zm[h]
            same = (np.array_equal(a.view(np.uint64), b.view(np.uint64))
                    if a.dtype == np.float64 else np.array_equal(a, b))
            check(same, f"merged {h} differs from the whole sweep's")

    def reproduce():
        check_results(a.reproduce)

    case("pcsim run: trace.npz and trace.mat equal trace.csv and summary.json", default_run)
    case("a stopped run writes its evidence in every format", stopped_run)
    case("--trace-every 7, gains, infinities", decimated_run_with_inf)
    case("the check notices a value one ulp off", the_check_can_fail)
    case("--trace none writes summary.json only and removes stale traces", no_trace)
    case("sweep and merge: results.npz and results.mat equal results.csv", sweep_and_merge)
    if a.reproduce:
        case("reproduce: results.npz and results.mat equal results.csv", reproduce)
    print(f"numpy {np.__version__}, scipy {__import__('scipy').__version__}, "
          f"pandas {pd.__version__}")
    return cases.close()


if __name__ == "__main__":
    sys.exit(main())
