"""A participant's input topic: a stamp that arrives ahead of the next expected one is held until
the missing one comes (at most ``Participant.GAP_WAIT_S``); a gap never filled is a dropped tick.

The participant runs on a stand-in node (no DDS): the test calls the topic handlers itself.
"""

from __future__ import annotations

import time

import pytest

pytest.importorskip("sensor_msgs")

from ros_helpers import StandInNode  # noqa: E402

from dct_mount_sim.ros import backend as B  # noqa: E402
from dct_mount_sim.ros import cdr  # noqa: E402
from dct_mount_sim.ros import topics as T  # noqa: E402
from dct_mount_sim.ros.lockstep import Participant  # noqa: E402
from dct_mount_sim.testing import units as tu  # noqa: E402


def _engine():
    cfg = tu.load_config("dummy", ["scenario.duration_s=0.01"])
    units = tu.build_units(cfg)
    node = StandInNode()
    p = Participant(node, "engine", cfg, units, B.n_ticks(cfg), timeout_s=5.0)
    table = T.port_table(units)
    ot = table["throttle_command"]
    codec = cdr.JointStateCodec(ot.names, (ot.size, 0, 0) if ot.field == "position" else (0, 0, ot.size))

    def send(k):
        vec = [0.1] * ot.size
        data = codec.encode(k * p.h_ns, vec) if ot.field == "position" else codec.encode(k * p.h_ns, (), (), vec)
        node.handlers[ot.topic][0](data)

    return p, send, ot.topic


def test_a_stamp_ahead_is_held_and_the_late_one_fills_the_gap():
    p, send, _topic = _engine()
    send(1)
    assert p.error is None
    send(0)
    send(2)
    assert p.error is None
    i = next(j for j, (t, _ot) in enumerate(p._in_info) if t == _topic)
    assert sorted(p._in_buf[i]) == [0, 1, 2] and p._in_next[i] == 3
    assert p._check_gaps(time.monotonic() + 10 * p.GAP_WAIT_S) is None and p.error is None
    send(1)  # a repeat: ignored and counted
    assert p.duplicates == 1 and p.error is None


def test_a_gap_never_filled_is_a_dropped_tick_after_the_wait():
    p, send, topic = _engine()
    send(0)
    send(2)
    now = time.monotonic()
    deadline = p._check_gaps(now)
    assert p.error is None and deadline is not None and deadline - now <= p.GAP_WAIT_S
    p._check_gaps(now + p.GAP_WAIT_S + 0.01)
    assert p.error is not None
    assert p.error.startswith(f"engine: dropped tick on {topic} (from shift_controller): got stamp of tick 2, "
                              "expected 1")
