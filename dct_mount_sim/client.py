"""Client library for outside nodes: a lockstep controller base class and a passive monitor.

Both are plain rclpy underneath (one node); nothing of the node set's internals is needed on
the other side. docs/users.md shows a complete example of each. The controller waits for the
node set with ``rclpy.spin_once``, then steps on one persistent wait set over its subscriptions
and takes the messages as CDR bytes (as the node set's own participants do: an executor pass
per message would cap the run at a few hundred ticks per second).

:class:`Controller` replaces one participant of the node set (by default the shift
controller, started with ``dct-mount-sim launch SCENARIO --without shift_controller``). The
user writes :meth:`Controller.step` ``(t, inputs) -> commands``: ``inputs[port][field]`` by
the names of ``dct-mount-sim interface`` (``inputs["crank_state"]["speed"]``), commands as a
flat dict of the command fields (``{"clutch1": N, "clutch2": N, "odd": 1, "even": 2,
"throttle": 0..1}`` for the shift controller). The class does the lockstep rule of
docs/interfaces.md: it waits until sim_clock and every consumer of its topics (the recorder
included, when one runs) have matched before publishing the stamp-0 commands of
:meth:`Controller.initial`; steps tick ``n`` once it holds every input stamped ``n * H`` and
the grant allows it; publishes the commands stamped ``(n + 1) * H``; after the last stamp it
waits for the final ``/clock`` and for every subscriber to acknowledge its messages. Errors
are reported as the node set reports them (``shift_controller: no input for tick n within
20 s: waiting for driveline (/cosim/driveline/outputs: ...)``) and end :meth:`Controller.run`
with the node set's exit codes (3 lockstep, 4 the user's step raised).

:class:`Monitor` only listens: ``on_message(topic, msg, t)`` for every message of
:attr:`Monitor.topics` with ``t`` = its ``header.stamp`` in s (sim time), reliable keep-last
1000 QoS; the run's end is ``/sim/status`` status ``sim_clock`` with message ``finished`` (or
level ERROR), after which it drains (keeps taking messages until none came for
:attr:`Monitor.drain_s`) and calls :meth:`Monitor.finish`.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from .constants import NS
from .ros import cdr
from .ros import topics as T
from .ros.backend import DEFAULT_BACKEND, BackendError, get_backend, h_ns, load, n_ticks
from .ros.lockstep import EXIT_LOCKSTEP, EXIT_OK, EXIT_UNIT, domain_port_note, publisher_nodes


class ClientError(RuntimeError):
    """A lockstep failure of the outside node; the message is one line in the node set's words."""


class PortValues:
    """One input port's vector with access by field name: ``p["speed"]`` (float or array)."""

    __slots__ = ("_spec", "vector")

    def __init__(self, spec, vector: np.ndarray):
        self._spec, self.vector = spec, vector

    def __getitem__(self, field: str):
        return self._spec.get(self.vector, field)

    def fields(self) -> list[str]:
        return list(self._spec.layout())

    def __repr__(self) -> str:
        return f"PortValues({self._spec.name}: {', '.join(self.fields())})"


