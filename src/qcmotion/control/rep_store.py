"""Where a repertoire's numbers live while it is built: the hidden partial Zarr store.

A build has three per-set phases (gait search, continuation seeds from the neighbours,
basin labels). Every finished set of a phase is written to ``.NAME.partial`` beside the
target, in its own chunk, followed by its *done* flag; an interrupted build resumes from
the flags (``resume=True``). The partial store carries the spec's JSON and the model's
digest, so a partial store of another repertoire is never continued; the target appears
(atomic rename) only when every phase is done.

Example:
    >>> from pathlib import Path
    >>> partial_path(Path("out/rep.zarr")).name
    '.rep.zarr.partial'
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from qcmotion.io.store import open_partial_group, partial_path

__all__ = ["partial_path", "open_partial", "PHASES", "write_set", "read_gaits"]

#: Per-set phases, in build order.
PHASES = ("search", "continue", "basins")


def _create(g, n_sets: int, n_att: int, m: int, n_feat: int, n_samples: int) -> None:
    for ph in PHASES[:2]:
        g.create_array(f"{ph}_z", shape=(n_sets, n_att, m), chunks=(1, n_att, m),
                       dtype="float64", fill_value=np.nan)
        g.create_array(f"{ph}_feat", shape=(n_sets, n_att, n_feat),
                       chunks=(1, n_att, n_feat), dtype="float64", fill_value=np.nan)
        g.create_array(f"{ph}_stable", shape=(n_sets, n_att), chunks=(1, n_att),
                       dtype="int8", fill_value=-1)
    g.create_array("labels", shape=(n_sets, n_samples), chunks=(1, n_samples), dtype="int8",
                   fill_value=-1)
    for ph in PHASES:
        g.create_array(f"{ph}_done", shape=(n_sets,), chunks=(1,), dtype="int8",
                       fill_value=0)


def open_partial(path: Path, key: str, resume: bool, dims: tuple[int, int, int, int, int]):
    """Open (``resume``) or create the partial store identified by ``key``.

    Arguments:
        path: the partial store.
        key: the spec's JSON and model digest (must match to resume).
        resume: continue a partial store of the same repertoire.
        dims: ``(n_sets, max_attractors, section dims, features, samples)``.

    Raises:
        InputError: ``resume`` onto the partial store of another repertoire.
    """
    return open_partial_group(path, "key", key, resume,
                              "repertoire (model, grid or settings",
                              lambda g: _create(g, *dims))


def write_set(g, phase: str, i: int, values: dict[str, np.ndarray]) -> None:
    """Write set ``i``'s results of ``phase`` (name -> row), then its done flag."""
    for name, v in values.items():
        g[name][i] = v
    g[f"{phase}_done"][i] = 1


def read_gaits(g, phase: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(z, features, stable)`` of every set after ``phase`` (stable -1: empty slot)."""
    return (np.asarray(g[f"{phase}_z"][:]), np.asarray(g[f"{phase}_feat"][:]),
            np.asarray(g[f"{phase}_stable"][:]))
