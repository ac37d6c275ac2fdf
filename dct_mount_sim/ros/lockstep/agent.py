"""What :class:`~dct_mount_sim.ros.lockstep.waitloop.LockstepLoop` drives: an agent of a lockstep process."""

from __future__ import annotations

from ..backend import check_topology, h_ns
from .errors import EXIT_LOCKSTEP, EXIT_OK


class Agent:
    """Base of :class:`~.participant.Participant` and :class:`~.clock.SimClock`.

    An agent has ``subscriptions`` (``(subscription, handler)`` pairs the loop's wait set takes
    messages for), ``poll(now) -> next wall deadline or None``, and ``finished``, ``error``,
    ``exit_code``; the first :meth:`_fail` sets the last two, the loop then stops.
    """

    def __init__(self, node, config, units: dict, n_ticks: int, timeout_s: float, startup_timeout_s: float,
                 lead_ticks: int):
        check_topology(units)
        self.node = node
        self.h_ns = h_ns(config)
        self.n_ticks = int(n_ticks)
        self.timeout_s = float(timeout_s)
        self.startup_timeout_s = float(startup_timeout_s)
        self.lead_ticks = int(lead_ticks)
        self.error: str | None = None
        self.exit_code = EXIT_OK
        self.finished = False
        self.subscriptions: list = []

    def _fail(self, text: str, code: int = EXIT_LOCKSTEP) -> None:
        """Record the first failure (one line) and its exit code; later ones are ignored."""
        if self.error is None:
            self.error = text
            self.exit_code = code
            self._failed()

    def _failed(self) -> None:
        """Called once, after the first :meth:`_fail` (the clock writes its summary file)."""
