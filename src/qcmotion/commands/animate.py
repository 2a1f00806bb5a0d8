"""``qcm animate MODEL --out FILE.gif|FILE.mp4 [--steps N] [--t-end T] [--fps F]
[--terrain ...] [--push ...] [--schedule ...]``: a stick-figure animation (walkers start from
lifted section coordinates, as in ``qcm gait``; on a course the terrain is drawn, pushes are
arrows at the hip and parameter switches text).

Bounds: ``--steps`` at most ``LIMITS["animate_steps"]``, duration x fps at most
:data:`qcmotion.viz.animation.MAX_FRAMES` frames. Prints ``{"model", "out"}``.

Example:
    >>> import argparse
    >>> p = argparse.ArgumentParser(); add_arguments(p)
    >>> p.parse_args(["walker", "--out", "w.gif"]).fps
    30
"""

from __future__ import annotations

import argparse
import math

from qcmotion.commands._args import (
    LIMITS,
    add_common,
    add_course_args,
    add_out,
    bounded_float,
    bounded_int,
)

NAME = "animate"
HELP = "stick-figure animation (.gif or .mp4)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Options of ``qcm animate``."""
    add_common(p)
    add_out(p, "output file (.gif or .mp4)", required=True)
    p.add_argument("--steps", type=bounded_int(1, LIMITS["animate_steps"],
                                               "the bound on --steps of qcm animate"),
                   default=12, help=f"steps (walkers; at most {LIMITS['animate_steps']})")
    p.add_argument("--t-end", type=bounded_float(0.0, math.inf, open_lo=True), default=None,
                   help="duration [s]")
    p.add_argument("--fps", type=bounded_int(1, 120), default=30)
    add_course_args(p)


def run(args: argparse.Namespace) -> int:
    """Simulate, render and write the animation; returns the exit code."""
    from qcmotion.commands._args import (
        check_out,
        course_from_args,
        model_from_args,
        pairs,
        start_state_from,
    )
    from qcmotion.commands._output import emit
    from qcmotion.viz.animation import animate_model

    m, params = model_from_args(args)
    check_out(args, (".gif", ".mp4"))
    x0 = start_state_from(m, params, pairs(args.x0, "--x0"))
    path = animate_model(m, params, x0, args.out, steps=args.steps, t_end=args.t_end,
                         fps=args.fps, course=course_from_args(args))
    res = {"model": m.name, "out": path}
    if args.json:
        emit(res, args)
    else:
        print(f"animation written to {path}")
    return 0
