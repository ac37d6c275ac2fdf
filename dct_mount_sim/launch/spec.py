"""The launch specification: one declared parameter table, validated once.

:data:`PARAMS` declares every option of a launch once: its name (the keyword of
:func:`dct_mount_sim.launch.start` and the field of :class:`LaunchSpec`), type, default, help,
its command-line option (``dct-mount-sim launch``) and where its value goes: the launcher
itself, the resolved configuration (``<run dir>/config.resolved.yaml``), or a ROS parameter of
the nodes. From the table come

* the argparse options (:func:`add_arguments`) and the parsed options as a spec (:func:`from_args`);
* the signature of ``start()`` (:func:`signature`) and the spec of a call (:func:`from_call`);
* the node parameters of the run's parameter file (:func:`node_parameters`, :func:`write_params`).

:meth:`LaunchSpec.validate` checks every value once, before anything is started, with a
one-line :class:`LaunchError` that names the option. Nothing here imports rclpy.
"""

from __future__ import annotations

import dataclasses
import inspect
import json
import os
import sys
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path

from dct_mount_sim.atomic import write_text_atomic
from dct_mount_sim.budget import BudgetError, check_launch
from dct_mount_sim.ros import backend as B
from dct_mount_sim.ros import topics as T
from dct_mount_sim.ros.lockstep import DEFAULT_STARTUP_TIMEOUT_S, GATE_DELAY_S
from dct_mount_sim.ros.param_rules import LOOPS, ParamError, check_clock, check_common, check_participant


class LaunchError(ValueError):
    """Invalid launch argument; the message is one line and names the argument."""


RECORDER_NODE = "recorder"
COMFORT_NODE = "comfort"
COMFORT_MIN_RATE_HZ = 1000.0
"""The comfort node weights the acceleration live at this rate or faster (docs/metrics.md)."""
HUMAN_BURST_RECORDING = 50
"""Default ``human_burst_ticks`` of a recorded launch (docs/lockstep.md, "The defaults, and why")."""
SCHED_POLICIES = ("batch", "other")
DEFAULT_SCHED = "batch"
"""Children run under ``SCHED_BATCH`` by default (docs/lockstep.md, "The defaults, and why")."""
DISCOVERY = ("localhost", "subnet")
SPAWN_MODES = ("auto", "fork", "exec")
"""How the children start: ``fork`` (from the launcher, which has imported the modules, resolved
the configuration and loaded the kernels: a child starts in a fraction of a second), ``exec``
(a fresh ``python -m MODULE``), ``auto`` (fork when it is safe: Linux, one thread, no rclpy
loaded in the launcher; else exec)."""

LAYOUTS = {
    "per-node": None,
    "single": (("engine", "driveline", "mount_vehicle", "shift_controller", "driver", "sim_clock"),),
    "plant-control": (("engine", "driveline", "mount_vehicle"), ("shift_controller", "driver", "sim_clock")),
    "units-clock": (("engine", "driveline", "mount_vehicle", "shift_controller", "driver"), ("sim_clock",)),
    "plant-clock": (("engine", "driveline", "mount_vehicle", "sim_clock"), ("shift_controller",), ("driver",)),
    "plant-clock-control": (("engine", "driveline", "mount_vehicle", "sim_clock"), ("shift_controller", "driver")),
}
"""Named layouts: which nodes share a process (``None``: one process per node). The nodes stay
separate nodes (own names, parameters, topics) on one wait loop per process; the recorder always
runs in a process of its own (the bag must survive a crash of the simulation processes)."""
DEFAULT_LAYOUT = "single"

RESOLVED_CONFIG = "config.resolved.yaml"
"""Name of the resolved configuration in the run folder (node parameter ``config_file``)."""
DOMAIN_GATE = "domain_clear"
"""File in the run folder that sim_clock creates once no other node set runs on the domain (node
parameter ``domain_gate``): the participants create their publishers only after it exists."""

# where a value goes: the launcher alone, the resolved configuration, or node parameters
LAUNCHER = "launcher"
CONFIG = "config"
ALL_NODES = "all"
"""The ``/**`` section of the parameter file: every node, the recorder and the comfort node too."""
PARTICIPANTS = "participants"
SIM_CLOCK = "sim_clock"

_REQUIRED = inspect.Parameter.empty


