"""Lockstep over ROS with the physics-free testing units: no tick dropped or repeated,
bit-identical to the plain Jacobi loop, in every process layout and gating mode."""

from __future__ import annotations

import numpy as np
import pytest
from ros_helpers import TESTING, assert_bit_identical, dummy_reference, wait_or_stop

from dct_mount_sim.launch import start

pytestmark = pytest.mark.ros

OVERRIDES = ["scenario.duration_s=0.3"]


def _markers_ok(results_dir, n_ticks: int, h: float) -> None:
    """Column 0 of every port is the time marker k*h: rows 0..N, each exactly once."""
    for unit in ("engine", "driveline", "mount_vehicle", "shift_controller", "driver"):
        with np.load(results_dir / f"{unit}.npz") as d:
            for port in d.files:
                if port in ("t_s", "h_comm_s"):
                    continue
                col = d[port][:, 0]
                assert col.shape == (n_ticks + 1,)
                assert np.array_equal(col, np.arange(n_ticks + 1) * h), f"{unit}.{port}: tick sequence broken"


@pytest.mark.parametrize("single_process", [False, True], ids=["multi_process", "single_process"])
def test_lockstep_bit_identical_no_drop_no_repeat(domain_id, single_process):
    h = start("dummy", backend=TESTING, overrides=OVERRIDES, record=False, domain_id=domain_id,
              single_process=single_process, keep_run_dir=True, timeout_s=30.0)
    rc = wait_or_stop(h, 120)
    assert rc == 0, h.error
    ref = dummy_reference(OVERRIDES)
    assert_bit_identical(h.results_dir, ref)
    _markers_ok(h.results_dir, 300, 1e-3)
    assert h.result["ticks_per_s"] > 0


def test_clock_gated_mode_is_identical(domain_id):
    """lead_ticks = clock_period_ticks = 1: every tick waits for /clock (classic lockstep)."""
    ov = ["scenario.duration_s=0.1"]
    h = start("dummy", backend=TESTING, overrides=ov, record=False, domain_id=domain_id, single_process=True,
              lead_ticks=1, clock_period_ticks=1, keep_run_dir=True, timeout_s=30.0)
    assert wait_or_stop(h, 120) == 0, h.error
    assert_bit_identical(h.results_dir, dummy_reference(ov))


def test_rtf_pacing_reports_status(domain_id):
    """rtf = 1: the run takes about its sim time of wall time; the clock reports achieved rtf."""
    ov = ["scenario.duration_s=0.5"]
    h = start("dummy", backend=TESTING, overrides=ov, record=False, domain_id=domain_id, single_process=True,
              rtf=1.0, keep_run_dir=True, timeout_s=30.0)
    assert wait_or_stop(h, 120) == 0, h.error
    r = h.result
    assert 0.0 < r["rtf"] <= 1.05  # never faster than asked (pacing), small rounding allowance
    assert r["overruns"] is not None
    # where it fell behind: the first overrun deadlines, multiples of the /clock period
    assert len(r["overrun_ticks"]) == min(r["overruns"], 10)
    assert all(k % 25 == 0 or k == h.n_ticks for k in r["overrun_ticks"])
    assert_bit_identical(h.results_dir, dummy_reference(ov))


def test_recording_keeps_pace_and_is_complete(domain_id, tmp_path):
    """Free-running with recording: sim_clock follows the recorder, so no message is lost."""
    from dct_mount_sim.recording.bag_reader import bag_info

    ov = ["scenario.duration_s=1.5"]  # 1501 messages per topic: more than the recorder's history
    h = start("dummy", backend=TESTING, overrides=ov, record=True, record_dir=str(tmp_path / "bag"),
              domain_id=domain_id, keep_run_dir=True, timeout_s=30.0, command_status=True)
    assert wait_or_stop(h, 180) == 0, h.error
    assert h.result["recording_complete"] is True, h.result.get("recording_missing")
    info = bag_info(tmp_path / "bag")
    assert info["topics"]["/vehicle/jerk"]["count"] == 1501
    assert info["topics"]["/dct/gear_command"]["count"] == 1501
    from dct_mount_sim.recording.bag_reader import BagReader

    with BagReader(tmp_path / "bag") as bag:
        log = [m.log_time_ns for m in bag.messages()]
        commands = {st.name: {kv.key: kv.value for kv in st.values}
                    for m in bag.messages(topics=["/sim/status"]) for st in m.message.status
                    if st.name.startswith("commands/")}
    # command_status: every participant reports once at exit; the testing units reject nothing
    assert set(commands) == {f"commands/{u}" for u in ("engine", "driveline", "mount_vehicle",
                                                        "shift_controller", "driver")}
    assert all(v == {"rejected": "0", "stale_stamps": "0", "wrong_frame": "0"} for v in commands.values())
    assert all(a <= b for a, b in zip(log, log[1:], strict=False)), "log times go backwards"
    with BagReader(tmp_path / "bag") as bag:  # in log-time order, the stamps of a topic increase
        stamps = [m.message.header.stamp.sec * 10**9 + m.message.header.stamp.nanosec
                  for m in bag.messages(topics=["/dct/clutch_command"])]
        jerk = [m.message.header.stamp.sec * 10**9 + m.message.header.stamp.nanosec
                for m in bag.messages(topics=["/vehicle/jerk"])]
    assert stamps == list(range(0, 1501 * 10**6, 10**6))
    assert jerk == sorted(jerk) and len(set(jerk)) == len(jerk)
    assert max(log) <= 1_500_000_000
    assert_bit_identical(h.results_dir, dummy_reference(ov))


