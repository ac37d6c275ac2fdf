"""sim_clock stopped and resumed (SIGSTOP / SIGCONT); the recorder-fell-behind warning."""

from __future__ import annotations

import os
import signal
import time
from types import SimpleNamespace

import pytest
from ros_helpers import TESTING, wait_for_clock

from dct_mount_sim.launch import start
from dct_mount_sim.launch.launcher import format_metrics
from dct_mount_sim.launch.report import check_recording
from dct_mount_sim.ros.backend import h_ns


def _stop_clock_for(h, seconds):
    clock = next(c for c in h.children if c.name == "sim_clock")
    os.kill(clock.proc.pid, signal.SIGSTOP)
    t0 = time.monotonic()
    while time.monotonic() - t0 < seconds and h.poll() is None:
        time.sleep(0.05)
    if clock.proc.poll() is None:
        os.kill(clock.proc.pid, signal.SIGCONT)


@pytest.mark.ros
@pytest.mark.e2e
def test_stopped_and_resumed_sim_clock_resumes_the_run(domain_id):
    """Stopped longer than the lockstep timeout (4 s) but shorter than the participants' backstop
    (8 s): sim_clock does not blame the participants for its own pause, the run finishes."""
    # 6 s at rtf 1: the pause lands while the participants still have ticks to run (they run up
    # to lead_ticks ahead of /clock; a participant that is done has no /clock to miss)
    h = start("dummy", backend=TESTING, overrides=["scenario.duration_s=6"], record=False,
              domain_id=domain_id, rtf=1.0, timeout_s=4.0, keep_run_dir=True)
    try:
        assert wait_for_clock(domain_id, 0.3, handle=h), f"the run did not start: {h.error}"
        _stop_clock_for(h, 5.0)
        rc = h.wait(60)
    finally:
        h.stop()
    logs = h.run_dir / "logs"
    assert rc == 0, (h.error, (logs / "sim_clock.log").read_text()[-3000:])
    assert "sim_clock: warning: did not run for" in (logs / "sim_clock.log").read_text()
    assert "no /clock from sim_clock for" in (logs / "engine.log").read_text()
    assert "/clock is back after" in (logs / "engine.log").read_text()


@pytest.mark.ros
@pytest.mark.e2e
def test_sim_clock_stopped_too_long_is_named(domain_id):
    """Stopped past the participants' backstop (2 x the 4 s lockstep timeout): sim_clock is named."""
    h = start("dummy", backend=TESTING, overrides=["scenario.duration_s=30"], record=False,
              domain_id=domain_id, rtf=1.0, timeout_s=4.0)
    try:
        assert wait_for_clock(domain_id, 0.3, handle=h), f"the run did not start: {h.error}"
        _stop_clock_for(h, 14.0)
        rc = h.wait(30)
    finally:
        h.stop()
    assert rc == 1
    assert "sim_clock is not running" in h.error and "sim_clock was stopped (SIGSTOP)" in h.error


def _handle_for(bag, n_ticks):
    from dct_mount_sim.ros import topics as T

    without = tuple(sorted({h.unit for h in T.HUMAN_TOPICS} - {"shift_controller"}))
    from dct_mount_sim.params import load_config

    return SimpleNamespace(recording_path=str(bag), n_ticks=n_ticks, human_period_ticks=1, without=without,
                           config=load_config("start"))


def _bag_with_commands(tmp_path, n_clutch, n_other):
    """Every topic the check expects (shift_controller's) with ``n_other`` messages stamped at ticks
    0, 1, ..., the clutch command with ``n_clutch`` (stamps repeat past ``n_other``)."""
    from dct_mount_sim.recording import msgdefs
    from dct_mount_sim.recording.bag_writer import BagWriter
    from dct_mount_sim.ros import topics as T

    types = T.recorded_topics()
    topics = {topic for topic, _f, _n in T.COMMAND_PORTS.values()}
    topics |= {h.topic for h in T.HUMAN_TOPICS if h.unit == "shift_controller"}
    with BagWriter(tmp_path / "bag") as w:
        for topic in sorted(topics):
            msg = msgdefs.get_message_class(types[topic])()
            w.add_topic(topic, types[topic])
            for i in range(n_clutch if topic == "/dct/clutch_command" else n_other):
                k = i % n_other  # ticks 0, 1, ...; past n_other messages the stamps repeat
                msg.header.stamp.sec, msg.header.stamp.nanosec = 0, k * 1_000_000
                w.write_message(topic, msg, log_time_ns=i)
    return tmp_path / "bag"


@pytest.mark.parametrize("n_messages, complete", [(8, False), (14, True)])
def test_fell_behind_warning_only_when_messages_are_missing(tmp_path, n_messages, complete):
    """Missing ticks: incomplete, "the recorder fell behind"; re-sent stamps (more messages than
    ticks, every tick present): complete and no such warning."""
    bag = _bag_with_commands(tmp_path, n_messages, 11)
    h = _handle_for(bag, 10)  # 11 expected per command topic
    check = check_recording(h.recording_path, h.n_ticks, h_ns(h.config), h.human_period_ticks, h.without)
    assert check["recording_complete"] is complete
    text = format_metrics({"scenario": "x", **check})
    assert ("the recorder fell behind" in text) is not complete
