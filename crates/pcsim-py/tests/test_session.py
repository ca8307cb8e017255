"""Your controller in the loop: the paper's PID in Python is the built-in PID, the session is the
run, a roll-back replays the same bits, misuse is an error."""

import struct

import numpy as np
import pytest

import pcsim

# A short line: 12 spans, the window over spans 4 to 10.
LINE = {"catenary.spans": 12, "train.start_m": 17, "stats.skip_start_spans": 4, "stats.skip_end_spans": 2}
from paper_pid import PaperPid

DELAY = {"control.sensor_delay_ms": 20, "control.actuator_delay_ms": 20}


def bits(x):
    return struct.pack("<d", float(x))


def python_pid(overrides):
    try:
        summary = pcsim.run(overrides=overrides, trace=False).summary
    except pcsim.NumericalError as e:
        summary = e.result.summary
    c = summary["scenario"]["control"]
    return PaperPid(c["sample_time_ms"] * 1e-3, c["kp"], c["ki"], c["kd"], scale=c["gain_scale"])


@pytest.mark.parametrize("delay", [{}, DELAY], ids=["no-delay", "20+20ms"])
@pytest.mark.parametrize("gain_scale", [1.0, 0.1])
def test_the_papers_pid_in_python_is_the_built_in_pid(delay, gain_scale):
    ov = {"control.gain_scale": gain_scale, **delay}
    builtin = {"control.controller": "pid", **ov}
    try:
        want = pcsim.run(overrides=builtin)
    except pcsim.NumericalError as e:
        # The paper's full gains with 20 + 20 ms drive the pantograph onto its stop: the Python
        # PID must stop at the same step.
        with pytest.raises(pcsim.NumericalError) as got:
            pcsim.run(overrides=ov, controller=python_pid(builtin))
        assert (got.value.kind, got.value.time_s) == (e.kind, e.time_s)
        return
    got = pcsim.run(overrides=ov, controller=python_pid(builtin))
    assert abs(got.std_n - want.std_n) <= 1e-9 * want.std_n
    assert got.verdict == want.verdict
    assert np.array_equal(got.trace["contact_force_n"], want.trace["contact_force_n"])
    assert np.array_equal(got.trace["control_torque_nm"], want.trace["control_torque_nm"])
    assert got.summary["controller"].startswith("python")


def test_the_gain_01_cases_are_measurements():
    for delay in ({}, DELAY):
        assert pcsim.run(overrides={"control.controller": "pid", "control.gain_scale": 0.1, **delay}).verdict == "ok"


def test_hand_written_loop_step_block_and_run_agree():
    ov = {**LINE, "control.sensor_noise_n": 1.5, "control.torque_limit_nm": 20, **DELAY}
    pid = {"control.controller": "pid", "control.gain_scale": 0.1}
    want = pcsim.run(overrides={**ov, **pid})
    s = pcsim.Session(overrides=ov)
    c = python_pid({**ov, **pid})
    n = 0
    while not s.done:
        s.step(c(s.observe()))
        n += 1
    assert n == s.samples == s.sample
    got = s.result("pid")
    assert np.array_equal(got.trace["contact_force_n"], want.trace["contact_force_n"])
    assert bits(got.std_n) == bits(want.std_n)
    assert s.summary()["std_n"] == want.summary["std_n"]
    # The limit holds on the applied torque.
    assert np.max(np.abs(got.trace["control_torque_nm"])) <= 20.0

    # No control, one block: the built-in run without control.
    s = pcsim.Session(overrides=ov)
    seen = s.step_block(np.zeros(s.samples + 10))
    assert len(seen) == s.samples and np.isnan(seen[-1]) and s.done
    assert bits(s.summary()["std_n"]) == bits(pcsim.run(overrides=ov).std_n)


def test_observe_is_the_delayed_measured_error():
    s = pcsim.Session(overrides={"control.sensor_delay_ms": 20, **LINE})
    assert s.delay_samples == (20, 0)
    e = []
    for _ in range(200):
        o = s.observe()
        assert o.force_n == o.error_n + s.target_n and o.sample == s.sample
        e.append(o.error_n)
        s.step(0.0)
    # The delay line starts filled with the static state (error 0).
    assert e[:20] == [0.0] * 20 and any(x != 0.0 for x in e[21:])
    # Without delay the error at sample k is the measured force at k; with 20 samples of delay
    # it is the same value 20 samples later.
    s0 = pcsim.Session(overrides={**LINE})
    e0 = []
    for _ in range(180):
        e0.append(s0.observe().error_n)
        s0.step(0.0)
    assert e[20:200] == e0[:180]


def test_state_roll_back_replays_the_same_bits():
    s = pcsim.Session(overrides={**LINE, "control.sensor_noise_n": 2.0})
    s.step_block(np.full(500, 3.0))
    st = s.state()
    first = s.step_block(np.linspace(-5, 5, 300))
    s.set_state(st)
    assert s.sample == 500
    again = s.step_block(np.linspace(-5, 5, 300))
    assert np.array_equal(first, again)
    s.step_block(np.zeros(s.samples))
    other = pcsim.Session(overrides={**LINE, "control.sensor_delay_ms": 3})
    with pytest.raises(pcsim.SessionError, match="delay lines"):
        other.set_state(st)


def test_misuse_is_an_error():
    s = pcsim.Session(overrides={**LINE})
    with pytest.raises(pcsim.SessionError, match="whole line"):
        s.summary()
    with pytest.raises(pcsim.ScenarioError, match="torque_nm"):
        s.step(float("nan"))
    with pytest.raises(pcsim.ScenarioError, match="torque_nm"):
        s.step_block(np.array([0.0, np.inf]))
    s.step_block(np.zeros(s.samples))
    assert s.done and s.failure is None
    with pytest.raises(pcsim.SessionError):
        s.step(0.0)
    with pytest.raises(pcsim.SessionError):
        s.observe()


def test_a_session_that_stops_says_so():
    ov = {"control.controller": "pid", **DELAY}
    s = pcsim.Session(overrides=ov)
    c = python_pid(ov)
    with pytest.raises(pcsim.NumericalError) as e:
        while not s.done:
            s.step(c(s.observe()))
    assert s.done and s.failure["kind"] == e.value.kind == "end-stop"
    assert s.failure["time_s"] == e.value.time_s
    assert s.summary()["verdict"] == "diverged"
