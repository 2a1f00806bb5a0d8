"""Courses: pushes, schedules, controller hook and terrain (qcmotion.core.course).

Must show (issue 9): a zero push and a zero schedule give the unchanged motion bit for bit;
a push changes the body's momentum by exactly the impulse; a polyline whose segments all
have one slope walks as the plane does; a slope change takes effect where the terrain says.
"""

import math

import numpy as np
import pytest

from qcmotion.bodies.terrain import CourseFrame, Terrain
from qcmotion.bodies.walker import leg_params
from qcmotion.core.course import Push, Schedule, run_course
from qcmotion.core.simulate import batch_step_map, simulate_arrays
from qcmotion.core.system import InputError
from qcmotion.models import get_model


def _chained(m, y0, n, params=None, t_max=200.0):
    """The plain chained step map y_{k+1} = step_map(y_k) (section coordinates)."""
    y, p, out = np.array(y0)[None, :], m.param_vector(params), []
    for _ in range(n):
        y, _, s, _ = batch_step_map(m, y, p, t_max=t_max)
        assert s[0] == 0
        out.append(m.section.project(y[0]))
    return np.array(out)


def _z(course, m):
    return np.stack([course.steps[n].values for n in m.section.free], axis=1)


@pytest.mark.parametrize("name", ["walker", "walker-cpg"])
def test_zero_push_empty_schedule_is_bit_identical(name):
    """Zero push + empty schedule + no controller (and the flat terrain of the model's own
    slope) give the chained step map's section states bit for bit."""
    m = get_model(name)
    ref = _chained(m, m.x0, 10)
    slope = m.param_dict()["slope"]
    for kw in ({}, {"pushes": [Push(0.0, 0.0, step=3), Push(0.0, 0.0, t=1.1)],
                    "schedule": Schedule(())},
               {"terrain": Terrain.flat(slope)}, {"trajectory": True}):
        c = run_course(m, steps=10, **kw)
        assert c.status == "ok" and c.n_steps == 10
        assert np.array_equal(_z(c, m)[1:], ref), kw
    print(f"{name}: 10 steps bit-identical to the chained step map (zero push, flat terrain, "
          "trajectory)")


def test_same_slope_polyline_walks_as_the_plane():
    """Vertices of zero slope change are exact no-ops; vertices of slope change +-1e-12
    (crossed by the swing foot: the heel strikes a new segment, the state is re-expressed
    in its frame and the driver re-bases) walk as the plane to 1e-10 over 12 steps."""
    m = get_model("walker")
    g = 0.05
    plane = run_course(m, steps=12, terrain=Terrain.flat(g))
    xs = tuple(0.037 + 0.11 * i for i in range(30))
    same = run_course(m, steps=12, terrain=Terrain(xs, (g,) * 30))
    assert np.array_equal(_z(same, m), _z(plane, m))
    assert np.array_equal(same.steps.x_world.values, plane.steps.x_world.values)
    eps = 1e-12 * np.array([(-1) ** i for i in range(30)])
    near = run_course(m, steps=12, terrain=Terrain(xs, tuple(g + eps)))
    assert near.n_steps == 12
    slopes = set(near.steps.slope.values.tolist())
    assert len(slopes) == 2, "the walker must have struck segments of both slopes"
    dz = np.abs(_z(near, m) - _z(plane, m)).max()
    dx = np.abs(near.steps.x_world.values - plane.steps.x_world.values).max()
    dy = np.abs(near.steps.y_world.values - plane.steps.y_world.values).max()
    print(f"polyline of one slope (+-1e-12) vs plane, 12 steps: |dz| = {dz:.2e}, "
          f"|dx_world| = {dx:.2e}, |dy_world| = {dy:.2e}")
    assert dz < 1e-10 and dx < 1e-10 and dy < 1e-10


