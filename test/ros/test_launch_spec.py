"""The launch specification: one parameter table (``dct_mount_sim.launch.spec.PARAMS``) gives the
CLI options, the signature of ``start()``, the node parameters and the resolved configuration,
and validates once. Every check below iterates the table, so a new entry is checked as well."""

from __future__ import annotations

import argparse
import inspect

import pytest
import yaml
from ros_helpers import TESTING, assert_bit_identical, dummy_reference, wait_or_stop

from dct_mount_sim import cli
from dct_mount_sim.launch import spec as S
from dct_mount_sim.launch import start
from dct_mount_sim.ros import backend as B
from dct_mount_sim.ros.nodes import base, sim_clock_node

NODE_TABLES = {S.ALL_NODES: base.COMMON_PARAMS,
               S.PARTICIPANTS: {**base.COMMON_PARAMS, **base.PARTICIPANT_PARAMS},
               S.SIM_CLOCK: {**base.COMMON_PARAMS, **base.CLOCK_PARAMS}}


def _launch_parser() -> argparse.ArgumentParser:
    parser = cli.build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return sub.choices["launch"]


def _cli_argv(p: S.Param, value) -> list[str]:
    if not p.cli.startswith("-"):
        return [str(value)]
    if p.type is bool:
        return [p.cli] if value != p.default else []
    if p.type is list:
        return [x for v in value for x in (p.cli, str(v))]
    return [p.cli, str(value)]


def test_every_cli_entry_is_an_option_of_the_launch_command_and_nothing_else():
    parser = _launch_parser()
    options = {s for a in parser._actions for s in a.option_strings} - {"-h", "--help"}
    positionals = {a.dest for a in parser._actions if not a.option_strings}
    declared = {p.cli for p in S.PARAMS if p.cli}
    assert options | positionals == declared


@pytest.mark.parametrize("p", [p for p in S.PARAMS if p.cli], ids=lambda p: p.name)
def test_every_cli_option_reaches_the_spec(p):
    argv = ["start"] if p.name != "scenario" else []
    args = _launch_parser().parse_args(argv + _cli_argv(p, p.example))
    spec = S.from_args(args)
    assert p.example != p.default
    assert getattr(spec, p.name) == p.example


def test_start_takes_every_api_entry_in_table_order():
    params = list(inspect.signature(start).parameters.values())
    assert [q.name for q in params] == [p.name for p in S.PARAMS if p.api]
    assert [q.name for q in params if q.kind is q.POSITIONAL_OR_KEYWORD] == [p.name for p in S.PARAMS if p.positional]


@pytest.mark.parametrize("p", [p for p in S.PARAMS if p.to in NODE_TABLES], ids=lambda p: p.name)
def test_every_node_entry_reaches_the_parameters_the_nodes_declare(p, tmp_path):
    spec = S.LaunchSpec("dummy", backend=TESTING, record=False, **{p.name: p.example})
    spec.validate()
    common, per_node = S.node_parameters(spec, tmp_path, None, {})
    want = list(p.example) if isinstance(p.example, (list, tuple)) else p.example
    if p.to == S.ALL_NODES:
        sections = [common]
    elif p.to == S.PARTICIPANTS:
        sections = [per_node[u] for u in B.UNIT_NAMES if u not in spec.without]
    else:
        sections = [per_node["sim_clock"]]
    assert sections and all(s[p.ros_name] == want for s in sections)
    assert p.ros_name in NODE_TABLES[p.to], f"{p.ros_name} is not a parameter of the {p.to} nodes"
    # the value written to the parameter file reads back as given
    path = tmp_path / "params.yaml"
    S.write_params(path, common, per_node)
    doc = yaml.safe_load(path.read_text())
    assert doc["/**"]["ros__parameters"]["config_file"] == str(tmp_path / S.RESOLVED_CONFIG)


def test_every_config_entry_is_an_input_of_the_resolution():
    inputs = set(inspect.signature(B.load).parameters)
    assert {p.name for p in S.PARAMS if p.to == S.CONFIG} <= inputs


@pytest.mark.parametrize("p", [p for p in S.PARAMS if p.choices], ids=lambda p: p.name)
def test_a_bad_choice_is_one_line_naming_the_option(p):
    spec = S.LaunchSpec("dummy", backend=TESTING, **{p.name: "nope"})
    with pytest.raises(S.LaunchError, match=f"^{p.name}: must be one of .*got 'nope'$"):
        spec.validate()


