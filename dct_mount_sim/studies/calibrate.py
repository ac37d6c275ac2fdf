"""Calibration machinery (``dct-mount-sim calibrate``): fit bounded keys to jerk targets.

Cost of a parameter set: the mean over the targets of ``ln(ours / target)^2`` (squared log
ratio: a factor 2 too high costs as much as a factor 2 too low); a target whose run failed
costs :data:`FAILED_TERM`. Minimised with scipy's differential evolution (:mod:`.search`),
all runs of a generation in parallel. The result is a JSON document with the best set and
its provenance (date, command, git commit, config fingerprint, targets, achieved values) and
a YAML snippet to paste; config files are never edited here.

Targets: ``SCENARIO.WINDOW.MOUNT[.METRIC][@KEY=V[,KEY=V]]=VALUE`` with MOUNT ``6dof`` (with
mount) or ``rigid`` (without), METRIC ``jerk_amplitude`` (default), ``jerk_rms``,
``jerk_max_abs`` or ``jerk_hf_rms``, and optional per-target overrides (the Fig. 9 sweeps:
``start.launch.6dof@mount.stiffness_scale=3=113``). ``paper`` stands for every numeric target
of :data:`.validation.PAPER_TARGETS`.
"""

from __future__ import annotations

import datetime as _dt
import math
import subprocess
import sys
import time
from dataclasses import dataclass

from ..cli import InputError
from . import keys as K
from .runner import CaseSpec, Progress, error_text, make_executor, run_all, run_case
from .search import SearchSpace, differential_evolution_search, memo_key, population_size

FAILED_TERM = 100.0
METRICS = {"jerk_amplitude": "jerk_amplitude_m_s3", "jerk_rms": "jerk_rms_m_s3",
           "jerk_max_abs": "jerk_max_abs_m_s3", "jerk_hf_rms": "jerk_hf_rms_m_s3"}
DEFAULT_TARGETS = ("start.launch.6dof=54", "start.launch.rigid=4")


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
        name = parts[3][:-5] if parts[3].endswith("_m_s3") else parts[3]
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
        sets = tuple((k, K.format_value(K.parse_number(v, k))) for k, v in t.set)
        out.append(CalTarget(t.id, t.scenario, t.window, t.mount, t.metric, float(t.paper), sets))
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
        else:
            ours = float(r["metrics"][t.window][t.metric])
            row["ours"] = ours
            row["ratio"] = ours / t.value
            total += math.log(ours / t.value) ** 2 if ours > 0 else FAILED_TERM
        rows.append(row)
    return total / len(targets), rows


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
              maxiter: int = 3, popsize: int = 4, seed: int = 1, progress: bool = True, command=None) -> dict:
    """Fit ``bounds`` (``[(key, lo, hi)]`` or ``"KEY=LO:HI"``) to ``targets`` (strings or CalTarget).

    Returns the ``calibrate --json`` document: ``best`` (set, cost, achieved), ``baseline``,
    ``provenance``, ``history``.
    """
    from ..params import load_config
    from .validation import config_fingerprint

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
            cfgs[t.scenario] = load_config(t.scenario, base, vehicle_path=vehicle_path)
        names = [e[0] for e in cfgs[t.scenario].scenario.events]
        if t.window not in names:
            raise InputError(f"--target {t.case}: scenario {t.scenario} has no window '{t.window}' "
                             f"({', '.join(names) or 'none'})")
    first = cfgs[tgts[0].scenario]
    infos = {key: K.resolve_key(first, key) for key, _, _ in bnds}
    clash = [k for t in tgts for k, _ in t.set if any(infos[b].base == k for b in infos)]
    if clash:
        raise InputError(f"--vary {clash[0]}: also set by a target (target overrides are absolute)")
    space = SearchSpace(infos, bnds)
    baseline_set = {k: infos[k].current for k in space.keys}
    run_keys = sorted({t.run_key for t in tgts}, key=str)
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
            cost, rows = cost_terms(tgts, dict(zip(run_keys, chunk, strict=True)))
            memo[memo_key(a)] = cost
            history.append({"set": a, "cost": cost, "achieved": rows})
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
    inside = [h for h in history if space.contains(h["set"])]
    best = dict(min(inside or history, key=lambda h: h["cost"]))
    best["overrides"] = K.overrides_for(infos, best["set"])  # --set strings reproducing the best set
    return {
        "provenance": {
            "date": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
            "command": command if command is not None else " ".join(sys.argv),
            "git_commit": _git_commit(),
            "config_fingerprint": config_fingerprint(vehicle_path),
            "set": base,
            "method": "scipy.optimize.differential_evolution, cost = mean squared log ratio",
            "budget": {"maxiter": maxiter, "popsize": popsize, "population": npop, "seed": seed},
            "runs": len(history) * len(run_keys),
            "wall_time_s": time.perf_counter() - t0,
            "message": str(res.message),
        },
        "targets": [{"case": t.case, "scenario": t.scenario, "window": t.window, "mount": t.mount,
                     "metric": t.metric, "value": t.value, "set": dict(t.set)} for t in tgts],
        "bounds": {k: [lo, hi] for k, lo, hi in bnds},
        "baseline": base_rec,
        "best": best,
        "history": history,
    }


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


def format_calibration(doc: dict) -> str:
    def block(title, rec):
        lines = [f"{title}: " + ", ".join(f"{k}={v:.6g}" for k, v in rec["set"].items()) + f"  cost {rec['cost']:.4g}"]
        for r in rec["achieved"]:
            got = r.get("error") or f"{r['ours']:.3f} (ratio {r['ratio']:.3f})"
            lines.append(f"    {r['case']:<40} target {r['target']:<8g} ours {got}")
        return lines

    p = doc["provenance"]
    lines = block("baseline", doc["baseline"]) + block("best", doc["best"])
    lines.append(f"{p['runs']} runs in {p['wall_time_s']:.1f} s; {p['message']}")
    return "\n".join(lines)
