"""``sim_clock`` node: publishes ``/clock`` (the lockstep grant) and ``/sim/status``.

Follows every participant of the topology on one of its port topics, publishes the tick all of
them have completed (every ``clock_period_ticks`` ticks, paced by ``rtf``), reports achieved
rtf, overruns and per-participant health on ``/sim/status``, and fails with a message naming
the participant when the lockstep stalls for ``timeout_s``. Exits 0 once the scenario end is
reached and confirmed.
"""

from __future__ import annotations

from rclpy.node import Node

from .. import lockstep as L
from ..param_rules import check_clock
from .base import CLOCK_PARAMS, COMMON_PARAMS, ParamError, declare, exit_main, load_backend, use_sim_time


class SimClockNode(Node):
    """The simulation clock of the lockstep (no unit, no physics)."""

    def __init__(self, node_name: str = "sim_clock", **kwargs):
        import time

        super().__init__(node_name, **kwargs)
        self._created_monotonic = time.monotonic()  # lockstep.settle_discovery
        use_sim_time(self)
        from .base import validate_common

        self.params = declare(self, COMMON_PARAMS)
        self.params.update(declare(self, CLOCK_PARAMS))
        validate_common(self.params)
        p = self.params
        check_clock(p)
        self.config, self.units, self.n_ticks = load_backend(p)
        bad = [u for u in p["external"] if u not in self.units]
        if bad:
            raise ParamError(f"external: '{bad[0]}' is not a participant ({', '.join(self.units)})")
        self.clock = L.SimClock(
            self, self.config, self.units, self.n_ticks, rtf=p["rtf"], lead_ticks=p["lead_ticks"],
            clock_period_ticks=p["clock_period_ticks"], timeout_s=p["timeout_s"],
            status_period_s=p["status_period_s"], wait_for_subscribers=p["wait_for_subscribers"],
            linger_s=p["linger_s"], summary_file=p["summary_file"], external=p["external"],
            start_delay_s=p["start_delay_s"], followers=p["followers"], startup_timeout_s=p["startup_timeout_s"],
            domain_gate=p["domain_gate"], gate_delay_s=p["gate_delay_s"],
            follower_slack_ticks=p["follower_slack_ticks"])


def main(args=None) -> int:
    from .base import run_main

    return run_main([SimClockNode], args, "sim_clock")


if __name__ == "__main__":
    exit_main([SimClockNode], None, "sim_clock")
