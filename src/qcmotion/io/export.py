"""Exports for animators and other tools: trajectories to CSV / NetCDF with units and
parameters as attributes, and walkers' motion to BVH (``qcm export``).

**BVH skeleton.** A root joint ``Hips`` carries the hip translation (six channels,
``Xposition Yposition Zposition Zrotation Xrotation Yrotation``); one joint per leg
(``LeftLeg``, ``RightLeg``, three rotation channels each) hangs from it, offset sideways
along Z by half the hip width, with an ``End Site`` at the sole, ``leg_length`` below the
hip. Axes: X forward (the walking direction, downhill along the slope), Y up (the slope
normal), Z lateral, so the walk is in the sagittal XY plane and every rotation is about Z:
a leg's ``Zrotation`` is its angle φ in degrees (counter-clockwise from the slope normal, a
leg at rest points along −Y, as in the model). In the ``world`` frame the root also turns
by −slope, so the ground is tilted and gravity points along −Y. Frames are the trajectory
resampled at the chosen frame rate (linear interpolation between saved states; the
simulation's own grid is reproduced exactly when ``dt`` is a multiple of the frame time).

Example:
    >>> import numpy as np, xarray as xr
    >>> t = np.arange(0.0, 0.1, 0.02)
    >>> ds = xr.Dataset({"hip_x": ("time", t), "hip_y": ("time", 0.4 + 0 * t),
    ...                  "phi_left": ("time", 0.1 + 0 * t), "phi_right": ("time", -0.1 + 0 * t)},
    ...                 coords={"time": t}, attrs={"param:leg_length_left": 0.4,
    ...                                            "param:leg_length_right": 0.4})
    >>> text = bvh_text(ds, fps=50)
    >>> "Frames: 5" in text and "JOINT LeftLeg" in text
    True
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from qcmotion.core.system import HybridSystem, InputError
from qcmotion.io.store import atomic_path, write_dataset

__all__ = ["Leg", "WALKER_LEGS", "OUTPUT_UNITS", "annotate", "export_trajectory",
           "resample", "bvh_text", "write_bvh", "EXPORT_FORMATS"]

#: ``--format`` -> file extension
EXPORT_FORMATS = {"bvh": ".bvh", "csv": ".csv", "netcdf": ".nc"}

#: units of derived outputs of the catalogued models (states carry their own)
OUTPUT_UNITS = {"hip_x": "m", "hip_y": "m", "phi_left": "rad", "phi_right": "rad",
                "swing_foot_x": "m", "swing_foot_y": "m", "y_out": "1", "hip_torque": "N m",
                "ground": "m"}


@dataclass(frozen=True)
class Leg:
    """One leg joint of the BVH skeleton.

    Arguments:
        joint: joint name in the BVH file.
        angle: trajectory variable of the leg angle (rad, counter-clockwise from the
            slope normal).
        length: leg length (m) or the name of a ``param:NAME`` attribute holding it.
        side: +1 for the left leg (towards +Z), −1 for the right.
    """

    joint: str
    angle: str
    length: float | str
    side: int


#: the legs of ``walker`` / ``walker-cpg`` trajectories
WALKER_LEGS = (Leg("LeftLeg", "phi_left", "leg_length_left", 1),
               Leg("RightLeg", "phi_right", "leg_length_right", -1))


def annotate(ds, system: HybridSystem | None = None):
    """A copy of a trajectory with units on every variable and, as dataset attributes,
    ``units:VAR`` per variable and ``param_units:NAME`` per parameter (CSV keeps only
    dataset attributes, so the units travel with it too).

    Arguments:
        ds: a dataset from :func:`qcmotion.core.simulate.simulate`.
        system: the model (its parameter units); None to skip those.

    Returns:
        The annotated copy.
    """
    out = ds.copy()
    for name in list(out.data_vars) + ["time"]:
        var = out[name]
        if "units" not in var.attrs:
            if name in OUTPUT_UNITS:
                var.attrs["units"] = OUTPUT_UNITS[name]
            elif system is not None and name in system.state_units:
                var.attrs["units"] = system.state_units[name]
        if "units" in var.attrs:
            out.attrs[f"units:{name}"] = var.attrs["units"]
    if system is not None:
        for p in system.params:
            out.attrs[f"param_units:{p.name}"] = p.unit
        out.attrs["description"] = system.description
    return out


def export_trajectory(ds, path: str | os.PathLike, system: HybridSystem | None = None) -> str:
    """Write a trajectory to CSV (``.csv``) or NetCDF (``.nc``), annotated (see
    :func:`annotate`), atomically.

    Arguments:
        ds: the trajectory.
        path: output file; the extension picks the format.
        system: the model (parameter units).

    Returns:
        The path written.
    """
    ext = os.path.splitext(str(path))[1].lower()
    if ext not in (".csv", ".nc"):
        raise InputError(f"--out '{path}': trajectories export to .csv or .nc")
    return write_dataset(annotate(ds, system), path)


def resample(ds, names: Sequence[str], fps: float) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Variables of a trajectory at frame times ``t0 + k / fps`` up to its last time.

    Rows saved twice at an event (before and after the reset) keep the first; positions and
    angles of the physical legs are continuous through heel strikes.

    Arguments:
        ds: the trajectory (dimension ``time``).
        names: variables to resample.
        fps: frames per second.

    Returns:
        ``(frame_times, {name: values})``.
    """
    if not (fps > 0 and math.isfinite(fps)):
        raise InputError(f"--fps = {fps} must be in (0, inf)")
    t_all = np.asarray(ds["time"].values, dtype=np.float64)
    t, idx = np.unique(t_all, return_index=True)
    n = int(math.floor((t[-1] - t[0]) * fps + 1e-6)) + 1
    ft = t[0] + np.arange(n) / fps
    ft = np.minimum(ft, t[-1])
    return ft, {k: np.interp(ft, t, np.asarray(ds[k].values, dtype=np.float64)[idx])
                for k in names}


