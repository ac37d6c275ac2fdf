"""The named result signals from the model's quantities: the one mapper every runner uses.

:func:`signal_row` lays the model quantities out under the names (and in the order) of
:data:`dct_mount_sim.results.COLUMNS`. The monolithic solver passes arrays (a block of samples),
the in-process co-simulation the scalars of one tick; both get the same columns, so the CSV of
``dct-mount-sim simulate`` has the same header whichever solver ran.
"""

from __future__ import annotations

from .physics.mounts import MOUNT_NAMES
from .results import COLUMNS

AXES = "xyz"
POWERTRAIN_COLUMNS = tuple(f"powertrain_{c}" for c in ("x_m", "y_m", "z_m", "rx_rad", "ry_rad", "rz_rad"))
"""Columns of the six powertrain coordinates (X, Y, Z in m; theta_x, theta_y, theta_z in rad)."""
MOUNT_COLUMNS = tuple(tuple(f"mount_{m}_f{ax}_n" for ax in AXES) for m in MOUNT_NAMES)
TOTAL_COLUMNS = tuple(f"mount_total_f{ax}_n" for ax in AXES)


def signal_row(mount_forces_n, mount_total_n, powertrain_q, **signals) -> dict:
    """The result signals, keyed and ordered as ``COLUMNS``.

    Parameters
    ----------
    mount_forces_n : indexable ``[mount][axis]``
        Force (N) of mount ``MOUNT_NAMES[i]`` on the body along x, y, z (frame vehicle).
    mount_total_n : indexable ``[axis]``
        Total mount force on the body (N), x, y, z.
    powertrain_q : indexable ``[k]``
        The six powertrain coordinates relative to the body, in the order of
        :data:`POWERTRAIN_COLUMNS`.
    **signals
        Every other column by its name (``time_s`` ... ``housing_moment_n_m``).

    Each value is passed through as it is (a scalar or an array); ``ValueError`` names a column
    that is missing or unknown.
    """
    row = dict(signals)
    for names, forces in zip(MOUNT_COLUMNS, mount_forces_n, strict=True):
        for name, f in zip(names, forces, strict=True):
            row[name] = f
    for name, f in zip(TOTAL_COLUMNS, mount_total_n, strict=True):
        row[name] = f
    for name, q in zip(POWERTRAIN_COLUMNS, powertrain_q, strict=True):
        row[name] = q
    if row.keys() != COLUMNS.keys():
        missing = [k for k in COLUMNS if k not in row]
        unknown = [k for k in row if k not in COLUMNS]
        raise ValueError(f"signal_row: missing columns {missing}, unknown columns {unknown}")
    return {k: row[k] for k in COLUMNS}