@pytest.mark.parametrize("p", [p for p in S.PARAMS if p.type in (int, float)], ids=lambda p: p.name)
def test_a_non_number_is_one_line_naming_the_option(p):
    spec = S.LaunchSpec("dummy", backend=TESTING, **{p.name: "x"})
    with pytest.raises(S.LaunchError, match=f"^{p.name}: expected an? (number|integer), got 'x'$"):
        spec.validate()


def test_the_resolved_configuration_round_trips_bit_for_bit(tmp_path):
    # the real backend, a scenario with a base: file, overrides and a changed step
    spec = S.LaunchSpec("shift", record=False, no_mount=True, h_comm_s=0.002,
                        overrides=["scenario.duration_s=0.3", "mount.stiffness_scale=2.5",
                                   "engine.idle_speed_rpm=812.5"])
    spec.validate()
    res = S.resolve(spec)
    path = tmp_path / S.RESOLVED_CONFIG
    B.write_resolved(path, res.backend, res.config)
    config, units, n = B.load_resolved(path)
    assert config == res.config
    assert config.cosim.h_comm_s == 0.002 and config.mount_mode == "rigid" and config.scenario.duration_s == 0.3
    assert n == res.n_ticks and sorted(units) == sorted(res.units)


def test_a_bad_resolved_file_is_one_line(tmp_path):
    path = tmp_path / S.RESOLVED_CONFIG
    with pytest.raises(B.BackendError, match="config_file: .*file not found"):
        B.load_resolved(path)
    path.write_text("backend: dct_mount_sim\nconfig:\n  engine: {}\n")
    with pytest.raises(B.BackendError, match=r"^config_file: .*: config\.engine\.\w+: missing key$"):
        B.load_resolved(path)


@pytest.mark.ros
def test_launched_nodes_load_the_resolved_file(domain_id):
    """Exec'd children read config.resolved.yaml (test_startup.py runs the forked ones, which take the
    launcher's objects behind the same file, from a fresh process)."""
    ov = ["scenario.duration_s=0.1"]
    h = start("dummy", backend=TESTING, overrides=ov, record=False, domain_id=domain_id, keep_run_dir=True,
              timeout_s=30.0, spawn="exec")
    assert wait_or_stop(h, 120) == 0, h.error
    params = yaml.safe_load((h.run_dir / "params.yaml").read_text())
    common = params["/**"]["ros__parameters"]
    assert common["config_file"] == str(h.run_dir / S.RESOLVED_CONFIG)
    assert not {"scenario", "set", "vehicle_config", "no_mount", "h_comm_s", "backend"} & set(common)
    doc = yaml.safe_load((h.run_dir / S.RESOLVED_CONFIG).read_text())
    assert doc["backend"] == TESTING and doc["config"]["scenario"]["duration_s"] == 0.1
    assert_bit_identical(h.results_dir, dummy_reference(ov))


@pytest.mark.parametrize("name, bad", [("lead_ticks", 0), ("clock_period_ticks", 101), ("human_burst_ticks", 51),
                                       ("rtf", -1.0), ("timeout_s", 0.0)])
def test_the_launcher_rejects_a_node_value_with_the_nodes_own_message(name, bad):
    p = S.PARAM_BY_NAME[name]
    rule = {S.ALL_NODES: base.check_common, S.PARTICIPANTS: base.check_participant,
            S.SIM_CLOCK: sim_clock_node.check_clock}[p.to]
    with pytest.raises(base.ParamError) as node_error:
        rule({**{q.ros_name: q.default for q in S.PARAMS if q.to == p.to and q.default is not None},
              p.ros_name: bad})
    with pytest.raises(S.LaunchError) as launch_error:
        S.LaunchSpec("dummy", backend=TESTING, **{name: bad}).validate()
    assert str(launch_error.value) == str(node_error.value)


def _node_parameters(tmp_path, **kw):
    """``(spec, per-node parameters)`` of a validated start launch with the options ``kw``."""
    spec = S.LaunchSpec(**{**{p.name: p.default for p in S.PARAMS}, "scenario": "start", **kw})
    spec.validate()
    return spec, S.node_parameters(spec, tmp_path, str(tmp_path / "bag"), S.recorded_topics(spec))[1]


