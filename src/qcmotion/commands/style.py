"""``qcm style``: the parameters for a requested gait (speed, cadence) and the gait achieved.

Contract (DESIGN.md §6): ``qcm style MODEL --speed V [--cadence C] [--repertoire REP.zarr]
[--set NAME=V] --json`` -> ``{"params", "achieved": {"speed", "cadence", ...}}``; a request
outside the reachable set exits 2 naming the reachable ranges.
"""

from __future__ import annotations

import argparse

NAME = "style"
HELP = "parameters for a requested gait (speed, cadence) from a repertoire, verified"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Options of ``qcm style``."""
    p.add_argument("model", help="model name (see `qcm models`)")
    p.add_argument("--speed", type=float, required=True, help="requested speed (m/s)")
    p.add_argument("--cadence", type=float, default=None,
                   help="requested cadence (steps per second)")
    p.add_argument("--repertoire", metavar="REP.zarr",
                   help="repertoire store (default: the model's default repertoire, built "
                        "once and cached)")
    p.add_argument("--set", action="append", metavar="NAME=VALUE", default=[],
                   help="environment parameter of the repertoire (e.g. slope=0), a grid "
                        "value")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def run(args) -> int:
    """Run ``qcm style``; returns the exit code."""
    from qcmotion.analysis.sweep_spec import model_digest
    from qcmotion.commands._args import pairs
    from qcmotion.commands._output import emit
    from qcmotion.control import default_repertoire, load_repertoire
    from qcmotion.control.style import style
    from qcmotion.core.system import InputError
    from qcmotion.models import get_model

    model = get_model(args.model)
    env = pairs(args.set, "--set")
    for name, v in (("--speed", args.speed), ("--cadence", args.cadence)):
        if v is not None and not v > 0:
            raise InputError(f"{name} = {v} must be a finite number > 0")
    if args.repertoire:
        rep = load_repertoire(args.repertoire)
        if rep.ds.attrs.get("model_digest") != model_digest(model):
            raise InputError(f"--repertoire '{args.repertoire}' was built for model "
                             f"'{rep.ds.attrs.get('model')}' (another description), not "
                             f"'{model.name}'")
    else:
        rep = default_repertoire(model)
    res = style(model, rep, args.speed, args.cadence, env)
    res["repertoire"] = args.repertoire or "default"
    if args.json:
        emit(res, args)
    else:
        a = res["achieved"]

        def num(v, fmt=".4g"):
            return "none" if v is None else format(v, fmt)

        print(f"{model.name}: " + ", ".join(f"{k} = {v:.4g}" for k, v in res["params"].items()))
        print(f"  achieved speed {num(a['speed'])} m/s (request {args.speed:g}, error "
              f"{num(res['speed_error'], '.2%')}), cadence {num(a['cadence'])} steps/s, "
              f"walks {a['walks']}")
    return 0
