"""Constants shared across the package; imports nothing (the bottom layer, like :mod:`.errors`)."""

from __future__ import annotations

NS = 1_000_000_000
"""Nanoseconds per second: ROS stamps (``sec``, ``nanosec``) and tick times ``k * h_ns`` are integer ns."""
