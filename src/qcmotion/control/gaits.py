"""The gaits of one parameter set: fixed points of the step map with their features.

Candidates come from two sources: a few start states (the model's section point and
seeded perturbations of it) walked a transient and refined by Newton
(:meth:`~qcmotion.analysis.cycles.SectionMap.fixed_point`, step-map Jacobians by the
variational equations), and the fixed points of neighbouring sets used directly as Newton
seeds (which also finds unstable gaits that no walk settles on); a seed close to a gait
found already is skipped (the walked starts that arrived at it; the neighbours' gaits
that the matching joins to it). A fixed point whose steps are shorter than 1e-3 leg
lengths is the walker at rest, not a gait. Features per gait: ``speed`` (m/s),
``step_length`` (m), ``cadence`` (steps per second = 1 / period), ``period`` (s),
``cost_of_transport`` and ``max_multiplier`` (largest |Floquet multiplier|).

Example:
    >>> FEATURES
    ('speed', 'step_length', 'cadence', 'period', 'cost_of_transport', 'max_multiplier')
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from qcmotion.analysis.cycles import SectionMap
from qcmotion.analysis.fixed_point import stability
from qcmotion.bodies.body import body_of
from qcmotion.core.simulate import Solver, batch_step_map
from qcmotion.core.system import HybridSystem

__all__ = ["GaitAttractor", "FEATURES", "gait_from", "search", "SETTLE", "WALKED"]

FEATURES = ("speed", "step_length", "cadence", "period", "cost_of_transport",
            "max_multiplier")

#: Steps walked from each start before Newton.
SETTLE = 30

#: Two fixed points are one when ``max |dz| / (1 + |z|)`` is below this.
SAME = 1e-6
#: A walked start this close (relative) to a gait found already has arrived there.
WALKED = 1e-3


@dataclass(frozen=True)
class GaitAttractor:
    """One gait of a parameter set.

    Arguments:
        id: global id (the same gait keeps it across sets; -1 before matching).
        z: section coordinates of the fixed point (float64).
        stable: the stability rule says ``"stable"``.
        features: :data:`FEATURES` by name (NaN where undefined).
    """

    id: int
    z: np.ndarray
    stable: bool
    features: Mapping[str, float] = field(default_factory=dict)


def _features(system: HybridSystem, smap: SectionMap, pd: Mapping[str, float],
              z: np.ndarray, mult: np.ndarray) -> dict[str, float] | None:
    y0 = smap.lift(z)
    Y, T, S, _ = batch_step_map(system, y0[None, :], smap.p[None, :], n=1,
                                solver=smap.solver)
    if S[0] != 0:
        return None
    f = body_of(system).gait_features(np.array([y0, Y[0]]), [float(T[0])], pd)
    length = float(np.mean(f["step_length"]))
    legs = [v for k, v in pd.items() if k.startswith("leg_length")]
    if legs and abs(length) < 1e-3 * min(legs):
        return None  # at rest
    period = float(T[0])
    cot = f["cost_of_transport"]
    return {"speed": float(f["speed"]), "step_length": length, "cadence": 1.0 / period,
            "period": period, "cost_of_transport": float("nan") if cot is None else float(cot),
            "max_multiplier": float(np.max(np.abs(mult)))}


def gait_from(system: HybridSystem, pd: Mapping[str, float], z0: np.ndarray,
              solver: Solver = Solver()) -> GaitAttractor | None:
    """Newton from ``z0`` to a gait of the set ``pd`` (all parameters by name).

    Returns:
        The :class:`GaitAttractor` (id -1), or None when Newton fails or finds rest.
    """
    p = np.array([pd[k] for k in system.param_names], dtype=np.float64)
    smap = SectionMap(system, p, solver=solver)
    fp = smap.fixed_point(np.asarray(z0, dtype=np.float64), tol=1e-10, max_step=0.1)
    if not fp.ok:
        return None
    mult = fp.multipliers
    feats = _features(system, smap, pd, fp.z, mult)
    if feats is None:
        return None
    return GaitAttractor(-1, np.asarray(fp.z, dtype=np.float64),
                         stability(mult) == "stable", feats)


def _known(found: list[GaitAttractor], z: np.ndarray, within: float = SAME) -> bool:
    return any(np.max(np.abs(a.z - z) / (1.0 + np.abs(a.z))) < within for a in found)


def _walked(system: HybridSystem, p: np.ndarray, starts: np.ndarray,
            solver: Solver) -> np.ndarray:
    """Section states after :data:`SETTLE` steps of the starts that did not fall."""
    sec = system.section
    Y0 = np.array([sec.lift(z, p) for z in starts], dtype=np.float64)
    Y, _, S, _ = batch_step_map(system, Y0, p[None, :], n=SETTLE, solver=solver,
                                t_max=100.0 * SETTLE)
    return np.array([sec.project(y) for y in Y[S == 0]]).reshape(-1, starts.shape[1])


def search(system: HybridSystem, pd: Mapping[str, float], seed: np.random.SeedSequence,
           n_starts: int, seeds: np.ndarray | None = None, found: list | None = None,
           skip: float = WALKED, solver: Solver = Solver()) -> list[GaitAttractor]:
    """The gaits of set ``pd`` (see the module docstring).

    Arguments:
        system: a walker.
        pd: all parameters by name.
        seed: seeds the perturbed starts.
        n_starts: starts walked (the section point and ``n_starts - 1`` perturbed).
        seeds: Newton seeds used directly (neighbours' fixed points), or None to walk
            the starts instead.
        found: gaits known already (kept; duplicates are dropped).
        skip: no Newton from a seed within this relative distance of a gait found
            already (a walked start that arrived; a neighbour's gait that the matching
            will join to one of this set's).

    Returns:
        The gaits, stable ones first, then by increasing ``max_multiplier``.
    """
    out = list(found or [])
    if seeds is None:
        p = np.array([pd[k] for k in system.param_names], dtype=np.float64)
        z0 = np.array(body_of(system).section_point, dtype=np.float64)
        rng = np.random.default_rng(seed)
        pert = z0 + 0.05 * (1.0 + np.abs(z0)) * rng.standard_normal((n_starts - 1, z0.size))
        seeds = _walked(system, p, np.vstack([z0[None, :], pert]), solver)
    for z in seeds:
        if _known(out, z, skip):
            continue
        g = gait_from(system, pd, z, solver)
        if g is not None and not _known(out, g.z):
            out.append(g)
    return sorted(out, key=lambda a: (not a.stable, a.features["max_multiplier"]))
