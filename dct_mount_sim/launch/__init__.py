"""The project's own launcher for the ROS node set (Python API and CLI glue).

``from dct_mount_sim.launch import start`` -> :class:`LaunchHandle` (``wait()``, ``stop()``,
``recording_path``, ``returncode``, ``error``, ``result``). ``python -m dct_mount_sim.launch``
runs the CLI of :mod:`.cli_glue`. Parts: :mod:`.spec` (the parameter table, validation, the
resolved configuration, node parameters), :mod:`.supervisor` (the processes), :mod:`.report`
(the run result), :mod:`.domain_lock` (one node set per ROS domain on this machine);
:mod:`.launcher` composes them.
"""

from .domain_lock import DomainTaken
from .launcher import LaunchError, LaunchHandle, format_metrics, start

__all__ = ["DomainTaken", "LaunchError", "LaunchHandle", "format_metrics", "start"]
