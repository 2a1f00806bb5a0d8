"""Matching attractors across neighbouring parameter sets: one gait, one global id.

In the spirit of Attractors.jl's global continuation (Datseris, Rossi & Wagemakers 2023,
"Framework for global stability analysis of dynamical systems", Chaos 33, 073151): the
attractors of every pair of neighbouring sets are compared by their distance in state
space, here ``d = max_j |z_j - z'_j| / (1 + |z_j|)`` between the fixed points' section
coordinates. All candidate pairs closer than ``tol`` are taken in order of increasing
distance (ties by set and attractor index); a pair joins the two attractors' gaits unless
that would give one set two attractors of one gait. Each connected gait gets one global
id, numbered by its first appearance (set order, then attractor order); an attractor
with no close partner starts a new id.

Example:
    >>> import numpy as np
    >>> Z = np.array([[[1.0], [5.0]], [[1.1], [9.0]], [[1.2], [5.1]]])
    >>> valid = np.ones((3, 2), bool)
    >>> match_ids(Z, valid, [(0, 1), (1, 2)], tol=0.3).tolist()
    [[0, 1], [0, 2], [0, 3]]
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["match_ids", "distance"]


def distance(a: np.ndarray, b: np.ndarray) -> float:
    """Relative max-norm distance between two section states (see the module docstring)."""
    return float(np.max(np.abs(a - b) / (1.0 + np.abs(a))))


def _edges(Z, valid, pairs, tol):
    out = []
    for a, b in pairs:
        for u in np.flatnonzero(valid[a]):
            for v in np.flatnonzero(valid[b]):
                d = distance(Z[a, u], Z[b, v])
                if d < tol:
                    out.append((d, a, int(u), b, int(v)))
    return sorted(out)


def match_ids(Z: np.ndarray, valid: np.ndarray, pairs: Sequence[tuple[int, int]],
              tol: float) -> np.ndarray:
    """Global gait ids (see the module docstring).

    Arguments:
        Z: ``(n_sets, n_attractors, m)`` fixed points.
        valid: ``(n_sets, n_attractors)`` which slots hold an attractor.
        pairs: neighbouring sets ``(a, b)``.
        tol: largest distance of one gait between neighbours.

    Returns:
        ``(n_sets, n_attractors)`` ids, -1 in empty slots.
    """
    n_sets, n_att = valid.shape
    parent = {(s, k): (s, k) for s in range(n_sets) for k in np.flatnonzero(valid[s])}
    members = {key: {key[0]} for key in parent}

    def root(x):
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    for _, a, u, b, v in _edges(Z, valid, pairs, tol):
        ra, rb = root((a, u)), root((b, v))
        if ra == rb or members[ra] & members[rb]:
            continue
        parent[rb] = ra
        members[ra] |= members.pop(rb)
    ids = np.full((n_sets, n_att), -1, dtype=np.int64)
    number: dict = {}
    for s in range(n_sets):
        for k in np.flatnonzero(valid[s]):
            r = root((s, int(k)))
            ids[s, k] = number.setdefault(r, len(number))
    return ids
