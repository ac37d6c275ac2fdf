"""Recorder node: writes subscribed topics to a rosbag2-layout MCAP bag, like ``ros2 bag record -s mcap``.

Node name ``recorder``. Parameters
---------------------------------
topics : string[]
    Fully qualified topics to record. Default: the keys of
    :data:`dct_mount_sim.recording.topics.DEFAULT_TOPICS`.
topic_types : string[]
    ``pkg/msg/Type`` per entry of ``topics`` (same length). When empty, a topic listed in
    ``DEFAULT_TOPICS`` takes the type given there, any other topic is subscribed once its type
    is seen in the ROS graph (checked every 0.5 s of wall time).
output_dir : string
    Folder in which the bag folder is created (default ``.``).
bag_name : string
    Bag folder name; the MCAP file is ``<output_dir>/<bag_name>/<bag_name>.mcap``. Default
    ``rosbag2_YYYY_MM_DD-HH_MM_SS`` (local time at start). The folder must not exist or be empty.
fed_topics : string[]
    Entries of ``topics`` that arrive in the node set's feed (``/sim/recorder_feed``: one
    ``std_msgs/UInt8MultiArray`` per burst and node, carrying that burst's human-facing
    messages, :func:`dct_mount_sim.ros.cdr.decode_feed`) instead of their own subscription.
    Default empty: every topic is subscribed.
use_sim_time : bool
    Standard rclpy parameter; set it true in normal use so that log times are sim time.

Behaviour
---------
* Subscriptions take serialised messages (``raw=True``) and write the bytes unchanged through
  ``rosbags.rosbag2.Writer`` (:class:`~dct_mount_sim.recording.bag_writer.BagWriter`): the
  message time is the node clock now (sim time with ``use_sim_time``; zero before the first
  ``/clock``).
* QoS: reliable, keep last 1000, volatile (``/clock``: best effort, keep last 1000, which also
  receives reliable publishers). The lockstep command topics ``/dct/clutch_command``,
  ``/dct/gear_command``, ``/engine/torque_request`` are subscribed once a publisher is seen
  (checked every 0.05 s): transient local when every publisher offers it, so that what they sent
  before the recorder matched (an outside controller's stamp 0) is recorded too; else volatile.
* A feed message is unpacked and each entry of a fed topic is written as a message of its own
  topic (same bytes, the log time of the feed message), in the order of the feed; the feed
  topic itself is not recorded.
* A topic enters the bag with its first message, with the QoS offered by the publishers seen
  in the graph at that moment; a subscribed topic that has publishers but no message by the
  end is added at close with a zero count.
* The bag is closed validly (summary, footer, ``metadata.yaml``) on normal shutdown,
  SIGINT, SIGTERM and exceptions; :func:`main` installs its own SIGINT/SIGTERM handlers that
  request shutdown, the spin loop checks the request every 0.1 s, then messages already
  received are written (at most 1 s) before the bag is closed.

Run: ``python -m dct_mount_sim.ros.recorder_node --ros-args -p use_sim_time:=true -p bag_name:=run1``.
"""

from __future__ import annotations

import signal
import sys
import threading
import time
from pathlib import Path

import rclpy
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import ParameterUninitializedException
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from dct_mount_sim.recording import msgdefs
from dct_mount_sim.recording.bag_writer import BagWriter, default_bag_name
from dct_mount_sim.recording.errors import BagError, BagWriteError
from dct_mount_sim.recording.qos import qos_to_dict
from dct_mount_sim.recording.topics import DEFAULT_TOPICS
from dct_mount_sim.ros import cdr
from dct_mount_sim.ros.topics import COMMAND_PORTS, FEED_TOPIC, feed_qos

SUBSCRIPTION_DEPTH = 1000
EXIT_WRITE_FAILED = 3
"""Exit code of a recorder whose disk refused a write (full, file-size limit): it stopped writing,
closed what it could and printed one line naming the disk and the bag."""
DISCOVERY_PERIOD_S = 0.5


ADAPTIVE_DURABILITY_TOPICS = frozenset(t for t, _f, _n in COMMAND_PORTS.values())
"""Lockstep command topics: subscribed once a publisher is seen, transient local when every
publisher offers it (then the messages published before the recorder matched, an outside
controller's stamp 0 included, come from the publishers' history), else volatile."""
ADAPT_PERIOD_S = 0.05


