"""The rules of the node parameters, one definition shared by the nodes and the launcher (no rclpy).

A node checks its declared parameters with these functions before it does anything; the
launcher (:mod:`dct_mount_sim.launch.spec`) checks the values it will hand to the nodes with the
same functions before it starts any process. Each function checks the keys of ``values`` it
knows and that are present, and raises :class:`ParamError` with a one-line message that names the
parameter.
"""

from __future__ import annotations

from . import topics as T

LOOPS = ("waitset", "executor", "events")
"""Wait loops of a node (parameter ``loop``)."""
HUMAN_TOPIC_MODES = ("auto", "always", "off")
MAX_CLOCK_PERIOD_TICKS = 100


class ParamError(ValueError):
    """Invalid parameter; the message is one line and names the parameter."""


def check_common(v: dict) -> None:
    """The parameters every node declares (``timeout_s``, ``lead_ticks``, ``loop``, ...)."""
    if "scenario" in v and not v["scenario"]:
        raise ParamError("scenario: must not be empty")
    if "timeout_s" in v and not v["timeout_s"] > 0:
        raise ParamError(f"timeout_s: must be > 0, got {v['timeout_s']}")
    if "startup_timeout_s" in v and not v["startup_timeout_s"] > 0:
        raise ParamError(f"startup_timeout_s: must be > 0, got {v['startup_timeout_s']}")
    if "clock_period_ticks" in v and not 1 <= v["clock_period_ticks"] <= MAX_CLOCK_PERIOD_TICKS:
        raise ParamError(f"clock_period_ticks: must be in 1..{MAX_CLOCK_PERIOD_TICKS}, got {v['clock_period_ticks']}")
    if "lead_ticks" in v and not v.get("clock_period_ticks", 1) <= v["lead_ticks"] <= T.PORT_QOS_DEPTH // 2:
        raise ParamError(f"lead_ticks: must be in clock_period_ticks ({v.get('clock_period_ticks', 1)}).."
                         f"{T.PORT_QOS_DEPTH // 2}, got {v['lead_ticks']}")
    if "loop" in v and v["loop"] not in LOOPS:
        raise ParamError(f"loop: must be waitset, executor or events, got '{v['loop']}'")
    for item in v.get("set", ()):
        if "=" not in item:
            raise ParamError(f"set: '{item}' is not KEY=VALUE")


def check_participant(v: dict) -> None:
    """The parameters of a participant node (``human_period_ticks``, ``human_burst_ticks``, ...)."""
    if "human_topics" in v and v["human_topics"] not in HUMAN_TOPIC_MODES:
        raise ParamError(f"human_topics: must be auto, always or off, got '{v['human_topics']}'")
    if "human_period_ticks" in v and v["human_period_ticks"] < 1:
        raise ParamError(f"human_period_ticks: must be >= 1, got {v['human_period_ticks']}")
    if "human_burst_ticks" in v and not 1 <= v["human_burst_ticks"] <= T.MAX_HUMAN_BURST_TICKS:
        raise ParamError(f"human_burst_ticks: must be in 1..{T.MAX_HUMAN_BURST_TICKS}, got {v['human_burst_ticks']}")


def check_clock(v: dict) -> None:
    """The parameters of ``sim_clock`` (``rtf``, ``status_period_s``, ``start_delay_s``, ``linger_s``,
    ``gate_delay_s``, ``follower_slack_ticks``)."""
    if "rtf" in v and not v["rtf"] >= 0:
        raise ParamError(f"rtf: must be >= 0 (0 = free-running), got {v['rtf']}")
    if "status_period_s" in v and not v["status_period_s"] > 0:
        raise ParamError(f"status_period_s: must be > 0, got {v['status_period_s']}")
    if "start_delay_s" in v and not v["start_delay_s"] >= 0:
        raise ParamError(f"start_delay_s: must be >= 0, got {v['start_delay_s']}")
    if "linger_s" in v and not v["linger_s"] >= 0:
        raise ParamError(f"linger_s: must be >= 0, got {v['linger_s']}")
    if "gate_delay_s" in v and not v["gate_delay_s"] >= 0:
        raise ParamError(f"gate_delay_s: must be >= 0, got {v['gate_delay_s']}")
    if "follower_slack_ticks" in v and not 0 <= v["follower_slack_ticks"] <= T.PORT_QOS_DEPTH // 2:
        raise ParamError(f"follower_slack_ticks: must be in 0..{T.PORT_QOS_DEPTH // 2}, "
                         f"got {v['follower_slack_ticks']}")
