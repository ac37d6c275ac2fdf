"""QoS profiles as rosbag2 stores them (``offered_qos_profiles``), and back to rclpy.

rosbag2 (metadata version 9) stores, per topic, the list of QoS profiles offered by the
publishers it saw: one mapping per publisher with the keys of :data:`QOS_KEYS`; enum values
are lower-case names (``keep_last``, ``best_effort``, ``transient_local``, ``automatic``, ...),
durations are ``{sec, nsec}`` (an infinite duration is ``{sec: 9223372036, nsec: 854775807}``,
i.e. ``2**63 - 1`` ns). In ``metadata.yaml`` the list is real YAML; in the MCAP channel
metadata (key ``offered_qos_profiles``) the same list is YAML-dumped into a string.

Writing, the mappings go to ``rosbags`` (``rosbags.rosbag2.metadata.parse_qos`` makes its
``Qos`` objects, its writer dumps them); reading, :func:`parse_qos_list` normalises what a bag
holds, and :func:`replay_qos` chooses the publisher QoS of a replayed topic.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

import yaml

from .. import safe_yaml
from ..constants import NS

INFINITE_NS = 2**63 - 1
"""rmw's ``RMW_DURATION_INFINITE`` in nanoseconds."""

QOS_KEYS = (
    "history",
    "depth",
    "reliability",
    "durability",
    "deadline",
    "lifespan",
    "liveliness",
    "liveliness_lease_duration",
    "avoid_ros_namespace_conventions",
)
_ENUM_VALUES = {
    "history": ("system_default", "keep_last", "keep_all", "unknown"),
    "reliability": ("system_default", "reliable", "best_effort", "unknown", "best_available"),
    "durability": ("system_default", "transient_local", "volatile", "unknown", "best_available"),
    "liveliness": (
        "system_default", "automatic", "manual_by_node", "manual_by_topic", "unknown", "best_available",
    ),
}
_DURATION_KEYS = ("deadline", "lifespan", "liveliness_lease_duration")


def _duration_map(ns: int) -> dict[str, int]:
    sec, nsec = divmod(int(ns), NS)
    return {"sec": sec, "nsec": nsec}


def default_qos_dict(depth: int = 10, reliability: str = "reliable", durability: str = "volatile") -> dict:
    """A complete QoS mapping with rclpy's publisher defaults (infinite durations).

    Parameters
    ----------
    depth : int
        History depth (keep_last).
    reliability : str
        ``"reliable"`` or ``"best_effort"``.
    durability : str
        ``"volatile"`` or ``"transient_local"``.

    Returns
    -------
    dict
        Keys :data:`QOS_KEYS`.
    """
    return {
        "history": "keep_last",
        "depth": int(depth),
        "reliability": reliability,
        "durability": durability,
        "deadline": _duration_map(INFINITE_NS),
        "lifespan": _duration_map(INFINITE_NS),
        "liveliness": "automatic",
        "liveliness_lease_duration": _duration_map(INFINITE_NS),
        "avoid_ros_namespace_conventions": False,
    }


def _enum_name(key: str, value: Any) -> str:
    allowed = _ENUM_VALUES[key]
    if hasattr(value, "name") and not isinstance(value, str):  # rclpy enum
        name = str(value.name).lower()
    elif isinstance(value, bool):
        raise ValueError(f"QoS {key}: {value!r} is not a {key} policy")
    elif isinstance(value, int):
        if not 0 <= value < len(allowed):
            raise ValueError(f"QoS {key}: {value!r} is not one of 0..{len(allowed) - 1}")
        name = allowed[value]
    else:
        name = str(value).lower()
    if name not in allowed:
        raise ValueError(f"QoS {key}: {value!r} is not one of {', '.join(allowed)}")
    return name


def _duration_value(key: str, value: Any) -> dict[str, int]:
    if hasattr(value, "nanoseconds"):  # rclpy.duration.Duration (Infinite included)
        return _duration_map(value.nanoseconds)
    if isinstance(value, Mapping):
        try:
            sec, nsec = int(value["sec"]), int(value["nsec"])
        except (KeyError, TypeError, ValueError):
            raise ValueError(f"QoS {key}: {value!r} is not a {{sec, nsec}} mapping") from None
        return {"sec": sec, "nsec": nsec}
    if isinstance(value, int) and not isinstance(value, bool):
        return _duration_map(value)
    raise ValueError(f"QoS {key}: {value!r} is not a duration")


