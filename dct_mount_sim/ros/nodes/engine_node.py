"""``engine`` node: steps the engine unit; publishes ``/engine/torque``.

Inputs ``crank_state`` (driveline bundle) and ``throttle_command`` (``/engine/torque_request``);
outputs ``torque_waveform``, ``shaking_waveform``, ``engine_state`` in the bundle
``/cosim/engine/outputs``. ``engine_state`` = [t s, torque N*m, mean torque N*m, speed rad/s]
is re-published as ``/engine/torque`` (names [engine, engine_mean], velocity rad/s, effort
N*m), stamped with its own time t.
"""

from __future__ import annotations

import numpy as np

from ..cdr import FeedBlock, JointStateCodec, physical_ns_array
from .base import ParticipantNode, exit_main, physical_ns


class EngineNode(ParticipantNode):
    """Participant node of the ``engine`` unit."""

    UNIT = "engine"
    HUMAN_PORTS = ("engine_state",)

    def make_human(self) -> None:
        self._torque_pub = self.human_publisher("engine_torque")
        self._torque = JointStateCodec(("engine", "engine_mean"), (0, 2, 2))
        self._torque_block = FeedBlock(self._torque_pub.prefix, self._torque)
        spec = next(p for p in self.units[self.UNIT].outputs if p.name == "engine_state")
        self._es_idx = [spec.index(f) for f in ("t", "torque", "mean_torque", "speed")]

    def publish_human(self, k: int, outputs: dict) -> None:
        es = outputs["engine_state"]
        t, torque, mean, speed = (es[i] for i in self._es_idx)
        self._torque_pub.publish(self._torque.encode(
            physical_ns(t), (), np.array([speed, speed]), np.array([torque, mean])))

    def feed_burst(self, outputs: dict) -> list[bytes]:
        es = outputs["engine_state"]
        t, torque, mean, speed = (es[:, i] for i in self._es_idx)
        return [self._torque_block.encode(physical_ns_array(t), np.stack([speed, speed], axis=1),
                                          np.stack([torque, mean], axis=1))]


def main(args=None) -> int:
    from .base import run_main

    return run_main([EngineNode], args, "engine")


if __name__ == "__main__":
    exit_main([EngineNode], None, "engine")
