"""CPU per tick of each process of a recorded launch (prints figures; not a timed test).

Runs the launcher (:func:`dct_mount_sim.launch.start`) free-running with recording in one layout
(default: the default layout) for two simulated durations and divides the difference of each
process's CPU time (the launch result's ``cpu_s``: user + system, from /proc) by the difference in
ticks: start-up, warm-up and the end of the run cancel out, what is left is the CPU each process
spends per lockstep tick. Less sensitive to other load on the machine than ticks per second,
though a loaded machine still inflates it (more wake-ups per tick, colder caches): compare runs
made side by side.

Usage::

    .venv/bin/python benchmarks/bench_process_cpu.py [--short 0.5] [--long 4.5] [--repeat 3] [--layout L]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from dct_mount_sim.launch import LaunchError, start  # noqa: E402


def _cpu(duration: float, domain: int, layout: str | None) -> tuple[dict, int, float]:
    """(process -> CPU s, ticks, ticks per wall s) of one recorded start run."""
    with tempfile.TemporaryDirectory(prefix="bench_process_cpu_") as tmp:
        h = start("start", overrides=[f"scenario.duration_s={duration}"], rtf=0.0, record=True,
                  record_dir=os.path.join(tmp, "bag"), domain_id=domain, timeout_s=60.0, layout=layout)
        rc = h.wait(timeout=600)
        if rc is None:
            h.stop()
        if rc != 0:
            raise LaunchError(f"run of {duration} s failed: {h.error}")
        if not h.result.get("recording_complete"):
            raise LaunchError(f"run of {duration} s: bag incomplete: {h.result.get('recording_missing')}")
        return dict(h.result["cpu_s"]), h.n_ticks, float(h.result.get("ticks_per_s") or 0.0)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--short", type=float, default=0.5, help="sim seconds of the short run (default 0.5)")
    ap.add_argument("--long", type=float, default=4.5, help="sim seconds of the long run (default 4.5)")
    ap.add_argument("--repeat", type=int, default=3, help="pairs of runs (default 3)")
    ap.add_argument("--layout", default=None, help="launch --layout (default: the launcher's)")
    ap.add_argument("--domain-id", type=int, default=100, help="ROS_DOMAIN_ID of the runs (default 100)")
    args = ap.parse_args(argv)
    if not 0 < args.short < args.long:
        print("bench_process_cpu: need 0 < --short < --long", file=sys.stderr)
        return 2
    print(f"process CPU benchmark: recorded start runs of {args.short} and {args.long} s sim, 1 ms exchange, "
          f"free-running, layout {args.layout or 'default'}; {os.cpu_count()} CPUs; "
          f"load {os.getloadavg()[0]:.2f}", flush=True)
    per: dict[str, list[float]] = {}
    rates = []
    for i in range(args.repeat):
        try:
            a, na, _ = _cpu(args.short, args.domain_id, args.layout)
            b, nb, rate = _cpu(args.long, args.domain_id, args.layout)
        except LaunchError as exc:
            print(f"bench_process_cpu: {exc}", file=sys.stderr)
            return 1
        ticks = nb - na
        row = {name: (b[name] - a[name]) / ticks * 1e3 for name in b if name in a}
        row["all"] = sum(row.values())
        for name, v in row.items():
            per.setdefault(name, []).append(v)
        rates.append(rate)
        print(f"  pair {i + 1}: " + ", ".join(f"{n} {v:.3f}" for n, v in row.items())
              + f" ms/tick; long run {rate:.0f} ticks/s", flush=True)
    print("median CPU per tick (ms): " + ", ".join(f"{n} {statistics.median(v):.3f}" for n, v in per.items()))
    print(f"median ticks/s of the long runs: {statistics.median(rates):.0f}; load average after: "
          f"{os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
