"""A passive listener that falls behind loses messages: dct_mount_sim.client counts them from the
gaps in the stamps (StampGaps) and Monitor.run ends with 3 naming the topic, not with a result
computed from part of the run."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest
from userlib import ros_domain, ros_env

from dct_mount_sim.client import StampGaps

MS = 1_000_000


def _gaps(stamps):
    g = StampGaps()
    for s in stamps:
        g.add(s)
    return g


def test_a_regular_stream_misses_nothing():
    g = _gaps(range(0, 3001 * MS, MS))
    assert (g.count, g.period_ns, g.missing) == (3001, MS, 0)


def test_dropped_messages_are_counted():
    stamps = [k * MS for k in range(3001) if not 1200 <= k < 1237 and k != 2500]
    assert _gaps(stamps).missing == 38


def test_a_period_of_ten_ticks_with_a_last_message_off_the_period_misses_nothing():
    assert _gaps([k * 10 * MS for k in range(300)] + [2995 * MS]).missing == 0


def test_a_looped_replay_and_repeats_miss_nothing():
    run = [k * MS for k in range(500)]
    assert _gaps(run + run + [run[-1]]).missing == 0


PUBLISHER = textwrap.dedent('''
    import time, rclpy
    from builtin_interfaces.msg import Time
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from geometry_msgs.msg import Vector3Stamped
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    rclpy.init()
    node = rclpy.create_node("gappy_player")
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    pub = node.create_publisher(Vector3Stamped, "/vehicle/jerk", qos)
    status = node.create_publisher(DiagnosticArray, "/sim/status", 10)
    t_end = time.monotonic() + 20
    while (pub.get_subscription_count() < 1 or status.get_subscription_count() < 1) and time.monotonic() < t_end:
        time.sleep(0.05)
    for k in range(100):
        if 50 <= k < 60:
            continue
        m = Vector3Stamped()
        m.header.stamp = Time(sec=0, nanosec=k * 1_000_000)
        pub.publish(m)
    time.sleep(0.5)
    done = DiagnosticArray(status=[DiagnosticStatus(name="sim_clock", message="finished", level=DiagnosticStatus.OK)])
    status.publish(done)
    pub.wait_for_all_acked(rclpy.duration.Duration(seconds=2))
    time.sleep(1.0)
''')

MONITOR = textwrap.dedent('''
    import sys
    from geometry_msgs.msg import Vector3Stamped
    from dct_mount_sim.client import Monitor
    class M(Monitor):
        topics = {"/vehicle/jerk": Vector3Stamped}
        n = 0
        def on_message(self, topic, msg, t):
            self.n += 1
    m = M(timeout_s=30)
    code = m.run()
    print(code, m.n, m.missing, m.end_reason)
''')


@pytest.mark.ros
def test_monitor_that_lost_messages_ends_with_3_naming_the_topic():
    with ros_domain() as domain:
        env = ros_env(domain)
        mon = subprocess.Popen([sys.executable, "-c", MONITOR], env=env, stdout=subprocess.PIPE, text=True)
        pub = subprocess.run([sys.executable, "-c", PUBLISHER], env=env, capture_output=True, text=True, timeout=60)
        out, _ = mon.communicate(timeout=60)
    assert pub.returncode == 0, pub.stderr
    code, n, rest = out.split(" ", 2)
    assert (int(code), int(n)) == (3, 90), out
    assert "{'/vehicle/jerk': 10}" in rest, out
    assert "lost 10 of 100 messages on /vehicle/jerk (stamps every 1 ms)" in rest, out
