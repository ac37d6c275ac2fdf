"""Helpers of the ROS tests (imported by name: this folder is on sys.path under pytest)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

TESTING = "dct_mount_sim.testing.units"


def assert_bit_identical(results_dir: Path, reference: dict, rows=slice(None)) -> None:
    """Each node's results file equals ``reference`` ({unit: {port: array}}) bit for bit."""
    for unit, ports in reference.items():
        with np.load(Path(results_dir) / f"{unit}.npz") as d:
            for port, ref in ports.items():
                got = d[port][rows]
                assert got.shape == ref.shape, f"{unit}.{port}: shape {got.shape} != {ref.shape}"
                assert np.array_equal(got.view(np.int64), ref.view(np.int64)), f"{unit}.{port} differs"


def dummy_reference(overrides) -> dict:
    """Reference outputs of the testing units, rows = stamps 0..N (as in the results files)."""
    from dct_mount_sim.ros import backend as B
    from dct_mount_sim.testing import units as tu

    cfg = tu.load_config("dummy", list(overrides))
    return tu.run_reference(tu.build_units(cfg), B.n_ticks(cfg))


def wait_or_stop(handle, timeout: float):
    """handle.wait with a generous bound (avoid hangs); stops the run if it did not end."""
    rc = handle.wait(timeout=timeout)
    if rc is None:
        handle.stop()
        pytest.fail(f"run did not end within {timeout} s; error: {handle.error}")
    return rc


def wait_for_clock(domain_id: int, min_time_s: float, timeout_s: float = 300.0, handle=None) -> bool:
    """Block until /clock on ``domain_id`` reaches ``min_time_s`` (True), ``timeout_s`` passes, or
    the run of ``handle`` (a :class:`LaunchHandle`) ends first (False; its ``error`` says why).
    The timeout is generous: a loaded machine starts a node set slowly, and the start-up has
    its own timeout in the launcher."""
    import time

    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rosgraph_msgs.msg import Clock

    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain_id)
    seen = [0.0]
    try:
        node = rclpy.create_node("test_clock_watch", context=ctx)
        node.create_subscription(Clock, "/clock", lambda m: seen.__setitem__(0, m.clock.sec + m.clock.nanosec * 1e-9),
                                 10)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        deadline = time.monotonic() + timeout_s
        while seen[0] < min_time_s and time.monotonic() < deadline:
            if handle is not None and handle.poll() is not None:
                break
            ex.spin_once(timeout_sec=0.1)
        ex.shutdown()
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)
    return seen[0] >= min_time_s


class StandInPub:
    """A publisher of :class:`StandInNode`: keeps what is published (``sent``); ``routed`` is free
    for a test that forwards the messages itself."""

    def __init__(self, topic: str):
        self.topic, self.sent, self.routed = topic, [], 0

    def publish(self, data) -> None:
        self.sent.append(data)

    def get_subscription_count(self) -> int:
        return 1


class StandInNode:
    """What the lockstep agents use of an rclpy node, without DDS: records the subscription handlers
    per topic (``handlers``) and the publishers (``pubs``); ``others`` maps a topic to the names of
    nodes elsewhere on the domain that publish it."""

    def __init__(self, others: dict | None = None):
        self.handlers: dict[str, list] = {}
        self.pubs: list[StandInPub] = []
        self.others = dict(others or {})

    def create_subscription(self, _type, topic, handler, _qos, raw=False):
        self.handlers.setdefault(topic, []).append(handler)
        return object()

    def create_publisher(self, _type, topic, _qos):
        self.pubs.append(StandInPub(topic))
        return self.pubs[-1]

    def count_publishers(self, topic) -> int:
        return len(self.others.get(topic, []))

    def get_publishers_info_by_topic(self, topic):
        from types import SimpleNamespace

        return [SimpleNamespace(node_namespace="/", node_name=n) for n in self.others.get(topic, [])]
