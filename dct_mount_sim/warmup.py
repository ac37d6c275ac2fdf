"""Compile (or load) the numba kernels once, ahead of a run.

The kernels are compiled with ``cache=True``: the first process that calls one compiles it
(tens of seconds per kernel on a slow 2-core machine) and writes it to numba's cache
(``__pycache__`` beside the sources, or ``NUMBA_CACHE_DIR``); later processes load it in
milliseconds. :func:`warm_kernels` runs every code path a run uses (the in-process
co-simulation of all five units for a few ticks, and the monolithic solver for one tick), so
afterwards every kernel is in the cache. ``scripts/ensure_venv.sh`` calls it after installing
(``python -m dct_mount_sim.warmup``) and ``dct-mount-sim launch`` calls it before starting
the node set when :func:`cache_is_cold` says the cache misses a kernel. No rclpy here.
"""

from __future__ import annotations

import sys
import time

KERNEL_NAMES = ("solvers.kernels.advance_driveline", "solvers.kernels.advance_mount", "solvers.kernels.driveline_rhs",
                "solvers.kernels.engine_waveform", "solvers.kernels.engine_torque_wave", "solvers.kernels.full_rhs",
                "solvers.kernels.advance_monolithic", "cosim.frame.wheel_relative")
"""The kernels Python code calls, as ``module.function`` below :mod:`dct_mount_sim` (the others
are compiled into these)."""


def cache_is_cold() -> bool:
    """True when one of :data:`KERNEL_NAMES` has no usable cache entry (nothing compiled for the
    current sources yet). Reads numba's cache index only; compiles nothing.

    Uses the dispatcher's cache object (numba internals, stable since numba 0.49); when that
    cannot be read the answer is True, so the caller warms up (cheap on a warm cache)."""
    import importlib

    for name in KERNEL_NAMES:
        module, func = name.rsplit(".", 1)
        disp = getattr(importlib.import_module(f"{__package__}.{module}"), func)
        try:
            index = disp._cache._cache_file._load_index()
        except Exception:  # noqa: BLE001 - unknown numba layout: treat as cold
            return True
        if not index:
            return True
    return False


def warm_kernels() -> dict:
    """Run every kernel once on the ``start`` scenario (co-simulation units of both mount
    variants for 3 ticks, monolithic solver for 1 tick). Returns ``{"seconds": wall s}``."""
    from .cosim.runner import run_cosim
    from .params import load_config
    from .solvers.monolithic import run_monolithic

    t0 = time.monotonic()
    for no_mount in (False, True):
        cfg = load_config("start", ["scenario.duration_s=0.003"], no_mount)
        run_cosim(cfg)
        run_monolithic(load_config("start", ["scenario.duration_s=0.001"], no_mount))
    return {"seconds": time.monotonic() - t0}


def cold_message(prefix: str = "") -> str:
    """The line printed before compiling on a cold cache (says where the cache is)."""
    from numba.core.config import CACHE_DIR

    where = CACHE_DIR or "__pycache__ beside the sources"
    return (f"{prefix}compiling the numba kernels (cold cache, once per installation; one to two minutes on a "
            f"2-core machine; cache: {where}) ...")


def ensure_warm(prefix: str = "", stream=None) -> bool:
    """Warm the kernels if the cache is cold, printing one line before (it takes a while) and
    one after. Returns True when it compiled."""
    stream = stream or sys.stderr
    if not cache_is_cold():
        return False
    print(cold_message(prefix), file=stream, flush=True)
    out = warm_kernels()
    print(f"{prefix}kernels compiled in {out['seconds']:.1f} s", file=stream, flush=True)
    return True


def main(argv=None) -> int:
    import argparse

    parser = argparse.ArgumentParser(prog="python -m dct_mount_sim.warmup",
                                     description="Compile the numba kernels into the cache (once after installing).")
    parser.add_argument("--force", action="store_true", help="run the warm-up even when the cache looks warm")
    args = parser.parse_args(argv)
    if args.force:
        out = warm_kernels()
        print(f"warm-up: kernels loaded or compiled in {out['seconds']:.1f} s", file=sys.stderr)
    elif not ensure_warm("warm-up: "):
        print("warm-up: the kernel cache is warm", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
