"""A Gymnasium environment of the pantograph's active control: ``"pcsim/Pantograph-v0"``.

Importing this module registers the environment::

    import gymnasium as gym
    import pcsim.gym  # registers "pcsim/Pantograph-v0"

    env = gym.make("pcsim/Pantograph-v0", overrides={"control.sensor_delay_ms": 20})

**Episode.** One run of the scenario: the line is run with no control up to the start of the
statistics window, the agent then acts once per controller sample ``Ts`` until the pantograph
leaves the window (``terminated``), and the rest of the line is run with no control so that the
final ``info["summary"]`` holds the run's statistics exactly as ``pcsim run`` computes them (the
keys of ``summary.json``; ``std_n`` is the σ of the 20 Hz contact force over the window). A run
that stops early (the pantograph on its stop, a numerical failure) terminates the episode with
``info["failure"]``.

**Action.** One value in [−1, 1], scaled to the torque limit: the torque on the hinge is
``action · max_torque_nm`` (N m, positive raises the head), entering the scenario's actuator delay
line, hold, lag and limit as in a command-line run. ``max_torque_nm`` is the scenario's
``control.torque_limit_nm`` when it sets one, else the argument (default 100 N m).

**Observation.** Five float32 values, all in a finite box: the delayed measured force error
``e/f0`` (what a controller sees: after the sensor delay, filter and noise), its change over the
last sample ``(e_k − e_{k−1})/f0 · 10``, both clipped to [−5, 5]; the position within the span as
``sin`` and ``cos`` of ``2π x / span``; the last action.

**Reward.** ``−((Fc − f0)/f0)²`` with the true contact force Fc at the new sample instant, less
``torque_penalty · action²``, less ``contact_loss_penalty`` when the contact force fell to zero
at any plant step of the sample; an early stop costs ``contact_loss_penalty · 10``.

**Seeding.** ``reset(seed=...)`` draws from the environment's generator the sensor-noise seed
(``control.noise_seed``: it matters when ``control.sensor_noise_n > 0``), the seed of the support
height errors (``catenary.irregularity.seed``: it matters when
``catenary.irregularity.support_height_sigma_mm > 0``) and the start position's phase within a
span (``train.start_m`` moved forward by up to one span). ``randomize=False`` keeps the scenario's
own values, so an episode is the scenario's run.

**Baselines.** Compare a policy's ``info["summary"]["std_n"]`` with the same scenario run with
no control (a zero action gives exactly ``pcsim.run(...)``'s σ with ``control.controller =
"none"``), with the paper's PID and with the best built-in controller (``pcsim.run(overrides=
{"control.controller": "dmc-fuzzy-pid"})`` and the others of ``pcsim sweep``). The built-in
controllers act over the whole line; a policy here acts over the window only.
"""

from __future__ import annotations

import math
from typing import Any, Dict, Optional, Tuple

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from . import Session
from ._args import OverridesLike, ScenarioLike, resolve
from ._errors import NumericalError

__all__ = ["PantographEnv", "ENV_ID"]

#: The registered id.
ENV_ID = "pcsim/Pantograph-v0"

_OBS_LIMIT = 5.0


