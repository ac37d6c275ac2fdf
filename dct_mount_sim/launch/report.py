"""The run report of a launch: result collection, metrics, recording audit, clock summary.

:func:`collect` turns a finished :class:`~.supervisor.LaunchHandle` into the result dict (the
``--json`` document): the scenario and times, sim_clock's summary (``<run dir>/sim_clock_summary.json``:
achieved rtf, ticks per second, lateness, ``t0_monotonic`` for ``startup_s``), the CPU seconds
of every child, the per-topic tick coverage of the bag (:mod:`.coverage`) and the jerk and
driveability metrics of ``mount_vehicle``'s results file (``<run dir>/results/mount_vehicle.npz``,
see :meth:`dct_mount_sim.ros.lockstep.Participant.write_results`: field ``jerk`` of
``vehicle_state``, m/s^3, at its field ``t``, for ``dct_mount_sim.metrics.compute_metrics``).
:func:`format_metrics` prints it. Nothing here starts or stops a process.
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

from dct_mount_sim.ros.backend import h_ns


def collect(handle, wall: float) -> dict:
    """The run result of a finished launch ``handle`` (:class:`~.supervisor.LaunchHandle`): scenario,
    times, clock summary, CPU per child, the recording audit and the jerk metrics."""
    h = handle
    cfg = h.config
    sim_time = float(cfg.scenario.duration_s)
    out = {"scenario": str(cfg.scenario.name), "mount": str(getattr(cfg, "mount_mode", "")),
           "sim_time_s": sim_time, "wall_time_s": wall, "metrics": {},
           "rtf": None, "recording": h.recording_path, "domain_id": h.domain_id,
           "single_process": h.single_process, "spawn": h.spawn,
           "layout": [list(g) for g in h.layout]}
    summary = clock_summary(h.run_dir)
    if summary:
        out["rtf"] = summary.get("rtf_achieved")
        out["wall_time_s"] = summary.get("wall_time_s", wall)
        out["ticks_per_s"] = summary.get("ticks_per_s")
        out["overruns"] = summary.get("overruns")
        out["overrun_ticks"] = summary.get("overrun_ticks")
        if summary.get("lateness_ms") is not None:
            out["lateness_ms"] = summary["lateness_ms"]
        t0 = summary.get("t0_monotonic")
        if t0 is not None:
            # launch command -> first granted tick (same CLOCK_MONOTONIC in every process)
            out["startup_s"] = t0 - (h.t_command if h.t_command is not None else h.t_start)
            out["startup_wait_s"] = summary.get("startup_wait_s")
    out["compiled_kernels"] = h.compiled_kernels
    out["launch_wall_time_s"] = wall
    if h.reindex_report:
        out["recording_reindexed"] = h.reindex_report
    out["cpu_s"] = {c.name: c.cpu_s for c in h.children}
    if h.recording_path and h.returncode == 0:
        out.update(check_recording(h.recording_path, h.n_ticks, h_ns(cfg), h.human_period_ticks,
                                   h.without))
    res = h.results_dir / "mount_vehicle.npz"
    if res.is_file() and "mount_vehicle" not in h.without:
        import numpy as np

        with np.load(res) as d:
            vs = np.array(d["vehicle_state"])
        # rows 1..N = outputs of ticks 0..N-1, the rows the in-process runner reports;
        # fields by name (dct_mount_sim.cosim.ports): t s, accel m/s^2, jerk m/s^3
        from dct_mount_sim.cosim.unit import PortSpec

        spec = PortSpec.declared("vehicle_state", 1)
        t, accel, jerk = vs[1:, spec.index("t")], vs[1:, spec.index("accel")], vs[1:, spec.index("jerk")]
        out["sim_time_s"] = float(t[-1] - t[0])  # as `simulate` reports it
        from dct_mount_sim.metrics import compute_metrics

        try:
            out["metrics"] = _jsonable(compute_metrics(t, jerk, cfg.scenario, accel=accel))
        except Exception as exc:  # noqa: BLE001 - report, keep the run result
            out["metrics_error"] = f"{type(exc).__name__}: {exc}"
    return out


def check_recording(recording_path: str, n_ticks: int, h_ns: int, human_period_ticks: int,
                    without=()) -> dict:
    """Per-topic tick coverage of the bag against what the run published
    (:mod:`dct_mount_sim.launch.coverage`); a shortfall makes the launch fail."""
    try:
        from .coverage import check

        cov = check(recording_path, n_ticks, h_ns, human_period_ticks, without)
        from dct_mount_sim.recording.bag_reader import bag_info

        info = bag_info(recording_path)
    except Exception as exc:  # noqa: BLE001 - report: the recording cannot be trusted
        return {"recording_complete": False, "recording_error": f"{type(exc).__name__}: {exc}"}
    out = {"recording_complete": cov["complete"], "recording_messages": info.get("message_count"),
           "recording_coverage": cov["topics"]}
    bad = {t: c for t, c in cov["topics"].items() if not c["complete"]}
    # fewer messages than ticks: the recorder fell behind or lost some; more (or repeated stamps):
    # another publisher on the topic, not a slow recorder
    missing = {t: [c["count"], c["expected"]] for t, c in bad.items()
               if c["count"] < c["expected"] or c.get("missing_count")}
    extra = {t: [c["count"], c["expected"]] for t, c in bad.items()
             if t not in missing and (c["count"] > c["expected"] or c.get("repeats"))}
    if missing:
        out["recording_missing"] = missing
    if extra:
        out["recording_extra"] = extra
    if cov["short"]:
        out["recording_short"] = cov["short"]
    return out


def clock_summary(run_dir: Path) -> dict | None:
    """sim_clock's run summary (``<run dir>/sim_clock_summary.json``), None when it has none."""
    path = Path(run_dir) / "sim_clock_summary.json"
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def _jsonable(obj):
    import numpy as np

    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    return obj


