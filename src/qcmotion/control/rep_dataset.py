"""The repertoire as one ``xarray.Dataset`` (saved as Zarr): its variables and attributes.

Dimensions: ``set`` (parameter sets, C order of the grid), ``attractor`` (slots per set,
``max_attractors``), ``coord`` (section coordinates), ``sample`` (basin samples),
``to_set`` and ``outcome`` (tipping: attractor slots, then ``-1`` = fall / none).

Variables: one per grid parameter over ``set`` (its values); ``att_id`` (global gait id,
-1 empty slot), ``att_stable`` (1 stable, 0 not, -1 empty), ``att_z`` (fixed point), one
per feature (``speed``, ``step_length``, ``cadence``, ``period``, ``cost_of_transport``,
``max_multiplier``; NaN in empty slots) over ``(set, attractor)``; ``samples``
``(sample, coord)``; ``labels`` ``(set, sample)`` (attractor slot, -1 fall / none);
``tipping`` ``(set, to_set, outcome)``; ``scale`` ``(coord)`` (the standardization of
labels and nearest neighbours). Attributes: ``model``, ``model_digest``,
``qcmotion_version``, ``key`` (:meth:`~qcmotion.control.spec.RepertoireSpec.key`),
``spec`` (JSON), ``grid`` (JSON), ``environment``, ``control``
(JSON lists), ``seed``, ``basin_box`` (JSON).

Example:
    >>> VARIABLES[:3]
    ('att_id', 'att_stable', 'att_z')
"""

from __future__ import annotations

import json

import numpy as np

from qcmotion.control.gaits import FEATURES
from qcmotion.control.spec import RepertoireSpec
from qcmotion.core.system import HybridSystem

__all__ = ["assemble", "VARIABLES"]

VARIABLES = ("att_id", "att_stable", "att_z", *FEATURES, "samples", "labels", "tipping",
             "scale")


def assemble(system: HybridSystem, spec: RepertoireSpec, Z, F, S, ids, samples, scale,
             labels, tipping, attrs: dict):
    """The dataset from the build's arrays (see the module docstring)."""
    import xarray as xr

    A = spec.max_attractors
    data = {name: ("set", np.array([spec.params(i)[name] for i in range(spec.n_sets)]))
            for name in spec.names}
    data.update({
        "att_id": (("set", "attractor"), np.asarray(ids, dtype=np.int64)),
        "att_stable": (("set", "attractor"), np.asarray(S, dtype=np.int8)),
        "att_z": (("set", "attractor", "coord"), np.asarray(Z, dtype=np.float64)),
        "samples": (("sample", "coord"), np.asarray(samples, dtype=np.float64)),
        "labels": (("set", "sample"), np.asarray(labels, dtype=np.int8)),
        "tipping": (("set", "to_set", "outcome"), np.asarray(tipping, dtype=np.float64)),
        "scale": ("coord", np.asarray(scale, dtype=np.float64)),
    })
    for k, f in enumerate(FEATURES):
        data[f] = (("set", "attractor"), np.asarray(F[:, :, k], dtype=np.float64))
    coords = {"set": np.arange(spec.n_sets), "attractor": np.arange(A),
              "coord": list(system.section.free), "sample": np.arange(spec.n_samples),
              "to_set": np.arange(spec.n_sets), "outcome": [*range(A), -1]}
    attrs = dict(attrs)
    attrs.update({"grid": json.dumps([[n, list(v)] for n, v in spec.grid]),
                  "environment": json.dumps(list(spec.env)),
                  "control": json.dumps(list(spec.control)),
                  "basin_box": json.dumps(attrs["basin_box"])})
    return xr.Dataset(data, coords=coords, attrs=attrs)
