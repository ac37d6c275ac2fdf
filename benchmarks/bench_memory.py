"""Memory over a long run: RSS per node process (ROS node set) or of an in-process runner.

Node set (default): starts it free-running (rtf 0, one process per node) for the longest
checkpoint, follows ``/clock`` from this process and, each time the simulated time passes a
checkpoint, reads ``VmRSS`` of every child from ``/proc/PID/status``. Flat rows = memory that
does not grow with the simulated duration. Prints a table (MiB), one column per checkpoint.

``--runner monolithic|cosim``: one in-process run (what ``dct-mount-sim simulate`` does) of the
longest checkpoint in this process; at each checkpoint (from the progress callback) and once
the signals are complete (``end``), ``VmRSS`` and ``RssAnon`` (private memory; ``VmRSS`` also
counts the file-backed pages of the streamed signals, which the kernel can drop).

Usage::

    .venv/bin/python benchmarks/bench_memory.py [--minutes 1 5 10] [--backend real|testing] [--record]
    .venv/bin/python benchmarks/bench_memory.py --runner monolithic [--minutes 1 5 10]

``--backend testing`` uses the physics-free testing units (same ports and sizes, much faster);
``real`` the physics units. Checkpoints are simulated minutes.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time


def rss_mib(pid, key: str = "VmRSS") -> float | None:
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith(key + ":"):
                    return int(line.split()[1]) / 1024
    except OSError:
        return None
    return None


def in_process(runner: str, checkpoints) -> int:
    """One run of ``runner`` for the longest checkpoint; RSS at each checkpoint and at the end."""
    from dct_mount_sim.params import load_config

    if runner == "monolithic":
        from dct_mount_sim.solvers.monolithic import run_monolithic as run
    else:
        from dct_mount_sim.cosim.runner import run_cosim as run
    total = 60 * checkpoints[-1]
    cfg = load_config("start", [f"scenario.duration_s={total}"])
    run(load_config("start", ["scenario.duration_s=0.01"]))  # kernels loaded before the first figure
    marks = [60 * m / total for m in checkpoints]
    rows = []
    t0 = time.monotonic()

    def progress(frac):
        while marks and frac >= marks[0] - 1e-9:
            rows.append((f"{total * marks.pop(0) / 60:g} min", rss_mib("self"), rss_mib("self", "RssAnon")))
            print(f"# {rows[-1][0]} simulated after {time.monotonic() - t0:.0f} s wall", flush=True)

    res = run(cfg, progress=progress)
    rows.append(("end", rss_mib("self"), rss_mib("self", "RssAnon")))
    print(f"runner {runner}, scenario start, {len(res.time)} signal rows; MiB")
    print(f"{'point':<10}{'VmRSS':>10}{'RssAnon':>10}")
    for name, rss, anon in rows:
        print(f"{name:<10}{rss:10.1f}{anon:10.1f}")
    print(f"growth of RssAnon from the first checkpoint to the end: {rows[-1][2] - rows[0][2]:.1f} MiB")
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, nargs="+", default=[1.0, 5.0, 10.0])
    ap.add_argument("--backend", choices=("real", "testing"), default="real")
    ap.add_argument("--record", action="store_true", help="record a bag too (in a temporary folder)")
    ap.add_argument("--domain-id", type=int, default=None)
    ap.add_argument("--runner", choices=("monolithic", "cosim"), default=None,
                    help="measure one in-process run instead of the node set")
    args = ap.parse_args(argv)
    if args.runner:
        return in_process(args.runner, sorted(args.minutes))

    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rosgraph_msgs.msg import Clock

    from dct_mount_sim.launch import start
    from dct_mount_sim.ros import backend as B

    checkpoints = sorted(args.minutes)
    backend = B.DEFAULT_BACKEND if args.backend == "real" else "dct_mount_sim.testing.units"
    scenario = "start" if args.backend == "real" else "dummy"
    domain = args.domain_id if args.domain_id is not None else 1 + os.getpid() % 100
    tmp = tempfile.mkdtemp(prefix="bench_memory-")
    h = start(scenario, backend=backend, overrides=[f"scenario.duration_s={60 * checkpoints[-1] + 1}"],
              record=args.record, record_dir=os.path.join(tmp, "bag") if args.record else None,
              domain_id=domain, rtf=0.0, timeout_s=60.0)
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    seen = [0.0]
    node = rclpy.create_node("bench_memory_clock", context=ctx)
    node.create_subscription(Clock, "/clock", lambda m: seen.__setitem__(0, m.clock.sec + m.clock.nanosec * 1e-9),
                             10)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    rows: dict[str, list] = {c.name: [] for c in h.children}
    t0 = time.monotonic()
    try:
        for minute in checkpoints:
            while seen[0] < 60 * minute:
                ex.spin_once(timeout_sec=0.2)
                if h.poll() is not None:
                    print(f"run ended early: {h.error}", file=sys.stderr)
                    return 1
            for c in h.children:
                rows[c.name].append(rss_mib(c.proc.pid))
            print(f"# {minute:g} simulated min reached after {time.monotonic() - t0:.0f} s wall", flush=True)
    finally:
        h.stop()
        ex.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
    head = "node".ljust(18) + "".join(f"{f'RSS@{m:g} min':>14}" for m in checkpoints) + f"{'growth':>10}"
    print(f"backend {args.backend}, free-running, record={args.record}; RSS in MiB")
    print(head)
    for name, vals in rows.items():
        cells = "".join(f"{v:14.1f}" if v is not None else f"{'-':>14}" for v in vals)
        growth = vals[-1] - vals[0] if None not in (vals[0], vals[-1]) else float("nan")
        print(f"{name:<18}{cells}{growth:10.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