def test_slope_change_takes_effect_where_the_terrain_says():
    """Every crossing's `slope` is the terrain's slope under its stance contact; the first
    step whose stance contact is past the vertex has the new slope."""
    m = get_model("walker-cpg")
    t = Terrain.parse("0:0,0.45:0.03")
    c = run_course(m, steps=10, terrain=t)
    assert c.status == "ok"
    xw, sl = c.steps.x_world.values, c.steps.slope.values
    for x, s in zip(xw, sl, strict=True):
        assert s == t.slope_at(x), (x, s)
    first = int(np.argmax(xw > 0.45))
    assert first > 1 and sl[first] == 0.03 and sl[first - 1] == 0.0
    # the contact lies on the ground: y_world is the terrain height there
    assert np.abs(c.steps.y_world.values - t.height(xw)).max() < 1e-12
    print(f"slope 0 -> 0.03 at x = 0.45: first stance contact past it at x = {xw[first]:.4f} "
          f"(step {first}) walks slope {sl[first]}")


def _speed(c, k0):
    x, t = c.steps.x_world.values, c.steps.t.values
    return (x[-1] - x[k0]) / (t[-1] - t[k0])


@pytest.mark.parametrize("name,dslope", [("walker-cpg", 0.01), ("walker", 0.01)])
def test_downhill_speeds_up_uphill_slows_down(name, dslope):
    """Physics sign check: after a vertex to a steeper downhill the walker walks faster
    than on its plane, after one to an uphill (less downhill) slower. (walker-cpg cannot
    walk a -0.02 plane at all: no-liftoff after 4 steps, so the change is 0.01.)"""
    m = get_model(name)
    g = m.param_dict()["slope"]
    flat = run_course(m, steps=14, terrain=Terrain.flat(g))
    down = run_course(m, steps=14, terrain=Terrain.parse(f"0:{g},0.3:{g + dslope}"))
    up = run_course(m, steps=14, terrain=Terrain.parse(f"0:{g},0.3:{g - dslope}"))
    assert flat.status == down.status == up.status == "ok"
    v = [_speed(c, 6) for c in (up, flat, down)]
    print(f"{name}: speed (steps 6-14) uphill {v[0]:.4f}, plane {v[1]:.4f}, downhill "
          f"{v[2]:.4f} m/s")
    assert v[0] < v[1] < v[2]


# ---------------------------------------------------------------- momentum checks
def _bodies(y, k, frame_point=None):
    """CoM positions / velocities of [hip, leg1, leg2] (stance-frame coordinates) from the
    minimal state, by hand from the rolling constraint (independent of the kernel)."""
    mh, m1, I1, c1, w1, l1, r1, m2, I2, c2, w2, l2, r2, _, _ = k
    p1, p2, d1, d2 = y[:4]
    xh = y[4] - r1 * p1 - (l1 - r1) * np.sin(p1)
    yh = r1 + (l1 - r1) * np.cos(p1)
    vh = np.array([-(r1 + (l1 - r1) * np.cos(p1)) * d1, -(l1 - r1) * np.sin(p1) * d1])
    return _links(np.array([xh, yh]), vh, p1, p2, d1, d2, k)


def _links(h, vh, p1, p2, d1, d2, k):
    mh, m1, I1, c1, w1, l1, r1, m2, I2, c2, w2, l2, r2, _, _ = k
    pos, vel = [h], [vh]
    for p, d, c, w in ((p1, d1, c1, w1), (p2, d2, c2, w2)):
        pos.append(h + np.array([c * np.sin(p) + w * np.cos(p), -c * np.cos(p) + w * np.sin(p)]))
        vel.append(vh + d * np.array([c * np.cos(p) - w * np.sin(p),
                                      c * np.sin(p) + w * np.cos(p)]))
    return pos, vel, (mh, m1, m2), (0.0, I1, I2), (0.0, d1, d2)


def _L(point, bodies):
    pos, vel, ms, Is, ws = bodies
    return sum(m * ((r[0] - point[0]) * v[1] - (r[1] - point[1]) * v[0]) + i * w
               for r, v, m, i, w in zip(pos, vel, ms, Is, ws, strict=True))


def _rot(a):
    """New-frame coordinates = R(a) old-frame coordinates (frame turned clockwise by a)."""
    return np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])


