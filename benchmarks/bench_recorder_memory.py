"""Memory of the bag writer over a long recording: chunk indexes on disk against in memory.

Writes what the recorder writes in a recorded run, without ROS: ``--topics`` JointState topics
(half of them bundles of ``--bundle-values`` float64 values, the rest 3-value commands) at
1,000 ticks per simulated second, with a flush (end of chunk) every ``--flush-ticks`` ticks (the
recorder flushes every 0.1 s wall, i.e. every 100 ticks at 1x real time). Each variant runs in
its own child process, one after the other in the same run:

* ``spool``: the project's writer as it is (``recording.index_spool``: chunk indexes in a
  temporary file until close);
* ``list``: the same writer with the in-memory chunk index list of ``rosbags``' MCAP storage.

Printed per variant: ``RssAnon`` (private memory, MiB) at each checkpoint of simulated minutes,
the growth from the first checkpoint, and the chunk count. Usage::

    .venv/bin/python benchmarks/bench_recorder_memory.py [--minutes 1 5 10] [--flush-ticks 100]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile


def rss_anon_mib() -> float:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("RssAnon:"):
                return int(line.split()[1]) / 1024
    raise RuntimeError("no RssAnon in /proc/self/status")


def child(variant: str, minutes: list[float], topics: int, bundle_values: int, flush_ticks: int) -> None:
    from bench_bag_writer import messages  # this folder is the script's: first on sys.path

    from dct_mount_sim.recording import index_spool
    from dct_mount_sim.recording.bag_writer import BagWriter

    if variant == "list":
        index_spool.install = lambda storage: index_spool.ChunkIndexSpool()  # leave the library's list
    msgs = messages(topics, bundle_values)
    marks = [int(m * 60_000) for m in minutes]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        w = BagWriter(os.path.join(tmp, "bag"), close_at_exit=False)
        for topic, _ in msgs:
            w.add_topic(topic, "sensor_msgs/msg/JointState")
        for tick in range(marks[-1] + 1):
            t_ns = tick * 1_000_000
            for topic, data in msgs:
                w.write(topic, data, t_ns)
            if tick % flush_ticks == flush_ticks - 1:
                w.flush()
            if tick in marks:
                chunks = w._storage.chunks
                rows.append({"minutes": tick / 60_000, "rss_anon_mib": rss_anon_mib(), "chunks": len(chunks)})
        w.close()
    print(json.dumps(rows))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, nargs="+", default=[1, 5, 10])
    ap.add_argument("--topics", type=int, default=16)
    ap.add_argument("--bundle-values", type=int, default=40)
    ap.add_argument("--flush-ticks", type=int, default=100)
    ap.add_argument("--child", choices=["spool", "list"], help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    minutes = sorted(args.minutes)
    if args.child:
        child(args.child, minutes, args.topics, args.bundle_values, args.flush_ticks)
        return 0
    print(f"{args.topics} topics, 1000 ticks per simulated s, a chunk every {args.flush_ticks} ticks; "
          "RssAnon in MiB at each simulated minute")
    header = "| variant | " + " | ".join(f"{m:g} min" for m in minutes) + " | growth | chunks |"
    print(header)
    print("|" + " --- |" * (len(minutes) + 3))
    for variant in ("spool", "list"):
        out = subprocess.run(
            [sys.executable, __file__, "--child", variant, "--minutes", *map(str, minutes),
             "--topics", str(args.topics), "--bundle-values", str(args.bundle_values),
             "--flush-ticks", str(args.flush_ticks)],
            capture_output=True, text=True, check=False,
        )
        if out.returncode != 0:
            print(f"bench_recorder_memory: {variant} failed: {out.stderr.strip().splitlines()[-1:]}", file=sys.stderr)
            return 1
        rows = json.loads(out.stdout.strip().splitlines()[-1])
        vals = [r["rss_anon_mib"] for r in rows]
        print(f"| {variant} | " + " | ".join(f"{v:.1f}" for v in vals)
              + f" | {vals[-1] - vals[0]:+.1f} | {rows[-1]['chunks']} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
