"""Load ``config/vehicle.yaml`` and a scenario YAML into a frozen :class:`Config`.

Every value is type-checked against the dataclass field it fills; unknown or misspelled keys,
wrong types and non-physical values raise :class:`ConfigError` with a one-line message that
names the key and the reason.
"""

from __future__ import annotations

import dataclasses
import math
import sys
import typing
from pathlib import Path

import yaml

from .. import safe_yaml
from ..errors import ConfigError
from . import schema
from .schema import Config

VEHICLE_SECTIONS = ("engine", "driveline", "clutch", "gears", "mount", "vehicle", "solver", "cosim")
SCENARIO_SECTIONS = ("initial", "controller", "driver")


def config_dir() -> Path:
    """Directory holding ``vehicle.yaml`` and ``scenarios/`` (source tree or installed share)."""
    here = Path(__file__).resolve().parents[2] / "config"
    if (here / "vehicle.yaml").is_file():
        return here
    shared = Path(sys.prefix) / "share" / "dct_mount_sim" / "config"
    if (shared / "vehicle.yaml").is_file():
        return shared
    raise ConfigError(f"config: cannot find vehicle.yaml in {here} or {shared}")


def available_scenarios() -> list[str]:
    return sorted(p.stem for p in (config_dir() / "scenarios").glob("*.yaml"))


def _read_yaml(path: Path, what: str) -> dict:
    try:
        data = safe_yaml.load_file(path)
    except FileNotFoundError:
        raise ConfigError(f"{what}: file not found: {path}") from None
    except IsADirectoryError:
        raise ConfigError(f"{what}: {path} is a folder, not a YAML file") from None
    except OSError as exc:
        raise ConfigError(f"{what}: cannot read {path} ({exc.strerror or type(exc).__name__})") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{what}: {path} is not UTF-8 text (byte {exc.start})") from None
    except safe_yaml.YamlLimitError as exc:
        raise ConfigError(f"{what}: refused YAML in {path} ({exc})") from None
    except yaml.YAMLError as exc:
        line = getattr(getattr(exc, "problem_mark", None), "line", None)
        where = f" line {line + 1}" if line is not None else ""
        raise ConfigError(f"{what}: invalid YAML in {path}{where}") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{what}: {path} must hold a mapping")
    return data


def _strip_sources(node, prefix: str, sources: list):
    """Turn ``{value: v, source: s}`` leaves into ``v`` (recording the sources)."""
    if isinstance(node, dict):
        if "value" in node and set(node) <= {"value", "source"}:
            sources.append((prefix, str(node.get("source", ""))))
            return node["value"]
        return {k: _strip_sources(v, f"{prefix}.{k}" if prefix else k, sources) for k, v in node.items()}
    return node


def _convert(value, tp, key: str):
    """Convert a YAML value to the annotated type ``tp`` or raise ConfigError."""
    origin = typing.get_origin(tp)
    if tp is float:
        if isinstance(value, str):  # PyYAML reads '2.0e8' (no exponent sign) as a string; '1/3' a fraction
            try:
                if value.count("/") == 1:
                    num, den = (float(v) for v in value.split("/"))
                    value = num / den
                else:
                    value = float(value)
            except (ValueError, ZeroDivisionError):
                raise ConfigError(f"{key}: expected a number, got {value!r}") from None
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{key}: expected a number, got {value!r}")
        v = float(value)
        if not math.isfinite(v):
            raise ConfigError(f"{key}: must be finite, got {value!r}")
        return v
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or int(value) != value:
            raise ConfigError(f"{key}: expected an integer, got {value!r}")
        return int(value)
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{key}: expected a string, got {value!r}")
        return value
    if origin is tuple:
        args = typing.get_args(tp)
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{key}: expected a list, got {value!r}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(v, args[0], f"{key}[{i}]") for i, v in enumerate(value))
        if len(args) != len(value):
            raise ConfigError(f"{key}: expected {len(args)} items, got {len(value)}")
        return tuple(_convert(v, a, f"{key}[{i}]") for i, (v, a) in enumerate(zip(value, args, strict=True)))
    if dataclasses.is_dataclass(tp):
        return _build(tp, value, key)
    raise ConfigError(f"{key}: unsupported type {tp}")  # pragma: no cover


def _build(cls, data, key: str):
    if not isinstance(data, dict):
        raise ConfigError(f"{key}: expected a mapping, got {data!r}")
    hints = typing.get_type_hints(cls, vars(schema))
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        near = _closest(unknown[0], list(fields))
        hint = f" (did you mean '{near}'?)" if near else ""
        raise ConfigError(f"{key}.{unknown[0]}: unknown key{hint}")
    kwargs = {}
    for name, f in fields.items():
        sub = f"{key}.{name}" if key else name
        if name in data:
            kwargs[name] = _convert(data[name], hints[name], sub)
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            raise ConfigError(f"{sub}: missing key")
    return cls(**kwargs)