@dataclass(frozen=True)
class Param:
    """One launch option."""

    name: str
    """Keyword of ``start()``, field of :class:`LaunchSpec`."""
    type: type
    """``bool``, ``int``, ``float``, ``str`` or ``list`` (of strings); a None default means optional."""
    default: object
    help: str
    cli: str | None
    """The command-line option (``--rtf``), the positional name (no leading dashes), or None
    (a keyword of ``start()`` only)."""
    to: str = LAUNCHER
    """:data:`LAUNCHER`, :data:`CONFIG`, or the node section(s) receiving it: :data:`ALL_NODES`,
    :data:`PARTICIPANTS`, :data:`SIM_CLOCK`."""
    node_param: str = ""
    """Name of the ROS parameter ('' = :attr:`name`)."""
    example: object = None
    """A valid value other than the default (argparse ``metavar`` for lists; used by the tests)."""
    choices: tuple = ()
    dest: str = ""
    """The argparse destination ('' = :attr:`name`); a ``--no-...`` flag of a True default stores False."""
    api: bool = True
    """A keyword of ``start()`` (False: the CLI's own, like ``--json``)."""
    positional: bool = False
    """Positional in ``start()`` (in table order) as well as by keyword."""
    hidden: bool = False

    @property
    def ros_name(self) -> str:
        return self.node_param or self.name