@pytest.mark.parametrize("where", ["ahead", "behind"])
def test_impact_on_a_tilted_segment_conserves_angular_momentum_about_the_new_contact(where):
    """A heel strike on the segment after a vertex ahead (slope change 0.08), or on the
    segment before the vertex 'behind' (placed ahead of the swing foot, so the foot lands
    before it: change -0.08): positions are continuous through the re-expression (phi ->
    phi + A, hip rotated), the driver's `advance` finds that segment, and the angular
    momentum about the new contact point is conserved (the plastic impact's invariant)."""
    from qcmotion.bodies.walker_course import advance

    m = get_model("walker")
    if where == "ahead":
        A, V = 0.08, np.array([0.05, 0.0])
        p = m.param_vector({"com_offset": 0.01, "terrain.x1": 0.05, "terrain.d1": A})
    else:
        A, V = -0.08, np.array([0.3, 0.0])
        p = m.param_vector({"com_offset": 0.01, "terrain.x0": 0.3, "terrain.d0": -A})
    y0 = np.array(m.x0)
    out = simulate_arrays(m, y0, p, 10.0, 10.0, crossings=1)
    assert out[6] == 0
    pre, post = out[4][-1], out[5][-1]
    k_pre, k_post = leg_params(m, p, int(pre[5])), leg_params(m, p, int(post[5]))
    # the struck segment's frame: origin at the vertex V, turned by A
    R = _rot(A)
    b_pre = _bodies(pre, k_pre)
    b_post = _bodies(post, k_post)
    pos_post = [b_post[0][i] for i in (0, 2, 1)]  # the legs are relabelled at the strike
    for r_pre, r_post in zip(b_pre[0], pos_post, strict=True):  # same points in the world
        assert np.allclose(R @ (r_pre - V), r_post, atol=1e-12)
    c_post = np.array([post[4] - k_post[6] * post[0], 0.0])
    c_pre = V + R.T @ c_post
    t = Terrain((-1.0, float(V[0])), (0.0, A)) if where == "ahead" else \
        Terrain((-1.0, float(V[0])), (A, 0.0))
    f0 = CourseFrame(0.0, 0.0, 0.0, 0 if where == "ahead" else 1)
    f1 = advance(t, f0, m.param_dict(dict(zip(m.param_names, p, strict=True))), pre, post)
    assert (f1.segment, f1.ox, f1.oy) == (1 if where == "ahead" else 0, V[0], 0.0)
    assert f1.slope == A
    L0, L1 = _L(c_pre, b_pre), _L(c_post, b_post)
    print(f"impact on a segment tilted by {A}: L about the new contact {L0:.15f} -> "
          f"{L1:.15f} (rel. {abs(L1 - L0) / abs(L0):.1e})")
    assert abs(L1 - L0) <= 1e-12 * abs(L0)
    assert post[0] == pytest.approx(pre[1] + A, abs=1e-15)  # new stance = old swing + A


def _mbar(q, k):
    """Reduced mass matrix T' M T over [x_h, y_h, phi1, phi2] (by hand)."""
    mh, m1, I1, c1, w1, l1, r1, m2, I2, c2, w2, l2, r2, _, _ = k
    M = np.diag([mh, mh, 0.0, 0.0])
    for i, (m_, I, c, w) in enumerate(((m1, I1, c1, w1), (m2, I2, c2, w2))):
        p = q[2 + i]
        T = np.zeros((3, 4))
        T[0, 0] = T[1, 1] = 1.0
        T[0, 2 + i] = c * np.cos(p) - w * np.sin(p)
        T[1, 2 + i] = c * np.sin(p) + w * np.cos(p)
        T[2, 2 + i] = 1.0
        M += T.T @ np.diag([m_, m_, I]) @ T
    return M


