"""``pcsim sweep`` on a ``concurrent.futures`` executor."""

from __future__ import annotations

import math
import os
from typing import Any, List, Mapping, Optional, Sequence, Tuple, Union

from . import _pcsim
from ._args import OverridesLike, ScenarioLike, resolve, toml_value
from ._errors import ScenarioError

__all__ = ["sweep"]

SpecLike = Union[None, str, "os.PathLike[str]", Mapping[str, Any]]


def _spec_args(spec: SpecLike) -> Tuple[Optional[str], Optional[str]]:
    if spec is None:
        return None, None
    if isinstance(spec, os.PathLike):
        return os.fspath(spec), None
    if isinstance(spec, str):
        if "\n" in spec or "=" in spec or not spec.strip():
            return None, spec
        return spec, None
    if isinstance(spec, Mapping):
        return None, "".join(f"{k} = {toml_value(v, str(k))}\n" for k, v in spec.items())
    raise ScenarioError(
        f"spec = {spec!r} is out of range: a TOML file path, TOML text, a dict or None",
        "spec",
        repr(spec),
        "a TOML file path, TOML text, a dict or None",
    )


def _run_case(spec_toml: str, base_toml: str, index: int) -> Tuple[Any, ...]:
    """One case in a worker (a module-level function, so that process pools and Dask can send
    it by name)."""
    return tuple(_pcsim.sweep_case(spec_toml, base_toml, index))


def _finalize(rows: List[List[Any]]) -> None:
    """``change_pct`` of every row against the baseline (case 0), as ``pcsim sweep`` computes it:
    100 (σ − σ₀)/σ₀ for every row with a finite σ, NaN when the row or the baseline has none."""
    std = _pcsim.RESULTS_COLUMNS.index("std_n")
    change = _pcsim.RESULTS_COLUMNS.index("change_pct")
    base = None
    for r in rows:
        if r[0] == 0 and math.isfinite(r[std]) and r[std] > 0.0:
            base = r[std]
            break
    for r in rows:
        if base is not None and math.isfinite(r[std]):
            r[change] = 100.0 * (r[std] - base) / base
        else:
            r[change] = math.nan


def sweep(
    spec: SpecLike = None,
    executor: Any = None,
    *,
    scenario: ScenarioLike = None,
    overrides: OverridesLike = None,
    cases: Optional[Sequence[int]] = None,
) -> Any:
    """Runs the cases of ``pcsim sweep`` and returns them as a pandas DataFrame with the columns
    of ``results.csv`` (:data:`pcsim.RESULTS_COLUMNS`), one row per case in case order.

    The cases are built exactly as ``pcsim sweep --spec SPEC [--scenario S] [--set ...]`` builds
    them (the baseline first, then each controller's zero-delay case and controller × mode ×
    delay) and give the same numbers to the bit: the DataFrame equals the command's
    ``results.csv``.

    Args:
        spec: the sweep spec: a TOML file path, TOML text, a dict (``controllers``, ``modes``,
            ``delays_ms``, ``set``) or ``None`` for the default sweep.
        executor: any ``concurrent.futures.Executor`` the cases are submitted to, one task per
            case (a Dask ``distributed.Client(...).get_executor()`` works unchanged). ``None``:
            a process pool with one worker per core.
        scenario, overrides: the base scenario, as for :func:`pcsim.run`; the overrides apply
            after the spec's ``set``, as ``--set`` does.
        cases: run only these case indices (the baseline, case 0, is what ``change_pct`` is
            measured against: leave it in, or ``change_pct`` is NaN).

    Raises:
        ScenarioError: a bad spec or scenario (a case that cannot be built is a row with the
            verdict ``invalid`` and the reason, as in ``results.csv``).
    """
    import pandas as pd

    spec_path, spec_text = _spec_args(spec)
    path, text, sets = resolve(scenario, overrides)
    spec_toml, base_toml, n, _fingerprint = _pcsim.sweep_plan(spec_path, spec_text, path, text, sets)
    indices = list(range(n)) if cases is None else [int(i) for i in cases]
    for i in indices:
        if not 0 <= i < n:
            raise ScenarioError(
                f"cases: case {i} is out of range: 0 to {n - 1} (the sweep has {n} cases)",
                "cases",
                str(i),
                f"0 to {n - 1}",
            )
    own = executor is None
    if own:
        import concurrent.futures
        import multiprocessing

        executor = concurrent.futures.ProcessPoolExecutor(
            max_workers=os.cpu_count() or 1, mp_context=multiprocessing.get_context("spawn")
        )
    try:
        futures = [executor.submit(_run_case, spec_toml, base_toml, i) for i in indices]
        rows = [list(f.result()) for f in futures]
    finally:
        if own:
            executor.shutdown()
    _finalize(rows)
    cols = list(_pcsim.RESULTS_COLUMNS)
    df = pd.DataFrame(rows, columns=cols)
    df = df.astype({"case": "int64", "stable": "bool"})
    for c in cols:
        if c not in ("case", "controller", "delay_mode", "verdict", "stable", "reason"):
            df[c] = df[c].astype("float64")
    return df
