"""pcsim: a pantograph under a rigid catenary with active control of the contact force.

The simulator of the ``pcsim`` command line, in Python:

* :func:`run` — a whole run (the scenario's built-in controller, or your own Python function),
  its ``summary.json`` statistics and its ``trace.csv`` columns as NumPy arrays;
* :class:`Session` — the closed loop stepped one controller sample at a time from Python, with
  the scenario's sensor and actuator delays, hold, lag, torque limit and noise applied exactly as
  in a command-line run;
* :func:`sweep` — the cases of ``pcsim sweep`` on any ``concurrent.futures`` executor (a process
  pool, a Dask cluster), as a DataFrame with the columns of ``results.csv``;
* :mod:`pcsim.gym` — a Gymnasium environment, ``"pcsim/Pantograph-v0"``;
* :func:`scenario`, :func:`presets` — the scenario template and the presets.

Scenarios are given as a path to a TOML file, TOML text, a dict of the file's tables, or
``None`` for the defaults, with overrides as ``{"train.speed_kmh": 250}`` (or a list of
``"KEY=VALUE"`` strings, as ``--set`` takes them). Bad input raises :class:`ScenarioError`;
a run that stops early raises :class:`NumericalError`.
"""

from __future__ import annotations

import json
from typing import Any, Callable, Dict, Optional

from . import _pcsim
from ._args import OverridesLike, ScenarioLike, resolve
from ._errors import NumericalError, ScenarioError, SessionError
from ._pcsim import Observation, SessionState
from ._result import RunResult
from ._sweep import sweep

__version__ = _pcsim.VERSION

__all__ = [
    "run",
    "Session",
    "SessionState",
    "Observation",
    "RunResult",
    "sweep",
    "scenario",
    "presets",
    "presets_table",
    "ScenarioError",
    "NumericalError",
    "SessionError",
    "RESULTS_COLUMNS",
    "__version__",
]

#: The columns of ``results.csv`` (and of :func:`sweep`'s DataFrame), in order.
RESULTS_COLUMNS = list(_pcsim.RESULTS_COLUMNS)


def _raise_on_failure(result: RunResult) -> RunResult:
    f = result.summary.get("failure")
    if f is not None:
        raise NumericalError(f["message"], f["kind"], f["time_s"], f["position_m"], result)
    return result


class Session(_pcsim.Session):
    """The closed loop of a scenario, stepped one controller sample (``Ts``) at a time.

    ``Session(scenario=None, overrides=None, *, trace=True)`` builds the line, the pantograph
    and the loop of the scenario: the sensor (anti-alias filter, noise, sensor delay line), the
    zero-order hold, the actuator delay line, its torque limit and lag, all applied in Rust
    exactly as in ``pcsim run``. Python supplies the controller::

        s = pcsim.Session(overrides={"control.sensor_delay_ms": 20})
        while not s.done:
            obs = s.observe()          # the delayed measured error, time and position
            s.step(-3.7 * obs.error_n) # the torque for the next sample, N m
        print(s.summary()["std_n"])

    ``step_block(torques)`` takes many samples in one call (the GIL released);
    ``state()`` / ``set_state(st)`` copy the state out and put it back (a roll-back replays the
    same bits). ``trace=False`` records only what the statistics need.

    A run that stops early (numerical failure, pantograph on its stop) raises
    :class:`NumericalError` from the step that stopped it; the session is then ``done`` and
    ``failure`` says what happened.
    """

    def __new__(
        cls, scenario: ScenarioLike = None, overrides: OverridesLike = None, *, trace: bool = True
    ) -> "Session":
        path, text, sets = resolve(scenario, overrides)
        return super().__new__(cls, path, text, sets, trace)

    def __init__(
        self, scenario: ScenarioLike = None, overrides: OverridesLike = None, *, trace: bool = True
    ) -> None:
        pass

    def result(self, controller: str = "python") -> RunResult:
        """The run's statistics and trace (as :func:`run` returns them), once the session is
        ``done``. ``controller`` names the controller in the summary. A run that stopped early
        gives its result up to the failure (statistics ``None``, verdict ``diverged``)."""
        return RunResult._from_parts(self.result_parts(controller))

    def summary(self, controller: str = "python") -> Dict[str, Any]:
        """The statistics of ``pcsim run`` (the keys of ``summary.json``), once ``done``."""
        return self.result(controller).summary

    def run(self, controller: Callable[[Observation], float]) -> RunResult:
        """Runs ``controller(observation) -> torque_nm`` from the current sample to the end of
        the line and returns the result; raises :class:`NumericalError` if the run stops."""
        self.drive(controller)
        return _raise_on_failure(self.result(_name(controller)))