@pytest.mark.parametrize("px,py", [(0.4, 0.0), (-0.3, -0.2), (0.25, 0.05)])
def test_push_changes_momentum_by_exactly_the_impulse(px, py):
    """A hip impulse P on the walker on its 0.05 slope, a little after heel strike: the
    angular momentum about the stance contact changes by (r_hip - r_contact) x P, the
    generalized momentum by T' P + D' Lam (Lam: the ground's impulse on the stance foot)."""
    m = get_model("walker")
    p = m.param_vector({"com_offset": 0.01})
    y = simulate_arrays(m, np.array(m.x0), p, 0.05, 0.05)[8]
    y_new, info = m.apply_push(y, p, px, py)
    assert info["failure"] is None
    k = leg_params(m, p, int(y[5]))
    g = m.param_dict()["slope"]
    c, s = math.cos(g), math.sin(g)
    P = np.array([c * px - s * py, s * px + c * py])  # stance frame
    b0, b1 = _bodies(y, k), _bodies(y_new, k)
    contact = np.array([y[4] - k[6] * y[0], 0.0])
    rh = b0[0][0] - contact
    dL = _L(contact, b1) - _L(contact, b0)
    want = rh[0] * P[1] - rh[1] * P[0]
    print(f"push ({px}, {py}) N s: dL = {dL:.15f}, (r_hip - r_c) x P = {want:.15f}")
    assert abs(dL - want) <= 1e-12 * abs(want)
    # generalized momentum: Mbar dqd = T_hip' P + D' (ground impulse)
    q = np.array([*b0[0][0], y[0], y[1]])
    dqd = info["dqd"]
    lr = k[5] - k[6]
    D = np.array([[1.0, 0.0, lr * np.cos(y[0]) + k[6], 0.0], [0.0, 1.0, lr * np.sin(y[0]), 0.0]])
    gi = info["ground_impulse"]
    G = np.array([c * gi[0] - s * gi[1], s * gi[0] + c * gi[1]])
    lhs = _mbar(q, k) @ dqd
    rhs = np.array([P[0], P[1], 0.0, 0.0]) + D.T @ G
    assert np.abs(lhs - rhs).max() <= 1e-12 * np.abs(rhs).max()
    assert np.abs(D @ dqd).max() < 1e-14  # the stance contact stays put
    assert np.allclose(y_new[2:4], y[2:4] + dqd[2:4], rtol=0, atol=0)


def test_push_that_lifts_the_stance_foot_is_a_fall():
    m = get_model("walker-cpg")
    c = run_course(m, steps=5, pushes=[Push(0.0, 3.0, step=2)])
    assert c.status == "push-lift" and c.n_steps == 2
    kinds = [e["kind"] for e in c.events]
    assert kinds == ["push", "fall"]
    assert c.events[0]["ground_impulse"][1] < 0.0


def test_push_at_a_time_is_applied_within_the_step():
    """A push at t flows to t, applies, continues: the step's end differs from the
    undisturbed one and the event is recorded at t."""
    m = get_model("walker-cpg")
    base = run_course(m, steps=4)
    t_push = 0.5 * (base.steps.t.values[1] + base.steps.t.values[2])
    c = run_course(m, steps=4, pushes=[Push(-0.1, 0.0, t=t_push)])
    assert c.status == "ok"
    ev = [e for e in c.events if e["kind"] == "push"]
    assert len(ev) == 1 and ev[0]["t"] == t_push and ev[0]["step"] == 1
    assert np.array_equal(_z(c, m)[:2], _z(base, m)[:2])
    assert not np.allclose(_z(c, m)[2], _z(base, m)[2])


def test_non_legged_models_refuse_pushes_and_terrain():
    m = get_model("ball")
    with pytest.raises(InputError, match="--push.*walker"):
        run_course(m, steps=2, pushes=[Push(0.1, 0.0, step=1)])
    with pytest.raises(InputError, match="--terrain"):
        run_course(m, steps=2, terrain=Terrain.flat(0.0))


# ---------------------------------------------------------------- schedules
def test_schedule_at_a_step_equals_two_runs_and_the_impact_law():
    """Restitution 0.8 -> 0.5 from crossing 1: bit-identical to two separate runs, and the
    bounce velocities follow dx+ = e dx- (ballistic flight: dx- = -dx+ of the last bounce)."""
    m = get_model("ball")
    c = run_course(m, steps=4, schedule=Schedule.parse(["step=1,restitution=0.5"]))
    a = run_course(m, steps=1)
    first = _z(a, m)[1]
    y = m.section.lift(first, m.param_vector())
    b = run_course(m, x0=y, params={"restitution": 0.5}, steps=3)
    assert np.array_equal(_z(c, m)[1:], np.vstack([first, _z(b, m)[1:]]))
    dx = c.steps["dx"].values
    assert dx[2] / dx[1] == pytest.approx(0.5, rel=1e-9)
    assert dx[1] / (-math.sqrt(2 * 9.81 * m.x0[0])) == pytest.approx(-0.8, rel=1e-6)
    assert list(c.steps.restitution.values) == [0.8, 0.5, 0.5, 0.5, 0.5]
    assert c.steps.switched.values.tolist() == [False, True, False, False, False]


