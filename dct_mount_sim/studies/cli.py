"""Study sub-commands of ``dct-mount-sim``: sweep, optimize, plot, validate, calibrate, tolerance,
sensitivity.

Registered by :func:`dct_mount_sim.cli.build_parser` through :func:`register`. Exit codes as
the main CLI: 0 ok, 1 run failed (every sweep case failed, no optimum found), 2 bad input
(one-line ``dct-mount-sim: error: ...``, nothing written).
"""

from __future__ import annotations

import argparse
import os
import sys

from ..atomic import write_text_atomic
from ..cli_args import add_config_arguments
from ..cli_args import check_output_path as _check_out
from ..errors import EXIT_OK, EXIT_RUN, InputError


def _positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {v}")
    return v


def _nonneg_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {text!r}") from None
    if v < 0:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {v}")
    return v


def _add_common(p, jobs=True):
    if jobs:
        p.add_argument("--jobs", type=_positive_int, default=None, metavar="N",
                       help="parallel worker processes (default: the CPUs available; 1 = in-process)")
        p.add_argument("--dask", default=None, metavar="ADDRESS",
                       help="run the cases on a Dask distributed scheduler (tcp://HOST:PORT), or on a "
                            "LocalCluster of N worker processes (local:N); not with --jobs")
    p.add_argument("--quiet", action="store_true", help="no progress bar on stderr")


def _executor(args):
    """Context manager: the Dask executor of ``--dask`` (None: ``--jobs`` local processes)."""
    from .runner import open_dask, parse_dask_address

    addr = getattr(args, "dask", None)
    if addr:
        parse_dask_address(addr)
        if args.jobs is not None:
            raise InputError(f"--dask {addr}: not with --jobs (the cluster's workers are the parallelism)")
    return open_dask(addr)


# ---------------------------------------------------------------- sweep
def cmd_sweep(args) -> int:
    from ..results import write_json_atomic
    from .sweep import format_sweep, run_sweep

    _check_out(args.json, "--json")
    _check_out(args.plot, "--plot", ".png")
    if not args.vary:
        raise InputError("sweep: give at least one --vary KEY=V1,V2,...")
    signals = ("time_s", "jerk_m_s3") if args.plot else ()
    with _executor(args) as ex:
        res = run_sweep(args.scenario, args.vary, executor=ex, jobs=args.jobs, no_mount=args.no_mount,
                        overrides=args.overrides, vehicle_path=args.vehicle_config, progress=not args.quiet,
                        signals=signals)
    print(format_sweep(res))
    if args.json:
        write_json_atomic(args.json, res.to_json())
        print(f"json: {args.json}")
    if args.plot:
        from .plots import plot_sweep

        plot_sweep(res, args.plot)
        print(f"plot: {args.plot}")
    return EXIT_RUN if len(res.failed) == len(res.cases) else EXIT_OK


# ---------------------------------------------------------------- optimize
def _parse_constraint(text: str | None):
    from . import keys as K
    from .optimize import DEFAULT_BAND_HZ

    if text is None:
        return DEFAULT_BAND_HZ
    if text.strip().lower() == "none":
        return None
    name, sep, rng = text.partition("=")
    if not sep or name.strip() != "modes_hz":
        raise InputError(f"--constraint {text}: expected modes_hz=LO:HI or none")
    return K.parse_band(rng, "--constraint modes_hz")


def cmd_optimize(args) -> int:
    from ..results import write_json_atomic
    from .optimize import format_optimize, optimize

    _check_out(args.json, "--json")
    band = _parse_constraint(args.constraint)
    if not args.vary:
        raise InputError("optimize: give at least one --vary KEY=LO:HI")
    with _executor(args) as ex:
        doc = optimize(args.scenario, args.vary, objective=args.objective, window=args.window, band=band,
                       overrides=args.overrides, no_mount=args.no_mount, vehicle_path=args.vehicle_config,
                       executor=ex, jobs=args.jobs, maxiter=args.maxiter, popsize=args.popsize, seed=args.seed,
                       progress=not args.quiet)
    print(format_optimize(doc))
    if args.json:
        write_json_atomic(args.json, doc)
        print(f"json: {args.json}")
    return EXIT_OK if doc["optimum"] is not None else EXIT_RUN


