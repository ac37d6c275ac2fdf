"""Run the recorder node with a draining wait loop and lockstep back-pressure.

``python -m dct_mount_sim.ros.recorder_driver --ros-args ...`` creates the recorder node of
:mod:`dct_mount_sim.ros.recorder_node` (same node name ``recorder``, same parameters, same
bag) but spins it differently:

* one persistent rcl wait set over all its subscriptions; every wake takes *every* ready
  message of every subscription (instead of one executor pass per message), so a recorder
  that fell behind catches up in batches;
* it publishes ``/sim/progress`` (name ``[recorder]``, stamp = the newest stamp it has written
  on the followed topic, parameter ``follow_topic``, default ``/dct/clutch_command``: a
  lockstep topic stamped every tick, taken from its entries in the recorder feed when the
  launcher's controller feeds it). ``sim_clock`` with ``followers: [recorder]`` then never
  lets the simulation run more than ``lead_ticks`` ahead of what is in the bag, so the
  recorder's keep-last history cannot overflow and the recording is complete;
* with ``use_sim_time`` its clock (the bag's log time) follows the stamps of that topic, tick by
  tick, instead of ``/clock`` (which sim_clock publishes every ``clock_period_ticks`` ticks): the
  log time of a message is the newest lockstep time the recorder had seen when it took it.

Timers and services of the node (graph discovery of untyped topics) are served by an executor
pass every 0.25 s. SIGINT/SIGTERM: drain what has arrived (at most 1 s), close the bag, exit 0.
"""

from __future__ import annotations

import sys
import time
from contextlib import ExitStack

from . import cdr
from . import topics as T
from .lockstep import StopRequest

FOLLOW_DEFAULT = "/dct/clutch_command"
BATCH = 64
"""Messages taken from one subscription per wake before the others get their turn."""
PROGRESS_MIN_PERIOD_S = 0.01
"""At most one progress heartbeat per this many wall seconds (plus one at each stop). Each
heartbeat is a DDS publication (~15 % of the recorder's CPU at 2 ms); 10 ms is still a fraction
of the lockstep lead (``lead_ticks``, default 100 ticks = 100 ms at real time)."""
PROGRESS_REPEAT_S = 0.3
"""While idle, repeat the last heartbeat after this many wall seconds (as a blocked participant
does): sim_clock ignores a repeated stamp, so this only matters when an earlier heartbeat was lost."""
QUIET_S = 0.1
"""No message on a followed or node-stamped topic for this many wall seconds = the recorder is
idle (everything that arrived is taken). Measured on data topics only: ``/clock`` and
``/sim/status`` keep coming during a stall (sim_clock re-publishes ``/clock`` every 0.1 s), and a
wait that they end must not count as busy."""
FLUSH_PERIOD_S = 0.1
"""The bag's chunk in progress is written to the file every this many wall seconds (one chunk,
with its indexes, per flush), so kill -9 of the recorder loses at most this much (``bag reindex``)."""
DRAIN_PAUSE_S = 0.005
"""After a wake that took messages, pause this long before waiting again, so that the next wake
takes a batch: the recorder is a sink, its latency only matters against the lead bound, and
every wake-up costs about as much as a message (docs/lockstep.md, "The defaults, and why")."""


def _dispatch(sub, taken) -> None:
    from rclpy.subscription import Subscription

    msg, info = taken
    if sub._callback_type is Subscription.CallbackType.MessageOnly:
        sub.callback(msg)
    else:
        sub.callback(msg, info)


