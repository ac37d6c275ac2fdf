"""The recorder's bag writer (``recording.bag_writer.BagWriter``, over ``rosbags.rosbag2.Writer``)
against the same class from another source tree (``--compare-tree``, e.g. an earlier version of
the project) and against ``rosbags``' writer used directly, interleaved round by round.

Every variant writes the same serialized messages: ``--topics`` JointState topics (half of them a
bundle of ``--bundle-values`` float64 values, the rest 3-value commands, the node set's mix),
``--ticks`` messages per topic, log times 1 ms apart, with a flush (end of chunk) every
``--flush-ticks`` ticks as the recorder does (every 0.1 s wall = 100 ticks at 1x real time; the
direct ``rosbags`` writer has no flush). Each variant runs in its own child process (the other
tree's on ``PYTHONPATH``); each bag is then opened with this tree's reader to check the message
count. Printed per variant: best seconds to set up (open, add the topics) and to write
(messages, flushes, close), messages per second written, and the multiple of the node set's need
(16 topics at 1,000 ticks/s = 16,000 messages/s at 1x real time). Usage::

    git archive main | tar -x -C /tmp/main_tree      # the tree to compare with (optional)
    .venv/bin/python benchmarks/bench_bag_writer.py [--ticks 3000] [--repeat 3] [--compare-tree /tmp/main_tree]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]


def messages(n_topics: int, bundle_values: int):
    """(topic, serialized JointState) per topic: the same bytes each tick (stamps do not matter here)."""
    from dct_mount_sim.ros import cdr

    out = []
    for i in range(n_topics):
        size = bundle_values if i % 2 == 0 else 3
        codec = cdr.JointStateCodec((), (size, 0, 0))
        out.append((f"/bench/topic_{i}", codec.encode(0, [0.5] * size)))
    return out


def write_bagwriter(path: Path, msgs, ticks: int, flush_ticks: int) -> tuple[float, float]:
    from dct_mount_sim.recording.bag_writer import BagWriter

    t0 = time.perf_counter()
    w = BagWriter(path, close_at_exit=False)
    for topic, _data in msgs:
        w.add_topic(topic, "sensor_msgs/msg/JointState")
    t1 = time.perf_counter()
    for k in range(ticks):
        t = k * 1_000_000
        for topic, data in msgs:
            w.write(topic, data, t)
        if flush_ticks and k % flush_ticks == flush_ticks - 1:
            w.flush()
    w.close()
    return t1 - t0, time.perf_counter() - t1


def write_rosbags(path: Path, msgs, ticks: int, _flush_ticks: int) -> tuple[float, float]:
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    t0 = time.perf_counter()
    typestore = get_typestore(Stores.ROS2_JAZZY)
    w = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    w.open()
    conns = [(w.add_connection(topic, "sensor_msgs/msg/JointState", typestore=typestore), data)
             for topic, data in msgs]
    t1 = time.perf_counter()
    for k in range(ticks):
        t = k * 1_000_000
        for conn, data in conns:
            w.write(conn, t, data)
    w.close()
    return t1 - t0, time.perf_counter() - t1


def count(path: Path) -> int:
    from dct_mount_sim.recording.bag_reader import BagReader

    with BagReader(path) as b:
        return sum(1 for _ in b.messages(raw=True))


def child(kind: str, path: str, args) -> None:
    msgs = messages(args.topics, args.bundle_values)
    fn = write_rosbags if kind == "rosbags" else write_bagwriter
    setup, wall = fn(Path(path), msgs, args.ticks, args.flush_ticks)
    print(json.dumps({"setup": setup, "wall": wall, "module": sys.modules["dct_mount_sim"].__file__}))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ticks", type=int, default=3000)
    ap.add_argument("--topics", type=int, default=16)
    ap.add_argument("--bundle-values", type=int, default=149, help="values of a bundle message (driveline: 149)")
    ap.add_argument("--flush-ticks", type=int, default=100, help="ticks between flushes (0: none)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--compare-tree", type=Path, help="source tree whose BagWriter to compare with")
    ap.add_argument("--child", nargs=2, metavar=("KIND", "PATH"), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        child(*args.child, args)
        return 0
    variants = {"BagWriter (this tree)": ("bagwriter", HERE)}
    if args.compare_tree is not None:
        if not (args.compare_tree / "dct_mount_sim" / "recording" / "bag_writer.py").is_file():
            print(f"bench_bag_writer: --compare-tree {args.compare_tree}: no dct_mount_sim/recording/bag_writer.py",
                  file=sys.stderr)
            return 2
        variants[f"BagWriter ({args.compare_tree})"] = ("bagwriter", args.compare_tree.resolve())
    variants["rosbags Writer, no flush"] = ("rosbags", HERE)
    n = args.ticks * args.topics
    walls: dict[str, list[float]] = {name: [] for name in variants}
    setups: dict[str, list[float]] = {name: [] for name in variants}
    tmp = Path(tempfile.mkdtemp(prefix="bench_bag_writer-"))
    passthrough = [f"--ticks={args.ticks}", f"--topics={args.topics}", f"--bundle-values={args.bundle_values}",
                   f"--flush-ticks={args.flush_ticks}"]
    try:
        for r in range(args.repeat):
            for k, (name, (kind, tree)) in enumerate(variants.items()):
                path = tmp / f"v{k}_{r}"
                env = dict(os.environ, PYTHONPATH=str(tree))
                proc = subprocess.run([sys.executable, __file__, *passthrough, "--child", kind, str(path)],
                                      env=env, capture_output=True, text=True, cwd=str(tree))
                if proc.returncode != 0:
                    print(f"{name}: failed\n{proc.stderr}", file=sys.stderr)
                    return 1
                out = json.loads(proc.stdout.strip().splitlines()[-1])
                if not out["module"].startswith(str(tree)):
                    print(f"{name}: imported {out['module']}, not from {tree}", file=sys.stderr)
                    return 1
                walls[name].append(out["wall"])
                setups[name].append(out["setup"])
                got = count(path)
                if got != n:
                    print(f"{name}: bag holds {got} messages, wrote {n}", file=sys.stderr)
                    return 1
                shutil.rmtree(path)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    print(f"{n} messages ({args.topics} topics x {args.ticks} ticks), flush every {args.flush_ticks} ticks, "
          f"best of {args.repeat}, interleaved")
    print("setup = open the bag and add the topics; write = the messages, flushes and close")
    print(f"{'writer':<40}{'setup [s]':>10}{'write [s]':>10}{'msgs/s':>10}{'x need (16 topics, 1 kHz)':>28}")
    rates = {}
    for name, w in walls.items():
        best = min(w)
        rates[name] = n / best
        print(f"{name:<40}{min(setups[name]):10.3f}{best:10.3f}{n / best:10.0f}"
              f"{n / best / (args.topics * 1000):28.2f}")
    names = list(rates)
    if args.compare_tree is not None:
        print(f"this tree / compared tree: {rates[names[0]] / rates[names[1]]:.2f}x the message rate")
    return 0


if __name__ == "__main__":
    sys.exit(main())
