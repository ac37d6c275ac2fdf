"""The loop of a lockstep process: one persistent rcl wait set over every agent's subscriptions.

The ``waitset`` mode uses rclpy's implementation module (``rclpy.impl.implementation_singleton``:
``WaitSet``, the handles' ``take_message``) directly instead of an executor; the ``executor``
and ``events`` modes are the public-API equivalents, kept for comparison.
"""

from __future__ import annotations

import time
from contextlib import ExitStack

from .errors import EXIT_OK
from .stop import StopRequest


class LockstepLoop:
    """Run agents (participants and clocks) of one process until all finish or one fails.

    Parameters
    ----------
    nodes : list of rclpy.node.Node
        Nodes of this process (spun by an executor for housekeeping).
    agents : list
        :class:`Participant` / :class:`SimClock` objects; each has ``subscriptions``,
        ``poll(now)``, ``finished``, ``error`` and ``exit_code``.
    mode : str
        ``"waitset"`` (default: one persistent rcl wait set, messages taken directly),
        ``"executor"`` (SingleThreadedExecutor.spin_once) or ``"events"``
        (rclpy.experimental.EventsExecutor.spin_once) — the latter two for comparison.
    stop : StopRequest
        Signal flag.
    bus : :class:`~.intra.LocalBus` or None
        The intra-process path of these agents: closed when the loop starts (unmatched
        registrations get their DDS subscriptions); after a pass that delivered a message
        through it, the agents are polled again at once (no wait set wake-up announces it).
    """

    MAX_WAIT_S = 0.1
    HOUSEKEEPING_S = 1.0
    """Wall period of the executor pass for parameter services and TimeSource (a pass costs ~1 ms)."""

    def __init__(self, nodes, agents, mode: str = "waitset", stop: StopRequest | None = None, bus=None):
        if mode not in ("waitset", "executor", "events"):
            raise ValueError(f"loop: must be waitset, executor or events, got '{mode}'")
        self.nodes = list(nodes)
        self.agents = list(agents)
        self.mode = mode
        self.stop = stop or StopRequest()
        self.bus = bus
        if bus is not None and not bus.closed:
            bus.close()
        if mode == "events":
            from rclpy.experimental import EventsExecutor

            self.executor = EventsExecutor(context=self.nodes[0].context)
        else:
            from rclpy.executors import SingleThreadedExecutor

            self.executor = SingleThreadedExecutor(context=self.nodes[0].context)
        for n in self.nodes:
            self.executor.add_node(n)

    TAKE_WHILE_BUSY_S = 1e-3
    """While the bus keeps the agents busy, messages that arrived by DDS (the grant, sim_clock's
    progress reports, an outside node's inputs) are taken at least this often (wall s): without it
    they waited until the local work ran out, and sim_clock saw the progress of its own process
    only then (the first /clock deadlines of a paced run overran)."""

    def _poll_all(self, take=None) -> float | None:
        bus = self.bus
        last_take = time.monotonic()
        while True:
            if bus is not None:
                bus.pending = bus.warmed_up = False
            deadline = None
            for a in self.agents:  # each its own now: an agent before it may have taken long (a warm-up)
                d = a.poll(time.monotonic())
                if d is not None and (deadline is None or d < deadline):
                    deadline = d
            if (bus is None or not bus.pending or self.stop.signum is not None
                    or any(a.error is not None for a in self.agents)):
                return deadline
            if take is not None:
                now = time.monotonic()
                if now - last_take >= self.TAKE_WHILE_BUSY_S:
                    take.wait(0.0)
                    last_take = now

    def _status(self):
        """None while running, else (exit code, error message or None)."""
        if self.stop.signum is not None:
            return 128 + self.stop.signum, None
        failed = [a for a in self.agents if a.error is not None]
        if failed:  # the clock's diagnosis first: it sees every participant
            a = min(failed, key=lambda a: getattr(a, "ERROR_RANK", 1))
            return a.exit_code, a.error
        if all(a.finished for a in self.agents):
            return EXIT_OK, None
        return None

    def run(self) -> tuple[int, str | None]:
        """Loop; returns ``(exit code, error message or None)``."""
        self.stop.deferred = True
        if self.mode == "waitset":
            return self._run_waitset()
        return self._run_executor()

    def _timeout(self, deadline) -> float:
        if deadline is None:
            return self.MAX_WAIT_S
        return min(self.MAX_WAIT_S, max(0.0, deadline - time.monotonic()))

    def _run_executor(self):
        deadline = self._poll_all()
        while True:
            st = self._status()
            if st is not None:
                return st
            self.executor.spin_once(timeout_sec=self._timeout(deadline))
            deadline = self._poll_all()

    def _run_waitset(self):
        pairs = [pair for a in self.agents for pair in a.subscriptions]
        with TakeLoop(self.nodes[0].context, pairs) as take:
            deadline = self._poll_all(take)
            next_housekeeping = time.monotonic() + self.HOUSEKEEPING_S
            while True:
                st = self._status()
                if st is not None:
                    return st
                take.wait(self._timeout(deadline))
                deadline = self._poll_all(take)
                now = time.monotonic()
                if now >= next_housekeeping:
                    next_housekeeping = now + self.HOUSEKEEPING_S
                    for _ in range(3):  # parameter services, TimeSource /clock, graph events
                        self.executor.spin_once(timeout_sec=0.0)
                    deadline = self._poll_all(take)


class TakeLoop:
    """One persistent rcl wait set over ``(subscription, handler)`` pairs: the ``waitset`` mode
    of :class:`LockstepLoop` and the client library's controller. :meth:`wait` blocks until a
    message is ready (or ``timeout_s``), then takes every ready message and calls its handler
    with it (CDR bytes for a raw subscription, else the message). A context manager: the
    handles are held while open."""

    def __init__(self, context, pairs):
        from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

        self._stack = ExitStack()
        self._handles = []
        self._by_ptr = {}
        try:
            for sub, handler in pairs:
                self._stack.enter_context(sub.handle)
                self._handles.append(sub.handle)
                self._by_ptr[sub.handle.pointer] = (sub.handle, sub.msg_type, sub.raw, handler)
            self._stack.enter_context(context.handle)
        except BaseException:  # the handles held so far are released
            self._stack.close()
            raise
        self._ws = _rclpy.WaitSet(len(self._handles), 0, 0, 0, 0, 0, context.handle)

    def wait(self, timeout_s: float) -> int:
        """Wait at most ``timeout_s``; returns the number of messages taken."""
        ws = self._ws
        ws.clear_entities()
        for h in self._handles:
            ws.add_subscription(h)
        ws.wait(int(max(0.0, timeout_s) * 1e9))
        n = 0
        for ptr in ws.get_ready_entities("subscription"):
            h, msg_type, raw, handler = self._by_ptr[ptr]
            while True:
                taken = h.take_message(msg_type, raw)
                if taken is None:
                    break
                handler(taken[0])
                n += 1
        return n

    def close(self) -> None:
        self._stack.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
