"""How the control scenarios score a course (no physics: hand-made course records): speed
error windows, "on a gait", the push scan, which figure of merit is better, the
parameters per step, and the goal schedule handing over at its crossings."""

from __future__ import annotations

import math
from types import SimpleNamespace as NS

import numpy as np
import pytest
import xarray as xr

from qcmotion.control.compare import better, largest_push
from qcmotion.control.controller import Goal
from qcmotion.control.scenarios import (
    GoalSchedule,
    fixed_sets,
    outcome,
    params_per_step,
    speed_error,
    steps_to_gait,
)


def course(x, t, extra=None, failure=None):
    data = {"x_world": ("step", np.asarray(x, float)), "t": ("step", np.asarray(t, float))}
    for k, v in (extra or {}).items():
        data[k] = ("step", np.asarray(v))
    ds = xr.Dataset(data)
    return NS(steps=ds, failure=failure, n_steps=len(x) - 1, distance=float(x[-1]))


def test_speed_error_counts_from_three_steps_after_each_change():
    # steps of 0.5 s; speeds 0.30 x4 then 0.36 x6 (goal 0.30, then 0.35 from crossing 4)
    v = [0.30] * 4 + [0.36] * 6
    x = np.concatenate([[0.0], np.cumsum(np.array(v) * 0.5)])
    t = np.arange(len(x)) * 0.5
    goals = ((0, Goal("speed", 0.30)), (4, Goal("speed", 0.35)))
    assert speed_error(course(x, t), goals) == pytest.approx(0.01 / 0.35)
    # a transient in the first three steps after the change does not count ...
    v2 = v[:4] + [0.50, 0.45, 0.40] + [0.35] * 3
    x2 = np.concatenate([[0.0], np.cumsum(np.array(v2) * 0.5)])
    assert speed_error(course(x2, t), goals) == pytest.approx(0.0, abs=1e-12)
    # ... the fourth step does
    v3 = v[:4] + [0.50, 0.45, 0.40, 0.40] + [0.35] * 2
    x3 = np.concatenate([[0.0], np.cumsum(np.array(v3) * 0.5)])
    assert speed_error(course(x3, t), goals) == pytest.approx(0.05 / 0.35)
    # a window the run did not reach (a fall) is an infinite error
    assert speed_error(course(x[:6], t[:6]), goals, steps=10) == math.inf


def test_steps_to_gait_is_where_the_state_stops_moving():
    z = np.array([0.5, 0.3, 0.2, 0.1005, 0.1001, 0.1, 0.1, 0.1])
    c = course(np.arange(8.0), np.arange(8.0), {"a": z, "b": np.zeros(8)})
    assert steps_to_gait(c, ("a", "b")) == 3   # moves < 1e-3 from crossing 3 on
    z[-1] = 0.2                                 # still moving at the end: not on a gait
    c = course(np.arange(8.0), np.arange(8.0), {"a": z, "b": np.zeros(8)})
    assert steps_to_gait(c, ("a", "b")) is None


def test_largest_push_is_the_end_of_the_survived_interval():
    for thr in (0.0123, 0.37, 0.905):
        p = largest_push(lambda P, thr=thr: P <= thr, step=0.01)
        assert thr - 0.01 < p <= thr
    # survival is not monotone: the gap at 0.1 .. 0.2 ends the interval
    assert largest_push(lambda P: P < 0.1 or 0.2 < P < 0.3, step=0.01) == 0.09
    assert largest_push(lambda P: False) == 0.0
    assert largest_push(lambda P: True, hi=0.5) == 0.5


def test_figures_of_merit_order():
    assert better("terrain", 5.0, 3.0) and not better("terrain", None, 0.0)
    assert better("speed", 0.01, 0.2) and better("start", 3, 9)
    assert better("start", 9, None)
    assert better("push", {"forward": 0.3, "backward": 0.3},
                  {"forward": 0.5, "backward": 0.0})


def test_outcome_params_per_step_and_switches():
    c = course([0, 1, 2, 3], [0, 1, 2, 3],
               {"gain": [0.4, 0.6, 0.6, 0.2], "switched": [False, True, False, True]},
               failure="fell")
    o = outcome(c, ("gain", "tonic"), {"gain": 0.4, "tonic": 1.0}, 3.0, False)
    assert o.switches == 2 and o.falls == 1 and o.failure == "fell"
    assert o.params_per_step[1] == {"gain": 0.6, "tonic": 1.0}
    assert [p["gain"] for p in params_per_step(c, ("gain",), {"gain": 9.0})] == [
        0.4, 0.6, 0.6, 0.2]
    assert sorted(o.to_json()) == sorted(["success", "steps", "distance", "falls",
                                          "switches", "failure", "figure_of_merit",
                                          "params_per_step"])


class TwoSpeeds:
    """Sets of one environment with speeds 0.3 and 0.4; every basin holds every state."""

    n_sets, environment, control = 2, ("slope",), ("gain",)
    tipping = np.full((2, 2, 2), 0.5)

    def params(self, i):
        return {"slope": 0.0, "gain": float(i)}

    def attractors(self, i):
        return [NS(z=np.zeros(1), stable=True, features={"speed": 0.3 + 0.1 * i})]

    def label(self, i, z):
        return 0


def test_goal_schedule_hands_over_at_its_crossings():
    ctl = GoalSchedule(TwoSpeeds(), ((0, Goal("speed", 0.3)), (5, Goal("speed", 0.4))))
    st = [NS(step=k, z=np.zeros(1), params={"slope": 0.0, "gain": 0.0}) for k in (0, 4, 5)]
    assert [ctl(s) for s in st] == [None, None, {"gain": 1.0}]
    assert fixed_sets(TwoSpeeds()) == [{"gain": 0.0}, {"gain": 1.0}]
