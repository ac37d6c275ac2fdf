"""Launch control, clutch-to-clutch 1->2 upshift and torque intervention (paper section 3).

The controller is discrete: :meth:`LaunchShiftController.update` runs once per communication
step with the latest measurements and returns the clutch normal forces, the gears to hold
on each shaft and the throttle.

Phases
------
idle     engine-speed PID holds idle; clutches open.
launch   (from ``launch_start_s``) a throttle feedforward rises to ``launch_throttle_feedforward``
         within ``launch_throttle_rise_s`` (the driver's tip-in) and the PID tracks a raised-cosine
         ramp (:func:`smooth_step`, ``launch_ramp_s`` long) from idle to ``launch_target_rpm``,
         which it leaves and reaches with zero slope (the paper's "gradually increases from idle
         to 1800 r/min, which is maintained");
         clutch 1 normal force ramps to ``clutch1_launch_force_n``; once clutch 1 locks its
         force ramps to ``clutch_clamp_force_n`` and the throttle is held (launch complete).
         The held throttle is the mean of the commands over the last firing period (the speed
         loop follows the engine speed's firing ripple; the phase of that ripple at the lock
         sample must not set the throttle of the rest of the run).
Clutch force ramps are raised-cosine (:func:`smooth_step`): no slope jump, so no jerk step.

torque   (from ``shift_start_s``, ``shift_torque_phase_s`` long) clutch 1 releases from
         ``shift_release_margin`` x its launch force (just above slip) while clutch 2 ramps to
         ``clutch2_shift_force_n``: the two capacities add up to about the transmitted torque.
inertia  the PID pulls the engine speed down a ramp to the clutch 2 disc speed (torque
         intervention) so that clutch 2 locks by ``shift_end_s - shift_lock_margin_s``;
         after lock clutch 2 clamps and the throttle is held as at the launch lock (shift complete;
         a speed loop holding the lock speed would close the throttle as the car speeds up).
cruise   (no launch configured) throttle = base + pedal (``tip_throttle_high`` - base);
         the active clutch clamped.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

from ..params.schema import ControllerParams
from .pid import PID

RPM = math.pi / 30.0
HOLD_HISTORY = 256
"""Throttle commands kept for the held throttle's firing-period mean (40 ms at idle with 1 ms steps)."""


def smooth_step(s: float) -> float:
    """Raised-cosine ramp 0 -> 1 for s in [0, 1] (zero slope at both ends)."""
    s = min(1.0, max(0.0, s))
    return 0.5 * (1.0 - math.cos(math.pi * s))


@dataclass
class Measurements:
    """What the controller reads each step (SI units)."""

    engine_speed_rad_s: float
    clutch_locked: tuple  # (bool, bool)
    clutch_disc_speed_rad_s: tuple  # (float, float)
    wheel_speed_rad_s: float
    pedal: float


@dataclass
class Commands:
    clutch_force_n: tuple  # (clutch 1, clutch 2)
    gears: tuple  # (odd shaft, even shaft)
    throttle: float


