"""The result of a whole run."""

from __future__ import annotations

import json
from typing import Any, Dict, List

import numpy as np

__all__ = ["RunResult"]


class RunResult:
    """A run's statistics and trace, as ``pcsim run`` writes them to ``summary.json`` and
    ``trace.csv``.

    Attributes:
        summary: a dict with exactly the keys of ``summary.json`` (the verdict, the window's
            statistics such as ``std_n``, the σ of the 20 Hz contact force in N, the run's
            figures and the complete scenario). No file is written, so ``summary["trace"]
            ["files"]`` is empty. A statistic that is undefined (a run that stopped early) is
            ``None``, as in the file.
        trace: a dict of 1-D float64 NumPy arrays, one per column of ``trace.csv`` in the file's
            order (SI units, names with the unit). The arrays are the run's own buffers, handed
            over without a copy. Empty when the run was made with ``trace=False``.
        columns: the names of ``trace``'s columns in ``trace.csv``'s order.
    """

    __slots__ = ("summary", "trace", "columns")

    def __init__(self, summary: Dict[str, Any], columns: List[str], trace: Dict[str, np.ndarray]):
        self.summary = summary
        self.columns = columns
        self.trace = trace

    @classmethod
    def _from_parts(cls, parts: Any) -> "RunResult":
        text, columns, arrays = parts
        return cls(json.loads(text), list(columns), {c: arrays[c] for c in columns})

    @property
    def verdict(self) -> str:
        """``ok``, ``contact-loss``, ``growing`` or ``diverged``: only for ``ok`` do σ and the
        other statistics stand as a measurement."""
        return self.summary["verdict"]

    @property
    def stable(self) -> bool:
        """Whether the verdict is ``ok``."""
        return bool(self.summary["stable"])

    @property
    def std_n(self) -> float:
        """σ of the 20 Hz low-pass contact force over the statistics window, N (NaN for a run
        that stopped early). Check :attr:`verdict` before quoting it."""
        v = self.summary["std_n"]
        return float("nan") if v is None else float(v)

    def to_pandas(self) -> "Any":
        """The trace as a pandas DataFrame, one column per ``trace.csv`` column, in its order."""
        import pandas as pd

        return pd.DataFrame({c: self.trace[c] for c in self.columns}, columns=self.columns)

    def __repr__(self) -> str:
        s = self.summary
        rows = len(self.trace[self.columns[0]]) if self.columns else 0
        return (
            f"RunResult(controller={s['controller']!r}, verdict={s['verdict']!r}, "
            f"std_n={self.std_n:.6g}, rows={rows})"
        )
