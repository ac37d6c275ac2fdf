"""``mount_vehicle`` node: steps the 6-DOF mount + vehicle unit; publishes the body topics.

Inputs ``reaction_waveform`` (driveline) and ``shaking_waveform`` (engine). Output
``wheel_state`` on ``/cosim/mount_vehicle/wheel_state``; ``vehicle_state``, ``mount_forces``,
``mount_total`` and ``powertrain_state`` become ``/vehicle/jerk``, ``/vehicle/accel``,
``/vehicle/odom``, ``/powertrain/odom``, ``/mount/{left,right,rear}/wrench`` and
``/mount/total_wrench`` (frames in :mod:`dct_mount_sim.ros.topics`). With ``results_dir`` set
its ``mount_vehicle.npz`` holds ``vehicle_state`` = [t s, x m, v m/s, a m/s^2, jerk m/s^3,
road load N, half-shaft torque N*m] for every tick: the jerk series the launcher turns into metrics. Every state port
starts with the time t its values belong to; the topics are stamped with it.
"""

from __future__ import annotations

import math

import numpy as np

from ...cosim import ports
from .. import topics as T
from ..cdr import ODOM_DOUBLES, FeedBlock, StampedCodec, physical_ns_array
from .base import ParticipantNode, exit_main, physical_ns

MOUNTS = ports.MOUNT_NAMES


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
    HUMAN_PORTS = ("vehicle_state", "powertrain_state", "mount_forces", "mount_total")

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
        spec = {p.name: p for p in self.units[self.UNIT].outputs}
        self._vs = spec["vehicle_state"]
        pt = spec["powertrain_state"]
        self._pt_idx = {"position": [pt.index(a) for a in "xyz"],
                        "angles": [pt.index(a) for a in ("roll", "pitch", "yaw")],
                        "rates": [pt.index(a) for a in ("vx", "vy", "vz", "wroll", "wpitch", "wyaw")]}
        mf, mt = spec["mount_forces"], spec["mount_total"]
        self._mount_idx = [[mf.index(f"{m}_{ax}") for ax in "xyz"] for m in MOUNTS]
        self._total_idx = [mt.index(f"{w}_{ax}") for w in ("force", "moment") for ax in "xyz"]
        self._vs_idx = {f: self._vs.index(f) for f in ("t", "jerk", "accel", "position", "speed")}
        self._blocks = [FeedBlock(pub.prefix, codec) for pub, codec in
                        [self._jerk, self._accel, self._odom, self._pt, *self._wrench, self._total]]

    def publish_human(self, k: int, outputs: dict) -> None:
        vs, get = outputs["vehicle_state"], self._vs.get
        ns = physical_ns(get(vs, "t"))
        three, six = self._three, self._six
        three[0] = get(vs, "jerk")  # m/s^3
        self._jerk[0].publish(self._jerk[1].encode(ns, three))
        six[:] = 0.0
        six[0] = get(vs, "accel")  # accel.linear.x m/s^2
        self._accel[0].publish(self._accel[1].encode(ns, six))
        o = self._odom_vals
        o[0] = get(vs, "position")  # pose.position.x m
        o[43] = get(vs, "speed")  # twist.linear.x m/s
        self._odom[0].publish(self._odom[1].encode(ns, o))
        p = outputs["powertrain_state"]
        pt = self._pt_idx
        q = self._pt_vals
        q[0:3] = p[pt["position"]]
        q[3:7] = rpy_to_quaternion(*(float(v) for v in p[pt["angles"]]))
        q[43:49] = p[pt["rates"]]
        self._pt[0].publish(self._pt[1].encode(ns, q))
        f = outputs["mount_forces"]
        for idx, (pub, codec) in zip(self._mount_idx, self._wrench, strict=True):
            six[0:3] = f[idx]
            six[3:6] = 0.0
            pub.publish(codec.encode(ns, six))
        self._total[0].publish(self._total[1].encode(ns, outputs["mount_total"][self._total_idx]))

    def feed_burst(self, outputs: dict) -> list[bytes]:
        vs, i = outputs["vehicle_state"], self._vs_idx
        m = len(vs)
        ns = physical_ns_array(vs[:, i["t"]])
        jerk = np.zeros((m, 3))
        jerk[:, 0] = vs[:, i["jerk"]]
        accel = np.zeros((m, 6))
        accel[:, 0] = vs[:, i["accel"]]
        odom = np.tile(self._odom_vals, (m, 1))
        odom[:, 0] = vs[:, i["position"]]
        odom[:, 43] = vs[:, i["speed"]]
        p, pt = outputs["powertrain_state"], self._pt_idx
        q = np.tile(self._pt_vals, (m, 1))
        q[:, 0:3] = p[:, pt["position"]]
        q[:, 3:7] = [rpy_to_quaternion(*(float(v) for v in row)) for row in p[:, pt["angles"]]]
        q[:, 43:49] = p[:, pt["rates"]]
        f = outputs["mount_forces"]
        wrenches = []
        for idx in self._mount_idx:
            w = np.zeros((m, 6))
            w[:, 0:3] = f[:, idx]
            wrenches.append(w)
        values = [jerk, accel, odom, q, *wrenches, outputs["mount_total"][:, self._total_idx]]
        return [block.encode(ns, v) for block, v in zip(self._blocks, values, strict=True)]


def main(args=None) -> int:
    from .base import run_main

    return run_main([MountVehicleNode], args, "mount_vehicle")


if __name__ == "__main__":
    exit_main([MountVehicleNode], None, "mount_vehicle")
