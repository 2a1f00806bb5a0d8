"""``qcm simulate MODEL [--t-end T] [--dt DT] [--out F.csv|F.nc|F.zarr] [--terrain ...]
[--push ...] [--schedule ...]``: one trajectory.

Prints ``{"model", "status", "t_stop", "n_events", "final_state", "events": [{"t",
"guard"}], "rows", "out"}`` (at most 1000 events listed); with a course option also
``"course": {"n_steps", "distance", "failure", "events"}`` (docs/courses.md). Walkers start
from section coordinates (``--x0 phi_stance=...``) lifted to double support, as in
``qcm gait``.

Example:
    >>> import argparse
    >>> p = argparse.ArgumentParser(); add_arguments(p)
    >>> p.parse_args(["ball", "--t-end", "3"]).t_end
    3.0
"""

from __future__ import annotations

import argparse
import math

from qcmotion.commands._args import (
    add_common,
    add_course_args,
    add_out,
    add_solver_args,
    bounded_float,
)

NAME = "simulate"
HELP = "simulate one trajectory (with resets)"

_FORMATS = (".csv", ".nc", ".zarr")


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Options of ``qcm simulate``."""
    add_common(p)
    p.add_argument("--t-end", type=float, default=10.0, help="final time [s]")
    p.add_argument("--dt", type=bounded_float(0.0, math.inf, open_lo=True), default=0.01,
                   help="output interval [s]")
    add_out(p, "write the trajectory (.csv, .nc or .zarr)")
    add_solver_args(p)
    add_course_args(p)


def run(args: argparse.Namespace) -> int:
    """Simulate and print the summary; returns the exit code."""
    from qcmotion.commands._args import (
        check_out,
        course_from_args,
        model_from_args,
        pairs,
        solver_from_args,
        start_state_from,
    )
    from qcmotion.commands._output import emit
    from qcmotion.core.simulate import simulate
    from qcmotion.core.system import InputError

    m, params = model_from_args(args)
    if not (args.t_end > 0 and math.isfinite(args.t_end)):
        raise InputError(f"--t-end = {args.t_end} must be in (0, inf)")
    check_out(args, _FORMATS, directory=bool(args.out and args.out.endswith(".zarr")))
    x0 = start_state_from(m, params, pairs(args.x0, "--x0"))
    kw = course_from_args(args)
    course = None
    if kw is None:
        ds = simulate(m, x0=x0, params=params, t_end=args.t_end, dt=args.dt,
                      solver=solver_from_args(args))
    else:
        from qcmotion.core.course import run_course

        course = run_course(m, x0, params, steps=1_000_000, t_end=args.t_end,
                            trajectory=True, dt=args.dt, solver=solver_from_args(args), **kw)
        ds = course.trajectory
    written = None
    if args.out:
        from qcmotion.io.store import write_dataset

        written = write_dataset(ds, args.out, overwrite=args.overwrite)
    final = {s: float(ds[s].values[-1]) for s in m.states}
    res = {"model": m.name, "status": ds.attrs["status"], "t_stop": ds.attrs["t_stop"],
           "n_events": ds.attrs["n_events"], "final_state": final,
           "events": [{"t": float(t), "guard": str(g)} for t, g in
                      zip(ds.event_time.values[:1000], ds.event_guard.values[:1000],
                          strict=True)],
           "rows": int(ds.sizes["time"]), "out": written}
    if course is not None:
        res["course"] = {"n_steps": course.n_steps, "distance": course.distance,
                         "failure": course.failure, "events": course.events[:1000]}
    if args.json:
        emit(res, args)
        return 0
    print(f"{m.name}: status {res['status']}, t = {res['t_stop']:.6g} s, "
          f"{res['n_events']} events, {res['rows']} rows" +
          (f", written to {written}" if written else ""))
    print("final state: " + ", ".join(f"{k}={v:.6g}" for k, v in final.items()))
    return 0
