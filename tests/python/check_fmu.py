#!/usr/bin/env python3
"""pcsim's plant as an FMI 2.0 Co-Simulation FMU, checked by an independent importer (fmpy).

`pcsim fmu` writes the FMU; fmpy validates it, simulates it and drives it from a Python master:

- `fmpy.validation.validate_fmu` reports no problem;
- `fmpy.simulate_fmu` with zero input gives the uncontrolled `pcsim run` contact force at every
  sample instant (to 1e-9 N), and the FMU's window σ equals the run's;
- a Python master running the paper's PID (Eq. 6) at Ts through `FMU2Slave` gives the σ of the
  built-in PID run (to 1e-9 relative), without delay and with 20 ms + 20 ms;
- `fmi2Reset` replays the same bits; two instances in one process step independently;
  `fmi2FreeInstance` after a failed step and after a failed initialisation;
- `fmi2GetFMUstate` / `fmi2SetFMUstate` roll back to the same bits;
- a bad parameter makes `fmi2ExitInitializationMode` fail with the parameter, the value and the
  valid range in the log; a step that is not a multiple of Ts is refused.

    python check_fmu.py --pcsim target/release/pcsim

Prints one line per check and closes with `N passed, N failed`; exits 1 if any failed. Run it
with the project's venv: `"$(scripts/python-env.sh)" tests/python/check_fmu.py ...`.
"""

import os
import struct
import sys
import time
from ctypes import byref

import numpy as np
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2Terminated,
)
from fmpy.fmi2 import calloc, free
from fmpy.validation import validate_fmu

from harness import check, read_summary, run_pcsim, start

# A short line for the master loops: 30 spans, the pantograph starting at 60 m, judged over
# spans 12-26. At a tenth of the paper's gains the PID keeps contact with and without delay.
SMALL = [
    "catenary.spans=30",
    "train.start_m=60",
    "stats.skip_start_spans=12",
    "stats.skip_end_spans=4",
]
GAINS = {"kp": 3.7, "ki": 7.5, "kd": 0.0049, "gain_scale": 0.1}


def sets(pairs):
    out = []
    for p in pairs:
        out += ["--set", p]
    return out


def bits(x):
    return struct.pack("<d", x)


class Log:
    """The importer's logger: keeps every message with its status."""

    def __init__(self):
        self.messages = []

        def logger(env, name, status, category, message):
            self.messages.append((status, message.decode("utf-8", "replace")))

        self._f = fmi2CallbackLoggerTYPE(logger)
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = self._f
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        # fmpy's native proxy formats the printf-style message before Python sees it.
        from fmpy.logging import addLoggerProxy

        addLoggerProxy(byref(self.callbacks))

    def text(self):
        return "\n".join(m for _, m in self.messages)


class Fmu:
    """An extracted FMU and its value references."""

    def __init__(self, path):
        self.path = path
        self.md = read_model_description(path)
        self.dir = extract(path)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.ts = float(self.md.defaultExperiment.stepSize)
        self.stop = float(self.md.defaultExperiment.stopTime)

    def slave(self, name, log, params=None, init=True):
        s = FMU2Slave(
            guid=self.md.guid,
            unzipDirectory=self.dir,
            modelIdentifier=self.md.coSimulation.modelIdentifier,
            instanceName=name,
        )
        s.instantiate(callbacks=log.callbacks)
        if init:
            s.setupExperiment(startTime=0.0)
            s.enterInitializationMode()
            for k, v in (params or {}).items():
                s.setReal([self.vr[k]], [v])
            s.exitInitializationMode()
        return s

    def get(self, s, name):
        return s.getReal([self.vr[name]])[0]


