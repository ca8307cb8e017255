#!/usr/bin/env bash
# Creates (or updates) the project's Python virtual environment and prints its python.
#
#   scripts/python-env.sh            # the venv in target/venv (PCSIM_VENV overrides the place)
#   "$(scripts/python-env.sh)" -c 'import numpy, scipy'
#
# The venv holds the packages of scripts/python-requirements.txt, installed from PyPI with pip.
# Nothing is reinstalled when the venv already satisfies them, so later jobs (the Python
# checks, a Python package's tests) reuse it. Needs Python 3 with its venv module
# (Debian: python3-venv). Progress goes to stderr; stdout is the python's path only.
set -euo pipefail
cd "$(dirname "$0")/.."
venv="${PCSIM_VENV:-target/venv}"
req="scripts/python-requirements.txt"
py3="${PYTHON:-python3}"
if ! command -v "$py3" >/dev/null 2>&1; then
    echo "python-env: $py3 not found; install Python 3 (or set PYTHON)" >&2
    exit 1
fi
if [ ! -x "$venv/bin/python" ]; then
    echo "python-env: creating $venv with $("$py3" --version 2>&1)" >&2
    "$py3" -m venv "$venv" >&2
fi
py="$venv/bin/python"
stamp="$venv/.pcsim-requirements"
if [ -f "$stamp" ] && cmp -s "$stamp" "$req" && "$py" -c 'import numpy, scipy, pandas, fmpy' 2>/dev/null; then
    echo "python-env: $venv is up to date" >&2
else
    echo "python-env: installing $(grep -v '^#' "$req" | tr '\n' ' ')into $venv" >&2
    "$py" -m pip install --quiet --disable-pip-version-check -r "$req" >&2
    cp "$req" "$stamp"
fi
# An absolute path, so callers in other directories can use it.
echo "$(cd "$(dirname "$py")" && pwd)/python"
