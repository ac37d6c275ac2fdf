"""Real-time quality at ``--rtf 1``: lateness of the ``/clock`` deadlines (prints figures).

Runs the node set paced to wall time (``rtf 1``) for ``--duration`` simulated seconds per case and
prints, from the launch result, the lateness of every ``/clock`` publication after its deadline
``t0 + k h / rtf`` (p50, p99, max in ms), the overrun count (deadlines the participants had not
reached) and the achieved rtf. Cases: each ``--layouts`` value, with and without recording.

Usage::

    .venv/bin/python benchmarks/bench_realtime.py [--duration 30] [--layouts single,per-node] [--no-record-only]
        [--floor]

``--floor`` runs the physics-free testing units (same nodes and topics): the lateness the clock
and the middleware add by themselves.

The machine may be shared: the load average before and after is printed with the figures.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from dct_mount_sim.launch import start  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=30.0, help="sim seconds per run (default 30)")
    ap.add_argument("--layouts", default="single,per-node")
    ap.add_argument("--no-record-only", action="store_true", help="skip the recorded runs")
    ap.add_argument("--floor", action="store_true",
                    help="the physics-free testing units instead (the clock's own lateness, middleware only)")
    ap.add_argument("--domain-id", type=int, default=int(os.environ.get("ROS_DOMAIN_ID", "43")))
    args = ap.parse_args(argv)
    scenario, backend = ("dummy", "dct_mount_sim.testing.units") if args.floor else ("start", "dct_mount_sim")
    print(f"real-time benchmark: {scenario} scenario ({backend}), {args.duration:g} s sim at rtf 1 per case; "
          f"{os.cpu_count()} CPUs; load {os.getloadavg()[0]:.2f}", flush=True)
    print(f"{'layout':<16} {'recording':<9} {'p50 ms':>8} {'p99 ms':>8} {'max ms':>8} {'deadlines':>9} "
          f"{'overruns':>8} {'rtf':>6}", flush=True)
    records = (False,) if args.no_record_only else (False, True)
    for rec in records:
        for lay in args.layouts.split(","):
            with tempfile.TemporaryDirectory(prefix="bench_realtime_") as tmp:
                h = start(scenario, backend=backend, overrides=[f"scenario.duration_s={args.duration}"], rtf=1.0,
                          record=rec, record_dir=os.path.join(tmp, "bag") if rec else None, domain_id=args.domain_id,
                          layout=lay, timeout_s=60.0)
                rc = h.wait(timeout=10 * args.duration + 300)
                if rc is None:
                    h.stop()
                if rc != 0:
                    print(f"{lay:<16} {str(rec):<9} FAILED: {h.error}", flush=True)
                    continue
                r = h.result
                late = r.get("lateness_ms") or {}
                print(f"{lay:<16} {str(rec):<9} {late.get('p50', float('nan')):8.3f} "
                      f"{late.get('p99', float('nan')):8.3f} {late.get('max', float('nan')):8.3f} "
                      f"{late.get('deadlines', 0):9d} {r.get('overruns')!s:>8} {r.get('rtf') or 0:6.3f}", flush=True)
    print(f"load average after: {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
