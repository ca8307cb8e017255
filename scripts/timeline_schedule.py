#!/usr/bin/env python3
"""Predicted wall time of `pcsim reproduce` on N cores from the jobs' CPU times.

    PCSIM_TIMELINE=1 target/release/pcsim reproduce [--quick] --jobs 1 2> timeline.txt
    python3 scripts/timeline_schedule.py timeline.txt [CORES ...]

Reads the timeline lines (crates/pcs-sim/src/timeline.rs) of a run with --jobs 1, where every
job's CPU time is its own, and schedules the jobs on CORES cores (default 2) the way the program
orders them: the catenary; then the identification (its step response, and its uncontrolled
run before its sine runs) beside the cases that take no model; then, once the identification is
done, the cases that take a model (a trip learner's case: its bands side by side, then the rest
of the case) beside the extras (the exploration's identification before its runs, the long
line's catenary before its two runs, the sensitivity figure); then the files. A free core takes
the ready job with the longest chain of work after it (list scheduling). Prints the total CPU
time, the longest chain and the predicted wall time, with and without the cores a job leaves
idle.
"""
import sys
from collections import defaultdict


USAGE = "usage: timeline_schedule.py TIMELINE_FILE [CORES ...] (CORES: whole numbers >= 1)"


def fail(message):
    print(f"timeline_schedule.py: {message}", file=sys.stderr)
    sys.exit(2)


def read(path):
    rows = []
    try:
        lines = open(path).read().splitlines()
    except OSError as e:
        fail(f"cannot read {path}: {e.strerror}")
    for n, line in enumerate(lines, 1):
        f = line.split("\t")
        if len(f) < 8 or f[0] != "timeline":
            continue
        try:
            rows.append(dict(path=f[1], start=float(f[2]), end=float(f[3]), cpu=float(f[4]),
                             own=float(f[5]), proc=float(f[6]), thread=f[7]))
        except ValueError:
            fail(f"{path}, line {n}: a timeline line with a field that is not a number: {line!r}")
    return rows


class Job:
    def __init__(self, name, cost, deps=()):
        self.name, self.cost, self.deps = name, cost, list(deps)


def build(rows):
    jobs = []
    by = defaultdict(list)
    for r in rows:
        by[r["path"].split("/")[0].split(" ")[0]].append(r)
    cat = [r for r in rows if r["path"] == "catenary"]
    # Built outside the study's pool: its work is on other threads, the process's CPU is its own.
    c = Job("catenary", sum(r["proc"] for r in cat))
    jobs.append(c)
    ident_parts = [r for r in rows if r["path"].startswith("identify/")]
    base = [r for r in ident_parts if r["path"] == "identify/base run"]
    step = [r for r in ident_parts if r["path"] == "identify/step response"]
    sines = [r for r in ident_parts if r["path"] == "identify/sine run"]
    rest = sum(r["own"] for r in rows if r["path"] == "identify")
    b = Job("identify base run", sum(r["own"] for r in base) + rest, [c])
    s = Job("identify step response", sum(r["own"] for r in step), [c])
    jobs += [b, s]
    sj = [Job("sine run", r["own"], [b]) for r in sines]
    jobs += sj
    identified = Job("identified", 0.0, [s] + sj)
    jobs.append(identified)
    for r in rows:
        p = r["path"]
        if not p.startswith("case ") or "/" in p:
            continue
        name = p
        kind = p.split(" ")[1]
        takes = kind not in ("none", "pid", "fuzzy-pid", "improved-fuzzy-pid")
        dep = identified if takes else c
        bands = [x for x in rows if x["path"].startswith(p + "/") and x["path"].count("/") == 1]
        bj = [Job(name + " band", x["cpu"], [dep]) for x in bands]
        jobs += bj
        jobs.append(Job(name, r["own"], [dep] + bj))
    def beside(name, first):
        """The extra `beside/NAME`: its `first` part (that part's CPU time and the extra's own
        time) after the identification, then each of its runs after that part."""
        group = "beside/" + name
        part = Job(name + " " + first,
                   sum(r["cpu"] for r in rows if r["path"] == group + "/" + first)
                   + sum(r["own"] for r in rows if r["path"] == group), [identified])
        return [part] + [Job(name + " run", r["own"], [part]) for r in rows
                         if r["path"] == group + "/run"]
    jobs += beside("exploration", "identify")
    jobs += beside("long line", "catenary")
    jobs += [Job("sensitivity", r["cpu"], [identified]) for r in rows
             if r["path"] == "beside/sensitivity"]
    files = Job("files", sum(r["own"] for r in rows if r["path"] == "files"),
                [j for j in jobs])
    jobs.append(files)
    return jobs


def schedule(jobs, cores):
    after = defaultdict(list)
    for j in jobs:
        for d in j.deps:
            after[id(d)].append(j)
    tail = {}

    def chain(j):
        if id(j) not in tail:
            tail[id(j)] = j.cost + max((chain(k) for k in after[id(j)]), default=0.0)
        return tail[id(j)]

    for j in jobs:
        chain(j)
    waiting = {id(j): len(j.deps) for j in jobs}
    ready = [j for j in jobs if not j.deps]
    idle = cores
    running = []  # (end, job)
    t = 0.0
    last = 0.0
    while ready or running:
        ready.sort(key=lambda j: -tail[id(j)])
        while ready and idle > 0:
            j = ready.pop(0)
            running.append((t + j.cost, j))
            idle -= 1
        running.sort(key=lambda e: e[0])
        t, j = running.pop(0)
        idle += 1
        last = max(last, t)
        for k in after[id(j)]:
            waiting[id(k)] -= 1
            if waiting[id(k)] == 0:
                ready.append(k)
    return last, max(tail.values())


def main():
    if len(sys.argv) < 2 or sys.argv[1] in ("-h", "--help"):
        fail(USAGE)
    cores = []
    for c in sys.argv[2:]:
        if not c.isdigit() or int(c) < 1:
            fail(f"cores {c!r}: must be a whole number >= 1; {USAGE}")
        cores.append(int(c))
    cores = cores or [2]
    rows = read(sys.argv[1])
    if not rows:
        fail(f"{sys.argv[1]} holds no timeline lines: write them with "
             "PCSIM_TIMELINE=1 pcsim reproduce --jobs 1 2> FILE")
    threads = {r["thread"] for r in rows if r["thread"] != "-"}
    if len(threads) > 1:
        print(f"warning: the jobs ran on {len(threads)} threads; the prediction needs a run with "
              "--jobs 1, where each job's CPU time is its own", file=sys.stderr)
    jobs = build(rows)
    total = sum(j.cost for j in jobs)
    for n in cores:
        wall, crit = schedule(jobs, n)
        print(f"{n} cores: CPU {total:.3f} s in {len(jobs)} jobs, longest chain {crit:.3f} s, "
              f"predicted wall {wall:.3f} s (CPU / cores {total / n:.3f} s)")


if __name__ == "__main__":
    main()
