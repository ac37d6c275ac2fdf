"""Live view: a Foxglove WebSocket server streaming the node set's topics while it runs.

Run it next to a launch (same ``ROS_DOMAIN_ID``)::

    python -m dct_mount_sim.live.foxglove_bridge --port 8765 &
    dct-mount-sim launch start --rtf 1

then in the Foxglove app: *Open connection* -> *Foxglove WebSocket* -> ``ws://localhost:8765``,
and import the layout ``config/foxglove/dct_mount_sim.json``.

How it works: one rclpy node subscribes (best effort, keep last 100, raw bytes: it can never
hold the simulation back) to the recorded topics (:func:`dct_mount_sim.ros.topics.recorded_topics`:
``/clock``, ``/sim/status``, the command topics and every human-facing topic), and a
``foxglove-sdk`` WebSocket server (:func:`foxglove.start_server`) offers one channel per topic
with the ROS 2 schema (encoding ``ros2msg``, the same self-contained definitions as the MCAP
recordings) and the CDR bytes unchanged (message encoding ``cdr``). A message's log time is its
``header.stamp`` (sim time); ``/clock`` also drives the server time (capability ``time``), so the
app's clock follows the simulation. ``--max-rate`` thins each topic to at most that many
messages per *simulated* second (default 100; 0 = forward all: 1 kHz per topic by default).

The server speaks the SDK's WebSocket subprotocol ``foxglove.sdk.v1`` (the Foxglove app and
``@foxglove/ws-protocol`` clients offer it); it listens on loopback unless ``--host`` says otherwise.

The node set publishes each human-facing topic only while someone subscribes to it
(``human_topics: auto``, re-checked every 100 ticks; a launch's recorder takes them from its own
feed and does not count); the bridge is a subscriber, so start it first and launch with
``--wait-for /vehicle/jerk`` (that node's topics then go out from tick 0), or expect up to the
first 0.1 s of sim time to be missing. To keep the load low while
watching, launch with ``--human-period-ticks 10`` (100 Hz topics).

Exit codes: 0 stopped by SIGINT/SIGTERM (or ``--duration`` elapsed), 1 the server could not
start (e.g. the port is taken), 2 bad arguments.
"""

from __future__ import annotations

import argparse
import struct
import sys
import time

from ..constants import NS

_STAMP = struct.Struct("<iI")
DEFAULT_PORT = 8765
DEFAULT_MAX_RATE_HZ = 100.0
ALWAYS_FORWARD = ("/clock", "/sim/status")
"""Low-rate topics that are never thinned."""


def default_topics() -> dict[str, str]:
    """Topic -> ``pkg/msg/Type`` streamed by default: what the launcher records."""
    from dct_mount_sim.ros.topics import recorded_topics

    return dict(recorded_topics())


def stamp_of(data: bytes) -> int:
    """``header.stamp`` (or ``Clock.clock``) in ns of a CDR message that starts with it."""
    sec, nsec = _STAMP.unpack_from(data, 4)
    return sec * NS + nsec


