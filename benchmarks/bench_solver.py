"""Solver throughput: simulated seconds per wall second, and kernel compile times.

For each scenario (and mount variant) the monolithic solver (``run_monolithic``) and the
in-process co-simulation (``run_cosim``) run once more after a warm-up, each in a fresh
process with the numba cache warm; printed per run:

* ``run``: simulated time / wall time of the whole call (controller, output sampling and
  Python glue included, compile excluded): what a user waits for;
* ``kernel``: simulated time / the wall time the runner reports (``SimResult.wall_time_s``:
  the monolithic kernel calls, resp. the co-simulation tick loop);
* ``cpu``: simulated time / process CPU time of the call (less sensitive to a busy machine).

Compile times (all kernels: monolithic, co-simulation, mount forces): *cold* in a process
whose ``NUMBA_CACHE_DIR`` is a fresh directory, then *warm* (loading that cache) in another.

``--compare REF`` runs the same measurements for the git revision ``REF`` (exported with
``git archive`` to a temporary directory), interleaved with the current tree run by run so
that both see the same machine load. Each tree uses its own ``config/``.

Usage::

    .venv/bin/python benchmarks/bench_solver.py [--scenarios start,shift,tip_in_out]
        [--variants 6dof] [--repeat 3] [--set KEY=VALUE ...] [--compare REF] [--no-compile] [--quick]

The machine is shared and noisy: each figure is the best of ``--repeat`` runs (median in
brackets). Real time is 1.0.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))
QUICK_OVERRIDES = ["scenario.duration_s=0.05"]


# --- worker side (runs in a child process; the tree to import is on sys.path) -------------------


def _worker_run(scenario: str, variant: str, runner: str, overrides: list[str]) -> dict:
    from dct_mount_sim.params import load_config

    if runner == "cosim":
        from dct_mount_sim.cosim.runner import run_cosim as run
    else:
        from dct_mount_sim.solvers.monolithic import run_monolithic as run
    nm = variant == "rigid"
    run(load_config(scenario, list(overrides) + ["scenario.duration_s=0.01"], no_mount=nm))  # load the kernels
    cfg = load_config(scenario, overrides, no_mount=nm)
    c0, t0 = time.process_time(), time.perf_counter()
    res = run(cfg)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    return {"sim_s": res.sim_time_s, "wall_s": wall, "cpu_s": cpu, "kernel_s": res.wall_time_s,
            "step_s": cfg.cosim.substep_s if runner == "cosim" else cfg.solver.step_s}


def _worker_compile() -> dict:
    """Compile (or load from the cache) every kernel once; seconds per kernel group."""
    import numpy as np

    t_import = time.perf_counter()
    from dct_mount_sim.params import load_config
    from dct_mount_sim.physics.steady import initial_state
    from dct_mount_sim.plant import Plant
    from dct_mount_sim.solvers import kernels as K
    from dct_mount_sim.solvers.monolithic import kernel_args

    out = {"import_s": time.perf_counter() - t_import}
    cfg = load_config("start")
    plant = Plant(cfg)
    init = initial_state(cfg, plant.driveline)
    x = np.concatenate([init.theta, init.omega, init.xm])
    ea, da, ma = kernel_args(plant)
    s0, s1 = int(init.slots[0]), int(init.slots[1])
    total = 0.0

    def timed(name, fn):
        nonlocal total
        t, c = time.perf_counter(), time.process_time()
        fn()
        out[name] = time.perf_counter() - t
        out[name + "_cpu"] = time.process_time() - c
        total += out[name]

    timed("advance_monolithic", lambda: K.advance_monolithic(x.copy(), 1, cfg.solver.step_s, 0.1, 0.0, 0.0, s0, s1,
                                                             init.mode.copy(), *ea, *da, *ma, np.zeros(10)))
    timed("full_rhs", lambda: K.full_rhs(x.copy(), 0.1, 0.0, 0.0, s0, s1, init.mode.copy(), *ea, *da, *ma,
                                         np.zeros(15), np.zeros(6), np.zeros(K.NX), np.zeros(10)))
    n_w = cfg.cosim.waveform_samples
    n_sub = int(round(cfg.cosim.h_comm_s / cfg.cosim.substep_s))
    dd = plant.driveline
    dargs = (dd.dp, dd.springs, dd.stage_angles, dd.stage_stiffness, dd.inertia, dd.sign, dd.gear_table, dd.fd_table,
             cfg.vehicle.wheel_radius_m)
    hs = cfg.cosim.substep_s
    # the torque port's length (W samples in revisions without the torque's linearisation)
    zero_torque = np.zeros(getattr(K, "torque_wave_len", lambda w: w)(n_w))
    timed("advance_driveline", lambda: K.advance_driveline(x[:30].copy(), n_sub, hs, cfg.cosim.h_comm_s,
                                                           zero_torque, n_w, np.zeros(K.WHEEL_LEN), 0.0, 0.0, s0, s1,
                                                           init.mode.copy(), *dargs, np.zeros(4 * n_w), np.zeros(9)))
    timed("driveline_rhs", lambda: K.driveline_rhs(x[:30].copy(), 0.0, zero_torque, n_w, cfg.cosim.h_comm_s,
                                                   np.zeros(K.WHEEL_LEN), 0.0, 0.0, s0, s1, init.mode.copy(), *dargs,
                                                   np.zeros(15), np.zeros(30), np.zeros(9)))
    timed("advance_mount", lambda: K.advance_mount(x[30:].copy(), n_sub, cfg.cosim.substep_s, cfg.cosim.h_comm_s,
                                                   np.zeros(4 * n_w), np.zeros(n_w), n_w, dd.dp[0], dd.dp[1], *ma,
                                                   np.zeros(4)))
    timed("engine_waveform", lambda: K.engine_waveform(0.0, n_w, cfg.cosim.h_comm_s, np.array([0.0, 80.0, 0.0]), 0.1,
                                                       *ea, np.zeros(n_w), np.zeros(n_w)))
    from dct_mount_sim.physics.vehicle import mount_forces

    timed("mount_forces", lambda: mount_forces(x[30:], 0.0, 0.0, 0.0, plant.mount))
    out["total_s"] = total
    out["cpu_s"] = time.process_time()
    return out


# --- driver side ------------------------------------------------------------------------------


def _child(tree: str, args: list[str], env_extra: dict | None = None, timeout: float = 3600.0) -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = tree + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    env.update(env_extra or {})
    cmd = [sys.executable, os.path.join(ROOT, "benchmarks", "bench_solver.py"), "--_tree", tree] + args
    p = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=timeout, cwd=tree)
    if p.returncode != 0:
        raise RuntimeError(f"worker failed ({' '.join(args)} in {tree}):\n{p.stderr[-2000:]}")
    return json.loads(p.stdout.strip().splitlines()[-1])


def _export(ref: str, dest: str) -> str:
    tree = os.path.join(dest, "tree")
    os.makedirs(tree)
    arch = subprocess.run(["git", "-C", ROOT, "archive", ref], capture_output=True, check=True).stdout
    subprocess.run(["tar", "-x", "-C", tree], input=arch, check=True)
    return tree


def _fmt(vals: list[float]) -> str:
    return f"{max(vals):6.2f} ({statistics.median(vals):6.2f})"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenarios", default="start,shift,tip_in_out")
    ap.add_argument("--variants", default="6dof")
    ap.add_argument("--runners", default="monolithic,cosim")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--compare", default=None, metavar="REF", help="also measure this git revision, interleaved")
    ap.add_argument("--no-compile", action="store_true", help="skip the cold / warm compile measurement")
    ap.add_argument("--quick", action="store_true", help="0.05 s runs, one repeat (checks the script works)")
    ap.add_argument("--json", default=None, help="write all measurements to this file")
    ap.add_argument("--_tree", default=None, help=argparse.SUPPRESS)
    ap.add_argument("--_run", nargs=3, default=None, help=argparse.SUPPRESS)
    ap.add_argument("--_compile", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)

    if args._run or args._compile:  # worker
        if args._tree:
            sys.path.insert(0, args._tree)
        res = _worker_compile() if args._compile else _worker_run(*args._run, args.overrides)
        print(json.dumps(res))
        return 0

    overrides = list(args.overrides) + (QUICK_OVERRIDES if args.quick else [])
    repeat = 1 if args.quick else args.repeat
    with tempfile.TemporaryDirectory(prefix="bench_solver_") as tmp:
        trees = {"current": ROOT}
        if args.compare:
            trees[args.compare] = _export(args.compare, tmp)
        doc = {"compile": {}, "runs": {}}
        if not args.no_compile:
            print("compile times [s] (all kernels; cold = empty NUMBA_CACHE_DIR, warm = loading it)")
            for label, tree in trees.items():
                cache = os.path.join(tmp, f"cache_{len(doc['compile'])}")
                cold = _child(tree, ["--_compile"], {"NUMBA_CACHE_DIR": cache})
                warm = _child(tree, ["--_compile"], {"NUMBA_CACHE_DIR": cache})
                doc["compile"][label] = {"cold": cold, "warm": warm}
                print(f"  {label:<12} cold {cold['total_s']:6.1f} (process cpu {cold['cpu_s']:6.1f})   "
                      f"warm {warm['total_s']:5.2f} (cpu {warm['cpu_s']:5.2f})")
                print("    cold per kernel [s] (cpu): " + ", ".join(
                    f"{k}={v:.1f} ({cold[k + '_cpu']:.1f})" for k, v in cold.items()
                    if k not in ("total_s", "cpu_s", "import_s") and not k.endswith("_cpu")))
        elif args.compare:
            for tree in trees.values():  # fill the trees' own caches before timing
                _child(tree, ["--_compile"])
        cases = [(s, v, r) for s in args.scenarios.split(",") for v in args.variants.split(",")
                 for r in args.runners.split(",")]
        for rep in range(repeat):
            for case in cases:
                for label, tree in trees.items():
                    m = _child(tree, ["--_run", *case] + sum((["--set", o] for o in overrides), []))
                    doc["runs"].setdefault("|".join(case), {}).setdefault(label, []).append(m)
            print(f"  repeat {rep + 1}/{repeat} done", file=sys.stderr)
        print("\nsimulated seconds per wall second: best (median) of "
              f"{repeat} run{'s' if repeat > 1 else ''}; real time = 1")
        head = f"{'scenario':<11} {'mount':<6} {'runner':<11} {'tree':<12} {'step [s]':>9}  " \
               f"{'run':>15}  {'kernel':>15}  {'cpu':>15}"
        print(head)
        print("-" * len(head))
        for case in cases:
            for label in trees:
                ms = doc["runs"]["|".join(case)][label]
                run = [m["sim_s"] / m["wall_s"] for m in ms]
                ker = [m["sim_s"] / m["kernel_s"] for m in ms]
                cpu = [m["sim_s"] / m["cpu_s"] for m in ms]
                print(f"{case[0]:<11} {case[1]:<6} {case[2]:<11} {label:<12} {ms[0]['step_s']:9.3g}  "
                      f"{_fmt(run)}  {_fmt(ker)}  {_fmt(cpu)}")
        if args.json:
            with open(args.json, "w", encoding="utf-8") as fh:
                json.dump(doc, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
