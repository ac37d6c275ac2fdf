"""Shared parameter handling and ``main`` plumbing of the node set (no physics here).

Every node declares the *common* parameters (:data:`COMMON_PARAMS`), loads the configuration
(the resolved configuration file ``config_file`` the launcher wrote into the run folder, or, for
a node started by hand without one, ``scenario``, ``vehicle_config``, ``set``, ``no_mount`` and
``h_comm_s`` through the backend), and validates; bad values raise :class:`ParamError` whose one-line
message is printed as ``<node>: <message>`` before anything runs (exit code 2).
"""

from __future__ import annotations

import sys
import time

import numpy as np
from rclpy.exceptions import InvalidParameterTypeException, ParameterException
from rclpy.node import Node
from rclpy.parameter import Parameter

from .. import backend as B
from .. import cdr
from .. import lockstep as L
from .. import topics as T
from ..param_rules import ParamError, check_common, check_participant


def physical_ns(t_s) -> int:
    """Stamp in integer nanoseconds for a physical time ``t_s`` in seconds (rounded)."""
    return int(round(float(t_s) * 1e9))


#: name -> (default, description). ``Parameter.Type.STRING_ARRAY`` marks an unset string array.
COMMON_PARAMS: dict[str, tuple[object, str]] = {
    "config_file": ("", "resolved configuration of the run (the launcher's <run dir>/config.resolved.yaml); "
                        "when given, scenario, vehicle_config, set, no_mount, h_comm_s and backend are not used"),
    "scenario": ("start", "scenario name (config/scenarios/NAME.yaml) or path to a scenario YAML"),
    "vehicle_config": ("", "alternative vehicle YAML ('' = config/vehicle.yaml)"),
    "set": (Parameter.Type.STRING_ARRAY, "KEY=VALUE overrides, e.g. ['scenario.duration_s=0.5']"),
    "no_mount": (False, "rigid-mount variant (powertrain fixed to the body)"),
    "h_comm_s": (0.0, "communication step in s (0 = cosim.h_comm_s of the config)"),
    "backend": (B.DEFAULT_BACKEND, "module giving load_config and build_units"),
    "timeout_s": (10.0, "wall seconds without lockstep progress (from the grant of tick 0 on) before failing"),
    "startup_timeout_s": (L.DEFAULT_STARTUP_TIMEOUT_S, "wall seconds for the start-up: every participant warmed up "
                          "(kernels loaded or compiled) and its initial outputs published, before tick 0"),
    "lead_ticks": (T.DEFAULT_LEAD_TICKS, "how many ticks a participant may run ahead of /clock (1 = clock-gated)"),
    "clock_period_ticks": (T.DEFAULT_CLOCK_PERIOD_TICKS, "sim_clock publishes /clock every this many ticks"),
    "loop": ("waitset", "wait loop: waitset | executor | events"),
    "domain_gate": ("", "file that sim_clock creates once it found no other node set on the ROS domain; "
                        "participants create their publishers only after it exists ('' = at once)"),
}

PARTICIPANT_PARAMS: dict[str, tuple[object, str]] = {
    "results_dir": ("", "write <results_dir>/<unit>.npz (all output ports, every tick) at the end"),
    "human_period_ticks": (1, "publish the human-facing topics every this many ticks"),
    "human_topics": ("auto", "human-facing topics: auto (only while someone subscribes) | always | off"),
    "human_burst_ticks": (1, "hold the human-facing messages of this many ticks and publish them together "
                             "(same messages, same stamps; fewer wake-ups of the subscribers)"),
    "recorder_feed": (True, f"while {T.FEED_TOPIC} has a subscriber (the recorder), send it the human-facing "
                            "messages of each burst as one message, whether or not their own topics are "
                            "published"),
    "feed_commands": (False, f"put the command topics this node publishes into {T.FEED_TOPIC} too (the recorder "
                             "takes them from there; their own topic then goes out while it has a subscriber)"),
    "command_status": (True, "publish 'commands/<unit>' on /sim/status: rejected inputs (unit count), stale "
                              "stamps, wrong frame ids (when a count changes, at most every 0.5 s, and at exit)"),
    "wait_for_recorder": (False, "before the initial outputs, wait (up to timeout_s) until every recorded "
                                 "output topic has its subscribers (consumers + recorder)"),
}

