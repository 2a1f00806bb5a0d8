"""The qualitative controller's decisions on a hand-made repertoire (no physics): it picks
the basin that holds the state, takes the shortest tipping path, never switches to a set
whose basin does not hold the state while another's does, matches the environment to the
nearest grid value and refuses goals the repertoire cannot serve."""

from __future__ import annotations

import math
from types import SimpleNamespace as NS

import numpy as np
import pytest

from qcmotion.control.controller import Goal, QualitativeController, tipping_distances
from qcmotion.core.system import InputError


class FakeRep:
    """Sets = (slope, gain) pairs; each set one gait with a speed and a basin that is an
    interval of z[0]; tipping given per pair (the rest falls)."""

    environment = ("slope",)
    control = ("gain",)

    def __init__(self, sets, tipping=None):
        # sets: list of (slope, gain, speed, max_multiplier, (lo, hi)[, gait z])
        self.sets = sets
        self.n_sets = len(sets)
        self.tipping = np.zeros((self.n_sets, self.n_sets, 2))
        self.tipping[..., 1] = 1.0
        for (a, b), p in (tipping or {}).items():
            self.tipping[a, b] = [p, 1.0 - p]
        self.calls = []

    def params(self, i):
        return {"slope": self.sets[i][0], "gain": self.sets[i][1]}

    def attractors(self, i):
        s = self.sets[i]
        gz = s[5] if len(s) > 5 else 0.5 * (s[4][0] + s[4][1])
        return [NS(id=i, z=np.array([gz]), stable=True,
                   features={"speed": s[2], "max_multiplier": s[3]})]

    def label(self, i, z):
        self.calls.append(i)
        lo, hi = self.sets[i][4]
        return 0 if lo <= z[0] < hi else -1


def state(z, gain, slope=0.0, step=1):
    return NS(step=step, z=np.array([float(z)]), params={"slope": slope, "gain": gain,
                                                          "other": 7.0})


def test_picks_the_basin_that_holds_the_state():
    # goal speed 0.40: set 0 is the best gait but its basin is z in [0, 1); set 1 (0.38)
    # holds z = 1.5, set 2 (0.39) does not -> set 1, not the better-scoring set 2
    rep = FakeRep([(0.0, 1.0, 0.40, 0.5, (0.0, 1.0)), (0.0, 2.0, 0.38, 0.5, (1.0, 2.0)),
                   (0.0, 3.0, 0.39, 0.5, (3.0, 4.0))])
    c = QualitativeController(rep, "speed=0.40")
    assert c(state(1.5, gain=3.0)) == {"gain": 2.0}
    assert c.decisions[-1].reason == "holding"
    # inside the target's basin: straight to it
    assert c(state(0.5, gain=3.0)) == {"gain": 1.0}
    assert c.decisions[-1].reason == "direct"
    # already there: keep (None), and only the target's label was asked
    rep.calls.clear()
    assert c(state(0.5, gain=1.0)) is None
    assert rep.calls == [0] and c.decisions[-1].reason == "keep"
    assert c.switches == 2


