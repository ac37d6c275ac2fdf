"""Helpers of the user-facing tests (test/users): ROS domains, paths, processes.

A plain module (not conftest) so that the tests import it by a unique name.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import random
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"
LOCK_DIR = Path("/tmp/dct_mount_sim_ros_test_domains")
"""Same lock folder as test/ros, so a domain is never used by two tests at once."""
DOMAINS = range(40, 60)


@contextlib.contextmanager
def ros_domain():
    """Hold a free ROS_DOMAIN_ID in 40..59 (flock) for the duration of the block."""
    LOCK_DIR.mkdir(exist_ok=True)
    ids = list(DOMAINS)
    random.shuffle(ids)
    for d in ids:
        f = open(LOCK_DIR / f"{d}.lock", "w")  # noqa: SIM115 - held while the block runs
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            f.close()
            continue
        try:
            yield d
        finally:
            f.close()
        return
    raise RuntimeError("no free ROS domain id in 40..59")


def ros_env(domain: int, **extra) -> dict:
    """Environment for a child process on ``domain`` with localhost discovery."""
    env = dict(os.environ)
    env.update(ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", PYTHONUNBUFFERED="1")
    env.pop("ROS_LOCALHOST_ONLY", None)
    env["PATH"] = str(Path(sys.executable).parent) + os.pathsep + env.get("PATH", "")
    env.update(extra)
    return env


def example(name: str, *args: str, domain: int, **popen) -> subprocess.Popen:
    """Start ``examples/<name>`` with this interpreter, as a user would (its own process)."""
    popen.setdefault("stdout", subprocess.PIPE)
    popen.setdefault("stderr", subprocess.STDOUT)
    return subprocess.Popen([sys.executable, str(EXAMPLES / name), *args], env=ros_env(domain), text=True,
                            cwd=str(ROOT), **popen)


def stop(proc: subprocess.Popen, timeout: float = 10.0) -> str:
    """SIGINT, then kill after ``timeout``; returns the captured output (if piped)."""
    if proc.poll() is None:
        proc.send_signal(2)
        try:
            out, _ = proc.communicate(timeout=timeout)
            return out or ""
        except subprocess.TimeoutExpired:
            proc.kill()
    out, _ = proc.communicate()
    return out or ""


def stamp_ns(msg) -> int:
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
