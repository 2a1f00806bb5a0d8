"""What a repertoire computes: its parameter grid and settings, as one frozen value.

A :class:`RepertoireSpec` determines a repertoire's numbers. Its JSON (with the model's
digest and the qcmotion version) is stored in the Zarr attributes, so a resumed build can
tell whether a partial store belongs to the same repertoire. Parameter sets are the points
of the full grid in C order (the last grid name varies fastest); neighbours differ by one
grid step in one name.

Example:
    >>> s = RepertoireSpec(grid=(("osc.tonic", (0.5, 1.0)), ("slope", (0.0, 0.01, 0.02))))
    >>> s.n_sets, s.shape, s.params(4)
    (6, (2, 3), {'osc.tonic': 1.0, 'slope': 0.01})
    >>> s.neighbours(4)
    [1, 3, 5]
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np

from qcmotion.core.system import GuardSection, HybridSystem, InputError

__all__ = ["RepertoireSpec", "parse_grid_item", "MAX_SETS", "MAX_BASIN_N", "FORMAT"]

#: Version of the repertoire computation: bumped whenever a code change alters the
#: numbers, so cached and partial stores of an older build are not reused.
FORMAT = 2

#: Most parameter sets of one repertoire.
MAX_SETS = 4096
#: Largest ``basin_n`` (basin samples per set = basin_n**2).
MAX_BASIN_N = 256


def _check(name: str, ok: bool, allowed: str, value) -> None:
    if not ok:
        raise InputError(f"{name} = {value} must be {allowed}")


@dataclass(frozen=True)
class RepertoireSpec:
    """Everything that determines a repertoire (plan9.md §2; see :mod:`qcmotion.control`).

    Arguments:
        grid: ``(parameter name, values)`` pairs; the sets are the full grid.
        environment: grid names the controller does not choose (terrain slope); names
            not on the grid are ignored.
        basin_coords: the two section coordinates gridded in the basin samples.
        basin_n: basin samples per set = ``basin_n ** 2``.
        basin_box: ``((lo, hi), (lo, hi))`` of the two basin coordinates (None: around
            all sets' attractors, see :func:`qcmotion.control.sampling.basin_box`).
        seed: seed of every random draw (starts, basin samples).
        max_attractors: attractors kept per set (stable ones first).
        max_steps: step cap of the direct method (label -1 when not arrived by then).
        tol: "arrived" distance of the direct method, in standardized coordinates.
        basin_rtol: relative tolerance of the integrator for the basin labels
            (``atol = rtol / 100``); attractors use the default solver.
        n_starts: start states per set for the attractor search (the model's section
            point and seeded perturbations of it).
        match_tol: largest relative state distance (``max |dz| / (1 + |z|)``) at which
            attractors of neighbouring sets are the same gait.
    """

    grid: tuple[tuple[str, tuple[float, ...]], ...]
    environment: tuple[str, ...] = ("slope",)
    basin_coords: tuple[str, str] = ("dphi_stance", "dphi_swing")
    basin_n: int = 64
    basin_box: tuple[tuple[float, float], tuple[float, float]] | None = None
    seed: int = 0
    max_attractors: int = 3
    max_steps: int = 40
    tol: float = 0.05
    basin_rtol: float = 1e-7
    n_starts: int = 4
    match_tol: float = 0.3

    # ------------------------------------------------------------------ grid
    @property
    def names(self) -> tuple[str, ...]:
        """Grid parameter names."""
        return tuple(n for n, _ in self.grid)

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(len(v) for _, v in self.grid)

    @property
    def n_sets(self) -> int:
        return math.prod(self.shape)

    @property
    def env(self) -> tuple[str, ...]:
        """The environment names that are on the grid."""
        return tuple(n for n in self.names if n in self.environment)

    @property
    def control(self) -> tuple[str, ...]:
        """Grid names the controller chooses."""
        return tuple(n for n in self.names if n not in self.environment)

    def params(self, i: int) -> dict[str, float]:
        """Grid values of set ``i``."""
        idx = np.unravel_index(i, self.shape)
        return {n: float(v[k]) for (n, v), k in zip(self.grid, idx, strict=True)}

    def neighbours(self, i: int) -> list[int]:
        """Sets one grid step away from set ``i`` (sorted)."""
        idx = np.unravel_index(i, self.shape)
        out = []
        for d, n in enumerate(self.shape):
            for s in (-1, 1):
                k = list(idx)
                k[d] += s
                if 0 <= k[d] < n:
                    out.append(int(np.ravel_multi_index(k, self.shape)))
        return sorted(out)

    @property
    def n_samples(self) -> int:
        return self.basin_n ** 2

    # ------------------------------------------------------------------ checks
    def validate(self, system: HybridSystem) -> RepertoireSpec:
        """Check every field against the model; returns ``self``.

        Raises:
            InputError: naming the field and its allowed range.
        """
        sec = system.section
        if not isinstance(sec, GuardSection):
            raise InputError(f"model '{system.name}' has no step section; a repertoire "
                             "needs a walker (e.g. walker-cpg)")
        _check("grid", 1 <= len(self.grid) <= 4, "1 to 4 parameters", len(self.grid))
        names = self.names
        if len(set(names)) != len(names):
            raise InputError(f"grid: a parameter appears twice in {', '.join(names)}")
        for name, vals in self.grid:
            par = system.param(name)
            _check(f"grid '{name}'", len(vals) >= 1 and bool(np.all(np.diff(vals) > 0)),
                   "one or more strictly increasing values", list(vals))
            for v in vals:
                par.validate(v)
        _check("grid", self.n_sets <= MAX_SETS, f"at most {MAX_SETS} sets", self.n_sets)
        for name in self.environment:
            system.param(name)
        c = self.basin_coords
        _check("basin_coords", len(c) == 2 and c[0] != c[1] and set(c) <= set(sec.free),
               f"two different section coordinates of {', '.join(sec.free)}", list(c))
        _check("basin_n", isinstance(self.basin_n, int) and 2 <= self.basin_n <= MAX_BASIN_N,
               f"an integer in [2, {MAX_BASIN_N}]", self.basin_n)
        if self.basin_box is not None:
            ok = len(self.basin_box) == 2 and all(
                len(b) == 2 and np.all(np.isfinite(b)) and b[0] < b[1] for b in self.basin_box)
            _check("basin_box", bool(ok), "two finite (lo, hi) pairs with lo < hi",
                   self.basin_box)
        _check("seed", isinstance(self.seed, int) and self.seed >= 0, "an integer >= 0",
               self.seed)
        _check("max_attractors", isinstance(self.max_attractors, int)
               and 1 <= self.max_attractors <= 8, "an integer in [1, 8]", self.max_attractors)
        _check("max_steps", isinstance(self.max_steps, int) and 1 <= self.max_steps <= 10_000,
               "an integer in [1, 10000]", self.max_steps)
        _check("tol", 0 < self.tol <= 1, "in (0, 1]", self.tol)
        _check("basin_rtol", 1e-12 <= self.basin_rtol <= 1e-4, "in [1e-12, 1e-4]",
               self.basin_rtol)
        _check("n_starts", isinstance(self.n_starts, int) and 1 <= self.n_starts <= 64,
               "an integer in [1, 64]", self.n_starts)
        _check("match_tol", 0 < self.match_tol <= 10, "in (0, 10]", self.match_tol)
        return self

    # ------------------------------------------------------------------ identity
    def to_json(self) -> str:
        """The spec as canonical JSON (stored in the Zarr attributes)."""
        return json.dumps(asdict(self), sort_keys=True)

    @classmethod
    def from_json(cls, text: str) -> RepertoireSpec:
        d = json.loads(text)
        d["grid"] = tuple((n, tuple(v)) for n, v in d["grid"])
        d["environment"] = tuple(d["environment"])
        d["basin_coords"] = tuple(d["basin_coords"])
        if d["basin_box"] is not None:
            d["basin_box"] = tuple(tuple(b) for b in d["basin_box"])
        return cls(**d)

    def key(self, model_digest: str, version: str) -> str:
        """What identifies a build: spec, model digest, qcmotion version, :data:`FORMAT`."""
        return f"{self.to_json()}|{model_digest}|{version}|format {FORMAT}"

    def digest(self, model_digest: str, version: str) -> str:
        """Hash of :meth:`key` (the cache file name)."""
        return hashlib.sha256(self.key(model_digest, version).encode()).hexdigest()[:16]


def parse_grid_item(text: str, system: HybridSystem) -> tuple[str, tuple[float, ...]]:
    """Parse ``NAME=lo:hi:n`` (n evenly spaced values, inclusive) or ``NAME=v1,v2,...``.

    Example:
        >>> from qcmotion.models import get_model
        >>> parse_grid_item("slope=0:0.02:3", get_model("walker-cpg"))
        ('slope', (0.0, 0.01, 0.02))

    Raises:
        InputError: malformed text, unknown parameter, values out of its range.
    """
    name, eq, rest = text.partition("=")
    name = name.strip()
    if not eq or not name:
        raise InputError(f"--param '{text}' must be NAME=lo:hi:n or NAME=v1,v2,...")
    system.param(name)
    try:
        if ":" in rest:
            lo, hi, n = rest.split(":")
            n_i = int(n)
            if not 1 <= n_i <= MAX_SETS:
                raise ValueError
            vals: Sequence[float] = np.linspace(float(lo), float(hi), n_i)
        else:
            vals = [float(v) for v in rest.split(",")]
    except ValueError:
        raise InputError(f"--param '{text}' must be NAME=lo:hi:n (n an integer in [1, "
                         f"{MAX_SETS}]) or NAME=v1,v2,...") from None
    vals = tuple(float(v) for v in vals)
    if not all(math.isfinite(v) for v in vals):
        raise InputError(f"--param '{text}': values must be finite")
    if not np.all(np.diff(vals) > 0):
        raise InputError(f"--param '{text}': values must be strictly increasing")
    for v in vals:
        system.param(name).validate(v)
    return name, vals
