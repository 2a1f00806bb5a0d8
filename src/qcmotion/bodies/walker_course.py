"""The walker on a course: terrain frames, kernel terrain parameters, pushes, world positions.

The course driver (:mod:`qcmotion.core.course`) calls these through the body hooks of
:class:`qcmotion.bodies.walker.WalkerSystem`. A step runs in the frame of the segment
under the stance foot (:class:`~qcmotion.bodies.terrain.CourseFrame`); the kernel gets the
terrain around it as the parameters ``slope`` and ``terrain.x0`` ... ``terrain.d3``
(:func:`frame_params`); after a heel strike on another segment the kernel has re-expressed
the state in that segment's frame (origin at its start vertex) and :func:`advance` finds
which one from the positions before and after the impact. See docs/courses.md.

Example:
    >>> from qcmotion.bodies.terrain import Terrain
    >>> t = Terrain.parse("0:0,1:0.1")
    >>> f = start_frame(t)
    >>> p = frame_params(t, f)
    >>> p["slope"], p["terrain.x1"], p["terrain.d1"]
    (0.0, 1.0, 0.1)
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from qcmotion.bodies import walker_geometry as geo
from qcmotion.bodies.terrain import CourseFrame, Terrain
from qcmotion.bodies.walker_source import TERRAIN_PARAMS

__all__ = ["start_frame", "frame_params", "advance", "contact_world", "hip_world",
           "push_impulse", "FAR"]

#: Distance (m) of an absent vertex (its slope change is 0, so it is skipped anyway).
FAR = 100.0


def start_frame(terrain: Terrain) -> CourseFrame:
    """The frame of the start state: the segment at world x = 0, origin (0, 0)."""
    i = terrain.segment_index(0.0)
    return CourseFrame(0.0, 0.0, terrain.slopes[i], i)


def frame_params(terrain: Terrain, f: CourseFrame) -> dict[str, float]:
    """``slope`` and the terrain parameters of the kernel for frame ``f``."""
    xs, g, i = terrain.xs, terrain.slopes, f.segment
    out = {"slope": g[i]}
    if i >= 1:
        out["terrain.x0"] = (xs[i] - f.ox) / math.cos(g[i])
        out["terrain.d0"] = g[i] - g[i - 1]
    else:
        out["terrain.x0"], out["terrain.d0"] = -FAR, 0.0
    s, x_prev = 0.0, f.ox
    for j in (1, 2, 3):
        k = i + j
        if k < len(xs):
            s += (xs[k] - x_prev) / math.cos(g[k - 1])
            x_prev = xs[k]
            out[f"terrain.x{j}"], out[f"terrain.d{j}"] = s, g[k] - g[k - 1]
        else:
            s += FAR
            out[f"terrain.x{j}"], out[f"terrain.d{j}"] = s, 0.0
    return out


def _candidates(values: Mapping[str, float]) -> list[tuple[int, float, float, float]]:
    """``(index, A, Vx, Vy)`` of every line the kernel's ``_terrain`` can select."""
    x = [values[n] for n in TERRAIN_PARAMS]
    out = [(0, 0.0, 0.0, 0.0)]
    if x[1] != 0.0:
        out.append((-1, -x[1], x[0], 0.0))
    a = vx = vy = s_prev = 0.0
    for j in (1, 2, 3):
        s, d = x[2 * j], x[2 * j + 1]
        vx += (s - s_prev) * math.cos(a)
        vy -= (s - s_prev) * math.sin(a)
        s_prev = s
        if d != 0.0:
            a += d
            out.append((j, a, vx, vy))
    return out


def _hip(y: np.ndarray, values: Mapping[str, float]) -> np.ndarray:
    rows = np.asarray(y, dtype=np.float64)[None, :]
    return np.array([geo.hip_x(rows, values)[0], geo.hip_y(rows, values)[0]])


def advance(terrain: Terrain, f: CourseFrame, values: Mapping[str, float],
            y_pre: np.ndarray, y_post: np.ndarray) -> CourseFrame:
    """The frame after a heel strike: the candidate line whose frame puts the hip of
    ``y_post`` where it was in ``y_pre`` (positions are continuous through the impact).

    Arguments:
        terrain: the ground.
        f: the frame of the step (``values``: the parameters it ran with).
        y_pre, y_post: the states just before (frame ``f``) and after the heel strike.
    """
    hip_pre = _hip(y_pre, values)
    hip_post = _hip(y_post, values)
    best, err = None, math.inf
    for j, a, vx, vy in _candidates(values):
        ca, sa = math.cos(a), math.sin(a)
        x = vx + ca * hip_post[0] + sa * hip_post[1]
        y = vy - sa * hip_post[0] + ca * hip_post[1]
        e = math.hypot(x - hip_pre[0], y - hip_pre[1])
        if e < err:
            best, err = (j, vx, vy), e
    j, vx, vy = best
    if j == 0:
        return f
    ox, oy = f.to_world(vx, vy)
    seg = f.segment + j
    return CourseFrame(float(ox), float(oy), terrain.slopes[seg], seg)