def _ends_with_magic(path: Path) -> bool:
    """The MCAP file ends with its closing magic (its writer finished it)."""
    magic = b"\x89MCAP0\r\n"
    try:
        with open(path, "rb") as f:
            f.seek(0, os.SEEK_END)
            if f.tell() < 2 * len(magic):
                return False
            f.seek(-len(magic), os.SEEK_END)
            return f.read() == magic
    except OSError:
        return False




def recover_recording(recording_path: str | None) -> str | None:
    """A bag whose recorder did not finish it (killed, disk full) is reindexed at once; returns the
    reindex summary, None when nothing was reindexed."""
    if not recording_path:
        return None
    bag = Path(recording_path)
    files = sorted(bag.glob("*.mcap")) if bag.is_dir() else []
    if not files:
        return None
    finished = (bag / "metadata.yaml").is_file() and all(_ends_with_magic(f) for f in files)
    if finished:
        return None
    from dct_mount_sim.recording.errors import BagError
    from dct_mount_sim.recording.reindex import reindex

    try:
        rep = reindex(bag)
    except BagError as exc:
        print(f"launch: the recorder did not finish {bag}; reindexing it failed: {exc}",
              file=sys.stderr, flush=True)
        return None
    print(f"launch: the recorder did not finish its bag; ran `dct-mount-sim bag reindex`: "
          f"{rep.summary().splitlines()[0]}", file=sys.stderr, flush=True)
    for line in rep.summary().splitlines()[1:]:
        print(f"launch: {line.strip()}", file=sys.stderr, flush=True)
    return rep.summary()


def lateness_text(result: dict) -> str:
    """``p50 .., p99 .., max .. (N /clock deadlines), overruns M`` of a paced run's result."""
    late = result["lateness_ms"]
    return (f"p50 {late['p50']:.3f}, p99 {late['p99']:.3f}, max {late['max']:.3f} ({late['deadlines']} /clock "
            f"deadlines), overruns {result.get('overruns')}")


def format_metrics(result: dict) -> str:
    """The run summary and metric table printed at the end of a run."""
    rows = [("scenario", result.get("scenario")), ("mount", result.get("mount")),
            ("sim_time_s", result.get("sim_time_s")), ("wall_time_s", result.get("wall_time_s")),
            ("rtf", result.get("rtf")), ("ticks_per_s", result.get("ticks_per_s")),
            ("startup_s", result.get("startup_s")),
            *([("lateness_ms", lateness_text(result))] if result.get("lateness_ms") else []),
            ("recording", result.get("recording"))]
    width = max(len(k) for k, _ in rows)
    out = [f"{k:<{width}}  {f'{v:.6g}' if isinstance(v, float) else v}" for k, v in rows]
    metrics = result.get("metrics") or {}
    if metrics:
        from dct_mount_sim.metrics import format_table

        try:
            out += ["", format_table(metrics, "jerk metrics")]
        except (KeyError, TypeError, ValueError):
            out += [f"{k}: {v}" for k, v in metrics.items()]
    if result.get("recording_missing"):
        worst = min(result["recording_missing"].items(), key=lambda kv: kv[1][0] / max(kv[1][1], 1))
        out.append(f"WARNING: recording incomplete ({len(result['recording_missing'])} topics short, e.g. "
                   f"{worst[0]}: {worst[1][0]} of {worst[1][1]} messages): the recorder fell behind; "
                   "use --rtf (pacing) or --human-period-ticks N")
    if result.get("recording_extra"):
        topic, (got, want) = next(iter(result["recording_extra"].items()))
        out.append(f"WARNING: recording has more messages than ticks on {len(result['recording_extra'])} topic(s), "
                   f"e.g. {topic}: {got} for {want} ticks: another publisher on the topic?")
    if result.get("metrics_error"):
        out.append(f"metrics: {result['metrics_error']}")
    return "\n".join(out)
