"""Studies on top of the monolithic solver: parameter sweeps, optimisation, calibration,
validation against the paper, and figures (docs/studies.md).

Modules
-------
keys        ``--vary`` / ``--set`` parsing (fractions ``a/b``, ``LO:HI`` bounds, ``key[i]`` elements).
runner      one case in a worker process, executors (local processes or any ``concurrent.futures``
            executor such as a Dask ``Client.get_executor()``), progress bar.
sweep       full-factorial grids (``dct-mount-sim sweep``).
optimize    bounded minimisation of a jerk metric under a mount-mode constraint.
validation  the paper's targets, the validation table (``docs/validation.md``).
calibrate   fit parameters to targets (never edits config files).
plots       figures in the style of the paper's Figures 6-9.
cli         the sub-commands sweep, optimize, plot, validate, calibrate.

This package imports nothing heavy at import time, so that spawned worker processes start fast.
"""