def contact_world(f: CourseFrame, y: np.ndarray, values: Mapping[str, float]):
    """World position of the stance contact point of state ``y`` in frame ``f``."""
    c = float(geo.stance_contact_x(np.asarray(y, dtype=np.float64)[None, :], values)[0])
    x, yy = f.to_world(c, 0.0)
    return float(x), float(yy)


def hip_world(f: CourseFrame, rows: np.ndarray, values: Mapping[str, float]):
    """World positions ``(x, y)`` of the hip for state rows in frame ``f``."""
    rows = np.atleast_2d(np.asarray(rows, dtype=np.float64))
    return f.to_world(geo.hip_x(rows, values), geo.hip_y(rows, values))


def push_impulse(slope: float, px: float, py: float) -> np.ndarray:
    """A world-frame impulse ``(px, py)`` in the stance frame of slope ``slope``."""
    c, s = math.cos(slope), math.sin(slope)
    return np.array([c * px - s * py, s * px + c * py], dtype=np.float64)


class WalkerCourse:
    """The course hooks of :class:`~qcmotion.bodies.body.BodySystem`, for the walker
    (a mixin of :class:`qcmotion.bodies.walker.WalkerSystem`)."""

    def apply_push(self, y: np.ndarray, p: np.ndarray, px: float,
                   py: float) -> tuple[np.ndarray, dict]:
        """Impulse ``(px, py)`` (N s, world frame) on the hip through the constrained
        impulse equations of the stance contact (``walker_push`` of the kernel).

        Arguments:
            y: full state (in the stance frame of slope ``p``'s ``slope``).
            p: parameter vector.
            px, py: horizontal (+ walking direction) and vertical (+ up) impulse.

        Returns:
            ``(y_new, info)``: ``info`` has ``dqd`` (the change of the full-coordinate
            rates ``[x_h, y_h, phi1, phi2]``, stance frame), ``ground_impulse`` (the
            ground's impulse on the stance foot, world frame, N s) and ``failure``
            (``"push-lift"`` when that impulse would have to pull, else None).
        """
        from qcmotion.core.codegen import load_kernels

        y = np.asarray(y, dtype=np.float64)
        if px == 0.0 and py == 0.0:
            return y.copy(), {"dqd": np.zeros(4), "ground_impulse": (0.0, 0.0),
                              "failure": None}
        slope = float(p[self.param_names.index("slope")])
        y_new, imp = np.empty_like(y), np.empty(6)
        code = load_kernels(self).walker_push(y, np.ascontiguousarray(p, dtype=np.float64),
                                              push_impulse(slope, px, py), y_new, imp)
        if code != 0:
            return y.copy(), {"dqd": np.full(4, np.nan), "ground_impulse": (np.nan, np.nan),
                              "failure": self.failures.get(int(code), str(code))}
        c, s = math.cos(slope), math.sin(slope)
        gx, gy = c * imp[4] + s * imp[5], -s * imp[4] + c * imp[5]
        return y_new, {"dqd": imp[:4].copy(), "ground_impulse": (float(gx), float(gy)),
                       "failure": "push-lift" if imp[5] < 0.0 else None}

    def course_frame(self, terrain: Terrain) -> CourseFrame:
        """The stance frame of the start state on ``terrain``."""
        return start_frame(terrain)

    def course_params(self, terrain: Terrain, frame: CourseFrame) -> dict[str, float]:
        """Kernel parameters (``slope``, ``terrain.*``) of a step in ``frame``."""
        return frame_params(terrain, frame)

    def course_advance(self, terrain: Terrain, frame: CourseFrame,
                       values: Mapping[str, float], y_pre: np.ndarray,
                       y_post: np.ndarray) -> CourseFrame:
        """The frame after a heel strike (:func:`advance`)."""
        return advance(terrain, frame, values, y_pre, y_post)

    def course_position(self, frame: CourseFrame | None, y: np.ndarray,
                        values: Mapping[str, float]) -> tuple[float, float]:
        """World position of the stance contact (frame None: the plane through (0, 0)
        of slope ``values['slope']``)."""
        return contact_world(frame or CourseFrame(0.0, 0.0, values["slope"], 0), y, values)

    def course_hip(self, frame: CourseFrame | None, rows: np.ndarray,
                   values: Mapping[str, float]):
        """World positions of the hip for state rows (see :meth:`course_position`)."""
        return hip_world(frame or CourseFrame(0.0, 0.0, values["slope"], 0), rows, values)
