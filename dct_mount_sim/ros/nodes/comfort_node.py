"""``comfort`` node: live driveability values on ``/vehicle/comfort`` (optional, ``launch --comfort``).

A thin adapter around :class:`dct_mount_sim.driveability.live.RunningComfort`: it subscribes to
``/vehicle/accel`` (``accel.linear.x``, header stamp = sim time), feeds every sample to it, and
publishes a ``diagnostic_msgs/DiagnosticArray`` on ``/vehicle/comfort`` every
``report_period_s`` (0.1 s) of simulated time, stamped with that time: one status ``comfort``
with the running values (``a_w_now_m_s2``, ``a_w_running_m_s2`` = 1 s running RMS,
``a_w_m_s2``, ``mtvv_m_s2``, ``vdv_m_s1_75``, ``crest_factor`` since the start), the current
event window, and ``WINDOW.KEY`` for every metric of each event window that has ended (rating
included; docs/metrics.md). Bad input (a sample rate below 250 Hz, NaN) turns the status to
ERROR with a one-line message; the node keeps following the run.

Lockstep: the node is a *follower* (like the recorder driver): it publishes ``/sim/progress``
(name ``comfort``, stamp = the newest acceleration sample it has taken), and the launcher lists
it in sim_clock's ``followers``, so tick 0 waits for it and the run never gets more than
``lead_ticks`` ahead of it: no sample is lost, and every report is published before the run
ends. It steps no unit and exits 0 after the last tick's sample (or on SIGINT/SIGTERM).
"""

from __future__ import annotations

import sys
import time

from rclpy.node import Node

from ...constants import NS
from .. import backend as B
from .. import cdr
from .. import lockstep as L
from .. import topics as T
from .base import COMMON_PARAMS, ParamError, declare, load_backend, validate_common

COMFORT_TOPIC = T.COMFORT_TOPIC
ACCEL_TOPIC = "/vehicle/accel"
NODE_NAME = "comfort"
PROGRESS_MIN_PERIOD_S = 0.01
PROGRESS_REPEAT_S = 0.3

COMFORT_PARAMS = {
    "report_period_s": (0.1, "publish /vehicle/comfort every this many simulated seconds"),
    "weighting": ("Wd", "ISO 2631-1 frequency weighting: Wd (longitudinal x axis) | Wk"),
}


