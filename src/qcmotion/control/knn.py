"""The k nearest basin samples of one state, compiled (the controller asks at every step).

A k-d tree answers one query in tens of microseconds of Python overhead; the repertoire's
basins hold a few thousand samples in a handful of dimensions, where a compiled brute-force
scan is a few microseconds and exact (ties go to the lower sample index).

Example:
    >>> import numpy as np
    >>> S = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 2.0]])
    >>> nearest(S, np.ones(2), np.array([0.9, 0.1]), 2).tolist()
    [1, 0]
    >>> vote(np.array([[0, -1, -1]], dtype=np.int8), 0, np.array([1, 0, 2]))
    -1
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["nearest", "vote"]


@njit(cache=True)
def _nearest(S: np.ndarray, scale: np.ndarray, z: np.ndarray, k: int) -> np.ndarray:
    """One pass over the samples keeping the k best in order (insertion; ties keep the
    lower index first)."""
    n, m = S.shape
    best_d = np.full(k, np.inf)
    best_i = np.full(k, -1, dtype=np.int64)
    for i in range(n):
        acc = 0.0
        for j in range(m):
            e = (S[i, j] - z[j]) / scale[j]
            acc += e * e
        if acc >= best_d[k - 1]:
            continue
        r = k - 1
        while r > 0 and best_d[r - 1] > acc:
            best_d[r] = best_d[r - 1]
            best_i[r] = best_i[r - 1]
            r -= 1
        best_d[r] = acc
        best_i[r] = i
    return best_i


def nearest(S: np.ndarray, scale: np.ndarray, z: np.ndarray, k: int) -> np.ndarray:
    """Indices of the ``k`` rows of ``S`` nearest ``z`` in the metric scaled by ``scale``,
    nearest first.

    Arguments:
        S: (n, m) samples, float64, C-contiguous.
        scale: (m,) positive scale of each coordinate.
        z: (m,) the state.
        k: how many (``<= n``).

    Returns:
        (k,) int64 indices.
    """
    return _nearest(S, scale, np.ascontiguousarray(z, dtype=np.float64), int(k))


@njit(cache=True)
def _vote(L: np.ndarray, i: int, idx: np.ndarray) -> int:
    lo = -1
    hi = -1
    for j in idx:
        hi = max(hi, int(L[i, j]))
    counts = np.zeros(hi - lo + 1, dtype=np.int64)
    for j in idx:
        counts[int(L[i, j]) - lo] += 1
    top = counts.max()
    first = int(L[i, idx[0]])
    if counts[first - lo] == top:
        return first
    for c in range(counts.shape[0]):
        if counts[c] == top:
            return c + lo
    return first


def vote(L: np.ndarray, i: int, idx: np.ndarray) -> int:
    """Majority label of row ``i`` of ``L`` (labels >= -1) over the samples ``idx``,
    nearest first; a tie goes to the nearest sample's label if it is among the tied,
    else to the smallest tied label.

    Arguments:
        L: (sets, samples) integer labels, -1 = fall / none.
        i: the row (set).
        idx: sample indices, nearest first (from :func:`nearest`).

    Returns:
        The label.
    """
    return int(_vote(L, int(i), idx))
