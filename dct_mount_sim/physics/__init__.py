"""Physics subsystems of the DCT vehicle. Plain numpy + numba; never imports rclpy.

Modules
-------
engine      Engine dynamic torque, eq. (1), and second-order shaking force, eq. (15).
dmf         Dual-mass flywheel multi-stage spring, eqs. (2)-(3), Fig. 1b.
clutch      Dry clutch friction (linearised Stribeck), eqs. (4)-(6), and the static capacity.
gears       Gear geometry and time-varying mesh stiffness, eqs. (7)-(9), (40)-(43).
driveline   The torsional chain, eqs. (18)-(32), half shaft, housing reaction moment, and the
            clutch lock / breakaway rules (:func:`~.driveline.update_clutch_modes_mt`).
mounts      Mount matrix assembly (K, C), eqs. (10)-(15), modal analysis.
vehicle     Body, road load and the powertrain-on-mounts coupling, eqs. (16), (33)-(39).
steady      Steady-state initialisation (pre-twisted springs, pre-deflected mounts).
"""
