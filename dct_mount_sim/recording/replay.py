"""Replay a bag on its original topics, like ``ros2 bag play --clock``.

Messages are published in log-time order, serialised bytes unchanged (rclpy publishes raw
``bytes``), paced by their log times divided by ``rate`` (``rate=0``: as fast as possible).
With ``clock=True`` a ``/clock`` (rosgraph_msgs/Clock) publisher sends the playback time at
``clock_rate_hz`` wall Hz (40 Hz, ``ros2 bag play --clock``'s default) from its own thread — on
that schedule only, whatever the message rate; never past the log time of a message not yet
published (with ``rate=0``: the log time of the newest message published) — plus once at the
start and once at the end, so nodes with ``use_sim_time`` see the recorded time line. The
recorded ``/clock`` topic is then not republished (the player's clock replaces it);
with ``clock=False`` it is replayed like any other topic.

Publisher QoS per topic follows ``ros2 bag play``: reliable if every recorded publisher offered
reliable (else best effort), transient local if every one offered it (else volatile), keep last
1000. The ``/clock`` publisher is reliable, keep last 10 (reaches best-effort and reliable
subscribers).

CLI wiring (by the project's CLI)::

    parser = subparsers.add_parser("replay", help="replay a bag")
    add_replay_arguments(parser)
    ...
    return run_replay(args)

Standalone: ``python -m dct_mount_sim.recording.replay BAG [--rate X] [--loop] ...``.
"""

from __future__ import annotations

import argparse
import math
import signal
import sys
import threading
import time
import warnings

from ..constants import NS
from . import msgdefs
from .bag_reader import BagReader
from .errors import BagError
from .qos import replay_qos

CLOCK_TOPIC = "/clock"
DEFAULT_CLOCK_HZ = 40.0
DEFAULT_NODE_NAME = "dct_mount_sim_player"


def _time_msg(ns: int):
    from builtin_interfaces.msg import Time

    sec, nsec = divmod(int(ns), NS)
    return Time(sec=sec, nanosec=nsec)


def replay(bag, rate: float = 1.0, loop: bool = False, topics=None, start_s: float = 0.0,
           clock: bool = True, node_name: str = DEFAULT_NODE_NAME, *, context=None,
           clock_rate_hz: float = DEFAULT_CLOCK_HZ, wait_for_subscribers: int = 0,
           wait_timeout_s: float = 10.0, stop_event: threading.Event | None = None,
           qos_depth: int = 1000, stats: dict | None = None) -> int:
    """Republish a bag's messages on their topics.

    Parameters
    ----------
    bag : str, os.PathLike or BagReader
        Bag folder or ``.mcap`` file (or an open reader).
    rate : float
        Playback speed factor (2.0 = twice as fast); 0 = as fast as possible. Must be >= 0.
    loop : bool
        Start again at the end, until ``stop_event`` is set.
    topics : iterable of str, optional
        Topics to replay (default all). Unknown topics raise :class:`BagError`.
    start_s : float
        Skip the first ``start_s`` seconds (of log time) of the bag. Must be >= 0.
    clock : bool
        Publish ``/clock`` (see module docstring).
    node_name : str
        Name of the player node.
    context : rclpy.context.Context, optional
        Context to use; default: the global one, initialised (and shut down at the end) here if
        it is not initialised yet.
    clock_rate_hz : float
        ``/clock`` rate while waiting between messages [Hz] (> 0).
    wait_for_subscribers : int
        Before playing, wait until every message publisher (and the ``/clock`` publisher when
        ``clock``) has at least this many matched subscriptions (or ``wait_timeout_s`` passed;
        then play anyway, with a warning).
    wait_timeout_s : float
        Limit of that wait [s].
    stop_event : threading.Event, optional
        Set it to stop playback early (checked between messages and while waiting).
    qos_depth : int
        History depth of the message publishers.

    Returns
    -------
    int
        Number of messages published (``/clock`` ticks not counted).

    Raises
    ------
    BagError
        Unreadable bag or unknown topic.
    ValueError
        Bad ``rate``, ``start_s`` or ``clock_rate_hz``.
    """
    if not (isinstance(rate, (int, float)) and math.isfinite(rate) and rate >= 0):
        raise ValueError(f"rate {rate!r} must be a finite number >= 0")
    if not (isinstance(start_s, (int, float)) and math.isfinite(start_s) and start_s >= 0):
        raise ValueError(f"start {start_s!r} must be a finite number of seconds >= 0")
    if clock and not (clock_rate_hz > 0 and math.isfinite(clock_rate_hz)):
        raise ValueError(f"clock rate {clock_rate_hz!r} Hz must be > 0")
    own_reader = not isinstance(bag, BagReader)
    reader = BagReader(bag) if own_reader else bag
    try:
        selected = reader.select_topics(topics)
        if clock and CLOCK_TOPIC in selected:
            selected.remove(CLOCK_TOPIC)
        classes = {t: reader.message_class(reader.topics[t].type_name) for t in selected
                   if reader.topics[t].type_name}
        return _play(reader, selected, classes, rate, loop, start_s, clock, node_name, context,
                     clock_rate_hz, wait_for_subscribers, wait_timeout_s, stop_event, qos_depth,
                     {} if stats is None else stats)
    finally:
        if own_reader:
            reader.close()