def test_schedule_at_a_time_on_the_harmonic_oscillator():
    """x'' + k x = 0 from (1, 0): k = 1 -> 4 at t = 1; the next maximum (the section) is the
    analytic amplitude sqrt(x^2 + (v / 2)^2) at t = 1 + (2 pi - theta0) / 2."""
    m = get_model("mass-spring")
    c = run_course(m, x0={"x": 1.0, "dx": 0.0}, params={"damping": 0.0}, steps=1,
                   schedule=Schedule.parse(["t=1,stiffness=4"]))
    assert c.status == "ok"
    x1, v1 = math.cos(1.0), -math.sin(1.0)
    amp = math.hypot(x1, v1 / 2)
    theta0 = math.atan2(-v1 / 2, x1)
    assert c.steps["x"].values[1] == pytest.approx(amp, abs=1e-8)
    assert c.steps.t.values[1] == pytest.approx(1 + (2 * math.pi - theta0) / 2, abs=1e-8)
    assert c.events[0]["kind"] == "switch" and c.events[0]["t"] == 1.0


def test_controller_sees_the_crossings_and_switches():
    seen = []

    def ctl(cs):
        seen.append((cs.step, cs.z.copy(), dict(cs.params)))
        return {"restitution": 0.6} if cs.step == 2 else None

    m = get_model("ball")
    c = run_course(m, steps=4, controller=ctl)
    assert [s[0] for s in seen] == [0, 1, 2, 3]
    assert np.array_equal(np.array([s[1] for s in seen]), _z(c, m)[:4])
    assert c.steps.restitution.values.tolist() == [0.8, 0.8, 0.6, 0.6, 0.6]
    assert [e["by"] for e in c.events] == ["controller"]


def test_bad_schedule_and_push_strings():
    for bad, opt in (("step=1.5,px=1", "--push"), ("px=1", "--push"), ("step=1,foo=2", "--push"),
                     ("t=-1,px=1", "--push")):
        with pytest.raises(InputError, match=opt):
            Push.parse(bad)
    for bad in ("restitution=1", "step=1", "step=1,x", "step=1,e=abc"):
        with pytest.raises(InputError, match="--schedule"):
            Schedule.parse([bad])
    with pytest.raises(InputError, match="nope"):
        run_course(get_model("ball"), schedule=Schedule.parse(["step=1,nope=1"]))
    with pytest.raises(InputError, match="--schedule: 'slope'"):
        run_course(get_model("walker"), terrain=Terrain.flat(0.05),
                   schedule=Schedule.parse(["step=1,slope=0.1"]))



def test_rolling_stance_foot_crossing_a_vertex_keeps_its_line():
    """The stance foot rolls past a vertex 1 cm ahead of its contact (slope change 0.05):
    until the heel strike the step is the plane's (the stance dynamics never see the
    vertex), its contact stays on the line it struck, so at the heel strike it stands
    (roll distance past the vertex) x sin(change) off the true ground -- the documented
    bound roll x |change|; the heel strike itself lands on the new segment."""
    m = get_model("walker-cpg")
    d, xv = 0.05, 0.01
    flat = run_course(m, steps=1, terrain=Terrain.flat(0.0), trajectory=True)
    vert = run_course(m, steps=1, terrain=Terrain.parse(f"0:0,{xv}:{d}"), trajectory=True)
    assert vert.status == flat.status == "ok"
    tf, tv = flat.trajectory, vert.trajectory
    t_hs = min(float(tf.time.values[-1]), float(tv.time.values[-1]))
    keep_f, keep_v = tf.time.values < t_hs - 1e-9, tv.time.values < t_hs - 1e-9
    n = min(int(keep_f.sum()), int(keep_v.sum()))
    for s in m.states:
        assert np.array_equal(tf[s].values[:n], tv[s].values[:n]), s
    ev = np.nonzero(tv.is_event.values)[0]
    pre = {s: float(tv[s].values[ev[0]]) for s in m.states}
    contact = pre["x_foot"] - 0.1 * pre["phi_stance"]  # foot_radius 0.1
    roll = contact - xv
    err = math.sin(d) * roll  # height of the contact point above the new segment's line
    print(f"stance contact {roll * 100:.2f} cm past the vertex at heel strike: "
          f"{err * 1e3:.3f} mm above the true ground (bound roll x |change| = "
          f"{roll * d * 1e3:.3f} mm)")
    assert roll > 0.0 and 0.0 < err <= roll * d
    assert vert.steps.slope.values.tolist() == [0.0, d]