PARAMS: tuple[Param, ...] = (
    Param("scenario", str, _REQUIRED, "scenario name (config/scenarios) or scenario YAML path", "scenario",
          to=CONFIG, example="shift", positional=True),
    Param("single_process", bool, False, "all nodes in one process (--layout single)", "--single-process",
          example=True, positional=True),
    Param("rtf", float, 0.0, "real-time factor target: 1.0 = wall real time, 0 = free-running (default)", "--rtf",
          to=SIM_CLOCK, example=1.0, positional=True),
    Param("record_dir", str, None, "recording folder (default bags/<scenario>-<YYYYmmdd-HHMMSS>)", "--record-dir",
          example="bags/x", positional=True),
    Param("no_mount", bool, False, "rigid-mount variant", "--no-mount", to=CONFIG, example=True, positional=True),
    Param("overrides", list, (), "config override (repeatable), e.g. --set scenario.duration_s=1.0", "--set",
          to=CONFIG, example=["scenario.duration_s=0.3"], positional=True),
    Param("without", list, (), "do not start NODE (e.g. shift_controller): an external node fills its slot",
          "--without", to=SIM_CLOCK, node_param="external", example=["shift_controller"], positional=True),
    Param("domain_id", int, None, "ROS_DOMAIN_ID (default: env or 1+pid%%100)", "--domain-id", example=7,
          positional=True),
    Param("discovery", str, "localhost", "ROS_AUTOMATIC_DISCOVERY_RANGE (default localhost)", "--discovery",
          choices=DISCOVERY, example="subnet", positional=True),
    Param("timeout_s", float, 10.0, "lockstep timeout in wall s, from the grant of tick 0 on (default 10)",
          "--timeout", to=ALL_NODES, example=30.0, positional=True),
    Param("record", bool, True, "do not start the recorder", "--no-record", dest="no_record", example=False),
    Param("wait_for", list, (), "before tick 0, wait (up to the start-up timeout) until TOPIC has a subscriber, "
          "e.g. a viewer's bridge on /vehicle/jerk (repeatable)", "--wait-for", example=["/vehicle/jerk"]),
    Param("backend", str, B.DEFAULT_BACKEND, "module giving load_config and build_units", "--backend",
          to=CONFIG, example=B.TESTING_BACKEND, hidden=True),
    Param("vehicle_config", str, "", "alternative vehicle YAML", "--vehicle-config", to=CONFIG,
          example="vehicle.yaml"),
    Param("h_comm_s", float, 0.0, "communication step in s (default: cosim.h_comm_s)", "--h-comm", to=CONFIG,
          example=0.002),
    Param("lead_ticks", int, T.DEFAULT_LEAD_TICKS,
          f"lockstep lead past /clock (1 = clock-gated; default {T.DEFAULT_LEAD_TICKS})", "--lead-ticks",
          to=ALL_NODES, example=T.DEFAULT_LEAD_TICKS + 1),
    Param("clock_period_ticks", int, T.DEFAULT_CLOCK_PERIOD_TICKS,
          f"publish /clock every N ticks (default {T.DEFAULT_CLOCK_PERIOD_TICKS})", "--clock-period-ticks",
          to=ALL_NODES, example=T.DEFAULT_CLOCK_PERIOD_TICKS - 1),
    Param("human_period_ticks", int, 1, "publish the human-facing topics every N ticks (default 1)",
          "--human-period-ticks", to=PARTICIPANTS, example=10),
    Param("human_burst_ticks", int, None,
          f"publish the human-facing messages of N ticks together (default: {HUMAN_BURST_RECORDING} when "
          "recording, else 1; log times up to N ticks late: docs/lockstep.md)", "--human-burst-ticks",
          to=PARTICIPANTS, example=5),
    Param("sched", str, DEFAULT_SCHED,
          f"Linux scheduling policy of the node processes (default {DEFAULT_SCHED}: a waking thread does not "
          "preempt a running one; docs/lockstep.md)", "--sched", choices=SCHED_POLICIES, example="other"),
    Param("loop", str, "waitset", "wait loop of every node: waitset, executor or events", None, to=ALL_NODES,
          choices=LOOPS, example="executor"),
    Param("keep_run_dir", bool, False, "keep the run folder (params, logs, results)", "--keep-run-dir",
          example=True),
    Param("bags_root", str, "bags", "parent of the default recording folder", None, example="elsewhere"),
    Param("record_pace", bool, True, "run the recorder through dct_mount_sim.ros.recorder_driver and let "
          "sim_clock keep pace with it (complete recordings); False = plain recorder node", None, example=False),
    Param("recorder_feed", bool, True, f"the recorder takes the human-facing messages from {T.FEED_TOPIC} (one "
          "message per burst and node), and their own topics are published only while someone else subscribes; "
          "False = the recorder subscribes to every human-facing topic (docs/lockstep.md)", None, to=PARTICIPANTS,
          example=False),
    Param("command_status", bool, None, "participants report rejected / stale / wrong-frame inputs on "
          "/sim/status (None = the node default)", None, to=PARTICIPANTS, example=False),
    Param("comfort", bool, False, "also run the comfort node: live driveability values on /vehicle/comfort "
          "every 0.1 s of sim time (docs/metrics.md)", "--comfort", example=True),
    Param("python", str, None, "interpreter of the children (default sys.executable)", None,
          example=sys.executable),
    Param("startup_timeout_s", float, DEFAULT_STARTUP_TIMEOUT_S,
          "start-up timeout in wall s: every node warmed up (numba kernels loaded or compiled) and ready before "
          f"tick 0 (default {DEFAULT_STARTUP_TIMEOUT_S:g})", "--startup-timeout", to=ALL_NODES, example=60.0),
    Param("warm_up", bool, True, "with a cold numba cache, compile the kernels in the launcher first", None,
          example=False),
    Param("spawn", str, "auto", "how the node processes start: fork from the launcher (configuration resolved "
          "and kernels loaded once), exec (fresh interpreters), auto (fork where safe; default)", "--spawn",
          choices=SPAWN_MODES, example="exec"),
    Param("layout", str, None, f"which nodes share a process: {', '.join(LAYOUTS)} (default {DEFAULT_LAYOUT}), "
          "or groups like engine+driveline+mount_vehicle,shift_controller+driver+sim_clock; the recorder "
          "always has its own process", "--layout", example="plant-control"),
    Param("t_command", float, None, "start of the launch command on the time.monotonic() scale, the origin of "
          "startup_s (default: the call of start)", None, example=0.0),
    Param("json_path", str, None, "write the run result JSON (scenario, mount, sim/wall time, metrics, rtf, "
          "recording)", "--json", example="run.json", api=False),
)
"""Every option of a launch, in the order of ``start()``'s parameters."""

PARAM_BY_NAME = {p.name: p for p in PARAMS}


def _spec_fields():
    out = []
    for p in PARAMS:
        if p.default is _REQUIRED:
            out.append((p.name, p.type))
        else:
            out.append((p.name, object, dataclasses.field(default=p.default)))
    return out


