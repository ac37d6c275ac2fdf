"""Recorder node: in-process and as a process stopped by SIGTERM / SIGINT."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from dct_mount_sim.recording.bag_reader import BagReader
from dct_mount_sim.recording.topics import DEFAULT_TOPICS

pytestmark = pytest.mark.ros

REPO = Path(__file__).resolve().parents[2]
MATCH_LIMIT_S = 30.0  # generous bound on discovery so a broken setup fails instead of hanging


def spin_until(executor, predicate, what: str, limit_s: float = MATCH_LIMIT_S) -> None:
    """Spin ``executor`` until ``predicate()``; fail (not hang) if it never becomes true."""
    deadline = time.monotonic() + limit_s
    while not predicate():
        if time.monotonic() > deadline:
            pytest.fail(f"gave up waiting for {what}")
        executor.spin_once(timeout_sec=0.02)


def clock_msg(ns: int):
    from rosgraph_msgs.msg import Clock

    c = Clock()
    c.clock.sec, c.clock.nanosec = divmod(ns, 1_000_000_000)
    return c


def test_default_topics_have_installed_types():
    from dct_mount_sim.recording import msgdefs

    assert len(DEFAULT_TOPICS) == 14
    for topic, type_name in DEFAULT_TOPICS.items():
        assert topic.startswith("/")
        msgdefs.get_message_class(type_name)
        assert msgdefs.definition(type_name)[1].startswith("RIHS01_")


def test_in_process_recorder_with_sim_time(ros_context, tmp_path):
    import rclpy
    from geometry_msgs.msg import Vector3Stamped
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from sensor_msgs.msg import JointState

    from dct_mount_sim.ros.recorder_node import Recorder

    rec = Recorder(context=ros_context, parameter_overrides=[
        Parameter("use_sim_time", Parameter.Type.BOOL, True),
        Parameter("output_dir", Parameter.Type.STRING, str(tmp_path)),
        Parameter("bag_name", Parameter.Type.STRING, "run"),
    ])
    pub_node = rclpy.create_node("test_publisher", context=ros_context)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(rec)
    ex.add_node(pub_node)
    try:
        clock_pub = pub_node.create_publisher(type(clock_msg(0)), "/clock", 10)
        jerk_pub = pub_node.create_publisher(Vector3Stamped, "/vehicle/jerk", 10)
        cmd_pub = pub_node.create_publisher(JointState, "/dct/gear_command", 10)
        silent_pub = pub_node.create_publisher(JointState, "/engine/torque", 10)  # never publishes
        pubs = (clock_pub, jerk_pub, cmd_pub, silent_pub)
        spin_until(ex, lambda: all(p.get_subscription_count() >= 1 for p in pubs), "recorder subscriptions")
        clocks = [2_000_000_000 + k * 1_000_000 for k in range(1, 21)]
        for k, t in enumerate(clocks):
            clock_pub.publish(clock_msg(t))
            # let the recorder's time source see this clock before the data (lockstep-like)
            spin_until(ex, lambda t=t: rec.get_clock().now().nanoseconds == t, "sim time update")
            m = Vector3Stamped()
            m.header.stamp = clock_msg(t).clock
            m.vector.x = float(k)
            jerk_pub.publish(m)
            if k % 5 == 0:
                cmd = JointState(name=["gear"], position=[float(k // 5 + 1)])
                cmd_pub.publish(cmd)
            # and let it write the data before the next clock (lockstep-like)
            spin_until(ex, lambda k=k: rec.writer.topics.get("/vehicle/jerk") is not None
                       and rec.writer.topics["/vehicle/jerk"].message_count == k + 1, "jerk recorded")
        spin_until(ex, lambda: rec.writer.topics.get("/vehicle/jerk") is not None
                   and rec.writer.topics["/vehicle/jerk"].message_count == 20
                   and rec.writer.topics.get("/dct/gear_command") is not None
                   and rec.writer.topics["/dct/gear_command"].message_count == 4, "all messages recorded")
    finally:
        rec.destroy_node()  # closes the bag
        pub_node.destroy_node()
        ex.shutdown()
    assert rec.closed
    with BagReader(tmp_path / "run") as bag:
        assert not bag.truncated
        jerk = list(bag.messages(topics=["/vehicle/jerk"]))
        assert [m.message.vector.x for m in jerk] == [float(k) for k in range(20)]
        # log time = sim time of the recorder's clock when the message arrived
        assert [m.log_time_ns for m in jerk] == clocks
        assert [m.message.header.stamp.sec * 10**9 + m.message.header.stamp.nanosec for m in jerk] == clocks
        assert all(m.publish_time_ns == m.log_time_ns for m in jerk)  # rosbags keeps one time per message
        gears = [m.message.position[0] for m in bag.messages(topics=["/dct/gear_command"])]
        assert gears == [1.0, 2.0, 3.0, 4.0]
        assert bag.topics["/dct/gear_command"].type_name == "sensor_msgs/msg/JointState"
        clock_count = bag.topics["/clock"].message_count
        assert 1 <= clock_count <= 20
        # offered QoS recorded from the graph: the test publisher's reliable profile
        assert bag.topics["/vehicle/jerk"].qos_profiles[0]["reliability"] == "reliable"
        # a topic with a publisher but no message is listed with count 0; one without is absent
        assert bag.topics["/engine/torque"].message_count == 0
        assert bag.metadata["topics_with_message_count"][-1]["topic_metadata"]["name"] == "/engine/torque"
        assert "/sim/status" not in bag.topics


def test_graph_type_lookup_for_topics_without_types(ros_context, tmp_path):
    import rclpy
    from geometry_msgs.msg import Point, PointStamped
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter

    from dct_mount_sim.ros.recorder_node import Recorder

    rec = Recorder(context=ros_context, parameter_overrides=[
        Parameter("topics", Parameter.Type.STRING_ARRAY, ["/custom/point", "/vehicle/jerk"]),
        Parameter("output_dir", Parameter.Type.STRING, str(tmp_path)),
        Parameter("bag_name", Parameter.Type.STRING, "lookup"),
    ])
    pub_node = rclpy.create_node("point_publisher", context=ros_context)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(rec)
    ex.add_node(pub_node)
    try:
        assert "/vehicle/jerk" in rec._subs and "/custom/point" not in rec._subs  # known vs unknown type
        pub = pub_node.create_publisher(PointStamped, "/custom/point", 10)
        spin_until(ex, lambda: pub.get_subscription_count() >= 1, "graph lookup and subscription")
        for i in range(3):
            pub.publish(PointStamped(point=Point(x=float(i))))
        spin_until(ex, lambda: rec.writer.message_count == 3, "3 messages")
    finally:
        rec.destroy_node()
        pub_node.destroy_node()
        ex.shutdown()
    with BagReader(tmp_path / "lookup") as bag:
        assert bag.topics["/custom/point"].type_name == "geometry_msgs/msg/PointStamped"
        assert [m.message.point.x for m in bag.messages()] == [0.0, 1.0, 2.0]


def test_bad_parameters_are_one_line_errors(ros_context, tmp_path):
    from rclpy.parameter import Parameter

    from dct_mount_sim.ros.recorder_node import Recorder

    cases = [
        ([Parameter("topics", Parameter.Type.STRING_ARRAY, ["/a", "/b"]),
          Parameter("topic_types", Parameter.Type.STRING_ARRAY, ["std_msgs/msg/String"])], "2"),
        ([Parameter("topics", Parameter.Type.STRING_ARRAY, ["/a"]),
          Parameter("topic_types", Parameter.Type.STRING_ARRAY, ["std_msgs/msg/NoSuch"])], "NoSuch"),
        ([Parameter("topics", Parameter.Type.STRING_ARRAY, ["/a", "/a"])], "duplicate"),
    ]
    for i, (params, needle) in enumerate(cases):
        params = params + [Parameter("output_dir", Parameter.Type.STRING, str(tmp_path)),
                           Parameter("bag_name", Parameter.Type.STRING, f"bad{i}")]
        with pytest.raises(ValueError) as exc:
            Recorder(context=ros_context, parameter_overrides=params)
        assert needle in str(exc.value) and "\n" not in str(exc.value)
        assert not (tmp_path / f"bad{i}").exists()


def test_main_refuses_non_empty_bag_dir(ros_domain, tmp_path, capsys):
    from dct_mount_sim.ros.recorder_node import main

    (tmp_path / "taken").mkdir()
    (tmp_path / "taken" / "keep.txt").write_text("x")
    rc = main(["--ros-args", "-p", f"output_dir:={tmp_path}", "-p", "bag_name:=taken"])
    assert rc == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err and err[-1].startswith("recorder: ") and "not empty" in err[-1]
    assert os.listdir(tmp_path / "taken") == ["keep.txt"]


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_recorder_process_stops_on_signal_with_valid_bag(ros_context, tmp_path, sig):
    import rclpy
    from geometry_msgs.msg import WrenchStamped
    from rclpy.duration import Duration
    from rclpy.executors import SingleThreadedExecutor

    env = dict(os.environ)
    proc = subprocess.Popen(
        [sys.executable, "-m", "dct_mount_sim.ros.recorder_node", "--ros-args",
         "-p", "use_sim_time:=true", "-p", f"output_dir:={tmp_path}", "-p", "bag_name:=proc"],
        cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    node = rclpy.create_node("signal_test_publisher", context=ros_context)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(node)
    try:
        # depth 1000: a burst must not evict samples the recorder has not acknowledged yet
        clock_pub = node.create_publisher(type(clock_msg(0)), "/clock", 1000)
        w_pub = node.create_publisher(WrenchStamped, "/mount/total_wrench", 1000)

        def matched():
            if proc.poll() is not None:
                pytest.fail(f"recorder exited early: {proc.communicate()[1]}")
            return clock_pub.get_subscription_count() >= 1 and w_pub.get_subscription_count() >= 1

        spin_until(ex, matched, "recorder process subscriptions")
        clocks = [5_000_000_000 + k * 1_000_000 for k in range(1, 31)]
        for k, t in enumerate(clocks):
            clock_pub.publish(clock_msg(t))
            w = WrenchStamped()
            w.wrench.force.x = float(k)
            w_pub.publish(w)
        assert w_pub.wait_for_all_acked(Duration(seconds=MATCH_LIMIT_S))  # in the recorder's queue
        proc.send_signal(sig)
        try:
            _out, err = proc.communicate(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            pytest.fail("recorder did not exit after the signal")
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        node.destroy_node()
        ex.shutdown()
    assert proc.returncode == 0, err
    bag_dir = tmp_path / "proc"
    assert (bag_dir / "metadata.yaml").is_file()
    from mcap.reader import make_reader

    with open(bag_dir / "proc.mcap", "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None and summary.statistics is not None and summary.chunk_indexes
    with BagReader(bag_dir) as bag:
        assert not bag.truncated
        forces = [m.message.wrench.force.x for m in bag.messages(topics=["/mount/total_wrench"])]
        assert forces == [float(k) for k in range(30)]  # all acknowledged messages, in order
        times = [m.log_time_ns for m in bag.messages(topics=["/mount/total_wrench"])]
        assert all(t == 0 or t in clocks for t in times)  # sim time (0 before the first /clock)
        assert times == sorted(times)
        assert bag.metadata["message_count"] == bag.message_count


CRASHING_RECORDER = """
import sys
from dct_mount_sim.ros import recorder_node as rn

