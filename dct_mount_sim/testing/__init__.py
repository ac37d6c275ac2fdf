"""Helpers for the tests and benchmarks; nothing here runs in a simulation the user starts.

:mod:`.units`
    Physics-free stand-in units with the real node set's unit names and ports, the backend
    ``dct_mount_sim.testing.units`` of the ROS tests and the middleware-floor benchmark.
:mod:`.cli`
    ``dct-mount-sim`` run in-process (:func:`~.cli.run_cli`), the PNG check, the short-run override.
:mod:`.measurement`
    The synthetic vehicle of the measurement tests: its known parameters and logger offset.
"""