def _play(reader, selected, classes, rate, loop, start_s, clock, node_name, context,
          clock_rate_hz, wait_for_subscribers, wait_timeout_s, stop_event, qos_depth, stats) -> int:
    import rclpy
    from rclpy.duration import Duration
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock

    stop_event = stop_event or threading.Event()
    ctx = context if context is not None else rclpy.get_default_context()
    own_init = not ctx.ok()
    if own_init:
        rclpy.init(context=ctx)
    node = None
    published = 0
    try:
        node = rclpy.create_node(node_name, context=ctx)
        log = node.get_logger()
        pubs = {
            t: node.create_publisher(classes[t], t, replay_qos(reader.topics[t].qos_profiles, qos_depth))
            for t in selected if t in classes
        }
        clock_pub = None
        if clock:
            clock_pub = node.create_publisher(
                Clock, CLOCK_TOPIC, QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
            )
        waited = dict(pubs)
        if clock_pub is not None:
            waited[CLOCK_TOPIC] = clock_pub
        if wait_for_subscribers > 0 and pubs:
            deadline = time.monotonic() + wait_timeout_s
            while not stop_event.is_set():
                missing = [t for t, p in waited.items() if p.get_subscription_count() < wait_for_subscribers]
                if not missing:
                    break
                if time.monotonic() > deadline:
                    log.warning(f"replay: no {wait_for_subscribers} subscriber(s) on {missing} after "
                                f"{wait_timeout_s} s; playing anyway")
                    break
                stop_event.wait(0.02)

        clock_lock = threading.Lock()
        last_clock = [-1]
        clock_walls = []  # wall times of the scheduled /clock ticks (stats)

        def publish_clock(ns: int, scheduled: bool = False) -> None:
            if clock_pub is None:
                return
            with clock_lock:
                if scheduled:
                    clock_walls.append(time.monotonic_ns())
                ns = max(ns, last_clock[0])  # never backwards
                last_clock[0] = ns
                clock_pub.publish(Clock(clock=_time_msg(ns)))

        first = reader.start_time_ns
        if first is None or not pubs:
            log.info("replay: nothing to play")
            return 0
        begin = first + int(round(start_s * 1e9))
        period_ns = int(1e9 / clock_rate_hz) if clock else 0
        # playback state shared with the clock thread: wall start, log time of the message about
        # to be published (the clock never passes it), log time of the last one published
        state = {"wall0": time.monotonic_ns(), "pending": begin, "last": begin}
        done = threading.Event()

        def playback_time(now: int) -> int:
            if rate > 0:
                return min(begin + int((now - state["wall0"]) * rate), state["pending"])
            return state["last"]

        def clock_loop() -> None:
            """/clock at clock_rate_hz wall, on its own thread: the message loop's pace (bursts,
            chunk decoding, a loaded host) does not change the rate."""
            nxt = time.monotonic_ns() + period_ns
            while not done.is_set() and not stop_event.is_set():
                now = time.monotonic_ns()
                if now >= nxt:
                    publish_clock(playback_time(now), scheduled=True)
                    nxt = _next_clock_tick(nxt, period_ns, now)
                done.wait(max(0.0, (nxt - time.monotonic_ns()) / 1e9))

        while not stop_event.is_set():
            with clock_lock:
                last_clock[0] = -1  # a loop starts over
            state.update(wall0=time.monotonic_ns(), pending=begin, last=begin)
            publish_clock(begin)
            done.clear()
            ticker = threading.Thread(target=clock_loop, name="replay-clock", daemon=True) if clock else None
            if ticker is not None:
                ticker.start()
            last_ns = None
            try:
                for m in reader.messages(topics=list(pubs), start_ns=begin, raw=True):
                    if stop_event.is_set():
                        break
                    state["pending"] = m.log_time_ns
                    if rate > 0:
                        target = state["wall0"] + int((m.log_time_ns - begin) / rate)
                        while not stop_event.is_set():
                            now = time.monotonic_ns()
                            if now >= target:
                                break
                            stop_event.wait((target - now) / 1e9)
                        if stop_event.is_set():
                            break
                    pubs[m.topic].publish(m.data)
                    published += 1
                    last_ns = state["last"] = m.log_time_ns
            finally:
                done.set()
                if ticker is not None:
                    ticker.join()
            if clock and last_ns is not None:
                publish_clock(last_ns)  # the end of the playback
            if not loop:
                break
        if len(clock_walls) > 1:
            stats["clock_hz"] = (len(clock_walls) - 1) / ((clock_walls[-1] - clock_walls[0]) / 1e9)
        stats["clock_ticks"] = len(clock_walls)
        for p in waited.values():  # let reliable subscribers acknowledge the tail
            p.wait_for_all_acked(Duration(seconds=2.0))
        return published
    finally:
        if node is not None:
            node.destroy_node()
        if own_init:
            rclpy.try_shutdown(context=ctx)


