"""optimize: tiny budget, result inside the bounds, mode constraint honoured."""

from __future__ import annotations

import json

import pytest

from dct_mount_sim.params import load_config
from dct_mount_sim.physics.mounts import modal_analysis
from dct_mount_sim.studies.optimize import optimize
from dct_mount_sim.testing.cli import SHORT, run_cli


def base_modes():
    f = modal_analysis(load_config("start", [SHORT])).frequencies_hz
    return float(min(f)), float(max(f))


def test_cli_tiny_budget_inside_bounds_and_band(tmp_path, capsys):
    lo_f, hi_f = base_modes()
    band = (0.9 * lo_f, 1.1 * hi_f)  # the baseline is feasible; stiffness x0.5 or x2 is not
    js = tmp_path / "opt.json"
    rc, out, err = run_cli(["optimize", "start", "--objective", "jerk_amplitude", "--vary",
                            "mount.stiffness_scale=0.5:2", "--constraint", f"modes_hz={band[0]}:{band[1]}",
                            "--set", SHORT, "--maxiter", "1", "--popsize", "3", "--jobs", "2", "--json", str(js)],
                           capsys)
    assert rc == 0, err
    doc = json.loads(js.read_text())
    opt, base = doc["optimum"], doc["baseline"]
    assert 0.5 <= opt["set"]["mount.stiffness_scale"] <= 2.0
    assert band[0] <= min(opt["modes_hz"]) and max(opt["modes_hz"]) <= band[1]
    assert base["feasible"] and base["set"] == {"mount.stiffness_scale": 1.0}
    assert opt["value"] <= base["value"] and doc["improvement_pct"] >= 0
    assert doc["window"] == load_config("start", [SHORT]).scenario.events[0][0]
    assert doc["runs"] <= doc["budget"]["max_runs"]
    assert all(h["feasible"] == (band[0] <= min(h["modes_hz"]) and max(h["modes_hz"]) <= band[1])
               for h in doc["history"])
    assert "baseline" in out and "optimum" in out and "improvement" in out
    assert "optimize start" in err  # progress


def test_constraint_excludes_the_baseline(pool):
    """A band only stiffer mounts reach: the optimum must satisfy it although the baseline does not."""
    lo_f, hi_f = base_modes()
    band = (1.3 * lo_f, 2.0 * hi_f)  # needs stiffness_scale >= 1.69 (f ~ sqrt(k))
    doc = optimize("start", [("mount.stiffness_scale", 0.5, 3.0)], band=band, overrides=[SHORT], executor=pool,
                   maxiter=1, popsize=5, seed=3, progress=False)
    assert not doc["baseline"]["feasible"]
    opt = doc["optimum"]
    assert opt is not None
    assert band[0] <= min(opt["modes_hz"]) and max(opt["modes_hz"]) <= band[1]
    assert 1.6 <= opt["set"]["mount.stiffness_scale"] <= 3.0


@pytest.mark.parametrize("args, fragment", [
    (["--vary", "mount.stiffness_scale=3:1"], "lower bound 3 must be below upper bound 1"),
    (["--vary", "mount.stiffness_scale=1:1"], "must be below"),
    (["--vary", "mount.stiffness_scale=1:2", "--constraint", "modes_hz=20:5"], "must be below"),
    (["--vary", "mount.stiffness_scale=1:2", "--window", "nope"], "--window nope: not an event window"),
    (["--vary", "mount.stiffness_scale=1:2", "--objective", "speed"], "unknown objective"),
    (["--vary", "mount.nokey=1:2"], "--vary mount.nokey: unknown key"),
    ([], "give at least one --vary"),
])
def test_bad_input(tmp_path, capsys, args, fragment):
    js = tmp_path / "o.json"
    rc, _, err = run_cli(["optimize", "start", *args, "--json", str(js)], capsys)
    assert rc == 2 and len(err.strip().splitlines()) == 1 and fragment in err
    assert not js.exists()