def test_exact_jacobian_with_a_vertex_ahead():
    """The walker's exact step-map Jacobian (variational equations; reset and guard by
    directional differences of the model's own functions) sees the terrain parameters:
    with a vertex 5 cm ahead (slope change 0.02) it still equals central differences of
    tightly integrated maps."""
    from qcmotion.analysis.cycles import SectionMap
    from qcmotion.core.simulate import Solver

    m = get_model("walker-cpg")
    p = m.param_vector({"terrain.x1": 0.05, "terrain.d1": 0.02})
    z = np.array(m.section_point)
    tight = Solver(rtol=1e-12, atol=1e-14)
    Jc, okc = SectionMap(m, p, solver=tight, jacobian="central").jacobian(z)
    J, ok = SectionMap(m, p).jacobian(z)
    J0, _ = SectionMap(m, m.param_vector()).jacobian(z)
    assert ok and okc
    err = np.abs(J - Jc).max()
    print(f"step-map Jacobian with a vertex ahead: |exact - central| = {err:.1e}, "
          f"differs from the plane's by {np.abs(J - J0).max():.2e}")
    np.testing.assert_allclose(J, Jc, rtol=0, atol=1e-6)
    assert np.abs(J - J0).max() > 1e-3


def test_a_model_without_section_runs_a_time_course():
    """The pendulum (no Poincaré section): a damping switch at t = 2 equals two separate
    runs joined at t = 2 (to the integrator's tolerance); step-indexed changes are refused."""
    m = get_model("pendulum")
    x0 = {"x": 1.0, "dx": 0.0}
    c = run_course(m, x0=x0, t_end=4.0, schedule=Schedule.parse(["t=2,damping=0.5"]),
                   trajectory=True, dt=0.5)
    assert c.status == "ok" and c.n_steps == 0
    a = simulate_arrays(m, m.state_vector(x0), m.param_vector(), 2.0, 2.0)
    b = simulate_arrays(m, a[8], m.param_vector({"damping": 0.5}), 4.0, 2.0, t0=2.0)
    tr = c.trajectory
    end = np.array([tr[s].values[-1] for s in m.states])
    assert np.allclose(end, b[8], rtol=0, atol=1e-8)
    assert c.events[0]["kind"] == "switch" and c.events[0]["t"] == 2.0
    with pytest.raises(InputError, match="no Poincaré section"):
        run_course(m, x0=x0, t_end=4.0, schedule=Schedule.parse(["step=1,damping=0.5"]))


def test_rough_terrain_walks_on_the_segments_it_strikes_or_says_it_cannot():
    """Rough terrain (seeded, slopes N(0, 0.01)): with 8 cm segments (two vertices per
    step) every crossing's slope is the terrain's under the stance contact and the contact
    is on the ground; with 3 cm segments (five per step, more than the three vertices
    ahead the kernel sees) the run stops with `terrain-skip` instead of walking wrongly."""
    m = get_model("walker-cpg")
    t = Terrain.rough(1, 4.0, 0.08, 0.01, start=0.3)
    c = run_course(m, steps=20, terrain=t)
    assert c.status == "ok"
    xw = c.steps.x_world.values
    assert all(s == t.slope_at(x) for x, s in zip(xw, c.steps.slope.values, strict=True))
    assert np.abs(c.steps.y_world.values - t.height(xw)).max() < 1e-12
    fine = run_course(m, steps=20, terrain=Terrain.rough(1, 4.0, 0.03, 0.01, start=0.3))
    assert fine.status == "terrain-skip" and fine.events[-1]["kind"] == "fall"
    print(f"rough terrain, 8 cm segments: 20 steps to x = {xw[-1]:.3f} m; 3 cm segments: "
          f"{fine.status} after {fine.n_steps} steps")
