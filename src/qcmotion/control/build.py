"""Building a repertoire: every parameter set's gaits, matched, with basins and tipping.

Phases (each per set, on all cores or Dask, each finished set written to the hidden
partial store with its done flag, :mod:`qcmotion.control.rep_store`):

1. ``search`` — the set's gaits from a few walked starts (:mod:`qcmotion.control.gaits`);
2. ``continue`` — Newton from the neighbouring sets' phase-1 fixed points (finds gaits,
   stable or not, that no start walked into);
3. matching (in this process) — one global id per gait (:mod:`qcmotion.control.matching`);
   within a set, attractors are ordered stable first, then by global id; the pool of all
   sets' attractor states, the basin box and the shared samples
   (:mod:`qcmotion.control.sampling`) follow;
4. ``basins`` — the samples' direct-method labels under each set;
5. the tipping matrix (:mod:`qcmotion.control.tipping`) and the dataset, written atomically.

An interrupt (Ctrl-C) stops the workers; what was done stays in the partial store and a
rerun with ``resume=True`` continues it, to the same numbers bit for bit.

Example:
    >>> sorted(PHASE_TITLES)
    ['basins', 'continue', 'search']
"""

from __future__ import annotations

import contextlib
import os
import shutil
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path

import numpy as np

from qcmotion.analysis.sweep_eval import pack_system
from qcmotion.analysis.sweep_spec import model_digest
from qcmotion.analysis.workers import run_tasks
from qcmotion.bodies.body import body_of
from qcmotion.control import build_tasks as bt
from qcmotion.control.gaits import FEATURES
from qcmotion.control.matching import match_ids
from qcmotion.control.rep_dataset import assemble
from qcmotion.control.rep_store import open_partial, partial_path, read_gaits, write_set
from qcmotion.control.sampling import basin_box, draw_samples, standard_scale
from qcmotion.control.spec import RepertoireSpec
from qcmotion.control.tipping import tipping_matrix
from qcmotion.core.interrupt import sigint_guard
from qcmotion.core.system import HybridSystem, InputError

__all__ = ["build_dataset", "check_sets", "PHASE_TITLES", "rich_progress", "temporary_partial",
           "remove_partial", "default_workers", "partial_path"]

PHASE_TITLES = {"search": "gaits", "continue": "continuation", "basins": "basins"}

Progress = Callable[[str, int, int], None]


def check_sets(system: HybridSystem, spec: RepertoireSpec) -> None:
    """Validate every set's parameters before any work (legs alike: one step per map).

    Raises:
        InputError: a set's parameters are invalid or make the legs differ.
    """
    body = body_of(system)
    for i in range(spec.n_sets):
        pd = bt.set_params(system, spec, i)
        if not body.is_symmetric(pd):
            raise InputError(f"grid: set {spec.params(i)} makes the legs differ; a "
                             "repertoire needs legs alike (use the shared names, e.g. "
                             "leg_mass)")


def _run_phase(g, phase: str, fn, args_of, n_sets: int, workers: int, client,
               progress: Progress, names: dict[str, str]) -> None:
    todo = [i for i in range(n_sets) if not g[f"{phase}_done"][i]]
    done = n_sets - len(todo)
    progress(phase, done, n_sets)
    tasks = [args_of(i) for i in todo]
    with contextlib.closing(run_tasks(fn, tasks, workers, client)) as results:
        for k, res in results:  # closing on an early exit (Ctrl-C) kills the workers
            write_set(g, phase, todo[k], {names[key]: v for key, v in res.items()})
            done += 1
            progress(phase, done, n_sets)


def _ordered(g, ids_fn):
    """Phase-2 gaits reordered per set: stable first, then by global id."""
    Z, F, S = read_gaits(g, "continue")
    ids = ids_fn(Z, S >= 0)
    for s in range(len(S)):
        key = [(not (S[s, k] == 1), ids[s, k]) if S[s, k] >= 0 else (True, 1 << 60)
               for k in range(S.shape[1])]
        order = sorted(range(S.shape[1]), key=lambda k: key[k])
        Z[s], F[s], S[s], ids[s] = Z[s, order], F[s, order], S[s, order], ids[s, order]
    return Z, F, S, ids


