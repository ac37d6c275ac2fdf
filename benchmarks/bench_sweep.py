"""Benchmark: a 3 x 3 stiffness-damping sweep of the start scenario against one run.

    .venv/bin/python benchmarks/bench_sweep.py [--jobs N] [--duration S] [--quick]

Prints the wall time of one run (in-process, numba cache warm: load_config + run_monolithic),
of one ``dct-mount-sim simulate`` process (interpreter start and imports included), of the
3 x 3 sweep in-process (``run_sweep``, worker pool start included) and as a
``dct-mount-sim sweep`` process, and the ratios: in-process sweep / in-process run, and sweep
process / simulate process (like for like: what a user waits for). Target: sweep <
10 x one run on 2 cores (ideal 9 / jobs plus the pool start-up). ``--quick`` shortens the
simulated time for a smoke test (pytest). The machine's load average is printed too: on a
shared machine the wall figures are only as good as the idle CPUs, so CPU times are measured
too (the workers' from ``getrusage(RUSAGE_CHILDREN)``) and give a load-independent estimate of
the ratio on idle cores: (sweep CPU / jobs) / one-run CPU.
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import time

GRID = {"mount.stiffness_scale": ["1/3", "1", "3"], "mount.damping_scale": ["1/3", "1", "3"]}


def one_run(duration: float | None) -> tuple[float, float]:
    """(wall, CPU) seconds of load_config + run_monolithic in this process."""
    from dct_mount_sim.params import load_config
    from dct_mount_sim.solvers.monolithic import run_monolithic

    ov = [f"scenario.duration_s={duration}"] if duration else []
    t0, c0 = time.perf_counter(), time.process_time()
    run_monolithic(load_config("start", ov))
    return time.perf_counter() - t0, time.process_time() - c0


def children_cpu() -> float:
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def one_cli(duration: float | None) -> float:
    cmd = [sys.executable, "-m", "dct_mount_sim.cli", "simulate", "start"]
    if duration:
        cmd += ["--set", f"scenario.duration_s={duration}"]
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - t0


def sweep_cli(duration: float | None) -> float:
    cmd = [sys.executable, "-m", "dct_mount_sim.cli", "sweep", "start", "--quiet"]
    for key, values in GRID.items():
        cmd += ["--vary", f"{key}={','.join(values)}"]
    if duration:
        cmd += ["--set", f"scenario.duration_s={duration}"]
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - t0


def main(argv=None) -> int:
    from dct_mount_sim.studies.runner import default_jobs
    from dct_mount_sim.studies.sweep import run_sweep

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jobs", type=int, default=None, help="worker processes (default: CPUs available)")
    ap.add_argument("--duration", type=float, default=None, help="simulated time [s] (default: the scenario's)")
    ap.add_argument("--quick", action="store_true", help="smoke test: 0.6 s simulated")
    args = ap.parse_args(argv)
    duration = 0.6 if args.quick and args.duration is None else args.duration
    jobs = args.jobs or default_jobs()
    one_run(0.05)  # warm: imports, numba cache
    t_one, c_one = min(one_run(duration) for _ in range(1 if args.quick else 2))
    t_cli = min(one_cli(duration) for _ in range(1 if args.quick else 2))
    t_sweep_cli = min(sweep_cli(duration) for _ in range(1 if args.quick else 2))
    ov = [f"scenario.duration_s={duration}"] if duration else []
    t0, c0, k0 = time.perf_counter(), time.process_time(), children_cpu()
    res = run_sweep("start", GRID, jobs=jobs, overrides=ov, progress=False)
    t_sweep = time.perf_counter() - t0
    c_sweep = (time.process_time() - c0) + (children_cpu() - k0)  # parent + workers (joined at shutdown)
    n = len(res.cases)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"bench_sweep: start scenario, {duration or 'full'} s simulated, {n} cases, {jobs} jobs, "
          f"{os.cpu_count()} CPUs, load average {load:.2f}")
    print(f"  one run (in-process, warm)     {t_one:7.2f} s")
    print(f"  one simulate process           {t_cli:7.2f} s")
    print(f"  3x3 sweep ({jobs} workers)        {t_sweep:7.2f} s   ({len(res.failed)} failed cases)")
    print(f"  ratio sweep / one run          {t_sweep / t_one:7.2f} x   (ideal {n / jobs:.1f} x, target < 10 x)")
    print(f"  3x3 sweep process (CLI)        {t_sweep_cli:7.2f} s")
    print(f"  ratio sweep process / simulate process {t_sweep_cli / t_cli:7.2f} x   (what a user waits for; "
          "target < 10 x)")
    print(f"  CPU: one run {c_one:.2f} s, sweep {c_sweep:.2f} s (workers incl. start-up); idle-core estimate "
          f"{c_sweep / jobs / c_one:.2f} x")
    return 0 if not res.failed else 1


if __name__ == "__main__":
    sys.exit(main())
