"""Lockstep co-simulation over ROS topics: participants, the sim clock, and the wait loop.

The scheme (full text and measurements in ``docs/lockstep.md``):

* Time is counted in ticks of ``h = cosim.h_comm_s`` (an integer number of nanoseconds).
  A *port message* stamped ``k * h`` carries the value of one output port that consumers
  use to step tick ``k`` (the step from ``t_k`` to ``t_(k+1)``): stamp 0 holds the
  producer's initial outputs, stamp ``(n + 1) * h`` its outputs of tick ``n``.
* A :class:`Participant` owns one :class:`~dct_mount_sim.cosim.unit.Unit`. It steps tick
  ``n`` exactly once, as soon as it holds the stamp-``n * h`` message of every input port
  *and* the grant allows it (``n < clock_tick + lead_ticks``), then publishes all its output
  ports stamped ``(n + 1) * h``. Messages arrive per topic in order (reliable, keep-last
  1000, transient-local); a later stamp is held until the gap before it is filled (a gap never
  filled is a stall reported as a dropped tick), a repeat is ignored. This is
  *data-driven* stepping: the clock is off the critical path.
* :class:`SimClock` watches one port topic per participant (its *progress topic*), takes the
  minimum tick all participants have completed, and publishes it on ``/clock`` (every
  ``clock_period_ticks`` ticks, paced to ``rtf`` times wall time when ``rtf > 0``). ``/clock``
  is thus never ahead of the slowest participant, and it doubles as the grant: participants
  never run more than ``lead_ticks`` ahead of it. With ``lead_ticks = 1`` and
  ``clock_period_ticks = 1`` the same code is classic clock-gated lockstep.
* Start-up is not counted against ``timeout_s``: each participant first warms its unit up
  (:meth:`~dct_mount_sim.cosim.unit.Unit.warm_up`: the numba kernels are loaded, or compiled on
  a cold cache) and then publishes its initial outputs, which is its *ready* report; sim_clock
  grants tick 0 only when every participant is ready. That wait has its own limit,
  ``startup_timeout_s`` (default :data:`DEFAULT_STARTUP_TIMEOUT_S`).
* Any participant or the clock that sees no progress for ``timeout_s`` once tick 0 is granted
  stops with an error naming what it waited for (exit code :data:`EXIT_LOCKSTEP`).

:class:`LockstepLoop` drives any set of participants and clocks in one process with one
persistent rcl wait set (no executor on the hot path); a regular rclpy executor is spun a few
times per second for parameter services and the nodes' TimeSource.

Modules: :mod:`.agent` (the base both agents share), :mod:`.participant` (:class:`Participant`),
:mod:`.clock` (:class:`SimClock`), :mod:`.status` (what sim_clock reports), :mod:`.waitloop`
(:class:`LockstepLoop`), :mod:`.intra` (:class:`LocalBus`, the intra-process path between the
participants of one process), :mod:`.stop` (:class:`StopRequest`), :mod:`.graph` (publishers of a
topic, domain conflicts), :mod:`.startup` (start-up limit, warm-up), :mod:`.messages` (stamps,
the ``/clock`` type) and :mod:`.errors` (exit codes, error types). The names below are
re-exported here; nothing imports rclpy on import.
"""

from __future__ import annotations

from .clock import SimClock, progress_topic_of
from .errors import EXIT_CONFIG, EXIT_LOCKSTEP, EXIT_OK, EXIT_UNIT, DomainConflict, LockstepError
from .graph import (
    DISCOVERY_SETTLE_S,
    EXCLUSIVE_CHECK_S,
    GATE_DELAY_S,
    UNKNOWN_NODE,
    check_unowned,
    domain_port_note,
    publisher_nodes,
    settle_discovery,
)
from .intra import LocalBus
from .messages import clock_type, set_stamp, stamp_ns
from .participant import Participant
from .startup import DEFAULT_STARTUP_TIMEOUT_S, tick0_inputs, warm_up_units
from .stop import StopRequest
from .waitloop import LockstepLoop

__all__ = [
    "DEFAULT_STARTUP_TIMEOUT_S", "DISCOVERY_SETTLE_S", "EXCLUSIVE_CHECK_S", "EXIT_CONFIG", "EXIT_LOCKSTEP",
    "GATE_DELAY_S",
    "EXIT_OK", "EXIT_UNIT", "UNKNOWN_NODE", "DomainConflict", "LocalBus", "LockstepError", "LockstepLoop",
    "Participant",
    "SimClock", "StopRequest", "check_unowned", "clock_type", "domain_port_note", "progress_topic_of",
    "publisher_nodes",
    "set_stamp", "settle_discovery", "stamp_ns", "tick0_inputs", "warm_up_units",
]