class Pid:
    """The paper's PID (Eq. 6) in the discrete form of pcsim's controller: backward-Euler
    integral, derivative filtered with Tf = 3 Ts, u = -(Kp e + Ki I + Kd D)."""

    def __init__(self, ts):
        g = GAINS["gain_scale"]
        self.kp, self.ki, self.kd = GAINS["kp"] * g, GAINS["ki"] * g, GAINS["kd"] * g
        self.ts, self.tf = ts, 3.0 * ts
        self.i = self.prev = self.d = 0.0

    def step(self, e):
        d = (self.tf * self.d + (e - self.prev)) / (self.tf + self.ts)
        i = self.i + self.ts * e
        v = self.kp * e + self.ki * i + self.kd * d
        self.i, self.prev, self.d = i, e, d
        return 0.0 - v


def master(fmu, s, controller, samples):
    """Closes the loop at Ts: read the sensor's error, compute the torque, hold it one sample.
    Returns the plant's contact force at each sample instant."""
    vr_e, vr_u, vr_f = fmu.vr["force_error_n"], fmu.vr["torque_nm"], fmu.vr["contact_force_true_n"]
    t = 0.0
    forces = []
    for k in range(samples):
        e, f = s.getReal([vr_e, vr_f])
        forces.append(f)
        s.setReal([vr_u], [controller.step(e) if controller else 0.0])
        s.doStep(currentCommunicationPoint=t, communicationStepSize=fmu.ts)
        t = (k + 1) * fmu.ts
    return forces


