"""``driver`` node: steps the driver unit (pedal schedule); output ``driver_command``.

No inputs: it runs ahead up to the lockstep grant (``lead_ticks`` past ``/clock``). Output
``driver_command`` (pedal 0..1, reserved) on ``/cosim/driver/driver_command``.
"""

from __future__ import annotations

from .base import ParticipantNode, exit_main


class DriverNode(ParticipantNode):
    """Participant node of the ``driver`` unit."""

    UNIT = "driver"


def main(args=None) -> int:
    from .base import run_main

    return run_main([DriverNode], args, "driver")


if __name__ == "__main__":
    exit_main([DriverNode], None, "driver")
