"""Step-map Jacobians: variational equations (one run) against central differences of
maps (2m maps in one parallel batch), at each model's limit cycle / gait.

Run::

    .venv/bin/python benchmarks/bench_jacobians.py            # prints a Markdown table
    .venv/bin/python benchmarks/bench_jacobians.py --write    # also appends RESULTS.md
    .venv/bin/python benchmarks/bench_jacobians.py --quick    # best of 3 (a busy machine)

Per model: the Jacobian method used by default (exact or numerical derivatives), the warm
wall time of one Jacobian by that method and by central differences (best of 7; of 3 with
``--quick``), and the
largest multiplier error of each at the default tolerance against central differences of
maps integrated at rtol 1e-12 (the oracle).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import numpy as np

from qcmotion.analysis.cycles import SectionMap, find_cycle
from qcmotion.analysis.gait import gait
from qcmotion.core.simulate import Solver
from qcmotion.models import get_model

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_engine import machine, write_results  # noqa: E402  (sibling modules, not a package)
from bench_walker import _best  # noqa: E402

MODELS = ("mass-spring-cpg", "ball-cpg", "matsuoka", "walker", "walker-cpg")


def _point(name: str) -> np.ndarray:
    m = get_model(name)
    if name.startswith("walker"):
        g = gait(m)
        return np.array(list(g["section_state"].values()))[:len(m.section.free)]
    c = find_cycle(m)
    return np.array(list(c.section_state.values()))


def row(name: str, repeats: int) -> str:
    m = get_model(name)
    p = m.param_vector()
    z = _point(name)
    auto = SectionMap(m, p)
    cd = SectionMap(m, p, jacobian="central")
    oracle, _ = SectionMap(m, p, solver=Solver(rtol=1e-12, atol=1e-14),
                           jacobian="central").jacobian(z)

    def err(P: SectionMap) -> float:
        J, _ = P.jacobian(z)
        a = np.sort_complex(np.linalg.eigvals(J))
        return float(np.max(np.abs(a - np.sort_complex(np.linalg.eigvals(oracle)))))

    auto.jacobian(z), cd.jacobian(z)  # warm
    t_var = _best(lambda: auto.jacobian(z), repeats)
    t_cd = _best(lambda: cd.jacobian(z), repeats)
    return (f"| {name} | {len(z)} | {auto.jacobian_kind} | {1e3 * t_var:.2f} | "
            f"{1e3 * t_cd:.2f} | {t_var / t_cd:.2f} | {err(auto):.1e} | {err(cd):.1e} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", action="store_true", help="append to benchmarks/RESULTS.md")
    ap.add_argument("--quick", action="store_true", help="best of 3 instead of 7")
    args = ap.parse_args()
    repeats = 3 if args.quick else 7
    mach = machine()
    load = " / ".join(f"{x:.2f}" for x in os.getloadavg())
    lines = [f"### Step-map Jacobians, {mach.pop('date')}" + (" (--quick)" if args.quick
                                                              else ""), "",
             "Machine: " + "; ".join(f"{k} {v}" for k, v in mach.items())
             + f"; load average (1 / 5 / 15 min) at the start {load}; default tolerances "
             f"(rtol 1e-9, atol 1e-11); warm, best of {repeats}.", "",
             "| model | m | variational kind | variational ms | central (2m maps) ms | "
             "ratio | multiplier error variational | multiplier error central |",
             "|---|---:|---|---:|---:|---:|---:|---:|"]
    lines += [row(name, repeats) for name in MODELS]
    text = "\n".join(lines) + "\n"
    print(text)
    if args.write:
        write_results(text)


if __name__ == "__main__":
    main()