class PantographEnv(gym.Env):
    """The pantograph's active control as a Gymnasium environment (see the module docs).

    Args:
        scenario, overrides: the scenario, as for :func:`pcsim.run`.
        max_torque_nm: the torque of action 1 when the scenario sets no torque limit, N m.
        torque_penalty: weight of ``action²`` in the reward.
        contact_loss_penalty: reward lost in a sample with loss of contact.
        randomize: draw the noise and irregularity seeds and the start phase at each reset.
        render_mode: none is supported (``None``).
    """

    metadata: Dict[str, Any] = {"render_modes": []}

    def __init__(
        self,
        scenario: ScenarioLike = None,
        overrides: OverridesLike = None,
        *,
        max_torque_nm: float = 100.0,
        torque_penalty: float = 1e-3,
        contact_loss_penalty: float = 10.0,
        randomize: bool = True,
        render_mode: Optional[str] = None,
    ) -> None:
        super().__init__()
        if render_mode is not None:
            raise ValueError(f"render_mode = {render_mode!r} is out of range: None (no rendering)")
        for name, v in (
            ("max_torque_nm", max_torque_nm),
            ("torque_penalty", torque_penalty),
            ("contact_loss_penalty", contact_loss_penalty),
        ):
            if not (math.isfinite(v) and v >= 0.0) or (name == "max_torque_nm" and v <= 0.0):
                rng = "finite and > 0" if name == "max_torque_nm" else "finite and >= 0"
                raise ValueError(f"{name} = {v!r} is out of range: {rng}")
        self._path, self._text, self._sets = resolve(scenario, overrides)
        self.torque_penalty = float(torque_penalty)
        self.contact_loss_penalty = float(contact_loss_penalty)
        self.randomize = bool(randomize)
        self.render_mode = render_mode
        # The scenario as given: its limit, start and span (validated here, so that a bad
        # scenario fails at construction).
        probe = Session(self._scenario_arg(), self._sets, trace=False)
        limit = probe.torque_limit_nm
        self.max_torque_nm = float(limit if limit is not None else max_torque_nm)
        self._span_m = probe.span_m
        self._start_m = probe.position_m
        self._f0 = probe.target_n
        self.action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        hi = np.array([_OBS_LIMIT, _OBS_LIMIT, 1.0, 1.0, 1.0], dtype=np.float32)
        self.observation_space = spaces.Box(-hi, hi, dtype=np.float32)
        self._session: Optional[Session] = None
        self._e_prev = 0.0
        self._last_action = 0.0

    def _scenario_arg(self) -> Any:
        return self._path if self._path is not None else self._text

    def _obs(self, e: float, x: float) -> np.ndarray:
        f0 = self._f0
        phase = 2.0 * math.pi * (x % self._span_m) / self._span_m
        return np.array(
            [
                min(max(e / f0, -_OBS_LIMIT), _OBS_LIMIT),
                min(max(10.0 * (e - self._e_prev) / f0, -_OBS_LIMIT), _OBS_LIMIT),
                math.sin(phase),
                math.cos(phase),
                self._last_action,
            ],
            dtype=np.float32,
        )

    def reset(
        self, *, seed: Optional[int] = None, options: Optional[Dict[str, Any]] = None
    ) -> Tuple[np.ndarray, Dict[str, Any]]:
        super().reset(seed=seed)
        sets = list(self._sets)
        if self.randomize:
            r = self.np_random
            sets += [
                ("control.noise_seed", str(int(r.integers(0, 2**63 - 1)))),
                ("catenary.irregularity.seed", str(int(r.integers(0, 2**63 - 1)))),
                ("train.start_m", repr(self._start_m + float(r.random()) * self._span_m)),
            ]
        s = Session(self._scenario_arg(), sets, trace=False)
        w0, _ = s.stats_window_m
        # Up to the window with no control.
        while not s.done and s.observe().position_m < w0:
            s.step(0.0)
        self._session = s
        self._e_prev = 0.0
        self._last_action = 0.0
        obs = s.observe()
        self._e_prev = obs.error_n
        return self._obs(obs.error_n, obs.position_m), {"time_s": obs.time_s, "position_m": obs.position_m}

    def step(self, action: Any) -> Tuple[np.ndarray, float, bool, bool, Dict[str, Any]]:
        s = self._session
        if s is None or s.done:
            raise RuntimeError("call reset() before step(): the episode has ended")
        a = float(np.clip(np.asarray(action, dtype=np.float64).reshape(-1)[0], -1.0, 1.0))
        info: Dict[str, Any] = {}
        f0 = self._f0
        try:
            s.step(a * self.max_torque_nm)
        except NumericalError:
            self._last_action = a
            info["failure"] = s.failure
            info["summary"] = s.summary("policy")
            obs = np.array([0.0, 0.0, 0.0, 1.0, a], dtype=np.float32)
            return obs, -10.0 * self.contact_loss_penalty, True, False, info
        self._last_action = a
        fc = s.contact_force_n
        reward = -(((fc - f0) / f0) ** 2) - self.torque_penalty * a * a
        if s.last_sample_min_force_n <= 0.0:
            reward -= self.contact_loss_penalty
            info["contact_loss"] = True
        _, w1 = s.stats_window_m
        if s.done:
            out, end = np.array([0.0, 0.0, 0.0, 1.0, a], dtype=np.float32), True
        else:
            o = s.observe()
            out = self._obs(o.error_n, o.position_m)
            self._e_prev = o.error_n
            info["time_s"] = o.time_s
            info["position_m"] = o.position_m
            end = o.position_m >= w1
        if end:
            # The rest of the line with no control, for the run's statistics.
            if not s.done:
                s.step_block(np.zeros(s.samples - s.sample))
            info["summary"] = s.summary("policy")
        return out, float(reward), end, False, info


def _register() -> None:
    if ENV_ID not in gym.registry:
        gym.register(id=ENV_ID, entry_point="pcsim.gym:PantographEnv")


_register()
