"""``shift_controller`` node: steps the DCT shift controller unit.

Inputs ``crank_state``, ``clutch_states`` (driveline), ``wheel_state`` (mount_vehicle),
``driver_command`` (driver). Its three output ports *are* the command topics:
``/dct/clutch_command`` (names [clutch1, clutch2], effort = normal force N),
``/dct/gear_command`` (names [odd, even], position = gear) and ``/engine/torque_request``
(name [throttle], position 0..1). Launch without this node to plug in an external controller.
"""

from __future__ import annotations

from .base import ParticipantNode, exit_main


class ShiftControllerNode(ParticipantNode):
    """Participant node of the ``shift_controller`` unit (no extra human-facing topics)."""

    UNIT = "shift_controller"


def main(args=None) -> int:
    from .base import run_main

    return run_main([ShiftControllerNode], args, "shift_controller")


if __name__ == "__main__":
    exit_main([ShiftControllerNode], None, "shift_controller")
