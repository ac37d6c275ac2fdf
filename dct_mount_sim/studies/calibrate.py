"""Calibration machinery (``dct-mount-sim calibrate``): fit bounded keys to jerk targets.

Cost of a parameter set: the mean over the targets of ``ln(ours / target)^2`` (squared log
ratio: a factor 2 too high costs as much as a factor 2 too low); a target whose run failed
costs :data:`FAILED_TERM`. Minimised with scipy's differential evolution (:mod:`.search`),
all runs of a generation in parallel. The result is a JSON document with the best set and
its provenance (date, command, git commit, config fingerprint, targets, achieved values) and
a YAML snippet to paste; config files are never edited here.

Targets: ``SCENARIO.WINDOW.MOUNT[.METRIC][@KEY=V[,KEY=V]]=VALUE`` with MOUNT ``6dof`` (with
mount) or ``rigid`` (without), METRIC ``jerk_amplitude`` (default), any driveability key
(``a_w_m_s2``, ``vdv_m_s1_75``, ``rating``, ...; a value must be > 0), ``jerk_rms``,
``jerk_max_abs``, ``jerk_hf_rms`` or ``clutch1_lock_time`` (s; the first clutch-1 lock in the
window, a failed target when it does not lock there), and optional per-target overrides (the Fig. 9 sweeps:
``start.launch.6dof@mount.stiffness_scale=3=113``). ``paper`` stands for every numeric target
of :data:`.validation.PAPER_TARGETS`.

``require_rising_frequency`` (``--require-rising-frequency``) adds the paper's Fig. 9a frequency
statement as a requirement: the start stiffness sweep (x1/3, x1, x3, the runs of
:data:`.validation.STIFFNESS_SWEEP`) is run for every candidate and
:func:`frequency_rise_term` is added to the cost. ``require_directions``
(``--require-directions``) adds the table's direction checks: every row of
:data:`.validation.PAPER_TARGETS` of the targets' scenarios is evaluated for every candidate
(its runs added) and each row whose direction disagrees with the paper costs
:data:`DIRECTION_TERM`.
"""

from __future__ import annotations

import datetime as _dt
import math
import subprocess
import sys
import time
from dataclasses import dataclass

from ..errors import InputError
from ..metrics import metric_keys
from . import keys as K
from .runner import CaseSpec, Progress, error_text, make_executor, run_all, run_case
from .search import SearchSpace, differential_evolution_search, memo_key, population_size

FAILED_TERM = 100.0
METRICS = {"jerk_amplitude": "jerk_amplitude_m_s3", "jerk_rms": "jerk_rms_m_s3",
           "jerk_max_abs": "jerk_max_abs_m_s3", "jerk_hf_rms": "jerk_hf_rms_m_s3",
           "clutch1_lock_time": "clutch1_lock_time_s"}
METRICS.update({k: k for k in metric_keys() if k not in METRICS.values()})  # the driveability keys (docs/metrics.md)
DEFAULT_TARGETS = ("start.launch.6dof=54", "start.launch.rigid=4")
RISE_MARGIN_HZ = 2.0
"""A step of the stiffness sweep's dominant frequency counts as a rise from this many Hz up."""
RISE_FREQUENCY_METRIC = "jerk_dominant_detrended_hz"
DIRECTION_TERM = 1.0
"""Cost of one validation row whose direction disagrees with the paper (or cannot be checked)."""


def frequency_rise_term(freqs_hz, margin_hz: float = RISE_MARGIN_HZ) -> float:
    """Cost added when a sweep's dominant frequency does not rise with stiffness.

    Parameters
    ----------
    freqs_hz : sequence of float or None
        Dominant jerk frequency [Hz] of each sweep case, in increasing stiffness; ``None``
        for a failed run.

    Returns
    -------
    float
        Sum over consecutive pairs ``(a, b)`` of ``max(0, 1 - (b - a) / margin_hz)``: 0 for a
        rise of at least ``margin_hz``, 1 for equal frequencies, more for a fall. One unit
        costs as much as every amplitude target being a factor ``e`` off.
        :data:`FAILED_TERM` if a run failed.
    """
    if any(f is None for f in freqs_hz):
        return FAILED_TERM
    return float(sum(max(0.0, 1.0 - (b - a) / margin_hz) for a, b in zip(freqs_hz, freqs_hz[1:], strict=False)))


def _cal_key(t) -> tuple:
    """Calibration run key of a validation :class:`~.validation.Target` (formatted set values)."""
    return (t.scenario, t.mount, t.formatted_set)