def _length(ds, leg: Leg) -> float:
    if isinstance(leg.length, str):
        key = f"param:{leg.length}"
        if key not in ds.attrs:
            raise InputError(f"trajectory has no attribute '{key}' (the leg length of "
                             f"{leg.joint})")
        return float(ds.attrs[key])
    return float(leg.length)


def bvh_text(ds, fps: float = 30.0, hip: tuple[str, str] = ("hip_x", "hip_y"),
             legs: Sequence[Leg] = WALKER_LEGS, scale: float = 1.0, hip_width: float = 0.1,
             frame: str = "slope") -> str:
    """BVH text of a walker trajectory (skeleton described in the module docstring).

    Arguments:
        ds: trajectory with the hip position variables ``hip`` and each leg's angle.
        fps: frame rate (frames per second).
        hip: names of the hip's x (forward) and y (up) coordinates, in m.
        legs: the leg joints.
        scale: length unit of the file per metre (1: metres, 100: centimetres).
        hip_width: distance between the hip joints of the legs (m).
        frame: ``"slope"`` (X along the slope) or ``"world"`` (X horizontal, the root turned
            by −slope, from the ``param:slope`` attribute).

    Returns:
        The file's text.
    """
    if frame not in ("slope", "world"):
        raise InputError(f"--frame '{frame}': allowed slope, world")
    if not (scale > 0 and math.isfinite(scale)):
        raise InputError(f"--scale = {scale} must be in (0, inf)")
    need = [hip[0], hip[1], *(leg.angle for leg in legs)]
    missing = [v for v in need if v not in ds]
    if missing:
        raise InputError(f"trajectory has no {', '.join(missing)}: BVH export needs a walker "
                         "(walker, walker-cpg)")
    course = "frame_slope" in ds and "x_world" in ds  # a course: per-row stance frames
    if course:
        need += ["x_world", "y_world", "frame_slope"]
        g_all = np.asarray(ds["frame_slope"].values)
        if frame == "slope" and g_all.size and np.ptp(g_all) > 0.0:
            raise InputError("--frame slope: this course's terrain has several slopes, so it "
                             "has no one slope frame; use --frame world")
    ft, v = resample(ds, need, fps)
    x, y = v[hip[0]], v[hip[1]]
    rot = 0.0
    if course and frame == "world":
        x, y = v["x_world"], v["y_world"]
        for leg in legs:  # leg angles from the world vertical (roots not turned)
            v[leg.angle] = v[leg.angle] - v["frame_slope"]
    elif frame == "world":
        g = float(ds.attrs.get("param:slope", 0.0))
        x, y = x * math.cos(g) + y * math.sin(g), -x * math.sin(g) + y * math.cos(g)
        rot = -math.degrees(g)
    lines = ["HIERARCHY", "ROOT Hips", "{", "\tOFFSET 0.000000 0.000000 0.000000",
             "\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation"]
    for leg in legs:
        length = _length(ds, leg) * scale
        lines += [f"\tJOINT {leg.joint}", "\t{",
                  f"\t\tOFFSET 0.000000 0.000000 {leg.side * 0.5 * hip_width * scale:.6f}",
                  "\t\tCHANNELS 3 Zrotation Xrotation Yrotation", "\t\tEnd Site", "\t\t{",
                  f"\t\t\tOFFSET 0.000000 {-length:.6f} 0.000000", "\t\t}", "\t}"]
    lines += ["}", "MOTION", f"Frames: {len(ft)}", f"Frame Time: {1.0 / fps:.9g}"]
    angles = np.degrees(np.stack([v[leg.angle] for leg in legs], axis=1))
    for k in range(len(ft)):
        row = [x[k] * scale, y[k] * scale, 0.0, rot, 0.0, 0.0]
        for a in angles[k]:
            row += [a, 0.0, 0.0]
        lines.append(" ".join(f"{val:.9g}" for val in row))
    return "\n".join(lines) + "\n"


def write_bvh(ds, path: str | os.PathLike, fps: float = 30.0, **kwargs) -> str:
    """Write :func:`bvh_text` to ``path`` atomically.

    Arguments:
        ds: walker trajectory.
        path: output file (``.bvh``).
        fps: frame rate.
        kwargs: passed to :func:`bvh_text` (``scale``, ``hip_width``, ``frame``, ...).

    Returns:
        The path written.
    """
    text = bvh_text(ds, fps=fps, **kwargs)
    with atomic_path(path) as tmp:
        tmp.write_text(text)
    return str(path)
