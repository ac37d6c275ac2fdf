"""All nodes of the node set in one process, on one wait loop (``python -m`` entry point).

``python -m dct_mount_sim.ros.single_process --ros-args --params-file FILE`` creates the
participant nodes named by the parameter ``units`` of node ``single_process`` (default: all
five) plus ``sim_clock`` (unless ``with_clock`` is false), each reading its own parameters
from the same ``--ros-args`` (so one params file with per-node sections serves both the
one-process and the one-process-per-node launch). The participants hand each other their port
messages through the process's :class:`~.lockstep.LocalBus` (the intra-process path); every
message is still published for subscribers outside the process.
"""

from __future__ import annotations

import sys

from .backend import UNIT_NAMES
from .nodes.base import ParamError, run_main

NODE_CLASSES = {}


def _classes():
    from .nodes.driveline_node import DrivelineNode
    from .nodes.driver_node import DriverNode
    from .nodes.engine_node import EngineNode
    from .nodes.mount_vehicle_node import MountVehicleNode
    from .nodes.shift_controller_node import ShiftControllerNode
    from .nodes.sim_clock_node import SimClockNode

    return {"engine": EngineNode, "driveline": DrivelineNode, "mount_vehicle": MountVehicleNode,
            "shift_controller": ShiftControllerNode, "driver": DriverNode, "sim_clock": SimClockNode}


def parse_units(argv: list[str]) -> list[str]:
    """Node names from ``-p units:=[a,b]`` / ``--units a,b`` style arguments (before --ros-args)."""
    names = list(UNIT_NAMES) + ["sim_clock"]
    if "--units" in argv:
        i = argv.index("--units")
        if i + 1 >= len(argv):
            raise ParamError("--units: needs a comma-separated list")
        names = [n.strip() for n in argv[i + 1].split(",") if n.strip()]
    classes = _classes()
    bad = [n for n in names if n not in classes]
    if bad:
        raise ParamError(f"--units: unknown node '{bad[0]}' (choose from {', '.join(classes)})")
    return names


def main(args=None) -> int:
    argv = list(sys.argv if args is None else args)
    try:
        names = parse_units(argv[1:argv.index("--ros-args")] if "--ros-args" in argv else argv[1:])
    except ParamError as exc:
        print(f"single_process: {exc}", file=sys.stderr)
        return 2
    classes = _classes()
    return run_main([classes[n] for n in names], argv, "single_process")


if __name__ == "__main__":
    sys.exit(main())