def qos_to_dict(profile: Any) -> dict:
    """Normalise one QoS profile to rosbag2's mapping.

    Parameters
    ----------
    profile : rclpy.qos.QoSProfile or Mapping or None
        A QoSProfile, or a mapping with any subset of :data:`QOS_KEYS` (missing keys take the
        values of :func:`default_qos_dict`; enum values may be names or rmw integers,
        durations ``{sec, nsec}``, integer nanoseconds or rclpy Durations). ``None`` gives the
        defaults.

    Returns
    -------
    dict
        Keys :data:`QOS_KEYS` in that order.

    Raises
    ------
    ValueError
        On an unknown key or a bad value (one line naming the key).
    """
    out = default_qos_dict()
    if profile is None:
        return out
    if isinstance(profile, Mapping):
        unknown = sorted(set(profile) - set(QOS_KEYS))
        if unknown:
            raise ValueError(f"QoS profile: unknown key(s) {', '.join(map(str, unknown))}")
        items = dict(profile)
    else:
        items = {k: getattr(profile, k) for k in QOS_KEYS if hasattr(profile, k)}
        if not items:
            raise ValueError(f"QoS profile: {type(profile).__name__} is neither a QoSProfile nor a mapping")
    for key, value in items.items():
        if key in _ENUM_VALUES:
            out[key] = _enum_name(key, value)
        elif key in _DURATION_KEYS:
            out[key] = _duration_value(key, value)
        elif key == "depth":
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                raise ValueError(f"QoS depth: {value!r} is not a non-negative integer")
            out[key] = int(value)
        else:
            out[key] = bool(value)
    return out


def qos_list(profiles: Any) -> list[dict]:
    """Normalise ``None``, one profile or an iterable of profiles to a list of mappings.

    Parameters
    ----------
    profiles : None, QoSProfile, Mapping or iterable of those

    Returns
    -------
    list of dict
        ``[default_qos_dict()]`` for ``None``; otherwise one mapping per profile.
    """
    if profiles is None:
        return [default_qos_dict()]
    if isinstance(profiles, Mapping) or hasattr(profiles, "reliability"):
        return [qos_to_dict(profiles)]
    if isinstance(profiles, Iterable) and not isinstance(profiles, (str, bytes)):
        return [qos_to_dict(p) for p in profiles]
    raise ValueError(f"QoS profile: {profiles!r} is not a profile or a list of profiles")


def parse_qos_list(value: Any) -> list[dict]:
    """Parse ``offered_qos_profiles`` from a channel metadata string or metadata.yaml list.

    Parameters
    ----------
    value : str or list or None
        YAML text (rosbag2 <= v8 metadata and MCAP channel metadata) or the list itself.

    Returns
    -------
    list of dict
        Normalised profiles; ``[]`` when empty or unparseable.
    """
    if not value:
        return []
    if isinstance(value, str):
        try:
            value = safe_yaml.load_text(value)
        except yaml.YAMLError:
            return []
    if not isinstance(value, list):
        return []
    out = []
    for item in value:
        try:
            out.append(qos_to_dict({k: v for k, v in dict(item).items() if k in QOS_KEYS}))
        except (TypeError, ValueError):
            continue
    return out


def replay_qos(profiles: list[dict], depth: int = 1000):
    """rclpy QoSProfile for republishing a recorded topic (``ros2 bag play`` rule).

    Reliable if every recorded publisher offered reliable, else best effort; transient local
    if every one offered transient local, else volatile; keep last ``depth``.

    Parameters
    ----------
    profiles : list of dict
        Recorded offered profiles (may be empty: reliable, volatile).
    depth : int
        Publisher history depth.

    Returns
    -------
    rclpy.qos.QoSProfile
    """
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    reliable = all(p.get("reliability") != "best_effort" for p in profiles)
    transient = bool(profiles) and all(p.get("durability") == "transient_local" for p in profiles)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if transient else DurabilityPolicy.VOLATILE,
    )
