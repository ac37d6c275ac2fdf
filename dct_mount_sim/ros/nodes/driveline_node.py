"""``driveline`` node: steps the DCT driveline unit; publishes joint and clutch states.

Inputs ``torque_waveform`` (engine), ``clutch_command`` (``/dct/clutch_command``),
``gear_command`` (``/dct/gear_command``), ``wheel_state`` (mount_vehicle); outputs
``crank_state``, ``reaction_waveform``, ``clutch_states`` on ``/cosim/driveline/...``;
``joint_states`` -> ``/driveline/joint_states``, ``clutch_states`` -> ``/dct/clutch_states``.
"""

from __future__ import annotations

import numpy as np

from ..cdr import JointStateCodec
from .base import ParticipantNode, exit_main, physical_ns

JOINT_NAMES = (
    "crank", "dmf_primary", "dmf_secondary", "clutch_drum", "clutch1_disc", "input_gear1",
    "countershaft1", "fd_pinion1", "clutch2_disc", "input_gear2", "countershaft2", "fd_pinion2",
    "ring_gear", "differential", "hub",
)
"""Order of the 15 inertias in the ``joint_states`` port ([t s], then angles, speeds, accelerations)."""

CLUTCH_FIELDS = ("slip", "torque", "locked", "capacity", "normal_force")
"""Per-clutch layout of the ``clutch_states`` port after its leading t [s]: slip rad/s, torque
N*m, locked 0/1, static capacity N*m, normal force N (clutch 1, then clutch 2; then the drum
speed rad/s)."""


class DrivelineNode(ParticipantNode):
    """Participant node of the ``driveline`` unit."""

    UNIT = "driveline"

    def make_human(self) -> None:
        n = len(JOINT_NAMES)
        self._js_pub = self.human_publisher("driveline_joint_states")
        self._js = JointStateCodec(JOINT_NAMES, (n, n, n))
        self._cs_pub = self.human_publisher("dct_clutch_states")
        self._cs = JointStateCodec(("clutch1", "clutch2"), (2, 2, 2))

    def publish_human(self, k: int, outputs: dict) -> None:
        j = outputs["joint_states"]
        n = len(JOINT_NAMES)
        self._js_pub.publish(self._js.encode(physical_ns(j[0]), j[1:n + 1], j[n + 1:2 * n + 1],
                                             j[2 * n + 1:3 * n + 1]))
        c = outputs["clutch_states"]
        f = len(CLUTCH_FIELDS)
        c1, c2 = 1, 1 + f
        self._cs_pub.publish(self._cs.encode(
            physical_ns(c[0]), np.array([c[c1 + 2], c[c2 + 2]]), np.array([c[c1], c[c2]]),
            np.array([c[c1 + 1], c[c2 + 1]])))


def main(args=None) -> int:
    from .base import run_main

    return run_main([DrivelineNode], args, "driveline")


if __name__ == "__main__":
    exit_main([DrivelineNode], None, "driveline")
