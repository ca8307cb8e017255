"""Shared helpers: the command-line binary the Python results are checked against."""

import csv
import os
import subprocess
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

ROOT = Path(__file__).resolve().parents[3]


@pytest.fixture(scope="session")
def pcsim_bin():
    """The `pcsim` binary (PCSIM_BIN, else target/release/pcsim of this repository)."""
    p = Path(os.environ.get("PCSIM_BIN", ROOT / "target" / "release" / "pcsim"))
    if not p.is_file():
        pytest.fail(f"the pcsim binary is missing at {p}: build it (cargo build --release) or set PCSIM_BIN")
    return p


def cli(pcsim_bin, *args, cwd=None):
    out = subprocess.run([str(pcsim_bin), *args], capture_output=True, text=True, cwd=cwd)
    return out


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], rows[1:]
