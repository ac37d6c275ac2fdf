"""Start the ROS node set (the project's own launcher; no ros2 launch needed).

:func:`start` composes the three parts of a launch:

1. :mod:`.spec`: the options of the call as a :class:`~.spec.LaunchSpec` (one declared
   parameter table, :data:`~.spec.PARAMS`), validated once (a one-line :class:`LaunchError`,
   nothing started); the configuration resolved once (vehicle parameters, scenario with its
   ``base:`` files, ``--set`` overrides) and written into the run folder as
   ``config.resolved.yaml``, with one parameter file ``params.yaml`` (``/**`` common section
   plus one section per node) that names it;
2. :mod:`.supervisor`: one process per node group (``python -m MODULE --ros-args --params-file
   FILE`` or a fork of the launcher) plus the recorder, watched and stopped by the returned
   :class:`LaunchHandle`;
3. :mod:`.report`: the run result (times, clock summary, recording audit, metrics) once the run
   has ended.
"""

from __future__ import annotations

import shutil
import sys
import tempfile
import time
from pathlib import Path

from dct_mount_sim.ros import backend as B
from dct_mount_sim.ros.lockstep import warm_up_units

from . import domain_lock
from .report import format_metrics, lateness_text
from .spec import (
    COMFORT_MIN_RATE_HZ,
    COMFORT_NODE,
    DEFAULT_LAYOUT,
    DEFAULT_SCHED,
    HUMAN_BURST_RECORDING,
    LAYOUTS,
    PARAMS,
    RECORDER_NODE,
    RESOLVED_CONFIG,
    SCHED_POLICIES,
    SPAWN_MODES,
    LaunchError,
    LaunchSpec,
    default_domain_id,
    fork_is_safe,
    from_call,
    node_parameters,
    parse_layout,
    recorded_topics,
    recording_folder,
    resolve,
    signature,
    write_params,
)
from .supervisor import (
    EXIT_CONFIG,
    EXIT_NODE_FAILED,
    EXIT_WRITE_FAILED,
    PROFILE_VARS,
    LaunchHandle,
    apply_loopback_profile,
    child_env,
    loopback_profile,
    process_start_monotonic,
    start_children,
)

__all__ = [
    "COMFORT_MIN_RATE_HZ", "COMFORT_NODE", "DEFAULT_LAYOUT", "DEFAULT_SCHED", "EXIT_CONFIG", "EXIT_NODE_FAILED",
    "EXIT_WRITE_FAILED", "HUMAN_BURST_RECORDING", "LAYOUTS", "PARAMS", "PROFILE_VARS", "RECORDER_NODE",
    "SCHED_POLICIES", "SPAWN_MODES", "LaunchError", "LaunchHandle", "LaunchSpec", "apply_loopback_profile",
    "default_domain_id", "fork_is_safe", "format_metrics", "lateness_text", "loopback_profile", "parse_layout",
    "process_start_monotonic", "start", "write_params",
]


def start(*args, **kwargs) -> LaunchHandle:
    """Validate, then start the node set; returns a :class:`LaunchHandle` at once.

    The parameters are those of :data:`.spec.PARAMS` (``help(start)`` shows the signature;
    docs/interfaces.md, "Launcher", describes each). Raises :class:`LaunchError` for a bad
    argument (nothing was started).
    """
    t_call = time.monotonic()
    spec = from_call(*args, **kwargs)
    spec.validate()
    groups = spec.groups()
    forking = spec.forking()
    lock = domain_lock.acquire(spec.domain_id)  # before anything starts: DomainTaken if another set runs
    try:
        handle = _start_locked(spec, groups, forking, t_call)
    except BaseException:
        lock.release()
        raise
    handle.domain_lock = lock
    return handle


def _start_locked(spec, groups, forking: bool, t_call: float) -> LaunchHandle:
    cold = False
    if spec.warm_up and spec.backend in ("", B.DEFAULT_BACKEND):
        from dct_mount_sim.warmup import cache_is_cold, cold_message

        cold = cache_is_cold()
        if cold:  # loading the units below compiles the first kernel already
            print(cold_message("launch: "), file=sys.stderr, flush=True)
    res = resolve(spec)
    if cold:
        from dct_mount_sim.warmup import warm_kernels

        print(f"launch: kernels compiled in {warm_kernels()['seconds']:.1f} s", file=sys.stderr, flush=True)
    recording_path = recording_folder(spec, res.config)
    # the scenario name is checked (params.validate: no '/', <= 100 characters); the prefix is cut anyway
    run_dir = Path(tempfile.mkdtemp(prefix=f"dct_mount_sim-{res.config.scenario.name[:40]}-"))
    try:
        resolved = run_dir / RESOLVED_CONFIG
        B.write_resolved(resolved, res.backend, res.config)
        if forking:  # the forked children take over the objects behind the file, kernels loaded once, here
            B.remember_resolved(resolved, res.config, res.units, res.n_ticks)
            try:
                warm_up_units(res.units)
            except Exception as exc:  # noqa: BLE001 - the unit's own failure: a bad configuration
                raise LaunchError(f"warm-up: {type(exc).__name__}: {' '.join(str(exc).split())}") from None
        common, per_node = node_parameters(spec, run_dir, recording_path, recorded_topics(spec))
        params = run_dir / "params.yaml"
        write_params(params, common, per_node)
    except (LaunchError, B.BackendError, OSError) as exc:
        shutil.rmtree(run_dir, ignore_errors=True)
        if isinstance(exc, LaunchError):
            raise
        raise LaunchError(f"run folder: {' '.join(str(exc).split())}") from None
    handle = LaunchHandle(scenario=spec.scenario, config=res.config, n_ticks=res.n_ticks, run_dir=run_dir,
                          domain_id=spec.domain_id, recording_path=recording_path, results_dir=run_dir / "results",
                          single_process=len(groups) == 1, rtf=spec.rtf, without=spec.without,
                          keep_run_dir=spec.keep_run_dir, human_period_ticks=spec.human_period_ticks,
                          t_command=t_call if spec.t_command is None else spec.t_command, compiled_kernels=cold,
                          spawn="fork" if forking else "exec", layout=groups)
    start_children(handle, params, child_env(spec.domain_id, spec.discovery), forking=forking, sched=spec.sched,
                   python=spec.python, record=spec.record, record_pace=spec.record_pace, comfort=spec.comfort)
    return handle


start.__signature__ = signature()