class LaunchShiftController:
    """See module docstring. State lives in the instance (one instance per run)."""

    def __init__(self, params: ControllerParams, idle_rpm: float, dt_s: float, initial_gears: tuple,
                 idle_throttle: float, base_throttle: float, active_clutch: int, firing_order: float):
        self.p = params
        self.firing_order = firing_order
        self.history = deque(maxlen=HOLD_HISTORY)  # the last throttle commands, newest last
        self.dt = dt_s
        self.idle = idle_rpm * RPM
        self.gears = tuple(initial_gears)
        self.base_throttle = base_throttle
        self.active = active_clutch
        self.pid = PID(params.speed_pid_kp, params.speed_pid_ki, params.speed_pid_kd, dt_s, 0.0, 1.0)
        self.pid.preset(idle_throttle)
        self.phase = "cruise" if params.launch_start_s < 0 else "idle"
        self.lock_time = None
        self.close1_time = None  # start of clutch 1's clamp ramp (closing phase or lock)
        self.hold_speed = None
        self.inertia_start = None
        self.clutch2_lock_time = None
        self.hold_throttle = None
        self.hold_phase = None
        self.last_throttle = idle_throttle

    def _closing(self, m: Measurements, clutch: int, engaged: bool) -> bool:
        """Closing phase of ``clutch`` (0, 1; the launch uses it for clutch 1): its engagement
        force is reached (``engaged``) and
        the measured slip, engine speed minus disc speed, is below ``lock_closing_slip_rad_per_s``.
        The clamp then rises before the lock, so that at the lock the static capacity exceeds the
        transmitted torque by a margin the firing-order ripple of the locked torque cannot use up
        (with the launch force alone the margin is mu_s / mu_k - 1 = 3 %; docs/model.md)."""
        thr = self.p.lock_closing_slip_rad_per_s
        return thr > 0.0 and engaged and m.engine_speed_rad_s - m.clutch_disc_speed_rad_s[clutch] < thr

    def update(self, t: float, m: Measurements) -> Commands:
        p = self.p
        if self.phase == "cruise":
            thr = self.base_throttle + m.pedal * (p.tip_throttle_high - self.base_throttle)
            f = [0.0, 0.0]
            if self.active:
                f[self.active - 1] = p.clutch_clamp_force_n
            return Commands(tuple(f), self.gears, min(1.0, max(0.0, thr)))
        f1 = f2 = 0.0
        target = self.idle
        if self.phase == "idle" and t >= p.launch_start_s:
            self.phase = "launch"
        if self.phase == "launch":
            # raised-cosine speed ramp: leaves idle and reaches the target with zero slope
            s = smooth_step((t - p.launch_start_s) / p.launch_ramp_s)
            target = self.idle + s * (p.launch_target_rpm * RPM - self.idle)
            ramp = min(1.0, (t - p.launch_start_s) / p.clutch_force_ramp_s)
            f1 = smooth_step(ramp) * p.clutch1_launch_force_n
            if m.clutch_locked[0] and self.lock_time is None:
                self.lock_time = t
            if self.close1_time is None and (self.lock_time is not None or self._closing(m, 0, ramp >= 1.0)):
                self.close1_time = t
            if self.close1_time is not None:
                c = min(1.0, (t - self.close1_time) / p.clamp_ramp_s)
                f1 = p.clutch1_launch_force_n + c * (p.clutch_clamp_force_n - p.clutch1_launch_force_n)
            if p.shift_start_s >= 0 and t >= p.shift_start_s:
                self.phase = "torque"
                self.hold_speed = m.engine_speed_rad_s
                self.pid.preset(self.last_throttle)
        if self.phase == "torque":
            s = min(1.0, (t - p.shift_start_s) / p.shift_torque_phase_s)
            # hand-over: clutch 1 from just above its slip force (not from the clamp) to zero
            f1 = (1.0 - smooth_step(s)) * p.shift_release_margin * p.clutch1_launch_force_n
            f2 = smooth_step(s) * p.clutch2_shift_force_n
            target = self.hold_speed
            if p.shift_release_slip_rad_per_s > 0.0 and not m.clutch_locked[0]:
                # clutch 1 has broken away: keep it slipping forward (no stick-slip on release)
                target = max(target, m.clutch_disc_speed_rad_s[0] + p.shift_release_slip_rad_per_s)
            if s >= 1.0:
                self.phase = "inertia"
                self.inertia_start = (t, m.engine_speed_rad_s)
        if self.phase == "inertia":
            t0, w0 = self.inertia_start
            t_end = p.shift_end_s - p.shift_lock_margin_s
            s = min(1.0, (t - t0) / max(t_end - t0, self.dt))
            w_c2 = m.clutch_disc_speed_rad_s[1]
            target = w0 + s * (w_c2 - w0)
            f2 = p.clutch2_shift_force_n
            if m.clutch_locked[1]:
                self.phase = "geared2"
                self.clutch2_lock_time = t
                self.hold_speed = m.engine_speed_rad_s
        if self.phase == "geared2":
            c = min(1.0, (t - self.clutch2_lock_time) / p.clamp_ramp_s)
            f2 = p.clutch2_shift_force_n + c * (p.clutch_clamp_force_n - p.clutch2_shift_force_n)
            target = self.hold_speed
        if self.phase in ("launch",) and self.lock_time is not None:
            if self.hold_speed is None:
                self.hold_speed = max(target, m.engine_speed_rad_s)
        ff = 0.0
        if self.phase == "launch" and p.launch_throttle_feedforward > 0.0 and self.lock_time is None:
            # driver's tip-in at launch: a fast throttle rise the PID trims (raised cosine)
            s = (t - p.launch_start_s) / max(p.launch_throttle_rise_s, self.dt)
            ff = p.launch_throttle_feedforward * smooth_step(s)
        if (self.phase == "launch" and self.lock_time is not None) or self.phase == "geared2":
            # launch or shift completed: hold the throttle (its mean over the last firing period
            # at the lock, :meth:`_firing_mean`). With the clutch locked the engine speed is the
            # vehicle's times the ratio; a speed loop would fight the shuffle mode and, holding
            # the lock speed, close the throttle as the car speeds up
            if self.hold_phase != self.phase:  # first step of this hold
                self.hold_throttle = self._firing_mean(m.engine_speed_rad_s)
                self.hold_phase = self.phase
            thr = self.hold_throttle
        else:
            thr = min(1.0, max(0.0, self.pid.update(target - m.engine_speed_rad_s) + ff))
        self.last_throttle = thr
        self.history.append(thr)
        return Commands((f1, f2), self.gears, thr)

    def _firing_mean(self, engine_speed: float) -> float:
        """Mean of the throttle commands over the last firing period ``2 pi / (order w)`` (at
        least the last command): the speed loop follows the engine speed's firing ripple, and
        the held throttle is its mean, not the phase of that ripple the lock happens to fall on."""
        if not self.history:
            return self.last_throttle
        w = max(engine_speed, 1.0)
        n = int(round(2.0 * math.pi / (self.firing_order * w * self.dt)))
        n = min(len(self.history), max(1, n))
        return sum(list(self.history)[-n:]) / n
