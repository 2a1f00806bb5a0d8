"""Write results atomically and never replace what qcmotion did not write.

Everything is written to a temporary path beside the target and renamed into place, so an
interrupted write never leaves a half-written file and never destroys the old one.
Directory outputs (Zarr stores, the demo folder) get a marker file :data:`STORE_MARKER`;
an existing directory is replaced only when it carries that marker (or is empty) and the
caller allows it (``overwrite``). :func:`check_target` applies the same rules before any
work, so a command refuses an impossible ``--out`` at once instead of after computing.

Example:
    >>> import tempfile, os, xarray as xr, numpy as np
    >>> ds = xr.Dataset({"x": ("time", np.arange(3.0))}, coords={"time": np.arange(3.0)})
    >>> path = os.path.join(tempfile.mkdtemp(), "run.zarr")
    >>> write_dataset(ds, path) == path and is_qcmotion_store(path)
    True
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import tempfile
import threading
from pathlib import Path
from typing import Any

from qcmotion.core.system import InputError
from qcmotion.io.jsonable import dumps

__all__ = ["write_dataset", "write_json", "atomic_path", "check_target", "is_qcmotion_store",
           "partial_path", "open_partial_group", "exclusive_lock", "STORE_MARKER",
           "DATASET_FORMATS"]

DATASET_FORMATS = (".csv", ".nc", ".zarr")

#: file inside every directory qcmotion writes (Zarr stores, demo folders)
STORE_MARKER = ".qcmotion-store"


def is_qcmotion_store(path: str | os.PathLike) -> bool:
    """True when ``path`` is a directory that qcmotion wrote (it holds the marker file)."""
    p = Path(path)
    return p.is_dir() and not p.is_symlink() and (p / STORE_MARKER).is_file()


def _writable_ancestor(target: Path) -> None:
    anc = target.parent
    while not anc.exists() and anc != anc.parent:
        anc = anc.parent
    if not anc.is_dir():
        raise InputError(f"--out '{target}': '{anc}' is not a directory")
    try:
        tempfile.TemporaryDirectory(prefix=".qcm-probe.", dir=anc).cleanup()
    except OSError as exc:
        raise InputError(f"--out '{target}': cannot write into '{anc}' "
                         f"({exc.strerror or exc})") from None


def check_target(target: str | os.PathLike, directory: bool = False,
                 overwrite: bool = False) -> Path:
    """Raise :class:`InputError` unless ``target`` can be written (before any work).

    Arguments:
        target: the output path.
        directory: the output is a directory (Zarr store, folder) rather than a file.
        overwrite: an existing qcmotion directory may be replaced.

    Returns:
        ``target`` as a Path. Files are replaced; an existing directory needs ``overwrite``
        and the marker (an empty one is always fine); a directory is never written where a
        file is asked for, nor a folder over a file.
    """
    p = Path(target)
    if not str(target) or p.name in ("", ".", ".."):
        raise InputError(f"--out '{target}' must name a file or folder")
    if p.is_dir() and not p.is_symlink():
        if not directory:
            raise InputError(f"--out '{p}' is a directory; give a file name")
        empty = not any(p.iterdir())
        if not empty and not overwrite:
            raise InputError(f"--out '{p}' exists; pass --overwrite to replace it")
        if not empty and not is_qcmotion_store(p):
            raise InputError(f"--out '{p}' exists and was not written by qcmotion (no "
                             f"{STORE_MARKER} in it); refusing to replace it")
    elif directory and (p.exists() or p.is_symlink()):
        raise InputError(f"--out '{p}' is a file, not a qcmotion store; refusing to "
                         "replace it")
    _writable_ancestor(p)
    return p


@contextlib.contextmanager
def _deferred_interrupt():
    """Hold SIGINT back for a few renames (main thread only), then raise it."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    got: list[int] = []
    old = signal.signal(signal.SIGINT, lambda sig, frame: got.append(sig))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)
    if got:
        raise KeyboardInterrupt


class atomic_path:  # noqa: N801 - used as a context manager like open()
    """Context manager yielding a temporary path that is renamed to ``target`` on success.

    Arguments:
        target: the final path.
        directory: the output is a directory (Zarr store, folder): it gets the marker file.
        overwrite: replace an existing qcmotion directory (see :func:`check_target`).

    On error or interrupt the temporary is removed and the target is left untouched.
    """

    def __init__(self, target: str | os.PathLike, directory: bool = False,
                 overwrite: bool = True):
        self.target = Path(target)
        self.directory = directory
        self.overwrite = overwrite

    def __enter__(self) -> Path:
        check_target(self.target, self.directory, self.overwrite)
        self.target.parent.mkdir(parents=True, exist_ok=True)
        tmp = tempfile.mkdtemp(prefix=f".{self.target.name}.", dir=self.target.parent)
        self.tmpdir = Path(tmp)
        self.tmp = self.tmpdir / self.target.name
        return self.tmp

    def __exit__(self, exc_type, exc, tb) -> None:
        try:
            if exc_type is None:
                self._commit()
        finally:
            shutil.rmtree(self.tmpdir, ignore_errors=True)

    def _commit(self) -> None:
        check_target(self.target, self.directory, self.overwrite)
        if self.directory:
            self.tmp.mkdir(exist_ok=True)
            (self.tmp / STORE_MARKER).write_text('{"written_by": "qcmotion"}\n')
        with _deferred_interrupt():
            if self.target.is_dir() and not self.target.is_symlink():
                old = self.tmpdir / ".old"
                os.replace(self.target, old)
                os.replace(self.tmp, self.target)
            else:
                os.replace(self.tmp, self.target)


