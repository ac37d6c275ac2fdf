"""``mount_vehicle`` node: steps the 6-DOF mount + vehicle unit; publishes the body topics.

Inputs ``reaction_waveform`` (driveline) and ``shaking_waveform`` (engine). Output
``wheel_state`` on ``/cosim/mount_vehicle/wheel_state``; ``vehicle_state``, ``mount_forces``,
``mount_total`` and ``powertrain_state`` become ``/vehicle/jerk``, ``/vehicle/accel``,
``/vehicle/odom``, ``/powertrain/odom``, ``/mount/{left,right,rear}/wrench`` and
``/mount/total_wrench`` (frames in :mod:`dct_mount_sim.ros.topics`). With ``results_dir`` set
its ``mount_vehicle.npz`` holds ``vehicle_state`` = [t s, x m, v m/s, a m/s^2, jerk m/s^3,
road load N] for every tick: the jerk series the launcher turns into metrics. Every state port
starts with the time t its values belong to; the topics are stamped with it.
"""

from __future__ import annotations

import math

import numpy as np

from .. import topics as T
from ..cdr import ODOM_DOUBLES, StampedCodec
from .base import ParticipantNode, exit_main, physical_ns

MOUNTS = ("left", "right", "rear")


def rpy_to_quaternion(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of the rotation R = Rz(yaw) Ry(pitch) Rx(roll); angles in rad."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy, cr * cp * cy + sr * sp * sy)


class MountVehicleNode(ParticipantNode):
    """Participant node of the ``mount_vehicle`` unit."""

    UNIT = "mount_vehicle"

    def make_human(self) -> None:
        v = T.VEHICLE_FRAME
        self._jerk = (self.human_publisher("vehicle_jerk"), StampedCodec(v, 3))
        self._accel = (self.human_publisher("vehicle_accel"), StampedCodec(v, 6))
        self._odom = (self.human_publisher("vehicle_odom"), StampedCodec(T.ODOM_FRAME, ODOM_DOUBLES, (v,)))
        self._pt = (self.human_publisher("powertrain_odom"),
                    StampedCodec(v, ODOM_DOUBLES, (T.POWERTRAIN_FRAME,)))
        self._wrench = [(self.human_publisher(f"mount_{m}_wrench"), StampedCodec(v, 6)) for m in MOUNTS]
        self._total = (self.human_publisher("mount_total_wrench"), StampedCodec(v, 6))
        self._odom_vals = np.zeros(ODOM_DOUBLES)
        self._odom_vals[6] = 1.0  # identity orientation
        self._pt_vals = np.zeros(ODOM_DOUBLES)
        self._six = np.zeros(6)
        self._three = np.zeros(3)

    def publish_human(self, k: int, outputs: dict) -> None:
        vs = outputs["vehicle_state"]  # t, x, v, a, jerk, road load
        ns = physical_ns(vs[0])
        three, six = self._three, self._six
        three[0] = vs[4]  # jerk m/s^3
        self._jerk[0].publish(self._jerk[1].encode(ns, three))
        six[:] = 0.0
        six[0] = vs[3]  # accel.linear.x m/s^2
        self._accel[0].publish(self._accel[1].encode(ns, six))
        o = self._odom_vals
        o[0] = vs[1]  # pose.position.x m
        o[43] = vs[2]  # twist.linear.x m/s
        self._odom[0].publish(self._odom[1].encode(ns, o))
        p = outputs["powertrain_state"][1:]  # 6 displacements m/rad, 6 rates
        q = self._pt_vals
        q[0:3] = p[0:3]
        q[3:7] = rpy_to_quaternion(float(p[3]), float(p[4]), float(p[5]))
        q[43:49] = p[6:12]
        self._pt[0].publish(self._pt[1].encode(ns, q))
        f = outputs["mount_forces"][1:]
        for i, (pub, codec) in enumerate(self._wrench):
            six[0:3] = f[3 * i:3 * i + 3]
            six[3:6] = 0.0
            pub.publish(codec.encode(ns, six))
        self._total[0].publish(self._total[1].encode(ns, outputs["mount_total"][1:7]))


def main(args=None) -> int:
    from .base import run_main

    return run_main([MountVehicleNode], args, "mount_vehicle")


if __name__ == "__main__":
    exit_main([MountVehicleNode], None, "mount_vehicle")
