"""What changes while a motion runs: pushes and parameter schedules (specs and parsing).

The driver that applies them is :mod:`qcmotion.core.course`; the walker's terrain is
:class:`qcmotion.bodies.terrain.Terrain`.

Example:
    >>> Push.parse("step=3,px=0.5")
    Push(px=0.5, py=0.0, step=3, t=None)
    >>> Schedule.parse(["t=2.5,osc.tonic=1.2"]).changes[0][:2]
    ('t', 2.5)
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType

from qcmotion.core.system import InputError

__all__ = ["Push", "Schedule"]


def _pairs(text: str, option: str) -> list[tuple[str, str]]:
    if not isinstance(text, str) or not text.strip():
        raise InputError(f"{option}: empty; expected 'step=K,NAME=V,...' or 't=T,NAME=V,...'")
    out = []
    for item in text.split(","):
        key, eq, val = item.partition("=")
        if not eq or not key.strip() or not val.strip():
            raise InputError(f"{option} {text!r}: item {item.strip()!r} is not NAME=VALUE")
        out.append((key.strip(), val.strip()))
    return out


def _number(option: str, text: str, key: str, val: str) -> float:
    try:
        v = float(val)
    except ValueError:
        v = math.nan
    if not math.isfinite(v):
        raise InputError(f"{option} {text!r}: {key} = {val!r} must be a finite number")
    return v


def _when(option: str, text: str, key: str, val: str) -> tuple[str, float]:
    """``("step", K)`` (K an int >= 0) or ``("t", T)`` (T >= 0 s)."""
    v = _number(option, text, key, val)
    if key == "step":
        if v != int(v) or v < 0:
            raise InputError(f"{option} {text!r}: step = {val} must be an integer >= 0 "
                             "(section crossings; 0 = the start state)")
        return "step", int(v)
    if v < 0:
        raise InputError(f"{option} {text!r}: t = {val} must be >= 0 s")
    return "t", v


@dataclass(frozen=True)
class Push:
    """An impulse on the hip (N s, world frame) at a section crossing or a time.

    Arguments:
        px: horizontal component (+ = the walking direction).
        py: vertical component (+ = up).
        step: the crossing (0 = the start state) after which it is applied, or
        t: the time (s) at which it is applied (exactly one of ``step`` and ``t``).
    """

    px: float
    py: float = 0.0
    step: int | None = None
    t: float | None = None

    def __post_init__(self) -> None:
        if (self.step is None) == (self.t is None):
            raise InputError("--push: give exactly one of step=K and t=T")
        for name, v in (("px", self.px), ("py", self.py)):
            if not math.isfinite(v):
                raise InputError(f"--push: {name} = {v} must be a finite number (N s)")
        if self.step is not None and (int(self.step) != self.step or self.step < 0):
            raise InputError(f"--push: step = {self.step} must be an integer >= 0")
        if self.t is not None and not (math.isfinite(self.t) and self.t >= 0):
            raise InputError(f"--push: t = {self.t} must be a finite time >= 0 s")

    @classmethod
    def parse(cls, text: str) -> Push:
        """``"step=K,px=P,py=P"`` or ``"t=T,px=P,py=P"`` (px, py default 0; N s).

        Raises:
            InputError: naming ``--push`` and the bad item.
        """
        opt = "--push"
        kv = _pairs(text, opt)
        when, px, py = None, 0.0, 0.0
        for key, val in kv:
            if key in ("step", "t"):
                if when is not None:
                    raise InputError(f"{opt} {text!r}: give one of step=K or t=T, once")
                when = _when(opt, text, key, val)
            elif key in ("px", "py"):
                v = _number(opt, text, key, val)
                px, py = (v, py) if key == "px" else (px, v)
            else:
                raise InputError(f"{opt} {text!r}: unknown key {key!r}; allowed step, t, "
                                 "px, py")
        if when is None:
            raise InputError(f"{opt} {text!r}: needs step=K (a crossing) or t=T (s)")
        if when[0] == "step":
            return cls(px, py, step=int(when[1]))
        return cls(px, py, t=float(when[1]))


@dataclass(frozen=True)
class Schedule:
    """Parameter changes at given section crossings or times.

    Arguments:
        changes: ``(kind, when, {name: value})`` with ``kind`` ``"step"`` (a crossing, 0 =
            the start) or ``"t"`` (s); each takes effect from then on.
    """

    changes: tuple[tuple[str, float, Mapping[str, float]], ...] = ()

    def __post_init__(self) -> None:
        out = []
        for kind, when, values in self.changes:
            if kind not in ("step", "t"):
                raise InputError(f"--schedule: kind {kind!r} must be 'step' or 't'")
            if not (math.isfinite(when) and when >= 0):
                raise InputError(f"--schedule: {kind} = {when} must be >= 0")
            out.append((kind, int(when) if kind == "step" else float(when),
                        MappingProxyType({str(k): float(v) for k, v in values.items()})))
        object.__setattr__(self, "changes", tuple(out))

    @classmethod
    def parse(cls, texts: Sequence[str]) -> Schedule:
        """Each text ``"step=K,NAME=V,..."`` or ``"t=T,NAME=V,..."``.

        Raises:
            InputError: naming ``--schedule`` and the bad item (parameter names are
            checked against the model by :func:`qcmotion.core.course.run_course`).
        """
        opt = "--schedule"
        changes = []
        for text in texts:
            kv = _pairs(text, opt)
            if kv[0][0] not in ("step", "t"):
                raise InputError(f"{opt} {text!r}: must start with step=K or t=T")
            kind, when = _when(opt, text, *kv[0])
            values = {}
            for key, val in kv[1:]:
                if key in ("step", "t"):
                    raise InputError(f"{opt} {text!r}: one step=K or t=T per --schedule")
                values[key] = _number(opt, text, key, val)
            if not values:
                raise InputError(f"{opt} {text!r}: needs at least one NAME=VALUE")
            changes.append((kind, when, values))
        return cls(tuple(changes))

    def names(self) -> set[str]:
        """Every parameter the schedule changes."""
        return {n for _, _, v in self.changes for n in v}
