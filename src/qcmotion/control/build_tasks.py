"""The per-set work of a repertoire build, as pure module-level functions for workers.

Each task gets the model as a pickled description (``pack_system``), the spec's JSON and
the set index, and returns fixed-size arrays (empty attractor slots hold NaN and
``stable = -1``), so the results are the same, bit for bit, however the sets were run.

Example:
    >>> import numpy as np
    >>> rows = pack_gaits([], n_att=2, m=3)
    >>> rows["stable"].tolist(), rows["z"].shape
    ([-1, -1], (2, 3))
"""

from __future__ import annotations

import numpy as np

from qcmotion.analysis.sweep_eval import unpack_system
from qcmotion.control.gaits import FEATURES, GaitAttractor, search
from qcmotion.control.sampling import label_direct
from qcmotion.control.spec import RepertoireSpec
from qcmotion.core.simulate import Solver

__all__ = ["pack_gaits", "unpack_gaits", "search_task", "continue_task", "basin_task",
           "set_params"]


def set_params(system, spec: RepertoireSpec, i: int) -> dict[str, float]:
    """All parameters of set ``i`` by name (validated)."""
    return system.param_dict(spec.params(i))


def pack_gaits(gaits: list[GaitAttractor], n_att: int, m: int) -> dict[str, np.ndarray]:
    """Fixed-size rows ``z``, ``feat``, ``stable`` of the first ``n_att`` gaits."""
    z = np.full((n_att, m), np.nan)
    feat = np.full((n_att, len(FEATURES)), np.nan)
    stable = np.full(n_att, -1, dtype=np.int8)
    for k, g in enumerate(gaits[:n_att]):
        z[k] = g.z
        feat[k] = [g.features[f] for f in FEATURES]
        stable[k] = int(g.stable)
    return {"z": z, "feat": feat, "stable": stable}


def unpack_gaits(z: np.ndarray, feat: np.ndarray, stable: np.ndarray,
                 ids: np.ndarray | None = None) -> list[GaitAttractor]:
    """The gaits in the filled slots of one set's rows."""
    out = []
    for k in np.flatnonzero(stable >= 0):
        out.append(GaitAttractor(int(ids[k]) if ids is not None else -1,
                                 np.array(z[k], dtype=np.float64), bool(stable[k] == 1),
                                 dict(zip(FEATURES, map(float, feat[k]), strict=True))))
    return out


def search_task(blob: bytes, spec_json: str, i: int) -> dict[str, np.ndarray]:
    """Phase 1: the gaits of set ``i`` from walked starts."""
    system = unpack_system(blob)
    spec = RepertoireSpec.from_json(spec_json)
    seq = np.random.SeedSequence([spec.seed, 0, i])
    gaits = search(system, set_params(system, spec, i), seq, spec.n_starts)
    return pack_gaits(gaits, spec.max_attractors, len(system.section.free))


def continue_task(blob: bytes, spec_json: str, i: int, own: tuple, seeds: np.ndarray
                  ) -> dict[str, np.ndarray]:
    """Phase 2: set ``i``'s gaits completed by Newton from its neighbours' fixed points
    (``seeds``); ``own`` = its phase-1 rows ``(z, feat, stable)``."""
    system = unpack_system(blob)
    spec = RepertoireSpec.from_json(spec_json)
    gaits = search(system, set_params(system, spec, i), np.random.SeedSequence(0),
                   spec.n_starts, seeds=seeds, found=unpack_gaits(*own),
                   skip=spec.match_tol)
    return pack_gaits(gaits, spec.max_attractors, len(system.section.free))


def basin_task(blob: bytes, spec_json: str, i: int, samples: np.ndarray,
               targets: np.ndarray, scale: np.ndarray) -> dict[str, np.ndarray]:
    """Phase 3: direct-method labels of the shared samples under set ``i``."""
    system = unpack_system(blob)
    spec = RepertoireSpec.from_json(spec_json)
    pd = set_params(system, spec, i)
    p = np.array([pd[k] for k in system.param_names], dtype=np.float64)
    solver = Solver(rtol=spec.basin_rtol, atol=spec.basin_rtol / 100)
    return {"labels": label_direct(system, p, samples, targets, scale, spec.tol,
                                   spec.max_steps, solver)}
