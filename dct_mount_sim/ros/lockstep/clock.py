"""sim_clock's agent: follows every participant's progress, grants ticks on ``/clock``, detects stalls."""

from __future__ import annotations

import math
import os
import sys
import time

from ...atomic import write_text_atomic
from ...constants import NS
from ...cosim import topology
from .. import cdr
from .. import topics as T
from .agent import Agent
from .errors import DomainConflict, LockstepError
from .graph import EXCLUSIVE_CHECK_S, GATE_DELAY_S, domain_port_note, publisher_nodes, settle_discovery
from .messages import clock_type
from .startup import DEFAULT_STARTUP_TIMEOUT_S
from .status import ClockReport


def progress_topic_of(units: dict, unit_name: str) -> T.OutputTopic:
    """The output topic sim_clock follows for an *external* participant: its first one."""
    ots = T.output_topics(unit_name, units[unit_name].outputs)
    if not ots:
        raise LockstepError(f"{unit_name}: has no output topic for the clock to follow")
    return ots[0]


class SimClock(Agent, ClockReport):
    """The clock agent: publishes ``/clock`` and ``/sim/status``; detects stalls.

    Parameters
    ----------
    node : rclpy.node.Node
    config : object
        Configuration (tick length, number of ticks).
    units : dict[str, Unit]
        Topology: one participant per unit (external ones included).
    n_ticks : int
        Ticks of the run.
    rtf : float
        Target real-time factor (sim s per wall s); 0 = free-running.
    lead_ticks : int
        Grant lead the participants use (only reported here, and used to tell "waits for the
        grant" in the status).
    clock_period_ticks : int
        Publish ``/clock`` every this many ticks (and at the end).
    timeout_s : float
        Error when no participant progresses (or a participant never shows up) for this long.
    status_period_s : float
        Wall period of ``/sim/status``.
    wait_for_subscribers : list of str
        Topics that must have a subscriber (e.g. the recorder's) before tick 0 is granted.
    start_delay_s : float
        Extra wall seconds between "everyone is there" and the grant of tick 0 (lets late
        subscriptions finish matching).
    followers : list of str
        Names on ``/sim/progress`` that are not units but must keep up (the recorder driver):
        they count in the minimum tick, so the run never gets more than ``lead_ticks``
        ahead of them.
    linger_s : float
        Keep re-publishing the final ``/clock`` this long after the end (wall s).
    startup_timeout_s : float
        Error when not every participant (and subscriber) is there this long after creation.
    domain_gate, gate_delay_s : str, float
        File to create once no other node set was found on the domain, by a check at least
        ``gate_delay_s`` wall s after the creation (default ``lockstep.GATE_DELAY_S``, 1.5 s).
    """

    ERROR_RANK = 0
    OVERRUN_TICKS_KEPT = 10
    HEARTBEAT_S = 0.1
    SUSPEND_GAP_S = 2.0
    """A gap between two polls longer than this (wall s) = sim_clock itself was not running."""

    def __init__(self, node, config, units: dict, n_ticks: int, rtf: float = 0.0,
                 lead_ticks: int = T.DEFAULT_LEAD_TICKS, clock_period_ticks: int = T.DEFAULT_CLOCK_PERIOD_TICKS,
                 timeout_s: float = 10.0, status_period_s: float = 0.5,
                 wait_for_subscribers=(), linger_s: float = 0.5, topic_names: dict | None = None,
                 summary_file: str = "", external=(), start_delay_s: float = 0.0, followers=(),
                 startup_timeout_s: float = DEFAULT_STARTUP_TIMEOUT_S, domain_gate: str = "",
                 gate_delay_s: float | None = None, follower_slack_ticks: int = 0):
        from diagnostic_msgs.msg import DiagnosticArray
        from sensor_msgs.msg import JointState

        super().__init__(node, config, units, n_ticks, timeout_s, startup_timeout_s, lead_ticks)
        self.rtf = float(rtf)
        self.period = int(clock_period_ticks)
        self.status_period_s = float(status_period_s)
        self.wait_for_subscribers = list(wait_for_subscribers)
        self.linger_s = float(linger_s)
        self.summary_file = summary_file
        self.start_delay_s = float(start_delay_s)
        self._ready_since: float | None = None
        topic_names = dict(topic_names or {})
        self.names = list(units)
        owner = topology.producers(units)
        self.producers_of = {u: sorted({owner[s.name] for s in units[u].inputs}) for u in units}
        self.ticks = {u: -1 for u in units}
        self.followers = [f for f in followers if f not in units]
        for f in self.followers:  # e.g. the recorder: paces the run, steps no unit
            self.ticks[f] = -1
            self.producers_of[f] = []
        self.progress_topic = {f: T.PROGRESS_TOPIC for f in self.followers}
        self.follower_slack_ticks = int(follower_slack_ticks)
        self.external = [u for u in external if u in units]
        bad = [u for u in external if u not in units]
        if bad:
            raise LockstepError(f"sim_clock: external participant '{bad[0]}' is not a unit of the topology")
        for u in units:
            if u in self.external:
                # an external node need not know the heartbeat: follow its first output port
                ot = progress_topic_of(units, u)
                topic = topic_names.get(ot.key, ot.topic)
                handler = self._make_handler(u)
                sub = node.create_subscription(JointState, topic, handler, T.port_qos(), raw=True)
                self.subscriptions.append((sub, handler))
            else:
                topic = T.PROGRESS_TOPIC
            self.progress_topic[u] = topic
        sub = node.create_subscription(JointState, T.PROGRESS_TOPIC, self._on_progress, T.progress_qos(),
                                       raw=True)
        self.subscriptions.append((sub, self._on_progress))
        self._refuse_if_other_node_set(own=0)
        self._clock_pub = node.create_publisher(clock_type(), T.CLOCK_TOPIC, T.clock_pub_qos())
        self._status_pub = node.create_publisher(DiagnosticArray, T.STATUS_TOPIC, T.status_qos())
        self.domain_gate = domain_gate
        """File created once no other node set was found on the domain, by a check at least
        ``gate_delay_s`` (default ``lockstep.GATE_DELAY_S``) after this node's creation; the participants
        of this node set create their publishers only after it exists (``Participant(domain_gate=)``)."""
        self.gate_delay_s = GATE_DELAY_S if gate_delay_s is None else float(gate_delay_s)
        self._gate_open = not domain_gate
        self.t_created = time.monotonic()
        self.t0: float | None = None
        self.t_end: float | None = None
        self.published_tick = -1
        self._last_pub_wall = 0.0
        self._last_status = 0.0
        self._last_min = -1
        self._last_change = self.t_created
        self._last_poll: float | None = None
        self.suspended_s = 0.0
        """Wall seconds sim_clock itself did not run (see :meth:`_suspended`)."""
        self.overruns = 0
        self.overrun_ticks: list[int] = []
        """The ticks of the first :attr:`OVERRUN_TICKS_KEPT` overrun deadlines (where they happen)."""
        self._overrun_checked = 0
        self._next_domain_check = 0.0
        self.lateness_s: list[float] = []
        """With ``rtf > 0``: per ``/clock`` publication after tick 0, wall seconds between its
        deadline (``t0 + k h / rtf``) and the moment it was published."""

    def _make_handler(self, u: str):
        h = self.h_ns
        ticks = self.ticks

        def handler(data: bytes):
            k = cdr.decode_stamp(data) // h
            if k > ticks[u]:
                ticks[u] = k

        return handler

    def _on_progress(self, data: bytes) -> None:
        try:
            ns, names, _p, _v, _e = cdr.decode_joint_state(data)
        except (ValueError, IndexError, UnicodeDecodeError):
            return
        k = ns // self.h_ns
        for u in names:
            if u in self.ticks and k > self.ticks[u]:
                self.ticks[u] = k

    # --------------------------------------------------------------------------------------------
    def completed(self) -> int:
        """Tick count all participants have reached (-1 until everyone published initial outputs)."""
        return min(self.ticks.values())

    def grantable(self) -> int:
        """The tick ``/clock`` may reach once the run started: what every participant has completed,
        and no more than ``follower_slack_ticks`` beyond each follower (the recorder), so that a
        follower's short pause does not hold the clock back; the end (``/clock = N``) still waits
        for every follower (:meth:`completed`)."""
        if not self.follower_slack_ticks or not self.followers:
            return self.completed()
        followers = min(self.ticks[f] for f in self.followers)
        units = min(k for u, k in self.ticks.items() if u not in self.followers)
        done = min(units, followers + self.follower_slack_ticks)
        return min(done, self.n_ticks - 1) if followers < self.n_ticks else done

    def _publish_clock(self, k: int, now: float) -> None:
        self._clock_pub.publish(cdr.encode_clock(k * self.h_ns))
        if self.rtf > 0.0 and self.t0 is not None and k > max(self.published_tick, 0):
            self.lateness_s.append(time.monotonic() - (self.t0 + k * self.h_ns / NS / self.rtf))
        self.published_tick = k
        self._last_pub_wall = now

    def _refuse_if_other_node_set(self, own: int) -> None:
        """Raise :class:`DomainConflict` when another sim_clock's ``/clock`` or ``/sim/status`` is on
        the domain (``own`` = publishers of this node already counted: 0 before creating them)."""
        if own == 0:
            settle_discovery(self.node)
        for topic in (T.CLOCK_TOPIC, T.STATUS_TOPIC):
            pubs = publisher_nodes(self.node, topic)
            others = pubs if topic == T.CLOCK_TOPIC else [p for p in pubs if p.endswith("sim_clock")]
            if len(others) > own:
                raise DomainConflict(
                    f"sim_clock: another node set is on ROS_DOMAIN_ID {os.environ.get('ROS_DOMAIN_ID', '0')}: "
                    f"{topic} is published by node {', '.join(repr(p) for p in others)}; refusing to start "
                    "(use another --domain-id)")

    def _why_missing(self, u: str) -> str:
        """Why participant ``u`` has not published its first output: for an outside participant,
        whether any publisher of its topic was discovered at all (discovery or domain) or one was
        seen but sent nothing (its stamp 0 missing)."""
        topic = self.progress_topic[u]
        if u not in self.external:
            return f"no message on {topic}"
        try:
            pubs = publisher_nodes(self.node, topic)
        except Exception:  # noqa: BLE001 - a diagnostic only
            return f"no message on {topic}"
        if not pubs:
            note = domain_port_note(self.node.context.get_domain_id())
            return (f"no message on {topic}, and no publisher of it discovered: same ROS_DOMAIN_ID and "
                    "discovery range?" + (f" ({note})" if note else ""))
        return (f"no message on {topic} although node {', '.join(repr(p) for p in pubs)} publishes it: "
                "its first message must be stamped 0, reliable and transient-local")

    def _subscribers_ready(self) -> list[str]:
        return [t for t in self.wait_for_subscribers if self.node.count_subscribers(t) < 1]

    def _suspended(self, now: float) -> None:
        """sim_clock polls at least every HEARTBEAT_S; a longer gap means this process itself did
        not run (SIGSTOP, starved): that wall time is not the participants' stall and not part
        of the pace. Shift the stall clock (and the rtf schedule) by it, say so, go on."""
        gap = now - self._last_poll if self._last_poll is not None else 0.0
        self._last_poll = now
        if gap <= self.SUSPEND_GAP_S:
            return
        self._last_change += gap
        if self.t0 is not None:
            self.t0 += gap
        self.suspended_s += gap
        print(f"sim_clock: warning: did not run for {gap:.1f} s (process stopped or starved); "
              f"resuming at tick {max(self.completed(), 0)}", file=sys.stderr, flush=True)

    local = ()
    """The participants of this process: their progress is read directly (what their
    ``/sim/progress`` reports, without waiting for the loop to take the message)."""

    def poll(self, now: float) -> float | None:
        if self.finished or self.error is not None:
            return None
        self._suspended(now)
        for p in self.local:
            if p.started and p.next_tick > self.ticks[p.name]:
                self.ticks[p.name] = p.next_tick
        done = self.completed()
        if done != self._last_min:
            self._last_min, self._last_change = done, now
        deadlines = []
        if self.t0 is None:
            if now >= self._next_domain_check:
                self._next_domain_check = now + EXCLUSIVE_CHECK_S
                try:
                    self._refuse_if_other_node_set(own=1)
                except DomainConflict as exc:
                    self._fail(str(exc))
                    return None
                if not self._gate_open and now - self.t_created >= self.gate_delay_s:
                    write_text_atomic(self.domain_gate, f"{os.getpid()}\n")
                    self._gate_open = True
            ready = done >= 0 and not self._subscribers_ready()
            if ready and self._ready_since is None:
                self._ready_since = now
            if ready and now - self._ready_since >= self.start_delay_s:
                self.t0 = now
                self._last_change = now
                self._publish_clock(0, now)
            elif now - self.t_created > self.startup_timeout_s:
                missing = [u for u, k in self.ticks.items() if k < 0]
                if missing:
                    what = ", ".join(f"{u} ({self._why_missing(u)})" for u in missing)
                    self._fail(f"sim_clock: participant(s) not ready within the start-up timeout "
                               f"({self.startup_timeout_s:g} s): {what}")
                else:
                    self._fail(f"sim_clock: no subscriber on {', '.join(self._subscribers_ready())} "
                               f"within the start-up timeout ({self.startup_timeout_s:g} s)")
                return None
            else:
                deadlines.append(now + 0.05)
        if self.t0 is not None and self.t_end is None:
            done = target = self.grantable()
            if self.rtf > 0.0:
                paced = int(math.floor((now - self.t0) * self.rtf * NS / self.h_ns + 1e-9))
                # overrun: a publication deadline passed before the participants got there
                nxt = self._overrun_checked + self.period
                while nxt <= min(paced, self.n_ticks):
                    if done < nxt:
                        self.overruns += 1
                        if len(self.overrun_ticks) < self.OVERRUN_TICKS_KEPT:
                            self.overrun_ticks.append(nxt)
                    self._overrun_checked = nxt
                    nxt += self.period
                target = min(done, paced)
                nxt_pub = min(self.published_tick + self.period, self.n_ticks)
                if paced < nxt_pub:  # wake when the wall schedule allows the next publication
                    deadlines.append(self.t0 + nxt_pub * self.h_ns / NS / self.rtf)
                # (when behind schedule, progress messages wake the loop: no busy wait)
            if target >= self.n_ticks:
                self._publish_clock(self.n_ticks, now)
                self.t_end = now
                self._publish_status(now, final=True)
            elif target >= self.published_tick + self.period:
                self._publish_clock(target - target % self.period if self.period > 1 else target, now)
            elif now - self._last_pub_wall > self.HEARTBEAT_S:
                self._publish_clock(self.published_tick, now)
            if self.t_end is None and now - self._last_change > self.timeout_s:
                self._fail(self.stall_description())
                self._publish_status(now)
                return None
            if self.t_end is None:
                deadlines.append(self._last_change + self.timeout_s + 1e-3)
        if self.t_end is not None:
            if now - self.t_end > self.linger_s:
                self.finished = True
                self.write_summary(now)
                return None
            if now - self._last_pub_wall > self.HEARTBEAT_S:
                self._publish_clock(self.n_ticks, now)
            deadlines.append(now + self.HEARTBEAT_S)
        if now - self._last_status >= self.status_period_s:
            self._publish_status(now)
        deadlines.append(self._last_status + self.status_period_s)
        deadlines.append(self._last_pub_wall + self.HEARTBEAT_S)
        return min(deadlines)

    def _failed(self) -> None:
        self.write_summary(time.monotonic())