class FoxgloveBridge:
    """ROS topics -> Foxglove channels. An agent of :class:`dct_mount_sim.ros.lockstep.LockstepLoop`.

    Parameters
    ----------
    node : rclpy.node.Node
        Node that owns the subscriptions.
    topics : dict[str, str]
        Topic -> ``pkg/msg/Type``.
    context : foxglove.Context
        Foxglove context the channels log to (the server's).
    server : foxglove.WebSocketServer or None
        Receives the sim time from ``/clock`` (``broadcast_time``).
    max_rate_hz : float
        At most this many messages per simulated second and topic (0 = all).
    duration_s : float or None
        Stop after this many wall seconds.
    """

    def __init__(self, node, topics: dict[str, str], context, server=None, max_rate_hz: float = DEFAULT_MAX_RATE_HZ,
                 duration_s: float | None = None):
        import foxglove
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

        from dct_mount_sim.recording import msgdefs
        from dct_mount_sim.ros.topics import message_class

        self.server = server
        self.period_ns = int(NS / max_rate_hz) if max_rate_hz > 0 else 0
        self.t_end = None if duration_s is None else time.monotonic() + duration_s
        self.finished = False
        self.error = None
        self.exit_code = 0
        self.forwarded = dict.fromkeys(topics, 0)
        self.received = dict.fromkeys(topics, 0)
        self.channels = {}
        self.subscriptions = []
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.BEST_EFFORT,
                         durability=DurabilityPolicy.VOLATILE)
        for topic, type_name in topics.items():
            name, encoding, data = msgdefs.schema_for(type_name)
            self.channels[topic] = foxglove.Channel(
                topic, schema=foxglove.Schema(name=name, encoding=encoding, data=data), message_encoding="cdr",
                context=context, metadata={"ros_type": type_name})
            handler = self._handler(topic)
            sub = node.create_subscription(message_class(type_name), topic, handler, qos, raw=True)
            self.subscriptions.append((sub, handler))

    def _handler(self, topic: str):
        channel = self.channels[topic]
        period = 0 if topic in ALWAYS_FORWARD else self.period_ns
        is_clock = topic == "/clock"
        last = [-1]

        def handler(data: bytes) -> None:
            self.received[topic] += 1
            try:
                ns = stamp_of(data)
            except struct.error:
                return
            if is_clock and self.server is not None:
                self.server.broadcast_time(ns)
            if period and last[0] >= 0 and last[0] <= ns < last[0] + period:
                return  # thinned (a stamp going backwards = a new run or a replay loop: forwarded)
            last[0] = ns
            channel.log(data, log_time=ns)
            self.forwarded[topic] += 1

        return handler

    def poll(self, now: float) -> float | None:
        if self.t_end is not None and now >= self.t_end:
            self.finished = True
            return None
        return None if self.t_end is None else self.t_end


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m dct_mount_sim.live.foxglove_bridge",
                                description="Stream the dct_mount_sim topics to the Foxglove app (WebSocket).")
    p.add_argument("--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1; 0.0.0.0 = all)")
    p.add_argument("--port", type=int, default=DEFAULT_PORT, help=f"TCP port (default {DEFAULT_PORT}; 0 = any free)")
    p.add_argument("--topics", nargs="+", default=None, metavar="TOPIC",
                   help="stream only these topics (default: every recorded topic)")
    p.add_argument("--max-rate", type=float, default=DEFAULT_MAX_RATE_HZ, metavar="HZ",
                   help=f"at most HZ messages per simulated second and topic (default {DEFAULT_MAX_RATE_HZ:g}; "
                        "0 = all)")
    p.add_argument("--duration", type=float, default=None, metavar="S", help="stop after S wall seconds")
    p.add_argument("--name", default="dct_mount_sim", help="server name shown in the app")
    return p


def main(args=None) -> int:
    """Console entry point; ``args`` = argument list (default ``sys.argv[1:]``)."""
    opts = build_parser().parse_args(args)
    table = default_topics()
    if opts.topics:
        unknown = [t for t in opts.topics if t not in table]
        if unknown:
            print(f"foxglove_bridge: unknown topic(s) {', '.join(unknown)} (choose from {', '.join(table)})",
                  file=sys.stderr)
            return 2
        table = {t: table[t] for t in opts.topics}
    if opts.max_rate < 0 or not 0 <= opts.port <= 65535:
        print("foxglove_bridge: --max-rate must be >= 0 and --port in 0..65535", file=sys.stderr)
        return 2

    import foxglove
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from dct_mount_sim.ros.lockstep import LockstepLoop, StopRequest

    ctx = foxglove.Context()
    try:
        server = foxglove.start_server(name=opts.name, host=opts.host, port=opts.port, context=ctx,
                                       capabilities=[foxglove.Capability.Time])
    except Exception as exc:  # noqa: BLE001 - the SDK raises its own error types
        print(f"foxglove_bridge: cannot start the server on {opts.host}:{opts.port}: {exc}", file=sys.stderr)
        return 1
    stop = StopRequest()
    stop.install()
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = None
    try:
        node = rclpy.create_node("foxglove_bridge")
        bridge = FoxgloveBridge(node, table, ctx, server, opts.max_rate, opts.duration)
        print(f"foxglove_bridge: listening on ws://{opts.host}:{server.port} ({len(table)} topics, "
              f"max {opts.max_rate:g} msg per sim s and topic); in Foxglove: Open connection -> "
              f"Foxglove WebSocket -> ws://localhost:{server.port}", flush=True)
        code, _err = LockstepLoop([node], [bridge], stop=stop).run()
        total = sum(bridge.forwarded.values())
        print(f"foxglove_bridge: stopped; forwarded {total} of {sum(bridge.received.values())} messages",
              flush=True)
        return 0 if code in (0, 130, 143) else code
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
        server.stop()


if __name__ == "__main__":
    sys.exit(main())
