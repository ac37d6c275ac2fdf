"""Field declarations of every co-simulation port: the one source of port layouts.

Each port is a float64 vector made of named *fields* (name, unit, size; size > 1 for a
waveform of W samples or a block of joints). :class:`~dct_mount_sim.cosim.unit.PortSpec`
built with :func:`port` derives its size, each field's offset and the accessors from this
declaration; the ROS bundles (:mod:`dct_mount_sim.ros.topics`), ``dct-mount-sim interface`` and
the tables of ``docs/interfaces.md`` read the same declaration. Readers use names
(``spec.get(vec, "speed")``), never literal indices.

Units are SI, written as in the docs (``rad/s``, ``N*m``); ``1`` = dimensionless, ``0/1`` =
a flag, ``gear`` = a gear number (odd shaft 0, 1, 3, 5, 7; even shaft 0, 2, 4, 6, -1 = R).
"""

from __future__ import annotations

from dataclasses import dataclass

from ..physics.mounts import MOUNT_NAMES


@dataclass(frozen=True)
class Field:
    """One named field of a port vector.

    Parameters
    ----------
    name : str
        Field name, unique within its port.
    unit : str
        Physical unit (``s``, ``rad``, ``rad/s``, ``N*m``, ...).
    size : int
        Number of float64 values (1 for a scalar; W for a waveform, 15 for the driveline joints).
    description : str
        Meaning.
    """

    name: str
    unit: str
    size: int = 1
    description: str = ""


JOINT_NAMES = (
    "crank", "dmf_primary", "dmf_secondary", "clutch_drum", "clutch1_disc", "input_gear1",
    "countershaft1", "fd_pinion1", "clutch2_disc", "input_gear2", "countershaft2", "fd_pinion2",
    "ring_gear", "differential", "hub",
)
"""Order of the 15 driveline inertias in the ``joint_states`` port's angle / speed / accel blocks."""


_T = Field("t", "s", 1, "time the values belong to")


def _clutch(i: int) -> tuple[Field, ...]:
    return (Field(f"clutch{i}_slip", "rad/s", 1, f"slip of clutch {i} (drum - disc)"),
            Field(f"clutch{i}_torque", "N*m", 1, f"torque transmitted by clutch {i}"),
            Field(f"clutch{i}_locked", "0/1", 1, f"clutch {i} locked"),
            Field(f"clutch{i}_capacity", "N*m", 1, f"static torque capacity of clutch {i}"),
            Field(f"clutch{i}_normal_force", "N", 1, f"normal force applied to clutch {i}"))