def subscription_qos(topic: str, durability=DurabilityPolicy.VOLATILE) -> QoSProfile:
    """Recorder subscription QoS of a topic (see module docstring)."""
    reliability = ReliabilityPolicy.BEST_EFFORT if topic == "/clock" else ReliabilityPolicy.RELIABLE
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=SUBSCRIPTION_DEPTH,
        reliability=reliability,
        durability=durability,
    )


class Recorder(Node):
    """rclpy node recording topics to an MCAP bag (see module docstring for parameters).

    Parameters
    ----------
    **kwargs
        Passed to :class:`rclpy.node.Node` (e.g. ``parameter_overrides``, ``context``).

    Attributes
    ----------
    bag_path : pathlib.Path
        Bag folder being written.
    writer : BagWriter

    Raises
    ------
    ValueError
        Bad parameters (one line naming the parameter).
    BagError
        The bag folder exists and is not empty, or cannot be created.
    """

    def __init__(self, **kwargs):
        super().__init__("recorder", **kwargs)
        topics = self._string_array("topics", list(DEFAULT_TOPICS),
                                    "Fully qualified topics to record")
        types = self._string_array("topic_types", [],
                                   "pkg/msg/Type per topic (same length as topics), or empty")
        fed = self._string_array("fed_topics", [],
                                 f"topics (of topics) that arrive in {FEED_TOPIC} instead of their own subscription")
        output_dir = self.declare_parameter(
            "output_dir", ".", ParameterDescriptor(description="Folder that receives the bag folder")
        ).value
        bag_name = self.declare_parameter(
            "bag_name", "", ParameterDescriptor(description="Bag folder name (default rosbag2_<time>)")
        ).value
        if not topics:
            raise ValueError("parameter topics: empty list, nothing to record")
        if len(set(topics)) != len(topics):
            raise ValueError(f"parameter topics: duplicate entries in {topics}")
        resolved = [self.resolve_topic_name(t) for t in topics]
        if types and len(types) != len(topics):
            raise ValueError(
                f"parameter topic_types: {len(types)} entries, but topics has {len(topics)}"
            )
        unknown = sorted(set(fed) - set(topics))
        if unknown:
            raise ValueError(f"parameter fed_topics: {', '.join(unknown)} not in topics")
        self._fed = {self.resolve_topic_name(t) for t in fed}
        self._types: dict[str, str | None] = {}
        for i, topic in enumerate(resolved):
            type_name = types[i] if types else DEFAULT_TOPICS.get(topic)
            if type_name:
                try:
                    type_name = msgdefs.parse_type_name(type_name).full
                    msgdefs.get_message_class(type_name)
                except msgdefs.MessageDefinitionError as exc:
                    raise ValueError(f"parameter topic_types: topic {topic}: {exc}") from None
            self._types[topic] = type_name or None
        name = bag_name or default_bag_name()
        self.bag_path = Path(output_dir or ".") / name
        self.writer = BagWriter(self.bag_path)
        self._lock = threading.Lock()
        self._subs = {}
        self._added: set[str] = set()
        self._closed = False
        self._deferred = {t for t, ty in self._types.items()
                          if ty and t in ADAPTIVE_DURABILITY_TOPICS and t not in self._fed}
        for topic, type_name in self._types.items():
            if type_name and topic not in self._deferred and topic not in self._fed:
                self._subscribe(topic, type_name)
        self.feed_subscription = None
        self.newest_fed: dict[str, bytes] = {}
        """Fed topic -> its newest message written (the driver's idle progress report)."""
        self._feed_errors = 0
        if self._fed:
            from std_msgs.msg import UInt8MultiArray

            self.feed_subscription = self.create_subscription(
                UInt8MultiArray, FEED_TOPIC, self._on_feed, feed_qos(), raw=True)
        self._adapt_timer = None
        if self._deferred:
            self._adapt_timer = self.create_timer(ADAPT_PERIOD_S, self._adapt,
                                                  clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._discovery_timer = None
        if any(t is None for t in self._types.values()):
            self._discovery_timer = self.create_timer(
                DISCOVERY_PERIOD_S, self._discover, clock=Clock(clock_type=ClockType.STEADY_TIME)
            )
        self.get_logger().info(
            f"recording {len(self._types)} topic(s) to {self.writer.mcap_path}"
        )

    # ---------------------------------------------------------------- setup
    def _string_array(self, name: str, default: list[str], description: str) -> list[str]:
        desc = ParameterDescriptor(description=description)
        if default:
            value = self.declare_parameter(name, default, desc).value
        else:
            self.declare_parameter(name, Parameter.Type.STRING_ARRAY, desc)
            try:
                value = self.get_parameter(name).value
            except ParameterUninitializedException:
                value = []
        if value is None:
            return []
        if not all(isinstance(v, str) for v in value):
            raise ValueError(f"parameter {name}: expected a list of strings, got {value!r}")
        return [v for v in value if v != ""]

    def _subscribe(self, topic: str, type_name: str, durability=DurabilityPolicy.VOLATILE) -> None:
        cls = msgdefs.get_message_class(type_name)
        self._types[topic] = type_name

        def callback(data, info):  # two parameters: rclpy then passes the MessageInfo
            self._on_message(topic, data, info)

        self._subs[topic] = self.create_subscription(
            cls, topic, callback, subscription_qos(topic, durability), raw=True
        )

    def _adapt(self) -> None:
        """Subscribe the deferred command topics that have publishers now (durability as offered)."""
        for topic in sorted(self._deferred):
            try:
                infos = self.get_publishers_info_by_topic(topic)
            except Exception:  # noqa: BLE001 - graph unavailable during shutdown
                return
            if not infos:
                continue
            tl = all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos)
            self._subscribe(topic, self._types[topic],
                            DurabilityPolicy.TRANSIENT_LOCAL if tl else DurabilityPolicy.VOLATILE)
            self._deferred.discard(topic)
        if not self._deferred and self._adapt_timer is not None:
            self._adapt_timer.cancel()

    def recorded_subscriptions(self) -> dict:
        """Topic -> the subscription that records it (those created so far)."""
        return dict(self._subs)

    def _discover(self) -> None:
        pending = [t for t, ty in self._types.items() if ty is None]
        if not pending:
            if self._discovery_timer is not None:
                self._discovery_timer.cancel()
            return
        graph = dict(self.get_topic_names_and_types())
        for topic in pending:
            found = graph.get(topic)
            if not found:
                continue
            if len(found) > 1:
                self.get_logger().warning(
                    f"topic {topic} has several types {found}; recording {found[0]}"
                )
            try:
                self._subscribe(topic, found[0])
            except msgdefs.MessageDefinitionError as exc:
                self.get_logger().error(f"cannot record {topic}: {exc}")
                self._types[topic] = ""  # give up on it, do not retry

    def _publisher_qos(self, topic: str) -> list[dict]:
        """QoS profiles offered by the publishers of ``topic`` seen now (none when the graph is
        unavailable, e.g. during shutdown)."""
        try:
            infos = self.get_publishers_info_by_topic(topic)
        except Exception:  # noqa: BLE001 - graph unavailable during shutdown
            infos = []
        return [qos_to_dict(i.qos_profile) for i in infos]

    def _offered_qos(self, topic: str) -> list[dict]:
        return self._publisher_qos(topic) or [qos_to_dict(subscription_qos(topic))]

    # ------------------------------------------------------------- callback
    def _on_message(self, topic: str, data: bytes, info) -> None:
        self.record(topic, data, info, self.get_clock().now().nanoseconds)

    def _on_feed(self, data: bytes) -> None:
        self.record_feed(data, self.get_clock().now().nanoseconds)

    def record_feed(self, data: bytes, log_ns: int, follow: str = "") -> int:
        """Write the entries of fed topics in one feed message (CDR ``data``), in order, each as a
        message of its own topic at log time ``log_ns`` [ns]; a malformed message is logged
        (the first few) and skipped. Returns the stamp [ns] of the message's last entry of topic
        ``follow`` (0 if it has none)."""
        try:
            entries = cdr.decode_feed(data)
        except ValueError as exc:
            self._feed_errors += 1
            if self._feed_errors <= 3:
                self.get_logger().error(f"{FEED_TOPIC}: {exc}; message skipped")
            return 0
        fed, newest = self._fed, self.newest_fed
        last = None
        for topic, payload in entries:
            if topic in fed:
                self.record(topic, payload, None, log_ns)
                newest[topic] = payload
                if topic == follow:
                    last = payload
        return cdr.decode_stamp(last) if last is not None and len(last) >= 12 else 0

    def record(self, topic: str, data: bytes, info, log_ns: int) -> None:
        """Write one taken message of ``topic`` (CDR ``data``; rclpy's message ``info``, unused:
        the bag keeps one time per message) at log time ``log_ns`` [ns]: what the subscription
        callback does with the node clock's time."""
        with self._lock:
            if self._closed:
                return
            if topic not in self._added:
                self.writer.add_topic(topic, self._types[topic], self._offered_qos(topic))
                self._added.add(topic)
            self.writer.write(topic, data, log_ns)

    def flush(self) -> None:
        """Write the chunk in progress to the file (what a killed recorder then still leaves)."""
        with self._lock:
            if not self._closed:
                self.writer.flush()

    # ---------------------------------------------------------------- close
    @property
    def closed(self) -> bool:
        """True once the bag is closed."""
        return self._closed

    def close(self) -> None:
        """Stop recording and finish the bag (idempotent; safe from atexit/finally paths)."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
            try:
                for topic, type_name in self._types.items():
                    if type_name and topic not in self._added:
                        offered = self._publisher_qos(topic)
                        if offered:
                            self.writer.add_topic(topic, type_name, offered)
                            self._added.add(topic)
            finally:
                self.writer.close()
        if self.writer.write_error is not None:
            self.get_logger().error(f"bag not finished: {self.writer.write_error}")
            return
        self.get_logger().info(
            f"bag closed: {self.writer.mcap_path} ({self.writer.message_count} messages)"
        )

    def destroy_node(self) -> None:
        """Close the bag, then destroy the node."""
        try:
            self.close()
        finally:
            super().destroy_node()


def drain(executor, node: Recorder, max_s: float = 1.0) -> None:
    """Execute callbacks still pending after a stop request (messages already received).

    Runs ``executor.spin_once`` until five calls in a row wrote nothing, or ``max_s`` [s] of
    wall time passed, so that a SIGTERM still ends the process promptly.
    """
    deadline = time.monotonic() + max_s
    idle = 0
    while idle < 5 and time.monotonic() < deadline and node.context.ok():
        before = node.writer.message_count
        executor.spin_once(timeout_sec=0.01)
        idle = idle + 1 if node.writer.message_count == before else 0


def bag_error_status(exc: BagError) -> int:
    """Print ``exc`` as the recorder's one line on stderr and return the exit status:
    :data:`EXIT_WRITE_FAILED` for a refused write (disk full, file-size limit: the launcher
    reindexes the bag), 1 for any other bag error."""
    print(f"recorder: {exc}", file=sys.stderr)
    return EXIT_WRITE_FAILED if isinstance(exc, BagWriteError) else 1


def close_node(node: Recorder, rc: int) -> int:
    """Finish the bag and destroy the node at the end of a recorder process; returns ``rc``, or
    :data:`EXIT_WRITE_FAILED` (with its line) when ``rc`` was 0 and the disk refused the bag's
    end. A failure to finish the bag propagates, after the node is destroyed."""
    try:
        node.close()
        if node.writer.write_error is not None and rc == 0:  # the disk refused the summary
            print(f"recorder: {node.writer.write_error}", file=sys.stderr)
            rc = EXIT_WRITE_FAILED
    finally:
        node.destroy_node()
    return rc


def main(args: list[str] | None = None) -> int:
    """Console entry point: record until SIGINT/SIGTERM or ROS shutdown.

    Parameters
    ----------
    args : list of str, optional
        Command line (ROS arguments after ``--ros-args``); default ``sys.argv``.

    Returns
    -------
    int
        0 on a clean stop, 1 on bad parameters or a bag error, :data:`EXIT_WRITE_FAILED` (3)
        when the disk refused a write.
    """
    from rclpy.signals import SignalHandlerOptions

    stop = threading.Event()

    def request_stop(signum, _frame):
        stop.set()

    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    previous = {s: signal.signal(s, request_stop) for s in (signal.SIGINT, signal.SIGTERM)}
    node = None
    rc = 0
    try:
        try:
            node = Recorder()
        except (ValueError, BagError) as exc:
            print(f"recorder: {exc}", file=sys.stderr)
            return 1
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        while not stop.is_set() and rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
        drain(executor, node)
    except BagError as exc:
        rc = bag_error_status(exc)
    finally:
        try:
            if node is not None:
                rc = close_node(node, rc)
        finally:
            rclpy.try_shutdown()
            for s, h in previous.items():
                signal.signal(s, h)
    return rc


if __name__ == "__main__":
    sys.exit(main())