# ---------------------------------------------------------------- plot
def cmd_plot(args) -> int:
    from . import plots
    from .keys import normalize_overrides

    if not (args.csv or args.mcap or args.scenario):
        raise InputError("plot: give a SCENARIO to run, or --csv FILE / --mcap BAG")
    if os.path.exists(args.out) and not os.path.isdir(args.out):
        raise InputError(f"--out {args.out}: exists and is not a directory")
    overrides = normalize_overrides(args.overrides)
    events = []
    cfg = None
    if args.scenario:
        from ..solvers.stability import load_run_config

        cfg = load_run_config(args.scenario, overrides, vehicle_path=args.vehicle_config)
        events = list(cfg.scenario.events)
    runs = []
    if args.csv or args.mcap:
        for path in args.csv:
            runs.append(plots.from_csv(path, events=events))
        for path in args.mcap:
            runs.append(plots.from_mcap(path, events=events))
        prefix = args.prefix or runs[0].label
        title = ", ".join(r.label for r in runs)
    else:
        from ..results import COLUMNS
        from .runner import CaseSpec
        from .sweep import run_specs

        specs = [CaseSpec(args.scenario, tuple(overrides), nm, args.vehicle_config, {"mount": m}, tuple(COLUMNS))
                 for nm, m in ((False, "6dof"), (True, "rigid"))]
        with _executor(args) as ex:
            results = run_specs(specs, executor=ex, jobs=args.jobs, progress=not args.quiet,
                                label=f"plot {cfg.scenario.name}")
        for spec, r in zip(specs, results, strict=True):
            if "error" in r:
                print(f"dct-mount-sim: error: {spec.label['mount']} run failed: {r['error']}", file=sys.stderr)
                return EXIT_RUN
            runs.append(plots.from_signals(r["signals"], spec.label["mount"], r["events"]))
        prefix = args.prefix or cfg.scenario.name
        title = f"{cfg.scenario.name}: with and without powertrain mount"
    os.makedirs(args.out, exist_ok=True)
    paths = plots.write_figures(runs, args.out, prefix, title)
    for p in paths:
        print(f"plot: {p}")
    if not paths:
        print("dct-mount-sim: error: nothing to plot (no known signals)", file=sys.stderr)
        return EXIT_RUN
    return EXIT_OK


# ---------------------------------------------------------------- validate
def cmd_validate(args) -> int:
    from ..results import write_json_atomic
    from .validation import format_text, markdown, run_validation

    _check_out(args.write, "--write")
    _check_out(args.json, "--json")
    with _executor(args) as ex:
        report = run_validation(executor=ex, jobs=args.jobs, overrides=args.overrides,
                                vehicle_path=args.vehicle_config, progress=not args.quiet)
    print(format_text(report))
    if args.write:
        write_text_atomic(args.write, markdown(report))
        print(f"written: {args.write}")
    if args.json:
        write_json_atomic(args.json, {
            "fingerprint": report.fingerprint,
            "rows": [{"case": r.target.id, "scenario": r.target.scenario, "window": r.target.window,
                      "mount": r.target.mount, "metric": r.target.metric, "paper": r.target.paper, "ours": r.ours,
                      "ratio": r.ratio, "same_direction": r.same_direction, "dominant_hz": r.dominant_hz,
                      "dominant_detrended_hz": r.dominant_detrended_hz, "error": r.error,
                      "driveability": r.drive} for r in report.rows]})
    return EXIT_OK


# ---------------------------------------------------------------- calibrate
def cmd_calibrate(args) -> int:
    from .calibrate import calibrate, format_calibration, print_calibration

    if args.measurement:
        from .calibrate_measurement import cmd_calibrate_measurement

        return cmd_calibrate_measurement(args)
    if args.scenario:
        raise InputError(f"calibrate {args.scenario}: a SCENARIO is for --measurement FILE (targets name their "
                         f"scenario)")
    _check_out(args.json, "--json")
    if not args.vary:
        raise InputError("calibrate: give at least one --vary KEY=LO:HI")
    with _executor(args) as ex:
        doc = calibrate(args.vary, args.target, overrides=args.overrides, vehicle_path=args.vehicle_config,
                        executor=ex, jobs=args.jobs, maxiter=args.maxiter, popsize=args.popsize, seed=args.seed,
                        progress=not args.quiet, command=_calibrate_command(args),
                        require_rising_frequency=args.require_rising_frequency,
                        require_directions=args.require_directions)
    print_calibration(format_calibration(doc), doc, args.json)
    return EXIT_OK


