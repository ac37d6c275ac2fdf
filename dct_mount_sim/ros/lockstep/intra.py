"""The intra-process path: participants of one process hand each other their port messages.

rclpy has no intra-process transport: two nodes of one process that talk over a topic pay a
DDS write, a wake-up and a take per message, as if they were in two processes. A
:class:`LocalBus` is shared by the participants of one process (a ``launch --layout`` group,
driven by one :class:`~.waitloop.LockstepLoop`). A participant whose input topic is produced by
a unit of the same process registers its handler here instead of creating a DDS subscription;
the producer, after its DDS publication, calls the registered handlers with the stamp and the
float64 vector it has just encoded (a copy of its own, shared by the local consumers, which only
read it). A handler does what the consumer's DDS handler does after decoding those CDR bytes
(the decoded vector is the same bits), so the consumer sees the same messages in the same order
(per topic) without an encode-decode round trip, and the results are bit-identical.

The DDS publication stays for every command topic and every bundle with a consumer in another
process, so subscribers outside the process (the recorder, an outside node, a viewer) get every
message of those, and the graph still shows one publisher per topic: the check for a second
publisher (exclusive commands) sees an outside publisher of the topic exactly as with a DDS
subscription. A bundle whose consumers all run in the process goes to DDS only while it has a
subscriber (:attr:`.participant.Participant.SUBSCRIBER_CHECK_TICKS`).

A registration whose topic no local participant publishes (a topic remapped on one side only)
gets its DDS subscription when the loop starts (:meth:`LocalBus.close`).
"""

from __future__ import annotations


class LocalBus:
    """Topic -> handlers of the participants of one process (see the module docstring).

    Parameters
    ----------
    units : iterable of str
        The units stepped in this process: an input produced by one of them is taken from the bus.
    """

    def __init__(self, units=()):
        self.units = frozenset(units)
        self._handlers: dict[str, list] = {}
        self._fallbacks: dict[str, list] = {}
        self._published: set[str] = set()
        self.pending = False
        """Set by every local delivery; the loop polls its agents again while it is set."""
        self.warmed_up = False
        """Set by a participant's warm-up, reset by the loop before each pass: one warm-up per pass,
        so that the other agents of the process (the clock's start-up timeout) run in between."""
        self.closed = False

    def is_local(self, producer_unit: str) -> bool:
        """True when ``producer_unit`` runs in this process."""
        return producer_unit in self.units

    def subscribe(self, topic: str, handler, fallback) -> None:
        """Deliver ``topic`` to ``handler(stamp_ns: int, vector)``; ``fallback()`` creates the DDS
        subscription instead if no local participant publishes ``topic`` (called by :meth:`close`)."""
        if self.closed:
            raise RuntimeError("LocalBus: subscribe after the loop started")
        self._handlers.setdefault(topic, []).append(handler)
        self._fallbacks.setdefault(topic, []).append(fallback)

    def handlers(self, topic: str) -> list:
        """The (live) list of local handlers of ``topic``, for its publisher to call."""
        self._published.add(topic)
        return self._handlers.setdefault(topic, [])

    def deliver(self, handlers: list, stamp_ns: int, vector) -> None:
        """Hand one message (stamp, float64 vector) to ``handlers`` (from :meth:`handlers`) and
        mark the loop to poll again."""
        if handlers:
            for h in handlers:
                h(stamp_ns, vector)
            self.pending = True

    def local_topics(self) -> list[str]:
        """Topics delivered in-process (published and subscribed here)."""
        return sorted(t for t in self._published if self._handlers.get(t))

    def close(self) -> list[str]:
        """No more registrations: give every unmatched registration its DDS subscription; returns
        those topics."""
        self.closed = True
        unmatched = sorted(t for t in self._fallbacks if t not in self._published)
        for t in unmatched:
            handlers = self._handlers.pop(t)
            handlers.clear()
            for f in self._fallbacks[t]:
                f()
        self._fallbacks.clear()
        return unmatched
