"""CPU cost of one DDS message between processes, publisher and subscriber side (prints figures).

The lockstep node set's throughput is set by its messages per tick (docs/lockstep.md); this
measures what one message costs here, outside the node set:

* publisher: CPU of the publishing process per ``publish(bytes)`` of a 20-double JointState
  (serialised once), with 0, 1 or 2 reliable subscribers in other processes, or 1 best-effort;
* subscriber: CPU of each subscribing process per message taken, with a persistent rcl wait set
  and raw takes (the node set's own loop, :class:`dct_mount_sim.ros.lockstep.LockstepLoop`, takes
  the same way).

The publisher sends bursts of 20 messages every 0.5 ms (about the node set's rate), so the
subscribers keep up. Usage::

    .venv/bin/python benchmarks/bench_publish_cost.py [--messages 20000] [--domain-id 114]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

TOPIC = "/bench_publish_cost"


def _qos(best_effort: bool):
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000, durability=DurabilityPolicy.VOLATILE,
                      reliability=ReliabilityPolicy.BEST_EFFORT if best_effort else ReliabilityPolicy.RELIABLE)


def run_subscriber(best_effort: bool, expected: int, limit_s: float) -> dict:
    """Take raw messages until ``expected`` arrived or ``limit_s`` passed; CPU per message."""
    from contextlib import ExitStack

    import rclpy
    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
    from sensor_msgs.msg import JointState

    rclpy.init()
    node = rclpy.create_node("bench_publish_cost_sub")
    sub = node.create_subscription(JointState, TOPIC, lambda _d: None, _qos(best_effort), raw=True)
    print("ready", flush=True)
    got, c0, t_end = 0, None, time.monotonic() + limit_s
    with ExitStack() as stack:
        stack.enter_context(sub.handle)
        stack.enter_context(node.context.handle)
        ws = _rclpy.WaitSet(1, 0, 0, 0, 0, 0, node.context.handle)
        while got < expected and time.monotonic() < t_end:
            ws.clear_entities()
            ws.add_subscription(sub.handle)
            ws.wait(100_000_000)
            while sub.handle.take_message(JointState, True) is not None:
                if c0 is None:
                    c0 = time.process_time()
                got += 1
    cpu = time.process_time() - (c0 if c0 is not None else time.process_time())
    node.destroy_node()
    rclpy.shutdown()
    return {"received": got, "cpu_us_per_message": 1e6 * cpu / max(got - 1, 1)}


def run_publisher(n_subs: int, best_effort: bool, messages: int) -> dict:
    import rclpy
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    rclpy.init()
    node = rclpy.create_node("bench_publish_cost_pub")
    pub = node.create_publisher(JointState, TOPIC, _qos(best_effort))
    deadline = time.monotonic() + 20.0
    while pub.get_subscription_count() < n_subs and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    time.sleep(0.5)
    msg = JointState(name=["a"], position=[0.0] * 20)
    data = serialize_message(msg)
    c0 = time.process_time()
    for i in range(messages):
        pub.publish(data)
        if i % 20 == 19:
            time.sleep(0.0005)
    cpu = time.process_time() - c0
    time.sleep(1.0)
    node.destroy_node()
    rclpy.shutdown()
    return {"subscribers": n_subs, "cpu_us_per_publish": 1e6 * cpu / messages}


def case(n_subs: int, best_effort: bool, messages: int, env: dict) -> str:
    me = [sys.executable, os.path.abspath(__file__)]
    flag = ["--best-effort"] if best_effort else []
    subs = [subprocess.Popen(me + ["--role", "sub", "--messages", str(messages), *flag], env=env,
                             stdout=subprocess.PIPE, text=True) for _ in range(n_subs)]
    for s in subs:
        s.stdout.readline()  # "ready"
    pub = subprocess.run(me + ["--role", "pub", "--subs", str(n_subs), "--messages", str(messages), *flag],
                         env=env, capture_output=True, text=True, timeout=300)
    p = json.loads(pub.stdout.strip().splitlines()[-1])
    parts = [f"publisher {p['cpu_us_per_publish']:6.1f} us CPU per publish"]
    for s in subs:
        out, _ = s.communicate(timeout=120)
        r = json.loads(out.strip().splitlines()[-1])
        parts.append(f"subscriber {r['cpu_us_per_message']:6.1f} us per message ({r['received']} of {messages})")
    kind = "best-effort" if best_effort else "reliable"
    return f"{n_subs} {kind:<11} subscriber(s): " + "; ".join(parts)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--messages", type=int, default=20000)
    ap.add_argument("--domain-id", type=int, default=114)
    ap.add_argument("--role", choices=("pub", "sub"), help=argparse.SUPPRESS)
    ap.add_argument("--subs", type=int, default=0, help=argparse.SUPPRESS)
    ap.add_argument("--best-effort", action="store_true", help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.messages < 100:
        ap.error(f"--messages: need at least 100, got {a.messages}")
    if a.role == "pub":
        print(json.dumps(run_publisher(a.subs, a.best_effort, a.messages)))
        return 0
    if a.role == "sub":
        print(json.dumps(run_subscriber(a.best_effort, a.messages, 60.0)))
        return 0
    env = dict(os.environ, ROS_DOMAIN_ID=str(a.domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    print(f"DDS message cost between processes, {a.messages} messages per case; load {os.getloadavg()[0]:.2f}",
          flush=True)
    for n_subs, be in ((0, False), (1, False), (2, False), (1, True)):
        print(case(n_subs, be, a.messages, env), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
