"""``driveline`` node: steps the DCT driveline unit; publishes joint and clutch states.

Inputs ``torque_waveform`` (engine), ``clutch_command`` (``/dct/clutch_command``),
``gear_command`` (``/dct/gear_command``), ``wheel_state`` (mount_vehicle); outputs
``crank_state``, ``reaction_waveform``, ``clutch_states`` on ``/cosim/driveline/...``;
``joint_states`` -> ``/driveline/joint_states``, ``clutch_states`` -> ``/dct/clutch_states``.
"""

from __future__ import annotations

from ...cosim import ports
from ..cdr import FeedBlock, JointStateCodec, physical_ns_array
from .base import ParticipantNode, exit_main, physical_ns

JOINT_NAMES = ports.JOINT_NAMES
"""Order of the 15 inertias in the ``joint_states`` port (declared in :mod:`dct_mount_sim.cosim.ports`)."""


class DrivelineNode(ParticipantNode):
    """Participant node of the ``driveline`` unit."""

    UNIT = "driveline"
    HUMAN_PORTS = ("joint_states", "clutch_states")

    def make_human(self) -> None:
        n = len(JOINT_NAMES)
        self._js_pub = self.human_publisher("driveline_joint_states")
        self._js = JointStateCodec(JOINT_NAMES, (n, n, n))
        self._cs_pub = self.human_publisher("dct_clutch_states")
        self._cs = JointStateCodec(("clutch1", "clutch2"), (2, 2, 2))
        spec = {p.name: p for p in self.units[self.UNIT].outputs}
        js, cs = spec["joint_states"], spec["clutch_states"]
        self._js_t, self._js_blocks = js.index("t"), [js.slice(f) for f in ("angle", "speed", "accel")]
        self._cs_t = cs.index("t")
        self._cs_idx = [[cs.index(f"clutch{i}_{f}") for i in (1, 2)] for f in ("locked", "slip", "torque")]
        self._js_block = FeedBlock(self._js_pub.prefix, self._js)
        self._cs_block = FeedBlock(self._cs_pub.prefix, self._cs)

    def publish_human(self, k: int, outputs: dict) -> None:
        j = outputs["joint_states"]
        a, v, e = (j[s] for s in self._js_blocks)
        self._js_pub.publish(self._js.encode(physical_ns(j[self._js_t]), a, v, e))
        c = outputs["clutch_states"]
        locked, slip, torque = (c[i] for i in self._cs_idx)  # position, velocity, effort
        self._cs_pub.publish(self._cs.encode(physical_ns(c[self._cs_t]), locked, slip, torque))

    def feed_burst(self, outputs: dict) -> list[bytes]:
        j, c = outputs["joint_states"], outputs["clutch_states"]
        return [self._js_block.encode(physical_ns_array(j[:, self._js_t]), *(j[:, s] for s in self._js_blocks)),
                self._cs_block.encode(physical_ns_array(c[:, self._cs_t]), *(c[:, i] for i in self._cs_idx))]


def main(args=None) -> int:
    from .base import run_main

    return run_main([DrivelineNode], args, "driveline")


if __name__ == "__main__":
    exit_main([DrivelineNode], None, "driveline")