CLOCK_CATCH_UP_NS = NS
"""A /clock tick that is late by up to this much is made up at once (the wall rate holds on average
when the thread is woken late: on a loaded 2-core host, load average 22, a 0.1 s bound gave 35 Hz
for 40); further behind (a stopped process), the schedule restarts from now."""


def _next_clock_tick(tick_ns: int, period_ns: int, now_ns: int) -> int:
    """The wall time of the /clock tick after the one due at ``tick_ns`` (published at ``now_ns``)."""
    nxt = tick_ns + period_ns
    return nxt if now_ns - nxt <= CLOCK_CATCH_UP_NS else now_ns + period_ns


def add_replay_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add the ``replay`` options to an argparse parser.

    Options: ``BAG``, ``--rate X`` (0 = as fast as possible), ``--loop``, ``--topics T ...``,
    ``--start S`` (seconds skipped), ``--clock [HZ]`` (on by default, 40 Hz) / ``--no-clock``,
    ``--wait-for-subscribers N``, ``--node-name NAME``.

    Returns
    -------
    argparse.ArgumentParser
        The same parser.
    """
    parser.add_argument("bag", metavar="BAG", help="bag folder or .mcap file")
    parser.add_argument("--rate", type=float, default=1.0,
                        help="playback speed factor; 0 = as fast as possible (default 1)")
    parser.add_argument("--loop", action="store_true", help="play again from the start at the end")
    parser.add_argument("--topics", nargs="+", metavar="TOPIC", default=None,
                        help="replay only these topics (default: all)")
    parser.add_argument("--start", type=float, default=0.0, metavar="S",
                        help="skip the first S seconds of the bag (default 0)")
    parser.add_argument("--clock", dest="clock_hz", type=float, nargs="?", const=DEFAULT_CLOCK_HZ,
                        default=DEFAULT_CLOCK_HZ, metavar="HZ",
                        help="publish /clock at HZ (default: on, 40 Hz); the recorded /clock is not replayed")
    parser.add_argument("--no-clock", dest="clock_hz", action="store_const", const=0.0,
                        help="do not publish /clock; replay the recorded /clock topic instead")
    parser.add_argument("--wait-for-subscribers", type=int, default=0, metavar="N",
                        help="wait (up to 10 s) until every topic has N subscribers before playing")
    parser.add_argument("--node-name", default=DEFAULT_NODE_NAME, help="player node name")
    return parser


def run_replay(args: argparse.Namespace) -> int:
    """Run a replay from parsed :func:`add_replay_arguments` options; SIGINT/SIGTERM stop it.

    Returns
    -------
    int
        0 when played to the end (or stopped by a signal), 1 on a bad bag, topic or option
        (one line on stderr).
    """
    import rclpy
    from rclpy.context import Context
    from rclpy.signals import SignalHandlerOptions

    stop = threading.Event()
    previous = {}
    if threading.current_thread() is threading.main_thread():
        for s in (signal.SIGINT, signal.SIGTERM):
            previous[s] = signal.signal(s, lambda _n, _f: stop.set())
    ctx = Context()
    try:
        rclpy.init(context=ctx, signal_handler_options=SignalHandlerOptions.NO)
        with warnings.catch_warnings():
            # a truncated bag plays its readable part: say so in one line, not Python's format
            warnings.showwarning = lambda message, _category, *_a, **_k: print(
                f"replay: warning: {message}", file=sys.stderr, flush=True)
            stats = {}
            count = replay(
                args.bag,
                rate=args.rate,
                loop=args.loop,
                topics=args.topics,
                start_s=args.start,
                clock=args.clock_hz > 0,
                clock_rate_hz=args.clock_hz if args.clock_hz > 0 else DEFAULT_CLOCK_HZ,
                node_name=args.node_name,
                context=ctx,
                wait_for_subscribers=args.wait_for_subscribers,
                stop_event=stop,
                stats=stats,
            )
        clock_note = ""
        if "clock_hz" in stats:
            clock_note = f"; /clock at {stats['clock_hz']:.1f} Hz wall (asked {args.clock_hz:g})"
        print(f"replay: published {count} message(s) from {args.bag}{clock_note}", file=sys.stderr)
        return 0
    except (BagError, ValueError, msgdefs.MessageDefinitionError) as exc:
        print(f"replay: {exc}", file=sys.stderr)
        return 1
    finally:
        rclpy.try_shutdown(context=ctx)
        for s, h in previous.items():
            signal.signal(s, h)


def main(argv: list[str] | None = None) -> int:
    """``python -m dct_mount_sim.recording.replay`` entry point."""
    parser = argparse.ArgumentParser(prog="replay", description="Replay a rosbag2 MCAP bag with /clock.")
    add_replay_arguments(parser)
    return run_replay(parser.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
