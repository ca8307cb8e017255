"""Typed stubs of the native module (the public API is re-exported by ``pcsim``)."""

from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np
import numpy.typing as npt

VERSION: str
RESULTS_COLUMNS: List[str]

_Parts = Tuple[str, List[str], Dict[str, npt.NDArray[np.float64]]]

def scenario_toml(
    path: Optional[str] = None,
    text: Optional[str] = None,
    sets: Sequence[Tuple[str, str]] = ...,
    commented: bool = True,
) -> str: ...
def presets_json() -> Tuple[str, str]: ...
def run_builtin(
    path: Optional[str] = None,
    text: Optional[str] = None,
    sets: Sequence[Tuple[str, str]] = ...,
    trace: bool = True,
) -> _Parts: ...
def sweep_plan(
    spec_path: Optional[str] = None,
    spec_text: Optional[str] = None,
    path: Optional[str] = None,
    text: Optional[str] = None,
    sets: Sequence[Tuple[str, str]] = ...,
) -> Tuple[str, str, int, str]: ...
def sweep_case(spec_toml: str, base_toml: str, index: int) -> Tuple[Any, ...]: ...

class Observation:
    """What the controller sees at one sample."""

    @property
    def error_n(self) -> float:
        """The measured contact-force error Fc − f0 after the anti-alias filter, the sensor
        noise and the sensor delay, N."""
    @property
    def force_n(self) -> float:
        """The measured (delayed) contact force f0 + error_n, N."""
    @property
    def time_s(self) -> float:
        """The time of the sample instant, s."""
    @property
    def position_m(self) -> float:
        """The pantograph's position along the line at the sample instant, m."""
    @property
    def sample(self) -> int:
        """The sample's index (0 at the start of the run)."""

class SessionState:
    """A copy of a session's state, for ``Session.set_state``."""

    @property
    def time_s(self) -> float: ...

class Session:
    """The closed loop stepped one controller sample at a time (see ``pcsim.Session``)."""

    def __new__(
        cls,
        path: Optional[str] = None,
        text: Optional[str] = None,
        sets: Sequence[Tuple[str, str]] = ...,
        trace: bool = True,
    ) -> "Session": ...
    def observe(self) -> Observation:
        """What the controller sees at the current sample (``SessionError`` once done)."""
    def step(self, torque_nm: float) -> None:
        """One controller sample with ``torque_nm`` (N m, positive raises the head) entering
        the actuator delay line; ``NumericalError`` if the run stops in it."""
    def step_block(self, torques: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """One sample per torque, the GIL released; returns the error observed after each
        sample (NaN after the last sample of the line); stops at the end of the line."""
    def drive(self, controller: Callable[[Observation], float]) -> None:
        """Runs ``controller(observation) -> torque_nm`` to the end of the line."""
    @property
    def done(self) -> bool:
        """Whether the session has ended (the end of the line, or the run stopped)."""
    @property
    def failure(self) -> Optional[Dict[str, Any]]:
        """What stopped the run early (``kind``, ``time_s``, ``position_m``, ``message``)."""
    @property
    def sample(self) -> int:
        """Samples taken."""
    @property
    def samples(self) -> int:
        """Samples of the whole line."""
    @property
    def time_s(self) -> float:
        """Time of the plant, s."""
    @property
    def position_m(self) -> float:
        """Position of the pantograph, m."""
    @property
    def contact_force_n(self) -> float:
        """The true contact force now (not delayed, filtered or noisy), N."""
    @property
    def last_sample_min_force_n(self) -> float:
        """The smallest true contact force over the plant steps of the last sample, N."""
    @property
    def applied_torque_nm(self) -> float:
        """The torque applied over the last plant step (after delay, limit and lag), N m."""
    @property
    def target_n(self) -> float:
        """Target force f0, N."""
    @property
    def sample_time_s(self) -> float:
        """Controller sample period Ts, s."""
    @property
    def dt_s(self) -> float:
        """Plant time step, s."""
    @property
    def torque_limit_nm(self) -> Optional[float]:
        """The actuator's torque limit, N m (``None``: no limit)."""
    @property
    def delay_samples(self) -> Tuple[int, int]:
        """Sensor and actuator delay, samples."""
    @property
    def span_m(self) -> float:
        """Span length, m."""
    @property
    def stats_window_m(self) -> Tuple[float, float]:
        """The statistics window (start, end), m."""
    @property
    def scenario(self) -> str:
        """The complete scenario as TOML text."""
    def state(self) -> SessionState:
        """A copy of the state (the plant, delay lines, filters, noise, recording so far)."""
    def set_state(self, state: SessionState) -> None:
        """Restores a state of the same session; stepping on replays the same bits."""
    def result_parts(self, controller: str = "python") -> _Parts: ...
