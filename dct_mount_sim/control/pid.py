"""Discrete PID with output clamping and conditional-integration anti-windup."""

from __future__ import annotations


class PID:
    """``u = clamp(kp e + ki I + kd de/dt)``, sampled every ``dt_s``.

    The integrator ``I`` only moves when the output is not saturated in the same direction.
    """

    def __init__(self, kp: float, ki: float, kd: float, dt_s: float, lo: float, hi: float):
        self.kp, self.ki, self.kd, self.dt = kp, ki, kd, dt_s
        self.lo, self.hi = lo, hi
        self.integral = 0.0
        self.prev_error = None

    def preset(self, output: float) -> None:
        """Set the integrator so that zero error gives ``output``."""
        self.integral = output / self.ki if self.ki else 0.0
        self.prev_error = None

    def update(self, error: float) -> float:
        de = 0.0 if self.prev_error is None else (error - self.prev_error) / self.dt
        self.prev_error = error
        u_try = self.kp * error + self.ki * (self.integral + error * self.dt) + self.kd * de
        if (u_try < self.hi or error < 0) and (u_try > self.lo or error > 0):
            self.integral += error * self.dt
        u = self.kp * error + self.ki * self.integral + self.kd * de
        return min(self.hi, max(self.lo, u))