def test_takes_the_shortest_tipping_path():
    # target T = set 3 holds only z in [5, 6); the state z = 0.5 is held by S (0), I1 (1)
    # and I2 (2). Tipping: I1 -> T 0.9, I2 -> T 0.5, S -> T 0.01, S -> I1 0.9.
    sets = [(0.0, 0.0, 0.30, 0.5, (0.0, 1.0)), (0.0, 1.0, 0.31, 0.5, (0.0, 1.0)),
            (0.0, 2.0, 0.36, 0.5, (0.0, 1.0)), (0.0, 3.0, 0.40, 0.5, (5.0, 6.0))]
    rep = FakeRep(sets, {(1, 3): 0.9, (2, 3): 0.5, (0, 3): 0.01, (0, 1): 0.9})
    c = QualitativeController(rep, "speed=0.40")
    # I1 (distance -log 0.9) beats I2 (-log 0.5), although I2's own gait is nearer 0.40
    assert c(state(0.5, gain=0.0)) == {"gain": 1.0}
    d = c.decisions[-1]
    assert d.reason == "path" and d.distance == pytest.approx(-math.log(0.9))
    # two hops: only S holds the state -> stay on S (its path S -> I1 -> T is shortest)
    rep2 = FakeRep([sets[0], (0.0, 1.0, 0.31, 0.5, (2.0, 3.0)), (0.0, 2.0, 0.36, 0.5,
                                                                  (0.0, 1.0)), sets[3]],
                   {(1, 3): 0.9, (2, 3): 0.05, (0, 3): 0.01, (0, 1): 0.9})
    c2 = QualitativeController(rep2, "speed=0.40")
    assert c2(state(0.5, gain=0.0)) is None
    d = c2.decisions[-1]
    assert d.reason == "keep" and d.distance == pytest.approx(-2 * math.log(0.9))
    # ... and from I2 (held, distance -log 0.05 = 3.0 > 0.21): the controller moves to S
    assert c2(state(0.5, gain=2.0)) == {"gain": 0.0}


def test_never_switches_to_a_set_whose_basin_does_not_hold_the_state():
    # the target (set 0) and the runner-up (set 2, cost 0.01) do not hold z = 1.5; only
    # set 1 (a much worse gait) does, with no tipping path anywhere -> set 1
    rep = FakeRep([(0.0, 1.0, 0.40, 0.5, (0.0, 1.0)), (0.0, 2.0, 0.20, 0.5, (1.0, 2.0)),
                   (0.0, 3.0, 0.404, 0.5, (3.0, 4.0))])
    c = QualitativeController(rep, "speed=0.40")
    for g in (1.0, 2.0, 3.0):
        out = c(state(1.5, gain=g))
        assert out == ({"gain": 2.0} if g != 2.0 else None)
    # no set holds the state: keep the parameters
    assert c(state(10.0, gain=3.0)) is None and c.decisions[-1].reason == "none"


def test_environment_is_matched_to_the_nearest_grid_value():
    # the same control values at two slopes; under slope 0.04 only gain 1 walks
    rep = FakeRep([(0.0, 1.0, 0.30, 0.5, (0.0, 1.0)), (0.0, 2.0, 0.35, 0.4, (0.0, 1.0)),
                   (0.04, 1.0, 0.55, 0.5, (0.0, 1.0)), (0.04, 2.0, 0.56, 0.9, (5.0, 6.0))])
    c = QualitativeController(rep, "survive")
    assert c(state(0.5, gain=1.0, slope=0.003)) == {"gain": 2.0}   # nearest slope 0
    assert c(state(0.5, gain=2.0, slope=0.03)) == {"gain": 1.0}    # nearest 0.04
    assert c.environment({"slope": -1.0}) == (0.0,)
    assert rep.calls == [1, 2]  # only the targets of the two environments were asked


def test_goals_parse_and_refuse():
    assert Goal.parse("SPEED=0.35") == Goal("speed", 0.35)
    assert str(Goal.parse("speed=0.35")) == "speed=0.35"
    for bad in ("fast", "speed=", "speed=-1", "speed=nan", ""):
        with pytest.raises(InputError, match="goal"):
            Goal.parse(bad)
    assert Goal.parse("slowest").cost({"speed": 0.2}) < Goal.parse("slowest").cost(
        {"speed": 0.3})
    assert Goal.parse("survive").cost({"max_multiplier": float("nan")}) == math.inf
    rep = FakeRep([(0.0, 1.0, 0.30, 0.5, (0.0, 1.0)), (0.0, 2.0, 0.40, 0.5, (0.0, 1.0))])
    with pytest.raises(InputError, match="standing attractor"):
        QualitativeController(rep, "stop")
    with pytest.raises(InputError, match=r"unreachable.*0\.3 \.\. 0\.4"):
        QualitativeController(rep, "speed=0.6")
    QualitativeController(rep, "speed=0.42")  # within 5 % of the fastest gait


