"""Whole runs: the summary and trace are the command line's, the GIL is released during a run,
bad input and stopped runs raise with the field, value and range."""

import json
import math
import struct
import threading
import time

import numpy as np
import pytest

import pcsim

# A short line: 12 spans, the window over spans 4 to 10.
LINE = {"catenary.spans": 12, "train.start_m": 17, "stats.skip_start_spans": 4, "stats.skip_end_spans": 2}
from conftest import cli, read_csv

SMALL = {**LINE, "control.controller": "pid", "control.gain_scale": 0.1}
WALL = {"wall_s", "total_wall_s", "mode_build_s"}


def bits(x):
    return struct.pack("<d", float(x))


def sets(d):
    out = []
    for k, v in d.items():
        out += ["--set", f"{k}={v}"]
    return out


@pytest.fixture(scope="module")
def cli_run(pcsim_bin, tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    r = cli(pcsim_bin, "run", "--out", str(out), *sets(SMALL))
    assert r.returncode == 0, r.stderr
    return out


def test_summary_is_summary_json(cli_run):
    want = json.loads((cli_run / "summary.json").read_text())
    got = pcsim.run(overrides=SMALL).summary
    assert set(got) == set(want)
    for k in set(want) - WALL - {"trace"}:
        assert got[k] == want[k], k
    assert got["trace"] == {"files": [], "rows": want["trace"]["rows"], "every": want["trace"]["every"]}
    assert got["std_n"] > 0 and got["verdict"] == "ok"


def test_trace_is_trace_csv_bit_for_bit(cli_run):
    header, rows = read_csv(cli_run / "trace.csv")
    r = pcsim.run(overrides=SMALL)
    assert r.columns == header
    assert list(r.trace) == header
    for j, name in enumerate(header):
        a = r.trace[name]
        assert a.dtype == np.float64 and a.ndim == 1 and len(a) == len(rows)
        assert all(bits(float(row[j])) == bits(v) for row, v in zip(rows, a)), name
    df = r.to_pandas()
    assert list(df.columns) == header and len(df) == len(rows)
    assert np.array_equal(df["contact_force_n"].to_numpy(), r.trace["contact_force_n"])


def test_trace_arrays_are_handed_over_without_copy():
    r = pcsim.run(overrides=SMALL)
    for a in r.trace.values():
        # The run's own buffer: NumPy does not own it, a Rust container does.
        assert not a.flags["OWNDATA"] and a.base is not None
    assert pcsim.run(overrides=SMALL, trace=False).trace == {}


def test_scenario_forms_agree(tmp_path):
    text = "[train]\nstart_m = 17\n[catenary]\nspans = 12\n[stats]\nskip_start_spans = 4\nskip_end_spans = 2\n[control]\ncontroller = \"pid\"\ngain_scale = 0.1\n"
    f = tmp_path / "s.toml"
    f.write_text(text)
    want = pcsim.run(overrides=SMALL, trace=False).std_n
    nested = {"train": {"start_m": 17}, "catenary": {"spans": 12}, "stats": {"skip_start_spans": 4, "skip_end_spans": 2}, "control": {"controller": "pid", "gain_scale": 0.1}}
    for scenario, overrides in [
        (text, None),
        (str(f), None),
        (f, None),
        (nested, None),
        (None, [f"{k}={v}" for k, v in SMALL.items()]),
    ]:
        assert bits(pcsim.run(scenario, overrides, trace=False).std_n) == bits(want)


def test_the_run_releases_the_gil():
    ticks = []
    done = threading.Event()

    def work():
        try:
            pcsim.run(overrides={"train.speed_kmh": 100})
        finally:
            done.set()

    t = threading.Thread(target=work)
    t0 = time.perf_counter()
    t.start()
    while not done.is_set():
        ticks.append(time.perf_counter())
        time.sleep(0.001)
    t.join()
    # This thread kept running Python code while the run was in Rust.
    assert time.perf_counter() - t0 > 0.02
    assert len(ticks) > 5


@pytest.mark.parametrize(
    "overrides, field, value",
    [
        ({"catenary.spans": 0}, "catenary.spans", "0"),
        ({"train.speed_kmh": -5}, "train.speed_kmh", "-5"),
        ({"control.sensor_delay_ms": -1}, "control.sensor_delay_ms", "-1"),
    ],
)
def test_bad_values_name_field_value_and_range(overrides, field, value):
    with pytest.raises(pcsim.ScenarioError) as e:
        pcsim.run(overrides=overrides)
    assert isinstance(e.value, ValueError)
    assert e.value.field == field and field in str(e.value)
    if value is not None:
        assert e.value.value == value
    assert e.value.range


def test_unknown_keys_missing_files_and_bad_overrides():
    with pytest.raises(pcsim.ScenarioError, match="control.controler"):
        pcsim.run(overrides={"control.controler": "pid"})
    with pytest.raises(pcsim.ScenarioError, match="no-such-file.toml"):
        pcsim.run("no-such-file.toml")
    with pytest.raises(pcsim.ScenarioError, match="KEY=VALUE"):
        pcsim.run(overrides=["catenary.spans"])
    with pytest.raises(pcsim.ScenarioError, match="controller"):
        pcsim.run(controller=42)


def test_a_stopped_run_raises_numerical_error_with_its_result():
    ov = {"control.controller": "pid", "control.sensor_delay_ms": 20, "control.actuator_delay_ms": 20}
    with pytest.raises(pcsim.NumericalError) as e:
        pcsim.run(overrides=ov)
    err = e.value
    assert err.kind == "end-stop" and err.time_s > 0 and err.position_m > 0
    s = err.result.summary
    assert s["completed"] is False and s["verdict"] == "diverged" and s["std_n"] is None
    assert s["failure"]["time_s"] == err.time_s
    assert len(err.result.trace["time_s"]) > 0


def test_scenario_and_presets_mirror_the_cli(pcsim_bin):
    assert pcsim.scenario() == cli(pcsim_bin, "scenario").stdout
    assert pcsim.presets_table() == cli(pcsim_bin, "presets").stdout
    p = pcsim.presets()
    assert set(p) == {"catenary", "pantograph"}
    assert sum(v["default"] for v in p["catenary"].values()) == 1
    assert "dsa250" in p["pantograph"] and p["pantograph"]["dsa250"]["masses_kg"]
    # Each preset names its own model, not "lumped or else multibody".
    models = {name: v["model"] for name, v in p["pantograph"].items()}
    assert models["dsa250"] == "lumped" and models["multibody"] == "multibody"
    # Spelt as the scenario and `pcsim presets` spell names, with a hyphen.
    assert models["one-mass"] == "one-mass"
    assert all("_" not in m for m in models.values()), models
    # A resolved scenario reads back to the same run.
    text = pcsim.scenario(overrides=SMALL, commented=False)
    assert bits(pcsim.run(text, trace=False).std_n) == bits(pcsim.run(overrides=SMALL, trace=False).std_n)
    assert "spans = 12" in text


def test_a_cache_that_cannot_be_written_is_a_warning_not_an_error(tmp_path):
    """The catenary modes' cache in a directory that cannot be made (under a file): the run
    is the one without a cache, and stderr says why nothing was kept (in a fresh process, whose
    cache is set up from its environment on the first catenary built)."""
    import os
    import subprocess
    import sys

    blocker = tmp_path / "a-file"
    blocker.write_text("not a directory")
    code = (
        "import json, pcsim\n"
        f"r = pcsim.run(overrides={LINE!r}, trace=False)\n"
        "print(json.dumps(r.summary['std_n']))\n"
    )
    env = {**os.environ, "PCSIM_CACHE_DIR": str(blocker / "cache")}
    env.pop("PCSIM_CACHE", None)
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    assert r.returncode == 0, r.stderr
    assert "warning: cache directory" in r.stderr and "not written" in r.stderr, r.stderr
    off = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env={**env, "PCSIM_CACHE": "off"}
    )
    assert off.returncode == 0 and off.stderr == "", off.stderr
    assert r.stdout == off.stdout
