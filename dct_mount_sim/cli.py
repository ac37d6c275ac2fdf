"""Command line: ``dct-mount-sim COMMAND ...``.

Commands: simulate, modes, demo, launch, replay, bag reindex, describe, interface, comfort, metrics-doc,
compare
(:mod:`dct_mount_sim.measurement.cli`) and the study commands registered by
:mod:`dct_mount_sim.studies.cli`. Exit codes: 0 ok, 1 run failed, 2 bad input.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys

from .cli_args import add_config_arguments, load_from_args
from .errors import EXIT_INPUT, EXIT_OK, EXIT_RUN, ConfigError, DriveabilityError, InputError


def _progress_printer(label: str):
    """A progress callback printing a one-line bar to stderr (only on a terminal)."""
    if not sys.stderr.isatty():
        return None
    state = {"last": -1}

    def cb(frac: float):
        pct = int(frac * 100)
        if pct != state["last"]:
            state["last"] = pct
            bar = "#" * (pct // 4)
            sys.stderr.write(f"\r{label} [{bar:<25}] {pct:3d}%")
            if pct >= 100:
                sys.stderr.write("\n")
            sys.stderr.flush()

    return cb


def result_json(cfg, res) -> dict:
    """The JSON document of ``simulate --json`` (also the base of ``launch --json``)."""
    from .metrics import compute_metrics

    return {
        "scenario": cfg.scenario.name,
        "mount": cfg.mount_mode,
        "sim_time_s": res.sim_time_s,
        "wall_time_s": res.wall_time_s,
        "metrics": compute_metrics(res.time, res.signals["jerk_m_s3"], cfg.scenario,
                                   accel=res.signals["vehicle_accel_m_s2"]),
    }


def cmd_simulate(args) -> int:
    from .metrics import format_table
    from .results import write_csv_atomic, write_json_atomic

    cfg = load_from_args(args)
    for path in (args.json, args.csv):
        if path and not os.path.isdir(os.path.dirname(os.path.abspath(path))):
            raise InputError(f"{path}: directory does not exist")
    from .budget import BudgetError, check_simulate

    try:
        check_simulate(cfg, args.runner)  # a run whose signals would not fit is refused up front
    except BudgetError as exc:
        raise InputError(str(exc)) from None
    if args.runner == "cosim":
        from .cosim.runner import run_cosim as run
    else:
        from .solvers.monolithic import run_monolithic as run
    res = run(cfg, progress=_progress_printer(f"{cfg.scenario.name} ({cfg.mount_mode})"))
    doc = result_json(cfg, res)
    print(format_table(doc["metrics"], f"scenario {cfg.scenario.name}, mount {cfg.mount_mode}, "
                       f"{res.sim_time_s:.3f} s simulated in {res.wall_time_s:.2f} s"))
    if args.json:
        write_json_atomic(args.json, doc)
    if args.csv:
        write_csv_atomic(args.csv, res.signals)
    return EXIT_OK


def cmd_modes(args) -> int:
    import json

    from .physics.driveline import mesh_ripple_table
    from .physics.mounts import DOF_NAMES, layout_checks, modal_analysis, mount_axes

    cfg = load_from_args(args, scenario="start")
    meshes = mesh_ripple_table(cfg)
    m = modal_analysis(cfg)
    checks = layout_checks(cfg, m)
    doc = {
        "frequencies_hz": [float(f) for f in m.frequencies_hz],
        "dominant_dof": list(m.dominant_dof),
        "energy_fraction": {DOF_NAMES[k]: [float(v) for v in m.energy_fraction[k]] for k in range(6)},
        "torque_roll_axis": [float(v) for v in m.torque_roll_axis],
        "mounts": mount_axes(cfg),
        "checks": checks,
        "checks_pass": all(c["pass"] for c in checks),
        "gear_meshes": meshes,
    }
    if args.json:
        from .results import write_json_atomic

        write_json_atomic(args.json, doc)
    print("mode  freq [Hz]  dominant  " + "  ".join(f"{d:>7}" for d in DOF_NAMES))
    for r in range(6):
        shares = "  ".join(f"{100 * m.energy_fraction[k, r]:6.1f}%" for k in range(6))
        print(f"{r + 1:>4}  {m.frequencies_hz[r]:9.2f}  {m.dominant_dof[r]:>8}  {shares}")
    tra = m.torque_roll_axis
    print(f"torque roll axis (vehicle frame): [{tra[0]:.3f}, {tra[1]:.3f}, {tra[2]:.3f}]")
    for name, mnt in doc["mounts"].items():
        axes = "  ".join(f"[{a['direction'][0]:+.2f} {a['direction'][1]:+.2f} {a['direction'][2]:+.2f}] "
                         f"{a['stiffness_n_per_m'] / 1000:.0f} N/mm" for a in mnt["axes"])
        p = mnt["position_m"]
        print(f"mount {name:>5} at [{p[0]:+.3f} {p[1]:+.3f} {p[2]:+.3f}] m, axes {axes}")
    for c in checks:
        print(f"check {'pass' if c['pass'] else 'FAIL'}  {c['name']}: {c['value']:.3f} ({c['limit']})")
    print("gear mesh       teeth  eps_alpha  eps_beta  mean k [N/m]  ripple p-p  mesh mode [Hz]  c [N s/m]")
    for g in meshes:
        print(f"{g['pair']:<14}  {g['pinion_teeth']:5.0f}  {g['contact_ratio']:9.3f}  {g['overlap_ratio']:8.3f}  "
              f"{g['mean_stiffness_n_per_m']:12.4g}  {g['ripple_percent']:9.1f}%  {g['mesh_mode_hz']:14.1f}  "
              f"{g['damping_n_s_per_m']:9.0f}")
    if args.json is None and args.print_json:
        print(json.dumps(doc, indent=2))
    return EXIT_OK


def cmd_demo(args) -> int:
    """Main job: the start scenario as a ROS 2 node set with recording, the rigid-mount
    comparison from the monolithic solver, the metric tables and a plot."""
    from .metrics import format_table
    from .solvers.monolithic import run_monolithic
    from .studies import plots

    out_dir = args.out
    os.makedirs(out_dir, exist_ok=True)
    args.no_mount = False
    cfg6 = load_from_args(args, scenario="start")
    runs = {}
    recording = None
    if not args.no_ros:
        from .launch import start

        print("launching the start scenario as a ROS 2 node set (the launcher's default layout), "
              "recording to bags/ ...", flush=True)
        handle = start("start", overrides=args.overrides, record=True, vehicle_config=args.vehicle_config or "")
        rc = handle.wait()
        if rc != 0:
            print(f"dct-mount-sim: error: node set failed: {handle.error}", file=sys.stderr)
            return EXIT_RUN
        res = handle.result or {}
        recording = handle.recording_path
        print(format_table(res.get("metrics", {}), f"start, mount 6dof, ROS node set "
                           f"(achieved rtf {res.get('rtf') or float('nan'):.2f})"))
        print(f"recording: {recording}")
        print()
    res6 = run_monolithic(cfg6, progress=_progress_printer("start (6dof, monolithic)"))
    runs["6dof"] = (cfg6, res6)
    if args.no_ros:
        print(format_table(result_json(cfg6, res6)["metrics"], "start, mount 6dof (monolithic)"))
        print()
    args.no_mount = True
    cfgr = load_from_args(args, scenario="start")
    resr = run_monolithic(cfgr, progress=_progress_printer("start (rigid, monolithic)"))
    runs["rigid"] = (cfgr, resr)
    print(format_table(result_json(cfgr, resr)["metrics"], "start, mount rigid (monolithic)"))
    path = os.path.join(out_dir, "start_with_without_mount.png")
    plots.plot_with_without(runs, path)
    print(f"\nplot: {path}")
    if recording:
        print(f"open {recording} in Foxglove with the layout config/foxglove/dct_mount_sim.json")
    return EXIT_OK


def cmd_bag_reindex(args) -> int:
    """Rebuild summary, indexes and metadata.yaml of a bag from its complete chunks."""
    from .recording.errors import BagError
    from .recording.reindex import reindex

    try:
        report = reindex(args.bag)
    except BagError as exc:
        print(f"dct-mount-sim bag reindex: error: {exc}", file=sys.stderr)
        return EXIT_INPUT
    print(report.summary())
    return EXIT_OK


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="dct-mount-sim", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("simulate", help="run a scenario with the monolithic solver, print jerk metrics")
    add_config_arguments(p)
    p.add_argument("--json", default=None, metavar="FILE", help="write metrics JSON")
    p.add_argument("--csv", default=None, metavar="FILE", help="write the 1 kHz time series")
    p.add_argument("--runner", choices=("monolithic", "cosim"), default="monolithic",
                   help="monolithic solver (default) or the in-process co-simulation runner")
    p.set_defaults(func=cmd_simulate)
    p = sub.add_parser("modes", help="natural frequencies and energy decoupling of the mounting system")
    add_config_arguments(p, scenario=False)
    p.add_argument("--json", default=None, metavar="FILE", help="write the modal results as JSON")
    p.add_argument("--print-json", action="store_true", help=argparse.SUPPRESS)
    p.set_defaults(func=cmd_modes)
    p = sub.add_parser("demo", help="the main job: start scenario as a node set with recording, with/without "
                       "mount tables and a plot")
    p.add_argument("--out", default="out", help="folder for the plot (default out/)")
    p.add_argument("--no-ros", action="store_true", help="skip the ROS node set (monolithic runs only)")
    add_config_arguments(p, scenario=False)
    p.set_defaults(func=cmd_demo)
    p = sub.add_parser("bag", help="bag maintenance (reindex)")
    bag_sub = p.add_subparsers(dest="bag_command", required=True)
    p = bag_sub.add_parser("reindex", help="rebuild summary, indexes and metadata.yaml of a bag whose writer "
                           "did not finish (killed, disk full) from every complete chunk; the original is kept "
                           "as <file>.orig")
    p.add_argument("bag", metavar="BAG", help="bag folder or .mcap file")
    p.set_defaults(func=cmd_bag_reindex)
    # the command modules are imported here, not at the top, so importing this module stays light
    from . import comfort, describe
    from .launch import cli_glue
    from .measurement import cli as measurement_cli
    from .recording import replay
    from .ros import interface
    from .studies import cli as studies_cli
    from .studies import metrics_doc

    for module, name, helptext, adder, runner in (
        (cli_glue, "launch", "start the ROS 2 node set for a scenario", "add_launch_arguments", "run_launch"),
        (replay, "replay", "republish a recording on its topics with /clock", "add_replay_arguments", "run_replay"),
        (comfort, "comfort", "driveability metrics (ISO 2631-1 weighted acceleration, shuffle, "
         "response, rating) of a CSV or MCAP acceleration trace", "add_comfort_arguments", "run_comfort"),
        (metrics_doc, "metrics-doc", "docs/metrics.md: the driveability metrics' "
         "definitions, the rating and the three scenarios with and without mount", "add_arguments", "run"),
        (describe, "describe", "print a scenario's timeline (pedal, gears, events, controller)",
         "add_arguments", "run"),
        (interface, "interface", "print the ROS interface (topics, QoS, fields) from the code",
         "add_arguments", "run"),
    ):
        sp = sub.add_parser(name, help=helptext)
        getattr(module, adder)(sp)
        sp.set_defaults(func=getattr(module, runner))
    measurement_cli.register(sub)
    studies_cli.register(sub)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    from .launch import LaunchError

    try:
        rc = int(args.func(args) or 0)
        sys.stdout.flush()  # inside the try: a closed pipe shows here, not at interpreter exit
        return rc
    except (ConfigError, InputError, LaunchError, DriveabilityError) as exc:
        print(f"dct-mount-sim: error: {exc}", file=sys.stderr)
        return EXIT_INPUT
    except KeyboardInterrupt:
        print("dct-mount-sim: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # the reader of stdout went away (``... | head``): stop quietly, as other tools do; stdout
        # goes to /dev/null so that the interpreter's final flush does not raise again
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 128 + signal.SIGPIPE
    except RuntimeError as exc:  # SimulationError, CosimError
        print(f"dct-mount-sim: error: {exc}", file=sys.stderr)
        return EXIT_RUN


if __name__ == "__main__":
    sys.exit(main())
