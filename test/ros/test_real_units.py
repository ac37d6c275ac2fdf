"""The ROS node set with the real units reproduces the in-process runner bit for bit."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from ros_helpers import assert_bit_identical, wait_or_stop

from dct_mount_sim.launch import start

pytestmark = pytest.mark.ros

OVERRIDES = ["scenario.duration_s=0.06"]


def _runner_reference(scenario: str, overrides) -> dict:
    """{unit: {port: (N, size)}} of run_cosim's tick outputs (= results rows 1..N)."""
    from dct_mount_sim.cosim.runner import run_cosim
    from dct_mount_sim.params import load_config

    rows: dict = {}

    def on_tick(n, new):
        for unit, ports in new.items():
            for port, v in ports.items():
                rows.setdefault(unit, {}).setdefault(port, []).append(np.array(v, dtype=float))

    run_cosim(load_config(scenario, list(overrides)), on_tick=on_tick)
    return {u: {p: np.vstack(v) for p, v in ports.items()} for u, ports in rows.items()}


@pytest.mark.parametrize("layout", [None, "per-node", "plant-clock-control"],
                         ids=["default_layout", "per_node", "plant_clock_control"])
def test_real_node_set_matches_runner(domain_id, layout):
    h = start("shift", overrides=OVERRIDES, record=False, domain_id=domain_id, layout=layout,
              keep_run_dir=True, timeout_s=60.0)
    assert wait_or_stop(h, 240) == 0, h.error
    assert_bit_identical(h.results_dir, _runner_reference("shift", OVERRIDES), rows=slice(1, None))


def test_real_node_set_in_a_grouped_layout_matches_runner(domain_id):
    h = start("shift", overrides=OVERRIDES, record=False, domain_id=domain_id, layout="plant-control",
              keep_run_dir=True, timeout_s=60.0)
    assert wait_or_stop(h, 240) == 0, h.error
    assert h.result["layout"] == [["engine", "driveline", "mount_vehicle"], ["shift_controller", "driver", "sim_clock"]]
    assert_bit_identical(h.results_dir, _runner_reference("shift", OVERRIDES), rows=slice(1, None))


def test_launch_cli_records_and_writes_json(domain_id, tmp_path):
    """Real units, recording on: valid bag with every tick of /vehicle/jerk, simulate-style JSON."""
    from dct_mount_sim.recording.bag_reader import bag_info

    bag = tmp_path / "bag"
    out = tmp_path / "run.json"
    ov = "scenario.duration_s=0.1"
    ev = "events.launch=[0.0,0.09]"
    p = subprocess.run([sys.executable, "-m", "dct_mount_sim.launch", "start", "--set", ov, "--set", ev,
                        "--record-dir", str(bag),
                        "--json", str(out), "--domain-id", str(domain_id), "--timeout", "60"],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    doc = json.loads(out.read_text())
    assert {"scenario", "mount", "sim_time_s", "wall_time_s", "metrics", "rtf", "recording"} <= set(doc)
    assert doc["scenario"] == "start" and doc["recording"] == str(bag.resolve())
    assert doc["recording_complete"] is True, doc.get("recording_missing")
    # same metrics as `simulate --runner cosim` (same jerk rows, computed the same way)
    from dct_mount_sim.cli import result_json
    from dct_mount_sim.cosim.runner import run_cosim
    from dct_mount_sim.params import load_config

    cfg = load_config("start", [ov, ev])
    expected = json.loads(json.dumps(result_json(cfg, run_cosim(cfg))["metrics"]))
    assert doc["metrics"] == expected and "launch" in expected
    assert doc["sim_time_s"] == result_json(cfg, run_cosim(cfg))["sim_time_s"]
    info = bag_info(bag)
    assert not info["truncated"]
    n = 101 + 1  # n_ticks = duration/H + 1 ticks, plus the initial outputs
    assert info["topics"]["/vehicle/jerk"]["count"] == n
    assert info["topics"]["/dct/clutch_command"]["count"] == n
    assert info["topics"]["/clock"]["count"] >= 1


def test_human_bursts_record_the_same_messages(domain_id, tmp_path):
    """``human_burst_ticks`` 7 (not a divisor of the tick count): the bag holds, per human-facing
    topic and per command topic (in the feed as well), the same CDR payloads in the same order as
    with bursts and the feed off; only log times may differ."""
    from dct_mount_sim.recording.bag_reader import BagReader
    from dct_mount_sim.ros import topics as T

    payloads = {}
    commands = [topic for topic, _f, _n in T.COMMAND_PORTS.values()]
    # (human_burst_ticks, recorder_feed, record_pace): the feed (one message per burst and node)
    # against the recorder subscribing to every human-facing topic itself; the feed taken by the
    # recorder driver and by the plain recorder node
    for burst, feed, pace in ((1, False, True), (7, True, True), (7, False, True), (7, True, False)):
        h = start("start", overrides=["scenario.duration_s=0.05"], record=True,
                  record_dir=str(tmp_path / f"bag{burst}{feed}{pace}"), domain_id=domain_id, timeout_s=60.0,
                  human_burst_ticks=burst, recorder_feed=feed, record_pace=pace)
        assert wait_or_stop(h, 240) == 0, h.error
        assert h.result["recording_complete"] is True, h.result.get("recording_missing")
        with BagReader(h.recording_path) as bag:
            assert T.FEED_TOPIC not in bag.topics
            human = [t.topic for t in T.HUMAN_TOPICS] + commands
            got = {}
            for m in bag.messages(human, raw=True):
                got.setdefault(m.topic, []).append(m.data)
        payloads[burst, feed, pace] = got
    ref = payloads[1, False, True]
    assert set(ref) == {t.topic for t in T.HUMAN_TOPICS} | set(commands)
    for topic, msgs in ref.items():
        assert len(msgs) == 52, topic  # 51 ticks (duration/H + 1) plus the initial outputs
        for case in ((7, True, True), (7, False, True), (7, True, False)):
            assert payloads[case][topic] == msgs, (case, topic)


def test_viewer_gets_every_message_of_a_recorded_run(domain_id, tmp_path):
    """A subscriber of /vehicle/jerk (``launch --wait-for /vehicle/jerk``, as a viewer's bridge)
    gets every message of a recorded run while the recorder takes them from the feed: the same
    payloads as the bag, in order."""
    import threading

    import rclpy
    from geometry_msgs.msg import Vector3Stamped
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor

    from dct_mount_sim.recording.bag_reader import BagReader
    from dct_mount_sim.ros import topics as T

    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain_id)
    got, done = [], threading.Event()
    node = rclpy.create_node("test_viewer", context=ctx)
    node.create_subscription(Vector3Stamped, "/vehicle/jerk", got.append, T.human_qos(), raw=True)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)

    def spin():
        while not done.is_set():
            ex.spin_once(timeout_sec=0.05)

    spinner = threading.Thread(target=spin, daemon=True)
    spinner.start()
    try:
        h = start("start", overrides=["scenario.duration_s=0.05"], record=True, record_dir=str(tmp_path / "bag"),
                  domain_id=domain_id, timeout_s=60.0, wait_for=["/vehicle/jerk"])
        assert wait_or_stop(h, 240) == 0, h.error
        assert h.result["recording_complete"] is True, h.result.get("recording_missing")
    finally:
        done.set()
        spinner.join(timeout=5)
        ex.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
    with BagReader(h.recording_path) as bag:
        recorded = [m.data for m in bag.messages(["/vehicle/jerk"], raw=True)]
    assert len(recorded) == 52
    assert got == recorded
