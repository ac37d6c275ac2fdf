"""One node set per domain, in order: a participant creates its output publishers only after its
sim_clock found no other node set on the domain (the ``domain_gate`` file), so a node set that
is refused never publishes on the topics of the one already running.

The participant and sim_clock run on a stand-in node (no DDS) that records what they create.
"""

from __future__ import annotations

import time

import pytest

pytest.importorskip("sensor_msgs")

from ros_helpers import StandInNode  # noqa: E402

from dct_mount_sim.ros import backend as B  # noqa: E402
from dct_mount_sim.ros import topics as T  # noqa: E402
from dct_mount_sim.ros.lockstep import GATE_DELAY_S, DomainConflict, Participant, SimClock  # noqa: E402
from dct_mount_sim.testing import units as tu  # noqa: E402


def _setup():
    cfg = tu.load_config("dummy", ["scenario.duration_s=0.01"])
    return cfg, tu.build_units(cfg)


def _engine(node, gate):
    cfg, units = _setup()
    return Participant(node, "engine", cfg, units, B.n_ticks(cfg), timeout_s=1.0, startup_timeout_s=1.0,
                       domain_gate=str(gate))


def test_publishers_wait_for_the_gate_then_stamp_0_goes_out(tmp_path):
    gate = tmp_path / "domain_clear"
    node = StandInNode()
    p = _engine(node, gate)
    assert node.pubs == []
    now = time.monotonic()
    assert p.poll(now) is not None and p.error is None
    assert node.pubs == [] and p.warm_up_s is not None  # warmed up meanwhile, nothing published
    gate.write_text("1\n")
    p.poll(time.monotonic())
    assert p.error is None
    topics = {pub.topic for pub in node.pubs}
    assert T.PROGRESS_TOPIC in topics and len(topics) >= 2
    assert any(pub.sent for pub in node.pubs if pub.topic != T.PROGRESS_TOPIC)  # stamp 0


def test_an_output_topic_held_by_another_node_set_is_refused_without_publishing(tmp_path):
    gate = tmp_path / "domain_clear"
    gate.write_text("1\n")
    cfg, units = _setup()
    out = T.output_topics("engine", units["engine"].outputs)[0].topic
    node = StandInNode({out: ["engine"]})
    p = _engine(node, gate)
    p.poll(time.monotonic())
    assert p.error is not None and out in p.error and "another node set" in p.error, p.error
    assert node.pubs == []


def test_a_gate_that_never_opens_fails_naming_it(tmp_path):
    gate = tmp_path / "domain_clear"
    node = StandInNode()
    p = _engine(node, gate)
    p.poll(time.monotonic())
    assert p.error is None
    p.poll(time.monotonic() + 10.0)
    assert p.error is not None and "domain_clear" in p.error and "sim_clock" in p.error, p.error
    assert node.pubs == []


def test_sim_clock_opens_the_gate_only_on_a_free_domain(tmp_path):
    cfg, units = _setup()
    gate = tmp_path / "domain_clear"
    with pytest.raises(DomainConflict, match="another node set is on ROS_DOMAIN_ID .*: /clock is published by "
                                             "node 'sim_clock'; refusing to start"):
        SimClock(StandInNode({T.CLOCK_TOPIC: ["sim_clock"]}), cfg, units, B.n_ticks(cfg), domain_gate=str(gate))
    with pytest.raises(DomainConflict, match="/sim/status is published by node 'other/sim_clock'"):
        SimClock(StandInNode({T.STATUS_TOPIC: ["other/sim_clock"]}), cfg, units, B.n_ticks(cfg), domain_gate=str(gate))
    assert not gate.exists()
    clock = SimClock(StandInNode(), cfg, units, B.n_ticks(cfg), domain_gate=str(gate))
    clock.poll(time.monotonic())
    assert not gate.exists()  # not before gate_delay_s
    assert clock.gate_delay_s == GATE_DELAY_S
    clock.poll(clock.t_created + GATE_DELAY_S + 0.6)
    assert gate.exists() and clock.error is None


def test_launcher_sets_the_gate_delay_by_discovery_range(tmp_path):
    """localhost: the domain lock decided, the gate opens on the first check; subnet: the delay."""
    from dct_mount_sim.launch import spec as S

    for discovery, delay in (("localhost", 0.0), ("subnet", GATE_DELAY_S)):
        spec = S.LaunchSpec(**{**{p.name: p.default for p in S.PARAMS}, "scenario": "start",
                               "discovery": discovery, "record": False})
        spec.validate()
        _, per_node = S.node_parameters(spec, tmp_path, None, {})
        assert per_node["sim_clock"]["gate_delay_s"] == delay, discovery


def test_wait_for_topics_join_the_clocks_subscriber_wait(tmp_path):
    """--wait-for TOPIC: sim_clock waits for a subscriber of TOPIC before tick 0 (with or without
    the recorder's topics); a relative name is refused before anything starts."""
    from dct_mount_sim.launch import LaunchError
    from dct_mount_sim.launch import spec as S

    base = {**{p.name: p.default for p in S.PARAMS}, "scenario": "start"}
    from dct_mount_sim.ros import topics as T

    # recorded: the recorder takes the launched controller's command topics from its feed
    for record, extra in ((False, set()), (True, {T.FEED_TOPIC})):
        spec = S.LaunchSpec(**{**base, "record": record, "wait_for": ["/vehicle/jerk"]})
        spec.validate()
        _, per_node = S.node_parameters(spec, tmp_path, str(tmp_path / "bag") if record else None,
                                        {"/dct/clutch_command": "sensor_msgs/msg/JointState"} if record else {})
        assert set(per_node["sim_clock"]["wait_for_subscribers"]) == {"/vehicle/jerk"} | extra
    with pytest.raises(LaunchError, match="wait_for: 'vehicle/jerk' is not an absolute topic name"):
        S.LaunchSpec(**{**base, "wait_for": ["vehicle/jerk"]}).validate()