def direction_rows(scenarios) -> list:
    """The validation rows with a direction check whose scenario is in ``scenarios``, and the
    rows they refer to (:data:`.validation.PAPER_TARGETS` order)."""
    from .validation import PAPER_TARGETS

    checked = [t for t in PAPER_TARGETS if t.scenario in scenarios and t.ref is not None]
    need = {t.id for t in checked} | {t.ref for t in checked}
    return [t for t in PAPER_TARGETS if t.id in need]


def direction_term(rows_targets, results_by_cal_key) -> tuple[float, list]:
    """(cost, ids of the rows that disagree) for :func:`direction_rows` and their run results."""
    from .validation import build_rows

    results = {t.run_key: results_by_cal_key[_cal_key(t)] for t in rows_targets}
    bad = [r.target.id for r in build_rows(rows_targets, results)
           if r.target.ref is not None and r.same_direction is not True]
    return DIRECTION_TERM * len(bad), bad


def rising_frequency_runs() -> list[tuple[tuple, str]]:
    """``[(run_key, window)]`` of the start stiffness sweep, in increasing stiffness."""
    from .validation import STIFFNESS_SWEEP, targets_by_id

    by_id = targets_by_id()
    return [(_cal_key(by_id[tid]), by_id[tid].window) for tid in STIFFNESS_SWEEP]


@dataclass(frozen=True)
class CalTarget:
    case: str
    scenario: str
    window: str
    mount: str
    metric: str
    value: float
    set: tuple = ()   # ((key, formatted value), ...)

    @property
    def run_key(self) -> tuple:
        return (self.scenario, self.mount, self.set)


def _failed(spec, exc) -> dict:
    """Result of a task whose worker failed (crash, cluster error): a failed run."""
    return {"set": dict(spec.label), "error": error_text(exc)}


def parse_target(text: str) -> CalTarget:
    """``SCENARIO.WINDOW.MOUNT[.METRIC][@KEY=V,...]=VALUE`` -> :class:`CalTarget`."""
    if "=" not in text:
        raise InputError(f"--target {text}: expected CASE=VALUE (e.g. start.launch.6dof=54)")
    case, raw = text.rsplit("=", 1)
    value = K.parse_number(raw, f"--target {case}")
    if not value > 0:
        raise InputError(f"--target {case}: target must be > 0 (squared log ratio), got {value:g}")
    head, _, sets = case.partition("@")
    parts = head.split(".")
    if len(parts) not in (3, 4) or not all(parts):
        raise InputError(f"--target {case}: expected SCENARIO.WINDOW.MOUNT[.METRIC]")
    scenario, window, mount = parts[:3]
    if mount not in ("6dof", "rigid"):
        raise InputError(f"--target {case}: mount must be '6dof' (with) or 'rigid' (without), got '{mount}'")
    metric = METRICS["jerk_amplitude"]
    if len(parts) == 4:
        name = parts[3][:-5] if parts[3].endswith("_m_s3") and parts[3] not in METRICS else parts[3]
        if name not in METRICS:
            raise InputError(f"--target {case}: unknown metric '{parts[3]}' (choose from {', '.join(METRICS)})")
        metric = METRICS[name]
    overrides = []
    if sets:
        for item in sets.split(","):
            if "=" not in item:
                raise InputError(f"--target {case}: override '{item}' is not KEY=VALUE")
            k, v = item.split("=", 1)
            overrides.append((k.strip(), K.format_value(K.parse_number(v, f"--target {case}: {k.strip()}"))))
    return CalTarget(case, scenario, window, mount, metric, value, tuple(overrides))


def paper_targets() -> list[CalTarget]:
    """Every numeric target of the validation table."""
    from .validation import PAPER_TARGETS

    out = []
    for t in PAPER_TARGETS:
        if t.paper is None:
            continue
        out.append(CalTarget(t.id, t.scenario, t.window, t.mount, t.metric, float(t.paper), t.formatted_set))
    return out


def parse_targets(texts) -> list[CalTarget]:
    out = []
    for s in texts or DEFAULT_TARGETS:
        out.extend(paper_targets() if s.strip() == "paper" else [parse_target(s)])
    seen = set()
    for t in out:
        if t.case in seen:
            raise InputError(f"--target {t.case}: given twice")
        seen.add(t.case)
    return out