@pytest.mark.skipif(not hasattr(__import__("os"), "SCHED_BATCH"), reason="SCHED_BATCH is Linux-only")
@pytest.mark.parametrize("sched", ["batch", "other"])
def test_children_run_under_the_chosen_scheduling_policy(domain_id, sched):
    """``sched='batch'`` (the default) puts every child under SCHED_BATCH, ``'other'`` leaves the
    normal policy; paced to wall time (rtf > 0), the process holding sim_clock keeps the normal
    policy either way. The results are the same bits."""
    import os
    import time

    ov = ["scenario.duration_s=1.0"]
    # a layout with a process that does not hold sim_clock (the default, single, has one process)
    h = start("dummy", backend=TESTING, overrides=ov, record=False, domain_id=domain_id, rtf=2.0,
              keep_run_dir=True, timeout_s=30.0, sched=sched, layout="plant-clock-control")
    want = {c.name: os.SCHED_OTHER if sched == "other" or "sim_clock" in (c.nodes or (c.name,)) else os.SCHED_BATCH
            for c in h.children}
    assert os.SCHED_BATCH in want.values() or sched == "other"
    seen = {}
    deadline = time.monotonic() + 20.0
    while len(seen) < len(h.children) and time.monotonic() < deadline:
        for c in h.children:
            try:
                seen[c.name] = os.sched_getscheduler(c.proc.pid)
            except OSError:  # exited already
                pass
        time.sleep(0.05)
    assert wait_or_stop(h, 120) == 0, h.error
    assert seen and all(p == want[name] for name, p in seen.items()), (seen, want)
    assert_bit_identical(h.results_dir, dummy_reference(ov))


def test_bad_sched_is_a_one_line_launch_error():
    from dct_mount_sim.launch import LaunchError

    with pytest.raises(LaunchError, match="sched: must be one of batch, other, got 'fifo'"):
        start("dummy", backend=TESTING, record=False, sched="fifo")


def test_rtf_reports_clock_lateness_in_result_and_status(domain_id, tmp_path):
    """rtf = 1: lateness of the /clock deadlines (p50 <= p99 <= max, ms) in the result and the
    final /sim/status; a free-running run has none."""
    from dct_mount_sim.recording.bag_reader import BagReader

    ov = ["scenario.duration_s=0.5"]
    h = start("dummy", backend=TESTING, overrides=ov, record=True, record_dir=str(tmp_path / "bag"),
              domain_id=domain_id, single_process=True, rtf=1.0, timeout_s=30.0)
    assert wait_or_stop(h, 120) == 0, h.error
    late = h.result["lateness_ms"]
    assert 1 <= late["deadlines"] <= 500 // 25
    assert 0.0 <= late["p50"] <= late["p99"] <= late["max"]
    with BagReader(tmp_path / "bag") as bag:
        values = [{kv.key: kv.value for kv in st.values} for m in bag.messages(topics=["/sim/status"])
                  for st in m.message.status if st.name == "sim_clock"]
    final = [v for v in values if "lateness_max_ms" in v][-1]
    assert float(final["lateness_max_ms"]) == pytest.approx(late["max"], rel=1e-3, abs=1e-3)
    assert int(final["deadlines"]) == late["deadlines"]
    h2 = start("dummy", backend=TESTING, overrides=["scenario.duration_s=0.05"], record=False, domain_id=domain_id,
               single_process=True, timeout_s=30.0)
    assert wait_or_stop(h2, 120) == 0, h2.error
    assert "lateness_ms" not in h2.result