def _closest(word: str, choices: list[str]) -> str | None:
    import difflib

    m = difflib.get_close_matches(word, choices, n=1, cutoff=0.6)
    return m[0] if m else None


def _set_path(tree: dict, path: list[str], value, full: str):
    node = tree
    for i, part in enumerate(path[:-1]):
        if not isinstance(node, dict) or part not in node:
            raise ConfigError(f"{full}: unknown key '{'.'.join(path[: i + 1])}'")
        node = node[part]
    if not isinstance(node, dict):
        raise ConfigError(f"{full}: '{'.'.join(path[:-1])}' is not a section")
    node[path[-1]] = value


def split_assignment(text: str, option: str, error: type[Exception] = ConfigError,
                     expected: str = "KEY=VALUE") -> tuple[str, str]:
    """``KEY=REST`` of option ``option`` -> ``(KEY, REST)``; ``error`` names the option otherwise.

    The splitter of ``--set`` and of the studies' ``--vary`` (:mod:`dct_mount_sim.studies.keys`).
    """
    if "=" not in text:
        raise error(f"{option} {text}: expected {expected}")
    key, raw = text.split("=", 1)
    key = key.strip()
    if not key:
        raise error(f"{option} {text}: empty key")
    return key, raw


def parse_override(text: str) -> tuple[str, object]:
    """Split ``KEY=VALUE`` (VALUE parsed as YAML) or raise ConfigError."""
    key, raw = split_assignment(text, "--set")
    try:
        value = safe_yaml.load_text(raw) if raw.strip() else None
    except yaml.YAMLError:
        raise ConfigError(f"--set {key}: cannot parse value {raw!r}") from None
    if value is None:
        raise ConfigError(f"--set {key}: empty value")
    return key, value


def read_scenario(path: Path, _chain: tuple = ()) -> dict:
    """The scenario mapping of ``path`` with its ``base:`` resolved.

    ``base: FILE`` (a path relative to the scenario file or, failing that, to the project's
    ``config/scenarios/``, e.g. ``base/launch.yaml``) names a scenario fragment the file builds
    on: top-level keys of the file replace the base's, and a section given in both (``initial``,
    ``controller``, ``driver``, ``events``) is merged key by key, the file's keys winning. A base
    may have a base of its own; a cycle is an error.
    """
    name = path.stem
    scen = _read_yaml(path, f"scenario {name}")
    base = scen.pop("base", None)
    if base is None:
        return scen
    if not isinstance(base, str) or not base.strip():
        raise ConfigError(f"scenario {name}: base: must be the path of a scenario YAML file, got {base!r}")
    bpath = path.parent / base
    if not bpath.is_file() and (config_dir() / "scenarios" / base).is_file():
        bpath = config_dir() / "scenarios" / base  # a copied template keeps finding the shipped base
    if bpath.resolve() in _chain + (path.resolve(),):
        raise ConfigError(f"scenario {name}: base: {base} includes itself (a cycle of base files)")
    if not bpath.is_file():
        raise ConfigError(f"scenario {name}: base: file not found: {bpath}")
    merged = read_scenario(bpath, _chain + (path.resolve(),))
    for key, value in scen.items():
        if isinstance(value, dict) and isinstance(merged.get(key), dict):
            merged[key] = {**merged[key], **value}
        else:
            merged[key] = value
    return merged


def scenario_files(path: Path) -> list[Path]:
    """``path`` and the base files it builds on (in that order)."""
    out = [path]
    while True:
        try:
            base = safe_yaml.load_file(out[-1]).get("base")
        except Exception:  # noqa: BLE001 - read_scenario reports the problem
            return out
        if not isinstance(base, str):
            return out
        nxt = out[-1].parent / base
        if not nxt.is_file() and (config_dir() / "scenarios" / base).is_file():
            nxt = config_dir() / "scenarios" / base
        if nxt in out:
            return out
        out.append(nxt)


def resolve_scenario_path(scenario: str) -> Path:
    p = Path(scenario)
    if p.suffix in (".yaml", ".yml"):
        if not p.is_file():
            raise ConfigError(f"scenario: file not found: {scenario}")
        return p
    cand = config_dir() / "scenarios" / f"{scenario}.yaml"
    if not cand.is_file():
        raise ConfigError(f"scenario: unknown scenario '{scenario}' (available: {', '.join(available_scenarios())})")
    return cand


