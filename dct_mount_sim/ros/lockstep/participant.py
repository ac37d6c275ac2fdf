"""A lockstep participant: one unit stepped inside one rclpy node (see the package docstring)."""

from __future__ import annotations

import os
import sys
import time

import numpy as np

from ...atomic import atomic_path
from ...constants import NS
from ...results import ResultStream
from .. import cdr
from .. import topics as T
from .agent import Agent
from .errors import EXIT_UNIT, DomainConflict
from .graph import EXCLUSIVE_CHECK_S, UNKNOWN_NODE, check_unowned, publisher_nodes
from .messages import clock_type
from .startup import DEFAULT_STARTUP_TIMEOUT_S, tick0_inputs


def _resolved(node, topic: str) -> str:
    """``topic`` after the node's remapping rules (the name DDS uses), the key on the bus."""
    resolve = getattr(node, "resolve_topic_name", None)
    return resolve(topic) if resolve is not None else topic


class Participant(Agent):
    """Lockstep logic of one unit inside one rclpy node.

    Parameters
    ----------
    node : rclpy.node.Node
        Node that owns the ROS entities.
    unit_name : str
        Which of ``units`` this participant steps.
    config : object
        Loaded configuration (``cosim.h_comm_s``, ``scenario.duration_s``).
    units : dict[str, Unit]
        All units of the topology (only ``units[unit_name]`` is stepped; the others give the
        port table).
    n_ticks : int
        Ticks of the run (the backend's ``n_ticks``).
    timeout_s : float
        Give up (``LockstepError``) after this many wall seconds without a step.
    lead_ticks : int
        Not more than this many ticks ahead of ``/clock``.
    results_dir : str
        If set, write ``<results_dir>/<unit>.npz`` at the end (see :meth:`write_results`).
    topic_names : dict[str, str]
        :class:`topics.OutputTopic` key -> topic name overrides.
    on_outputs : callable(k, outputs) or None
        Called after each publication with the tick index ``k`` of the stamp and the outputs
        (human-facing topics).
    startup_timeout_s : float
        Wall seconds allowed from creation to the first grant (warm-up, waiting for the other
        participants and the recorder); ``timeout_s`` applies from the first grant on.
    domain_gate : str
        A file that the node set's sim_clock creates once it found no other node set on the ROS
        domain (:attr:`.clock.SimClock.domain_gate`). With it, the output publishers are created
        only after the file exists (the warm-up runs meanwhile), so a node set that is refused
        never publishes on the topics of the one already running. ``""``: created at once.
    bus : :class:`~.intra.LocalBus` or None
        The process's intra-process path: inputs produced by a unit of the same process come
        from it instead of a DDS subscription, and every output is handed to its local
        consumers as well as published.
    """

    def __init__(self, node, unit_name: str, config, units: dict, n_ticks: int, timeout_s: float = 10.0,
                 lead_ticks: int = T.DEFAULT_LEAD_TICKS, results_dir: str = "", topic_names: dict | None = None,
                 on_outputs=None, progress_period_ticks: int = 10,
                 startup_timeout_s: float = DEFAULT_STARTUP_TIMEOUT_S, domain_gate: str = "", bus=None):
        from sensor_msgs.msg import JointState

        super().__init__(node, config, units, n_ticks, timeout_s, startup_timeout_s, lead_ticks)
        self.name = unit_name
        self.unit = units[unit_name]
        self._units = units
        self.results_dir = results_dir
        self.on_outputs = on_outputs
        topic_names = dict(topic_names or {})
        table = T.port_table(units)

        # inputs: one subscription per producer topic; each carries one or more input ports
        self._in_specs = list(self.unit.inputs)
        in_topics: list[T.OutputTopic] = []
        for spec in self._in_specs:
            if table[spec.name] not in in_topics:
                in_topics.append(table[spec.name])
        self._in_buf: list[dict[int, np.ndarray]] = [dict() for _ in in_topics]
        self._in_next = [0] * len(in_topics)
        self._gap_since: list[float | None] = [None] * len(in_topics)
        self._in_info = []  # (topic name, OutputTopic)
        # per input port: (port name, topic index, start, end of its slice of the topic's vector)
        self._in_views = []
        for spec in self._in_specs:
            ot = table[spec.name]
            off, size = next((o, z) for p, o, z in ot.ports if p == spec.name)
            self._in_views.append((spec.name, in_topics.index(ot), off, off + size))
        qos = T.port_qos()
        self.bus = bus
        self.local_inputs: list[str] = []
        """Input topics taken from the bus (their producer runs in this process)."""

        def subscribe(topic, handler):
            sub = node.create_subscription(JointState, topic, handler, qos, raw=True)
            self.subscriptions.append((sub, handler))
            if topic in self.local_inputs:
                self.local_inputs.remove(topic)

        for i, ot in enumerate(in_topics):
            topic = topic_names.get(ot.key, ot.topic)
            self._in_info.append((topic, ot))
            handler, accept = self._make_topic_handler(i)
            if bus is not None and bus.is_local(ot.unit):
                self.local_inputs.append(topic)
                bus.subscribe(_resolved(node, topic), accept,
                              lambda topic=topic, handler=handler: subscribe(topic, handler))
            else:
                subscribe(topic, handler)
        # grant
        self.clock_tick = -1
        self._grant_sub = node.create_subscription(
            clock_type(), T.CLOCK_TOPIC, self._on_clock, T.clock_grant_qos(), raw=True)
        self.subscriptions.append((self._grant_sub, self._on_clock))
        # outputs: the unit's bundle and/or command topics (refused when someone else has them),
        # created once the node set's sim_clock has found the domain free (``domain_gate``)
        self._qos = qos
        self._out_topics = [(ot, topic_names.get(ot.key, ot.topic))
                            for ot in T.output_topics(unit_name, self.unit.outputs)]
        self.domain_gate = domain_gate
        self._next_exclusive_check = 0.0
        self._unknown_since: float | None = None
        self._pubs = []
        self._dds_gated: list[bool] = []
        """Per output topic: consumed in this process only, published on DDS while subscribed."""
        self._dds_on: list[bool] = []
        # the consumers of each output in this process (registered now: the loop closes the bus
        # before the publishers exist)
        self._out_local = [bus.handlers(_resolved(node, topic)) if bus is not None else []
                           for _ot, topic in self._out_topics]
        self._progress_pub = None
        self._out_specs = list(self.unit.outputs)
        self._out_shapes = [(spec.name, (spec.size,)) for spec in self._out_specs]
        # progress heartbeat for sim_clock: every progress_period_ticks ticks and at the end
        self.progress_period = int(progress_period_ticks)
        self._progress_codec = cdr.JointStateCodec((unit_name,), (0, 0, 0))
        # state
        self.state = self.unit.initial_state()
        self._tick0_inputs = tick0_inputs(units, unit_name)  # for the warm-up step
        self.warm_up_s: float | None = None
        """Wall seconds :meth:`prepare` took (None until it ran)."""
        self._prepared_at = 0.0
        self.next_tick = 0
        self._last_progress = time.monotonic()
        self.started = False
        """True once the initial outputs (stamp 0) are out: from then on ``next_tick`` is progress."""
        self._created = time.monotonic()
        self._stall_reported = -1
        self._last_clock_wall: float | None = None
        self._clock_silent_since: float | None = None
        self._initial = None
        self._results = None
        if results_dir:
            self._results = ResultStream(results_dir, unit_name, self._out_specs, self.n_ticks + 1)
        self.steps_done = 0
        self.duplicates = 0
        """Lockstep messages older than expected (stale stamps), ignored."""
        self.wrong_frame = 0
        """Lockstep messages with a non-empty header.frame_id (values used)."""
        if not domain_gate:
            self.open_outputs()

    def open_outputs(self) -> None:
        """Create the output publishers (port bundles or command topics, progress heartbeat);
        :class:`DomainConflict` when another node already publishes one of the output topics."""
        from sensor_msgs.msg import JointState

        check_unowned(self.node, self.name, [topic for _ot, topic in self._out_topics])
        for (ot, topic), local in zip(self._out_topics, self._out_local, strict=True):
            ports = tuple(p for p, _o, _s in ot.ports)
            pub = self.node.create_publisher(JointState, topic, self._qos)
            self._pubs.append((ports, pub, cdr.PortCodec(ot.names, ot.field, ot.size), local))
            # a bundle or command topic that only units of this process consume goes to DDS only
            # while someone else subscribes to it (a viewer, a recorder that is not fed): the
            # lockstep takes it from the bus
            consumers = {u for u, un in self._units.items() for s in un.inputs if s.name in ports}
            only_local = (self.bus is not None and bool(consumers)
                          and all(self.bus.is_local(u) for u in consumers))
            self._dds_gated.append(only_local)
            self._dds_on.append(not only_local)
        self._progress_pub = self.node.create_publisher(JointState, T.PROGRESS_TOPIC, T.progress_qos())

    def output_publishers(self) -> list:
        """``(ports carried, publisher)`` of each output topic (empty before :meth:`open_outputs`)."""
        return [(ports, pub) for ports, pub, _codec, _local in self._pubs]

    # messages --------------------------------------------------------------------------------
    def _make_topic_handler(self, i: int):
        topic, ot = self._in_info[i]
        h = self.h_ns
        buf = self._in_buf[i]
        field, size, producer = ot.field, ot.size, ot.unit
        codec = cdr.PortCodec(ot.names, field, size)

        def handler(data: bytes):
            try:
                ns, v, wrong_frame = codec.decode_port(data)
            except cdr.MALFORMED as exc:
                self._fail(f"{self.name}: malformed JointState on {topic} (from {producer}): {exc}")
                return
            if wrong_frame:
                self.wrong_frame += 1  # values used all the same
            accept(ns, v)

        def accept(ns: int, v: np.ndarray):
            k, rem = divmod(ns, h)
            if rem:
                self._fail(f"{self.name}: message on {topic} (from {producer}) has stamp "
                           f"{ns} ns, not a multiple of h_comm_s = {h} ns")
                return
            expected = self._in_next[i]
            if k < expected or k in buf:
                self.duplicates += 1
                return
            if v.shape != (size,):
                self._fail(f"{self.name}: message on {topic} (from {producer}) has "
                           f"{v.size} values in '{field}', expected {size}")
                return
            buf[k] = v
            if k > expected:  # held until the gap is filled (at most GAP_WAIT_S)
                if self._gap_since[i] is None:
                    self._gap_since[i] = time.monotonic()
                return
            while k in buf:
                k += 1
            self._in_next[i] = k
            # an early stamp opened the gap clock; without one nothing lies beyond k
            if self._gap_since[i] is not None and not any(j > k for j in buf):
                self._gap_since[i] = None

        return handler, accept

    def _on_clock(self, data: bytes):
        self._last_clock_wall = time.monotonic()
        self._grant(cdr.decode_stamp(data) // self.h_ns, self._last_clock_wall)

    def _grant(self, k: int, now: float) -> None:
        if k > self.clock_tick:
            if self.clock_tick < 0:  # the first grant: timeout_s counts from here, not from the start-up
                self._last_progress = now
            self.clock_tick = k

    local_clock = None
    """The :class:`~.clock.SimClock` of this process, if it runs here: its grant is read directly
    (the same ``/clock`` it publishes, without waiting for the loop to take the message)."""

    CLOCK_SILENT_S = 2.0
    """sim_clock publishes /clock at least every 0.1 s (heartbeat); this long without one =
    sim_clock is not running (stopped, hung, gone): the participant says so on stderr."""

    def _check_clock(self, now: float) -> None:
        if self._last_clock_wall is None or self.clock_tick >= self.n_ticks:
            return
        silent = now - self._last_clock_wall
        if silent > self.CLOCK_SILENT_S and self._clock_silent_since is None:
            self._clock_silent_since = self._last_clock_wall
            print(f"{self.name}: warning: no {T.CLOCK_TOPIC} from sim_clock for {silent:.1f} s at tick "
                  f"{self.next_tick} (sim_clock stopped, hung or gone?)", file=sys.stderr, flush=True)
        elif silent <= self.CLOCK_SILENT_S and self._clock_silent_since is not None:
            print(f"{self.name}: {T.CLOCK_TOPIC} is back after {now - self._clock_silent_since:.1f} s",
                  file=sys.stderr, flush=True)
            self._clock_silent_since = None

    # stepping --------------------------------------------------------------------------------
    def prepare(self) -> None:
        """Warm the unit up (kernels loaded or compiled) with the inputs of tick 0; idempotent."""
        if self.warm_up_s is not None:
            return
        t0 = time.monotonic()
        try:
            self.unit.warm_up(self.state, self._tick0_inputs)
        except Exception as exc:  # the unit's own failure, reported like a step failure
            self._fail(f"{self.name}: unit warm-up failed: {type(exc).__name__}: {' '.join(str(exc).split())}",
                       EXIT_UNIT)
        self.warm_up_s = time.monotonic() - t0

    def start(self) -> None:
        """Publish the initial outputs (stamp 0) on the port topics.

        Their human-facing re-publication (``on_outputs``) waits for the first grant, which
        sim_clock gives only once the recorder (if any) subscribes.
        """
        out = self.unit.initial_outputs(self.state)
        self._initial = out
        on_outputs, self.on_outputs = self.on_outputs, None
        try:
            self._publish(0, out)
        finally:
            self.on_outputs = on_outputs
        self.started = True
        self._last_progress = time.monotonic()

    def _publish(self, k: int, out: dict) -> None:
        ns = k * self.h_ns
        for i, (ports, pub, codec, local) in enumerate(self._pubs):
            if self._dds_gated[i] and k % self.SUBSCRIBER_CHECK_TICKS == 0:
                self._dds_on[i] = pub.get_subscription_count() > 0
            if len(ports) == 1:
                vec = out[ports[0]]
                if local:  # the consumers keep it: a copy, in the bits the message carries
                    vec = np.array(vec, dtype=np.float64)
            else:
                vec = np.concatenate([out[p] for p in ports], dtype=np.float64)
            if self._dds_on[i]:
                pub.publish(codec.encode_vector(ns, vec))
            if local:  # consumers in this process: the same values, without the middleware
                self.bus.deliver(local, ns, vec)
        if self._results is not None:
            self._results.add(k, out)
        if k % self.progress_period == 0 or k == self.n_ticks:
            self._progress_pub.publish(self._progress_codec.encode(ns))
        if self.on_outputs is not None:
            self.on_outputs(k, out)

    SUBSCRIBER_CHECK_TICKS = 100
    """A bundle consumed in this process only is published on DDS from the first multiple of this
    many ticks at which it has a subscriber (a viewer) on, until one at which it has none; the
    nodes re-check their human-facing topics and the recorder feed at the same ticks."""
    STALL_REPORT_S = 0.3
    """Wall seconds without a step after which the exact tick is sent on /sim/progress."""
    BACKSTOP_FACTOR = 2.0
    """A participant gives up after BACKSTOP_FACTOR * timeout_s (sim_clock after timeout_s)."""
    GAP_WAIT_S = 2.0
    """A stamp beyond the next expected one is held this many wall seconds for the missing one
    (delivered late or re-sent by its producer); then: dropped tick."""

    def _check_gaps(self, now: float) -> float | None:
        """Fail on a gap older than GAP_WAIT_S; else the wall time of the next gap deadline (or None)."""
        nxt = None
        for i, since in enumerate(self._gap_since):
            if since is None:
                continue
            if now - since >= self.GAP_WAIT_S:
                topic, ot = self._in_info[i]
                later = min(k for k in self._in_buf[i] if k > self._in_next[i])
                self._fail(f"{self.name}: dropped tick on {topic} (from {ot.unit}): got stamp of tick {later}, "
                           f"expected {self._in_next[i]} (not re-sent within {self.GAP_WAIT_S:g} s)")
                return None
            nxt = since + self.GAP_WAIT_S if nxt is None else min(nxt, since + self.GAP_WAIT_S)
        return nxt

    start_gate = None
    """Optional callable -> bool: True once the initial outputs may be published (e.g. the
    recorder subscribes to every recorded output topic); waited for at most ``timeout_s`` after
    the warm-up."""

    def poll(self, now: float) -> float | None:
        """Step every tick that is ready; check the timeout. Returns the next wall deadline."""
        if self.finished or self.error is not None:
            return None
        if now >= self._next_exclusive_check:
            self._next_exclusive_check = now + EXCLUSIVE_CHECK_S
            if self.check_exclusive(now):
                return None
        if not self.started:
            if self.warm_up_s is None:
                if self.bus is not None:
                    if self.bus.warmed_up:  # one warm-up per pass of the loop: the others get their turn
                        return now
                    self.bus.warmed_up = True
                self.prepare()
                if self.error is not None:
                    return None
                now = time.monotonic()
                self._prepared_at = now
            if self._progress_pub is None and not self._await_domain(now):
                return None if self.error is not None else now + 0.02
            # the gate (the recorder's subscriptions) gets timeout_s from the end of the warm-up
            if (self.start_gate is not None and not self.start_gate()
                    and now - self._prepared_at < self.timeout_s):
                return now + 0.02
            self.start()
        stepped = False
        clock = self.local_clock
        if clock is not None and clock.t0 is not None and clock.published_tick > self.clock_tick:
            self._grant(clock.published_tick, now)
        # no tick before the first grant; then at most lead_ticks ahead of /clock
        limit = self.clock_tick + self.lead_ticks if self.clock_tick >= 0 else 0
        if self._initial is not None and self.clock_tick >= 0:
            if self.on_outputs is not None:
                self.on_outputs(0, self._initial)
            self._initial = None
        while self.next_tick < self.n_ticks and self.next_tick < limit:
            n = self.next_tick
            vectors = []
            for buf in self._in_buf:
                v = buf.get(n)
                if v is None:
                    break
                vectors.append(v)
            else:
                for buf in self._in_buf:
                    del buf[n]
                # views: a unit only reads its inputs (the in-process runner hands every consumer
                # the producer's own array as well)
                inputs = {name: vectors[ti][off:end] for name, ti, off, end in self._in_views}
                try:
                    out = self.unit.step(self.state, inputs)
                except Exception as exc:  # the unit's own failure: report it, with the tick
                    self._fail(f"{self.name}: unit step failed at tick {n} (t = {n * self.h_ns / NS:g} s): "
                               f"{type(exc).__name__}: {' '.join(str(exc).split())}", EXIT_UNIT)
                    return None
                for name, shape in self._out_shapes:
                    v = out.get(name)
                    if getattr(v, "shape", None) != shape:
                        self._fail(f"{self.name}: unit output '{name}' at tick {n} has shape "
                                   f"{None if v is None else np.shape(v)}, expected {shape}", EXIT_UNIT)
                        return None
                self.next_tick = n + 1
                self.steps_done += 1
                self._publish(n + 1, out)
                stepped = True
                continue
            break
        if stepped:
            self._last_progress = now
        gap_deadline = self._check_gaps(now)
        if self.error is not None:
            return None
        deadline = self._poll_deadline(now)
        if gap_deadline is None or self.finished or self.error is not None:
            return deadline
        return gap_deadline + 1e-3 if deadline is None else min(deadline, gap_deadline + 1e-3)

    def _await_domain(self, now: float) -> bool:
        """True once the output publishers exist: after sim_clock's ``domain_gate`` file appeared
        (fails on a domain conflict, or when the file does not appear within the start-up limit)."""
        if not os.path.exists(self.domain_gate):
            if now - self._created > self.startup_timeout_s + self.timeout_s:
                self._fail(f"{self.name}: sim_clock did not confirm within "
                           f"{self.startup_timeout_s + self.timeout_s:g} s that no other node set runs on "
                           f"ROS_DOMAIN_ID {os.environ.get('ROS_DOMAIN_ID', '0')} ({self.domain_gate} missing)")
            return False
        try:
            self.open_outputs()
        except DomainConflict as exc:
            self._fail(str(exc))
            return False
        return True

    def _poll_deadline(self, now: float) -> float | None:
        """The rest of :meth:`poll`: end of run, stall report, timeouts; the next wall deadline."""
        self._check_clock(now)
        if self.next_tick >= self.n_ticks:
            if self.clock_tick >= self.n_ticks:
                self.finished = True
                self.write_results()
                return None
        idle = now - self._last_progress
        if idle > self.STALL_REPORT_S and self._stall_reported != self.next_tick:
            # blocked: tell sim_clock the exact tick (heartbeats are otherwise every N ticks)
            self._stall_reported = self.next_tick
            self._progress_pub.publish(self._progress_codec.encode(self.next_tick * self.h_ns))
        # sim_clock, which sees every participant, diagnoses a stall after timeout_s; this
        # participant's own verdict is the backstop (sim_clock gone or hung). Before the first
        # grant the others may still be warming up: the start-up limit applies then.
        if self.clock_tick < 0:
            if now - self._created > self.startup_timeout_s + self.timeout_s:
                self._fail(self.waiting_description())
                return None
            return min(now + 1.0, self._created + self.startup_timeout_s + self.timeout_s + 1e-3)
        if idle > self.BACKSTOP_FACTOR * self.timeout_s:
            self._fail(self.waiting_description())
            return None
        if idle <= self.STALL_REPORT_S:
            return self._last_progress + self.STALL_REPORT_S + 1e-3
        backstop = self._last_progress + self.BACKSTOP_FACTOR * self.timeout_s + 1e-3
        if self._last_clock_wall is not None and self._clock_silent_since is None:
            return min(backstop, max(now, self._last_clock_wall + self.CLOCK_SILENT_S) + 1e-3)
        return backstop

    NAME_WAIT_S = 1.0
    """A publisher's node name can be discovered after the publisher itself: wait this long for it."""

    def check_exclusive(self, now: float) -> bool:
        """Fail (and return True) when an input topic has more than one publisher: each command and
        port topic belongs to exactly one node (the built-in one, or one outside node)."""
        for topic, ot in self._in_info:
            # the count first: one call into rcl, where the endpoint infos build Python objects
            # for every publisher and its QoS (most of this check's cost, every 0.5 s per input)
            if self.node.count_publishers(topic) <= 1:
                continue
            pubs = publisher_nodes(self.node, topic)
            if len(pubs) > 1:
                if any(UNKNOWN_NODE in p for p in pubs):
                    first = self._unknown_since = self._unknown_since or now
                    if now - first < self.NAME_WAIT_S:
                        self._next_exclusive_check = now + 0.05
                        return False
                    pubs = [p if UNKNOWN_NODE not in p else "(name unknown)" for p in pubs]
                self._fail(f"{self.name}: {len(pubs)} publishers on {topic}: nodes "
                           f"{', '.join(repr(p) for p in pubs)} (exactly one expected, the {ot.unit} participant); "
                           "the run stops")
                return True
        return False

    def waiting_description(self) -> str:
        """One line saying what this participant has been waiting for."""
        n = self.next_tick
        if n >= self.n_ticks:
            return (f"{self.name}: finished all {self.n_ticks} ticks but sim_clock did not confirm the end "
                    f"on {T.CLOCK_TOPIC} within {self.timeout_s:g} s")
        wait = self.BACKSTOP_FACTOR * self.timeout_s
        if self.clock_tick < 0:
            return (f"{self.name}: no grant of tick 0 from sim_clock ({T.CLOCK_TOPIC}) within "
                    f"{self.startup_timeout_s + self.timeout_s:g} s of start-up")
        missing = [(topic, ot) for (topic, ot), buf in zip(self._in_info, self._in_buf, strict=True)
                   if n not in buf]
        if missing:
            what = ", ".join(f"{ot.unit} ({topic}: {', '.join(p for p, _o, _s in ot.ports)})"
                             + (f"; dropped tick: stamps of ticks {min(k for k in buf if k > n)} and later arrived"
                                if any(k > n for k in buf) else "")
                             for (topic, ot), buf in zip(self._in_info, self._in_buf, strict=True)
                             if n not in buf)
            return f"{self.name}: no input for tick {n} within {wait:g} s: waiting for {what}"
        silent = "" if self._clock_silent_since is None else (
            f"; no {T.CLOCK_TOPIC} at all for {time.monotonic() - self._clock_silent_since:.0f} s: "
            "sim_clock is not running")
        return (f"{self.name}: no grant for tick {n} from sim_clock ({T.CLOCK_TOPIC} at tick "
                f"{self.clock_tick}, lead {self.lead_ticks}) within {wait:g} s{silent}")

    def write_results(self) -> str | None:
        """Write ``<results_dir>/<unit>.npz``: ``t_s`` (s, length N + 1) and one array per output port.

        Row ``k`` of port array ``P`` (shape ``(N + 1, size)``) is the value stamped ``k * h``:
        row 0 = initial outputs, row ``n + 1`` = outputs of tick ``n``. Written atomically.
        """
        if self._results is None:
            return None
        path = os.path.join(self.results_dir, f"{self.name}.npz")
        t = np.arange(self.n_ticks + 1, dtype=np.int64) * self.h_ns / NS
        with self._results.arrays() as arrays, atomic_path(path) as tmp:  # file-backed: written in chunks
            np.savez(tmp, t_s=t, h_comm_s=np.float64(self.h_ns / NS), **arrays)
        self._results.remove()
        return path
