"""The README's replay recipe, run on a fresh recording, reaches a subscriber: every message."""

from __future__ import annotations

import re
import subprocess
import threading
import time

import pytest
from userlib import ROOT, ros_env

pytestmark = [pytest.mark.ros, pytest.mark.e2e]


def readme_replay_command() -> list[str]:
    """The README's ``dct-mount-sim replay ... --wait-for-subscribers ...`` line, as argv."""
    blocks = re.findall(r"^```bash\n(.*?)^```", (ROOT / "README.md").read_text(), flags=re.S | re.M)
    line = next(x for b in blocks for x in b.splitlines()
                if x.startswith("dct-mount-sim replay ") and "--wait-for-subscribers" in x)
    return line.split(" #")[0].rstrip(" &").split()


def test_readme_replay_reaches_a_subscriber(fresh_recording, user_domain):
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from dct_mount_sim.recording.bag_reader import BagReader
    from dct_mount_sim.ros.topics import message_class

    argv = readme_replay_command()
    assert argv[:3] == ["dct-mount-sim", "replay", "bags/demo"], argv
    argv[2] = str(fresh_recording)
    topics = argv[argv.index("--topics") + 1:]
    with BagReader(fresh_recording) as bag:
        want = {t: (bag.topics[t].type_name, bag.topics[t].message_count) for t in topics}
    ctx = Context()
    rclpy.init(context=ctx, domain_id=user_domain)
    got = dict.fromkeys(topics, 0)
    stop = threading.Event()
    spin = None
    try:
        node = rclpy.create_node("replay_listener", context=ctx)
        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        for t, (type_name, _n) in want.items():
            node.create_subscription(message_class(type_name), t,
                                     lambda _m, t=t: got.__setitem__(t, got[t] + 1), qos)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        spin = threading.Thread(target=lambda: [ex.spin_once(timeout_sec=0.05) for _ in iter(stop.is_set, True)])
        spin.start()
        env = ros_env(user_domain)
        env["PATH"] = str(ROOT / ".venv" / "bin") + ":" + env["PATH"]
        p = subprocess.run(argv, env=env, capture_output=True, text=True, timeout=120, cwd=str(ROOT))
        t_end = time.monotonic() + 10
        while time.monotonic() < t_end and any(got[t] < n for t, (_ty, n) in want.items()):
            time.sleep(0.1)
    finally:
        stop.set()
        if spin is not None:
            spin.join(timeout=10)
        rclpy.try_shutdown(context=ctx)
    assert p.returncode == 0, p.stderr
    assert "replay: published" in p.stderr and "playing anyway" not in p.stderr, p.stderr
    assert got == {t: n for t, (_ty, n) in want.items()}, f"received {got} of {want}"
