"""The intra-process path (``lockstep.LocalBus``): participants of one process take the inputs
produced by their neighbours from the bus, not from a DDS subscription, and the run gives the
same messages as with every message routed between processes.

The participants run on stand-in nodes (no DDS): the test carries the messages between the
"processes" itself, the bus carries them inside one.
"""

from __future__ import annotations

import pytest

pytest.importorskip("sensor_msgs")

from ros_helpers import StandInNode  # noqa: E402

from dct_mount_sim.ros import backend as B  # noqa: E402
from dct_mount_sim.ros import cdr  # noqa: E402
from dct_mount_sim.ros.lockstep import LocalBus, Participant  # noqa: E402
from dct_mount_sim.testing import units as tu  # noqa: E402

UNITS = ("engine", "driveline", "mount_vehicle", "shift_controller", "driver")


def _run(groups, topic_names=None):
    """Run the dummy scenario with the units in ``groups`` (one bus per group of several units);
    returns (per unit: its node, the bytes it published per topic)."""
    cfg = tu.load_config("dummy", ["scenario.duration_s=0.05"])
    units = tu.build_units(cfg)
    n = B.n_ticks(cfg)
    nodes, parts, buses = {}, {}, []
    for g in groups:
        bus = LocalBus(g) if len(g) > 1 else None
        for u in g:
            nodes[u] = StandInNode()
            parts[u] = Participant(nodes[u], u, cfg, units, n, timeout_s=5.0, bus=bus,
                                   topic_names=(topic_names or {}).get(u))
        if bus is not None:
            bus.close()
            buses.append(bus)
    clock = cdr.encode_clock(n * parts["engine"].h_ns)
    for p in parts.values():
        p._on_clock(clock)  # the whole run granted: the order of steps is the data's alone
    for _ in range(20 * n):
        if all(p.next_tick >= n for p in parts.values()):
            break
        for bus in buses:  # what LockstepLoop does before each pass
            bus.pending = bus.warmed_up = False
        for p in parts.values():
            p.poll(0.0)
            assert p.error is None, p.error
        for node in nodes.values():  # the middleware between processes: every DDS subscription
            for pub in node.pubs:
                for data in pub.sent[pub.routed:]:
                    for other in nodes.values():
                        for h in other.handlers.get(pub.topic, []):
                            h(data)
                pub.routed = len(pub.sent)
    assert all(p.next_tick == n for p in parts.values())
    assert all(p.duplicates == 0 for p in parts.values())
    return nodes, {u: {pub.topic: list(pub.sent) for pub in nodes[u].pubs} for u in nodes}, buses


def test_grouped_participants_take_local_inputs_from_the_bus_and_publish_the_same_bytes():
    apart_nodes, apart, _ = _run([(u,) for u in UNITS])
    nodes, grouped, buses = _run([("engine", "driveline", "mount_vehicle"), ("shift_controller", "driver")])
    assert grouped == apart  # every message of every topic, in order, bit for bit
    # the plant's bundles reach the plant through the bus: no DDS subscription in the group
    assert "/cosim/engine/outputs" in apart_nodes["driveline"].handlers
    assert "/cosim/engine/outputs" not in nodes["driveline"].handlers
    assert "/cosim/engine/outputs" not in nodes["mount_vehicle"].handlers
    assert "/cosim/driveline/outputs" not in nodes["engine"].handlers
    assert "/cosim/driver/outputs" not in nodes["shift_controller"].handlers
    # inputs from the other process keep their subscriptions
    assert "/cosim/driveline/outputs" in nodes["shift_controller"].handlers
    assert "/dct/clutch_command" in nodes["driveline"].handlers
    assert "/engine/torque_request" in nodes["engine"].handlers
    plant, control = buses
    assert "/cosim/engine/outputs" in plant.local_topics() and "/dct/clutch_command" not in plant.local_topics()
    assert control.local_topics() == ["/cosim/driver/outputs"]


def test_a_topic_no_local_participant_publishes_falls_back_to_a_subscription():
    # driveline reads engine's bundle under a name engine does not publish: the bus cannot carry
    # it, so driveline subscribes (and the test's middleware routes nothing to it: it would wait)
    cfg = tu.load_config("dummy", ["scenario.duration_s=0.05"])
    units = tu.build_units(cfg)
    bus = LocalBus(("engine", "driveline"))
    ne, nd = StandInNode(), StandInNode()
    Participant(ne, "engine", cfg, units, B.n_ticks(cfg), bus=bus)
    d = Participant(nd, "driveline", cfg, units, B.n_ticks(cfg), bus=bus,
                    topic_names={"engine_outputs": "/elsewhere/engine"})
    assert "/elsewhere/engine" in d.local_inputs and "/elsewhere/engine" not in nd.handlers
    assert bus.close() == ["/elsewhere/engine"]
    assert "/elsewhere/engine" in nd.handlers and "/elsewhere/engine" not in d.local_inputs
    assert "/cosim/driveline/outputs" in bus.local_topics()
    with pytest.raises(RuntimeError, match="subscribe after the loop started"):
        bus.subscribe("/x", lambda _d: None, lambda: None)