CLOCK_PARAMS: dict[str, tuple[object, str]] = {
    "rtf": (0.0, "target real-time factor (1.0 = wall real time, 0 = free-running)"),
    "status_period_s": (0.5, "wall period of /sim/status in s"),
    "wait_for_subscribers": (Parameter.Type.STRING_ARRAY, "topics that need a subscriber before tick 0"),
    "linger_s": (0.5, "keep publishing the final /clock this long (wall s)"),
    "external": (Parameter.Type.STRING_ARRAY, "participants run by outside nodes (followed on their port topic)"),
    "start_delay_s": (0.0, "wall s between all participants (and subscribers) present and the grant of tick 0"),
    "followers": (Parameter.Type.STRING_ARRAY, "non-unit /sim/progress names to keep pace with (recorder)"),
    "follower_slack_ticks": (0, "/clock may run this many ticks ahead of the slowest follower (the end waits for "
                                "it): a recorder's short pause does not hold a paced run back"),
    "summary_file": ("", "write the run summary (ticks, wall time, achieved rtf, overruns) as JSON here"),
    "gate_delay_s": (L.GATE_DELAY_S, "wall s after its creation before sim_clock opens the domain gate "
                                     "(another node set's endpoints can take longer than the 0.5 s settle to be "
                                     "discovered; the launcher passes 0 with localhost discovery, where its domain "
                                     "lock decides)"),
}


def declare(node: Node, table: dict) -> dict:
    """Declare the parameters of ``table`` on ``node``; return name -> value (type-checked)."""
    from rcl_interfaces.msg import ParameterDescriptor

    values = {}
    for name, (default, text) in table.items():
        try:
            p = node.declare_parameter(name, default, ParameterDescriptor(description=text))
        except (InvalidParameterTypeException, ParameterException) as exc:
            given = node._parameter_overrides.get(name)
            got = given.value if given is not None else "?"
            want = default.name.lower() if isinstance(default, Parameter.Type) else type(default).__name__
            raise ParamError(f"{name}: expected {want}, got {got!r}") from exc
        v = p.value
        if default is Parameter.Type.STRING_ARRAY:
            v = list(v) if v is not None else []
        values[name] = v
    return values


def validate_common(v: dict) -> None:
    """:func:`..param_rules.check_common` (the rules the launcher checks too)."""
    check_common(v)


def load_backend(v: dict):
    """(config, units, n_ticks) from the common parameters; ParamError on any bad input.

    With ``config_file`` the resolved configuration the launcher wrote (:func:`..backend.load_resolved`:
    a forked node takes over the launcher's objects without reading the file); without, the node
    resolves ``scenario``, ``vehicle_config``, ``set``, ``no_mount`` and ``h_comm_s`` itself."""
    try:
        if v["config_file"]:
            return B.load_resolved(v["config_file"])
        _be, config, units, n = B.load_run(v["backend"], v["scenario"], v["set"], v["no_mount"],
                                           v["vehicle_config"], v["h_comm_s"])
    except B.BackendError as exc:
        raise ParamError(str(exc)) from None
    return config, units, n


def use_sim_time(node: Node) -> None:
    """Turn ``use_sim_time`` on unless the user set it explicitly."""
    if "use_sim_time" not in node._parameter_overrides:
        node.set_parameters([Parameter("use_sim_time", Parameter.Type.BOOL, True)])