def _pool(system: HybridSystem, Z: np.ndarray, S: np.ndarray) -> np.ndarray:
    for want in (S == 1, S >= 0):
        if want.any():
            return Z[want]
    return np.array(body_of(system).section_point, dtype=np.float64)[None, :]


def build_dataset(system: HybridSystem, spec: RepertoireSpec, part: Path, resume: bool,
                  workers: int, client, progress: Progress):
    """Run the phases into the partial store ``part`` and return the dataset."""
    from qcmotion import __version__

    sec = system.section
    m, A, n = len(sec.free), spec.max_attractors, spec.n_sets
    key = spec.key(model_digest(system), __version__)
    g = open_partial(part, key, resume, (n, A, m, len(FEATURES), spec.n_samples))
    blob, sj = pack_system(system), spec.to_json()
    gaits = {"z": "{}_z", "feat": "{}_feat", "stable": "{}_stable"}
    with sigint_guard():
        _run_phase(g, "search", bt.search_task, lambda i: (blob, sj, i), n, workers, client,
                   progress, {k: v.format("search") for k, v in gaits.items()})
        Z1, F1, S1 = read_gaits(g, "search")

        def cont_args(i):
            nb = spec.neighbours(i)
            seeds = np.concatenate([Z1[j][S1[j] >= 0] for j in nb] or [np.zeros((0, m))])
            return blob, sj, i, (Z1[i], F1[i], S1[i]), seeds.reshape(-1, m)

        _run_phase(g, "continue", bt.continue_task, cont_args, n, workers, client, progress,
                   {k: v.format("continue") for k, v in gaits.items()})
        pairs = [(a, b) for a in range(n) for b in spec.neighbours(a) if a < b]
        Z, F, S, ids = _ordered(g, lambda Z, v: match_ids(Z, v, pairs, spec.match_tol))
        pool = _pool(system, Z, S)
        cols = tuple(sec.free.index(c) for c in spec.basin_coords)
        box = spec.basin_box or basin_box(pool, cols)
        samples = draw_samples(pool, cols, box, spec.basin_n, spec.seed)
        scale = standard_scale(samples)
        _run_phase(g, "basins", bt.basin_task,
                   lambda i: (blob, sj, i, samples, Z[i][S[i] == 1], scale), n, workers,
                   client, progress, {"labels": "labels"})
    labels = np.asarray(g["labels"][:])
    attrs = {"model": system.name, "model_digest": model_digest(system), "key": key,
             "qcmotion_version": __version__, "spec": sj, "seed": spec.seed,
             "basin_box": [list(map(float, b)) for b in box]}
    return assemble(system, spec, Z, F, S, ids, samples, scale, labels,
                    tipping_matrix(labels, A), attrs)


def rich_progress(enabled: bool):
    """A context manager yielding a :data:`Progress` callback drawing a rich bar on a
    terminal (nothing when not ``enabled`` or stderr is no terminal)."""
    from rich.progress import BarColumn, MofNCompleteColumn, TextColumn, TimeRemainingColumn
    from rich.progress import Progress as Bar

    @contextlib.contextmanager
    def cm():
        show = enabled and sys.stderr.isatty()
        with Bar(TextColumn("repertoire {task.description}"), BarColumn(),
                 MofNCompleteColumn(), TimeRemainingColumn(), disable=not show,
                 transient=True) as bar:
            tasks: dict[str, int] = {}

            def update(phase: str, done: int, total: int) -> None:
                if phase not in tasks:
                    tasks[phase] = bar.add_task(PHASE_TITLES[phase], total=total)
                bar.update(tasks[phase], completed=done)

            yield update
    return cm()


def temporary_partial() -> Path:
    """A private partial-store path for a build with no output (removed by the caller)."""
    return Path(tempfile.mkdtemp(prefix="qcm-rep-")) / ".rep.zarr.partial"


def remove_partial(out: Path | None, part: Path) -> None:
    """Remove a finished build's partial store (and a temporary one's folder)."""
    shutil.rmtree(part if out is not None else part.parent, ignore_errors=True)


def default_workers(workers: int | None) -> int:
    """``workers``, default all cores."""
    w = (os.cpu_count() or 1) if workers is None else workers
    if not (isinstance(w, int) and w >= 1):
        raise InputError(f"workers = {workers} must be an integer >= 1")
    return w

