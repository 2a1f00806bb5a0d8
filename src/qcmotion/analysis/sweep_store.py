"""Where a sweep's numbers live: the hidden partial store and the finished target.

Each finished chunk is written to ``.NAME.partial`` beside the target with its *done*
flag; the target appears (atomic rename, :func:`qcmotion.io.store.write_dataset`) only
when every chunk is done. ``resume`` continues the partial store of the *same* sweep
(same :meth:`~qcmotion.analysis.sweep_spec.SweepSpec.to_json`), and when the target is
already finished by the same sweep it is reused as it is (nothing recomputed); a partial
or finished store of another sweep is refused, never overwritten.

Example:
    >>> from pathlib import Path
    >>> partial_path(Path("out/s.zarr")).name
    '.s.zarr.partial'
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from qcmotion.analysis.sweep_spec import SweepSpec
from qcmotion.core.system import InputError
from qcmotion.io.store import open_partial_group, partial_path

__all__ = ["partial_path", "open_partial", "finished", "finish"]


def finished(out: Path, spec: SweepSpec, resume: bool):
    """The finished target to reuse, or None to compute.

    Returns:
        The opened dataset when ``resume`` and ``out`` holds this very sweep, else None.

    Raises:
        InputError: ``resume`` onto a finished store of another sweep (or not a sweep).
    """
    if not (resume and out.exists()) or partial_path(out).exists():
        return None
    import xarray as xr

    try:
        ds = xr.open_zarr(str(out))
    except (OSError, ValueError, KeyError) as exc:
        raise InputError(f"--resume: '{out}' exists and is not a sweep store ({exc}); "
                         "choose another --out") from None
    if ds.attrs.get("spec") != spec.to_json():
        raise InputError(f"--resume: the finished store '{out}' holds another sweep "
                         "(model, grid, metrics or settings differ); choose another --out")
    return ds.load()


def open_partial(path: Path, spec: SweepSpec, names: list[str], resume: bool):
    """Open (resume) or create the partial store of ``spec``.

    Raises:
        InputError: ``resume`` onto the partial store of another sweep.
    """
    per = spec.per_point

    def create(g) -> None:
        for name in names:
            g.create_array(name, shape=(spec.size * per,), chunks=(spec.chunk * per,),
                           dtype="float64", fill_value=np.nan)
        g.create_array("chunk_done", shape=(spec.n_chunks,), chunks=(1,), dtype="int8",
                       fill_value=0)

    return open_partial_group(path, "spec", spec.to_json(), resume,
                              "sweep (model, grid, metrics or settings", create)


def finish(spec: SweepSpec, names: list[str], g, out: Path, attrs: dict, extra=None):
    """Write the target dataset from the complete partial store.

    Arguments:
        extra: ``ds -> {name: (dims, values)}`` derived variables added to the dataset.
    """
    import xarray as xr

    from qcmotion.io.store import write_dataset

    dims = tuple(a.name for a in spec.axes)
    coords = {a.name: (a.name, a.values()) for a in spec.axes}
    data = {}
    for name in names:
        v = np.asarray(g[name][:])
        if spec.orbit:
            data[name] = ((*dims, "iterate"), v.reshape(*spec.shape, spec.record))
        else:
            data[name] = (dims, v.reshape(spec.shape))
    if spec.orbit:
        coords["iterate"] = ("iterate", np.arange(spec.record))
    ds = xr.Dataset(data, coords=coords, attrs=attrs)
    if extra is not None:
        ds = ds.assign(extra(ds))
    write_dataset(ds, out)
    return ds
