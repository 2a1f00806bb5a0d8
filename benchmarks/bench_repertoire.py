"""Repertoire build time: the issue-9 target is 64 parameter sets with 64 x 64 basins each
in <= 10 min on this 2-core machine.

Run::

    .venv/bin/python benchmarks/bench_repertoire.py                 # 64 sets, 16 x 16
    .venv/bin/python benchmarks/bench_repertoire.py --basin-n 64    # the target itself
    .venv/bin/python benchmarks/bench_repertoire.py --corners       # 8 sets (a busy box)
    .venv/bin/python benchmarks/bench_repertoire.py --write         # append RESULTS.md

The target grid (walker-cpg) is ``osc.gain_out`` {0.2, 0.3, 0.4, 0.5} x ``osc.tonic``
{1.0, 1.33, 1.67, 2.0} x ``slope`` {0, 0.0133, 0.0267, 0.04}: the whole grid is built
(gait search and continuation exactly as in the target) with ``--basin-n`` samples per
axis; ``--corners`` builds only its 2 x 2 x 2 corner sets. Per phase (gait search,
continuation, basins) the wall time is measured from the build's progress callback; the
extrapolation scales the search and continuation phases with the number of sets and the
basin phase with sets x samples (each sample's direct-method run is independent, so the
phase is linear in the samples), plus the fixed start-up of the worker pools. Sets with
no stable gait label nothing (their samples are all "fall" at no cost), so the corner
run, with a different share of such sets, extrapolates less faithfully than the whole
grid at fewer samples.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from qcmotion.control import RepertoireSpec, build_repertoire
from qcmotion.models import get_model

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_engine import machine  # noqa: E402  (sibling modules, not a package)

FULL = (("osc.gain_out", (0.2, 0.3, 0.4, 0.5)),
        ("osc.tonic", (1.0, 4 / 3, 5 / 3, 2.0)),
        ("slope", (0.0, 0.04 / 3, 0.08 / 3, 0.04)))
TARGET_S = 600.0


def run(grid, basin_n: int, workers: int) -> dict:
    walker = get_model("walker-cpg")
    spec = RepertoireSpec(grid=grid, basin_n=basin_n)
    marks: dict[str, list[float]] = {}
    t0 = time.perf_counter()

    def progress(phase: str, done: int, total: int) -> None:
        marks.setdefault(phase, []).append(time.perf_counter() - t0)

    with tempfile.TemporaryDirectory() as tmp:
        rep = build_repertoire(walker, spec, Path(tmp) / "rep.zarr", progress=progress,
                               workers=workers)
    total = time.perf_counter() - t0
    phases = {ph: (t[0], t[-1]) for ph, t in marks.items()}
    walking = int(np.sum(np.any(rep.ds["att_stable"].values == 1, axis=1)))
    return {"spec": spec, "total": total, "phases": phases, "walking": walking}


def extrapolate(res: dict, n_sets: int, n_samples: int) -> float:
    """Seconds for ``n_sets`` sets with ``n_samples`` samples each (module docstring)."""
    spec = res["spec"]
    ph = res["phases"]
    k_sets = n_sets / spec.n_sets
    k_basin = k_sets * n_samples / spec.n_samples
    start = ph["search"][0]
    search = ph["search"][1] - ph["search"][0]
    cont = ph["continue"][1] - ph["continue"][0]
    basins = ph["basins"][1] - ph["basins"][0]
    gaps = res["total"] - start - search - cont - basins
    return start + gaps + k_sets * (search + cont) + k_basin * basins


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--corners", action="store_true", help="the 8 corner sets only")
    ap.add_argument("--basin-n", type=int, default=16)
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--write", action="store_true", help="append to benchmarks/RESULTS.md")
    args = ap.parse_args()
    grid = tuple((n, v[::3]) for n, v in FULL) if args.corners else FULL
    basin_n = args.basin_n
    full = not args.corners and basin_n == 64
    mach = machine()
    load0 = " / ".join(f"{x:.2f}" for x in os.getloadavg())
    res = run(grid, basin_n, args.workers)
    load1 = " / ".join(f"{x:.2f}" for x in os.getloadavg())
    spec = res["spec"]
    est = extrapolate(res, 64, 64 * 64)
    ph = res["phases"]
    axes = ", ".join(f"{n} {np.round(v, 4).tolist()}" for n, v in grid)
    rows = [f"| {name} | {b - a:.1f} | {(b - a) / spec.n_sets:.2f} |"
            for name, (a, b) in ph.items()]
    lines = [f"### Repertoire build (walker-cpg), {mach.pop('date')}", "",
             "Machine: " + "; ".join(f"{k} {v}" for k, v in mach.items())
             + f"; {args.workers} worker processes; load average (1 / 5 / 15 min) at the "
             f"start {load0}, at the end {load1}.", "",
             f"Built: {spec.n_sets} sets ({axes}), "
             f"{basin_n} x {basin_n} basin samples each, {res['walking']} sets with a stable "
             f"gait; total {res['total']:.1f} s (start-up of the first pool "
             f"{ph['search'][0]:.1f} s).", "",
             "| phase | wall s | s per set |", "|---|---:|---:|", *rows, "",
             f"Extrapolated to 64 sets x 64 x 64 samples: {est:.0f} s "
             f"(target <= {TARGET_S:.0f} s: {'met' if est <= TARGET_S else 'NOT met'}"
             f"{', measured directly' if full else ', extrapolated'})."]
    text = "\n".join(lines)
    print(text)
    if args.write:
        path = Path(__file__).resolve().parent / "RESULTS.md"
        with open(path, "a") as fh:
            fh.write("\n" + text + "\n")


if __name__ == "__main__":
    main()
