"""Integrator: convergence order, event location, energy conservation, batching."""

import numpy as np
import pytest

from qcmotion.core.simulate import Solver, batch_flow_map, batch_step_map, simulate, step_map
from qcmotion.core.system import InputError
from qcmotion.models import get_model


def _final(model, y0, params, t_end, solver):
    ds = simulate(model, x0=y0, params=params, t_end=t_end, dt=t_end, solver=solver)
    return np.array([ds[s].values[-1] for s in model.states])


@pytest.mark.parametrize("method,order,h0", [("rk4", 4, 0.1), ("dp5", 5, 0.2)])
def test_convergence_order_on_harmonic_oscillator(method, order, h0):
    """x'' + x = 0 from (1, 0): x(t) = cos t. Halving a fixed step divides the error by
    2**order (DP5 made fixed-step by h_max = h and a loose tolerance)."""
    m = get_model("mass-spring")
    t_end = 5.0
    exact = np.array([np.cos(t_end), -np.sin(t_end)])
    errs = []
    for h in (h0, h0 / 2, h0 / 4):
        s = Solver(method=method, h=h, h_max=h, rtol=1e3, atol=1e3)
        errs.append(np.max(np.abs(_final(m, [1.0, 0.0], {}, t_end, s) - exact)))
    rates = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(np.abs(rates - order) < 0.35), (errs, rates)


def test_adaptive_error_follows_tolerance():
    m = get_model("mass-spring")
    exact = np.array([np.cos(20.0), -np.sin(20.0)])
    e1 = np.max(np.abs(_final(m, [1, 0], {}, 20.0, Solver(rtol=1e-6, atol=1e-8)) - exact))
    e2 = np.max(np.abs(_final(m, [1, 0], {}, 20.0, Solver(rtol=1e-10, atol=1e-12)) - exact))
    assert e2 < 1e-8 and e1 > 10 * e2


def test_ball_event_times_match_closed_form():
    """Drop from h: first impact at sqrt(2h/g), then flights of 2 e^k v0 / g."""
    m = get_model("ball")
    h, g, e = 1.3, 9.81, 0.8
    ds = simulate(m, x0={"x": h, "dx": 0.0}, params={"restitution": e}, t_end=4.0, dt=0.01)
    v0 = np.sqrt(2 * g * h)
    ref = [np.sqrt(2 * h / g)]
    for k in range(1, 8):
        ref.append(ref[-1] + 2 * v0 * e**k / g)
    got = ds.event_time.values[:8]
    assert len(got) == 8
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12)
    # the post-impact speed is -e times the pre-impact one at every event
    post = ds.dx.values[ds.is_event.values][1::2]
    pre = ds.dx.values[ds.is_event.values][0::2]
    np.testing.assert_allclose(post, -e * pre, rtol=1e-12)


def test_ball_comes_to_rest_with_status():
    """Zeno time of the bouncing ball dropped from rest: t_inf = t1 (1 + e) / (1 - e);
    the run stops at the first impact slower than vr, at most 2 vr e / (g (1 - e)) early
    (more cases in test_engine_trust.py)."""
    m = get_model("ball")
    e, vr, g = 0.8, 1e-3, 9.81
    ds = simulate(m, x0={"x": 1.0}, params={"restitution": e, "rest_speed": vr},
                  t_end=100.0, dt=0.1)
    assert ds.attrs["status"] == "at-rest"
    t1 = np.sqrt(2 / g)
    t_inf = t1 * (1 + e) / (1 - e)
    assert 0.0 <= t_inf - ds.attrs["t_stop"] <= 2 * vr * e / (g * (1 - e))


def test_energy_conserved_over_1000_periods():
    """Undamped mass–spring: E = (x'^2 + k x^2)/2 drifts < 1e-8 relative in 1000 periods."""
    m = get_model("mass-spring")
    k = 1.0
    t_end = 1000 * 2 * np.pi
    s = Solver(rtol=1e-13, atol=1e-15)
    y = _final(m, [1.0, 0.0], {"stiffness": k}, t_end, s)
    e0 = 0.5 * k
    e1 = 0.5 * (y[1] ** 2 + k * y[0] ** 2)
    assert abs(e1 - e0) / e0 < 1e-8


