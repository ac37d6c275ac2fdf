"""One node set per ROS domain on this machine: the launcher's domain lock refuses a second
launch before it starts anything, frees the domain when the run ends, and is not kept by forked
children."""

from __future__ import annotations

import os
import subprocess
import sys
import time

import pytest

from dct_mount_sim.launch import domain_lock as L


@pytest.fixture
def lock_dir(tmp_path, monkeypatch):
    monkeypatch.setattr(L, "LOCK_DIR", tmp_path)
    return tmp_path


def test_second_lock_on_a_domain_is_refused_naming_it_and_the_holder(lock_dir):
    a = L.acquire(17)
    try:
        with pytest.raises(L.DomainTaken) as err:
            L.acquire(17)
        msg = str(err.value)
        assert "\n" not in msg
        assert "another node set runs on ROS_DOMAIN_ID 17" in msg and f"launcher pid {os.getpid()}" in msg, msg
        assert err.value.exit_code == 1
        L.acquire(18).release()  # another domain is free
    finally:
        a.release()
    b = L.acquire(17)  # released: free again
    assert b.held
    b.release()
    b.release()  # idempotent
    assert not b.held


def test_lock_is_held_across_processes_and_freed_when_the_holder_dies(lock_dir):
    code = ("import sys, time; from dct_mount_sim.launch import domain_lock as L; from pathlib import Path; "
            f"L.LOCK_DIR = Path({str(lock_dir)!r}); L.acquire(21); print('held', flush=True); time.sleep(60)")
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "held"
        with pytest.raises(L.DomainTaken):
            L.acquire(21)
    finally:
        proc.kill()
        proc.wait(10)
    L.acquire(21).release()  # the kernel released the killed holder's lock


def test_forked_child_does_not_keep_the_domain(lock_dir):
    a = L.acquire(23)
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:  # pragma: no cover - the child: outlives the parent's release below
        os.close(r)
        os.write(w, b"x")
        time.sleep(3)
        os._exit(0)
    os.close(w)
    try:
        assert os.read(r, 1) == b"x"
        a.release()
        L.acquire(23).release()  # the child still runs, yet the domain is free
    finally:
        os.close(r)
        os.kill(pid, 9)
        os.waitpid(pid, 0)


def test_cli_refuses_a_taken_domain_with_one_line_and_exit_1(lock_dir, tmp_path):
    held = L.acquire(29)
    try:
        code = ("import sys; from pathlib import Path; from dct_mount_sim.launch import domain_lock as L; "
                f"L.LOCK_DIR = Path({str(lock_dir)!r}); from dct_mount_sim import cli; "
                "sys.exit(cli.main(['launch', 'start', '--domain-id', '29', '--no-record']))")
        run_tmp = tmp_path / "tmp"
        run_tmp.mkdir()
        proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                              cwd=tmp_path, env={**os.environ, "TMPDIR": str(run_tmp)})
    finally:
        held.release()
    assert proc.returncode == 1, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert lines == [f"dct-mount-sim launch: another node set runs on ROS_DOMAIN_ID 29 on this machine "
                     f"(launcher pid {os.getpid()}); use another --domain-id (lock {lock_dir}/"
                     "dct_mount_sim-domain-29.lock)"], proc.stderr
    assert "Traceback" not in proc.stderr
    assert not list(tmp_path.glob("bags*")), "a refused launch wrote no bag"
    assert not list(run_tmp.iterdir()), "a refused launch made no run folder (nothing was started)"


def test_a_domain_above_101_comes_with_the_port_note():
    """Domains 0..101 keep their DDS ports below Linux's ephemeral range; above it the launcher,
    sim_clock's start-up error and the client's say why discovery may fail."""
    from dct_mount_sim.ros.lockstep import SimClock, domain_port_note
    from dct_mount_sim.ros.lockstep.graph import SAFE_DOMAIN_MAX

    assert SAFE_DOMAIN_MAX == 101
    # port base 7400 + 250 d; participant i uses up to base + 11 + 2 i: 0..101 stay below 32768
    assert 7400 + 250 * 101 + 11 + 2 * 50 < 32768 <= 7400 + 250 * 102
    assert domain_port_note(0) == domain_port_note(101) == ""
    for d in (102, 193, 232):
        note = domain_port_note(d)
        assert note.startswith(f"ROS_DOMAIN_ID {d} is above 101: ") and note.endswith("0..101 are safe")

    class FakeContext:
        def get_domain_id(self):
            return 193

    class FakeNode:
        context = FakeContext()

        def get_publishers_info_by_topic(self, topic):
            return []

    clock = SimClock.__new__(SimClock)  # only the diagnosis: no node set
    clock.node, clock.external, clock.progress_topic = FakeNode(), ["shift_controller"], {
        "shift_controller": "/dct/clutch_command"}
    why = clock._why_missing("shift_controller")
    assert "no publisher of it discovered" in why and domain_port_note(193) in why
