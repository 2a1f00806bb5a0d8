"""`--terrain`, `--push`, `--schedule` on qcm simulate / gait / animate / export."""

import json

import pytest

from qcmotion.cli import main

GAIT_KEYS = {"walks", "fixed_point_found", "section_state", "period", "step_length", "speed",
             "multipliers", "max_multiplier", "stable", "steps_walked", "failure",
             "cost_of_transport"}


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("command", [["simulate", "walker"], ["gait", "walker"],
                                     ["animate", "walker", "--out", "x.gif"],
                                     ["export", "walker", "--format", "csv", "--out", "x.csv"]])
@pytest.mark.parametrize("option,bad", [
    ("--terrain", "0:0,-1:0.1"),      # not increasing in x
    ("--terrain", "0:1.6"),           # |slope| >= pi/2
    ("--terrain", "0;0.1"),           # malformed
    ("--push", "step=1,qx=2"),
    ("--push", "px=0.1"),
    ("--schedule", "step=1"),
    ("--schedule", "osc=1"),
])
def test_bad_course_strings_exit_2_naming_the_option(capsys, tmp_path, monkeypatch, command,
                                                      option, bad):
    monkeypatch.chdir(tmp_path)
    code, out, err = run(capsys, *command, option, bad)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and option in lines[0], err
    assert not (tmp_path / "x.gif").exists() and not (tmp_path / "x.csv").exists()


def test_push_on_a_ball_and_unknown_schedule_name_exit_2(capsys):
    code, _, err = run(capsys, "simulate", "ball", "--push", "step=1,px=1")
    assert code == 2 and "--push" in err and "walker" in err
    code, _, err = run(capsys, "simulate", "ball", "--schedule", "step=1,nope=1")
    assert code == 2 and "nope" in err


def test_gait_on_a_course_keeps_the_json_keys(capsys):
    code, out, _ = run(capsys, "gait", "walker-cpg", "--steps", "8", "--terrain",
                       "0:0,0.5:0.02", "--json")
    assert code == 0
    res = json.loads(out)
    assert set(res) == GAIT_KEYS
    assert res["steps_walked"] == 8 and res["failure"] is None
    code, out, _ = run(capsys, "gait", "walker-cpg", "--steps", "8", "--push",
                       "step=3,py=3", "--json")
    res = json.loads(out)
    assert set(res) == GAIT_KEYS
    assert res["steps_walked"] == 3 and res["failure"] == "push-lift" and not res["walks"]


def test_simulate_on_a_course_reports_it(capsys):
    code, out, _ = run(capsys, "simulate", "walker-cpg", "--t-end", "2", "--terrain",
                       "0:0,0.4:0.02", "--push", "step=2,px=0.05", "--schedule",
                       "t=1.5,osc.tonic=1.1", "--json")
    assert code == 0
    res = json.loads(out)
    assert res["status"] == "ok" and res["t_stop"] == 2.0
    kinds = [e["kind"] for e in res["course"]["events"]]
    assert kinds.count("push") == 1 and kinds.count("switch") == 1
    assert res["course"]["n_steps"] == sum(e["guard"] == "heel_strike" for e in res["events"])
    assert res["course"]["distance"] > 0.4


def test_export_bvh_on_terrain_needs_the_world_frame(capsys, tmp_path):
    out = str(tmp_path / "w.bvh")
    code, _, err = run(capsys, "export", "walker-cpg", "--format", "bvh", "--out", out,
                       "--t-end", "2", "--terrain", "0:0,0.3:0.02")
    assert code == 2 and "--frame" in err
    code, _, _ = run(capsys, "export", "walker-cpg", "--format", "bvh", "--out", out,
                     "--t-end", "2", "--terrain", "0:0,0.3:0.02", "--frame", "world")
    assert code == 0 and open(out).read().startswith("HIERARCHY")


def test_animate_a_course(capsys, tmp_path):
    out = str(tmp_path / "a.gif")
    code, _, _ = run(capsys, "animate", "walker", "--out", out, "--steps", "2", "--fps", "8",
                     "--terrain", "0:0.05,0.3:0.08", "--push", "step=1,px=0.05",
                     "--schedule", "step=1,leg_mass=1.1")
    assert code == 0 and (tmp_path / "a.gif").stat().st_size > 0