def test_grid_output_is_uniform_and_matches_analytic():
    m = get_model("mass-spring")
    ds = simulate(m, x0=[1.0, 0.0], t_end=3.0, dt=0.1, solver=Solver(rtol=1e-11, atol=1e-13))
    t = ds.time.values
    np.testing.assert_allclose(np.diff(t), 0.1, atol=1e-12)
    np.testing.assert_allclose(ds.x.values, np.cos(t), atol=1e-8)  # dense output accuracy


def test_hyperplane_step_map_returns_to_section():
    """Harmonic oscillator: the section dx = 0 (falling) is crossed once per period."""
    m = get_model("mass-spring")
    r = step_map(m, [0.7, 0.0], {"stiffness": 4.0})
    assert r.ok
    assert abs(r.time - np.pi) < 1e-9  # period 2 pi / sqrt(k)
    np.testing.assert_allclose(r.state, [0.7, 0.0], atol=1e-8)


def test_batched_maps_equal_single_maps_and_params_are_runtime():
    m = get_model("ball")
    Y0 = np.array([[0.0, v] for v in np.linspace(1.0, 4.0, 7)])
    P = np.array([m.param_vector({"restitution": e}) for e in np.linspace(0.3, 0.9, 7)])
    Y, T, S, _ = batch_step_map(m, Y0, P)
    assert np.all(S == 0)
    for i in range(7):
        r = step_map(m, Y0[i], P[i])
        np.testing.assert_array_equal(r.state, Y[i])
        # flight time 2 v / g, then dx -> -e dx
        assert abs(T[i] - 2 * Y0[i, 1] / 9.81) < 1e-12
        assert abs(Y[i, 1] - P[i, 1] * Y0[i, 1]) < 1e-12


def test_time_tau_map_of_pendulum_agrees_with_simulate():
    m = get_model("pendulum")
    Y0 = np.array([[0.1 * i, 0.0] for i in range(1, 6)])
    Y, S = batch_flow_map(m, Y0, tau=2.5)
    assert np.all(S == 0)
    for i in range(5):
        ds = simulate(m, x0=Y0[i], t_end=2.5, dt=2.5)
        assert abs(ds.x.values[-1] - Y[i, 0]) < 1e-12


def test_bad_solver_settings_are_input_errors():
    with pytest.raises(InputError, match="rtol"):
        Solver(rtol=-1)
    with pytest.raises(InputError, match="rk4"):
        Solver(method="rk4")
    with pytest.raises(InputError, match="t_end"):
        simulate(get_model("ball"), t_end=0.0)


def test_user_defined_models_in_a_few_lines():
    """The two documented ways to define a model (docs/engine.md) run on the same engine."""
    import sympy as sp

    from qcmotion.core.symbolic import SymGuard, symbolic_system
    from qcmotion.core.system import HybridSystem, Param

    x, v, g, e = sp.symbols("x v gravity restitution")
    ball = symbolic_system(
        "user-ball", [x, v],
        [(g, Param("gravity", 9.81, lo=0, lo_open=True)), (e, Param("restitution", 0.9))],
        rhs=[v, -g], guards=[SymGuard("impact", x, direction=-1, reset=[0, -e * v])],
        x0=(1.0, 0.0))
    ds = simulate(ball, t_end=1.0, dt=0.01)
    assert abs(ds.event_time.values[0] - np.sqrt(2 / 9.81)) < 1e-12

    src = '''
@njit
def rhs(t, y, p, dy):
    dy[0] = y[1]
    dy[1] = -p[0] * y[0]

@njit
def guard(t, y, p, g):
    pass

@njit
def reset(k, t, y, p, y_new):
    return -1

@njit
def check(t, y, p):
    return 0
'''
    osc = HybridSystem(name="user-harmonic", states=("x", "v"),
                       params=(Param("k", 4.0, lo=0.0),), source=src, x0=(1.0, 0.0))
    ds = simulate(osc, t_end=2.0, dt=0.5, solver=Solver(rtol=1e-11, atol=1e-13))
    np.testing.assert_allclose(ds.x.values, np.cos(2.0 * ds.time.values), atol=1e-9)


def test_kernels_are_looked_up_once_per_system_object():
    """load_kernels remembers the module of each (frozen) system object; another object
    with another source gets its own module."""
    import dataclasses

    from qcmotion.core.codegen import load_kernels

    m = get_model("ball")
    assert load_kernels(m) is load_kernels(m)
    other = dataclasses.replace(m, name="ball-renamed")
    assert load_kernels(other) is not load_kernels(m)
    assert load_kernels(other).__name__.startswith("qcm_kernels_ball_renamed_")
