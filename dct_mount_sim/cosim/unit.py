"""The co-simulation unit contract shared by the in-process runner and the ROS nodes.

A *unit* wraps one physics subsystem (or a controller) so that it can be advanced one
communication step (a *tick*, length ``h_comm_s``) at a time, exchanging only arrays of
float64 through named ports. The unit object itself is constant; its mutable state lives in
a :class:`UnitState` returned by :meth:`Unit.initial_state` (Drake's System/Context split).

The exchange rule (documented in ``docs/cosim.md``) is *Jacobi over ticks*: at tick ``n``
every unit reads the newest value of each input port, i.e. the value its producer emitted at
tick ``n - 1`` (or the producer's initial output when ``n == 0``), advances, and emits all its
output ports for tick ``n``. No unit reads an output produced in the same tick, so all units
can run in parallel, and a ROS node may step as soon as it has the tick ``n - 1`` message of
every input port.

Port values are 1-D ``float64`` arrays of a fixed length given by :class:`PortSpec`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np


@dataclass(frozen=True)
class PortSpec:
    """One input or output port.

    Parameters
    ----------
    name : str
        Port name, unique among a unit's inputs (resp. outputs), e.g. ``"engine_torque"``.
    size : int
        Length of the float64 vector carried.
    description : str
        Meaning, units and layout of the vector (documented in ``docs/interfaces.md``).
    """

    name: str
    size: int
    description: str = ""
    fields: tuple = ()
    """Declared :class:`~dct_mount_sim.cosim.ports.Field` s in vector order (empty: one
    unnamed field ``values`` of ``size`` values)."""

    def __post_init__(self):
        if self.fields and sum(f.size for f in self.fields) != self.size:
            raise ValueError(f"port '{self.name}': fields add up to {sum(f.size for f in self.fields)} values, "
                             f"size is {self.size}")

    @classmethod
    def declared(cls, name: str, waveform_samples: int, description: str = "") -> PortSpec:
        """The port ``name`` with the fields of :func:`~dct_mount_sim.cosim.ports.port_fields`."""
        from .ports import port_fields

        fields = port_fields(name, waveform_samples)
        return cls(name, sum(f.size for f in fields), description, fields)

    def field_list(self) -> tuple:
        """The fields (a single ``values`` field when none are declared)."""
        if self.fields:
            return self.fields
        from .ports import Field

        return (Field("values", "", self.size),)

    @cached_property
    def _layout(self) -> dict[str, tuple[int, int, str]]:
        from .ports import field_layout

        return field_layout(self.field_list())

    def layout(self) -> dict[str, tuple[int, int, str]]:
        """Field name -> (offset, size, unit) within the port vector."""
        return dict(self._layout)

    def slice(self, field: str) -> slice:
        """Slice of field ``field`` in the port vector (KeyError naming the port if unknown)."""
        lay = self._layout
        if field not in lay:
            raise KeyError(f"port '{self.name}' has no field '{field}' (fields: {', '.join(lay)})")
        off, size, _u = lay[field]
        return slice(off, off + size)

    def index(self, field: str) -> int:
        """Offset of the scalar field ``field``."""
        s = self.slice(field)
        if s.stop - s.start != 1:
            raise KeyError(f"port '{self.name}': field '{field}' has {s.stop - s.start} values, not 1")
        return s.start

    def get(self, vec, field: str):
        """Value of ``field`` in the port vector ``vec``: a float for a scalar field, else an array."""
        s = self.slice(field)
        return float(vec[s.start]) if s.stop - s.start == 1 else vec[s]


@dataclass
class UnitState:
    """Mutable state of one unit: continuous state vector plus discrete (mode) variables."""

    x: np.ndarray
    discrete: dict = field(default_factory=dict)
    tick: int = 0


class Unit:
    """Base class of a co-simulation unit.

    Subclasses set ``name``, ``inputs`` and ``outputs`` (tuples of :class:`PortSpec`) and
    implement :meth:`initial_state`, :meth:`initial_outputs` and :meth:`step`.
    """

    name: str = "unit"
    inputs: tuple[PortSpec, ...] = ()
    outputs: tuple[PortSpec, ...] = ()

    def __init__(self, h_comm_s: float):
        if not (h_comm_s > 0.0):
            raise ValueError(f"h_comm_s: must be > 0, got {h_comm_s}")
        self.h_comm_s = float(h_comm_s)

    def initial_state(self) -> UnitState:  # pragma: no cover - interface
        raise NotImplementedError

    def initial_outputs(self, state: UnitState) -> dict[str, np.ndarray]:  # pragma: no cover
        """Outputs visible to the other units at tick 0 (before anyone stepped)."""
        raise NotImplementedError

    def step(self, state: UnitState, inputs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """Advance ``state`` in place by one tick and return the outputs of that tick."""
        raise NotImplementedError  # pragma: no cover

    def warm_up(self, state: UnitState, inputs: dict[str, np.ndarray]) -> None:
        """Load (or compile) everything the first :meth:`step` needs, leaving ``state`` unchanged.

        The default steps a deep copy of ``state`` :attr:`WARM_UP_STEPS` times and discards the
        result, so the numba kernels are loaded from the cache (or compiled on a cold one) before
        the run's clock starts: the ROS participants call it before they report ready.
        """
        import copy

        work = copy.deepcopy(state)
        inputs = {k: np.array(v, dtype=float) for k, v in inputs.items()}
        for _ in range(self.WARM_UP_STEPS):
            self.step(work, inputs)

    WARM_UP_STEPS = 1
    """Steps of :meth:`warm_up`: enough for the first real step to call every kernel."""

    # helpers -----------------------------------------------------------------------------
    def check_inputs(self, inputs: dict[str, np.ndarray]) -> None:
        for spec in self.inputs:
            if spec.name not in inputs:
                raise KeyError(f"{self.name}: missing input port '{spec.name}'")
            v = inputs[spec.name]
            if v.shape != (spec.size,):
                raise ValueError(
                    f"{self.name}: input '{spec.name}' has shape {v.shape}, expected ({spec.size},)"
                )
