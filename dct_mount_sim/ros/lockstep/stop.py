"""The stop request a lockstep process takes from SIGINT / SIGTERM."""

from __future__ import annotations

import signal


class StopRequest:
    """Set by SIGINT/SIGTERM; read by :class:`LockstepLoop` at least every 0.1 s.

    Until a loop runs (``deferred`` False: imports, config loading, node construction) a signal
    raises ``SystemExit(128 + signum)`` at once instead, so start-up never delays an exit.
    """

    def __init__(self):
        self.signum: int | None = None
        self.deferred = False

    def install(self) -> None:
        def handler(signum, _frame):
            self.signum = signum
            if not self.deferred:
                raise SystemExit(128 + signum)

        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, handler)