def _calibrate_command(args) -> str:
    import shlex

    parts = ["dct-mount-sim", "calibrate"] + ([args.scenario] if getattr(args, "scenario", None) else [])
    for opt, vals in (("--vary", args.vary), ("--target", args.target), ("--set", args.overrides),
                      ("--signal", getattr(args, "signal", []))):
        for v in vals:
            parts += [opt, v]
    parts += ["--maxiter", str(args.maxiter), "--popsize", str(args.popsize), "--seed", str(args.seed)]
    if args.vehicle_config:
        parts += ["--vehicle-config", args.vehicle_config]
    if args.require_rising_frequency:
        parts.append("--require-rising-frequency")
    if args.require_directions:
        parts.append("--require-directions")
    for opt in ("measurement", "map_path", "dbc", "max_offset", "refine"):
        if getattr(args, opt, None) is not None:
            parts += ["--" + opt.replace("_path", "").replace("_", "-"), str(getattr(args, opt))]
    return shlex.join(parts)


# ---------------------------------------------------------------- tolerance
def cmd_tolerance(args) -> int:
    from ..results import write_json_atomic
    from .tolerance import format_tolerance, plot_tolerance, tolerance

    _check_out(args.json, "--json")
    _check_out(args.plot, "--plot", ".png")
    if not args.spread:
        raise InputError("tolerance: give at least one --spread KEY=±PCT")
    with _executor(args) as ex:
        doc = tolerance(args.scenario, args.spread, samples=args.samples, method=args.method, seed=args.seed,
                        limits=args.limit, overrides=args.overrides, no_mount=args.no_mount,
                        vehicle_path=args.vehicle_config, executor=ex, jobs=args.jobs, progress=not args.quiet)
    print(format_tolerance(doc))
    if args.json:
        write_json_atomic(args.json, doc)
        print(f"json: {args.json}")
    if args.plot and doc["stats"]:
        plot_tolerance(doc, args.plot)
        print(f"plot: {args.plot}")
    return EXIT_OK if doc["stats"] else EXIT_RUN


# ---------------------------------------------------------------- sensitivity
def cmd_sensitivity(args) -> int:
    from ..results import write_json_atomic
    from .sensitivity import check_metric_names, format_sensitivity, plot_sensitivity, sensitivity

    _check_out(args.json, "--json")
    _check_out(args.plot, "--plot", ".png")
    check_metric_names(args.metric)
    if not args.vary:
        raise InputError("sensitivity: give at least one --vary KEY=LO:HI")
    samples = args.samples if args.samples is not None else (64 if args.method == "sobol" else 10)
    with _executor(args) as ex:
        doc = sensitivity(args.scenario, args.vary, samples=samples, method=args.method, groups=args.group,
                          seed=args.seed, overrides=args.overrides, no_mount=args.no_mount,
                          vehicle_path=args.vehicle_config, executor=ex, jobs=args.jobs, progress=not args.quiet,
                          metrics=args.metric)
    print(format_sensitivity(doc, args.metric))
    if args.json:
        write_json_atomic(args.json, doc)
        print(f"json: {args.json}")
    if doc["indices"] is None:
        print(f"dct-mount-sim: error: sensitivity: {doc['error']}", file=sys.stderr)
        return EXIT_RUN
    if args.plot:
        plot_sensitivity(doc, args.plot, args.metric)
        print(f"plot: {args.plot}")
    return EXIT_OK


def _add_budget(p, maxiter=3, popsize=4):
    p.add_argument("--maxiter", type=_nonneg_int, default=maxiter,
                   help=f"differential-evolution generations (default {maxiter})")
    p.add_argument("--popsize", type=_positive_int, default=popsize,
                   help=f"population per varied key (default {popsize}; population >= 5)")
    p.add_argument("--seed", type=int, default=1, help="random seed (default 1)")


