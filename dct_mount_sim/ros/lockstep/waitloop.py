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
    """

    MAX_WAIT_S = 0.1
    HOUSEKEEPING_S = 1.0
    """Wall period of the executor pass for parameter services and TimeSource (a pass costs ~1 ms)."""

    def __init__(self, nodes, agents, mode: str = "waitset", stop: StopRequest | None = None):
        if mode not in ("waitset", "executor", "events"):
            raise ValueError(f"loop: must be waitset, executor or events, got '{mode}'")
        self.nodes = list(nodes)
        self.agents = list(agents)
        self.mode = mode
        self.stop = stop or StopRequest()
        if mode == "events":
            from rclpy.experimental import EventsExecutor

            self.executor = EventsExecutor(context=self.nodes[0].context)
        else:
            from rclpy.executors import SingleThreadedExecutor

            self.executor = SingleThreadedExecutor(context=self.nodes[0].context)
        for n in self.nodes:
            self.executor.add_node(n)

    def _poll_all(self) -> float | None:
        now = time.monotonic()
        deadline = None
        for a in self.agents:
            d = a.poll(now)
            if d is not None and (deadline is None or d < deadline):
                deadline = d
        return deadline

    def _status(self):
        """None while running, else (exit code, error message or None)."""
        if self.stop.signum is not None:
            return 128 + self.stop.signum, None
        for a in self.agents:
            if a.error is not None:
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
        from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

        context = self.nodes[0].context
        pairs = [(sub, handler) for a in self.agents for sub, handler in a.subscriptions]
        with ExitStack() as stack:
            handles = []
            for sub, _h in pairs:
                stack.enter_context(sub.handle)
                handles.append(sub.handle)
            stack.enter_context(context.handle)
            by_ptr = {h.pointer: (h, sub.msg_type, sub.raw, handler)
                      for h, (sub, handler) in zip(handles, pairs, strict=True)}
            ws = _rclpy.WaitSet(len(handles), 0, 0, 0, 0, 0, context.handle)
            deadline = self._poll_all()
            next_housekeeping = time.monotonic() + self.HOUSEKEEPING_S
            while True:
                st = self._status()
                if st is not None:
                    return st
                ws.clear_entities()
                for h in handles:
                    ws.add_subscription(h)
                ws.wait(int(self._timeout(deadline) * 1e9))
                for ptr in ws.get_ready_entities("subscription"):
                    h, msg_type, raw, handler = by_ptr[ptr]
                    while True:
                        taken = h.take_message(msg_type, raw)
                        if taken is None:
                            break
                        handler(taken[0])
                deadline = self._poll_all()
                now = time.monotonic()
                if now >= next_housekeeping:
                    next_housekeeping = now + self.HOUSEKEEPING_S
                    for _ in range(3):  # parameter services, TimeSource /clock, graph events
                        self.executor.spin_once(timeout_sec=0.0)
                    deadline = self._poll_all()
