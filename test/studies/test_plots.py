"""plot: PNG figures from runs, from a simulate CSV and from an MCAP recording; demo hook."""

from __future__ import annotations

import os

import pytest

from dct_mount_sim.testing.cli import SHORT, assert_png, run_cli

FIGURES = ("clutch_speeds", "jerk", "mount_forces", "total_force", "engine_torque", "comfort", "overview")


def test_plot_runs_with_and_without_mount(tmp_path, capsys):
    rc, out, err = run_cli(["plot", "start", "--set", SHORT, "--out", str(tmp_path / "figs"), "--jobs", "2"], capsys)
    assert rc == 0, err
    for name in FIGURES:
        assert_png(tmp_path / "figs" / f"start_{name}.png")
    assert out.count("plot: ") == len(FIGURES)
    assert not [f for f in os.listdir(tmp_path / "figs") if f.startswith(".tmp-")]


def test_plot_from_simulate_csv(tmp_path, capsys):
    csv = tmp_path / "run.csv"
    rc, _, err = run_cli(["simulate", "start", "--set", SHORT, "--csv", str(csv)], capsys)
    assert rc == 0, err
    rc, out, err = run_cli(["plot", "--csv", str(csv), "start", "--set", SHORT, "--out", str(tmp_path)], capsys)
    assert rc == 0, err
    for name in FIGURES:
        assert_png(tmp_path / f"run_{name}.png")


def test_plot_bad_csv(tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_text("a,b\n1,x\n")
    rc, _, err = run_cli(["plot", "--csv", str(bad), "--out", str(tmp_path)], capsys)
    assert rc == 2 and "--csv" in err and len(err.strip().splitlines()) == 1


def test_plot_from_mcap_with_missing_topics(tmp_path, capsys):
    pytest.importorskip("rclpy", reason="rclpy (ROS 2 Python) not installed")
    from geometry_msgs.msg import Vector3Stamped, WrenchStamped
    from sensor_msgs.msg import JointState

    from dct_mount_sim.recording.bag_writer import BagWriter

    bag = tmp_path / "bag"
    with BagWriter(bag) as w:
        for i in range(400):
            t = i * 2_000_000  # 2 ms
            sec, nsec = divmod(t, 1_000_000_000)
            j = Vector3Stamped()
            j.header.stamp.sec, j.header.stamp.nanosec = sec, nsec
            j.vector.x = 10.0 * ((i % 20) - 10) / 10.0
            w.write_message("/vehicle/jerk", j, t)
            f = WrenchStamped()
            f.header.stamp = j.header.stamp
            f.wrench.force.x = 100.0 * i
            w.write_message("/mount/left/wrench", f, t)
            js = JointState()
            js.header.stamp = j.header.stamp
            js.name = ["crank", "clutch_drum", "clutch1_disc", "clutch2_disc"]
            js.velocity = [80.0, 80.0, 0.1 * i, 0.05 * i]
            w.write_message("/driveline/joint_states", js, t)
    out_dir = tmp_path / "figs"
    rc, out, err = run_cli(["plot", "--mcap", str(bag), "--out", str(out_dir)], capsys)
    assert rc == 0, err
    assert "topics missing or empty" in err and "/mount/rear/wrench" in err
    for name in ("jerk", "clutch_speeds", "mount_forces", "overview"):
        assert_png(out_dir / f"bag_{name}.png")
    assert not (out_dir / "bag_total_force.png").exists()  # no /mount/total_wrench recorded
    assert not (out_dir / "bag_comfort.png").exists()  # no /vehicle/accel recorded


def test_plot_with_without_for_demo(tmp_path):
    from dct_mount_sim.params import load_config
    from dct_mount_sim.solvers.monolithic import run_monolithic
    from dct_mount_sim.studies.plots import plot_with_without

    runs = {}
    for no_mount in (False, True):
        cfg = load_config("start", [SHORT], no_mount=no_mount)
        runs[cfg.mount_mode] = (cfg, run_monolithic(cfg))
    path = tmp_path / "start_jerk.png"
    assert plot_with_without(runs, str(path)) == str(path)
    assert_png(path)