def cost_terms(targets, results_by_key) -> tuple[float, list]:
    """(cost, achieved rows) of one parameter set."""
    rows, total = [], 0.0
    for t in targets:
        r = results_by_key[t.run_key]
        row = {"case": t.case, "target": t.value}
        if "error" in r:
            row["error"] = r["error"]
            total += FAILED_TERM
        elif t.window not in r["metrics"]:
            row["error"] = f"window {t.window} missing"
            total += FAILED_TERM
        elif r["metrics"][t.window].get(t.metric) is None:
            row["error"] = f"no {t.metric} in window {t.window}" + (
                " (clutch 1 does not lock there)" if t.metric == "clutch1_lock_time_s" else "")
            total += FAILED_TERM
        else:
            ours = float(r["metrics"][t.window][t.metric])
            row["ours"] = ours
            row["ratio"] = ours / t.value
            total += math.log(ours / t.value) ** 2 if ours > 0 else FAILED_TERM
        rows.append(row)
    return total / len(targets), rows


def best_inside(history: list[dict], space, infos) -> dict:
    """The lowest-cost evaluated set that is inside ``space`` and has no error (of all sets when
    none is), with ``overrides``: the ``--set`` strings reproducing it."""
    inside = [h for h in history if space.contains(h["set"]) and "error" not in h]
    best = dict(min(inside or history, key=lambda h: h["cost"]))
    best["overrides"] = K.overrides_for(infos, best["set"])
    return best


def provenance(command: str | None, vehicle_path, base, t0: float, message: str, method: str, budget: dict,
               runs: int) -> dict:
    """The provenance block of a calibration result: when, the command, the git commit and the
    configuration's fingerprint, the method, its budget, the runs and the wall time since ``t0``
    (``time.perf_counter()``)."""
    from .validation import config_fingerprint

    return {"date": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
            "command": command if command is not None else " ".join(sys.argv),
            "git_commit": _git_commit(), "config_fingerprint": config_fingerprint(vehicle_path), "set": base,
            "method": method, "budget": budget, "runs": runs, "wall_time_s": time.perf_counter() - t0,
            "message": message}


def _git_commit() -> str | None:
    from ..params.loader import config_dir

    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=str(config_dir()), capture_output=True, text=True,
                             timeout=5, check=False)
        dirty = subprocess.run(["git", "status", "--porcelain", "--", "."], cwd=str(config_dir()),
                               capture_output=True, text=True, timeout=5, check=False)
    except (OSError, subprocess.SubprocessError):
        return None
    if out.returncode != 0:
        return None
    return out.stdout.strip() + (" (config/ modified)" if dirty.stdout.strip() else "")