def load_config(scenario: str, overrides=(), no_mount: bool = False, vehicle_path: str | None = None) -> Config:
    """Load the vehicle parameters and a scenario, apply ``--set`` overrides, validate.

    Parameters
    ----------
    scenario : str
        Scenario name (``start``, ``shift``, ``tip_in_out``) or a path to a scenario YAML.
    overrides : iterable of str
        ``KEY=VALUE`` strings. Vehicle keys are ``section.key`` (``mount.stiffness_scale=3``,
        ``mount.left.damping_n_s_per_m=[400,600,500]``, ``solver.step_s=2e-5``); scenario keys
        are ``scenario.duration_s``, ``initial.*``, ``controller.*``, ``driver.pedal`` and
        ``events.NAME=[t0, t1]``.
    no_mount : bool
        Rigid-mount variant (powertrain fixed to the body).
    vehicle_path : str, optional
        Alternative vehicle YAML.
    """
    sources: list = []
    vpath = Path(vehicle_path) if vehicle_path else config_dir() / "vehicle.yaml"
    vehicle = _strip_sources(_read_yaml(vpath, "vehicle_config"), "", sources)
    spath = resolve_scenario_path(scenario)
    scen = read_scenario(spath)
    for o in overrides:
        key, value = parse_override(o)
        parts = key.split(".")
        if parts[0] in VEHICLE_SECTIONS:
            if len(parts) < 2:
                raise ConfigError(f"{key}: give section.key")
            _set_path(vehicle, parts, value, key)
            # a user-given override must name an existing key (catch misspellings early)
            node = vehicle
            for part in parts[:-1]:
                node = node[part]
        elif parts[0] == "scenario" and len(parts) == 2:
            scen[parts[1]] = value
        elif parts[0] in SCENARIO_SECTIONS and len(parts) == 2:
            scen.setdefault(parts[0], {})[parts[1]] = value
        elif parts[0] == "events" and len(parts) == 2:
            scen.setdefault("events", {})[parts[1]] = value
        else:
            near = _closest(parts[0], list(VEHICLE_SECTIONS + SCENARIO_SECTIONS + ("scenario", "events")))
            hint = f" (did you mean '{near}'?)" if near else ""
            raise ConfigError(f"{key}: unknown key{hint}")
    unknown = sorted(set(vehicle) - set(VEHICLE_SECTIONS))
    if unknown:
        raise ConfigError(f"{unknown[0]}: unknown section in vehicle config")
    sections = {name: _build(getattr(schema, cls), vehicle.get(name), name) for name, cls in (
        ("engine", "EngineParams"), ("driveline", "DrivelineParams"), ("clutch", "ClutchParams"),
        ("gears", "GearParams"), ("mount", "MountParams"), ("vehicle", "VehicleParams"),
        ("solver", "SolverParams"), ("cosim", "CosimParams"))}
    scenario_obj = _build_scenario(scen, spath.stem)
    cfg = Config(**sections, scenario=scenario_obj, mount_mode="rigid" if no_mount else "6dof",
                 sources=tuple(sources))
    from .validate import validate

    validate(cfg)
    return cfg


def config_to_mapping(cfg: Config) -> dict:
    """``cfg`` as plain YAML data (mappings, lists, numbers, strings): the resolved configuration of a
    run, with every override applied and the scenario's ``base:`` files merged. Floats keep every
    bit through ``yaml.safe_dump`` (``repr``) and :func:`config_from_mapping`."""
    def plain(v):
        if isinstance(v, dict):
            return {k: plain(x) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return [plain(x) for x in v]
        return v

    return plain(dataclasses.asdict(cfg))


def config_from_mapping(data) -> Config:
    """The :class:`Config` of :func:`config_to_mapping`'s data, type-checked field by field and
    validated (ConfigError naming the key)."""
    cfg = _build(Config, data, "config")
    from .validate import validate

    validate(cfg)
    return cfg


def _build_scenario(data: dict, stem: str) -> schema.Scenario:
    allowed = {"name", "duration_s", "initial", "controller", "driver", "events"}
    unknown = sorted(set(data) - allowed)
    if unknown:
        raise ConfigError(f"scenario.{unknown[0]}: unknown key")
    for req in ("duration_s", "initial"):
        if req not in data:
            raise ConfigError(f"scenario.{req}: missing key")
    events = []
    for name, win in (data.get("events") or {}).items():
        w = _convert(win, tuple[float, float], f"events.{name}")
        if not w[1] > w[0]:
            raise ConfigError(f"events.{name}: end must be after start, got {list(w)}")
        events.append((str(name), w[0], w[1]))
    duration = _convert(data["duration_s"], float, "scenario.duration_s")
    # a shortened run keeps the windows it reaches, clipped to its end
    events = [(n, t0, min(t1, duration)) for n, t0, t1 in events if t0 < duration - 1e-9]
    return schema.Scenario(
        name=str(data.get("name", stem)),
        duration_s=_convert(data["duration_s"], float, "scenario.duration_s"),
        initial=_build(schema.InitialCondition, data["initial"], "initial"),
        controller=_build(schema.ControllerParams, data.get("controller") or {}, "controller"),
        driver=_build(schema.DriverParams, data.get("driver") or {}, "driver"),
        events=tuple(events),
    )
