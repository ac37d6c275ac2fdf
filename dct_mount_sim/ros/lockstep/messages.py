"""Stamps and message types of the lockstep topics (rclpy message modules imported on use)."""

from __future__ import annotations

from ...constants import NS


def stamp_ns(msg) -> int:
    """``header.stamp`` of ``msg`` in integer nanoseconds."""
    s = msg.header.stamp
    return int(s.sec) * NS + int(s.nanosec)


def set_stamp(stamp, ns: int) -> None:
    """Write integer nanoseconds ``ns`` into a ``builtin_interfaces/Time``."""
    stamp.sec, stamp.nanosec = divmod(int(ns), NS)


def clock_type():
    """``rosgraph_msgs/Clock``, the type of ``/clock``."""
    from rosgraph_msgs.msg import Clock

    return Clock
