"""Recorder faults: kill -9, SIGSTOP then the launcher's stop, a file-size limit (disk full).

Each bag is then readable by rosbags, mcap-ros2-support and the Foxglove stack
(tools/viewer_check) and holds every tick, without a gap, up to the fault.
"""

from __future__ import annotations

import os
import resource
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from ros_helpers import TESTING, wait_for_clock, wait_or_stop

from dct_mount_sim.launch import start

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "recording"))
from bag_viewers import assert_opens_everywhere  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.e2e]
H_COMM_NS = 1_000_000  # the testing units' tick (1 ms)
TICK_TOPIC = "/dct/clutch_command"  # stamped every tick


def _ticks(bag: Path) -> list[int]:
    from dct_mount_sim.recording.bag_reader import BagReader

    with BagReader(bag) as r:
        stamps = sorted(m.message.header.stamp.sec * 10**9 + m.message.header.stamp.nanosec
                        for m in r.messages(topics=[TICK_TOPIC]))
    return [s // H_COMM_NS for s in stamps]


def _check_bag(bag: Path) -> int:
    """Opens everywhere; ticks 0..K each once; returns K."""
    counts = assert_opens_everywhere(bag)
    ticks = _ticks(bag)
    assert ticks == list(range(len(ticks))), "ticks missing or repeated"
    assert counts[TICK_TOPIC] == len(ticks)
    return ticks[-1]


def _recorder(h):
    return next(c for c in h.children if c.role == "recorder")


def test_killed_recorder_bag_is_reindexed(domain_id, tmp_path, capfd):
    h = start("dummy", backend=TESTING, overrides=["scenario.duration_s=600"], record=True,
              record_dir=str(tmp_path / "bag"), domain_id=domain_id, rtf=1.0, timeout_s=30.0)
    try:
        assert wait_for_clock(domain_id, 1.0, handle=h), f"the run did not start: {h.error}"
        _recorder(h).proc.kill()
        rc = wait_or_stop(h, 60)
    finally:
        h.stop()
    assert rc == 1 and "recorder" in h.error and "SIGKILL" in h.error
    err = capfd.readouterr().err
    assert "ran `dct-mount-sim bag reindex`" in err
    assert h.reindex_report and "original kept as" in h.reindex_report
    last = _check_bag(tmp_path / "bag")
    assert last * H_COMM_NS >= 0.5e9  # /clock was at 1 s; a kill loses at most the last flush (0.1 s wall)


def test_stopped_recorder_is_resumed_and_closes_its_bag(domain_id, tmp_path, capfd):
    h = start("dummy", backend=TESTING, overrides=["scenario.duration_s=600"], record=True,
              record_dir=str(tmp_path / "bag"), domain_id=domain_id, rtf=1.0, timeout_s=30.0)
    try:
        assert wait_for_clock(domain_id, 1.0, handle=h), f"the run did not start: {h.error}"
        os.kill(_recorder(h).proc.pid, signal.SIGSTOP)
        time.sleep(1.0)
        rc = h.stop()
    finally:
        h.stop()
    assert rc == 128 + signal.SIGINT
    assert "is stopped (SIGSTOP); resuming it" in capfd.readouterr().err
    assert h.reindex_report is None  # closed by the recorder itself
    last = _check_bag(tmp_path / "bag")
    assert last * H_COMM_NS >= 0.99e9  # every tick up to the stall (/clock had reached 1 s)


def test_file_size_limit_stops_recorder_one_line_and_reindexes(domain_id, tmp_path):
    limit = 3 << 20

    def set_limit():
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    bag = tmp_path / "bag"
    proc = subprocess.run([sys.executable, "-m", "dct_mount_sim.cli", "launch", "dummy", "--backend", TESTING,
                           "--record-dir", str(bag), "--set", "scenario.duration_s=600", "--rtf", "1",
                           "--domain-id", str(domain_id)], preexec_fn=set_limit, capture_output=True, text=True,
                          timeout=240)
    assert proc.returncode == 1, proc.stderr
    errors = [ln for ln in proc.stderr.splitlines() if "error" in ln]
    assert len(errors) == 1, proc.stderr
    assert "writing failed on the disk mounted at" in errors[0] and str(bag) in errors[0]
    assert "File too large" in errors[0] and "Traceback" not in proc.stderr
    assert "ran `dct-mount-sim bag reindex`" in proc.stderr
    last = _check_bag(bag)
    assert last > 100
