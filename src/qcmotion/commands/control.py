"""``qcm control MODEL [--scenario terrain|push|rough|speed|start] [--repertoire REP.zarr]
[--terrain "X:SLOPE,..."] [--push "step=K,px=P,py=P"] [--goal speed=V] [--fixed]
[--seed S] [--steps N] [--animate FILE.gif] --json``: the qualitative controller on a
course beside the best fixed parameter set of the repertoire (contract: DESIGN.md §6).

Without ``--scenario`` the course is the user's (``--terrain``, ``--push``, ``--goal``;
flat ground and goal ``survive`` by default), scored by the distance walked. With one, the
scenario's course (``docs/control.md``) with any of those options replacing its part.
``--fixed`` runs the model's own control parameters (defaults and ``--set``) as one fixed
set instead of the controller. Without ``--repertoire`` the model's default repertoire
(built once, cached).

Example:
    >>> import argparse
    >>> p = argparse.ArgumentParser(); add_arguments(p)
    >>> a = p.parse_args(["walker-cpg", "--scenario", "speed", "--goal", "speed=0.35"])
    >>> a.scenario, a.goal, a.fixed
    ('speed', 'speed=0.35', False)
"""

from __future__ import annotations

import argparse
import sys

from qcmotion.commands._args import LIMITS, add_common, add_seed, bounded_float, bounded_int

NAME = "control"
HELP = "qualitative control: the controller vs the best fixed set on a course"
SCENARIO_NAMES = ("terrain", "push", "rough", "speed", "start")


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Options of ``qcm control``."""
    add_common(p, x0=False)
    p.add_argument("--scenario", choices=SCENARIO_NAMES, default=None,
                   help="a prepared course (docs/control.md); default: the user's course")
    p.add_argument("--repertoire", default=None, metavar="REP.zarr",
                   help="repertoire store (default: the model's default repertoire)")
    p.add_argument("--terrain", default=None, metavar="X:SLOPE,...",
                   help="ground polyline: slope (rad, > 0 downhill) from each x (m) on")
    p.add_argument("--push", action="append", default=[], metavar="step=K,px=P,py=P",
                   help="hip impulse (N s) at crossing K or time t=T (repeatable)")
    p.add_argument("--goal", default=None, metavar="GOAL",
                   help="speed=V (m/s), survive, slowest or stop")
    p.add_argument("--fixed", action="store_true",
                   help="run the model's own parameters as one fixed set, no controller")
    add_seed(p, "seed of the random terrain (rough)")
    p.add_argument("--steps", type=bounded_int(1, LIMITS["steps"], "the bound on --steps"),
                   default=None, help="crossings to walk (default: the scenario's)")
    p.add_argument("--animate", default=None, metavar="FILE.gif",
                   help="write an animation of the controller's run")
    p.add_argument("--runs", type=bounded_int(1, LIMITS["seeds"], "the bound on --runs"),
                   default=200, help="rough: Monte-Carlo walks per set (default 200)")
    p.add_argument("--sigma", type=bounded_float(0.0, 0.2, open_lo=True), default=0.02,
                   help="rough: standard deviation of the per-step slope (rad, default "
                        "0.02, in (0, 0.2])")


def _setting(args: argparse.Namespace, system):
    """The course of the options: the scenario's, with the user's parts replacing."""
    from dataclasses import replace

    from qcmotion.bodies.terrain import Terrain
    from qcmotion.control.controller import Goal
    from qcmotion.control.scenarios import STEPS, Setting, default_setting, with_goal
    from qcmotion.core.course import Push

    goal = Goal.parse(args.goal) if args.goal is not None else None
    terrain = Terrain.parse(args.terrain) if args.terrain is not None else None
    pushes = tuple(Push.parse(t) for t in args.push)
    if args.scenario is None:
        s = Setting(steps=40)
    else:
        s = default_setting(args.scenario, system)
    if terrain is not None:
        s = replace(s, terrain=terrain)
    if pushes:
        s = replace(s, pushes=pushes, steps=STEPS["push"] if args.scenario else s.steps)
    s = with_goal(s, goal)
    if args.steps is not None:
        s = replace(s, steps=args.steps)
    return s


def run(args: argparse.Namespace) -> int:
    """Run the course(s) and print the result; returns the exit code."""
    from qcmotion.commands._args import check_out, model_from_args
    from qcmotion.commands._output import emit
    from qcmotion.control.compare import compare
    from qcmotion.core.system import InputError

    system, params = model_from_args(args)
    if args.animate is not None:
        check_out(args, (".gif", ".mp4"), attr="animate", overwrite=True)
    if args.scenario == "rough":
        from qcmotion.control import rough

        rep = _repertoire(args, system)
        fixed = _fixed(args, system, rep)
        emit(rough.rough_scenario(system, rep, params, seed=args.seed, steps=args.steps,
                                  fixed=fixed, runs=args.runs, sigma=args.sigma), args)
        return 0
    setting = _setting(args, system)
    rep = _repertoire(args, system)
    name = args.scenario or "custom"
    if name == "push" and setting.pushes:
        name = "custom"
    fixed = _fixed(args, system, rep)
    from qcmotion.control.compare import runs
    from qcmotion.control.metastability import progress_bar

    try:
        with progress_bar(sys.stderr.isatty(), runs(rep), f"qcm control {name}") as bar:
            res = compare(system, rep, name, setting, params, fixed, bar)
    except KeyError as exc:  # a parameter the repertoire names that the model lacks
        raise InputError(f"--repertoire: parameter {exc} is not one of model "
                         f"'{system.name}''s") from None
    emit(res, args)
    if args.animate is not None:
        _animate(args, system, rep, setting, params, fixed, res)
    return 0


def _fixed(args: argparse.Namespace, system, rep) -> dict[str, float] | None:
    """With ``--fixed``: the model's own values (defaults, ``--set``) of the control
    parameters."""
    if not args.fixed:
        return None
    from qcmotion.commands._args import pairs

    pd = system.param_dict(pairs(args.set, "--set"))
    return {n: float(pd[n]) for n in rep.control}


def _repertoire(args: argparse.Namespace, system):
    from qcmotion.control.repertoire import default_repertoire, load_repertoire

    if args.repertoire is not None:
        return load_repertoire(args.repertoire)
    return default_repertoire(system)


def _animate(args, system, rep, setting, params, fixed, res) -> None:
    """The controller's (or the fixed set's) run as an animation: the terrain drawn,
    pushes and parameter switches marked (``viz.animation.animate_model`` on a course).
    The push scenario shows its reported run: the demonstration push on the gait it
    started from."""
    from dataclasses import replace

    from qcmotion.control.compare import _gait_start, demo_push
    from qcmotion.control.scenarios import GoalSchedule, push_course
    from qcmotion.viz.animation import animate_model

    x0 = None if setting.x0 is None else list(setting.x0)
    run_params = dict(params, **(fixed or {}))
    if args.scenario == "push" and not setting.pushes:
        start = {n: res["params_per_step"][0][n] for n in rep.control}
        x0, period = _gait_start(system, rep, start, params)
        px = demo_push(res["figure_of_merit"], res["baseline"]["figure_of_merit"],
                       setting.push_step)
        setting = replace(setting, pushes=push_course(px, period))
        run_params = dict(params, **start)
    ctl = None if fixed is not None else GoalSchedule(rep, setting.goals)
    animate_model(system, run_params, x0, args.animate, steps=setting.steps,
                  course={"terrain": setting.terrain, "pushes": list(setting.pushes),
                          "controller": ctl})
