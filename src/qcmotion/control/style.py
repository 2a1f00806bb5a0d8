"""Style (report §6.3): the parameters for a requested gait, and the gait they give.

The repertoire maps parameters to gait features; style inverts that map. Interpolation is
used only where it is sound: inside one grid cell of the control parameters (or one of
its faces: an edge, a single set) whose every corner has the SAME matched gait (one global
id), stable, in the same environment (e.g. slope) slice. There the features and the fixed
point are interpolated multilinearly; the face is sampled densely, the points whose
interpolated features are nearest the request are kept (relative error; speed and, when
asked, cadence), and among those within 0.1 % of the best the most stable one (smallest
interpolated max |multiplier|) is chosen. A request that no sound point meets within
:data:`REACH_TOL` is outside the reachable set (:class:`InputError` naming the reachable
ranges). The choice is then VERIFIED: the chosen parameters are simulated
(:func:`qcmotion.analysis.gait.gait`, Newton from the interpolated fixed point) and the
gait actually achieved is reported beside the request.

Example:
    >>> corners = np.array([[0.0, 1.0], [2.0, 3.0]])
    >>> float(multilinear(corners, np.array([[0.5, 0.5]]))[0])
    1.5
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping

import numpy as np

from qcmotion.core.system import HybridSystem, InputError

__all__ = ["style", "multilinear", "REACH_TOL", "SAMPLES"]

#: Largest relative error of the interpolated features that still counts as reachable.
REACH_TOL = 0.02
#: Sample points per control dimension and grid cell.
SAMPLES = {0: 1, 1: 201, 2: 61, 3: 17}

_KEYS = ("speed", "cadence", "step_length", "period", "cost_of_transport", "max_multiplier")


def multilinear(corners: np.ndarray, U: np.ndarray) -> np.ndarray:
    """Multilinear interpolation on the unit cube.

    Arguments:
        corners: ``(2,) * d + rest`` values at the corners.
        U: ``(N, d)`` points in ``[0, 1]^d``.

    Returns:
        ``(N,) + rest``.
    """
    d = U.shape[1]
    out = 0.0
    for bits in itertools.product((0, 1), repeat=d):
        w = np.prod([U[:, k] if b else 1.0 - U[:, k] for k, b in enumerate(bits)], axis=0)
        out = out + w.reshape((-1,) + (1,) * (corners.ndim - d)) * corners[bits]
    return np.asarray(out)


def _environment(system: HybridSystem, rep, env: Mapping[str, float] | None) -> dict:
    env = dict(env or {})
    for name in env:
        if name not in rep.environment:
            raise InputError(f"--set '{name}': not an environment parameter of the "
                             f"repertoire; allowed: {', '.join(rep.environment) or 'none'}")
    out = {}
    for name in rep.environment:
        v = float(env.get(name, system.param(name).default))
        vals = dict(rep.spec.grid)[name]
        if not np.any(np.isclose(vals, v, rtol=0, atol=1e-12)):
            raise InputError(f"--set {name}={v:g}: not a grid value of the repertoire; "
                             f"allowed: {', '.join(f'{x:g}' for x in vals)}")
        out[name] = float(vals[int(np.argmin(np.abs(np.array(vals) - v)))])
    return out


def _slice(rep, env: dict):
    """Control grid of the environment slice: names, values, and the set index array."""
    names = [n for n in rep.names if n not in env]
    vals = [np.array(dict(rep.spec.grid)[n]) for n in names]
    idx = np.zeros([len(v) for v in vals], dtype=np.int64)
    for pos in itertools.product(*[range(len(v)) for v in vals]):
        point = dict(env)
        point.update({n: float(v[k]) for n, v, k in zip(names, vals, pos, strict=True)})
        idx[pos] = rep.index(point)
    return names, vals, idx


def _branch(rep, idx: np.ndarray, g: int):
    """Features ``(*shape, 6)``, fixed points ``(*shape, m)`` and mask of gait ``g``."""
    ds = rep.ds
    ids, st = np.asarray(ds["att_id"].values), np.asarray(ds["att_stable"].values)
    F = np.stack([np.asarray(ds[k].values) for k in _KEYS], axis=-1)
    Z = np.asarray(ds["att_z"].values)
    shape = idx.shape
    feats = np.full((*shape, len(_KEYS)), np.nan)
    zs = np.full((*shape, Z.shape[-1]), np.nan)
    ok = np.zeros(shape, bool)
    for pos in np.ndindex(*shape):
        s = idx[pos]
        hit = np.flatnonzero((ids[s] == g) & (st[s] == 1))
        if hit.size:
            ok[pos], feats[pos], zs[pos] = True, F[s, hit[0]], Z[s, hit[0]]
    return feats, zs, ok


def _faces(vals):
    """Every face of the control grid's cells (cells, edges, ..., single sets) as
    ``(varying dims, lower corner)``."""
    live = [k for k, v in enumerate(vals) if len(v) > 1]
    for r in range(len(live), -1, -1):
        for sub in itertools.combinations(live, r):
            ranges = [range(len(v) - 1) if k in sub else range(len(v))
                      for k, v in enumerate(vals)]
            for pos in itertools.product(*ranges):
                yield sub, pos


def _candidates(vals, feats, zs, ok):
    """Every sound sample point (a face of the grid whose corners all hold the gait,
    stable): control values, features, fixed points; None when there is none."""
    P, Fs, Zs = [], [], []
    for sub, pos in _faces(vals):
        cube = tuple(slice(p, p + 2) if k in sub else p for k, p in enumerate(pos))
        if not ok[cube].all():
            continue
        n = SAMPLES[min(len(sub), 3)]
        U = np.array(list(itertools.product(np.linspace(0, 1, n), repeat=len(sub))),
                     dtype=np.float64).reshape(n ** len(sub), len(sub))
        Fs.append(multilinear(feats[cube], U))
        Zs.append(multilinear(zs[cube], U))
        ctrl = np.array([[float(v[p])] * len(U) for v, p in zip(vals, pos, strict=True)]).T
        for j, k in enumerate(sub):
            ctrl[:, k] += U[:, j] * (vals[k][pos[k] + 1] - vals[k][pos[k]])
        P.append(ctrl)
    if not P:
        return None
    return np.concatenate(P), np.concatenate(Fs), np.concatenate(Zs)


def _pick(cands, speed: float, cadence: float | None):
    F = cands[1]
    err = np.abs(F[:, 0] - speed) / speed
    if cadence is not None:
        err = np.maximum(err, np.abs(F[:, 1] - cadence) / cadence)
    best = float(err.min())
    near = np.flatnonzero(err <= best + 1e-3)
    k = int(near[np.argmin(F[near, 5])])
    return best, k


def _unreachable(speed, cadence, allF, env) -> InputError:
    sp = f"speed {allF[:, 0].min():.4g}..{allF[:, 0].max():.4g} m/s"
    cd = f"cadence {allF[:, 1].min():.4g}..{allF[:, 1].max():.4g} steps/s"
    where = ", ".join(f"{k} = {v:g}" for k, v in env.items())
    what = f"--speed {speed:g}" + (f" with --cadence {cadence:g}" if cadence else "")
    return InputError(f"{what} is outside the reachable set of the repertoire"
                      f"{' at ' + where if where else ''}: {sp}, {cd} (stable matched gaits, "
                      f"interpolated within {REACH_TOL:.0%})")


def style(system: HybridSystem, rep, speed: float, cadence: float | None = None,
          env: Mapping[str, float] | None = None, steps: int = 30) -> dict:
    """Parameters for a requested gait and the gait they achieve (module docstring).

    Arguments:
        system: the repertoire's model.
        rep: a :class:`~qcmotion.control.Repertoire`.
        speed: requested speed (m/s, > 0).
        cadence: requested cadence (steps per second, > 0), optional.
        env: environment values (e.g. ``{"slope": 0.0}``; default: the model's), each a
            grid value of the repertoire.
        steps: steps simulated by the verification.

    Returns:
        ``{"params", "achieved": {"speed", "cadence", "step_length", "period",
        "cost_of_transport", "max_multiplier", "stable", "walks"}, "predicted": {...},
        "request", "speed_error", "gait", "reachable": {"speed", "cadence"},
        "environment"}``.

    Raises:
        InputError: bad request, environment not on the grid, or a request outside the
            reachable set (naming the reachable ranges).
    """
    from qcmotion.analysis.gait import gait

    for name, v in (("--speed", speed), ("--cadence", cadence)):
        if v is not None and not (np.isfinite(v) and v > 0):
            raise InputError(f"{name} = {v} must be a finite number > 0")
    envd = _environment(system, rep, env)
    names, vals, idx = _slice(rep, envd)
    ids = np.unique(np.asarray(rep.ds["att_id"].values))
    best = None
    all_F = []
    for g in ids[ids >= 0]:
        cands = _candidates(vals, *_branch(rep, idx, int(g)))
        if cands is None:
            continue
        all_F.append(cands[1])
        e, k = _pick(cands, speed, cadence)
        if best is None or e < best[0] - 1e-12:
            best = (e, k, int(g), cands)
    if best is None:
        raise InputError("the repertoire has no stable gait at "
                         + (", ".join(f"{k} = {v:g}" for k, v in envd.items()) or "all"))
    allF = np.concatenate(all_F)
    if best[0] > REACH_TOL:
        raise _unreachable(speed, cadence, allF, envd)
    e, k, g, (P, F, Z) = best
    params = {**{n: float(v) for n, v in zip(names, P[k], strict=True)}, **envd}
    res = gait(system, params, x0=dict(zip(system.section.free, map(float, Z[k]),
                                           strict=True)), steps=steps)
    period = res["period"]
    achieved = {"speed": res["speed"], "cadence": 1.0 / period if period else None,
                "step_length": res["step_length"], "period": period,
                "cost_of_transport": res["cost_of_transport"],
                "max_multiplier": res["max_multiplier"], "stable": res["stable"],
                "walks": res["walks"], "failure": res["failure"]}
    err = abs(res["speed"] - speed) / speed if res["speed"] else None
    return {"params": params, "achieved": achieved,
            "predicted": dict(zip(_KEYS, map(float, F[k]), strict=True)),
            "request": {"speed": float(speed), "cadence": cadence}, "speed_error": err,
            "gait": g, "environment": envd,
            "reachable": {"speed": [float(allF[:, 0].min()), float(allF[:, 0].max())],
                          "cadence": [float(allF[:, 1].min()), float(allF[:, 1].max())]}}