def run(node, stop: StopRequest, follow_topic: str) -> None:
    """Drain loop until ``stop``; publishes progress on :data:`topics.PROGRESS_TOPIC`."""
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
    from rclpy.time import Time
    from sensor_msgs.msg import JointState

    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    progress = node.create_publisher(JointState, T.PROGRESS_TOPIC, T.progress_qos())
    codec = cdr.JointStateCodec(("recorder",), (0, 0, 0))
    follow = node.resolve_topic_name(follow_topic)
    last_ns = [0]
    override_ns = [0]  # the clock's ROS time override (log time under sim time)
    newest_raw = {}  # topic -> last message taken on a node-stamped topic (header stamp first)
    stamped_topics = {node.resolve_topic_name(t) for t in T.recorded_topics()
                      if t not in (T.CLOCK_TOPIC, T.STATUS_TOPIC)}
    progress.publish(codec.encode(0))  # present: sim_clock may grant tick 0
    sent_ns, sent_wall = 0, time.monotonic()
    last_data_wall = time.monotonic()  # end of the last wake that took a followed or node-stamped message
    next_housekeeping = time.monotonic()
    clock = node.get_clock()

    def is_time_source(s) -> bool:  # the node's own TimeSource /clock subscription (not raw)
        return s.topic_name == "/clock" and not s.raw

    # the clock follows the lockstep stamps only: the TimeSource's /clock subscription would set
    # it back (to /clock, up to lead_ticks behind) whenever an executor pass ran its callback
    for s in [s for s in node.subscriptions if is_time_source(s)]:
        node.destroy_subscription(s)
    subs = list(node.subscriptions)

    feed_sub = node.feed_subscription

    def plan(subs):
        """Per subscription (sub, handle, msg_type, raw, topic, kind, recorded): the property
        lookups done once (each costs a call into rclpy's C layer)."""
        recorded = {id(sub): t for t, sub in node.recorded_subscriptions().items()}
        out = []
        for s in subs:
            topic = s.topic_name
            kind = ("follow" if topic == follow and s.raw else "time" if is_time_source(s)
                    else "feed" if s is feed_sub
                    else "stamped" if s.raw and topic in stamped_topics else "other")
            out.append((s, s.handle, s.msg_type, s.raw, topic, kind, recorded.get(id(s)) == topic))
        return out

    flushed_wall = time.monotonic()
    while stop.signum is None and node.context.ok():
        now = time.monotonic()
        if now >= next_housekeeping or len(node.subscriptions) != len(subs):
            for _ in range(3):
                executor.spin_once(timeout_sec=0.0)
            subs = list(node.subscriptions)
            next_housekeeping = time.monotonic() + 0.25
        entries = plan(subs)
        sim_time = clock.ros_time_is_active
        with ExitStack() as stack:
            for s in subs:
                stack.enter_context(s.handle)
            stack.enter_context(node.context.handle)
            ws = _rclpy.WaitSet(len(subs), 0, 0, 0, 0, 0, node.context.handle)
            ws.clear_entities()
            for s in subs:
                ws.add_subscription(s.handle)
            while stop.signum is None and time.monotonic() < next_housekeeping:
                ws.wait(100_000_000)
                ready = set(ws.get_ready_entities("subscription"))
                took_data = False  # a message on a followed or node-stamped topic in this wake
                # every ready subscription gets up to BATCH messages, then the wait set is
                # refreshed (returns at once while anything is ready): no topic can starve
                for s, handle, msg_type, raw, topic, kind, recorded in entries:
                    if handle.pointer not in ready:
                        continue
                    for _ in range(BATCH):
                        taken = handle.take_message(msg_type, raw)
                        if taken is None:
                            break
                        if kind == "follow":
                            ns = cdr.decode_stamp(taken[0])
                            if ns > last_ns[0]:
                                last_ns[0] = override_ns[0] = ns
                                clock.set_ros_time_override(Time(nanoseconds=ns))
                            took_data = True
                        elif kind == "time":
                            continue  # time comes from the followed topic (finer than /clock)
                        elif kind == "stamped":
                            newest_raw[topic] = taken[0]  # decoded only when idle (below)
                            took_data = True
                        elif kind == "feed":  # the human-facing messages of a burst, each into its topic
                            ns = node.record_feed(taken[0], override_ns[0] if sim_time else time.time_ns(),
                                                  follow)
                            if ns > last_ns[0]:  # the followed topic is fed (the launcher's controller)
                                last_ns[0] = override_ns[0] = ns
                                clock.set_ros_time_override(Time(nanoseconds=ns))
                            took_data = True
                            continue
                        if recorded:
                            # = the subscription callback with the clock's now(): the override
                            # under sim time, the system time otherwise
                            node.record(topic, taken[0], taken[1], override_ns[0] if sim_time else time.time_ns())
                        else:
                            _dispatch(s, taken)
                now = time.monotonic()
                if took_data:
                    last_data_wall = now
                quiet = now - last_data_wall >= QUIET_S
                if quiet and node.newest_fed:
                    newest_raw.update(node.newest_fed)
                if quiet and newest_raw:
                    # no data for QUIET_S with everything taken, but the followed topic may lag
                    # (e.g. an external controller discovered after it had published its first
                    # ticks, volatile for us): the recorder is not behind, so report the newest
                    # stamp it holds on any topic instead of holding the run at that tick.
                    # (Not "a wait with nothing ready": the 0.1 s /clock repeats of a stalled
                    # run can end every wait, and the run then stalled for good, seen once in CI.)
                    newest = max((cdr.decode_stamp(b) for b in newest_raw.values() if len(b) >= 12), default=0)
                    last_ns[0] = max(last_ns[0], newest)
                if (last_ns[0] > sent_ns and now - sent_wall >= PROGRESS_MIN_PERIOD_S) or (
                        quiet and now - sent_wall >= PROGRESS_REPEAT_S):
                    # the repeat while idle: a heartbeat is one reliable sample, and one that
                    # never reached sim_clock would otherwise hold the run at that tick for good
                    progress.publish(codec.encode(last_ns[0]))
                    sent_ns, sent_wall = last_ns[0], now
                if now - flushed_wall >= FLUSH_PERIOD_S:
                    node.flush()  # a killed recorder loses at most FLUSH_PERIOD_S of messages
                    flushed_wall = now
                if ready:
                    time.sleep(DRAIN_PAUSE_S)
                ws.clear_entities()
                for s in subs:
                    ws.add_subscription(s.handle)
    # stop: what already arrived still goes into the bag (at most 1 s)
    deadline = time.monotonic() + 1.0
    idle = 0
    while idle < 3 and time.monotonic() < deadline and node.context.ok():
        got = False
        for s in list(node.subscriptions):
            with s.handle:
                while True:
                    taken = s.handle.take_message(s.msg_type, s.raw)
                    if taken is None:
                        break
                    got = True
                    _dispatch(s, taken)
        idle = 0 if got else idle + 1
        time.sleep(0.01)
    if last_ns[0] > sent_ns:
        progress.publish(codec.encode(last_ns[0]))


def main(args=None) -> int:
    import rclpy
    from rcl_interfaces.msg import ParameterDescriptor
    from rclpy.signals import SignalHandlerOptions

    from dct_mount_sim.recording.errors import BagError

    from .recorder_node import Recorder, bag_error_status, close_node

    stop = StopRequest()
    stop.install()
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    node = None
    rc = 0
    try:
        try:
            node = Recorder()
            follow = node.declare_parameter(
                "follow_topic", FOLLOW_DEFAULT,
                ParameterDescriptor(description="lockstep topic whose newest stamp is reported on /sim/progress"),
            ).value
        except (ValueError, BagError) as exc:
            print(f"recorder: {exc}", file=sys.stderr)
            return 1
        stop.deferred = True
        try:
            run(node, stop, follow)
        except BagError as exc:
            rc = bag_error_status(exc)
    finally:
        if node is not None:
            rc = close_node(node, rc)
        rclpy.try_shutdown()
    return rc


if __name__ == "__main__":
    sys.exit(main())
