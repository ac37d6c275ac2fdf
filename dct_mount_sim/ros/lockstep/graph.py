"""The ROS graph as the lockstep nodes see it: who publishes a topic, and refusing to run next to
another node set on the same domain."""

from __future__ import annotations

import os
import time
import weakref

from .errors import DomainConflict

EXCLUSIVE_CHECK_S = 0.5
"""Wall period of the one-publisher check of the lockstep input topics."""


UNKNOWN_NODE = "_NODE_NAME_UNKNOWN_"
"""What the graph reports as the node name of an endpoint whose participant is not fully discovered."""


def publisher_nodes(node, topic: str) -> list[str]:
    """Names (``namespace/name``, namespace omitted when ``/``) of the nodes publishing ``topic``."""
    out = []
    for info in node.get_publishers_info_by_topic(topic):
        ns = info.node_namespace.rstrip("/")
        out.append(f"{ns}/{info.node_name}" if ns else info.node_name)
    return sorted(out)


SAFE_DOMAIN_MAX = 101
"""The highest ROS_DOMAIN_ID whose DDS ports (7400 + 250 per domain, and up) stay below Linux's
default ephemeral port range, 32768-60999 (docs/users.md, "Network exposure")."""


def domain_port_note(domain_id: int) -> str:
    """Why discovery on ``domain_id`` may fail now and then ("" for 0..:data:`SAFE_DOMAIN_MAX`)."""
    if int(domain_id) <= SAFE_DOMAIN_MAX:
        return ""
    return (f"ROS_DOMAIN_ID {domain_id} is above {SAFE_DOMAIN_MAX}: its DDS ports lie in Linux's ephemeral port "
            f"range, where another program's socket can hold one and discovery fail; 0..{SAFE_DOMAIN_MAX} are safe")


DISCOVERY_SETTLE_S = 0.5
"""A node looks for other publishers of its outputs no earlier than this many wall seconds after it
was created (``node._created_monotonic``), so that discovery of an earlier node set has happened."""

GATE_DELAY_S = 1.5
"""Default wall seconds after its creation before sim_clock opens the domain gate (the check then
comes after the 0.5 s settle as well): a running node set's endpoints can take longer than 0.5 s
to be discovered, and the participants warm up meanwhile. The launcher passes 0 with localhost
discovery, where its domain lock (``launch.domain_lock``) has already decided."""


_FIRST_CREATED: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
"""context -> creation time of the first node of that context that settled (the nodes of one
process share one DDS participant: its discovery started with the first of them). Weak keys: an
entry goes with its context, so a later context never inherits it."""


def settle_discovery(node) -> None:
    """Sleep until the node's process has had a node for :data:`DISCOVERY_SETTLE_S` (no-op without
    ``_created_monotonic``): the nodes of a process group wait 0.5 s in all, not 0.5 s each."""
    created = getattr(node, "_created_monotonic", None)
    if created is not None:
        created = _FIRST_CREATED.setdefault(node.context, created)
        left = created + DISCOVERY_SETTLE_S - time.monotonic()
        if left > 0:
            time.sleep(left)


def check_unowned(node, who: str, topics) -> None:
    """Raise :class:`DomainConflict` when one of ``topics`` (this node's outputs, publishers not
    yet created) already has a publisher: another node set runs on this ROS domain."""
    settle_discovery(node)
    for topic in topics:
        pubs = publisher_nodes(node, topic)
        if pubs:
            raise DomainConflict(
                f"{who}: {topic} is already published by node {', '.join(repr(p) for p in pubs)}: another node set "
                f"(or an outside node) runs on ROS_DOMAIN_ID {os.environ.get('ROS_DOMAIN_ID', '0')}; "
                "use another --domain-id")