def _validate(self) -> None:
    """Check and normalise every value (types, ranges, names); a one-line LaunchError naming the
    option on the first bad one. Needs no file and starts nothing; :func:`resolve` checks
    what needs the loaded configuration."""
    for p in PARAMS:
        setattr(self, p.name, _coerce(p, getattr(self, p.name)))
    for w in self.without:
        if w not in B.UNIT_NAMES:
            raise LaunchError(f"without: unknown node '{w}' (choose from {', '.join(B.UNIT_NAMES)})")
    if self.human_burst_ticks is None:
        self.human_burst_ticks = HUMAN_BURST_RECORDING if self.record else 1
    # the values the nodes receive, by the nodes' own rules
    node_values = {to: {p.ros_name: getattr(self, p.name) for p in PARAMS if p.to == to}
                   for to in (ALL_NODES, PARTICIPANTS, SIM_CLOCK)}
    try:
        check_common(node_values[ALL_NODES])
        check_participant(node_values[PARTICIPANTS])
        check_clock(node_values[SIM_CLOCK])
    except ParamError as exc:
        raise LaunchError(str(exc)) from None
    if self.layout is not None and self.single_process and self.layout != "single":
        raise LaunchError(f"layout: '{self.layout}' contradicts single_process")
    if self.spawn == "fork" and not fork_is_safe():
        raise LaunchError("spawn: fork is unsafe here (threads running or rclpy loaded); use auto or exec")
    if self.domain_id is None:
        self.domain_id = default_domain_id()
    if not 0 <= self.domain_id <= 232:
        raise LaunchError(f"domain_id: must be in 0..232, got {self.domain_id}")
    for o in self.overrides:
        if "=" not in o:
            raise LaunchError(f"--set {o}: expected KEY=VALUE")
    for t in self.wait_for:
        if not t.startswith("/") or any(c.isspace() for c in t):
            raise LaunchError(f"wait_for: '{t}' is not an absolute topic name (e.g. /vehicle/jerk)")
    if self.h_comm_s < 0.0:
        raise LaunchError(f"h_comm_s: must be >= 0 (0 = from config), got {self.h_comm_s}")
    if self.comfort and "mount_vehicle" in self.without:
        raise LaunchError("comfort: needs the mount_vehicle node (it publishes /vehicle/accel); "
                          "drop --without mount_vehicle")


def _node_names(self) -> list[str]:
    """The nodes this launch starts (participants not in ``without``, then ``sim_clock``)."""
    return [u for u in B.UNIT_NAMES if u not in self.without] + ["sim_clock"]


def _groups(self) -> tuple[tuple[str, ...], ...]:
    """The process groups (:func:`parse_layout` of ``layout``, ``single`` with ``single_process``)."""
    return parse_layout(self.layout or ("single" if self.single_process else DEFAULT_LAYOUT), self.node_names())


def _forking(self) -> bool:
    """The children are forked from the launcher (``spawn``, :func:`fork_is_safe`)."""
    return self.spawn == "fork" or (self.spawn == "auto" and self.python is None and fork_is_safe())


LaunchSpec = dataclasses.make_dataclass(
    "LaunchSpec", _spec_fields(),
    namespace={"validate": _validate, "node_names": _node_names, "groups": _groups, "forking": _forking,
               "__doc__": "The options of one launch: one field per entry of :data:`PARAMS`."})
LaunchSpec.__module__ = __name__


def _coerce(p: Param, value):
    """``value`` as the type of ``p`` (None stays None where the default is None)."""
    if value is None and p.default is None:
        return None
    if p.type is list:
        if isinstance(value, str) or not hasattr(value, "__iter__"):
            raise LaunchError(f"{p.name}: expected a list of strings, got {value!r}")
        return tuple(str(v) for v in value)
    if p.type is bool:
        if not isinstance(value, (bool, int)) or value not in (0, 1):
            raise LaunchError(f"{p.name}: expected true or false, got {value!r}")
        return bool(value)
    if p.type is float:
        if isinstance(value, bool):
            raise LaunchError(f"{p.name}: expected a number, got {value!r}")
        try:
            value = float(value)
        except (TypeError, ValueError):
            raise LaunchError(f"{p.name}: expected a number, got {value!r}") from None
    elif p.type is int:
        if isinstance(value, bool) or not isinstance(value, int) and not (
                isinstance(value, float) and value.is_integer()):
            raise LaunchError(f"{p.name}: expected an integer, got {value!r}")
        value = int(value)
    elif p.type is str:
        if not isinstance(value, (str, os.PathLike)):
            raise LaunchError(f"{p.name}: expected a string, got {value!r}")
        value = os.fspath(value)
    if p.choices and value not in p.choices:
        raise LaunchError(f"{p.name}: must be one of {', '.join(p.choices)}, got '{value}'")
    return value


