"""``qcm repertoire build|show``: a repertoire of parameter sets with gaits and basins.

Contract (DESIGN.md §6): ``qcm repertoire build MODEL --param NAME=lo:hi:n ... [--env NAME]
[--basin-n N] --out REP.zarr [--resume] [--overwrite] --json`` (no ``--param``: the model's
default grid) and ``qcm repertoire show REP.zarr [--plot FILE.png] --json``.
"""

from __future__ import annotations

import argparse

from qcmotion.commands._args import add_out, add_seed, bounded_int

NAME = "repertoire"
HELP = "build or show a repertoire: gaits, basins and tipping over parameter sets (Zarr)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Options of ``qcm repertoire build`` and ``qcm repertoire show``."""
    sub = p.add_subparsers(dest="action", metavar="ACTION", required=True)
    b = sub.add_parser("build", help="build a repertoire into REP.zarr")
    b.add_argument("model", help="model name (a walker, e.g. walker-cpg)")
    b.add_argument("--param", action="append", default=[], metavar="NAME=lo:hi:n",
                   help="grid parameter: n values lo..hi, or NAME=v1,v2,... (1-4 of them; "
                        "none: the model's default grid)")
    b.add_argument("--env", action="append", default=None, metavar="NAME",
                   help="grid parameter the controller does not choose (default: slope)")
    b.add_argument("--basin-n", type=bounded_int(2, 256, "the bound on --basin-n"),
                   default=None, help="basin samples per set = N x N (default 64; 24 "
                                      "for the default grid)")
    b.add_argument("--max-steps", type=bounded_int(1, 10_000, "the bound on --max-steps"),
                   default=40, help="step cap of the direct method")
    add_seed(b)
    b.add_argument("--workers", type=bounded_int(1, 4096), default=None,
                   help="local processes (all cores)")
    b.add_argument("--dask", metavar="ADDRESS", help="run the sets on this Dask scheduler")
    add_out(b, "output store (REP.zarr)", required=True)
    b.add_argument("--resume", action="store_true",
                   help="continue an interrupted build (or reuse a finished one)")
    b.add_argument("--json", action="store_true", help="print one JSON object")
    s = sub.add_parser("show", help="summarize a repertoire (and plot its feature maps)")
    s.add_argument("path", help="REP.zarr")
    s.add_argument("--plot", help="feature maps and basin fractions FILE.png")
    s.add_argument("--json", action="store_true", help="print one JSON object")


def _spec(args, model):
    from dataclasses import replace

    from qcmotion.control import RepertoireSpec, default_spec
    from qcmotion.control.spec import parse_grid_item

    if args.param:
        spec = RepertoireSpec(grid=tuple(parse_grid_item(t, model) for t in args.param))
        if args.basin_n is None:
            spec = replace(spec, basin_n=64)
    else:
        spec = default_spec(model)
    changes = {"seed": args.seed, "max_steps": args.max_steps}
    if args.basin_n is not None:
        changes["basin_n"] = args.basin_n
    if args.env is not None:
        for name in args.env:
            model.param(name)
            if name not in spec.names:
                from qcmotion.core.system import InputError

                raise InputError(f"--env '{name}' is not a --param of the grid; grid: "
                                 f"{', '.join(spec.names)}")
        changes["environment"] = tuple(args.env)
    return replace(spec, **changes).validate(model)


def summary(rep) -> dict:
    """The JSON summary of a repertoire (``show`` and ``build``)."""
    import numpy as np

    from qcmotion.control import FEATURES

    ds = rep.ds
    fr = rep.basin_fractions()
    sets = []
    for i in range(rep.n_sets):
        sets.append({"params": rep.params(i),
                     "attractors": [{"id": a.id, "stable": a.stable,
                                     "basin_fraction": float(fr[i, k]), **a.features}
                                    for k, a in enumerate(rep.attractors(i))],
                     "fall_fraction": float(fr[i, -1])})
    ids = np.asarray(ds["att_id"].values)
    gaits = []
    for g in range(int(ids.max()) + 1 if ids.size else 0):
        s, k = np.nonzero(ids == g)
        st = np.asarray(ds["att_stable"].values)[s, k] == 1
        rng = {f: [float(np.nanmin(ds[f].values[s, k])), float(np.nanmax(ds[f].values[s, k]))]
               for f in FEATURES}
        gaits.append({"id": g, "sets": int(len(s)), "stable_sets": int(st.sum()),
                      "ranges": rng})
    return {"model": ds.attrs["model"], "qcmotion_version": ds.attrs["qcmotion_version"],
            "n_sets": rep.n_sets, "grid": {n: list(v) for n, v in rep.spec.grid},
            "environment": list(rep.environment), "control": list(rep.control),
            "samples_per_set": rep.spec.n_samples, "gaits": gaits, "sets": sets}


def _build(args) -> int:
    from qcmotion.analysis.sweep import dask_client
    from qcmotion.commands._args import check_out
    from qcmotion.commands._output import emit
    from qcmotion.control import build_repertoire
    from qcmotion.models import get_model

    model = get_model(args.model)
    spec = _spec(args, model)
    check_out(args, (".zarr",), directory=True, overwrite=args.overwrite or args.resume)
    import time

    t0 = time.perf_counter()
    with dask_client(args.dask) as client:
        rep = build_repertoire(model, spec, args.out, resume=args.resume, progress=True,
                               workers=args.workers, client=client,
                               overwrite=args.overwrite)
    res = {"out": args.out, "seconds": time.perf_counter() - t0, **summary(rep)}
    if args.json:
        emit(res, args)
    else:
        print(f"{model.name}: {rep.n_sets} sets, {len(res['gaits'])} gaits, "
              f"{spec.n_samples} basin samples per set in {res['seconds']:.3g} s -> "
              f"{args.out}")
    return 0


def _show(args) -> int:
    from qcmotion.commands._args import check_out
    from qcmotion.commands._output import emit
    from qcmotion.control import load_repertoire

    check_out(args, (".png",), attr="plot")
    rep = load_repertoire(args.path)
    res = {"path": args.path, **summary(rep)}
    if args.plot:
        from qcmotion.viz.repertoire import plot_repertoire

        res["plot"] = plot_repertoire(rep.ds, args.plot)
    if args.json:
        emit(res, args)
    else:
        print(f"{res['model']} repertoire: {res['n_sets']} sets over "
              f"{', '.join(res['grid'])}; gaits:")
        for g in res["gaits"]:
            sp = g["ranges"]["speed"]
            print(f"  gait {g['id']}: {g['sets']} sets ({g['stable_sets']} stable), "
                  f"speed {sp[0]:.3g}..{sp[1]:.3g} m/s")
    return 0


def run(args) -> int:
    """Run ``qcm repertoire``; returns the exit code."""
    return _build(args) if args.action == "build" else _show(args)
