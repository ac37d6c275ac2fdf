"""Exclusive commands and one node set per domain: an intruding publisher on a command topic
stops the run naming both nodes and the topic; a second launch on the same ROS domain refuses to
start (the launcher's domain lock) and leaves the first one alone."""

from __future__ import annotations

import threading
import time

import pytest
from ros_helpers import TESTING, wait_for_clock, wait_or_stop

pytestmark = [pytest.mark.ros, pytest.mark.e2e]


def _intruder(domain_id: int, stop: threading.Event, sent: list) -> None:
    """Publish /dct/clutch_command (transient local, like the controller) until ``stop``."""
    import rclpy
    from rclpy.context import Context
    from sensor_msgs.msg import JointState

    from dct_mount_sim.ros import topics as T

    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain_id)
    try:
        node = rclpy.create_node("intruder", context=ctx)
        pub = node.create_publisher(JointState, "/dct/clutch_command", T.port_qos())
        while not stop.is_set():
            msg = JointState(name=["clutch1", "clutch2"], effort=[15000.0, 15000.0])
            pub.publish(msg)
            sent[0] += 1
            time.sleep(0.05)
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)


def test_second_publisher_on_a_command_topic_stops_the_run(domain_id):
    from dct_mount_sim.launch import start

    h = start("dummy", backend=TESTING, overrides=["scenario.duration_s=600"], record=False, rtf=1.0,
              domain_id=domain_id, timeout_s=20.0)
    stop, sent = threading.Event(), [0]
    th = threading.Thread(target=_intruder, args=(domain_id, stop, sent), daemon=True)
    try:
        assert wait_for_clock(domain_id, 0.2, handle=h), f"the run did not start: {h.error}"
        th.start()
        rc = wait_or_stop(h, 60)
    finally:
        stop.set()
        th.join(10)
        if h.returncode is None:
            h.stop()
    assert rc == 1
    line = h.error
    assert "\n" not in line.strip()
    assert "/dct/clutch_command" in line and "'intruder'" in line and "'shift_controller'" in line, line
    assert "driveline" in line  # the consumer that saw it


def test_second_launch_on_the_same_domain_refuses_and_the_first_finishes(domain_id, tmp_path):
    from dct_mount_sim.launch import DomainTaken, start

    a = start("dummy", backend=TESTING, overrides=["scenario.duration_s=4"], rtf=1.0, domain_id=domain_id,
              timeout_s=20.0, record_dir=str(tmp_path / "a"))
    try:
        assert wait_for_clock(domain_id, 0.3, handle=a), f"the first run did not start: {a.error}"
        with pytest.raises(DomainTaken) as err:
            start("dummy", backend=TESTING, overrides=["scenario.duration_s=4"], rtf=1.0, domain_id=domain_id,
                  timeout_s=20.0, record=False)
        rc_a = wait_or_stop(a, 120)
    finally:
        if a.returncode is None:
            a.stop()
    assert f"another node set runs on ROS_DOMAIN_ID {domain_id}" in str(err.value), err.value
    assert rc_a == 0, a.error
    assert a.result["recording_complete"] is True, a.result.get("recording_short")
    # the run is over: the domain is free for the next launch
    b = start("dummy", backend=TESTING, overrides=["scenario.duration_s=0.05"], domain_id=domain_id,
              timeout_s=20.0, record=False)
    assert wait_or_stop(b, 60) == 0, b.error
