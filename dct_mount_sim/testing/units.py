"""Physics-free stand-in units with the real node set's unit names and ports (no rclpy).

Used by the ROS tests and by the middleware-floor benchmark as the backend
``dct_mount_sim.testing.units``. Each unit keeps a small state vector and mixes its inputs
with cheap, deterministic, order-sensitive float64 arithmetic, so any dropped, repeated or
reordered tick changes the outputs. Element 0 of every output port is a *time marker*
``k * h_comm_s`` (s), like the time stamp that leads the real units' state ports: ``k`` is 0 for
the initial outputs and ``n + 1`` after tick ``n``. Every unit checks that the markers of its
inputs equal ``n * h_comm_s`` at its tick ``n`` and raises ``RuntimeError`` otherwise. Port
names and sizes are those of :mod:`dct_mount_sim.cosim.units`.

Configuration: :func:`load_config` accepts any scenario name of ``config/scenarios`` plus
``dummy``, and the overrides ``scenario.duration_s`` (s, default 0.2), ``cosim.h_comm_s``
(s, default 1e-3), ``cosim.waveform_samples`` (default 21), ``dummy.work`` (extra
``sin`` evaluations per step, default 0) and ``dummy.warmup_s`` (wall seconds each unit's
:meth:`~dct_mount_sim.cosim.unit.Unit.warm_up` sleeps, a stand-in for compiling kernels on a
cold cache; default 0).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace

import numpy as np

from dct_mount_sim.cosim.topology import initial_outputs, jacobi_tick, producers
from dct_mount_sim.cosim.unit import PortSpec, Unit, UnitState


@dataclass(frozen=True)
class DummyCosim:
    h_comm_s: float = 1e-3
    waveform_samples: int = 21


@dataclass(frozen=True)
class DummyScenario:
    name: str = "dummy"
    duration_s: float = 0.2
    events: tuple = ()


@dataclass(frozen=True)
class DummyConfig:
    cosim: DummyCosim
    scenario: DummyScenario
    mount_mode: str = "6dof"
    work: int = 0
    warmup_s: float = 0.0


_KNOWN_SCENARIOS = ("dummy", "start", "shift", "tip_in_out")


def load_config(scenario: str, overrides=(), no_mount: bool = False, vehicle_path=None) -> DummyConfig:
    """Build a :class:`DummyConfig`; raises ``ValueError`` with a one-line message on bad input."""
    if scenario not in _KNOWN_SCENARIOS:
        known = ", ".join(_KNOWN_SCENARIOS)
        raise ValueError(f"scenario: unknown scenario '{scenario}' (available: {known})")
    if vehicle_path:
        raise ValueError(f"vehicle_config: the testing backend takes no vehicle file, got {vehicle_path}")
    cosim, scen, work, warmup_s = DummyCosim(), DummyScenario(name=scenario), 0, 0.0
    for text in overrides:
        key, sep, raw = str(text).partition("=")
        key = key.strip()
        if not sep:
            raise ValueError(f"--set {text}: expected KEY=VALUE")
        try:
            if key == "scenario.duration_s":
                scen = replace(scen, duration_s=float(raw))
            elif key == "cosim.h_comm_s":
                cosim = replace(cosim, h_comm_s=float(raw))
            elif key == "cosim.waveform_samples":
                cosim = replace(cosim, waveform_samples=int(raw))
            elif key == "dummy.work":
                work = int(raw)
            elif key == "dummy.warmup_s":
                warmup_s = float(raw)
            else:
                raise KeyError(key)
        except KeyError:
            raise ValueError(f"{key}: unknown key") from None
        except ValueError:
            raise ValueError(f"--set {key}: cannot parse value {raw!r}") from None
    if not cosim.h_comm_s > 0:
        raise ValueError(f"cosim.h_comm_s: must be > 0, got {cosim.h_comm_s}")
    if not scen.duration_s > 0:
        raise ValueError(f"scenario.duration_s: must be > 0, got {scen.duration_s}")
    if cosim.waveform_samples < 2:
        raise ValueError(f"cosim.waveform_samples: must be >= 2, got {cosim.waveform_samples}")
    if not warmup_s >= 0:
        raise ValueError(f"dummy.warmup_s: must be >= 0, got {warmup_s}")
    return DummyConfig(cosim=cosim, scenario=scen, mount_mode="rigid" if no_mount else "6dof", work=work,
                       warmup_s=warmup_s)


def config_to_mapping(config: DummyConfig) -> dict:
    """``config`` as plain YAML data (the launcher's resolved configuration file)."""
    d = asdict(config)
    d["scenario"]["events"] = [list(e) for e in d["scenario"]["events"]]
    return d


def config_from_mapping(data: dict) -> DummyConfig:
    """The :class:`DummyConfig` of :func:`config_to_mapping`'s data (ValueError on bad data)."""
    try:
        scen = dict(data["scenario"])
        scen["events"] = tuple(tuple(e) for e in scen.get("events", ()))
        return DummyConfig(cosim=DummyCosim(**data["cosim"]), scenario=DummyScenario(**scen),
                           **{k: v for k, v in data.items() if k not in ("cosim", "scenario")})
    except (KeyError, TypeError) as exc:
        raise ValueError(f"config: not a testing-backend configuration ({exc})") from None


class _DummyUnit(Unit):
    """Order-sensitive mixer; see the module docstring."""

    coeff: float = 1.0

    def __init__(self, config: DummyConfig):
        super().__init__(config.cosim.h_comm_s)
        self.work = int(config.work)
        self.warmup_s = float(config.warmup_s)

    def warm_up(self, state: UnitState, inputs: dict[str, np.ndarray]) -> None:
        import time

        time.sleep(self.warmup_s)
        super().warm_up(state, inputs)

    def initial_state(self) -> UnitState:
        return UnitState(x=np.array([0.1 * self.coeff, -0.2, 0.3]), discrete={"mode": 0})

    def _emit(self, x: np.ndarray, marker: int) -> dict[str, np.ndarray]:
        out = {}
        for j, spec in enumerate(self.outputs):
            v = np.empty(spec.size)
            v[0] = marker * self.h_comm_s
            if spec.size > 1:
                idx = np.arange(1, spec.size, dtype=float)
                v[1:] = np.sin(x[0] + 0.1 * idx * x[1] + 0.01 * j) * (1.0 + x[2])
            out[spec.name] = v
        return out

    def initial_outputs(self, state: UnitState) -> dict[str, np.ndarray]:
        return self._emit(state.x, 0)

    def step(self, state: UnitState, inputs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        self.check_inputs(inputs)
        n = state.tick
        acc = 0.0
        for j, spec in enumerate(self.inputs):
            v = inputs[spec.name]
            if v[0] != n * self.h_comm_s:
                raise RuntimeError(
                    f"{self.name}: input '{spec.name}' carries time marker {v[0]!r} at tick {n} "
                    "(dropped, repeated or reordered tick)")
            acc = acc * 0.5 + float(np.sum(v[1:] * (1.0 + 0.01 * j))) if v.size > 1 else acc + 1e-3 * j
        x = state.x
        s = 0.0
        for i in range(self.work):
            s += math.sin(s + i)
        x[0] = 0.95 * x[0] + 0.01 * math.sin(acc + 0.3 * x[1]) + 0.0 * s
        x[1] = 0.9 * x[1] + 0.05 * math.cos(x[0] * self.coeff)
        x[2] = 0.5 * math.tanh(x[2] + 0.001 * acc)
        state.tick = n + 1
        return self._emit(x, n + 1)


def _ports(w: int, *names):
    """The real ports (declared fields of dct_mount_sim.cosim.ports) for waveform length ``w``."""
    return tuple(PortSpec.declared(name, w) for name in names)


def build_units(config: DummyConfig) -> dict[str, Unit]:
    """The five stand-in units with the real port names and sizes (W = waveform samples)."""
    w = int(config.cosim.waveform_samples)

    class Engine(_DummyUnit):
        name, coeff = "engine", 1.1
        inputs = _ports(w, "crank_state", "throttle_command")
        outputs = _ports(w, "torque_waveform", "shaking_waveform", "engine_state")

    class Driveline(_DummyUnit):
        name, coeff = "driveline", 1.3
        inputs = _ports(w, "torque_waveform", "clutch_command", "gear_command", "wheel_state")
        outputs = _ports(w, "crank_state", "reaction_waveform", "joint_states", "clutch_states", "gear_state")

    class MountVehicle(_DummyUnit):
        name, coeff = "mount_vehicle", 0.7
        inputs = _ports(w, "reaction_waveform", "shaking_waveform")
        outputs = _ports(w, "wheel_state", "vehicle_state", "mount_forces", "mount_total", "powertrain_state")

    class ShiftController(_DummyUnit):
        name, coeff = "shift_controller", 0.9
        inputs = _ports(w, "crank_state", "clutch_states", "wheel_state", "driver_command")
        outputs = _ports(w, "clutch_command", "gear_command", "throttle_command")

    class Driver(_DummyUnit):
        name, coeff = "driver", 0.5
        inputs = ()
        outputs = _ports(w, "driver_command")

    return {cls.name: cls(config) for cls in (Engine, Driveline, MountVehicle, ShiftController, Driver)}


def run_reference(units: dict[str, Unit], n_ticks: int) -> dict[str, dict[str, np.ndarray]]:
    """Plain Jacobi loop over ``units`` (no ROS): ``{unit: {port: array (n_ticks + 1, size)}}``.

    Row ``k`` holds the value stamped ``k * h_comm_s`` on the port topic (row 0 = initial
    outputs, row ``n + 1`` = outputs of tick ``n``), the layout of the nodes' results files.
    """
    prod = producers(units)
    states = {name: u.initial_state() for name, u in units.items()}
    current = initial_outputs(units, states)
    rows = {name: {s.name: [np.array(current[name][s.name], dtype=float)] for s in u.outputs}
            for name, u in units.items()}
    for _ in range(n_ticks):
        current = jacobi_tick(units, states, current, prod)
        for name, u in units.items():
            for s in u.outputs:
                rows[name][s.name].append(np.array(current[name][s.name], dtype=float))
    return {name: {p: np.vstack(v) for p, v in ports.items()} for name, ports in rows.items()}