def port_fields(name: str, waveform_samples: int) -> tuple[Field, ...]:
    """The declared fields of port ``name`` for ``waveform_samples`` = W (KeyError if unknown)."""
    W = int(waveform_samples)
    n = len(JOINT_NAMES)
    table = {
        "crank_state": (_T, Field("angle", "rad", 1, "crank angle"), Field("speed", "rad/s", 1, "crank (engine) speed"),
                        Field("accel", "rad/s^2", 1, "crank acceleration")),
        "throttle_command": (Field("throttle", "1", 1, "throttle 0..1"),),
        "torque_waveform": (Field("torque", "N*m", W, "engine torque at W instants over the driveline's "
                                  "next window, on the predicted crank motion"),
                            Field("torque_per_speed", "N*m*s/rad", W, "its partial derivative by the crank speed"),
                            Field("torque_per_angle", "N*m/rad", W, "its partial derivative by the crank angle"),
                            Field("ref_offset", "s", 1, "window start minus the time of the crank sample "
                                  "the prediction starts from"),
                            Field("ref_angle", "rad", 1, "crank angle of that sample (the prediction is "
                                  "ref_angle + ref_speed (t - t_sample))"),
                            Field("ref_speed", "rad/s", 1, "crank speed of that sample (the predicted speed)")),
        "shaking_waveform": (Field("force", "N", W, "shaking force along the cylinder axis over the "
                                   "mount's next window"),),
        "engine_state": (_T, Field("torque", "N*m", 1, "instantaneous engine torque"),
                         Field("mean_torque", "N*m", 1, "cycle-mean engine torque"),
                         Field("speed", "rad/s", 1, "engine speed")),
        "clutch_command": (Field("clutch1", "N", 1, "normal force of clutch 1 (0..20000)"),
                           Field("clutch2", "N", 1, "normal force of clutch 2 (0..20000)")),
        "gear_command": (Field("odd", "gear", 1, "gear to hold on the odd shaft (0, 1, 3, 5, 7)"),
                         Field("even", "gear", 1, "gear to hold on the even shaft (0, 2, 4, 6, -1 = R)")),
        "wheel_state": (_T, Field("angle", "rad", 1, "wheel angle"), Field("speed", "rad/s", 1, "wheel speed"),
                        Field("accel", "rad/s^2", 1, "wheel acceleration"),
                        Field("housing_angle", "rad", 1, "housing rotation about the crank axis"),
                        Field("housing_rate", "rad/s", 1, "its rate"),
                        Field("housing_accel", "rad/s^2", 1, "its acceleration")),
        "reaction_waveform": (Field("hub_angle", "rad", W, "hub angle over the window just integrated"),
                              Field("hub_speed", "rad/s", W, "hub speed"),
                              Field("hub_accel", "rad/s^2", W, "hub acceleration"),
                              Field("housing_moment", "N*m", W, "reaction moment on the housing")),
        "joint_states": (_T, Field("angle", "rad", n, "angles of the 15 inertias (JOINT_NAMES order)"),
                         Field("speed", "rad/s", n, "speeds of the 15 inertias"),
                         Field("accel", "rad/s^2", n, "angular accelerations of the 15 inertias")),
        "clutch_states": (_T, *_clutch(1), *_clutch(2), Field("drum_speed", "rad/s", 1, "clutch drum speed")),
        "gear_state": (_T, Field("odd", "gear", 1, "gear engaged on the odd shaft"),
                       Field("even", "gear", 1, "gear engaged on the even shaft")),
        "vehicle_state": (_T, Field("position", "m", 1, "distance travelled"),
                          Field("speed", "m/s", 1, "vehicle speed"),
                          Field("accel", "m/s^2", 1, "longitudinal acceleration"),
                          Field("jerk", "m/s^3", 1, "longitudinal jerk"),
                          Field("road_load", "N", 1, "road load force"),
                          Field("half_shaft_torque", "N*m", 1, "half-shaft torque")),
        "mount_forces": (_T, *(Field(f"{m}_{ax}", "N", 1, f"force of the {m} mount on the body, {ax} "
                                     "(frame vehicle)") for m in MOUNT_NAMES for ax in "xyz")),
        "mount_total": (_T, *(Field(f"force_{ax}", "N", 1, f"total mount force on the body, {ax}") for ax in "xyz"),
                        *(Field(f"moment_{ax}", "N*m", 1, f"total mount moment about the vehicle origin, {ax}")
                          for ax in "xyz")),
        "powertrain_state": (_T, *(Field(ax, "m", 1, f"powertrain displacement {ax} relative to the body")
                                   for ax in "xyz"),
                             *(Field(a, "rad", 1, f"powertrain {a} relative to the body")
                               for a in ("roll", "pitch", "yaw")),
                             *(Field(f"v{ax}", "m/s", 1, f"rate of {ax}") for ax in "xyz"),
                             *(Field(f"w{a}", "rad/s", 1, f"rate of {a}") for a in ("roll", "pitch", "yaw"))),
        "driver_command": (_T, Field("pedal", "1", 1, "accelerator pedal 0..1")),
    }
    return table[name]


def field_layout(fields) -> dict[str, tuple[int, int, str]]:
    """name -> (offset, size, unit) of ``fields`` laid out in order."""
    out, off = {}, 0
    for f in fields:
        if f.name in out:
            raise ValueError(f"field '{f.name}' declared twice")
        out[f.name] = (off, f.size, f.unit)
        off += f.size
    return out