class ParticipantNode(Node):
    """Node owning one unit: declares parameters, creates the :class:`~..lockstep.Participant`.

    Subclasses set :attr:`UNIT` and may implement :meth:`make_human` / :meth:`publish_human`
    to re-publish outputs on the human-facing topics (conversion only).
    """

    UNIT = ""

    def __init__(self, node_name: str | None = None, bus=None, **kwargs):
        """``bus``: the process's :class:`~..lockstep.LocalBus` (intra-process path), or None."""
        import time

        super().__init__(node_name or self.UNIT, **kwargs)
        self._created_monotonic = time.monotonic()  # lockstep.settle_discovery
        use_sim_time(self)
        self.params = declare(self, COMMON_PARAMS)
        self.params.update(declare(self, PARTICIPANT_PARAMS))
        validate_common(self.params)
        check_participant(self.params)
        self.config, self.units, self.n_ticks = load_backend(self.params)
        if self.UNIT not in self.units:
            raise ParamError(f"backend '{self.params['backend']}' has no unit '{self.UNIT}'")
        unit = self.units[self.UNIT]
        # topic names: topics.<port> for every port this node reads or writes, topics.<key> per
        # human-facing topic; defaults from dct_mount_sim.ros.topics (remapping works as well)
        ports = T.port_table(self.units)
        table = {}
        for ot in [ports[s.name] for s in unit.inputs] + T.output_topics(self.UNIT, unit.outputs):
            table[f"topics.{ot.key}"] = (ot.topic, f"topic of ports {', '.join(p for p, _o, _s in ot.ports)}")
        for h in T.human_topics_of(self.UNIT):
            assert f"topics.{h.key}" not in table, f"human topic key {h.key} collides with a port name"
            table[f"topics.{h.key}"] = (h.topic, h.description)
        names = declare(self, table)
        for key, topic in names.items():
            if not topic:
                raise ParamError(f"{key}: must be a topic name, got '{topic}'")
        self.topic_names = {k.split(".", 1)[1]: t for k, t in names.items()}
        self._human_pubs = []
        self._human = []  # the HumanPublisher of each human-facing topic
        self._human_pending = []  # (publisher, CDR bytes) held for the burst (human_burst_ticks)
        self._feed_pending = []  # feed entries (cdr.feed_entry) held for the burst
        self._feed_pub = None
        self._burst_rows = []  # per tick of the burst: copies of the HUMAN_PORTS outputs (feed_burst)
        self._make_any = False  # publish_human has a destination (a topic published, a per-message feed)
        self._feed_burst = False  # the feed is on and this node builds it per burst (feed_burst)
        self._feeding_commands = False  # the feed is on and carries this node's command topics
        mode = self.params["human_topics"]
        # the command topics of this node that go into the feed: (port, FeedBlock); the
        # recorder takes them from there instead of subscribing (``feed_commands``)
        self._fed_commands = []
        if self.params["feed_commands"] and self.params["recorder_feed"]:
            for ot in T.output_topics(self.UNIT, unit.outputs):
                if (self.UNIT, ot.ports[0][0]) in T.COMMAND_PORTS:
                    topic = self.resolve_topic_name(self.topic_names.get(ot.key, ot.topic))
                    codec = cdr.PortCodec(ot.names, ot.field, ot.size)
                    self._fed_commands.append((ot.ports[0][0], cdr.FeedBlock(cdr.feed_entry_prefix(topic), codec)))
        if mode != "off":
            self.make_human()
        if (self._human or self._fed_commands) and self.params["recorder_feed"] and mode != "off":
            from std_msgs.msg import UInt8MultiArray

            self._feed_pub = self.create_publisher(UInt8MultiArray, T.FEED_TOPIC, T.feed_qos())
        period = self.params["human_period_ticks"]
        n_last = self.n_ticks
        burst = self.params["human_burst_ticks"]
        active = [False]
        check_subscribers = self._check_human_subscribers
        check_ticks = L.Participant.SUBSCRIBER_CHECK_TICKS

        rows = self._burst_rows
        ports = self.HUMAN_PORTS
        cmd_rows = self._command_rows = []  # per tick of the burst: (k, the fed command ports' arrays)
        cmd_ports = [p for p, _b in self._fed_commands]

        def on_outputs(k, out):
            if k % check_ticks == 0:  # re-check for subscribers (and the recorder's feed)
                active[0] = check_subscribers()
            if active[0] and (k % period == 0 or k == n_last):
                if self._make_any:
                    self.publish_human(k, out)
                # the feed's messages are built at the end of the burst; the arrays are kept, not
                # copied: a unit makes its outputs afresh every tick and nothing writes into them
                if self._feed_burst:
                    rows.append([out[p] for p in ports])
            if self._feeding_commands:  # every tick: the command topics are recorded in full
                cmd_rows.append((k, [out[p] for p in cmd_ports]))
            if k % burst == burst - 1 or k == n_last:
                self._publish_held()

        self.participant = L.Participant(
            self, self.UNIT, self.config, self.units, self.n_ticks, timeout_s=self.params["timeout_s"],
            lead_ticks=self.params["lead_ticks"], results_dir=self.params["results_dir"],
            topic_names=self.topic_names,
            on_outputs=on_outputs, progress_period_ticks=self.params["clock_period_ticks"],
            startup_timeout_s=self.params["startup_timeout_s"], domain_gate=self.params["domain_gate"], bus=bus)
        self.h_ns = self.participant.h_ns
        if self.params["wait_for_recorder"]:
            self.participant.start_gate = self._recorder_gate()
        self._cmd_status = None
        if self.params["command_status"]:
            from diagnostic_msgs.msg import DiagnosticArray

            self._cmd_status = self.create_publisher(DiagnosticArray, T.STATUS_TOPIC, T.status_qos())
            self._cmd_counts = (0, 0, 0)
            self._cmd_last = 0.0
            outputs_cb = self.participant.on_outputs

            def with_status(k, out):
                if outputs_cb is not None:
                    outputs_cb(k, out)
                self.report_commands()

            self.participant.on_outputs = with_status

    def command_counts(self) -> tuple[int, int, int]:
        """(rejected by the unit, stale stamps ignored, wrong frame ids) so far."""
        p = self.participant
        return int(p.state.discrete.get("rejected", 0)), int(p.duplicates), int(p.wrong_frame)

    def rejected_by_reason(self) -> dict[str, int]:
        """Unit-replaced command values per reason (``dct_mount_sim.cosim.units.REJECT_REASONS``)."""
        return dict(self.participant.state.discrete.get("rejected_by", {}))

    def report_commands(self, final: bool = False) -> None:
        """Publish ``commands/<unit>`` on /sim/status when a count changed (<= every 0.5 s) or ``final``."""
        if self._cmd_status is None:
            return
        now = time.monotonic()
        if not final and now - self._cmd_last < 0.5:  # the cheap test first: this runs every tick
            return
        counts = self.command_counts()
        if not final and counts == self._cmd_counts:
            self._cmd_last = now  # looked: the next look in 0.5 s
            return
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

        self._cmd_counts, self._cmd_last = counts, now
        st = DiagnosticStatus(name=f"commands/{self.UNIT}", hardware_id="dct_mount_sim")
        bad = any(counts)
        st.level = DiagnosticStatus.WARN if bad else DiagnosticStatus.OK
        st.message = (f"{counts[0]} rejected, {counts[1]} stale stamps, {counts[2]} wrong frame ids"
                      if bad else "all inputs accepted")
        st.values = [KeyValue(key="rejected", value=str(counts[0])),
                     KeyValue(key="stale_stamps", value=str(counts[1])),
                     KeyValue(key="wrong_frame", value=str(counts[2]))]
        by = self.rejected_by_reason()
        st.values += [KeyValue(key=f"rejected.{r}", value=str(n)) for r, n in sorted(by.items())]
        if by:
            st.message += " (" + ", ".join(f"{r} {n}" for r, n in sorted(by.items())) + ")"
        arr = DiagnosticArray(status=[st])
        L.set_stamp(arr.header.stamp, self.participant.next_tick * self.h_ns)
        self._cmd_status.publish(arr)
        if final:  # let it reach the recorder before the node goes away
            from rclpy.duration import Duration

            self._cmd_status.wait_for_all_acked(Duration(seconds=0.5))

    def _check_human_subscribers(self) -> bool:
        """Which human-facing messages to make: each topic is published itself when it has a
        subscriber (``human_topics: auto``) or always (``always``), and goes into the feed when
        the feed has a subscriber (the recorder). True when any of them is wanted."""
        always = self.params["human_topics"] == "always"
        feed = self._feed_pub is not None and self._feed_pub.get_subscription_count() > 0
        self._feeding_commands = feed and bool(self._fed_commands)
        self._feed_burst = feed and bool(self.HUMAN_PORTS)
        for h in self._human:
            h.direct = always or h.pub.get_subscription_count() > 0
            h.feed = feed and not self._feed_burst
        self._make_any = any(h.direct or h.feed for h in self._human)
        return self._make_any or self._feed_burst or self._feeding_commands

    def _publish_held(self) -> None:
        """Publish the held human-facing messages of the burst, in order, and the burst's feed
        message."""
        if self._human_pending:
            for pub, data in self._human_pending:
                pub.publish(data)
            self._human_pending.clear()
        if self._burst_rows:
            outs = {p: np.stack([r[i] for r in self._burst_rows]) for i, p in enumerate(self.HUMAN_PORTS)}
            self._feed_pending.extend(self.feed_burst(outs))
            self._burst_rows.clear()
        if self._command_rows:  # stamped like the lockstep messages: tick k at k * h
            rows = self._command_rows
            ns = np.array([k for k, _v in rows], dtype=np.int64) * self.h_ns
            for i, (_port, block) in enumerate(self._fed_commands):
                self._feed_pending.append(block.encode(ns, np.stack([v[i] for _k, v in rows])))
            rows.clear()
        if self._feed_pending:
            self._feed_pub.publish(cdr.encode_feed(self._feed_pending))
            self._feed_pending.clear()

    def finish_human(self, timeout_s: float = 4.0) -> None:
        """At a clean end: publish any held burst, then wait (at most ``timeout_s`` in all) until
        every reliable subscriber (the recorder) has acknowledged every human-facing and every
        port message.

        The end of the run is decided on the lockstep topics only. A delivery that failed (seen
        once in CI: a recorded topic stopped at tick 1271 of 1500, the later samples held back
        behind the missing one) is repaired only after the writer's next heartbeat; without this
        wait the writer could exit first and the bag would miss the tail. The node set's Fast DDS
        profile (config/dds/fastdds_loopback.xml) sets the heartbeat period to 0.1 s, so the wait
        ends once the last samples arrived; 4 s covers Fast DDS's default 3 s period (no profile,
        ``--discovery subnet``) and stays below the launcher's 5 s exit grace."""
        import time

        from rclpy.duration import Duration

        self._publish_held()
        deadline = time.monotonic() + timeout_s
        unacked = []
        # the lockstep outputs as well: the last stamp of a recorded command topic has no
        # consumer but the recorder, and the end of the run does not wait for it
        feed = [self._feed_pub] if self._feed_pub is not None else []
        for pub in self._human_pubs + feed + [pb for _n, pb in self.participant.output_publishers()]:
            left = deadline - time.monotonic()
            if left <= 0 or not pub.wait_for_all_acked(Duration(seconds=left)):
                unacked.append(pub.topic_name)
        if unacked:  # one line for all of them
            print(f"{self.UNIT}: human-facing topics not acknowledged by every subscriber within "
                  f"{timeout_s:g} s: {', '.join(unacked)}", file=sys.stderr, flush=True)

    def _recorder_gate(self):
        """Callable: every human-facing publisher has a subscriber, every command topic its
        consumer units in other processes plus one (the recorder); a consumer in this process
        takes the topic from the bus, not through a subscription. Called once the output
        publishers exist."""
        needs = None
        bus = self.participant.bus

        def ready() -> bool:
            nonlocal needs
            if needs is None:
                # the recorder takes the human-facing messages (and with feed_commands the command
                # topics) from the feed when there is one
                needs = [(p, 1) for p in ([self._feed_pub] if self._feed_pub is not None else self._human_pubs)]
                fed = {port for port, _b in self._fed_commands}
                ports = T.port_table(self.units)
                for ot in T.output_topics(self.UNIT, self.units[self.UNIT].outputs):
                    if (self.UNIT, ot.ports[0][0]) not in T.COMMAND_PORTS:
                        continue
                    carried = {p for p, _o, _s in ot.ports}
                    consumers = {u for u, un in self.units.items() for s in un.inputs
                                 if s.name in carried and ports[s.name] == ot
                                 and not (bus is not None and bus.is_local(u))}
                    pub = next(pb for names, pb in self.participant.output_publishers() if names[0] == ot.ports[0][0])
                    needs.append((pub, len(consumers) + (0 if ot.ports[0][0] in fed else 1)))
            return all(p.get_subscription_count() >= n for p, n in needs)

        return ready

    def human_publisher(self, key: str):
        """Publisher of human-facing topic ``key`` (name from parameter ``topics.<key>``).

        Returns a :class:`HumanPublisher`: ``publish(data)`` takes the CDR bytes of one message."""
        h = T.HUMAN_BY_KEY[key]
        pub = self.create_publisher(T.message_class(h.type_name), self.topic_names[key], T.human_qos())
        self._human_pubs.append(pub)
        hp = HumanPublisher(pub, self.params["human_burst_ticks"] == 1, self._human_pending, self._feed_pending)
        self._human.append(hp)
        return hp

    def make_human(self) -> None:
        """Create the human-facing publishers (none by default)."""

    def publish_human(self, k: int, outputs: dict) -> None:
        """Publish the human-facing topics for stamp ``k * h`` (nothing by default)."""

    HUMAN_PORTS: tuple[str, ...] = ()
    """Output ports :meth:`feed_burst` needs; empty: the feed gets :meth:`publish_human`'s
    messages one by one."""

    def feed_burst(self, outputs: dict) -> list[bytes]:
        """The feed entries of a whole burst: ``outputs`` maps each of :attr:`HUMAN_PORTS` to
        the (m, size) rows of the burst's published ticks; returns, per human-facing topic, the
        bytes of its m entries (:class:`..cdr.FeedBlock`): the messages :meth:`publish_human`
        makes, built for all ticks at once."""
        raise TypeError(f"{type(self).__name__} lists HUMAN_PORTS but does not define feed_burst")


