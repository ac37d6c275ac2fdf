"""Failure paths: missing participant, killed node, SIGTERM, bad input, external controller."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest
from ros_helpers import TESTING, assert_bit_identical, dummy_reference, wait_for_clock, wait_or_stop

from dct_mount_sim.launch import LaunchError, start

pytestmark = pytest.mark.ros


def test_missing_participant_times_out_naming_it(domain_id):
    h = start("dummy", backend=TESTING, overrides=["scenario.duration_s=0.2"], record=False,
              domain_id=domain_id, without=("shift_controller",), timeout_s=5.0, startup_timeout_s=5.0)
    rc = wait_or_stop(h, 60)
    assert rc != 0
    assert "shift_controller" in h.error
    assert "no publisher of it discovered" in h.error  # nobody publishes /dct/clutch_command
    assert all(c.proc.poll() is not None for c in h.children)


def test_external_controller_fills_the_slot(domain_id):
    """Without shift_controller the lockstep waits; an outside process provides it."""
    ov = ["scenario.duration_s=0.2"]
    h = start("dummy", backend=TESTING, overrides=ov, record=False, domain_id=domain_id,
              without=("shift_controller",), keep_run_dir=True, timeout_s=30.0)
    extra = h.run_dir / "external.yaml"
    extra.write_text(f"/shift_controller:\n  ros__parameters:\n    results_dir: '{h.results_dir}'\n")
    ext = subprocess.Popen([sys.executable, "-m", "dct_mount_sim.ros.single_process", "--units", "shift_controller",
                            "--ros-args", "--params-file", str(h.run_dir / "params.yaml"),
                            "--params-file", str(extra)],
                           env=dict(os.environ, ROS_DOMAIN_ID=str(domain_id)))
    try:
        rc = wait_or_stop(h, 120)
        assert ext.wait(timeout=30) == 0
    finally:
        if ext.poll() is None:
            ext.kill()
    assert rc == 0, h.error
    assert_bit_identical(h.results_dir, dummy_reference(ov))


def test_killed_node_stops_the_run_naming_it(domain_id, tmp_path):
    """kill -9 of one node: the launcher stops the rest, names it, the bag is closed validly."""
    from dct_mount_sim.recording.bag_reader import bag_info

    h = start("dummy", backend=TESTING, overrides=["scenario.duration_s=600"], record=True,
              record_dir=str(tmp_path / "bag"), domain_id=domain_id, rtf=1.0, timeout_s=30.0)
    try:
        assert wait_for_clock(domain_id, 0.3, handle=h), f"the run did not start: {h.error}"
        assert h.poll() is None  # running
        victim = next(c for c in h.children if c.name == "driveline")
        victim.proc.kill()
        rc = wait_or_stop(h, 30)
    finally:
        h.stop()
    assert rc != 0
    assert "driveline" in h.error and "SIGKILL" in h.error
    assert all(c.proc.poll() is not None for c in h.children)
    info = bag_info(tmp_path / "bag")
    assert not info["truncated"] and info["topics"]["/vehicle/jerk"]["count"] > 0


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT], ids=["SIGTERM", "SIGINT"])
def test_signal_on_launcher_stops_everything(domain_id, tmp_path, signum):
    """The CLI launcher gets SIGTERM or SIGINT (Ctrl-C) mid-run: every child exits, status
    128 + signal, valid bag."""
    from dct_mount_sim.recording.bag_reader import bag_info

    cmd = [sys.executable, "-m", "dct_mount_sim.launch", "dummy", "--backend", TESTING,
           "--record-dir", str(tmp_path / "bag"),
           "--set", "scenario.duration_s=600", "--rtf", "1", "--domain-id", str(domain_id)]
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert wait_for_clock(domain_id, 0.3), "the run did not start"
    children = _children_of(p.pid)
    assert children, "launcher started no node process"
    p.send_signal(signum)
    try:
        out, err = p.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        p.kill()
        raise
    assert p.returncode == 128 + signum, err
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and any(_alive(c) for c in children):
        time.sleep(0.05)
    assert not any(_alive(c) for c in children)
    info = bag_info(tmp_path / "bag")
    assert not info["truncated"] and info["topics"]["/vehicle/jerk"]["count"] > 0


def _children_of(pid: int) -> list[int]:
    out = []
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                with open(f"/proc/{d}/stat") as f:
                    if int(f.read().rsplit(")", 1)[1].split()[1]) == pid:
                        out.append(int(d))
            except (OSError, ValueError, IndexError):
                pass
    return out


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


@pytest.mark.parametrize("kwargs,word", [
    ({"scenario": "no_such_scenario"}, "scenario"),
    ({"scenario": "dummy", "overrides": ["bogus.key=1"]}, "bogus.key"),
    ({"scenario": "dummy", "without": ("gearbox",)}, "without"),
    ({"scenario": "dummy", "rtf": -1.0}, "rtf"),
    ({"scenario": "dummy", "discovery": "galaxy"}, "discovery"),
    ({"scenario": "dummy", "domain_id": 999}, "domain_id"),
])
def test_bad_launch_arguments_fail_before_start(kwargs, word):
    with pytest.raises(LaunchError) as exc:
        start(backend=TESTING, record=False, **kwargs)
    msg = str(exc.value)
    assert word in msg and "\n" not in msg


def test_bad_node_parameter_one_line_error(domain_id):
    p = subprocess.run([sys.executable, "-m", "dct_mount_sim.ros.nodes.engine_node", "--ros-args",
                        "-p", f"backend:={TESTING}", "-p", "scenario:=dummy", "-p", "lead_ticks:=0"],
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "lead_ticks" in lines[0], p.stderr


def test_launch_cli_bad_scenario_exit_2():
    p = subprocess.run([sys.executable, "-m", "dct_mount_sim.launch", "nope", "--no-record"],
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 2
    assert len(p.stderr.strip().splitlines()) == 1 and "scenario" in p.stderr


def test_hung_node_times_out_naming_it(domain_id):
    """A node that stops answering (SIGSTOP): the lockstep times out and the error names it."""
    h = start("dummy", backend=TESTING, overrides=["scenario.duration_s=600"], record=False,
              domain_id=domain_id, rtf=1.0, timeout_s=5.0)
    victim = next(c for c in h.children if c.name == "mount_vehicle")
    try:
        assert wait_for_clock(domain_id, 0.3, handle=h), f"the run did not start: {h.error}"
        victim.proc.send_signal(signal.SIGSTOP)
        rc = wait_or_stop(h, 60)
    finally:
        if victim.proc.poll() is None:
            victim.proc.send_signal(signal.SIGCONT)
        h.stop()
    assert rc != 0
    assert "mount_vehicle" in h.error
    assert all(c.proc.poll() is not None for c in h.children)


def test_remapping_works(domain_id):
    """A global remap of a lockstep topic (-r) applies to publisher and subscriber alike."""
    import yaml

    ov = ["scenario.duration_s=0.1"]
    h = start("dummy", backend=TESTING, overrides=ov, record=False, domain_id=domain_id, without=("driver",),
              keep_run_dir=True, timeout_s=30.0)
    # the launched nodes read /cosim/driver/outputs; an outside driver publishes it under another
    # name and is remapped back
    extra = h.run_dir / "driver.yaml"
    extra.write_text(yaml.safe_dump({"/driver": {"ros__parameters": {"results_dir": str(h.results_dir),
                                                                     "topics.driver_outputs": "/elsewhere"}}}))
    ext = subprocess.Popen([sys.executable, "-m", "dct_mount_sim.ros.single_process", "--units", "driver",
                            "--ros-args", "--params-file", str(h.run_dir / "params.yaml"), "--params-file",
                            str(extra), "-r", "/elsewhere:=/cosim/driver/outputs"],
                           env=dict(os.environ, ROS_DOMAIN_ID=str(domain_id)))
    try:
        rc = wait_or_stop(h, 120)
        assert ext.wait(timeout=30) == 0
    finally:
        if ext.poll() is None:
            ext.kill()
    assert rc == 0, h.error
    assert_bit_identical(h.results_dir, dummy_reference(ov))
