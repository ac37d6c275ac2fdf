"""CLI glue for the launcher: ``add_launch_arguments(parser)`` and ``run_launch(args) -> int``.

The project CLI (``dct-mount-sim launch ...``) calls these two functions; ``python -m
dct_mount_sim.launch`` uses them stand-alone. Exit codes: 0 finished, 1 a node failed (its name
is printed), 2 bad argument (one-line message, nothing started), 128 + signal when stopped.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys

from ..ros.lockstep.graph import domain_port_note
from . import spec as S
from .launcher import EXIT_CONFIG, LaunchError, format_metrics, process_start_monotonic, start


def add_launch_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add the launch options to ``parser`` (a parser or sub-parser; generated from
    :data:`.spec.PARAMS`); returns it."""
    return S.add_arguments(parser)


def run_launch(args: argparse.Namespace) -> int:
    """Run one launch from parsed ``args``; prints progress, the metric table, errors."""
    spec = S.from_args(args)
    spec.t_command = process_start_monotonic()
    options = {p.name: getattr(spec, p.name) for p in S.PARAMS if p.api}
    try:
        handle = start(**options)
    except LaunchError as exc:
        print(f"dct-mount-sim launch: {exc}", file=sys.stderr)
        return getattr(exc, "exit_code", EXIT_CONFIG)
    previous = {}

    def on_signal(signum, _frame):
        handle.request_stop(signum)

    for s in (signal.SIGINT, signal.SIGTERM):
        previous[s] = signal.signal(s, on_signal)
    try:
        groups = handle.layout
        mode = ("1 process" if len(groups) == 1 else "1 process per node" if all(len(g) == 1 for g in groups)
                else "processes " + ", ".join("+".join(g) for g in groups))
        print(f"launch: scenario {args.scenario}, {mode}, ROS_DOMAIN_ID={handle.domain_id}, "
              f"rtf {args.rtf:g}" + (f", recording to {handle.recording_path}" if handle.recording_path else ""),
              flush=True)
        note = domain_port_note(handle.domain_id)
        if note:
            print(f"launch: note: {note}", flush=True)
        if handle.without:  # tick 0 waits for them: say so, the launch would look idle otherwise
            print(f"launch: tick 0 waits for the outside participant(s) {', '.join(handle.without)} "
                  f"(start them now; at most {spec.startup_timeout_s:g} s)", flush=True)
        rc = handle.wait()
    finally:
        for s, h in previous.items():
            signal.signal(s, h)
    if rc != 0:
        print(f"dct-mount-sim launch: error: {handle.error}", file=sys.stderr)
        print(f"dct-mount-sim launch: logs in {handle.run_dir / 'logs'}", file=sys.stderr)
    if handle.result is not None:
        if rc == 0:
            print(format_metrics(handle.result))
        if spec.json_path:
            with open(spec.json_path, "w") as f:
                json.dump(handle.result, f, indent=2)
    return rc


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m dct_mount_sim.launch",
                                     description="Run the ROS 2 node set of dct_mount_sim.")
    add_launch_arguments(parser)
    return run_launch(parser.parse_args(argv))
