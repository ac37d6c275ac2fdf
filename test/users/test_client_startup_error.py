"""An outside controller with no node set to meet ends with one line naming what it waited for,
and on a domain above 101 says why discovery may fail there."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from dct_mount_sim.ros.lockstep import domain_port_note

pytestmark = pytest.mark.ros

SCRIPT = """
import sys
from dct_mount_sim.client import Controller

class Idle(Controller):
    def initial(self):
        return {"clutch1": 0.0, "clutch2": 0.0, "odd": 1, "even": 2, "throttle": 0.05}

    step = lambda self, t, inputs: self.initial()

sys.exit(Idle("start", startup_timeout_s=1.0).run())
"""


@pytest.mark.parametrize("domain", [230])  # no node set runs there: the tests use 1..99
def test_no_node_set_ends_the_controller_with_the_domain_note(domain):
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    p = subprocess.run([sys.executable, "-c", SCRIPT], env=env, capture_output=True, text=True, timeout=120)
    assert p.returncode == 3, p.stderr
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, p.stderr
    assert lines[0].startswith("error: shift_controller: the node set did not appear within 1 s (no sim_clock")
    assert domain_port_note(domain) in lines[0]
