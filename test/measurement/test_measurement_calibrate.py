"""calibrate SCENARIO --measurement: recovers the synthetic vehicle's known parameters."""

from __future__ import annotations

import json

import pytest
import yaml

from dct_mount_sim.measurement import synth
from dct_mount_sim.testing.cli import run_cli
from dct_mount_sim.testing.measurement import DURATION, VEHICLE_SET

KNOWN = {k: float(v) for k, v in (s.split("=") for s in VEHICLE_SET)}


@pytest.fixture(scope="module")
def event_map(vehicle, tmp_path_factory):
    _, paths = vehicle
    doc = synth.map_document(paths["dbc"], {"method": "event", "signal": "pedal", "threshold": 0.1})
    doc["signals"] = {r: doc["signals"][r] for r in ("accel", "engine_speed", "pedal")}
    doc["weights"] = {"accel": 1.0, "engine_speed": 1.0}
    p = tmp_path_factory.mktemp("map") / "event.yaml"
    p.write_text(yaml.safe_dump(doc))
    return str(p)


@pytest.mark.slow  # 45 runs of 1.6 s: ~20 s on an idle 2-core machine
def test_calibrate_to_blf_recovers_known_parameters(vehicle, event_map, tmp_path, capsys):
    _, paths = vehicle
    js = tmp_path / "cal.json"
    # the baseline (launch ramp 1.5 s, stiffness x1) away from the truth whatever the configured default
    rc, out, err = run_cli(["calibrate", "start", "--measurement", paths["blf"], "--map", event_map, "--set", DURATION,
                         "--set", "controller.launch_ramp_s=1.5",
                         "--vary", "mount.stiffness_scale=0.8:2.0", "--vary", "controller.launch_ramp_s=0.8:2.0",
                         "--maxiter", "4", "--popsize", "3", "--jobs", "2", "--quiet", "--json", str(js)], capsys)
    assert rc == 0, err
    doc = json.loads(js.read_text())
    best = doc["best"]["set"]
    for key, truth in KNOWN.items():
        assert best[key] == pytest.approx(truth, rel=0.05), (key, best[key], truth)
    assert doc["best"]["cost"] < 0.1 * doc["baseline"]["cost"]
    assert doc["provenance"]["measurement"] == paths["blf"]
    assert "mount:\n  stiffness_scale: {value: " in out
    print({k: (best[k], truth, best[k] / truth - 1) for k, truth in KNOWN.items()})


@pytest.mark.parametrize("case", ["no_scenario", "too_short", "target_too", "scenario_without_measurement",
                                  "unknown_signal"])
def test_calibrate_measurement_bad_input(vehicle, event_map, tmp_path, capsys, case):
    _, paths = vehicle
    js = tmp_path / "cal.json"
    argv = ["calibrate", "start", "--measurement", paths["blf"], "--map", event_map, "--set", DURATION,
            "--vary", "mount.stiffness_scale=0.8:2.0", "--maxiter", "0", "--popsize", "1", "--jobs", "1",
            "--quiet", "--json", str(js), "--refine", "0"]
    if case == "no_scenario":
        argv.remove("start")
    elif case == "too_short":
        argv[argv.index(DURATION)] = "scenario.duration_s=3.0"
    elif case == "target_too":
        argv += ["--target", "start.launch.6dof=54"]
    elif case == "scenario_without_measurement":
        i = argv.index("--measurement")
        del argv[i:i + 4]
    elif case == "unknown_signal":
        argv += ["--signal", "speed"]
    rc, out, err = run_cli(argv, capsys)
    assert rc == 2, (out, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("dct-mount-sim: error: "), err
    assert not js.exists()
    want = {"no_scenario": "give the SCENARIO", "too_short": "shorter than the scenario", "target_too": "--target",
            "scenario_without_measurement": "a SCENARIO is for --measurement", "unknown_signal": "--signal speed"}
    assert want[case] in lines[0]


_MDF4_BEST: dict[str, float] = {}


@pytest.mark.parametrize("where", [["--jobs", "2"], ["--dask", "local:2"]], ids=["jobs", "dask"])
def test_calibrate_to_mdf4_recovers_the_launch_ramp(vehicle, event_map, tmp_path, capsys, where):
    _, paths = vehicle
    js = tmp_path / "cal.json"
    rc, out, err = run_cli(["calibrate", "start", "--measurement", paths["mdf"], "--map", event_map, "--set", DURATION,
                         "--set", "mount.stiffness_scale=1.3", "--vary", "controller.launch_ramp_s=0.8:2.0",
                         "--signal", "engine_speed", "--maxiter", "2", "--popsize", "3", *where, "--quiet",
                         "--json", str(js)], capsys)
    assert rc == 0, err
    doc = json.loads(js.read_text())
    truth = KNOWN["controller.launch_ramp_s"]
    best = doc["best"]["set"]["controller.launch_ramp_s"]
    assert best == pytest.approx(truth, rel=0.05)
    assert doc["weights"] == {"engine_speed": 1.0}
    # the cluster path gives the local result bit for bit
    _MDF4_BEST.setdefault("value", best)
    assert best == _MDF4_BEST["value"]
