"""Fixtures of the ROS tier: one ROS domain per test (helpers in ros_helpers.py)."""

from __future__ import annotations

import fcntl
import random
from pathlib import Path

import pytest

LOCK_DIR = Path("/tmp/dct_mount_sim_ros_test_domains")
DOMAINS = range(1, 60)  # 60..99 belong to the recording tests


@pytest.fixture
def domain_id(monkeypatch):
    """A ROS_DOMAIN_ID no other test on this machine holds (flock on /tmp), localhost discovery."""
    LOCK_DIR.mkdir(exist_ok=True)
    ids = list(DOMAINS)
    random.shuffle(ids)
    for d in ids:
        f = open(LOCK_DIR / f"{d}.lock", "w")  # noqa: SIM115 - held for the test
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            f.close()
            continue
        monkeypatch.setenv("ROS_DOMAIN_ID", str(d))
        monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        try:
            yield d
        finally:
            f.close()
        return
    pytest.skip("no free ROS domain id")
