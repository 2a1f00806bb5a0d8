"""Basin samples of a repertoire and their labels by the direct method.

The samples are the same section states for every set of a repertoire: the two basin
coordinates run over a ``basin_n x basin_n`` grid of cell centres in the box, and every
other section coordinate (``phi_stance``, the oscillator's states) is drawn, seeded, from
the fixed points of ALL sets' attractors (the pool) plus Gaussian noise of 10 % of the
pool's spread in that coordinate, so the basins cover the oscillator's states that
switching can bring, not a slice at one default. One set of samples for all sets makes
the tipping matrix a count over the same states (:mod:`qcmotion.control.tipping`).

A sample's label under set ``i`` is found by the direct method: iterate set ``i``'s
step map until the section state comes within ``tol`` (standardized coordinates, max
norm) of one of its stable attractors (that attractor's index), or falls / fails, or
reaches the step cap (-1 for both).

Example:
    >>> import numpy as np
    >>> pool = np.array([[0.2, -1.3, -0.8], [0.25, -1.2, -0.7]])
    >>> box = basin_box(pool, (1, 2))
    >>> [tuple(round(v, 3) for v in b) for b in box]
    [(-1.625, -0.875), (-1.0, -0.5)]
    >>> draw_samples(pool, (1, 2), box, n=2, seed=0).shape
    (4, 3)
"""

from __future__ import annotations

import numpy as np

from qcmotion.core.simulate import Solver, batch_step_map
from qcmotion.core.system import HybridSystem

__all__ = ["basin_box", "draw_samples", "standard_scale", "label_direct"]


def basin_box(pool: np.ndarray, cols: tuple[int, int]) -> tuple[tuple[float, float], ...]:
    """Default box of the two basin coordinates: the pool's range widened on each side by
    half of ``max(range, max |pool| / 2)``."""
    out = []
    for c in cols:
        lo, hi = float(np.min(pool[:, c])), float(np.max(pool[:, c]))
        w = max(hi - lo, 0.5 * float(np.max(np.abs(pool[:, c]))), 1e-3)
        out.append((lo - 0.5 * w, hi + 0.5 * w))
    return tuple(out)


def draw_samples(pool: np.ndarray, cols: tuple[int, int], box, n: int,
                 seed: int) -> np.ndarray:
    """``n * n`` section states (see the module docstring), rows in C order of the grid
    of the two basin coordinates."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, 1]))
    m = pool.shape[1]
    sigma = 0.1 * np.maximum(np.std(pool, axis=0), 0.05 * np.max(np.abs(pool), axis=0))
    sigma = np.maximum(sigma, 1e-3)
    pick = rng.integers(pool.shape[0], size=n * n)
    Z = pool[pick] + sigma * rng.standard_normal((n * n, m))
    axes = [lo + (np.arange(n) + 0.5) * (hi - lo) / n for lo, hi in box]
    g0, g1 = np.meshgrid(*axes, indexing="ij")
    Z[:, cols[0]] = g0.ravel()
    Z[:, cols[1]] = g1.ravel()
    return Z


def standard_scale(Z: np.ndarray) -> np.ndarray:
    """Per-coordinate standard deviation of the samples (floored at 1e-9)."""
    return np.maximum(np.std(Z, axis=0), 1e-9)


def label_direct(system: HybridSystem, p: np.ndarray, Z: np.ndarray,
                 targets: np.ndarray, scale: np.ndarray, tol: float, max_steps: int,
                 solver: Solver) -> np.ndarray:
    """Direct-method labels of the section states ``Z`` under parameters ``p``.

    Arguments:
        system: a walker.
        p: parameter vector.
        Z: ``(N, m)`` section states.
        targets: ``(k, m)`` stable attractors (label = row index).
        scale: standardization of the distance.
        tol: arrival distance (standardized max norm).
        max_steps: step cap.
        solver: integrator settings.

    Returns:
        ``(N,)`` int8 labels, -1 for fall, failure or not arrived.
    """
    sec = system.section
    labels = np.full(len(Z), -1, dtype=np.int8)
    if len(targets) == 0 or len(Z) == 0:
        return labels
    Y = np.array([sec.lift(z, p) for z in Z], dtype=np.float64)
    active = np.flatnonzero(np.all(np.isfinite(Y), axis=1))
    T = np.asarray(targets, dtype=np.float64) / scale
    for _ in range(max_steps):
        if active.size == 0:
            break
        Yn, _, S, _ = batch_step_map(system, Y[active], p[None, :], n=1, solver=solver)
        ok = S == 0
        Y[active[ok]] = Yn[ok]
        active = active[ok]
        if active.size == 0:
            break
        Zs = np.array([sec.project(y) for y in Y[active]]).reshape(len(active), -1) / scale
        d = np.max(np.abs(Zs[:, None, :] - T[None, :, :]), axis=2)
        near = np.argmin(d, axis=1)
        hit = d[np.arange(len(active)), near] < tol
        labels[active[hit]] = near[hit]
        active = active[~hit]
    return labels