def _name(controller: Any) -> str:
    n = getattr(controller, "__name__", None) or type(controller).__name__
    return f"python:{n}"


def run(
    scenario: ScenarioLike = None,
    overrides: OverridesLike = None,
    *,
    controller: Optional[Callable[[Observation], float]] = None,
    trace: bool = True,
) -> RunResult:
    """Runs a scenario to the end of the line, as ``pcsim run`` does.

    Args:
        scenario: a TOML file path, TOML text, a dict of the file's tables, or ``None`` for the
            built-in default (``pcsim.scenario()`` prints it).
        overrides: ``{"train.speed_kmh": 250, "control.controller": "pid"}`` or
            ``["train.speed_kmh=250"]``, applied in order after the scenario.
        controller: your controller, ``f(observation) -> torque_nm`` (N m, positive raises the
            head), called once per controller sample from the loop in Rust in place of the
            scenario's controller; ``observation`` is an :class:`Observation` (the measured
            error after the sensor delay, the time, the position). ``None`` runs the scenario's
            built-in controller with the GIL released.
        trace: record the ``trace.csv`` columns (``False``: statistics only).

    Returns:
        A :class:`RunResult` with ``.summary`` (the keys of ``summary.json``), ``.trace``
        (NumPy arrays) and ``.to_pandas()``.

    Raises:
        ScenarioError: bad input, naming the field, the value and the valid range.
        NumericalError: the run stopped early; ``.result`` holds it up to the failure.
    """
    if controller is None:
        path, text, sets = resolve(scenario, overrides)
        return _raise_on_failure(
            RunResult._from_parts(_pcsim.run_builtin(path, text, sets, trace))
        )
    if not callable(controller):
        raise ScenarioError(
            f"controller = {controller!r} is out of range: a callable f(observation) -> torque_nm",
            "controller",
            repr(controller),
            "a callable f(observation) -> torque_nm",
        )
    return Session(scenario, overrides, trace=trace).run(controller)


def scenario(
    scenario: ScenarioLike = None, overrides: OverridesLike = None, *, commented: bool = True
) -> str:
    """The scenario as TOML text. Without arguments: the commented template of the defaults that
    ``pcsim scenario`` prints (every key with its unit, range and default). With a scenario or
    overrides: that scenario, resolved and validated (``commented=False``: every key, plainly,
    as ``trace.npz`` stores it; it reads back to the same scenario)."""
    path, text, sets = resolve(scenario, overrides)
    return _pcsim.scenario_toml(path, text, sets, commented)


def presets() -> Dict[str, Dict[str, Dict[str, Any]]]:
    """Every preset with its values and source, as ``pcsim presets`` lists them:
    ``{"catenary": {name: {...}}, "pantograph": {name: {...}}}`` (values in SI units with the
    unit in the key; ``default`` marks the default preset; a pantograph's ``model`` is its
    model's name, spelt as the presets are: ``"lumped"``, ``"multibody"``, ``"one-mass"``)."""
    text, _ = _pcsim.presets_json()
    return json.loads(text)


def presets_table() -> str:
    """The table ``pcsim presets`` prints."""
    return _pcsim.presets_json()[1]
