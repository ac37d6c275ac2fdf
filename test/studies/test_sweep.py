"""sweep: JSON structure, failed cases, CLI exit codes and one-line errors, executors."""

from __future__ import annotations

import json

import pytest

from dct_mount_sim.driveability import DRIVE_KEYS, load_rating_config
from dct_mount_sim.studies.runner import InlineExecutor
from dct_mount_sim.studies.sweep import run_sweep
from dct_mount_sim.testing.cli import SHORT, assert_png, run_cli

METRIC_KEYS = {"jerk_amplitude_m_s3", "jerk_max_abs_m_s3", "jerk_dominant_hz", "jerk_rms_m_s3",
               *DRIVE_KEYS, "rating", *(f"score_{k}" for k in load_rating_config() if not k.startswith("_"))}


def test_sweep_cli_json_plot_and_failed_case(tmp_path, capsys):
    js, png = tmp_path / "sweep.json", tmp_path / "sweep.png"
    rc, out, err = run_cli(["sweep", "start", "--vary", "mount.stiffness_scale=-1,1/3,3", "--set", SHORT,
                            "--jobs", "2", "--json", str(js), "--plot", str(png)], capsys)
    assert rc == 0, err
    doc = json.loads(js.read_text())
    assert doc["scenario"] == "start" and doc["mount"] == "6dof"
    assert doc["vary"] == {"mount.stiffness_scale": [-1.0, pytest.approx(1 / 3), 3.0]}
    cases = doc["cases"]
    assert [c["set"]["mount.stiffness_scale"] for c in cases] == [-1.0, pytest.approx(1 / 3), 3.0]
    # the negative stiffness fails validation; the other cases are kept
    assert "metrics" not in cases[0] and "mount.stiffness_scale" in cases[0]["error"]
    assert cases[0]["error"].startswith("ConfigError:") and "\n" not in cases[0]["error"]
    for c in cases[1:]:
        assert "error" not in c
        assert c["metrics"] and all(set(m) == METRIC_KEYS for m in c["metrics"].values())
        assert len(c["modes_hz"]) == 6
    # robust physics direction: stiffer mounts, higher mount modes
    assert min(cases[2]["modes_hz"]) > min(cases[1]["modes_hz"])
    assert "sweep start" in err and "3/3 cases" in err  # progress on stderr
    assert "FAILED: ConfigError" in out
    assert_png(png)


def test_metrics_match_simulate(tmp_path, capsys):
    """A sweep case reports exactly what ``simulate --json`` reports for the same settings."""
    js = tmp_path / "sim.json"
    rc, _, err = run_cli(["simulate", "start", "--set", SHORT, "--set", "mount.damping_scale=2", "--json", str(js)],
                         capsys)
    assert rc == 0, err
    res = run_sweep("start", {"mount.damping_scale": [2]}, overrides=[SHORT], executor=InlineExecutor(),
                    progress=False)
    assert res.cases[0]["metrics"] == json.loads(js.read_text())["metrics"]


def test_simulation_error_is_reported_not_lost(monkeypatch):
    """A case whose run raises SimulationError (unstable value) becomes an error entry."""
    from dct_mount_sim.solvers import monolithic

    real = monolithic.run_monolithic

    def flaky(cfg, progress=None):
        if cfg.mount.damping_scale > 2:
            raise monolithic.SimulationError("state became non-finite at t = 0.0100 s in subsystem 'mount_vehicle'")
        return real(cfg, progress)

    monkeypatch.setattr(monolithic, "run_monolithic", flaky)
    res = run_sweep("start", ["mount.damping_scale=1,3"], overrides=[SHORT, "scenario.duration_s=0.6"],
                    executor=InlineExecutor(), progress=False)
    ok, bad = res.cases
    assert "metrics" in ok and bad["error"].startswith("SimulationError: state became non-finite")
    assert res.failed == [bad]
    assert "error" in res.to_json()["cases"][1] and "signals" not in res.to_json()["cases"][0]


def test_all_cases_failed_exits_1(tmp_path, capsys):
    js = tmp_path / "s.json"
    rc, out, _ = run_cli(["sweep", "start", "--vary", "solver.step_s=1e-3,2e-3", "--jobs", "1", "--quiet",
                          "--json", str(js)], capsys)
    assert rc == 1
    assert all("solver.step_s" in c["error"] for c in json.loads(js.read_text())["cases"])


@pytest.mark.parametrize("args, fragment", [
    (["--vary", "mount.stifness_scale=1,2"], "--vary mount.stifness_scale: unknown key (did you mean"),
    (["--vary", "mount.stiffness_scale="], "--vary mount.stiffness_scale: empty value list"),
    (["--vary", "mount.stiffness_scale=1,abc"], "--vary mount.stiffness_scale: 'abc' is not a number"),
    (["--vary", "mount.stiffness_scale=1", "--vary", "mount.stiffness_scale=2"], "given twice"),
    ([], "give at least one --vary"),
    (["--vary", "mount.stiffness_scale=1", "--set", "mount.nope=1"], "mount.nope: unknown key"),
    (["--vary", "mount.stiffness_scale=1", "--plot", "x.jpg"], "must end in .png"),
])
def test_bad_input_exit_2_one_line_nothing_written(tmp_path, capsys, args, fragment):
    js = tmp_path / "out.json"
    rc, out, err = run_cli(["sweep", "start", *args, "--json", str(js)], capsys)
    assert rc == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("dct-mount-sim: error: ") and fragment in lines[0]
    assert not js.exists() and list(tmp_path.iterdir()) == []


def test_process_pool_executor_is_pluggable(pool):
    res = run_sweep("start", {"mount.stiffness_scale": ["1/3", 3]}, overrides=[SHORT], executor=pool,
                    progress=False)
    assert [c["set"]["mount.stiffness_scale"] for c in res.cases] == [pytest.approx(1 / 3), 3.0]
    assert not res.failed


def test_dask_local_cluster_executor():
    distributed = pytest.importorskip("dask.distributed", reason="dask[distributed] not installed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cl, \
            distributed.Client(cl) as client:
        res = run_sweep("start", {"mount.damping_scale": ["1/3", 3]}, overrides=[SHORT, "scenario.duration_s=0.6"],
                        executor=client.get_executor(), progress=False)
    assert [c["set"]["mount.damping_scale"] for c in res.cases] == [pytest.approx(1 / 3), 3.0]
    assert not res.failed and all(c["metrics"] for c in res.cases)