def main():
    _, pcsim, tmp, cases = start(__doc__, "pcsim-fmu-")
    case = cases.case
    summary = read_summary

    default_fmu = os.path.join(tmp, "default.fmu")
    small_fmu = os.path.join(tmp, "small.fmu")
    run_pcsim(pcsim, ["fmu", "--out", default_fmu])
    run_pcsim(pcsim, ["fmu", *sets(SMALL), "--out", small_fmu])
    small = Fmu(small_fmu)

    def validate():
        for p in (default_fmu, small_fmu):
            problems = validate_fmu(p)
            check(problems == [], f"validate_fmu({os.path.basename(p)}): {problems}")
        md = read_model_description(default_fmu)
        check(md.coSimulation.canGetAndSetFMUstate, "canGetAndSetFMUstate")
        names = {v.name: v for v in md.modelVariables}
        for n, c, u in [
            ("torque_nm", "input", "N.m"),
            ("contact_force_n", "output", "N"),
            ("contact_force_true_n", "output", "N"),
            ("contact_force_filtered_n", "output", "N"),
            ("position_m", "output", "m"),
            ("head_displacement_m", "output", "m"),
            ("speed_kmh", "parameter", "km/h"),
            ("sensor_delay_ms", "parameter", "ms"),
            ("actuator_delay_ms", "parameter", "ms"),
            ("torque_limit_nm", "parameter", "N.m"),
        ]:
            check(n in names and names[n].causality == c, f"{n}: causality {c}")
            check(names[n].unit == u, f"{n}: unit {names[n].unit}, want {u}")
        check(names["scenario"].type == "String", "scenario is a String parameter")
        check(names["contact_loss"].type == "Boolean", "contact_loss is a Boolean output")
        check(float(md.defaultExperiment.stepSize) == 0.001, "stepSize = Ts = 1 ms")

    case("validate_fmu reports nothing; variables, units, Ts", validate)

    def zero_input():
        d = os.path.join(tmp, "run0")
        run_pcsim(pcsim, ["run", "--trace", "npz", "--trace-every", "1", "--out", d])
        tr = np.load(os.path.join(d, "trace.npz"))
        want = tr["contact_force_n"]
        md = read_model_description(default_fmu)
        res = simulate_fmu(
            default_fmu,
            output_interval=float(md.defaultExperiment.stepSize),
            output=["contact_force_true_n", "window_std_n", "window_mean_n", "position_m"],
        )
        sps = round(float(md.defaultExperiment.stepSize) / (tr["time_s"][1] - tr["time_s"][0]))
        got = res["contact_force_true_n"]
        check(len(got) > 7000, f"{len(got)} samples")
        ref = want[::sps][: len(got)]
        check(len(ref) == len(got), f"{len(ref)} run samples for {len(got)} FMU samples")
        err = np.max(np.abs(got - ref))
        check(err <= 1e-9, f"largest difference {err:.3e} N")
        s = summary(d)
        rel = abs(res["window_std_n"][-1] - s["std_n"]) / s["std_n"]
        check(rel <= 1e-9, f"window σ {res['window_std_n'][-1]!r} vs run {s['std_n']!r}")
        rel = abs(res["window_mean_n"][-1] - s["mean_n"]) / s["mean_n"]
        check(rel <= 1e-9, f"window mean {res['window_mean_n'][-1]!r} vs run {s['mean_n']!r}")
        print(f"      {len(got)} samples, largest difference {err:.1e} N, σ {s['std_n']:.6f} N")

    case("simulate_fmu with zero input = uncontrolled pcsim run, sample for sample", zero_input)

    def pid(delay_ms):
        def f():
            d = os.path.join(tmp, f"pid{delay_ms}")
            g = [f"control.{k}={v}" for k, v in GAINS.items()]
            run_pcsim(
                pcsim,
                [
                    "run",
                    *sets(SMALL + g),
                    *sets(["control.controller=pid"]),
                    *sets([f"control.sensor_delay_ms={delay_ms}"]),
                    *sets([f"control.actuator_delay_ms={delay_ms}"]),
                    "--trace",
                    "none",
                    "--out",
                    d,
                ],
            )
            s = summary(d)
            check(s["verdict"] == "ok", f"the built-in run's verdict is {s['verdict']}")
            log = Log()
            sl = small.slave(
                "pid", log, {"sensor_delay_ms": delay_ms, "actuator_delay_ms": delay_ms}
            )
            samples = round(small.stop / small.ts)
            t0 = time.perf_counter()
            master(small, sl, Pid(small.ts), samples)
            wall = time.perf_counter() - t0
            sigma = small.get(sl, "window_std_n")
            loss = small.get(sl, "window_contact_loss_pct")
            sl.terminate()
            sl.freeInstance()
            rel = abs(sigma - s["std_n"]) / s["std_n"]
            check(rel <= 1e-9, f"σ {sigma!r} vs built-in {s['std_n']!r} (rel {rel:.2e})")
            check(loss == s["contact_loss_pct"], f"contact loss {loss} vs {s['contact_loss_pct']}")
            print(
                f"      σ {sigma:.6f} N, built-in {s['std_n']:.6f} N, rel {rel:.1e}; "
                f"{samples} co-simulation steps in {wall:.3f} s "
                f"({1e6 * wall / samples:.1f} µs per step with the Python PID)"
            )

        return f

    case("Python PID master at Ts = built-in PID σ, no delay", pid(0))
    case("Python PID master at Ts = built-in PID σ, 20 ms + 20 ms delay", pid(20))

    def reset_replays():
        log = Log()
        s = small.slave("r", log, {"sensor_delay_ms": 5})
        first = master(small, s, Pid(small.ts), 800)
        s.reset()
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        check(small.get(s, "sensor_delay_ms") == 0.0, "reset returns parameters to their start")
        s.setReal([small.vr["sensor_delay_ms"]], [5.0])
        s.exitInitializationMode()
        again = master(small, s, Pid(small.ts), 800)
        s.terminate()
        s.freeInstance()
        check([bits(x) for x in first] == [bits(x) for x in again], "reset replays the bits")

    case("fmi2Reset replays the same bits", reset_replays)

    def two_instances():
        log = Log()
        solo_a = small.slave("solo", log)
        ra = master(small, solo_a, Pid(small.ts), 600)
        solo_a.terminate()
        solo_a.freeInstance()
        solo_b = small.slave("solo", log, {"sensor_delay_ms": 10, "actuator_delay_ms": 10})
        rb = master(small, solo_b, Pid(small.ts), 600)
        solo_b.terminate()
        solo_b.freeInstance()
        a = small.slave("a", log)
        b = small.slave("b", log, {"sensor_delay_ms": 10, "actuator_delay_ms": 10})
        pa, pb = Pid(small.ts), Pid(small.ts)
        fa, fb = [], []
        for k in range(600):
            for sl, p, out in ((a, pa, fa), (b, pb, fb)):
                e, f = sl.getReal([small.vr["force_error_n"], small.vr["contact_force_true_n"]])
                out.append(f)
                sl.setReal([small.vr["torque_nm"]], [p.step(e)])
                sl.doStep(currentCommunicationPoint=k * small.ts, communicationStepSize=small.ts)
        for sl in (a, b):
            sl.terminate()
            sl.freeInstance()
        check(list(map(bits, fa)) == list(map(bits, ra)), "instance a = its solo run")
        check(list(map(bits, fb)) == list(map(bits, rb)), "instance b = its solo run")
        check(fa != fb, "the two instances differ (different delays)")

    case("two instances in one process, interleaved, each = its solo run", two_instances)

    def free_after_failure():
        log = Log()
        s = small.slave("fail", log)
        failed_at = None
        for k in range(5000):
            s.setReal([small.vr["torque_nm"]], [-2000.0])
            try:
                s.doStep(currentCommunicationPoint=k * small.ts, communicationStepSize=small.ts)
            except FMICallException:
                failed_at = k
                break
        check(failed_at is not None, "a torque of -2000 N m drives the pantograph onto its stop")
        text = log.text()
        check("stop" in text and "fmi2DoStep" in text, f"the cause is logged: {text!r}")
        try:
            s.doStep(currentCommunicationPoint=(failed_at + 1) * small.ts,
                     communicationStepSize=small.ts)
            check(False, "a step after the failure is refused")
        except FMICallException:
            pass
        s.freeInstance()
        # And an instance whose initialisation failed.
        s2 = small.slave("bad", Log(), init=False)
        s2.setupExperiment(startTime=0.0)
        s2.enterInitializationMode()
        s2.setReal([small.vr["speed_kmh"]], [0.0])
        try:
            s2.exitInitializationMode()
        except FMICallException:
            pass
        s2.freeInstance()
        print(f"      failed at sample {failed_at}: {text.splitlines()[-1][:160]}")

    case("fmi2FreeInstance after a failed step and after a failed initialisation",
         free_after_failure)

    def rollback():
        log = Log()
        s = small.slave("mpc", log, {"sensor_delay_ms": 20, "actuator_delay_ms": 20})
        pid = Pid(small.ts)
        master(small, s, pid, 500)
        state = s.getFMUstate()
        saved_pid = (pid.i, pid.prev, pid.d)
        names = ["contact_force_true_n", "contact_force_n", "head_displacement_m",
                 "window_std_n", "contact_force_filtered_n"]
        vrs = [small.vr[n] for n in names]

        def run_on(torque_scale):
            out = []
            for k in range(500, 800):
                e = s.getReal([small.vr["force_error_n"]])[0]
                s.setReal([small.vr["torque_nm"]], [torque_scale * pid.step(e)])
                s.doStep(currentCommunicationPoint=k * small.ts, communicationStepSize=small.ts)
                out.append(tuple(map(bits, s.getReal(vrs))))
            return out

        first = run_on(1.0)
        s.setFMUstate(state)
        pid.i, pid.prev, pid.d = saved_pid
        other = run_on(3.0)
        s.setFMUstate(state)
        pid.i, pid.prev, pid.d = saved_pid
        again = run_on(1.0)
        s.freeFMUstate(state)
        s.terminate()
        s.freeInstance()
        check(first == again, "roll-back replays the same bits")
        check(first != other, "another torque gives another path")

    case("fmi2GetFMUstate / fmi2SetFMUstate roll back to the same bits", rollback)

    def bad_parameters():
        for name, value, words in [
            ("speed_kmh", -5.0, ["speed_kmh", "-5", "train.speed_kmh"]),
            ("sensor_delay_ms", 1.5, ["sensor_delay_ms", "1.5", "control.sensor_delay_ms"]),
            ("torque_limit_nm", -3.0, ["torque_limit_nm", "-3", "0 = no limit"]),
        ]:
            log = Log()
            s = small.slave("bad", log, init=False)
            s.setupExperiment(startTime=0.0)
            s.enterInitializationMode()
            s.setReal([small.vr[name]], [value])
            try:
                s.exitInitializationMode()
                check(False, f"{name} = {value} was accepted")
            except FMICallException:
                pass
            text = log.text()
            for w in words:
                check(w in text, f"{name} = {value}: {w!r} not in the log {text!r}")
            check("range" in text or "multiple" in text, f"no range in {text!r}")
            s.freeInstance()
            print(f"      {text.splitlines()[-1][:200]}")
        # A step that is not a multiple of Ts, and a step from the wrong time.
        log = Log()
        s = small.slave("grid", log)
        for t, h in [(0.0, 1.5 * small.ts), (0.5, small.ts)]:
            try:
                s.doStep(currentCommunicationPoint=t, communicationStepSize=h)
                check(False, f"doStep({t}, {h}) was accepted")
            except FMICallException:
                pass
        check("not a whole positive number" in log.text(), log.text())
        check("the instance is at" in log.text(), log.text())
        s.freeInstance()

    case("a bad parameter fails fmi2ExitInitializationMode with field, value and range",
         bad_parameters)

    def end_of_line():
        log = Log()
        s = small.slave("end", log)
        samples = round(small.stop / small.ts)
        master(small, s, None, samples)
        check(not s.getBooleanStatus(fmi2Terminated), "not at the end at the stop time")
        # One sample more reaches the end of the line inside the step: discarded, terminated.
        try:
            s.doStep(currentCommunicationPoint=samples * small.ts, communicationStepSize=small.ts)
            check(False, "the step past the end of the line returned fmi2OK")
        except FMICallException as e:
            check("discard" in str(e), f"the step past the end: {e}")
        check(s.getBooleanStatus(fmi2Terminated), "terminated at the end of the line")
        check("end of the line" in log.text(), log.text())
        s.freeInstance()

    case("the end of the line: the last step is discarded and fmi2Terminated set", end_of_line)

    def step_cost():
        # A measurement, printed, not judged (timings on a shared machine are noisy): the
        # native time loop of `pcsim run` per sample against fmi2DoStep through fmpy.
        d = os.path.join(tmp, "cost")
        run_pcsim(pcsim, ["run", "--trace", "none", "--out", d])
        sm = summary(d)
        fmu = Fmu(default_fmu)
        samples = round(fmu.stop / fmu.ts)
        sps = round(fmu.ts / sm["scenario"]["solver"]["dt_s"])
        native_us = 1e6 * sm["wall_s"] / (sm["steps"] / sps)
        log = Log()
        costs = []
        for _ in range(3):
            s = fmu.slave("cost", log)
            t0 = time.perf_counter()
            for k in range(samples):
                s.doStep(currentCommunicationPoint=k * fmu.ts, communicationStepSize=fmu.ts)
            costs.append(1e6 * (time.perf_counter() - t0) / samples)
            s.terminate()
            s.freeInstance()
        print(
            f"      native time loop {native_us:.2f} µs per sample (pcsim run, default "
            f"scenario); fmi2DoStep(Ts) via fmpy {min(costs):.2f}-{max(costs):.2f} µs per "
            f"sample over {samples} samples, 3 runs"
        )

    case("co-simulation step cost against the native run (measured, not judged)", step_cost)

    return cases.close()


if __name__ == "__main__":
    sys.exit(main())
