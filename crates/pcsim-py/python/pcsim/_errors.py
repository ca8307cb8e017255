"""The exceptions of pcsim."""

from __future__ import annotations

from typing import Any, Optional

__all__ = ["ScenarioError", "NumericalError", "SessionError"]


class ScenarioError(ValueError):
    """Bad input: a scenario, an override, a sweep spec or an argument out of its range.

    The message names the field, the value and the valid range, as the command line does. When
    the error is about one field, ``field``, ``value`` and ``range`` hold them (else ``None``).
    """

    def __init__(
        self,
        message: str,
        field: Optional[str] = None,
        value: Optional[str] = None,
        range: Optional[str] = None,
    ) -> None:
        super().__init__(message)
        self.field = field
        self.value = value
        self.range = range


class NumericalError(RuntimeError):
    """A run stopped before the end of the line.

    ``kind`` is ``"numerical"`` (the numerical solution blew up) or ``"end-stop"`` (the closed
    loop drove the pantograph onto its stop, a physical event of that loop and its gains);
    ``time_s`` and ``position_m`` say when and where; ``result`` is the run up to the failure
    (a :class:`pcsim.RunResult`, whose statistics are NaN) where there is one, else ``None``.
    """

    def __init__(
        self,
        message: str,
        kind: str = "numerical",
        time_s: float = float("nan"),
        position_m: float = float("nan"),
        result: Any = None,
    ) -> None:
        super().__init__(message)
        self.kind = kind
        self.time_s = time_s
        self.position_m = position_m
        self.result = result


class SessionError(RuntimeError):
    """A session used out of turn: stepped after its end, asked for its statistics before the
    end of the line, or given a state of another shape."""
