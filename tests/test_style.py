"""Style (issue 9, item 6): the inverse of the repertoire's params -> features map, verified
by simulating the chosen parameters; and the repertoire / style commands."""

import json

import numpy as np
import pytest

from qcmotion.cli import main
from qcmotion.control import RepertoireSpec, build_repertoire
from qcmotion.control.style import style
from qcmotion.core.system import InputError
from qcmotion.models import get_model


@pytest.fixture(scope="module")
def walker():
    return get_model("walker-cpg")


@pytest.fixture(scope="module")
def rep_path(walker, tmp_path_factory):
    spec = RepertoireSpec(grid=(("osc.gain_out", (0.2, 0.4, 0.6)),
                                ("osc.tonic", (1.0, 1.5)), ("slope", (0.0,))), basin_n=2)
    out = tmp_path_factory.mktemp("style") / "rep.zarr"
    build_repertoire(walker, spec, out, progress=False, workers=1)
    return out


@pytest.fixture(scope="module")
def rep(rep_path):
    from qcmotion.control import load_repertoire

    return load_repertoire(rep_path)


def test_achieved_speed_within_5_percent_across_the_reachable_range(walker, rep):
    """Seven requests spread over the reachable speeds (ends 0.5 % inside): the speed the
    walker actually achieves with the chosen parameters (simulated, Newton gait) is within
    5 % of each request (issue 9, "qcm style")."""
    lo, hi = style(walker, rep, 0.34)["reachable"]["speed"]
    errors = []
    for v in np.linspace(lo * 1.005, hi * 0.995, 7):
        res = style(walker, rep, float(v))
        a = res["achieved"]
        assert a["walks"] and a["stable"]
        errors.append(abs(a["speed"] - v) / v)
        print(f"request {v:.4f} m/s -> {res['params']} achieved {a['speed']:.4f} m/s "
              f"(error {errors[-1]:.2%}, predicted {res['predicted']['speed']:.4f})")
    print(f"reachable {lo:.4f}..{hi:.4f} m/s; largest error {max(errors):.2%}")
    assert max(errors) < 0.05


def test_speed_and_cadence_request(walker, rep):
    """A request of both: the achieved cadence is the inverse of the achieved period and
    both are near the request (within the 2 % reach tolerance plus the interpolation)."""
    res = style(walker, rep, 0.34, cadence=2.22)
    a = res["achieved"]
    assert a["cadence"] == pytest.approx(1.0 / a["period"], rel=1e-12)
    assert abs(a["speed"] - 0.34) / 0.34 < 0.05 and abs(a["cadence"] - 2.22) / 2.22 < 0.05
    print(f"speed 0.34 + cadence 2.22 -> achieved {a['speed']:.4f} m/s, "
          f"{a['cadence']:.4f} steps/s")


def test_unreachable_request_names_the_reachable_ranges(walker, rep):
    lo, hi = style(walker, rep, 0.34)["reachable"]["speed"]
    with pytest.raises(InputError, match=rf"outside the reachable set.*speed {lo:.4g}\.\."
                                         rf"{hi:.4g} m/s.*cadence"):
        style(walker, rep, 2 * hi)
    with pytest.raises(InputError, match="slope=0.01: not a grid value"):
        style(walker, rep, 0.34, env={"slope": 0.01})
    with pytest.raises(InputError, match="--speed"):
        style(walker, rep, float("nan"))


def test_style_cli_contract(rep_path, capsys):
    rc = main(["style", "walker-cpg", "--speed", "0.35", "--repertoire", str(rep_path),
               "--json"])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0 and {"params", "achieved"} <= set(out)
    assert {"speed", "cadence"} <= set(out["achieved"])
    assert set(out["params"]) == {"osc.gain_out", "osc.tonic", "slope"}
    assert main(["style", "walker-cpg", "--speed", "5", "--repertoire", str(rep_path)]) == 2
    assert "reachable" in capsys.readouterr().err
    assert main(["style", "walker-cpg", "--speed", "0.35", "--repertoire",
                 str(rep_path / "nope.zarr")]) == 2


def test_repertoire_cli_build_show(tmp_path, capsys):
    out = tmp_path / "r.zarr"
    rc = main(["repertoire", "build", "walker-cpg", "--param", "osc.tonic=0.9:1.1:2",
               "--basin-n", "3", "--workers", "1", "--out", str(out), "--json"])
    res = json.loads(capsys.readouterr().out)
    assert rc == 0 and res["n_sets"] == 2 and res["samples_per_set"] == 9
    assert res["grid"] == {"osc.tonic": [0.9, 1.1]} and res["control"] == ["osc.tonic"]
    png = tmp_path / "r.png"
    assert main(["repertoire", "show", str(out), "--plot", str(png), "--json"]) == 0
    shown = json.loads(capsys.readouterr().out)
    assert png.stat().st_size > 0 and shown["gaits"][0]["sets"] == 2
    # the same build again is refused without --resume / --overwrite
    assert main(["repertoire", "build", "walker-cpg", "--param", "osc.tonic=0.9:1.1:2",
                 "--basin-n", "3", "--out", str(out)]) == 2


@pytest.mark.parametrize("argv, field", [
    (["--param", "nope=1:2:3"], "nope"),
    (["--param", "osc.tonic=1:2:x"], "--param"),
    (["--param", "osc.tonic=1:2:2", "--env", "osc.gain_out"], "--env"),
    (["--param", "osc.tonic=2:1:2"], "increasing"),
    (["--param", "osc.tonic=1:2:2", "--basin-n", "1"], "--basin-n"),
])
def test_repertoire_cli_bad_input_exits_2(tmp_path, capsys, argv, field):
    rc = main(["repertoire", "build", "walker-cpg", *argv, "--out", str(tmp_path / "x.zarr")])
    assert rc == 2 and field in capsys.readouterr().err
