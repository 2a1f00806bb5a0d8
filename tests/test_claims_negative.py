"""Negative controls: for every report section, a deliberately broken model substituted
into an experiment must flip the verdict of the claims it breaks (the verdicts are
measurements, not constants), while claims on untouched models keep theirs."""

import dataclasses

import numpy as np
import sympy as sp

from qcmotion.core.symbolic import T, symbolic_system
from qcmotion.core.system import HybridSystem, HyperplaneSection, Param
from qcmotion.experiments import registry
from qcmotion.experiments.base import Context
from qcmotion.models import get_model
from qcmotion.neural.matsuoka import check_window, osc_params


def with_defaults(system: HybridSystem, **values: float) -> HybridSystem:
    """``system`` with other default parameter values (same equations, same kernels)."""
    names = {k.replace("__", "."): v for k, v in values.items()}
    params = tuple(dataclasses.replace(p, default=names[p.name]) if p.name in names else p
                   for p in system.params)
    assert set(names) <= {p.name for p in system.params}
    return dataclasses.replace(system, params=params)


def _run(section: str, key: str, **models: HybridSystem) -> dict[str, str]:
    exp = next(e for e in registry(section) if e.key == key)
    res = exp.execute(Context(quick=True, models=models))
    assert all(c.measured_ok for c in res.claims), [c.measured for c in res.claims]
    return {c.id: c.verdict for c in res.claims}


def test_section_1_3_ship_with_the_centre_of_gravity_above_buoyancy():
    """G l_g > B l_b: the upright posture is a saddle, so 'upright attracts' must fail."""
    v = _run("1.3", "ship", ship=with_defaults(get_model("ship"), l_g=0.8))
    assert v["1.3-upright-attracts"] == "not reproduced"
    assert v["1.3-two-postures"] == "reproduced"  # still two postures


def test_section_3_2_mass_spring_with_negative_stiffness():
    """x'' − x = 0 has a saddle, no centre and no closed orbits."""
    v = _run("3.2", "mass-spring", **{"mass-spring": with_defaults(get_model("mass-spring"),
                                                                   stiffness=-1.0)})
    assert v["3.2-centre-circles"] == "not reproduced"


def broken_matsuoka():
    """The Matsuoka oscillator with the sign of its mutual inhibition flipped (the neurons
    excite each other): they fire in phase, so the half-centre oscillation is gone."""
    x1, v1, x2, v2 = sp.symbols("x1 v1 x2 v2")
    op = osc_params()
    tau1, tau2, beta, gamma, c = (s for s, _ in op)
    h, a, f = sp.symbols("h input_amp input_freq")
    u = h * a * sp.sin(2 * sp.pi * f * T)
    rhs = [(c - x1 - beta * v1 + gamma * sp.Max(x2, 0) - sp.Max(u, 0)) / tau1,
           (sp.Max(x1, 0) - v1) / tau2,
           (c - x2 - beta * v2 + gamma * sp.Max(x1, 0) - sp.Max(-u, 0)) / tau1,
           (sp.Max(x2, 0) - v2) / tau2]
    params = [*op, (h, Param("h", 1.0)), (a, Param("input_amp", 0.0)),
              (f, Param("input_freq", 0.5, lo=0))]
    return symbolic_system(
        "matsuoka-excitatory", [x1, v1, x2, v2], params, rhs, x0=(0.1, 0.0, 0.0, 0.0),
        section=HyperplaneSection(normal=(1.0, 0.0, -1.0, 0.0), offset=0.0, direction=1),
        validate_cycle=check_window,
        outputs={"y_out": lambda rows, pd: np.maximum(rows[:, 0], 0)
                 - np.maximum(rows[:, 2], 0)})


def test_section_3_3_excitatory_oscillator_fails_the_oscillator_claims():
    v = _run("3.3", "matsuoka", matsuoka=broken_matsuoka())
    for cid in ("3.3-natural-oscillation", "3.3-entrainment", "3.3-one-attractive-cycle",
                "3.3-large-basin", "3.3-fast-convergence"):
        assert v[cid] == "not reproduced", cid
    assert _run("3.3", "ball")["3.3-ball-decay"] == "reproduced"  # untouched model


def test_section_5_1_uncoupled_spring_has_no_cycle():
    """H_out = 0: the oscillator no longer drives the spring, which comes to rest."""
    v = _run("5.1", "mass-spring-cpg", **{"mass-spring-cpg": with_defaults(
        get_model("mass-spring-cpg"), osc__gain_out=0.0)})
    assert v["5.1-coupled-cycle"] == "not reproduced"
    assert v["5.1-large-basin"] == "not reproduced"
    assert v["5.1-uncoupled-terminates"] == "reproduced"


def test_section_5_2_walker_without_hip_torque_cannot_walk_flat():
    """H_out = 0: the CPG walker is the passive walker, which has no flat-ground gait."""
    v = _run("5.2", "cpg", **{"walker-cpg": with_defaults(get_model("walker-cpg"),
                                                          osc__gain_out=0.0)})
    assert v["5.2-cpg-walks-flat"] == "not reproduced"
    assert v["5.2-cpg-stable-cycle"] == "not reproduced"


def test_section_4_2_reversed_sensory_feedback_leaves_nothing_to_steer_to():
    """osc.h = -4 (the inter-leg angle fed back with the wrong sign): no parameter set of
    the repertoire walks on any of its slopes, so every control claim must fail (measured,
    with the reason), not pass by default."""
    v = _run("4.2", "control", **{"walker-cpg": with_defaults(get_model("walker-cpg"),
                                                              osc__h=-4.0)})
    assert set(v) == {"4.2-terrain", "4.2-push", "4.2-speed", "4.2-start", "4.2-rough"}
    assert set(v.values()) == {"not reproduced"}