class ComfortNode(Node):
    def __init__(self, node_name: str = NODE_NAME, **kwargs):
        super().__init__(node_name, **kwargs)
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import AccelStamped
        from sensor_msgs.msg import JointState

        from ...driveability import WEIGHTINGS
        from ...driveability.live import RunningComfort
        from ...metrics import scenario_pedal

        self.params = declare(self, COMMON_PARAMS)
        self.params.update(declare(self, COMFORT_PARAMS))
        validate_common(self.params)
        p = self.params
        if not p["report_period_s"] > 0:
            raise ParamError(f"report_period_s: must be > 0, got {p['report_period_s']}")
        if p["weighting"] not in WEIGHTINGS:
            raise ParamError(f"weighting: '{p['weighting']}' unknown (choose from {', '.join(WEIGHTINGS)})")
        self.config, _units, self.n_ticks = load_backend(p)
        scen = self.config.scenario
        self.h_ns = int(round(B.h_comm_s(self.config) * 1e9))
        # the human-facing samples are stamped 0 .. (n_ticks - 1) h; the participants' final
        # heartbeat is n_ticks h (sim_clock's "completed" count)
        self.end_ns = (self.n_ticks - 1) * self.h_ns
        self.live = RunningComfort(scen.events, p["weighting"],
                                   pedal=lambda t: float(scenario_pedal(scen, [t])[0]))
        self.period_ns = int(round(p["report_period_s"] * 1e9))
        self.next_report_ns = self.period_ns
        self.window_values: dict = {}
        self.error: str | None = None
        self.newest_ns = -1
        self.pub = self.create_publisher(DiagnosticArray, COMFORT_TOPIC, T.human_qos())
        self.progress = self.create_publisher(JointState, T.PROGRESS_TOPIC, T.progress_qos())
        self.codec = cdr.JointStateCodec((NODE_NAME,), (0, 0, 0))
        # reliable keep-last 1000: the samples arrive at 1 kHz, in bursts when recording
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        self.sub = self.create_subscription(AccelStamped, ACCEL_TOPIC, self.on_accel, qos)

    def on_accel(self, msg) -> None:
        from ...driveability import DriveabilityError

        ns = msg.header.stamp.sec * NS + msg.header.stamp.nanosec
        if ns <= self.newest_ns:
            return
        self.newest_ns = ns
        while ns >= self.next_report_ns and self.next_report_ns < self.end_ns:
            self.report(self.next_report_ns)
            self.next_report_ns += self.period_ns
        if self.error is None:
            try:
                self.live.add(ns * 1e-9, float(msg.accel.linear.x))
                for name, vals in self.live.completed_windows().items():
                    self.window_values[name] = vals
            except DriveabilityError as exc:
                self.error = f"{ACCEL_TOPIC}: {exc}"
        if ns >= self.end_ns:
            self.report(ns)

    def report(self, stamp_ns: int) -> None:
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

        st = DiagnosticStatus(name=NODE_NAME, hardware_id="dct_mount_sim")
        values = []
        if self.error is not None:
            st.level, st.message = DiagnosticStatus.ERROR, self.error
        else:
            st.level = DiagnosticStatus.OK
            win = self.live.current_window()
            st.message = f"window {win}" if win else "between event windows"
            for k, v in self.live.values().items():
                values.append(KeyValue(key=k, value=f"{v:.6g}"))
        for name, vals in self.window_values.items():
            for k, v in vals.items():
                values.append(KeyValue(key=f"{name}.{k}", value="" if v is None else
                                       (v if isinstance(v, str) else f"{v:.6g}")))
        st.values = values
        arr = DiagnosticArray(status=[st])
        L.set_stamp(arr.header.stamp, stamp_ns)
        self.pub.publish(arr)


def run(node: ComfortNode, stop: L.StopRequest) -> int:
    """Spin until the last tick's sample is taken (or a signal); progress on /sim/progress."""
    from rclpy.executors import SingleThreadedExecutor

    ex = SingleThreadedExecutor(context=node.context)
    ex.add_node(node)
    # present on /sim/progress (sim_clock may grant tick 0) once the acceleration publisher is matched
    while stop.signum is None and node.sub.get_publisher_count() == 0 and node.context.ok():
        ex.spin_once(timeout_sec=0.05)
    node.progress.publish(node.codec.encode(0))
    sent_ns, sent_wall = 0, time.monotonic()
    while stop.signum is None and node.context.ok() and node.newest_ns < node.end_ns:
        ex.spin_once(timeout_sec=0.05)
        now = time.monotonic()
        fresh = node.newest_ns > sent_ns and now - sent_wall >= PROGRESS_MIN_PERIOD_S
        if fresh or now - sent_wall >= PROGRESS_REPEAT_S:
            node.progress.publish(node.codec.encode(max(node.newest_ns, 0)))
            sent_ns, sent_wall = node.newest_ns, now
    # done: report what the participants report at their end, so sim_clock counts the follower finished
    node.progress.publish(node.codec.encode(max(node.newest_ns, node.n_ticks * node.h_ns)))
    from rclpy.duration import Duration

    node.pub.wait_for_all_acked(Duration(seconds=2.0))
    node.progress.wait_for_all_acked(Duration(seconds=1.0))
    return 0


def main(args=None) -> int:
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    stop = L.StopRequest()
    stop.install()
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    node = None
    try:
        try:
            node = ComfortNode()
        except ParamError as exc:
            print(f"comfort: {exc}", file=sys.stderr, flush=True)
            return L.EXIT_CONFIG
        stop.deferred = True
        return run(node, stop)
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
