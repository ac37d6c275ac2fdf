"""`dct-mount-sim simulate` / `modes`: outputs and bad-input behaviour."""

import dataclasses
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from dct_mount_sim.cli import main
from dct_mount_sim.params import load_config
from dct_mount_sim.results import COLUMNS, read_csv
from dct_mount_sim.solvers.monolithic import SimulationError, run_monolithic


def test_simulate_writes_json_and_csv(tmp_path, capsys):
    js, cs = tmp_path / "r.json", tmp_path / "r.csv"
    rc = main(["simulate", "start", "--set", "scenario.duration_s=0.6", "--json", str(js), "--csv", str(cs)])
    assert rc == 0
    out = capsys.readouterr().out
    assert "launch" in out and "amplitude" in out
    doc = json.loads(js.read_text())
    assert doc["scenario"] == "start" and doc["mount"] == "6dof"
    assert doc["sim_time_s"] == pytest.approx(0.6)
    assert doc["wall_time_s"] > 0
    m = doc["metrics"]["launch"]
    for key in ("jerk_amplitude_m_s3", "jerk_max_abs_m_s3", "jerk_dominant_hz"):
        assert np.isfinite(m[key])
    sig = read_csv(str(cs))
    assert list(sig) == list(COLUMNS)
    assert np.allclose(np.diff(sig["time_s"]), 1e-3)  # 1 kHz
    assert len(sig["time_s"]) == 601


def test_no_mount_json(tmp_path):
    js = tmp_path / "r.json"
    assert main(["simulate", "start", "--no-mount", "--set", "scenario.duration_s=0.6", "--json", str(js)]) == 0
    assert json.loads(js.read_text())["mount"] == "rigid"


@pytest.mark.parametrize("argv, fragment", [
    (["simulate", "nosuch"], "unknown scenario 'nosuch'"),
    (["simulate", "start", "--set", "mount.stifness_scale=2"], "mount.stifness_scale: unknown key"),
    (["simulate", "start", "--set", "mount.mass_kg=-1"], "mount.mass_kg: must be > 0"),
    (["simulate", "start", "--set", "driveline.k1_n_m_per_rad=x"], "driveline.k1_n_m_per_rad: expected a number"),
    (["simulate", "start", "--set", "solver.step_s=2e-4"], "solver.step_s: 0.0002 s is larger than stable"),
])
def test_bad_input_exit_2_nothing_written(tmp_path, argv, fragment):
    js = tmp_path / "r.json"
    proc = subprocess.run([sys.executable, "-m", "dct_mount_sim.cli", *argv, "--json", str(js)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    err = proc.stderr.strip().splitlines()
    assert len(err) == 1 and fragment in err[0]
    assert not js.exists()
    assert not [p for p in os.listdir(tmp_path) if p.startswith(".tmp")]


def test_nonfinite_run_names_time_and_subsystem():
    cfg = load_config("start", ["scenario.duration_s=0.2"])
    # bypass validation on purpose: an absurd mount stiffness makes the explicit step unstable
    bad = dataclasses.replace(cfg, mount=dataclasses.replace(cfg.mount, stiffness_scale=1e9))
    with pytest.raises(SimulationError, match=r"non-finite at t = .* s in subsystem 'mount_vehicle'"):
        run_monolithic(bad)


def test_modes_json(tmp_path, capsys):
    js = tmp_path / "m.json"
    assert main(["modes", "--json", str(js)]) == 0
    doc = json.loads(js.read_text())
    assert len(doc["frequencies_hz"]) == 6
    assert sorted(doc["frequencies_hz"]) == doc["frequencies_hz"]
    stiff = tmp_path / "s.json"
    assert main(["modes", "--set", "mount.stiffness_scale=3", "--json", str(stiff)]) == 0
    ratio = np.array(json.loads(stiff.read_text())["frequencies_hz"]) / np.array(doc["frequencies_hz"])
    assert np.allclose(ratio, np.sqrt(3.0))  # all-mount scaling moves every mode by sqrt(3)


def test_modes_json_reports_mount_axes_and_layout_checks(tmp_path):
    """Per mount the position and the three stiffness axes in vehicle coordinates; the layout
    checks with pass/fail (docs/model.md): a hand-made layout inside the envelope with
    vehicle-aligned axes passes the geometric checks, a yawed torque rod fails its check."""
    layout = ["mount.left.position_m=[0.1, 0.4, 0.2]", "mount.right.position_m=[0.1, -0.4, 0.2]",
              "mount.rear.position_m=[-0.3, 0.0, -0.2]", "mount.left.orientation_rad=[0, 0, 0]",
              "mount.right.orientation_rad=[0, 0, 0]", "mount.rear.orientation_rad=[0, 0, 0]"]
    js = tmp_path / "m.json"
    assert main(["modes", "--json", str(js), *sum((["--set", s] for s in layout), [])]) == 0
    doc = json.loads(js.read_text())
    rear = doc["mounts"]["rear"]
    assert rear["position_m"] == [-0.3, 0.0, -0.2]
    assert np.allclose([a["direction"] for a in rear["axes"]], np.eye(3).T)
    assert [a["stiffness_n_per_m"] for a in rear["axes"]] == [190000.0, 10000.0, 10000.0]
    checks = {c["name"]: c for c in doc["checks"]}
    geometric = [c for n, c in checks.items() if "mode" not in n]
    assert len(geometric) == 3 * 4 + 1 and all(c["pass"] for c in geometric)
    f = doc["frequencies_hz"]
    assert checks["highest mode [Hz]"]["pass"] == (f[-1] <= 20.0)
    assert doc["checks_pass"] == all(c["pass"] for c in doc["checks"])
    # the torque rod yawed by 45 deg: its stiff axis is 45 deg off X, and off every vehicle axis
    assert main(["modes", "--json", str(js), *sum((["--set", s] for s in layout), []),
                 "--set", "mount.rear.orientation_rad=[0, 0, 0.7853981634]"]) == 0
    checks = {c["name"]: c for c in json.loads(js.read_text())["checks"]}
    rod = checks["rear (torque rod) stiff axis: angle to X [deg]"]
    assert rod["value"] == pytest.approx(45.0) and not rod["pass"]
    assert not checks["rear axes: largest angle to a vehicle axis [deg]"]["pass"]


def test_output_into_a_closed_pipe_is_no_traceback():
    """``dct-mount-sim modes | head -1``: the reader leaves early; no traceback, SIGPIPE's exit code."""
    p = subprocess.Popen([sys.executable, "-m", "dct_mount_sim.cli", "modes"], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE)
    p.stdout.close()  # the reader is gone before the first write: every write fails with EPIPE
    err = p.stderr.read()
    p.wait(timeout=120)
    assert b"Traceback" not in err and b"BrokenPipe" not in err, err.decode()
    assert err == b"" and p.returncode == 141, (p.returncode, err.decode())