def calibrate(bounds, targets=None, *, overrides=(), vehicle_path=None, executor=None, jobs=None,
              maxiter: int = 3, popsize: int = 4, seed: int = 1, progress: bool = True, command=None,
              require_rising_frequency: bool = False, require_directions: bool = False) -> dict:
    """Fit ``bounds`` (``[(key, lo, hi)]`` or ``"KEY=LO:HI"``) to ``targets`` (strings or CalTarget).

    With ``require_rising_frequency`` the start stiffness sweep is run too and
    :func:`frequency_rise_term` of its de-trended dominant launch frequencies is added to each
    candidate's cost (history rows then carry ``frequency_hz`` and ``rise_term``). With
    ``require_directions`` the direction checks of :func:`direction_rows` of the targets'
    scenarios add :func:`direction_term` (rows carry ``direction_term`` and ``wrong_direction``).

    Returns the ``calibrate --json`` document: ``best`` (set, cost, achieved), ``baseline``,
    ``provenance``, ``history``.
    """
    from ..solvers.stability import load_run_config

    bnds = [K.parse_bounds(b) if isinstance(b, str) else (str(b[0]), float(b[1]), float(b[2])) for b in bounds]
    if not bnds:
        raise InputError("calibrate: give at least one --vary KEY=LO:HI")
    if len({k for k, _, _ in bnds}) != len(bnds):
        raise InputError("--vary: a key is given twice")
    if maxiter < 0 or popsize < 1:
        raise InputError("calibrate: --maxiter must be >= 0 and --popsize >= 1")
    targets = list(targets or [])
    texts = [t for t in targets if isinstance(t, str)]
    tgts = [t for t in targets if isinstance(t, CalTarget)]
    if texts or not tgts:
        tgts += parse_targets(texts)
    base = K.normalize_overrides(overrides)
    cfgs = {}
    for t in tgts:
        if t.scenario not in cfgs:
            cfgs[t.scenario] = load_run_config(t.scenario, base, vehicle_path=vehicle_path)
        names = [e[0] for e in cfgs[t.scenario].scenario.events]
        if t.window not in names:
            raise InputError(f"--target {t.case}: scenario {t.scenario} has no window '{t.window}' "
                             f"({', '.join(names) or 'none'})")
    first = cfgs[tgts[0].scenario]
    infos = {key: K.resolve_key(first, key) for key, _, _ in bnds}
    sweep = rising_frequency_runs() if require_rising_frequency else []
    dir_rows = direction_rows({t.scenario for t in tgts}) if require_directions else []
    if require_directions and not dir_rows:
        raise InputError("--require-directions: no validation row with a direction check in the targets' scenarios")
    varied = {info.base for info in infos.values()}
    for set_keys, why in (([k for t in tgts for k, _ in t.set], "also set by a target (target overrides are absolute)"),
                          ([k for rk, _ in sweep for k, _ in rk[2]],
                           "--require-rising-frequency sweeps it (x1/3, x1, x3)"),
                          ([k for t in dir_rows for k, _ in t.set],
                           "--require-directions runs the validation rows that set it")):
        hit = [k for k in set_keys if k in varied]
        if hit:
            raise InputError(f"--vary {hit[0]}: {why}")
    for (scen, _, _), win in sweep:
        if scen not in cfgs:
            cfgs[scen] = load_run_config(scen, base, vehicle_path=vehicle_path)
        if win not in [e[0] for e in cfgs[scen].scenario.events]:
            raise InputError(f"--require-rising-frequency: scenario {scen} has no window '{win}'")
    space = SearchSpace(infos, bnds)
    baseline_set = {k: infos[k].current for k in space.keys}
    run_keys = sorted({t.run_key for t in tgts} | {rk for rk, _ in sweep} | {_cal_key(t) for t in dir_rows}, key=str)
    npop = population_size(space, popsize)
    budget = (maxiter + 1) * npop + 1
    bar = Progress(budget * len(run_keys), "calibrate", unit="runs", enabled=progress)
    memo, history = {}, []
    own = executor is None
    ex = make_executor(jobs, max(2, npop * len(run_keys))) if own else executor
    t0 = time.perf_counter()

    def evaluate_batch(assignments):
        todo = []
        for a in assignments:
            if memo_key(a) not in memo and all(memo_key(a) != memo_key(b) for b in todo):
                todo.append(a)
        specs = []
        for a in todo:
            cand = K.overrides_for(infos, a)
            for scen, mount, sets in run_keys:
                extra = [f"{k}={v}" for k, v in sets]
                specs.append(CaseSpec(scen, tuple(base + cand + extra), mount == "rigid", vehicle_path, {},
                                      (), True))
        results = run_all(ex, run_case, specs, bar, on_failure=_failed)
        for i, a in enumerate(todo):
            chunk = results[i * len(run_keys):(i + 1) * len(run_keys)]
            by_key = dict(zip(run_keys, chunk, strict=True))
            cost, rows = cost_terms(tgts, by_key)
            rec = {"set": a, "cost": cost, "achieved": rows}
            if sweep:
                freqs = [_sweep_frequency(by_key[rk], win) for rk, win in sweep]
                rec["frequency_hz"] = freqs
                rec["rise_term"] = frequency_rise_term(freqs)
                cost = rec["cost"] = cost + rec["rise_term"]
            if dir_rows:
                rec["direction_term"], rec["wrong_direction"] = direction_term(dir_rows, by_key)
                cost = rec["cost"] = cost + rec["direction_term"]
            memo[memo_key(a)] = cost
            history.append(rec)
        return [memo[memo_key(a)] for a in assignments]

    try:
        evaluate_batch([baseline_set])
        base_rec = history[-1]
        x0 = baseline_set if space.contains(baseline_set) else None
        res = differential_evolution_search(space, evaluate_batch, maxiter=maxiter, popsize=popsize, seed=seed,
                                            x0=x0)
    finally:
        bar.close()
        if own:
            ex.shutdown(wait=True, cancel_futures=True)
    best = best_inside(history, space, infos)
    return {
        "provenance": {
            **provenance(command, vehicle_path, base, t0, str(res.message),
                         "scipy.optimize.differential_evolution, cost = mean squared log ratio",
                         {"maxiter": maxiter, "popsize": popsize, "population": npop, "seed": seed},
                         len(history) * len(run_keys)),
            "require_rising_frequency": bool(require_rising_frequency),
            "rise_margin_hz": RISE_MARGIN_HZ if require_rising_frequency else None,
            "require_directions": [t.id for t in dir_rows if t.ref is not None] if require_directions else None,
        },
        "targets": [{"case": t.case, "scenario": t.scenario, "window": t.window, "mount": t.mount,
                     "metric": t.metric, "value": t.value, "set": dict(t.set)} for t in tgts],
        "bounds": {k: [lo, hi] for k, lo, hi in bnds},
        "baseline": base_rec,
        "best": best,
        "history": history,
    }


