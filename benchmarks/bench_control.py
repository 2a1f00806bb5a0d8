"""Controller overhead per step against the step map itself (issue 9 target: <= 10 %).

Run::

    .venv/bin/python benchmarks/bench_control.py            # prints a Markdown table
    .venv/bin/python benchmarks/bench_control.py --write    # also appends RESULTS.md

On the ``terrain`` and ``speed`` courses of ``qcm control`` (walker-cpg, the default
repertoire, cached): the controlled course; the same course with the controller's
choices replayed as a schedule (the same motion, no controller: one kernel call per
step, the step map as the course runs it; "same motion" checks the world positions agree
bit for bit); the public ``batch_step_map`` (one state per call, the controlled run's
states and parameters); and the controller's own time per call (timed inside the
course; the controller is built before the clock starts). Overhead = (controlled -
replayed) time per step / replayed time per step.
Best of 9.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from bench_engine import machine, write_results  # noqa: E402

from qcmotion.control.repertoire import default_repertoire  # noqa: E402
from qcmotion.control.scenarios import GoalSchedule, default_setting, run_setting  # noqa: E402
from qcmotion.core.simulate import batch_step_map  # noqa: E402
from qcmotion.models import get_model  # noqa: E402


class Timed:
    """A controller wrapper that times each call."""

    def __init__(self, inner):
        self.inner, self.times = inner, []

    def __call__(self, state):
        t = time.perf_counter()
        out = self.inner(state)
        self.times.append(time.perf_counter() - t)
        return out


def _best(f, repeats: int = 9, prepare=lambda: None):
    f(prepare())
    out = [], []
    for _ in range(repeats):
        arg = prepare()
        t = time.perf_counter()
        r = f(arg)
        out[0].append(time.perf_counter() - t)
        out[1].append(r)
    k = int(np.argmin(out[0]))
    return out[0][k], out[1][k]


def _replay(m, s, course, names):
    """The controlled run's parameter choices as a schedule (same motion, no
    controller)."""
    from qcmotion.core.course import Schedule

    ds = course.steps
    start = {v: float(ds[v].values[0]) for v in names if v in ds}
    changes = []
    for k in range(1, int(course.n_steps)):
        now = {v: float(ds[v].values[k]) for v in names if v in ds}
        before = {v: float(ds[v].values[k - 1]) for v in names if v in ds}
        if now != before:
            changes.append(("step", k, now))
    return start, Schedule(tuple(changes))


def row(m, rep, name: str) -> str:
    from qcmotion.core.course import run_course

    s = default_setting(name, m)
    t_ctl, (course, timed) = _best(lambda c: (run_setting(m, s, {}, c), c),
                                   prepare=lambda: Timed(GoalSchedule(rep, s.goals)))
    n = int(course.n_steps)
    ds = course.steps
    start, sched = _replay(m, s, course, rep.control)
    t_rep, rc = _best(lambda _: run_course(m, None, start, steps=s.steps, schedule=sched,
                                           terrain=s.terrain))
    same = np.array_equal(rc.steps["x_world"].values, ds["x_world"].values)
    Y = np.array([m.section.lift(np.array([float(ds[c].values[k]) for c in m.section.free]),
                                 m.param_vector()) for k in range(n)])
    P = np.array([m.param_vector({**{v: float(ds[v].values[k]) for v in rep.control
                                     if v in ds}, "slope": float(ds["slope"].values[k])})
                  for k in range(n)])

    def maps(_):
        for k in range(n):
            batch_step_map(m, Y[k:k + 1], P[k:k + 1], n=1)

    t_map, _ = _best(maps)
    c_mean, c_max = float(np.mean(timed.times)), float(np.max(timed.times))
    step = t_rep / n
    over = (t_ctl - t_rep) / n
    return (f"| {name} | {n} | {t_map / n * 1e3:.3f} | {step * 1e3:.3f} | "
            f"{t_ctl / n * 1e3:.3f} | {c_mean * 1e6:.0f} | {c_max * 1e6:.0f} | "
            f"{100 * over / step:.1f} % | {100 * c_mean / step:.1f} % | "
            f"{'yes' if over <= 0.1 * step else 'NO'} | {same} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", action="store_true", help="append to benchmarks/RESULTS.md")
    args = ap.parse_args()
    m = get_model("walker-cpg")
    rep = default_repertoire(m, progress=False)
    mc = machine()
    lines = [f"### Controller overhead per step, {time.strftime('%Y-%m-%d %H:%M')}", "",
             "Machine: " + "; ".join(f"{k} {v}" for k, v in mc.items() if k != "date")
             + f"; load {os.getloadavg()[0]:.2f}", "",
             "walker-cpg, default repertoire (27 sets, 24 x 24 basins); best of 9 runs.",
             "", "| course | steps | batch_step_map ms/step | course, replayed choices "
             "ms/step | course, controller ms/step | controller us/call (mean) | max "
             "us/call | overhead per step (controlled - replayed) | controller call / "
             "step | overhead <= 10 % | same motion |",
             "|---|---:|---:|---:|---:|---:|---:|---:|---:|---|---|"]
    lines += [row(m, rep, name) for name in ("terrain", "speed")]
    text = "\n".join(lines) + "\n"
    print(text)
    if args.write:
        write_results(text)


if __name__ == "__main__":
    main()
