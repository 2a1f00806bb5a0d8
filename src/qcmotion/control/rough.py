"""A walker on random rough terrain as a stochastic step map (for the mean first-passage
time of :mod:`qcmotion.control.metastability` and :mod:`qcmotion.control.mfpt_chain`).

*Per-step slope noise*: every step is walked on ground of its own slope, drawn from
``N(mean, sigma)`` (rad, > 0 downhill, clipped to +-1.5 rad as
:meth:`~qcmotion.bodies.terrain.Terrain.rough` clips), independently from step to step.
The slope of a step is the parameter ``slope`` of that step's kernel call, as the course
driver (:func:`qcmotion.core.course.run_course`) sets it from the segment under the stance
foot; the section state after heel strike (slope frame) starts the next step. This is
``Terrain.rough`` with one segment per step and its vertices under the feet at heel strike;
the state stays Markov (the post-step section state is all the walker carries), which is
what makes the mean first-passage time well defined (Byl & Tedrake 2009).

Every failure of a step (``fell``, ``hip-on-ground``, ``tension``, ``no-liftoff``, a
singular system) and a step longer than ``t_max`` seconds is a *fall*: the absorbing state.

With a controller (``Controller``: a callable on a ``CourseState`` returning parameter
overrides, e.g. :class:`~qcmotion.control.controller.QualitativeController`), the chain's
state is the section state followed by the current values of the ``control`` parameters:
at every crossing the step's slope is drawn first (the controller sees the slope of the
ground under its stance foot as ``params["slope"]``, as on a course), the controller picks
the parameters, then the step is walked. The controller must decide from the
``CourseState`` alone (``step`` is 0 and ``t`` 0: a Markov step map has no clock).

Example:
    >>> from qcmotion.core.system import InputError
    >>> try:
    ...     rough_step_map(object(), sigma=-1.0)
    ... except InputError as e:
    ...     print(e)
    sigma = -1.0 must be in [0, 1.5] (rad)
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from types import SimpleNamespace
from typing import Any

import numpy as np

from qcmotion.control.metastability import StepMap
from qcmotion.core.simulate import Solver, batch_step_map
from qcmotion.core.system import InputError

__all__ = ["rough_step_map", "T_MAX", "SLOPE_CLIP"]

#: A step that takes longer than this (s) counts as a fall (the walker stopped).
T_MAX = 5.0
#: Slopes are clipped to +- this (rad), as ``Terrain.rough`` does.
SLOPE_CLIP = 1.5


def _check(sigma: float, mean: float, t_max: float) -> None:
    if not (isinstance(sigma, float | int) and 0.0 <= sigma <= SLOPE_CLIP):
        raise InputError(f"sigma = {sigma!r} must be in [0, {SLOPE_CLIP}] (rad)")
    if not (isinstance(mean, float | int) and abs(mean) < SLOPE_CLIP):
        raise InputError(f"mean = {mean!r} must be in (-{SLOPE_CLIP}, {SLOPE_CLIP}) (rad)")
    if not (isinstance(t_max, float | int) and 0.0 < t_max < math.inf):
        raise InputError(f"t_max = {t_max!r} must be in (0, inf) (s)")


def _crossing(z: np.ndarray, y: np.ndarray, params: dict[str, float]) -> Any:
    """What a course controller sees at a crossing (the ``CourseState`` fields)."""
    try:
        from qcmotion.core.course import CourseState
    except ImportError:  # the course driver is not there: the same fields
        return SimpleNamespace(step=0, t=0.0, z=z, y=y, params=params, x_world=0.0)
    return CourseState(step=0, t=0.0, z=z, y=y, params=params, x_world=0.0)


def rough_step_map(system, params: Mapping[str, float] | None = None, *, sigma: float,
                   mean: float = 0.0,
                   controller: Callable[[Any], Mapping[str, float] | None] | None = None,
                   control: Sequence[str] = (), solver: Solver = Solver(),
                   t_max: float = T_MAX) -> StepMap:
    """The stochastic step map of ``system`` on per-step random slopes (module docstring).

    Arguments:
        system: a model with a Poincaré section and a ``slope`` parameter (a walker).
        params: parameter overrides (the fixed set; with a controller, the start values of
            the other parameters).
        sigma: standard deviation of the slopes (rad), in ``[0, 1.5]``.
        mean: mean slope (rad).
        controller: a course controller, or None for the fixed set.
        control: the parameters the controller sets (their current values follow the
            section coordinates in the state); required with a controller.
        solver: integrator settings.
        t_max: longest step (s); a longer one is a fall.

    Returns:
        ``step(Z, rng) -> (Z_next, fell)`` over rows of section coordinates (then the
        control values); the rows are walked in parallel on all cores.

    Raises:
        InputError: an argument out of range, a model without section or ``slope``, a
            controller without ``control`` names or a name that is no parameter.
    """
    _check(sigma, mean, t_max)
    sec = getattr(system, "section", None)
    names = tuple(getattr(system, "param_names", ()))
    if sec is None or "slope" not in names:
        raise InputError(f"model '{getattr(system, 'name', system)}' needs a Poincaré section "
                         "and a 'slope' parameter for rough terrain")
    control = tuple(control)
    if controller is not None and not control:
        raise InputError("control: name the parameters the controller sets")
    for n in control:
        if n not in names:
            raise InputError(f"control: '{n}' is no parameter of model '{system.name}'")
    p0 = system.param_vector(dict(params or {}))
    i_slope = names.index("slope")
    i_ctl = [names.index(n) for n in control]
    d = len(sec.free)

    def step(Z: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        Z = np.atleast_2d(np.asarray(Z, dtype=np.float64))
        N = Z.shape[0]
        P = np.repeat(p0[None, :], N, axis=0)
        P[:, i_slope] = np.clip(rng.normal(mean, sigma, N), -SLOPE_CLIP, SLOPE_CLIP)
        if i_ctl:
            P[:, i_ctl] = Z[:, d:]
        Y0 = np.array([sec.lift(z[:d], p) for z, p in zip(Z, P, strict=True)])
        if controller is not None:
            for k in range(N):
                new = controller(_crossing(Z[k, :d].copy(), Y0[k].copy(),
                                           dict(zip(names, P[k].tolist(), strict=True))))
                for n, v in (new or {}).items():
                    P[k, names.index(n)] = float(v)
        Y, _, S, _ = batch_step_map(system, Y0, P, n=1, section=sec, solver=solver,
                                    t_max=float(t_max))
        ok = (S == 0) & np.all(np.isfinite(Y), axis=1)
        Zn = np.zeros_like(Z)
        if ok.any():
            Zn[ok, :d] = np.array([sec.project(y) for y in Y[ok]])
        Zn[:, d:] = P[:, i_ctl]
        return Zn, ~ok

    return step