def test_tipping_distances_are_shortest_paths():
    # a chain 0 -> 1 -> 2 -> 3 with p = 0.8 each and a direct 0 -> 3 with p = 0.4
    T = np.zeros((4, 4, 2))
    T[..., 1] = 1.0
    for a, b, p in ((0, 1, 0.8), (1, 2, 0.8), (2, 3, 0.8), (0, 3, 0.4)):
        T[a, b] = [p, 1 - p]
    d = tipping_distances(T, [0, 1, 2, 3], 3, 0)
    assert d[3] == 0.0
    assert d[2] == pytest.approx(-math.log(0.8))
    assert d[0] == pytest.approx(min(-3 * math.log(0.8), -math.log(0.4)))
    d = tipping_distances(T, [0, 1, 3], 3, 0)  # without set 2 the chain is cut
    assert d[1] == math.inf and d[0] == pytest.approx(-math.log(0.4))


def test_keeps_a_set_whose_gait_the_state_approaches_despite_a_label_miss():
    # the target (set 0) has its gait at z = 0.5 but its stored basin only covers
    # [0.6, 1.0) (a sampling miss); a state that moved closer to the gait under set 0 is
    # still in its basin (forward invariance): keep set 0. A jump away (a push) is
    # re-planned from the labels: set 1 holds it.
    rep = FakeRep([(0.0, 0.0, 0.40, 0.5, (0.6, 1.0), 0.5), (0.0, 1.0, 0.30, 0.5, (0.0, 3.0))])
    c = QualitativeController(rep, "speed=0.40")
    assert c(state(0.9, gain=1.0, step=1)) == {"gain": 0.0}    # held: direct
    assert c(state(0.55, gain=0.0, step=2)) is None            # label misses, 0.05 < 0.4
    assert c.decisions[-1].reason == "keep"
    assert c(state(0.52, gain=0.0, step=3)) is None            # still approaching
    assert c(state(2.5, gain=0.0, step=4)) == {"gain": 1.0}            # pushed away: set 1 holds
    assert c.decisions[-1].reason == "holding"
    # the memory links consecutive crossings only: the same approach reported at one
    # crossing (another walker each time, as a Markov step map calls it) is not trusted
    c = QualitativeController(rep, "speed=0.40")
    assert c(state(0.9, gain=1.0, step=0)) == {"gain": 0.0}
    assert c(state(0.55, gain=0.0, step=0)) == {"gain": 1.0}   # label miss, no memory


def test_a_state_outside_the_basin_samples_is_not_classified():
    # a repertoire that stores its samples: z[0] in [0, 2] -> box [-0.2, 2.2]
    import xarray as xr

    rep = FakeRep([(0.0, 0.0, 0.40, 0.5, (0.0, 9.0)), (0.0, 1.0, 0.30, 0.5, (0.0, 9.0))])
    rep.ds = xr.Dataset({"samples": (("sample", "coord"), np.array([[0.0], [1.0], [2.0]]))})
    c = QualitativeController(rep, "speed=0.40")
    assert c(state(2.1, gain=1.0)) == {"gain": 0.0}            # inside: direct
    assert c(state(3.0, gain=1.0)) is None                     # the label would hold ...
    assert c.decisions[-1].reason == "outside"                 # ... but is not trusted


def test_survive_prefers_the_largest_basin():
    # set 1 converges faster (|mu| 0.3) but set 0's basin is larger: survive -> set 0;
    # without basin fractions the multiplier decides
    sets = [(0.0, 0.0, 0.3, 0.8, (0.0, 9.0)), (0.0, 1.0, 0.3, 0.3, (0.0, 9.0))]
    rep = FakeRep(sets)
    assert QualitativeController(rep, "survive").target({"slope": 0.0}) == 1
    rep.basin_fractions = lambda: np.array([[0.6, 0.4], [0.2, 0.8]])
    assert QualitativeController(rep, "survive").target({"slope": 0.0}) == 0
    assert Goal.parse("survive").cost({"basin_fraction": 0.6, "max_multiplier": 0.9}) == \
        pytest.approx(0.4)
