"""What the Python checks of pcsim's files share: the command line and the set-up of a check
script, the failure of a check, the runner that counts the checks and prints one line per check,
a run of the pcsim binary and the reading of a run's summary.json.

`check_formats.py` and `check_fmu.py` import it from their own directory (a script's directory
is the first entry of Python's module path).
"""

import argparse
import json
import os
import subprocess
import tempfile
import traceback


class Failure(Exception):
    pass


def check(cond, msg):
    if not cond:
        raise Failure(msg)


def start(doc, prefix, options=()):
    """The set-up of a check script whose docstring is `doc`: its command line (`--pcsim BINARY`
    and the `(flag, help)` pairs of `options`) parsed, the binary's absolute path, a fresh
    temporary directory named with `prefix` and the runner of its checks."""
    ap = argparse.ArgumentParser(description=doc.splitlines()[0])
    ap.add_argument("--pcsim", required=True, help="the pcsim binary")
    for flag, what in options:
        ap.add_argument(flag, help=what)
    a = ap.parse_args()
    return a, os.path.abspath(a.pcsim), tempfile.mkdtemp(prefix=prefix), Cases()


def run_pcsim(pcsim, args, code=0):
    """Runs the binary `pcsim` with `args`; a failed check unless it exits with `code`."""
    p = subprocess.run([pcsim, *args], capture_output=True, text=True)
    check(
        p.returncode == code,
        f"pcsim {' '.join(args)} exited {p.returncode}, expected {code}: {p.stderr.strip()[-600:]}",
    )
    return p


def read_summary(d):
    """The summary.json of a run's output directory `d`."""
    with open(os.path.join(d, "summary.json"), encoding="utf-8") as f:
        return json.load(f)


class Cases:
    """Runs checks one by one: `ok    NAME` or `FAIL  NAME: why` per check, then `close()`
    prints `N passed, N failed` and gives the exit code (1 if any failed)."""

    def __init__(self):
        self.passed = 0
        self.failed = 0

    def case(self, name, f):
        try:
            f()
            self.passed += 1
            print(f"ok    {name}", flush=True)
        except Exception as e:  # a failed check or an unexpected error: both are failures
            self.failed += 1
            detail = str(e) if isinstance(e, Failure) else traceback.format_exc()
            print(f"FAIL  {name}: {detail}", flush=True)

    def close(self):
        print(f"{self.passed} passed, {self.failed} failed")
        return 1 if self.failed else 0