def fork_is_safe() -> bool:
    """Forking is safe from a single-threaded launcher that has not loaded rclpy (DDS threads)."""
    import threading

    return (hasattr(os, "fork") and sys.platform.startswith("linux") and threading.active_count() == 1
            and "rclpy" not in sys.modules and "distributed" not in sys.modules)


def default_domain_id() -> int:
    """``ROS_DOMAIN_ID`` from the environment, else 1 + pid % 100 (keeps parallel runs apart)."""
    env = os.environ.get("ROS_DOMAIN_ID")
    if env:
        try:
            return int(env)
        except ValueError:
            raise LaunchError(f"ROS_DOMAIN_ID: not an integer: '{env}'") from None
    return 1 + os.getpid() % 100


def parse_layout(text: str, names) -> tuple[tuple[str, ...], ...]:
    """Process groups for the started ``names`` from a layout name of :data:`LAYOUTS` or a
    spec ``a+b,c,d+e`` (``+`` joins nodes in one process, ``,`` separates processes; a node not
    named runs alone). A named layout skips nodes that are not started (``without``)."""
    names = list(names)
    if text in LAYOUTS:
        groups = LAYOUTS[text]
        if groups is None:
            return tuple((n,) for n in names)
        out = [tuple(n for n in g if n in names) for g in groups]
        return tuple(g for g in out if g)
    groups, seen = [], set()
    for part in str(text).split(","):
        g = tuple(n.strip() for n in part.split("+") if n.strip())
        if not g:
            raise LaunchError(f"layout: empty process group in '{text}'")
        for n in g:
            if n == RECORDER_NODE:
                raise LaunchError("layout: the recorder always runs in its own process")
            if n not in names:
                known = ", ".join(names)
                raise LaunchError(f"layout: '{n}' is not a started node (choose from {known}; "
                                  f"or a layout name: {', '.join(LAYOUTS)})")
            if n in seen:
                raise LaunchError(f"layout: '{n}' is named twice")
            seen.add(n)
        groups.append(g)
    groups += [(n,) for n in names if n not in seen]
    return tuple(groups)


# -- the configuration -------------------------------------------------------------------------
@dataclass(frozen=True)
class Resolved:
    """The configuration of a launch, resolved once by the launcher."""

    backend: B.Backend
    config: object
    units: dict
    n_ticks: int


def resolve(spec) -> Resolved:
    """Load the vehicle parameters and the scenario of a validated ``spec`` with its overrides,
    build the units and check what needs them (topology, the comfort node's rate, the output
    budget of results and bag); LaunchError with the backend's one-line message."""
    try:
        be, config, units, ticks = B.load_run(spec.backend, spec.scenario, spec.overrides, spec.no_mount,
                                              spec.vehicle_config, spec.h_comm_s)
    except B.BackendError as exc:
        raise LaunchError(str(exc)) from None
    if spec.comfort:
        rate = 1.0 / (B.h_comm_s(config) * spec.human_period_ticks)
        if rate < COMFORT_MIN_RATE_HZ - 1e-6:
            raise LaunchError(f"comfort: /vehicle/accel at {rate:g} Hz (--human-period-ticks "
                              f"{spec.human_period_ticks}); the live weighting needs >= {COMFORT_MIN_RATE_HZ:g} Hz")
    # a run whose results or bag would not fit is refused before any process starts
    target = (Path(spec.record_dir) if spec.record_dir else Path(spec.bags_root) / "x") if spec.record else None
    try:
        check_launch(config, units, ticks, target, spec.human_period_ticks)
    except BudgetError as exc:
        raise LaunchError(str(exc)) from None
    return Resolved(be, config, units, ticks)


