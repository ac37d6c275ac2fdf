"""Composition layouts (``launch --layout``): which nodes share a process. Every layout gives the
reference results bit for bit and a complete bag; the recorder keeps its own process."""

from __future__ import annotations

import pytest
from ros_helpers import TESTING, assert_bit_identical, dummy_reference, wait_for_clock, wait_or_stop

from dct_mount_sim.launch import LaunchError, start
from dct_mount_sim.launch.launcher import parse_layout

NAMES = ["engine", "driveline", "mount_vehicle", "shift_controller", "driver", "sim_clock"]


@pytest.mark.parametrize("layout", ["plant-control", "units-clock", "engine+driver,driveline+mount_vehicle+sim_clock"])
def test_every_layout_is_bit_identical(domain_id, layout):
    ov = ["scenario.duration_s=0.2"]
    h = start("dummy", backend=TESTING, overrides=ov, record=False, domain_id=domain_id, layout=layout,
              keep_run_dir=True, timeout_s=30.0)
    assert wait_or_stop(h, 120) == 0, h.error
    groups = [list(g) for g in parse_layout(layout, NAMES)]
    assert h.result["layout"] == groups
    assert len([c for c in h.children if c.role == "node"]) == len(groups)
    assert_bit_identical(h.results_dir, dummy_reference(ov))


def test_grouped_layout_records_every_tick_with_the_recorder_apart(domain_id, tmp_path):
    ov = ["scenario.duration_s=0.5"]
    h = start("dummy", backend=TESTING, overrides=ov, record=True, record_dir=str(tmp_path / "bag"),
              domain_id=domain_id, layout="plant-control", keep_run_dir=True, timeout_s=30.0)
    assert wait_or_stop(h, 120) == 0, h.error
    assert h.result["recording_complete"] is True, h.result.get("recording_missing")
    roles = {c.name: c.role for c in h.children}
    assert roles["recorder"] == "recorder" and len({c.proc.pid for c in h.children}) == len(h.children)
    assert_bit_identical(h.results_dir, dummy_reference(ov))


def test_layout_spec_groups_and_leaves_the_rest_alone():
    assert parse_layout("engine+driveline", NAMES) == (("engine", "driveline"), ("mount_vehicle",),
                                                       ("shift_controller",), ("driver",), ("sim_clock",))
    assert parse_layout("per-node", NAMES[:3]) == (("engine",), ("driveline",), ("mount_vehicle",))
    # a named layout skips nodes that are not started (without)
    assert parse_layout("plant-control", [n for n in NAMES if n != "shift_controller"]) == (
        ("engine", "driveline", "mount_vehicle"), ("driver", "sim_clock"))


@pytest.mark.parametrize("spec, message", [
    ("engine+nope", "layout: 'nope' is not a started node"),
    ("engine,engine+driver", "layout: 'engine' is named twice"),
    ("engine+recorder", "layout: the recorder always runs in its own process"),
    ("engine,,driver", "layout: empty process group"),
])
def test_bad_layout_is_a_one_line_launch_error(spec, message):
    with pytest.raises(LaunchError, match=message):
        start("dummy", backend=TESTING, record=False, layout=spec)


def test_grouped_layouts_take_their_own_bundles_in_process(domain_id):
    """A bundle reaches the units of its own process through the intra-process path: the graph
    shows only the subscribers in other processes (default, ``single``: none; ``per-node``: every
    consumer)."""
    import time

    import rclpy

    from dct_mount_sim.launch.spec import DEFAULT_LAYOUT

    assert DEFAULT_LAYOUT == "single"
    bundles = ("/cosim/engine/outputs", "/cosim/driveline/outputs", "/cosim/mount_vehicle/outputs")
    # engine's bundle: driveline and mount_vehicle; driveline's: engine, mount_vehicle and
    # shift_controller; mount_vehicle's: driveline and shift_controller
    expected = {None: (0, 0, 0), "plant-clock-control": (0, 1, 1), "per-node": (2, 3, 2)}
    counts = {}
    for layout, want in expected.items():
        want = dict(zip(bundles, want, strict=True))
        h = start("dummy", backend=TESTING, overrides=["scenario.duration_s=4"], record=False,
                  domain_id=domain_id, layout=layout, rtf=1.0, timeout_s=30.0)
        ctx = rclpy.Context()
        rclpy.init(context=ctx)
        node = rclpy.create_node("layout_probe", context=ctx)
        try:
            assert wait_for_clock(domain_id, 0.3, handle=h), h.error
            deadline = time.monotonic() + 10.0
            while time.monotonic() < deadline:  # until discovery has settled (twice the same)
                seen = {t: node.count_subscribers(t) for t in bundles}
                if seen == want and seen == counts.get(layout):
                    break
                counts[layout] = seen
                time.sleep(0.5)
        finally:
            node.destroy_node()
            rclpy.shutdown(context=ctx)
            h.stop()
        assert counts[layout] == want, (layout, counts)
