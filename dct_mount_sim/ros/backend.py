"""Where the ROS nodes get their configuration and units from.

A *backend* is a module exposing ``load_config(scenario, overrides, no_mount, vehicle_path)``
and ``build_units(config) -> dict[str, Unit]``, and, for a resolved configuration file (the one
the launcher writes into the run folder, :func:`write_resolved`), ``config_to_mapping(config)``
and ``config_from_mapping(data)``. The default backend ``dct_mount_sim`` is the
real one (``dct_mount_sim.solvers.stability.load_run_config`` and ``dct_mount_sim.cosim.units.build_units``);
``dct_mount_sim.testing.units`` is a physics-free stand-in with the same units and ports
(tests and the middleware-floor benchmark). Nothing here imports rclpy.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from pathlib import Path

import yaml

from .. import safe_yaml
from ..atomic import write_text_atomic
from ..cosim import topology

DEFAULT_BACKEND = "dct_mount_sim"
TESTING_BACKEND = "dct_mount_sim.testing.units"

UNIT_NAMES = ("engine", "driveline", "mount_vehicle", "shift_controller", "driver")
"""Participants of the node set, in launch order."""


class BackendError(ValueError):
    """Bad backend name, scenario, override or communication step (message is one line)."""


@dataclass(frozen=True)
class Backend:
    name: str
    load_config: object
    build_units: object
    n_ticks: object = None
    """``n_ticks(config) -> int`` of the backend (default ``round(duration_s / h_comm_s)``)."""
    to_mapping: object = None
    """``config_to_mapping(config) -> dict`` (plain YAML data) of the backend."""
    from_mapping: object = None
    """``config_from_mapping(data) -> config`` of the backend (ValueError on bad data)."""


def get_backend(name: str = DEFAULT_BACKEND) -> Backend:
    """Import backend ``name`` (a module path, or ``dct_mount_sim`` for the real physics)."""
    if name in ("", DEFAULT_BACKEND):
        # imported here: the physics modules load numba, which a testing-backend run does without
        from dct_mount_sim.cosim import units
        from dct_mount_sim.params.loader import config_from_mapping, config_to_mapping
        from dct_mount_sim.solvers.stability import load_run_config

        return Backend(DEFAULT_BACKEND, load_run_config, units.build_units, units.n_ticks, config_to_mapping,
                       config_from_mapping)
    try:
        mod = importlib.import_module(name)  # a backend named by the caller (module path)
        return Backend(name, mod.load_config, mod.build_units, getattr(mod, "n_ticks", None),
                       getattr(mod, "config_to_mapping", None), getattr(mod, "config_from_mapping", None))
    except (ImportError, AttributeError) as exc:
        raise BackendError(f"backend: cannot load '{name}': {exc}") from None


def load(backend: Backend, scenario: str, overrides=(), no_mount: bool = False,
         vehicle_config: str = "", h_comm_s: float = 0.0):
    """Load and validate the configuration; returns ``(config, units)``.

    Parameters
    ----------
    scenario : str
        Scenario name or YAML path.
    overrides : sequence of str
        ``KEY=VALUE`` overrides.
    no_mount : bool
        Rigid-mount variant.
    vehicle_config : str
        Alternative vehicle YAML ('' = the default one).
    h_comm_s : float
        Communication step in s; 0 keeps the configured ``cosim.h_comm_s``.

    Raises
    ------
    BackendError
        With a one-line message naming the bad input.
    """
    overrides = list(overrides)
    if h_comm_s < 0.0:
        raise BackendError(f"h_comm_s: must be >= 0 (0 = from config), got {h_comm_s}")
    if h_comm_s > 0.0:
        overrides.append(f"cosim.h_comm_s={h_comm_s!r}")
    try:
        config = backend.load_config(scenario, overrides, no_mount, vehicle_config or None)
    except (ValueError, KeyError, TypeError, OSError) as exc:
        raise BackendError(_one_line(exc)) from None
    return config, _units_of(backend, config)


def load_run(backend_name: str, scenario: str, overrides=(), no_mount: bool = False, vehicle_config: str = "",
             h_comm_s: float = 0.0):
    """``(backend, config, units, n_ticks)`` of one run: :func:`load` with the backend named
    ``backend_name``, the topology checked (:func:`check_topology`). BackendError on bad input."""
    be = get_backend(backend_name)
    config, units = load(be, scenario, overrides, no_mount, vehicle_config, h_comm_s)
    check_topology(units)
    return be, config, units, n_ticks(config, be)


def _units_of(backend: Backend, config) -> dict:
    """The backend's units for a loaded ``config`` (its exchange step validated first)."""
    h_ns(config)  # validates
    try:
        return backend.build_units(config)
    except (ValueError, KeyError, TypeError) as exc:
        raise BackendError(f"build_units: {_one_line(exc)}") from None


