"""Exit codes and the error types several layers share (the bottom of the package: imports nothing of it).

``ConfigError`` is raised by parameter validation (:mod:`dct_mount_sim.params`) and by the model
checks made where a run is set up (:mod:`dct_mount_sim.solvers.stability`); ``InputError`` by
the command modules (:mod:`dct_mount_sim.cli`, :mod:`dct_mount_sim.studies`,
:mod:`dct_mount_sim.measurement`, :mod:`dct_mount_sim.comfort`); ``DriveabilityError`` by the
driveability metrics. The command line turns them
into a one-line message and exit code :data:`EXIT_INPUT`.
"""

from __future__ import annotations

EXIT_OK, EXIT_RUN, EXIT_INPUT = 0, 1, 2
"""Exit codes of ``dct-mount-sim``: 0 ok, 1 run failed, 2 bad input."""


class ConfigError(ValueError):
    """A configuration problem; ``str(err)`` is a one-line message naming the key."""


class InputError(ValueError):
    """Bad command-line input (exit 2)."""


class DriveabilityError(ValueError):
    """Bad input to a driveability metric (:mod:`dct_mount_sim.driveability`); ``str(err)`` is
    one line naming the input. Defined here so that the command line catches it without
    importing the metrics (and scipy.signal) for every command."""
