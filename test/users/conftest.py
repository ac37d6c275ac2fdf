"""Fixtures of the user-facing tests: one ROS domain (40..59) per test, localhost discovery."""

from __future__ import annotations

import pytest
from userlib import ros_domain


@pytest.fixture
def user_domain(monkeypatch):
    """A ROS_DOMAIN_ID no other test holds, set in this process's environment too."""
    with ros_domain() as d:
        monkeypatch.setenv("ROS_DOMAIN_ID", str(d))
        monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        yield d


@pytest.fixture(scope="session")
def fresh_recording(tmp_path_factory):
    """Bag folder of a fresh recorded run of the real node set (start scenario, 0.3 s)."""
    import shutil

    from dct_mount_sim.launch import start

    bag = tmp_path_factory.mktemp("fresh") / "bag"
    with ros_domain() as d:
        h = start("start", overrides=["scenario.duration_s=0.3"], record_dir=str(bag), domain_id=d, timeout_s=30.0)
        rc = h.wait(timeout=300)
        if rc is None:
            h.stop()
        shutil.rmtree(h.run_dir, ignore_errors=True)
    assert rc == 0, h.error
    return bag