original = rn.Recorder._on_message

def failing(self, topic, data, info):
    original(self, topic, data, info)
    raise RuntimeError("callback failed on purpose")

rn.Recorder._on_message = failing
sys.exit(rn.main(sys.argv[1:]))
"""


def test_exception_in_callback_still_closes_the_bag(ros_context, tmp_path):
    import rclpy
    from geometry_msgs.msg import Vector3Stamped
    from rclpy.executors import SingleThreadedExecutor

    proc = subprocess.Popen(
        [sys.executable, "-c", CRASHING_RECORDER, "--ros-args", "-p", f"output_dir:={tmp_path}",
         "-p", "bag_name:=crash"],
        cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    node = rclpy.create_node("crash_test_publisher", context=ros_context)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(node)
    try:
        pub = node.create_publisher(Vector3Stamped, "/vehicle/jerk", 10)
        spin_until(ex, lambda: pub.get_subscription_count() >= 1 or proc.poll() is not None,
                   "recorder subscription")
        pub.publish(Vector3Stamped())
        try:
            _out, err = proc.communicate(timeout=MATCH_LIMIT_S)
        except subprocess.TimeoutExpired:
            proc.kill()
            pytest.fail("recorder did not stop after the callback exception")
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        node.destroy_node()
        ex.shutdown()
    assert proc.returncode != 0 and "callback failed on purpose" in err
    with BagReader(tmp_path / "crash") as bag:
        assert not bag.truncated
        assert bag.topics["/vehicle/jerk"].message_count == 1


def test_driver_reports_progress_while_clock_repeats_keep_waking_it(ros_context, tmp_path):
    """The lockstep stall seen once in CI: an external controller's first ticks (the followed
    topic) were missed, and the 0.1 s /clock repeats of the stalled run ended every wait of the
    recorder driver, which then never counted itself idle and never reported the newest stamp
    it held on the other topics. /clock every 30 ms here: the driver must still report it."""
    import rclpy
    from geometry_msgs.msg import WrenchStamped
    from rclpy.executors import SingleThreadedExecutor
    from sensor_msgs.msg import JointState

    from dct_mount_sim.ros import topics as T

    proc = subprocess.Popen(
        [sys.executable, "-m", "dct_mount_sim.ros.recorder_driver", "--ros-args",
         "-p", "use_sim_time:=true", "-p", f"output_dir:={tmp_path}", "-p", "bag_name:=quiet"],
        cwd=REPO, env=dict(os.environ), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    node = rclpy.create_node("quiet_test", context=ros_context)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(node)
    reported = []
    try:
        clock_pub = node.create_publisher(type(clock_msg(0)), "/clock", 1000)
        w_pub = node.create_publisher(WrenchStamped, "/mount/total_wrench", 1000)
        node.create_subscription(
            JointState, T.PROGRESS_TOPIC,
            lambda m: reported.append(m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec),
            T.progress_qos())

        def matched():
            if proc.poll() is not None:
                pytest.fail(f"recorder driver exited early: {proc.communicate()[1]}")
            return clock_pub.get_subscription_count() >= 1 and w_pub.get_subscription_count() >= 1 and reported

        spin_until(ex, matched, "recorder driver subscriptions and its first heartbeat")
        stamp_ns = 50_000_000  # tick 50 of 1 ms; nothing is ever published on the followed topic
        w = WrenchStamped()
        w.header.stamp.sec, w.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
        deadline = time.monotonic() + 10.0
        next_clock = next_wrench = time.monotonic()
        while max(reported) < stamp_ns and time.monotonic() < deadline:
            now = time.monotonic()
            if now >= next_clock:  # a stalled run's /clock repeats, faster than 0.1 s
                clock_pub.publish(clock_msg(0))
                next_clock += 0.03
            if now >= next_wrench:  # the same message again every 0.25 s (> QUIET_S): a copy sent
                w_pub.publish(w)    # before the recorder's reader had matched is not lost
                next_wrench += 0.25
            ex.spin_once(timeout_sec=0.005)
        assert max(reported) >= stamp_ns, f"progress stayed at {max(reported)} ns"
    finally:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.communicate(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        node.destroy_node()
        ex.shutdown()
    assert proc.returncode == 0