def register(sub) -> None:
    """Add the study sub-commands to the main parser's sub-parsers."""
    p = sub.add_parser("sweep", help="full-factorial parameter sweep in parallel, jerk metrics per case",
                       description="Run every combination of the --vary values. Values: numbers or fractions a/b.")
    add_config_arguments(p)
    p.add_argument("--vary", action="append", default=[], metavar="KEY=V1,V2,...",
                   help="a key and its values, e.g. mount.stiffness_scale=1/3,1,3 (repeatable; KEY[i] for a "
                        "list element)")
    p.add_argument("--json", default=None, metavar="FILE", help="write all cases (metrics or error) as JSON")
    p.add_argument("--plot", default=None, metavar="FILE.png", help="jerk overlay and metric-per-value figure")
    _add_common(p)
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("optimize", help="minimise a jerk metric over bounded keys with a mount-mode constraint")
    add_config_arguments(p)
    p.add_argument("--objective", default="jerk_amplitude",
                   help="jerk_amplitude (default), jerk_rms, jerk_max_abs, or a driveability key (a_w_m_s2, "
                   "mtvv_m_s2, vdv_m_s1_75, kick_m_s2, rating (maximised), ...; docs/metrics.md)")
    p.add_argument("--vary", action="append", default=[], metavar="KEY=LO:HI", help="a bounded key (repeatable)")
    p.add_argument("--constraint", default=None, metavar="modes_hz=LO:HI",
                   help="every mount mode inside LO..HI Hz (default modes_hz=5:20; 'none' to disable)")
    p.add_argument("--window", default=None, help="event window (default: the scenario's first)")
    p.add_argument("--json", default=None, metavar="FILE", help="write the result and history as JSON")
    _add_budget(p)
    _add_common(p)
    p.set_defaults(func=cmd_optimize)

    p = sub.add_parser("plot", help="Fig. 6-8 style figures: run with/without mount, or from --csv / --mcap")
    p.add_argument("scenario", nargs="?", default=None,
                   help="scenario to run with and without mount (with --csv/--mcap: only its event windows)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a parameter (repeatable)")
    p.add_argument("--vehicle-config", default=None, help="alternative vehicle YAML")
    p.add_argument("--csv", action="append", default=[], metavar="FILE", help="a CSV of simulate --csv (repeatable)")
    p.add_argument("--mcap", action="append", default=[], metavar="BAG", help="a recording (repeatable)")
    p.add_argument("--out", default="out", metavar="DIR", help="output folder (default out/)")
    p.add_argument("--prefix", default=None, help="file name prefix (default: scenario or file name)")
    _add_common(p)
    p.set_defaults(func=cmd_plot)

    p = sub.add_parser("validate", help="compare with the paper's numbers; --write docs/validation.md")
    p.add_argument("--write", default=None, metavar="FILE", help="write the markdown report (docs/validation.md)")
    p.add_argument("--json", default=None, metavar="FILE", help="write the rows as JSON")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a parameter in every case (repeatable)")
    p.add_argument("--vehicle-config", default=None, help="alternative vehicle YAML")
    _add_common(p)
    p.set_defaults(func=cmd_validate)

    p = sub.add_parser("calibrate", help="fit bounded keys to jerk targets or to a measurement (prints YAML, never "
                                         "edits config)")
    p.add_argument("scenario", nargs="?", default=None,
                   help="with --measurement: the scenario the measurement was taken in")
    p.add_argument("--vary", action="append", default=[], metavar="KEY=LO:HI", help="a bounded key (repeatable)")
    p.add_argument("--target", action="append", default=[], metavar="CASE=VALUE",
                   help="SCENARIO.WINDOW.MOUNT[.METRIC][@KEY=V,...]=VALUE, or 'paper' (default: "
                        "start.launch.6dof=54 and start.launch.rigid=4)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a parameter in every run (repeatable)")
    p.add_argument("--vehicle-config", default=None, help="alternative vehicle YAML")
    p.add_argument("--json", default=None, metavar="FILE", help="write best set, provenance and history as JSON")
    p.add_argument("--require-rising-frequency", action="store_true",
                   help="also run the start stiffness sweep (x1/3, x1, x3) and penalise a de-trended dominant "
                        "launch frequency that does not rise by >= 2 Hz per step (paper Fig. 9a)")
    p.add_argument("--require-directions", action="store_true",
                   help="also run every validation row of the targets' scenarios and add 1 to the cost per row "
                        "whose direction disagrees with the paper")
    from ..measurement.cli import add_measurement_arguments

    add_measurement_arguments(p, required=False)
    p.add_argument("--signal", action="append", default=[], metavar="ROLE[=W]",
                   help="with --measurement: a signal to fit and its weight (repeatable; default: the map's "
                        "weights, else accel, engine_speed, speed)")
    p.add_argument("--refine", type=_nonneg_int, default=3, metavar="N",
                   help="with --measurement: rounds of parabolic refinement after the evolution (default 3)")
    _add_budget(p)
    _add_common(p)
    p.set_defaults(func=cmd_calibrate)

    p = sub.add_parser("tolerance", help="spread of every metric over tolerance bands (Monte Carlo / Latin hypercube)",
                       description="Draw each --spread key uniformly in nominal x (1 +- PCT/100) and report, per "
                                   "window and metric, mean, std, 5/50/95th percentiles and P(> --limit).")
    add_config_arguments(p)
    p.add_argument("--spread", action="append", default=[], metavar="KEY=±PCT",
                   help="a key and its tolerance in percent of its value, e.g. mount.stiffness_scale=±15 "
                        "(also +-15 or 15; repeatable)")
    p.add_argument("--samples", type=_positive_int, default=256, help="number of cases (default 256, minimum 20)")
    p.add_argument("--method", default="lhs", choices=("mc", "lhs"),
                   help="lhs: Latin hypercube (default); mc: plain Monte Carlo")
    p.add_argument("--limit", action="append", default=[], metavar="METRIC=VALUE",
                   help="report P(metric > VALUE); METRIC is WINDOW.METRIC or METRIC for every window (repeatable)")
    p.add_argument("--seed", type=int, default=1, help="random seed (default 1)")
    p.add_argument("--json", default=None, metavar="FILE", help="write statistics and every case as JSON")
    p.add_argument("--plot", default=None, metavar="FILE.png",
                   help="histograms of every metric and a scatter against the most influential key")
    _add_common(p)
    p.set_defaults(func=cmd_tolerance)

    p = sub.add_parser("sensitivity", help="global sensitivity (SALib): Sobol S1/ST with intervals, or Morris",
                       description="Sobol indices (Saltelli sampling, N (D + 2) runs) or Morris screening "
                                   "(N (D + 1) runs) of every window metric over bounded keys.")
    add_config_arguments(p)
    p.add_argument("--vary", action="append", default=[], metavar="KEY=LO:HI",
                   help="a key and its range, uniform (repeatable; KEY[i] for a list element, e.g. "
                        "mount.left.position_m[2]=0.43:0.47)")
    p.add_argument("--group", action="append", default=[], metavar="NAME=KEY,KEY,...",
                   help="treat these --vary keys as one factor NAME (e.g. the three coordinates of a mount)")
    p.add_argument("--samples", type=_positive_int, default=None,
                   help="Sobol: base samples N, a power of 2 >= 16 (default 64); Morris: trajectories >= 4 "
                        "(default 10)")
    p.add_argument("--method", default="sobol", choices=("sobol", "morris"),
                   help="sobol (default): S1 and ST indices; morris: elementary-effects screening")
    p.add_argument("--metric", action="append", default=[], metavar="METRIC",
                   help="metric shown in the table and plot (WINDOW.METRIC or METRIC for every window; "
                        "default jerk_amplitude_m_s3; the JSON has all)")
    p.add_argument("--seed", type=int, default=1, help="random seed (default 1)")
    p.add_argument("--json", default=None, metavar="FILE", help="write indices and every case as JSON")
    p.add_argument("--plot", default=None, metavar="FILE.png", help="bar chart of S1 and ST (mu* and sigma)")
    _add_common(p)
    p.set_defaults(func=cmd_sensitivity)