class HumanPublisher:
    """One human-facing topic of a node: where ``publish(data)`` sends a message's CDR bytes.

    With :attr:`direct` (someone subscribes to the topic, or ``human_topics: always``) it is
    published on the topic: at once with ``human_burst_ticks`` 1, else held in the node's list and
    published in order with the rest of the burst (at the burst's last tick and at the run's last
    tick). With :attr:`feed` (the recorder subscribes to the feed) it becomes an entry of the
    burst's one message on :data:`..topics.FEED_TOPIC`. The node sets both every
    :attr:`..lockstep.participant.Participant.SUBSCRIBER_CHECK_TICKS` ticks."""

    __slots__ = ("pub", "direct", "feed", "_now", "_held", "_feed", "prefix")

    def __init__(self, pub, now: bool, held: list, feed: list):
        self.pub, self._now, self._held, self._feed = pub, now, held, feed
        self.direct = self.feed = False
        self.prefix = cdr.feed_entry_prefix(pub.topic_name)

    def publish(self, data: bytes) -> None:
        if self.direct:
            if self._now:
                self.pub.publish(data)
            else:
                self._held.append((self.pub, data))
        if self.feed:
            self._feed.append(cdr.feed_entry(self.prefix, data))


def run_main(factories, args=None, what: str = "") -> int:
    """Init rclpy, build nodes with ``factories`` (callables -> node), run the lockstep loop.

    Returns the process exit code: 0 finished, 2 bad parameter, 3 lockstep failure, 4 unit
    failure, 128 + signal number when stopped by SIGINT/SIGTERM.
    """
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    stop = L.StopRequest()
    stop.install()
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    nodes = []
    code = 0
    # the intra-process path between the participants of this process (lockstep.intra)
    takes_bus = [isinstance(f, type) and issubclass(f, ParticipantNode) for f in factories]
    bus = L.LocalBus(f.UNIT for f, p in zip(factories, takes_bus, strict=True) if p)
    try:
        try:
            for f, p in zip(factories, takes_bus, strict=True):
                nodes.append(f(bus=bus) if p else f())
        except ParamError as exc:
            print(f"{what or 'node'}: {exc}", file=sys.stderr, flush=True)
            return L.EXIT_CONFIG
        except L.DomainConflict as exc:  # names the topic and the other publisher
            print(f"error: {exc}", file=sys.stderr, flush=True)
            return L.EXIT_LOCKSTEP
        agents = [getattr(n, "participant", None) or n.clock for n in nodes]
        # a sim_clock and participants in one process read each other's state directly as well
        clocks = [a for a in agents if isinstance(a, L.SimClock)]
        if clocks:
            local = [a for a in agents if isinstance(a, L.Participant)]
            clocks[0].local = local
            for a in local:
                a.local_clock = clocks[0]
        loop = L.LockstepLoop(nodes, agents, mode=nodes[0].params["loop"], stop=stop, bus=bus)
        code, error = loop.run()
        for n in nodes:
            if code == L.EXIT_OK and hasattr(n, "finish_human"):
                n.finish_human()
            if hasattr(n, "report_commands"):
                n.report_commands(final=True)
        if error:  # already names the participant / sim_clock
            print(f"error: {error}", file=sys.stderr, flush=True)
        return code
    finally:
        for n in nodes:
            try:
                n.destroy_node()
            except Exception:  # noqa: BLE001 - best effort at shutdown
                pass
        if rclpy.ok():
            rclpy.shutdown()


def exit_main(factories, args=None, what: str = "") -> None:
    """``sys.exit(run_main(...))`` for ``if __name__ == '__main__'`` blocks."""
    sys.exit(run_main(factories, args, what))
