"""Ground as a polyline in the world frame (``--terrain``), and seeded rough terrain.

World frame: x horizontal (the walking direction is +x), y up. Segment ``i`` starts at
horizontal position ``xs[i]`` and has slope ``slopes[i]`` (rad, > 0 *downhill*, the
walker's ``slope`` convention: the ground falls by ``tan(slope)`` per metre of x) until
``xs[i + 1]``; the first segment extends to ``-inf``, the last to ``+inf``. Heights are
continuous and the ground passes through the world origin ``(0, 0)``.

How a walker walks on it (the stance foot rolls on the line of the segment it struck,
the swing foot's guard sees the segments ahead) is in ``docs/courses.md`` and
:mod:`qcmotion.core.course`.

Example:
    >>> t = Terrain.parse("0:0, 1:0.1")
    >>> round(float(t.height(2.0)), 4), t.slope_at(0.5), t.slope_at(1.5)
    (-0.1003, 0.0, 0.1)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from qcmotion.core.system import InputError

__all__ = ["Terrain", "MAX_SLOPE_TEXT"]

MAX_SLOPE_TEXT = "(-pi/2, pi/2) rad"


def _bad(field: str, why: str) -> InputError:
    return InputError(f"terrain {field}: {why}")


@dataclass(frozen=True)
class Terrain:
    """Ground polyline in the WORLD frame (module docstring).

    Arguments:
        xs: segment starts (horizontal x, m), strictly increasing; ``xs[0]`` only orders the
            first segment (it extends to ``-inf``).
        slopes: slope of each segment (rad, > 0 downhill), ``|slope| < pi/2``.
    """

    xs: tuple[float, ...]
    slopes: tuple[float, ...]

    def __post_init__(self) -> None:
        xs = tuple(float(v) for v in self.xs)
        sl = tuple(float(v) for v in self.slopes)
        if len(xs) == 0 or len(xs) != len(sl):
            raise _bad("xs/slopes", f"need one slope per segment start (>= 1), got "
                       f"{len(xs)} starts and {len(sl)} slopes")
        for i, v in enumerate(xs):
            if not math.isfinite(v):
                raise _bad(f"x[{i}]", f"{v} must be a finite number (m)")
            if i and not v > xs[i - 1]:
                raise _bad(f"x[{i}]", f"{v:g} must be > x[{i - 1}] = {xs[i - 1]:g} "
                           "(segment starts strictly increasing in x)")
        for i, s in enumerate(sl):
            if not (math.isfinite(s) and abs(s) < math.pi / 2):
                raise _bad(f"slope[{i}]", f"{s} must be in {MAX_SLOPE_TEXT}")
        object.__setattr__(self, "xs", xs)
        object.__setattr__(self, "slopes", sl)

    # ------------------------------------------------------------------ builders
    @classmethod
    def flat(cls, slope: float = 0.0) -> Terrain:
        """One infinite segment of slope ``slope`` (a plane).

        Example:
            >>> Terrain.flat(0.05).n_vertices
            0
        """
        return cls((0.0,), (float(slope),))

    @classmethod
    def parse(cls, text: str) -> Terrain:
        """``"X:SLOPE,X:SLOPE,..."``: from horizontal ``X`` (m) on, slope ``SLOPE`` (rad).

        Raises:
            InputError: malformed pair, x not increasing, ``|slope| >= pi/2``.

        Example:
            >>> Terrain.parse("0:0.05").slopes
            (0.05,)
        """
        if not isinstance(text, str) or not text.strip():
            raise _bad("string", "empty; expected 'X:SLOPE,X:SLOPE,...' (m, rad)")
        xs, sl = [], []
        for i, item in enumerate(text.split(",")):
            parts = item.split(":")
            try:
                if len(parts) != 2:
                    raise ValueError
                x, s = float(parts[0]), float(parts[1])
            except ValueError:
                raise _bad(f"item {i + 1} {item.strip()!r}", "expected 'X:SLOPE' with two "
                           "numbers (x in m, slope in rad, > 0 downhill)") from None
            xs.append(x)
            sl.append(s)
        return cls(tuple(xs), tuple(sl))

    @classmethod
    def rough(cls, seed: int, length: float, segment: float, sigma: float,
              mean: float = 0.0, start: float = 1.0) -> Terrain:
        """Flat (slope ``mean``) until ``start``, then one slope per ``segment`` metres,
        drawn from ``N(mean, sigma)`` (seeded), up to ``start + length``; flat after.

        Arguments:
            seed: random seed.
            length: rough stretch (m, > 0).
            segment: segment length in x (m, > 0).
            sigma: standard deviation of the slopes (rad, >= 0).
            mean: mean slope (rad).
            start: x where the rough stretch begins (m).

        Example:
            >>> Terrain.rough(1, 2.0, 0.5, 0.02).n_vertices
            5
        """
        for name, v, ok in (("length", length, length > 0), ("segment", segment, segment > 0),
                            ("sigma", sigma, sigma >= 0)):
            if not (math.isfinite(v) and ok):
                raise _bad(f"rough {name}", f"{v} must be {'>= 0' if name == 'sigma' else '> 0'}")
        n = int(math.ceil(length / segment - 1e-9))
        if n > 1_000_000:
            raise _bad("rough length/segment", f"{n} segments; allowed at most 1e6")
        rng = np.random.default_rng(seed)
        draws = np.clip(rng.normal(mean, sigma, n), -1.5, 1.5)
        xs = [start - 1.0] + [start + i * segment for i in range(n)] + [start + n * segment]
        return cls(tuple(xs), (float(mean), *map(float, draws), float(mean)))

    # ------------------------------------------------------------------ queries
    @property
    def n_vertices(self) -> int:
        """Number of vertices (slope changes) between segments."""
        return len(self.xs) - 1

    def segment_index(self, x: float) -> int:
        """Index of the segment containing horizontal ``x`` (a vertex belongs to the
        segment that starts there)."""
        return max(0, int(np.searchsorted(self.xs, float(x), side="right")) - 1)

    def slope_at(self, x: float) -> float:
        """Slope (rad, > 0 downhill) of the segment under horizontal ``x``."""
        return self.slopes[self.segment_index(x)]

    def vertex_heights(self) -> np.ndarray:
        """Ground height at each segment start ``xs[i]`` (the ground passes (0, 0))."""
        xs = np.asarray(self.xs)
        tan = -np.tan(np.asarray(self.slopes))
        h = np.zeros(len(xs))
        for i in range(1, len(xs)):
            h[i] = h[i - 1] + tan[i - 1] * (xs[i] - xs[i - 1])
        i0 = self.segment_index(0.0)
        return h - (h[i0] + tan[i0] * (0.0 - xs[i0]))

    def height(self, x):
        """Ground height (m) at horizontal ``x`` (float or array)."""
        xa = np.asarray(x, dtype=np.float64)
        hv = self.vertex_heights()
        i = np.clip(np.searchsorted(self.xs, xa, side="right") - 1, 0, len(self.xs) - 1)
        out = hv[i] - np.tan(np.asarray(self.slopes))[i] * (xa - np.asarray(self.xs)[i])
        return float(out) if np.ndim(out) == 0 else out

    def describe(self) -> str:
        """The ``--terrain`` string of this terrain."""
        return ",".join(f"{x:g}:{s:g}" for x, s in zip(self.xs, self.slopes, strict=True))


@dataclass(frozen=True)
class CourseFrame:
    """The frame of the segment under a walker's stance foot during one step.

    Arguments:
        ox, oy: its origin in the world (a point of the segment's line, m).
        slope: the segment's slope (rad, > 0 downhill).
        segment: the segment's index in :attr:`Terrain.slopes`.
    """

    ox: float
    oy: float
    slope: float
    segment: int

    def to_world(self, x, y):
        """World coordinates of frame coordinates (x along the line, y along its normal)."""
        c, s = math.cos(self.slope), math.sin(self.slope)
        return self.ox + c * np.asarray(x) + s * np.asarray(y), \
            self.oy - s * np.asarray(x) + c * np.asarray(y)
