"""Per-sample overhead of a controller in Python against a command-line run.

    python crates/pcsim-py/examples/bench_overhead.py [--pcsim target/release/pcsim] [--repeat 5]

Times, on the default scenario with the paper's PID (gain_scale 0.1), the time loop of:
the CLI (`pcsim run --trace none`, its summary's `wall_s`), `pcsim.run` with the built-in PID,
`pcsim.run(controller=f)` with the same PID written in Python (the loop in Rust calls f each
sample), a Python loop over `Session.observe()` / `Session.step()`, and `Session.step_block`
with precomputed torques. Prints the fastest of the repeats and the overhead per controller
sample against the CLI. Timings on a shared machine are noisy: compare within one run.
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

import pcsim

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests"))
from paper_pid import PaperPid  # noqa: E402

OV = {"control.controller": "pid", "control.gain_scale": 0.1}


def best(f, repeat):
    ts = []
    for _ in range(repeat):
        ts.append(f())
    return min(ts)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--pcsim", default=os.path.join("target", "release", "pcsim"))
    ap.add_argument("--repeat", type=int, default=5)
    a = ap.parse_args()
    ref = pcsim.run(overrides=OV, trace=False)
    c = ref.summary["scenario"]["control"]
    ts = c["sample_time_ms"] * 1e-3
    samples = pcsim.Session(overrides=OV, trace=False).samples

    def pid():
        return PaperPid(ts, c["kp"], c["ki"], c["kd"], scale=c["gain_scale"])

    def cli():
        with tempfile.TemporaryDirectory() as d:
            args = [a.pcsim, "run", "--trace", "none", "--out", d]
            for k, v in OV.items():
                args += ["--set", f"{k}={v}"]
            subprocess.run(args, check=True, capture_output=True)
            with open(os.path.join(d, "summary.json")) as f:
                return json.load(f)["wall_s"]

    def builtin():
        return pcsim.run(overrides=OV, trace=False).summary["wall_s"]

    def callback():
        return pcsim.run(overrides={"control.gain_scale": 0.1}, controller=pid(), trace=False).summary["wall_s"]

    def python_loop():
        s = pcsim.Session(trace=False)
        f = pid()
        t0 = time.perf_counter()
        while not s.done:
            s.step(f(s.observe()))
        return time.perf_counter() - t0

    def block():
        s = pcsim.Session(trace=False)
        u = np.zeros(s.samples)
        t0 = time.perf_counter()
        s.step_block(u)
        return time.perf_counter() - t0

    rows = [
        ("CLI run, built-in PID (wall_s)", cli),
        ("pcsim.run, built-in PID", builtin),
        ("pcsim.run(controller=python PID)", callback),
        ("Python loop observe()/step()", python_loop),
        ("Session.step_block (no control)", block),
    ]
    print(f"default scenario, {samples} controller samples; fastest of {a.repeat}")
    base = None
    for name, f in rows:
        t = best(f, a.repeat)
        base = t if base is None else base
        print(f"  {name:<36} {t * 1e3:8.2f} ms  {t / samples * 1e9:8.0f} ns/sample  "
              f"overhead {(t - base) / samples * 1e9:+8.0f} ns/sample")
    assert ref.verdict == "ok"


if __name__ == "__main__":
    main()
