"""Start-up time of the node set: the launch command to the first granted tick (prints figures).

Runs ``dct-mount-sim launch start --set scenario.duration_s=0.05 --json FILE`` as a fresh
process (so the command's own imports count) and reads ``startup_s`` from the result: wall
seconds from the start of the launch process to sim_clock's grant of tick 0 (every node
started, warmed up and ready, every recorded topic subscribed). The kernels must be in the
cache (``python -m dct_mount_sim.warmup``); the cases run interleaved, ``--repeat`` rounds, and
best / median are printed, since the machine is shared and noisy.

Usage::

    .venv/bin/python benchmarks/bench_startup.py [--repeat 5] [--layouts single,plant-clock-control,per-node] [--record]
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


def one(layout: str, record: bool, domain: int, spawn: str) -> dict:
    exe = os.path.join(os.path.dirname(sys.executable), "dct-mount-sim")
    with tempfile.TemporaryDirectory(prefix="bench_startup_") as tmp:
        out = os.path.join(tmp, "run.json")
        cmd = [exe, "launch", "start", "--set", "scenario.duration_s=0.05", "--json", out,
               "--domain-id", str(domain), "--spawn", spawn]
        cmd += ["--layout", layout]
        cmd += ["--record-dir", os.path.join(tmp, "bag")] if record else ["--no-record"]
        t0 = time.monotonic()
        p = subprocess.run(cmd, capture_output=True, text=True)
        wall = time.monotonic() - t0
        r = {}
        if os.path.exists(out):
            with open(out) as f:
                r = json.load(f)
        if p.returncode != 0 or "startup_s" not in r:
            print(f"bench_startup: {' '.join(cmd)} failed ({p.returncode}): {p.stderr.strip()[-300:]}", flush=True)
            return None
        return {"startup_s": r["startup_s"], "command_s": wall}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--layouts", default="single,plant-clock-control,per-node",
                    help="comma-separated launch --layout values (names; a grouping with ',' cannot be given)")
    ap.add_argument("--record", action="store_true", help="also the recorded launch of each layout")
    ap.add_argument("--spawn", default="fork,exec", help="comma-separated launch --spawn values to compare")
    ap.add_argument("--domain-id", type=int, default=int(os.environ.get("ROS_DOMAIN_ID", "42")))
    args = ap.parse_args()
    spawns = args.spawn.split(",")
    cases = [(lay, False, sp) for lay in args.layouts.split(",") for sp in spawns]
    if args.record:
        cases += [(lay, True, sp) for lay in args.layouts.split(",") for sp in spawns]
    got: dict = {c: [] for c in cases}
    with open("/proc/loadavg") as f:
        print(f"load average before: {f.read().split()[0]}")
    for _ in range(args.repeat):
        for c in cases:
            r = one(c[0], c[1], args.domain_id, c[2])
            if r is not None:
                got[c].append(r)
    print(f"{'layout':<22} {'record':<6} {'spawn':<5} {'startup_s best':>14} {'median':>8} "
          f"{'command wall s median':>22}")
    for (lay, rec, sp), runs in got.items():
        if not runs:
            print(f"{lay:<22} {str(rec):<6} {sp:<5} no successful run")
            continue
        s = [r["startup_s"] for r in runs]
        w = [r["command_s"] for r in runs]
        print(f"{lay:<22} {str(rec):<6} {sp:<5} {min(s):14.2f} {statistics.median(s):8.2f} "
              f"{statistics.median(w):22.2f}")
    with open("/proc/loadavg") as f:
        print(f"load average after: {f.read().split()[0]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