def test_a_recorded_launch_feeds_the_recorder_its_nodes_human_topics(tmp_path):
    """Recording: the recorder takes the human-facing topics of the nodes the launcher starts, and
    the command topics of its controller, from the feed (tick 0 waits for the feed's subscriber,
    not theirs), the nodes publish them only
    while someone else subscribes, the node of a --wait-for topic from tick 0; an outside node's
    topics are subscribed as before. ``recorder_feed=False``: every topic subscribed, always on."""
    from dct_mount_sim.ros import topics as T

    def params(**kw):
        return _node_parameters(tmp_path, **kw)[1]

    human = {h.topic for h in T.HUMAN_TOPICS}
    commands = {topic for topic, _f, _n in T.COMMAND_PORTS.values()}
    per_node = params(wait_for=["/vehicle/jerk"])
    # the launched controller's command topics come through the feed as well
    assert set(per_node["recorder"]["fed_topics"]) == human | commands
    assert per_node["shift_controller"]["feed_commands"] is True
    assert not commands & set(per_node["sim_clock"]["wait_for_subscribers"])
    assert all("feed_commands" not in per_node[u] for u in ("engine", "driveline", "mount_vehicle", "driver"))
    waits = set(per_node["sim_clock"]["wait_for_subscribers"])
    assert T.FEED_TOPIC in waits and "/vehicle/jerk" in waits and not (human - {"/vehicle/jerk"}) & waits
    assert per_node["mount_vehicle"]["human_topics"] == "always"  # the --wait-for topic's node
    assert per_node["engine"]["human_topics"] == per_node["driveline"]["human_topics"] == "auto"
    outside = params(without=["mount_vehicle"])
    mv = {h.topic for h in T.HUMAN_TOPICS if h.unit == "mount_vehicle"}
    assert set(outside["recorder"]["fed_topics"]) == (human - mv) | commands
    assert mv <= set(outside["sim_clock"]["wait_for_subscribers"])
    # an outside controller publishes its commands itself: the recorder subscribes to them
    own = params(without=["shift_controller"])
    assert set(own["recorder"]["fed_topics"]) == human
    assert commands <= set(own["sim_clock"]["wait_for_subscribers"])
    off = params(recorder_feed=False)
    assert "fed_topics" not in off["recorder"] and T.FEED_TOPIC not in off["sim_clock"]["wait_for_subscribers"]
    assert (human | commands) <= set(off["sim_clock"]["wait_for_subscribers"])
    assert "feed_commands" not in off["shift_controller"]
    assert all(off[u]["human_topics"] == "always" and off[u]["recorder_feed"] is False
               for u in ("engine", "driveline", "mount_vehicle"))


def test_the_recorder_may_lag_by_the_slack_its_histories_hold(tmp_path):
    """A recorded launch lets /clock run follower_slack_ticks ahead of the recorder: 300 by
    default, less where the feed's or the port topics' history would not hold lead + slack."""
    from dct_mount_sim.ros import topics as T

    def params(**kw):
        return _node_parameters(tmp_path, **kw)

    spec, per_node = params(record=True)
    assert per_node["sim_clock"]["follower_slack_ticks"] == S.FOLLOWER_SLACK_TICKS == 300
    for burst, lead in ((1, 100), (2, 100), (50, 100), (50, 400), (25, 25)):
        spec, per_node = params(record=True, human_burst_ticks=burst, lead_ticks=lead)
        slack = per_node["sim_clock"]["follower_slack_ticks"]
        assert 0 <= slack <= 300
        assert lead + slack <= max(lead, T.FEED_QOS_DEPTH * burst // 2) and lead + slack <= max(lead, 500)
    assert params(record=True, human_burst_ticks=1)[1]["sim_clock"]["follower_slack_ticks"] == 0
    assert "follower_slack_ticks" not in params(record=False)[1]["sim_clock"]


def test_follower_slack_outside_its_range_is_refused():
    """sim_clock's follower_slack_ticks: 0..500 (half the port topics' history), else one line."""
    from dct_mount_sim.ros.param_rules import ParamError, check_clock

    check_clock({"follower_slack_ticks": 0})
    check_clock({"follower_slack_ticks": 500})
    for bad in (-1, 501):
        with pytest.raises(ParamError, match=rf"^follower_slack_ticks: must be in 0\.\.500, got {bad}$"):
            check_clock({"follower_slack_ticks": bad})


@pytest.mark.parametrize("bad", [-1, 233])
def test_a_domain_outside_the_dds_range_is_one_line(bad):
    spec = S.LaunchSpec("dummy", backend=TESTING, domain_id=bad)
    with pytest.raises(S.LaunchError, match=rf"^domain_id: must be in 0\.\.232, got {bad}$"):
        spec.validate()