def recording_folder(spec, config) -> str | None:
    """The absolute recording folder of a recorded launch (``record_dir``, else
    ``<bags_root>/<scenario>-<YYYYmmdd-HHMMSS>``), checked to be absent or an empty folder."""
    if not spec.record:
        return None
    if spec.record_dir:
        bag = Path(spec.record_dir)
    else:
        bag = Path(spec.bags_root) / f"{config.scenario.name}-{datetime.now().strftime('%Y%m%d-%H%M%S')}"
    if bag.exists() and not bag.is_dir():
        raise LaunchError(f"record_dir: '{bag}' exists and is not a folder")
    if bag.exists() and any(bag.iterdir()):
        raise LaunchError(f"record_dir: '{bag}' exists and is not empty")
    bad_parent = next((p for p in bag.resolve().parents if p.exists() and not p.is_dir()), None)
    if bad_parent is not None:
        raise LaunchError(f"record_dir: '{bag}': '{bad_parent}' is not a folder")
    return str(bag.resolve())


# -- start() -----------------------------------------------------------------------------------
def signature() -> inspect.Signature:
    """``start(scenario, single_process=False, ..., timeout_s=10.0, *, record=True, ...)``."""
    params = []
    for p in PARAMS:
        if not p.api:
            continue
        kind = inspect.Parameter.POSITIONAL_OR_KEYWORD if p.positional else inspect.Parameter.KEYWORD_ONLY
        params.append(inspect.Parameter(p.name, kind, default=p.default))
    return inspect.Signature(params)


def from_call(*args, **kwargs) -> LaunchSpec:
    """The spec of a ``start(*args, **kwargs)`` call (TypeError for an unknown keyword)."""
    bound = signature().bind(*args, **kwargs)
    return LaunchSpec(**bound.arguments)


# -- command line ------------------------------------------------------------------------------
def add_arguments(parser):
    """Add one argparse option per :data:`PARAMS` entry with a ``cli``; returns ``parser``."""
    import argparse

    for p in PARAMS:
        if p.cli is None:
            continue
        helptext = argparse.SUPPRESS if p.hidden else p.help
        if not p.cli.startswith("-"):
            parser.add_argument(p.cli, help=helptext)
            continue
        dest = p.dest or p.name
        if p.type is bool:
            parser.add_argument(p.cli, dest=dest, action="store_false" if p.default and not p.dest else "store_true",
                                help=helptext)
        elif p.type is list:
            parser.add_argument(p.cli, dest=dest, action="append", default=[],
                                metavar="KEY=VALUE" if p.name == "overrides" else "NODE", help=helptext)
        else:
            kw = {"choices": p.choices} if p.choices else {}
            if p.name == "json_path":
                kw["metavar"] = "FILE"
            parser.add_argument(p.cli, dest=dest, type=p.type, default=p.default, help=helptext, **kw)
    return parser


def from_args(args) -> LaunchSpec:
    """The spec of parsed options (argparse namespace of :func:`add_arguments`); options of
    ``start()`` without a CLI option keep their defaults."""
    values = {}
    for p in PARAMS:
        if p.cli is None:
            continue
        v = getattr(args, p.dest or p.name if p.cli.startswith("-") else p.cli)
        if p.dest and p.type is bool:  # --no-record stores no_record
            v = not v
        values[p.name] = v
    return LaunchSpec(**values)


