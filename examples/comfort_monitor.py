#!/usr/bin/env python3
"""A passive comfort monitor for dct_mount_sim: plain rclpy, nothing imported from the simulator.

Subscribes to the longitudinal jerk (``/vehicle/jerk``, ``vector.x`` m/s^3) and the three mount
forces (``/mount/{left,right,rear}/wrench``, ``wrench.force`` N, frame ``vehicle``) and prints,
every ``--every`` simulated seconds (by the messages' ``header.stamp``, i.e. sim time), a line
with the running max |jerk|, the jerk RMS since the previous line and of the whole run, and the
peak force magnitude of each mount so far::

    dct-mount-sim launch start &
    python examples/comfort_monitor.py --every 0.5

It only listens: it never takes part in the lockstep and cannot slow the simulation down except
by the CPU it uses. The node set publishes the human-facing topics only while someone subscribes
(``human_topics: auto``, re-checked every 100 ticks) or always when recording, so start the
monitor before the run or record. A Python listener takes about 2,000 messages/s: when replaying
a bag into it, use ``replay --rate 0.5`` (four 1 kHz topics). It ends with a summary when ``/sim/status`` reports
``finished`` (or an error), after ``--duration`` sim seconds, or on Ctrl-C. ``--json FILE``
writes the final summary.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

MOUNTS = ("left", "right", "rear")


def stamp_s(msg) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


class ComfortMonitor(Node):
    def __init__(self, every_s: float, duration_s: float | None, out=sys.stdout):
        super().__init__("comfort_monitor")
        # reliable, deep history: the node set publishes at 1 kHz and we do not want gaps
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        self.create_subscription(Vector3Stamped, "/vehicle/jerk", self.on_jerk, qos)
        for m in MOUNTS:
            self.create_subscription(WrenchStamped, f"/mount/{m}/wrench", self._on_mount(m), qos)
        self.create_subscription(DiagnosticArray, "/sim/status", self.on_status, 10)
        self.every = every_s
        self.duration = duration_s
        self.out = out
        self.n = 0
        self.received = 0  # messages of all topics (to tell when the queues are drained)
        self.sum_sq = 0.0
        self.max_abs = 0.0
        self.t_max = 0.0
        self.win_n = 0
        self.win_sq = 0.0
        self.next_report = every_s
        self.t_last = 0.0
        self.peak = dict.fromkeys(MOUNTS, 0.0)
        self.finished = None  # final sim_clock message once the run is over

    def on_jerk(self, msg: Vector3Stamped) -> None:
        self.received += 1
        j = msg.vector.x
        t = stamp_s(msg)
        if not math.isfinite(j):
            return
        while t >= self.next_report:
            self.report(self.next_report)
            self.next_report += self.every
        self.n += 1
        self.sum_sq += j * j
        self.win_n += 1
        self.win_sq += j * j
        self.t_last = t
        if abs(j) > self.max_abs:
            self.max_abs, self.t_max = abs(j), t
        if self.duration is not None and t >= self.duration:
            self.finished = self.finished or "duration reached"

    def _on_mount(self, name: str):
        def callback(msg: WrenchStamped) -> None:
            self.received += 1
            f = msg.wrench.force
            mag = math.sqrt(f.x * f.x + f.y * f.y + f.z * f.z)
            if mag > self.peak[name]:
                self.peak[name] = mag

        return callback

    def on_status(self, msg: DiagnosticArray) -> None:
        for st in msg.status:
            if st.name == "sim_clock" and (st.message == "finished" or st.level == DiagnosticStatus.ERROR):
                self.finished = st.message

    def summary(self) -> dict:
        return {"sim_time_s": self.t_last, "samples": self.n, "jerk_max_abs_m_s3": self.max_abs,
                "jerk_max_at_s": self.t_max, "jerk_rms_m_s3": math.sqrt(self.sum_sq / self.n) if self.n else 0.0,
                "mount_peak_force_n": dict(self.peak)}

    def report(self, t: float) -> None:
        win = math.sqrt(self.win_sq / self.win_n) if self.win_n else 0.0
        s = self.summary()
        peaks = " ".join(f"{m} {self.peak[m]:7.0f}" for m in MOUNTS)
        print(f"t = {t:6.2f} s  max|jerk| {s['jerk_max_abs_m_s3']:7.2f} m/s^3 (at {s['jerk_max_at_s']:.2f} s)  "
              f"interval rms {win:6.2f}  rms {s['jerk_rms_m_s3']:6.2f}  peak mount force [N] {peaks}",
              file=self.out, flush=True)
        self.win_n, self.win_sq = 0, 0.0


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--every", type=float, default=0.5, help="report period in simulated seconds (default 0.5)")
    p.add_argument("--duration", type=float, default=None, help="stop after this many simulated seconds")
    p.add_argument("--timeout", type=float, default=300.0, help="give up after this many wall seconds (default 300)")
    p.add_argument("--json", default=None, metavar="FILE", help="write the final summary as JSON")
    args = p.parse_args(argv)
    if args.every <= 0:
        print("comfort_monitor: --every must be > 0", file=sys.stderr)
        return 2
    rclpy.init()
    node = ComfortMonitor(args.every, args.duration)
    t_end = time.monotonic() + args.timeout
    code = 0
    try:
        while rclpy.ok() and node.finished is None and time.monotonic() < t_end:
            rclpy.spin_once(node, timeout_sec=0.1)
        # take what is still queued (the last ticks may arrive after "finished"): until 0.5 s idle
        t_drain = time.monotonic() + 5.0
        while rclpy.ok() and time.monotonic() < t_drain:
            n = node.received
            rclpy.spin_once(node, timeout_sec=0.5)
            if node.received == n and node.finished is not None:
                break
        if node.finished is None:
            print("comfort_monitor: timeout", file=sys.stderr)
            code = 1
    except (KeyboardInterrupt, ExternalShutdownException):
        code = 130
    s = node.summary()
    node.report(s["sim_time_s"])
    print("comfort summary: " + json.dumps(s), flush=True)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(s, f, indent=2)
    node.destroy_node()
    rclpy.try_shutdown()
    return code


if __name__ == "__main__":
    sys.exit(main())