class Controller:
    """Base class of an outside lockstep participant; subclass and write :meth:`step`.

    Parameters
    ----------
    scenario : str
        Scenario the node set runs (name or YAML path): gives ``H`` and the number of ticks.
    overrides : sequence of str
        The launch's ``--set KEY=VALUE`` overrides (``scenario.duration_s=...``).
    unit : str
        Participant replaced (default ``shift_controller``).
    timeout_s : float
        Wall seconds without an input before failing (the node set's default is 10 s; the
        controller gives up after twice that, like a participant).
    startup_timeout_s : float
        Wall seconds to wait for the node set to appear.
    node_name : str
        ROS node name.
    """

    unit = "shift_controller"

    def __init__(self, scenario: str = "start", overrides=(), *, unit: str | None = None, timeout_s: float = 10.0,
                 startup_timeout_s: float = 60.0, node_name: str = "outside_controller", no_mount: bool = False):
        self.unit = unit or type(self).unit
        try:
            be = get_backend(DEFAULT_BACKEND)
            self.config, self.units = load(be, scenario, list(overrides), no_mount)
        except BackendError as exc:
            raise ClientError(f"{self.unit}: {exc}") from None
        if self.unit not in self.units:
            raise ClientError(f"{self.unit}: no such unit (units: {', '.join(self.units)})")
        self.h_ns = h_ns(self.config)
        self.n_ticks = n_ticks(self.config, be)
        self.dt = self.h_ns / NS
        self.timeout_s = float(timeout_s)
        self.startup_timeout_s = float(startup_timeout_s)
        self.node_name = node_name
        spec = self.units[self.unit]
        table = T.port_table(self.units)
        self._in_topics: list[T.OutputTopic] = []
        for s in spec.inputs:
            if table[s.name] not in self._in_topics:
                self._in_topics.append(table[s.name])
        self._in_index = []  # (PortSpec, index of its topic, slice in that topic's vector)
        for s in spec.inputs:
            i = self._in_topics.index(table[s.name])
            self._in_index.append((s, i, self._in_topics[i].slice(s.name)))
        self._out_topics = T.output_topics(self.unit, spec.outputs)
        # command field name -> (topic index, index in the vector)
        self._fields = {}
        for i, ot in enumerate(self._out_topics):
            for port, field, off, size, _u in ot.fields():
                if size != 1:
                    raise ClientError(f"{self.unit}: output port {port} has a {size}-value field '{field}'")
                if field in self._fields:
                    raise ClientError(f"{self.unit}: command field '{field}' is not unique")
                self._fields[field] = (i, off)
        consumers = {}
        for ot in self._out_topics:
            carried = {p for p, _o, _s in ot.ports}
            consumers[ot.topic] = sum(1 for u, un in self.units.items() if u != self.unit
                                      and any(s.name in carried for s in un.inputs))
        first = self._out_topics[0].topic
        consumers[first] += 1  # sim_clock follows an outside participant on its first output topic
        self._consumers = consumers
        self.error: str | None = None
        self.exit_code = EXIT_OK

    # user hooks ----------------------------------------------------------------------------
    def initial(self) -> dict:
        """Commands stamped 0 (before any tick), as for :meth:`step`."""
        raise NotImplementedError

    def step(self, t: float, inputs: dict) -> dict:
        """Commands of tick ``n`` (``t = n * H`` s) from ``inputs[port][field]``; applied from ``t + H``."""
        raise NotImplementedError

    def on_end(self) -> None:
        """Called once after the last stamp was acknowledged (clean end only)."""

    # lockstep ------------------------------------------------------------------------------
    def _vectors(self, commands: dict) -> list[np.ndarray]:
        if not isinstance(commands, dict):
            raise TypeError(f"step must return a dict of command fields, got {type(commands).__name__}")
        unknown = set(commands) - set(self._fields)
        missing = set(self._fields) - set(commands)
        if unknown or missing:
            raise KeyError(f"commands: {'unknown ' + ', '.join(sorted(unknown)) if unknown else ''}"
                           f"{'; ' if unknown and missing else ''}"
                           f"{'missing ' + ', '.join(sorted(missing)) if missing else ''}"
                           f" (fields: {', '.join(self._fields)})")
        vecs = [np.zeros(ot.size) for ot in self._out_topics]
        for name, value in commands.items():
            i, off = self._fields[name]
            vecs[i][off] = float(value)
        return vecs

    def _fail(self, text: str, code: int = EXIT_LOCKSTEP) -> None:
        if self.error is None:
            self.error, self.exit_code = text, code

    def run(self, args=None) -> int:
        """Take part in one run; returns the exit code (0 done, 3 lockstep failure, 4 step raised).

        Initialises rclpy when needed (``args`` as for ``rclpy.init``) and prints the error line to
        stderr."""
        import rclpy
        from rclpy.duration import Duration
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import JointState

        from .ros.lockstep.waitloop import TakeLoop

        own_init = not rclpy.ok()
        if own_init:
            rclpy.init(args=args)
        node = rclpy.create_node(self.node_name)
        try:
            qos = T.port_qos()
            bufs = [dict() for _ in self._in_topics]
            nxt = [0] * len(self._in_topics)
            clock = [-1]

            def on_input(i, ot):
                codec = cdr.PortCodec(ot.names, ot.field, ot.size)

                def cb(data: bytes):
                    try:
                        ns, v, _wrong_frame = codec.decode_port(data)
                    except cdr.MALFORMED as exc:
                        self._fail(f"{self.unit}: malformed JointState on {ot.topic} (from {ot.unit}): {exc}")
                        return
                    k, rem = divmod(ns, self.h_ns)
                    if rem:
                        self._fail(f"{self.unit}: message on {ot.topic} (from {ot.unit}) has stamp not a multiple "
                                   f"of h_comm_s = {self.h_ns} ns")
                    elif k > nxt[i]:
                        self._fail(f"{self.unit}: dropped tick on {ot.topic} (from {ot.unit}): got stamp of tick "
                                   f"{k}, expected {nxt[i]}")
                    elif k == nxt[i]:
                        if v.shape != (ot.size,):
                            self._fail(f"{self.unit}: message on {ot.topic} (from {ot.unit}) has {v.size} values "
                                       f"in '{ot.field}', expected {ot.size}")
                        bufs[i][k] = v
                        nxt[i] = k + 1
                return cb

            subs = []
            for i, ot in enumerate(self._in_topics):
                cb = on_input(i, ot)
                subs.append((node.create_subscription(JointState, ot.topic, cb, qos, raw=True), cb))

            def on_clock(data: bytes):
                clock[0] = max(clock[0], cdr.decode_stamp(data) // self.h_ns)

            subs.append((node.create_subscription(Clock, T.CLOCK_TOPIC, on_clock, T.clock_grant_qos(), raw=True),
                         on_clock))
            status_error = [None]
            from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus

            def on_status(msg):
                for st in msg.status:
                    lvl = st.level if isinstance(st.level, int) else int.from_bytes(st.level, "little")
                    if st.name == "sim_clock" and lvl == DiagnosticStatus.ERROR:
                        status_error[0] = st.message

            subs.append((node.create_subscription(DiagnosticArray, T.STATUS_TOPIC, on_status, T.status_qos()),
                         on_status))
            pubs = [node.create_publisher(JointState, ot.topic, qos) for ot in self._out_topics]
            codecs = [cdr.PortCodec(ot.names, ot.field, ot.size) for ot in self._out_topics]

            def publish(k, vecs):
                ns = k * self.h_ns
                for pub, codec, v in zip(pubs, codecs, vecs, strict=True):
                    pub.publish(codec.encode_vector(ns, v))

            # 1. wait until sim_clock and every consumer (recorder included) have matched
            t0 = time.monotonic()
            while rclpy.ok():
                rclpy.spin_once(node, timeout_sec=0.02)
                recorder = "recorder" in node.get_node_names()
                ready = node.count_publishers(T.CLOCK_TOPIC) >= 1 and all(
                    pub.get_subscription_count() >= self._consumers[ot.topic] + (1 if recorder else 0)
                    for ot, pub in zip(self._out_topics, pubs, strict=True))
                others = {ot.topic: [p for p in publisher_nodes(node, ot.topic) if p != self.node_name]
                          for ot in self._out_topics}
                taken = {t: p for t, p in others.items() if p}
                if taken:
                    t, p = next(iter(taken.items()))
                    self._fail(f"{self.unit}: {t} is already published by node {', '.join(repr(x) for x in p)}: "
                               f"the node set must be launched with --without {self.unit}")
                    break
                if ready:
                    break
                if time.monotonic() - t0 > self.startup_timeout_s:
                    note = domain_port_note(node.context.get_domain_id())
                    self._fail(f"{self.unit}: the node set did not appear within {self.startup_timeout_s:g} s "
                               f"(no sim_clock or no subscriber on {', '.join(ot.topic for ot in self._out_topics)};"
                               f" same ROS_DOMAIN_ID?" + (f" {note}" if note else "") + ")")
                    break
            # 2. stamp 0, then one step per tick
            n = 0
            if self.error is None:
                try:
                    publish(0, self._vectors(self.initial()))
                except Exception as exc:  # noqa: BLE001 - the user's code: report it in one line
                    self._fail(f"{self.unit}: initial() failed: {type(exc).__name__}: {exc}", EXIT_UNIT)
            last = time.monotonic()
            lead = T.DEFAULT_LEAD_TICKS
            take = TakeLoop(node.context, subs)
            next_housekeeping = last + 1.0
            try:
                while self.error is None and rclpy.ok():
                    if status_error[0]:
                        self._fail(f"{self.unit}: the node set failed: {status_error[0]}")
                        break
                    stepped = False
                    while n < self.n_ticks and clock[0] >= 0 and n < clock[0] + lead and all(n in b for b in bufs):
                        vecs = [b.pop(n) for b in bufs]
                        inputs = {s.name: PortValues(s, vecs[i][sl]) for s, i, sl in self._in_index}
                        try:
                            vec = self._vectors(self.step(n * self.dt, inputs))
                        except Exception as exc:  # noqa: BLE001 - the user's code: report it in one line
                            self._fail(f"{self.unit}: step failed at tick {n} (t = {n * self.dt:g} s): "
                                       f"{type(exc).__name__}: {' '.join(str(exc).split())}", EXIT_UNIT)
                            break
                        publish(n + 1, vec)
                        n += 1
                        stepped = True
                    now = time.monotonic()
                    if stepped:
                        last = now
                    if n >= self.n_ticks and clock[0] >= self.n_ticks:
                        break  # everyone has consumed the last stamp
                    if now - last > 2 * self.timeout_s:
                        if n >= self.n_ticks:
                            self._fail(f"{self.unit}: finished all {self.n_ticks} ticks but sim_clock did not confirm "
                                       f"the end on {T.CLOCK_TOPIC} within {2 * self.timeout_s:g} s")
                        else:
                            waiting = [f"{ot.unit} ({ot.topic}: {', '.join(p for p, _o, _s in ot.ports)})"
                                       for ot, b in zip(self._in_topics, bufs, strict=True) if n not in b]
                            what = ", ".join(waiting) if waiting else f"the grant ({T.CLOCK_TOPIC})"
                            self._fail(f"{self.unit}: no input for tick {n} within {2 * self.timeout_s:g} s: "
                                       f"waiting for {what}")
                        break
                    take.wait(0.05 if not stepped else 0.0)
                    if now >= next_housekeeping:  # graph events, parameter services
                        next_housekeeping = now + 1.0
                        rclpy.spin_once(node, timeout_sec=0.0)
            finally:
                take.close()
            if self.error is None:
                # 3. drain: every subscriber (the recorder) acknowledges every command
                for pub in pubs:
                    pub.wait_for_all_acked(Duration(seconds=4.0))
                self.on_end()
        except KeyboardInterrupt:
            self._fail(f"{self.unit}: interrupted", 130)
        finally:
            node.destroy_node()
            if own_init:
                rclpy.try_shutdown()
        if self.error:
            print(f"error: {self.error}", file=sys.stderr, flush=True)
        return self.exit_code


class StampGaps:
    """Messages missing from one topic's stamps. The topic's period is its most frequent step
    between successive stamps; a step of ``m`` periods misses ``m - 1`` messages. Shorter steps
    (a last message off the period, e.g. at the end of a run with ``human_period_ticks``), steps
    back (a looped replay) and repeats miss none."""

    def __init__(self):
        self.count = 0
        self._prev: int | None = None
        self._steps: dict[int, int] = {}  # step [ns] -> how often

    def add(self, ns: int) -> None:
        self.count += 1
        if self._prev is not None and ns > self._prev:
            step = ns - self._prev
            self._steps[step] = self._steps.get(step, 0) + 1
        self._prev = ns

    @property
    def period_ns(self) -> int:
        return max(self._steps, key=lambda st: (self._steps[st], -st)) if self._steps else 0

    @property
    def missing(self) -> int:
        period = self.period_ns
        return sum(n * max(0, round(st / period) - 1) for st, n in self._steps.items()) if period else 0


class Monitor:
    """Base class of a passive listener; set :attr:`topics` and write :meth:`on_message`.

    ``topics`` maps topic name -> message class (``{"/vehicle/jerk": Vector3Stamped}``).
    :meth:`run` spins until the run's end (``/sim/status`` ``sim_clock`` ``finished`` or an
    ERROR), ``duration_s`` of sim time, or ``timeout_s`` wall seconds without any message; it then
    drains and calls :meth:`finish`. A listener that fell behind loses messages (its queue keeps
    the last 1000): :attr:`missing` counts them per topic from the gaps in the stamps
    (:class:`StampGaps`), and :meth:`run` then ends with 3, :attr:`end_reason` naming the topic.
    """

    topics: dict = {}
    drain_s = 0.5
    """After the end signal, keep taking messages until none came for this many wall seconds."""

    def __init__(self, node_name: str = "monitor", duration_s: float | None = None, timeout_s: float = 60.0):
        self.node_name = node_name
        self.duration_s = duration_s
        self.timeout_s = float(timeout_s)
        self.end_reason: str | None = None
        self.t_last = 0.0
        self.gaps: dict[str, StampGaps] = {}

    @property
    def missing(self) -> dict[str, int]:
        """Messages missing per topic (topics without a gap left out)."""
        return {t: g.missing for t, g in self.gaps.items() if g.missing}

    def on_message(self, topic: str, msg, t: float) -> None:
        """One message; ``t`` = ``header.stamp`` in s (sim time)."""
        raise NotImplementedError

    def on_status(self, status) -> None:
        """Every ``/sim/status`` ``DiagnosticStatus`` (optional)."""

    def finish(self) -> None:
        """Called once at the end, after the drain."""

    def run(self, args=None) -> int:
        """Listen until the end; returns 0 (finished or duration reached), 3 (node set error, timeout
        or lost messages), 130 (Ctrl-C)."""
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

        own_init = not rclpy.ok()
        if own_init:
            rclpy.init(args=args)
        node = rclpy.create_node(self.node_name)
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=T.HUMAN_QOS_DEPTH,
                         reliability=ReliabilityPolicy.RELIABLE)
        last_msg = [time.monotonic()]
        code = [EXIT_OK]

        def on_topic(topic):
            gaps = self.gaps.setdefault(topic, StampGaps())

            def cb(msg):
                last_msg[0] = time.monotonic()
                s = msg.header.stamp
                gaps.add(s.sec * NS + s.nanosec)
                t = s.sec + s.nanosec * 1e-9
                self.t_last = max(self.t_last, t)
                self.on_message(topic, msg, t)
                if self.duration_s is not None and t >= self.duration_s and self.end_reason is None:
                    self.end_reason = f"duration {self.duration_s:g} s reached"
            return cb

        def on_sim_status(msg):
            last_msg[0] = time.monotonic()
            for st in msg.status:
                self.on_status(st)
                lvl = st.level if isinstance(st.level, int) else int.from_bytes(st.level, "little")
                if st.name == "sim_clock" and self.end_reason is None:
                    if lvl == DiagnosticStatus.ERROR:
                        self.end_reason, code[0] = f"node set error: {st.message}", EXIT_LOCKSTEP
                    elif st.message == "finished":
                        self.end_reason = "finished"

        for topic, cls in self.topics.items():
            node.create_subscription(cls, topic, on_topic(topic), qos)
        node.create_subscription(DiagnosticArray, T.STATUS_TOPIC, on_sim_status, T.status_qos())
        try:
            while rclpy.ok() and self.end_reason is None:
                rclpy.spin_once(node, timeout_sec=0.1)
                if time.monotonic() - last_msg[0] > self.timeout_s:
                    self.end_reason, code[0] = f"no message for {self.timeout_s:g} s", EXIT_LOCKSTEP
            # drain: what was published before the end signal may still be queued
            last_msg[0] = time.monotonic()
            while rclpy.ok() and time.monotonic() - last_msg[0] < self.drain_s:
                rclpy.spin_once(node, timeout_sec=0.05)
            lost = self.missing
            if lost and code[0] == EXIT_OK:  # a result from part of the messages may be wrong
                topic, n = max(lost.items(), key=lambda kv: kv[1])
                g = self.gaps[topic]
                self.end_reason, code[0] = (
                    f"lost {n} of {g.count + n} messages on {topic} (stamps every {g.period_ns / 1e6:g} ms): "
                    "the listener fell behind; replay slower (--rate) or do less per message"), EXIT_LOCKSTEP
            self.finish()
        except KeyboardInterrupt:
            self.end_reason, code[0] = "interrupted", 130
            self.finish()
        finally:
            node.destroy_node()
            if own_init:
                rclpy.try_shutdown()
        return code[0]