def _sweep_frequency(result: dict, window: str) -> float | None:
    try:
        return float(result["metrics"][window][RISE_FREQUENCY_METRIC])
    except (KeyError, TypeError, ValueError):
        return None


def yaml_snippet(doc: dict) -> str:
    """YAML to paste into ``config/vehicle.yaml`` (or a scenario file) for the best set."""
    date = doc["provenance"]["date"][:10]
    cases = ", ".join(f"{t['case']}={t['value']:g}" for t in doc["targets"])
    src = f"calibrated {date}: dct-mount-sim calibrate, targets {cases}"
    vehicle, scenario = {}, {}
    lists: dict = {}
    whole = {}
    for o in doc["best"].get("overrides", []):
        k, _, v = o.partition("=")
        if v.startswith("["):
            whole[k] = [float(x) for x in v.strip("[]").split(",")]
    for key, v in doc["best"]["set"].items():
        base, _, idx = key.partition("[")
        if idx:
            if base in whole:
                vehicle[base] = whole[base]
            else:
                lists.setdefault(base, {})[int(idx.rstrip("]"))] = v
            continue
        (vehicle if base.split(".")[0] in K.VEHICLE_SECTIONS else scenario)[base] = v
    out = []
    if lists:
        out.append("# list elements: replace these entries in the lists (index: value)")
        for base, items in lists.items():
            out.append(f"#   {base}: " + ", ".join(f"[{i}] = {v:.6g}" for i, v in sorted(items.items())))
    if vehicle:
        out.append("# config/vehicle.yaml")
        prev: list = []
        for base in sorted(vehicle):
            parts = base.split(".")
            common = 0
            while common < min(len(prev), len(parts) - 1) and prev[common] == parts[common]:
                common += 1
            for d in range(common, len(parts) - 1):
                out.append("  " * d + f"{parts[d]}:")
            val = vehicle[base]
            text = "[" + ", ".join(f"{x:.6g}" for x in val) + "]" if isinstance(val, list) else f"{val:.6g}"
            out.append("  " * (len(parts) - 1) + f"{parts[-1]}: {{value: {text}, source: \"{src}\"}}")
            prev = parts[:-1]
    if scenario:
        out.append("# scenario files (config/scenarios/*.yaml), plain values")
        for base in sorted(scenario):
            sec, _, name = base.partition(".")
            out.append(f"{sec}:\n  {name}: {scenario[base]:.6g}")
    return "\n".join(out)



def print_calibration(text: str, doc: dict, json_path: str | None) -> None:
    """Print a calibration's table ``text``, the YAML to paste (config files are never edited) and,
    with ``json_path``, write ``doc`` there (atomically)."""
    from ..results import write_json_atomic

    print(text)
    print("\nYAML to paste (config files are not edited by calibrate):")
    print(yaml_snippet(doc))
    if json_path:
        write_json_atomic(json_path, doc)
        print(f"json: {json_path}")

def format_calibration(doc: dict) -> str:
    def block(title, rec):
        lines = [f"{title}: " + ", ".join(f"{k}={v:.6g}" for k, v in rec["set"].items()) + f"  cost {rec['cost']:.4g}"]
        for r in rec["achieved"]:
            got = r.get("error") or f"{r['ours']:.3f} (ratio {r['ratio']:.3f})"
            lines.append(f"    {r['case']:<40} target {r['target']:<8g} ours {got}")
        if "frequency_hz" in rec:
            fs = " / ".join("failed" if f is None else f"{f:.2f}" for f in rec["frequency_hz"])
            lines.append(f"    dominant launch frequency x1/3, x1, x3: {fs} Hz (rise term {rec['rise_term']:.3g})")
        if "direction_term" in rec:
            wrong = ", ".join(rec["wrong_direction"]) or "none"
            lines.append(f"    rows against the paper's direction: {wrong} "
                         f"(direction term {rec['direction_term']:.3g})")
        return lines

    p = doc["provenance"]
    lines = block("baseline", doc["baseline"]) + block("best", doc["best"])
    lines.append(f"{p['runs']} runs in {p['wall_time_s']:.1f} s; {p['message']}")
    return "\n".join(lines)
