"""``qcm gait walker|walker-cpg [--steps N]``: steps walked from the start, the gait's fixed
point by Newton, its multipliers (contract: DESIGN.md §6); N at most ``LIMITS["steps"]``.
With ``--terrain`` / ``--push`` / ``--schedule`` the N steps are walked on that course
(``steps_walked``, ``failure``: the course's), the gait is that of the parameters in effect
at its end (:func:`qcmotion.analysis.gait.gait_on_course`); the JSON keys are the same.

Example:
    >>> import argparse
    >>> p = argparse.ArgumentParser(); add_arguments(p)
    >>> p.parse_args(["walker", "--steps", "5"]).steps
    5
"""

from __future__ import annotations

import argparse

from qcmotion.commands._args import LIMITS, add_common, add_course_args, bounded_int

NAME = "gait"
HELP = "walker gait: steps walked, fixed point, multipliers"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Options of ``qcm gait``."""
    add_common(p)
    p.add_argument("--steps", type=bounded_int(1, LIMITS["steps"], "the bound on --steps"),
                   default=30, help=f"steps simulated from x0 (at most {LIMITS['steps']})")
    add_course_args(p)


def run(args: argparse.Namespace) -> int:
    """Analyse the gait and print it; returns the exit code."""
    from qcmotion.analysis.gait import gait, gait_on_course
    from qcmotion.commands._args import course_from_args, model_from_args, pairs
    from qcmotion.commands._output import emit

    m, params = model_from_args(args)
    kw = course_from_args(args)
    x0 = pairs(args.x0, "--x0") or None
    if kw is None:
        res = gait(m, params, x0, steps=args.steps)
    else:
        res = gait_on_course(m, params, x0, steps=args.steps, course=kw)
    emit(res, args)
    return 0
