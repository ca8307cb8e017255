"""A random policy and the paper's PID through the Gymnasium environment; prints σ for each.

    python crates/pcsim-py/examples/gym_random_vs_pid.py

Trains nothing. The PID policy turns the observation back into the delayed force error
(``obs[0] · f0``) and applies the paper's PID (gain_scale 0.1) to it, as a fraction of the
environment's torque scale. For reference it also prints σ of the same line with no control and
with the built-in PID over the whole line (``pcsim.run``).
"""

import gymnasium as gym
import numpy as np

import pcsim
import pcsim.gym  # noqa: F401  registers "pcsim/Pantograph-v0"

OV = {"control.sensor_delay_ms": 20, "control.actuator_delay_ms": 20}


def episode(env, policy, seed):
    obs, _ = env.reset(seed=seed)
    total, steps = 0.0, 0
    while True:
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        total, steps = total + reward, steps + 1
        if terminated or truncated:
            s = info["summary"]
            return s["std_n"], s["verdict"], total, steps


def main():
    env = gym.make("pcsim/Pantograph-v0", overrides=OV, randomize=False)
    inner = env.unwrapped
    f0, scale = inner._f0, inner.max_torque_nm
    ts = 1e-3 * pcsim.run(overrides=OV, trace=False).summary["scenario"]["control"]["sample_time_ms"]
    rng = np.random.default_rng(0)

    def random_policy(obs):
        return rng.uniform(-1.0, 1.0, size=1).astype(np.float32)

    class PidPolicy:
        def __init__(self, k=0.1):
            self.kp, self.ki, self.kd, self.tf = 3.7 * k, 7.5 * k, 0.0049 * k, 3 * ts
            self.i = self.d = self.e1 = 0.0

        def __call__(self, obs):
            e = float(obs[0]) * f0
            self.d = (self.tf * self.d + (e - self.e1)) / (self.tf + ts)
            self.i, self.e1 = self.i + ts * e, e
            u = -(self.kp * e + self.ki * self.i + self.kd * self.d)
            return np.array([np.clip(u / scale, -1.0, 1.0)], dtype=np.float32)

    for name, policy in [
        ("zero action (no control)", lambda o: np.zeros(1, np.float32)),
        ("random", random_policy),
        ("paper's PID, gain 0.1", PidPolicy()),
    ]:
        std, verdict, ret, steps = episode(env, policy, seed=0)
        print(f"{name:<28} σ = {std:7.3f} N  verdict {verdict:<12} return {ret:9.3f} over {steps} steps")
    for name, ov in [
        ("pcsim.run, no control", {}),
        ("pcsim.run, built-in PID 0.1", {"control.controller": "pid", "control.gain_scale": 0.1}),
    ]:
        r = pcsim.run(overrides={**OV, **ov}, trace=False)
        print(f"{name:<28} σ = {r.std_n:7.3f} N  verdict {r.verdict}")


if __name__ == "__main__":
    main()