def _attrs_for_netcdf(attrs: dict[str, Any]) -> dict[str, Any]:
    out = {}
    for k, v in attrs.items():
        if isinstance(v, bool):
            out[k] = int(v)
        elif isinstance(v, (int, float, str)):
            out[k] = v
        else:
            out[k] = dumps(v)
    return out


def write_dataset(ds, path: str | os.PathLike, overwrite: bool = True) -> str:
    """Write an ``xarray.Dataset`` by extension (.csv, .nc, .zarr), atomically.

    CSV gets the time-indexed variables as columns and the attributes as ``#`` comment
    lines at the top; NetCDF (h5netcdf) and Zarr keep variables, units and attributes.

    Arguments:
        ds: the dataset.
        path: target; the extension picks the format.
        overwrite: replace an existing Zarr store that qcmotion wrote (files are always
            replaced; a directory qcmotion did not write never is).

    Returns:
        The path written.
    """
    path = str(path)
    ext = os.path.splitext(path)[1].lower()
    if ext not in DATASET_FORMATS:
        raise InputError(f"--out '{path}': unknown format '{ext}'; allowed: "
                         f"{', '.join(DATASET_FORMATS)}")
    ds = ds.copy()
    ds.attrs = _attrs_for_netcdf(dict(ds.attrs))
    if ext == ".csv":
        cols = [v for v in ds.data_vars if ds[v].dims == ("time",)]
        df = ds[cols].to_dataframe()
        with atomic_path(path) as tmp, open(tmp, "w") as fh:
            for k, v in ds.attrs.items():
                fh.write(f"# {k}: {v}\n")
            df.to_csv(fh)
    elif ext == ".nc":
        for v in ds.variables:
            if ds[v].dtype == object:
                ds[v] = ds[v].astype(str)
        with atomic_path(path) as tmp:
            ds.to_netcdf(tmp, engine="h5netcdf")
    else:
        for v in ds.variables:
            if ds[v].dtype == object or ds[v].dtype.kind == "U":
                ds[v] = ds[v].astype(str).astype(object)
        with atomic_path(path, directory=True, overwrite=overwrite) as tmp:
            ds.to_zarr(tmp, mode="w", zarr_format=2, consolidated=True)
    return path


def write_json(obj: Any, path: str | os.PathLike) -> str:
    """Write a strict JSON document (NaN as null, indent 2) atomically. Returns the path."""
    text = dumps(obj, indent=2)
    with atomic_path(path) as tmp:
        tmp.write_text(text + "\n")
    return str(path)


def partial_path(out: str | os.PathLike) -> Path:
    """The hidden partial store of a resumable computation whose target is ``out``.

    Example:
        >>> partial_path("runs/s.zarr").name
        '.s.zarr.partial'
    """
    out = Path(out)
    return out.with_name(f".{out.name}.partial")


def open_partial_group(path: Path, attr: str, key: str, resume: bool, what: str, create):
    """Open (``resume``) or create a resumable computation's partial Zarr group.

    Arguments:
        path: the partial store (:func:`partial_path`).
        attr: the group attribute that identifies the computation.
        key: its value for this computation (must match to resume).
        resume: continue a partial store of the same computation.
        what: what the computation is, for the error message ("sweep (model, grid ...)").
        create: ``create(group)`` makes the arrays of a new store.

    Returns:
        The open ``zarr`` group.

    Raises:
        InputError: ``resume`` onto the partial store of another computation.
    """
    import zarr

    if resume and path.exists():
        g = zarr.open_group(str(path), mode="a")
        if g.attrs.get(attr) != key:
            raise InputError(f"--resume: the partial store {path} was made by another "
                             f"{what} differ); run without --resume to start again")
        return g
    if path.exists():
        shutil.rmtree(path)  # our own hidden partial store of an abandoned run
    g = zarr.open_group(str(path), mode="w", zarr_format=2)
    create(g)
    g.attrs[attr] = key
    return g


@contextlib.contextmanager
def exclusive_lock(path: str | os.PathLike):
    """Hold an exclusive advisory lock on the file ``path`` (created if missing) while
    inside: other processes asking for the same lock wait. Used where two runs may fill
    one cache entry at once (e.g. the default repertoire on first use).

    Example:
        >>> import tempfile, pathlib
        >>> with exclusive_lock(pathlib.Path(tempfile.mkdtemp()) / "x.lock"):
        ...     pass
    """
    import fcntl

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "a") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)

