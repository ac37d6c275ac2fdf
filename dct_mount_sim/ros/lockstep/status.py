"""What sim_clock reports: the ``/sim/status`` diagnostics, the summary file and the stall diagnosis."""

from __future__ import annotations

import json

import numpy as np

from ...atomic import atomic_open
from ...constants import NS
from .messages import set_stamp


class ClockReport:
    """The reporting half of :class:`~dct_mount_sim.ros.lockstep.clock.SimClock` (its base class).

    Reads the clock's state: ``ticks``, ``producers_of``, ``followers``, ``progress_topic``,
    ``published_tick``, ``lead_ticks``, ``n_ticks``, ``h_ns``, ``t0``, ``t_end``, ``t_created``,
    ``rtf``, ``overruns``, ``lateness_s``, ``suspended_s``, ``timeout_s``, ``error``,
    ``summary_file`` and ``_status_pub``; ``completed()`` gives the minimum tick.
    """

    def summary(self, now: float) -> dict:
        """Run figures: ticks, sim/wall time (s), achieved rtf, overruns, error."""
        wall = self.wall_time_s(now)
        done = max(self.completed(), 0)
        return {"ticks": done, "ticks_total": self.n_ticks, "sim_time_s": done * self.h_ns / NS,
                "wall_time_s": wall, "ticks_per_s": done / wall if wall > 0 else 0.0,
                "rtf_target": self.rtf, "rtf_achieved": self.achieved_rtf(now), "overruns": self.overruns,
                "overrun_ticks": list(self.overrun_ticks),
                "error": self.error, "last_tick": dict(self.ticks), "suspended_s": self.suspended_s,
                "t0_monotonic": self.t0, "startup_wait_s": None if self.t0 is None else self.t0 - self.t_created,
                "lateness_ms": self.lateness_ms()}

    def lateness_ms(self) -> dict | None:
        """``{"p50", "p99", "max"}`` (ms) of :attr:`lateness_s` and ``"deadlines"`` (their count);
        None when not paced or before the first deadline."""
        if not self.lateness_s:
            return None
        a = np.asarray(self.lateness_s) * 1e3
        p50, p99 = np.percentile(a, [50.0, 99.0])
        return {"p50": float(p50), "p99": float(p99), "max": float(a.max()), "deadlines": int(a.size)}

    def write_summary(self, now: float) -> None:
        """Write :meth:`summary` as JSON to ``summary_file`` (if set)."""
        if not self.summary_file:
            return
        with atomic_open(self.summary_file, "w") as f:
            json.dump(self.summary(now), f, indent=1)

    # health ------------------------------------------------------------------------------------
    def waiting_for(self, u: str) -> str:
        """What participant ``u`` is waiting for, from the ticks the clock has seen."""
        k = self.ticks[u]
        if k < 0:
            return "not seen yet"
        if k >= self.n_ticks:
            return "done"
        if u in self.followers:
            return "nothing (follower)"
        late = [p for p in self.producers_of[u] if self.ticks[p] < k]
        if late:
            return "inputs from " + ", ".join(late)
        if k >= self.published_tick + self.lead_ticks:
            return "grant (/clock)"
        return "nothing sim_clock can see (its inputs were published: a message lost on the way?)"

    def stall_description(self) -> str:
        """Who holds the run up: the slowest participants, the ones not waiting for others first."""
        c = self.completed()
        laggards = [u for u, k in self.ticks.items() if k == c]
        roots = [u for u in laggards if not self.waiting_for(u).startswith("inputs from")]
        head = ""
        if roots:
            head = (f"{', '.join(roots)} stopped answering at tick {c} (no output although its inputs "
                    "are there); ")
        parts = [f"{u} at tick {self.ticks[u]} waiting for {self.waiting_for(u)}" for u in laggards]
        return f"sim_clock: no lockstep progress for {self.timeout_s:g} s at tick {c}: {head}" + "; ".join(parts)

    def achieved_rtf(self, now: float) -> float:
        if self.t0 is None:
            return 0.0
        wall = (self.t_end if self.t_end is not None else now) - self.t0
        return (max(self.completed(), 0) * self.h_ns / NS) / wall if wall > 0 else 0.0

    def wall_time_s(self, now: float) -> float:
        if self.t0 is None:
            return 0.0
        return (self.t_end if self.t_end is not None else now) - self.t0

    def _publish_status(self, now: float, final: bool = False) -> None:
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

        self._last_status = now
        arr = DiagnosticArray()
        set_stamp(arr.header.stamp, max(self.published_tick, 0) * self.h_ns)
        wall = self.wall_time_s(now)
        done = max(self.completed(), 0)
        st = DiagnosticStatus()
        st.name = "sim_clock"
        st.hardware_id = "dct_mount_sim"
        if self.error:
            st.level, st.message = DiagnosticStatus.ERROR, self.error
        elif final or self.t_end is not None:  # stays "finished" while the final /clock lingers
            st.level, st.message = DiagnosticStatus.OK, "finished"
        elif self.t0 is None:
            st.level, st.message = DiagnosticStatus.OK, "waiting for participants"
        elif self.rtf > 0 and self.overruns:
            st.level, st.message = DiagnosticStatus.WARN, f"{self.overruns} overruns"
        else:
            st.level, st.message = DiagnosticStatus.OK, "running"
        values = {
            "sim_time_s": f"{done * self.h_ns / NS:.9g}",
            "wall_time_s": f"{wall:.6g}",
            "ticks": str(done),
            "ticks_total": str(self.n_ticks),
            "ticks_per_s": f"{done / wall:.6g}" if wall > 0 else "0",
            "rtf_target": f"{self.rtf:g}",
            "rtf_achieved": f"{self.achieved_rtf(now):.6g}",
            "overruns": str(self.overruns),
            "clock_tick": str(self.published_tick),
            **self._lateness_values(),
            "lead_ticks": str(self.lead_ticks),
        }
        st.values = [KeyValue(key=k, value=v) for k, v in values.items()]
        statuses = [st]
        for u, k in self.ticks.items():
            ps = DiagnosticStatus()
            ps.name = f"lockstep/{u}"
            ps.hardware_id = "dct_mount_sim"
            waiting = self.waiting_for(u)
            ps.level = DiagnosticStatus.OK if k >= 0 else DiagnosticStatus.WARN
            ps.message = waiting
            ps.values = [KeyValue(key="last_tick", value=str(k)),
                         KeyValue(key="waiting_for", value=waiting),
                         KeyValue(key="progress_topic", value=self.progress_topic[u])]
            statuses.append(ps)
        arr.status = statuses
        self._status_pub.publish(arr)


    def _lateness_values(self) -> dict:
        late = self.lateness_ms() if self.rtf > 0.0 else None
        if late is None:
            return {}
        return {"lateness_p50_ms": f"{late['p50']:.4g}", "lateness_p99_ms": f"{late['p99']:.4g}",
                "lateness_max_ms": f"{late['max']:.4g}", "deadlines": str(late["deadlines"])}
