"""Records of a course (:func:`qcmotion.core.course.run_course`): the per-crossing rows
(:class:`Records`) and the trajectory (:class:`Trace`: the kernel calls' grids and events
merged per call, concatenated over the steps, in absolute time).

Example:
    >>> from qcmotion.models import get_model
    >>> project, free = section_projector(get_model("ball"))
    >>> free
    ('dx',)
"""

from __future__ import annotations

import math

import numpy as np

from qcmotion.core.simulate import merged_rows
from qcmotion.core.system import GuardSection, HybridSystem

__all__ = ["Trace", "Records", "section_projector"]


def section_projector(system: HybridSystem):
    """``(project(y) -> z, free names)`` of the model's section (no section: all
    states)."""
    sec = system.section
    if sec is None:
        return (lambda y: np.asarray(y, dtype=np.float64).copy()), tuple(system.states)
    if isinstance(sec, GuardSection):
        return (lambda y: np.asarray(sec.project(y), dtype=np.float64)), tuple(sec.free)
    idx = sec.free_indices(system.n_states)
    return (lambda y: np.asarray(y, dtype=np.float64)[idx].copy()), tuple(
        system.states[i] for i in idx)


class Trace:
    """Collects the rows of each kernel call (see the module docstring)."""

    def __init__(self, system: HybridSystem):
        self.system = system
        self.parts: list[tuple] = []
        self.events: list[tuple[float, int]] = []

    def add(self, out: tuple, t_start: float, values: dict, frame) -> None:
        """One kernel call's ``simulate_arrays`` result ``out``, its step starting at
        absolute time ``t_start``, run with ``values`` in the course frame ``frame``."""
        t, y, ev_t, ev_k, ev_pre, ev_post, status, t_stop, y_stop = out
        times, rows, kind = merged_rows(t, y, ev_t, ev_pre, ev_post, t_stop, y_stop)
        self.parts.append((times + t_start, rows, kind, dict(values), frame))
        self.events += [(float(te) + t_start, int(ke)) for te, ke in zip(ev_t, ev_k,
                                                                         strict=True)]

    def dataset(self, values: dict, status: str, t_stop: float):
        """The ``xarray.Dataset`` over ``time`` (states, outputs, ``is_event``, the hip's
        world ``x_world``/``y_world`` and the frame ``frame_x``/``frame_y``/
        ``frame_slope`` where the body has them, ``step``: the kernel call's index)."""
        import xarray as xr

        sys_ = self.system
        times = np.concatenate([p[0] for p in self.parts])
        rows = np.concatenate([p[1] for p in self.parts], axis=0)
        kind = np.concatenate([p[2] for p in self.parts])
        data = {s: ("time", rows[:, i], {"units": sys_.state_units.get(s, "1")})
                for i, s in enumerate(sys_.states)}
        for name, fn in sys_.outputs.items():
            data[name] = ("time", np.concatenate(
                [np.asarray(fn(p[1], p[3]), dtype=np.float64) for p in self.parts]))
        data["is_event"] = ("time", (kind == 1) | (kind == 2))
        data["call"] = ("time", np.concatenate([np.full(len(p[0]), i)
                                                for i, p in enumerate(self.parts)]))
        hips = [sys_.course_hip(p[4], p[1], p[3]) if hasattr(sys_, "course_hip") else None
                for p in self.parts]
        if all(h is not None for h in hips):
            data["x_world"] = ("time", np.concatenate([h[0] for h in hips]), {"units": "m"})
            data["y_world"] = ("time", np.concatenate([h[1] for h in hips]), {"units": "m"})
            fr = [(p[4].ox, p[4].oy, p[4].slope) if p[4] is not None
                  else (0.0, 0.0, p[3].get("slope", 0.0)) for p in self.parts]
            for j, name in enumerate(("frame_x", "frame_y", "frame_slope")):
                data[name] = ("time", np.concatenate([np.full(len(p[0]), f[j])
                                                      for p, f in zip(self.parts, fr,
                                                                      strict=True)]))
        data["event_time"] = ("event", np.array([e[0] for e in self.events]), {"units": "s"})
        data["event_guard"] = ("event", np.array(
            [sys_.guards[e[1]].name if e[1] >= 0 else "section" for e in self.events],
            dtype=object).astype(str))
        attrs = {"model": sys_.name, "n_events": len(self.events), "status": status,
                 "t_stop": float(t_stop)}
        for k_, v in values.items():
            attrs[f"param:{k_}"] = v
        return xr.Dataset(data, coords={"time": ("time", times, {"units": "s"})}, attrs=attrs)


class Records:
    """Per-crossing rows of :attr:`Course.steps`."""

    def __init__(self, free):
        self.free = tuple(free)
        self.t, self.z, self.xw, self.yw, self.slope = [], [], [], [], []
        self.status, self.pushed, self.switched, self.params = [], [], [], []

    def row(self, run, k, t, z, y, status, pushed, switched) -> None:
        xw, yw = run.position(y)
        self.t.append(float(t))
        self.z.append(np.asarray(z, dtype=np.float64))
        self.xw.append(float(xw))
        self.yw.append(float(yw))
        self.slope.append(float(run.values.get("slope", math.nan)))
        self.status.append(status)
        self.pushed.append(bool(pushed))
        self.switched.append(bool(switched))
        self.params.append(dict(run.values))

    def dataset(self, system, run, failure, n_steps):
        import xarray as xr

        Z = np.array(self.z)
        data = {"t": ("step", np.array(self.t), {"units": "s"})}
        for i, name in enumerate(self.free):
            data[name] = ("step", Z[:, i], {"units": system.state_units.get(name, "1")})
        data["x_world"] = ("step", np.array(self.xw), {"units": "m"})
        data["y_world"] = ("step", np.array(self.yw), {"units": "m"})
        data["slope"] = ("step", np.array(self.slope), {"units": "rad"})
        data["status"] = ("step", np.array(self.status, dtype=object).astype(str))
        data["pushed"] = ("step", np.array(self.pushed))
        data["switched"] = ("step", np.array(self.switched))
        for name in sorted(run.changed - {"slope"}):
            data[name] = ("step", np.array([p[name] for p in self.params]),
                          {"units": system.param(name).unit})
        attrs = {"model": system.name, "n_steps": int(n_steps), "failure": failure or ""}
        return xr.Dataset(data, coords={"step": np.arange(len(self.t))}, attrs=attrs)
