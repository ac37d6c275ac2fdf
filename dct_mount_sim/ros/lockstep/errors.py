"""Exit codes of the lockstep nodes and the lockstep error types."""

from __future__ import annotations

EXIT_OK = 0
EXIT_CONFIG = 2
"""Invalid parameter, scenario or override (reported before anything runs)."""
EXIT_LOCKSTEP = 3
"""Lockstep failure: timeout waiting for a participant, dropped tick, bad message."""
EXIT_UNIT = 4
"""The unit raised while stepping."""


class LockstepError(RuntimeError):
    """A lockstep failure; the message names the participant, port or topic involved."""


class DomainConflict(LockstepError):
    """Another node set (or a stray publisher) holds a topic this node must own; one line."""