# -- node parameters ---------------------------------------------------------------------------
def node_parameters(spec: LaunchSpec, run_dir: Path, recording_path: str | None,
                    recorded_topics: dict) -> tuple[dict, dict[str, dict]]:
    """``(common, per_node)`` ROS parameters of a validated ``spec`` for the run folder ``run_dir``:
    the table's node entries plus what the launcher derives (results folder, the resolved
    configuration, recorder and comfort wiring)."""
    common = {"config_file": str(run_dir / RESOLVED_CONFIG), "use_sim_time": True,
              "domain_gate": str(run_dir / DOMAIN_GATE)}
    participants = [u for u in B.UNIT_NAMES if u not in spec.without]
    # with the feed the recorder does not subscribe to the human-facing topics: they are published
    # while someone else does ("auto"), and from tick 0 on for a node whose topic tick 0 waits for
    fed = spec.record and spec.recorder_feed
    waited = {h.unit for h in T.HUMAN_TOPICS if h.topic in spec.wait_for}
    per_node = {u: {"results_dir": str(run_dir / "results"),
                    "human_topics": "always" if (spec.record and not fed) or u in waited else "auto",
                    "wait_for_recorder": bool(spec.record)}
                for u in participants}
    # with localhost discovery the launcher's domain lock (launch.domain_lock) has decided that no
    # other node set runs here: the gate opens on sim_clock's first check
    clock = {"summary_file": str(run_dir / "sim_clock_summary.json"),
             "gate_delay_s": 0.0 if spec.discovery == "localhost" else GATE_DELAY_S}
    for p in PARAMS:
        v = getattr(spec, p.name)
        if p.to in (LAUNCHER, CONFIG) or v is None:
            continue
        v = list(v) if isinstance(v, tuple) else v
        if p.to == ALL_NODES:
            common[p.ros_name] = v
        elif p.to == PARTICIPANTS:
            for u in participants:
                per_node[u][p.ros_name] = v
        elif p.to == SIM_CLOCK and v != []:
            clock[p.ros_name] = v
    per_node["sim_clock"] = clock
    if spec.comfort:
        per_node["mount_vehicle"]["human_topics"] = "always"  # from tick 0, not from the next 100-tick check
        clock["followers"] = [COMFORT_NODE]
        clock["start_delay_s"] = 0.2
    # tick 0 waits for the asked-for listeners (a viewer) and for the recorder's subscriptions
    # the human-facing topics of the nodes the launcher starts (an outside node's own are subscribed)
    ours = {h.topic for h in T.HUMAN_TOPICS if h.unit in participants}
    # and the command topics of a launched controller (an outside one's are subscribed)
    commanders = {u for (u, _port) in T.COMMAND_PORTS if u in participants}
    ours |= {topic for (u, _port), (topic, _f, _n) in T.COMMAND_PORTS.items() if u in commanders}
    fed_topics = [t for t in recorded_topics if t in ours] if fed else []
    if fed:
        for u in commanders:
            per_node[u]["feed_commands"] = True
    waits = set(spec.wait_for) | ({t for t in recorded_topics if t != T.STATUS_TOPIC and t not in fed_topics}
                                  if spec.record else set())
    if fed_topics:
        waits.add(T.FEED_TOPIC)
    if waits:
        clock["wait_for_subscribers"] = sorted(waits)
    if spec.record:
        clock["start_delay_s"] = 0.2
        if spec.record_pace:
            clock["followers"] = [RECORDER_NODE] + clock.get("followers", [])
            clock["follower_slack_ticks"] = follower_slack(spec)
        per_node[RECORDER_NODE] = {"topics": list(recorded_topics), "topic_types": list(recorded_topics.values()),
                                   **({"fed_topics": fed_topics} if fed_topics else {}),
                                   "output_dir": str(Path(recording_path).parent),
                                   "bag_name": Path(recording_path).name}
    return common, per_node


FOLLOWER_SLACK_TICKS = 300
"""How far ``/clock`` may run ahead of the recorder's progress in a recorded launch (at most)."""


def follower_slack(spec: LaunchSpec) -> int:
    """``follower_slack_ticks`` of a recorded launch: :data:`FOLLOWER_SLACK_TICKS`, less where the
    recorder's feed history could not hold it. The participants then run up to ``lead_ticks`` plus
    this ahead of the bag; half the feed's keep-last history (``FEED_QOS_DEPTH`` messages of
    ``human_burst_ticks`` ticks) stays free, and the port topics keep 1000 ticks."""
    room = T.FEED_QOS_DEPTH * spec.human_burst_ticks // 2 - spec.lead_ticks
    return max(0, min(FOLLOWER_SLACK_TICKS, room, T.PORT_QOS_DEPTH // 2 - spec.lead_ticks))


def recorded_topics(spec: LaunchSpec) -> dict:
    """Topic -> type of everything the recorder of this launch records."""
    topics = T.recorded_topics()
    if spec.comfort:
        topics[T.COMFORT_TOPIC] = T.DIAGNOSTIC_ARRAY
    return topics


def _yaml_value(v) -> str:
    return json.dumps(v)  # JSON scalars and lists are valid YAML flow values


def write_params(path: Path, common: dict, per_node: dict[str, dict]) -> None:
    """Write a ROS 2 parameter file (atomically): ``/**`` section from ``common``, then one per node."""
    lines = ["/**:", "  ros__parameters:"]
    lines += [f"    {k}: {_yaml_value(v)}" for k, v in common.items()]
    for node, params in per_node.items():
        if not params:
            continue
        lines += [f"/{node}:", "  ros__parameters:"]
        lines += [f"    {k}: {_yaml_value(v)}" for k, v in params.items()]
    write_text_atomic(path, "\n".join(lines) + "\n")