RESOLVED_HEADER = ("# The configuration of one run, resolved by dct-mount-sim launch: the vehicle parameters\n"
                   "# and the scenario (its base: files merged) with every --set override applied. The nodes\n"
                   "# of the run load this file (parameter config_file) instead of resolving it again.\n")


def write_resolved(path, backend: Backend, config) -> None:
    """Write ``config`` (resolved by ``backend``) to ``path`` atomically: ``backend`` and ``config``
    (the backend's ``config_to_mapping``) as YAML."""
    if backend.to_mapping is None:
        raise BackendError(f"backend: '{backend.name}' has no config_to_mapping (cannot write a resolved "
                           "configuration)")
    doc = {"backend": backend.name, "config": backend.to_mapping(config)}
    # libyaml's emitter where PyYAML has it (the same text, 5x faster than the Python one: 30 ms)
    dumper = getattr(yaml, "CSafeDumper", yaml.SafeDumper)
    text = yaml.dump(doc, Dumper=dumper, sort_keys=False, default_flow_style=None, width=110)
    write_text_atomic(path, RESOLVED_HEADER + text)


def load_resolved(path):
    """``(config, units, n_ticks)`` of a resolved configuration file (:func:`write_resolved`).

    A file this process remembered (:func:`remember_resolved`: the launcher before it forked the
    node) is taken over as it is, so a forked node reads no YAML and builds no units. BackendError
    with a one-line message on a missing, unreadable or invalid file."""
    hit = _RESOLVED.get(str(path))
    if hit is not None:
        return hit
    what = f"config_file: {path}"
    try:
        doc = safe_yaml.load_file(Path(path))
    except FileNotFoundError:
        raise BackendError(f"{what}: file not found") from None
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        raise BackendError(f"{what}: cannot read it ({_one_line(exc)})") from None
    if not isinstance(doc, dict) or not isinstance(doc.get("config"), dict):
        raise BackendError(f"{what}: not a resolved configuration (needs the keys backend and config)")
    be = get_backend(str(doc.get("backend") or DEFAULT_BACKEND))
    if be.from_mapping is None:
        raise BackendError(f"{what}: backend '{be.name}' has no config_from_mapping")
    try:
        config = be.from_mapping(doc["config"])
    except (ValueError, KeyError, TypeError) as exc:
        raise BackendError(f"{what}: {_one_line(exc)}") from None
    units = _units_of(be, config)
    check_topology(units)
    return config, units, n_ticks(config, be)


_RESOLVED: dict = {}


def remember_resolved(path, config, units: dict, n: int) -> None:
    """Keep ``(config, units, n_ticks)`` of the resolved configuration file ``path`` for
    :func:`load_resolved`: the launcher resolves the configuration once and the node processes it
    forks take it over (units are constant; each participant keeps its own state)."""
    _RESOLVED[str(path)] = (config, units, int(n))


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip() or type(exc).__name__
    return " ".join(text.split())


def h_comm_s(config) -> float:
    """Communication step of ``config`` in seconds."""
    return float(config.cosim.h_comm_s)


def h_ns(config) -> int:
    """Communication step in integer nanoseconds (stamps are ``k * h_ns``)."""
    h = h_comm_s(config)
    ns = round(h * 1e9)
    if ns <= 0 or abs(ns - h * 1e9) > 1e-6 * max(1.0, h * 1e9):
        raise BackendError(f"cosim.h_comm_s: must be a positive whole number of nanoseconds, got {h}")
    return ns


def n_ticks(config, backend: Backend | None = None) -> int:
    """Number of ticks of the run: the backend's ``n_ticks(config)`` if it has one (the real
    units add one tick so the lagging mount unit reaches the end), else
    ``round(duration_s / h_comm_s)``; at least 1."""
    if backend is not None and backend.n_ticks is not None:
        n = int(backend.n_ticks(config))
    else:
        n = round(float(config.scenario.duration_s) / h_comm_s(config))
    if n < 1:
        raise BackendError(f"scenario.duration_s: shorter than one tick ({config.scenario.duration_s} s)")
    return int(n)


def check_topology(units: dict) -> None:
    """Every input port has exactly one producer with the same size (BackendError otherwise)."""
    try:
        topology.check_topology(units)
    except topology.TopologyError as exc:
        raise BackendError(str(exc)) from None
