"""Calibration to a measured trace (``dct-mount-sim calibrate SCENARIO --measurement FILE``).

The machinery of :mod:`.calibrate` (bounded keys, scipy's differential evolution over a
generation in parallel, memoised candidates, provenance, the YAML snippet), with another cost:
each candidate runs SCENARIO, is aligned with the measurement as ``compare`` does
(:func:`dct_mount_sim.measurement.compare.compare`, the map's alignment, per candidate) and
costs the weighted mean of ``(rms_error / scale)^2`` over the chosen signals (window ``all``,
the whole scenario), ``scale`` = the standard deviation of the measured signal over the
scenario at the baseline's alignment (so signals of different units weigh alike). Signals and
weights: ``--signal ROLE[=W]`` (repeatable), else the map's ``weights``, else ``accel``,
``engine_speed`` and ``speed`` where mapped. A candidate whose run fails, or that cannot be
aligned, costs :data:`.calibrate.FAILED_TERM`.

After the evolution, :func:`refine` polishes the best set by ``refine`` rounds of a parabola per
key through the best and two neighbours (``refine_step`` of the key's range, halved each round),
all of a round's runs in parallel: differential evolution finds the basin with a small
population, the parabolas find its bottom (a measured trace pins a parameter much more sharply
than a population of a few dozen samples the range).
"""

from __future__ import annotations

import os
import time

from ..errors import InputError
from . import keys as K
from .calibrate import FAILED_TERM, _failed, best_inside, provenance
from .runner import CaseSpec, Progress, make_executor, run_all, run_case
from .search import SearchSpace, differential_evolution_search, memo_key, population_size

DEFAULT_SIGNALS = ("accel", "engine_speed", "speed")
REFINE_STEP = 0.05
"""First step of :func:`refine`, as a fraction of each key's (DE-coordinate) range."""


def refine(space: SearchSpace, evaluate_batch, best: dict, best_cost: float, rounds: int,
           step: float = REFINE_STEP) -> tuple[dict, float]:
    """Parabolic coordinate refinement of ``best`` (integer keys stay); returns (set, cost).

    Each round evaluates, in one batch, ``best`` moved by +-h along every key (h = ``step`` of
    the key's range, clipped to the bounds); each key's vertex of the parabola through the three
    costs (kept within +-2h) makes a new candidate, evaluated next; the lowest cost seen is kept
    and h is halved.
    """
    import numpy as np

    lo_hi = space.de_bounds()
    dims = [i for i, d in enumerate(space.dims) if not d.info.is_int]
    h = [step * (b - a) for a, b in lo_hi]
    for _ in range(rounds):
        z0 = space.encode(best)
        probes = []
        for i in dims:
            for sgn in (-1.0, 1.0):
                z = list(z0)
                z[i] = min(max(z0[i] + sgn * h[i], lo_hi[i][0]), lo_hi[i][1])
                probes.append(space.decode(z))
        costs = evaluate_batch(probes)
        z_new = list(z0)
        for n, i in enumerate(dims):
            cm, cp = costs[2 * n], costs[2 * n + 1]
            zm, zp = space.encode(probes[2 * n])[i], space.encode(probes[2 * n + 1])[i]
            xs, ys = np.array([zm, z0[i], zp]), np.array([cm, best_cost, cp])
            if len(set(np.round(xs, 12))) == 3:
                a, b, _c = np.polyfit(xs, ys, 2)
                v = -b / (2 * a) if a > 0 else xs[int(np.argmin(ys))]
            else:
                v = xs[int(np.argmin(ys))]
            z_new[i] = float(min(max(v, z0[i] - 2 * h[i], lo_hi[i][0]), z0[i] + 2 * h[i], lo_hi[i][1]))
        cand = space.decode(z_new)
        c_new = evaluate_batch([cand])[0]
        for a, c in [*zip(probes, costs, strict=True), (cand, c_new)]:
            if c < best_cost:
                best, best_cost = a, c
        h = [x / 2 for x in h]
    return best, best_cost


def parse_signal_weights(texts, mmap, meas) -> dict[str, float]:
    """``ROLE[=W]`` strings (else the map's weights, else :data:`DEFAULT_SIGNALS`) -> {role: weight}."""
    avail = set(meas.signals) | ({"jerk"} if "accel" in meas.signals else set())
    out: dict[str, float] = {}
    if texts:
        for t in texts:
            role, sep, w = t.partition("=")
            role = role.strip()
            weight = K.parse_number(w, f"--signal {role}") if sep else 1.0
            if role not in avail:
                have = ", ".join(sorted(avail))
                raise InputError(f"--signal {role}: not a mapped signal of the measurement ({have})")
            if not weight >= 0:
                raise InputError(f"--signal {role}: weight must be >= 0, got {weight:g}")
            out[role] = float(weight)
    elif mmap.weights:
        out = dict(mmap.weights)
    else:
        out = {r: 1.0 for r in DEFAULT_SIGNALS if r in meas.signals}
    out = {r: w for r, w in out.items() if w > 0}
    if not out:
        raise InputError(f"calibrate --measurement: no signal to fit (give --signal ROLE; mapped: "
                         f"{', '.join(sorted(avail))})")
    return out


def calibrate_to_measurement(scenario: str, bounds, meas, mmap, *, weights: dict[str, float], overrides=(),
                             vehicle_path=None, executor=None, jobs=None, maxiter: int = 3, popsize: int = 4,
                             seed: int = 1, progress: bool = True, command=None, max_offset_s=None,
                             refine_rounds: int = 3) -> dict:
    """Fit ``bounds`` (``[(key, lo, hi)]`` or ``"KEY=LO:HI"``) so that SCENARIO matches ``meas``.

    Returns the ``calibrate --json`` document: ``best`` (set, cost, achieved per signal),
    ``baseline``, ``provenance`` (with the measurement, map and alignment), ``history``.
    """
    from ..measurement.compare import SIM_COLUMNS, compare
    from ..measurement.errors import MeasurementError
    from ..solvers.stability import load_run_config

    bnds = [K.parse_bounds(b) if isinstance(b, str) else (str(b[0]), float(b[1]), float(b[2])) for b in bounds]
    if not bnds:
        raise InputError("calibrate: give at least one --vary KEY=LO:HI")
    if len({k for k, _, _ in bnds}) != len(bnds):
        raise InputError("--vary: a key is given twice")
    if maxiter < 0 or popsize < 1:
        raise InputError("calibrate: --maxiter must be >= 0 and --popsize >= 1")
    base = K.normalize_overrides(overrides)
    cfg0 = load_run_config(scenario, base, vehicle_path=vehicle_path)
    infos = {key: K.resolve_key(cfg0, key) for key, _, _ in bnds}
    space = SearchSpace(infos, bnds)
    baseline_set = {k: infos[k].current for k in space.keys}
    npop = population_size(space, popsize)
    n_real = sum(1 for d in space.dims if not d.info.is_int)
    budget = (maxiter + 1) * npop + 1 + refine_rounds * (2 * n_real + 1)
    bar = Progress(budget, "calibrate", unit="runs", enabled=progress)
    memo, history = {}, []
    scales: dict[str, float] = {}
    own = executor is None
    ex = make_executor(jobs, max(2, npop)) if own else executor
    t0 = time.perf_counter()

    def score(a: dict, r: dict) -> dict:
        rec = {"set": a}
        if "error" in r:
            return {**rec, "cost": FAILED_TERM, "error": r["error"]}
        cfg = load_run_config(scenario, base + K.overrides_for(infos, a), vehicle_path=vehicle_path)
        try:
            doc = compare(meas, cfg, r["signals"], mmap, max_offset_s)
        except MeasurementError as exc:
            if not history:   # the baseline: the measurement itself does not fit the scenario
                raise InputError(str(exc)) from None
            return {**rec, "cost": FAILED_TERM, "error": f"alignment: {exc}"}
        if not scales:
            from ..measurement.compare import aligned

            _t, pairs, _info = aligned(meas, cfg, r["signals"], mmap, max_offset_s)
            for role in weights:
                s = float(pairs[role][1].std())
                if not s > 0:
                    raise InputError(f"--signal {role}: constant in the measurement over the scenario; "
                                     f"it cannot be fitted")
                scales[role] = s
        achieved = []
        total = 0.0
        for role, w in weights.items():
            m = doc["signals"][role]["windows"]["all"]
            term = (m["rms_error"] / scales[role]) ** 2
            total += w * term
            achieved.append({"signal": role, "weight": w, "unit": doc["signals"][role]["unit"],
                             "rms_error": m["rms_error"], "scale": scales[role], "correlation": m["correlation"],
                             "term": term})
        return {**rec, "cost": total / sum(weights.values()), "achieved": achieved,
                "offset_s": doc["alignment"]["offset_s"]}

    def evaluate_batch(assignments):
        todo = []
        for a in assignments:
            if memo_key(a) not in memo and all(memo_key(a) != memo_key(b) for b in todo):
                todo.append(a)
        specs = [CaseSpec(scenario, tuple(base + K.overrides_for(infos, a)), False, vehicle_path, {}, SIM_COLUMNS)
                 for a in todo]
        results = run_all(ex, run_case, specs, bar, on_failure=_failed)
        for a, r in zip(todo, results, strict=True):
            rec = score(a, r)
            memo[memo_key(a)] = rec["cost"]
            history.append(rec)
        return [memo[memo_key(a)] for a in assignments]

    try:
        evaluate_batch([baseline_set])
        base_rec = history[-1]
        if "error" in base_rec:
            raise RuntimeError(f"calibrate: the baseline run of {scenario} failed: {base_rec['error']}")
        x0 = baseline_set if space.contains(baseline_set) else None
        res = differential_evolution_search(space, evaluate_batch, maxiter=maxiter, popsize=popsize, seed=seed,
                                            x0=x0)
        ok = [h for h in history if space.contains(h["set"]) and "error" not in h]
        if ok and refine_rounds > 0:
            start = min(ok, key=lambda h: h["cost"])
            refine(space, evaluate_batch, start["set"], start["cost"], refine_rounds)
    finally:
        bar.close()
        if own:
            ex.shutdown(wait=True, cancel_futures=True)
    best = best_inside(history, space, infos)
    name = os.path.basename(os.path.normpath(meas.path))
    return {
        "provenance": {
            **provenance(command, vehicle_path, base, t0, str(res.message),
                         "scipy.optimize.differential_evolution, cost = weighted mean of (rms error / measured std)^2",
                         {"maxiter": maxiter, "popsize": popsize, "population": npop, "seed": seed,
                          "refine_rounds": refine_rounds}, len(history)),
            "scenario": scenario,
            "measurement": meas.path,
            "format": meas.format,
            "map": mmap.path,
            "alignment": mmap.alignment.method,
        },
        "targets": [{"case": f"{name}:{role}", "value": w} for role, w in weights.items()],
        "weights": weights,
        "scales": scales,
        "bounds": {k: [lo, hi] for k, lo, hi in bnds},
        "baseline": base_rec,
        "best": best,
        "history": history,
    }


def format_measurement_calibration(doc: dict) -> str:
    def block(title, rec):
        lines = [f"{title}: " + ", ".join(f"{k}={v:.6g}" for k, v in rec["set"].items()) + f"  cost {rec['cost']:.4g}"
                 + (f"  offset {rec['offset_s']:.4f} s" if "offset_s" in rec else "")]
        if "error" in rec:
            lines.append(f"    failed: {rec['error']}")
        for r in rec.get("achieved", []):
            corr = "-" if r["correlation"] is None else f"{r['correlation']:.4f}"
            lines.append(f"    {r['signal']:<14} weight {r['weight']:<5g} rms error {r['rms_error']:.4g} {r['unit']} "
                         f"(scale {r['scale']:.4g}), correlation {corr}")
        return lines

    p = doc["provenance"]
    lines = [f"calibrate {p['scenario']} to {p['measurement']} ({p['format']}, alignment {p['alignment']})"]
    lines += block("baseline", doc["baseline"]) + block("best", doc["best"])
    lines.append(f"{p['runs']} runs in {p['wall_time_s']:.1f} s; {p['message']}")
    return "\n".join(lines)


def cmd_calibrate_measurement(args) -> int:
    """``calibrate SCENARIO --measurement FILE --vary KEY=LO:HI ...``."""
    from ..errors import EXIT_OK
    from ..measurement.cli import load_measurement
    from .calibrate import print_calibration
    from .cli import _calibrate_command, _check_out, _executor

    _check_out(args.json, "--json")
    if not args.scenario:
        raise InputError("calibrate --measurement: give the SCENARIO the measurement was taken in")
    if args.target or args.require_rising_frequency or args.require_directions:
        raise InputError("calibrate --measurement: --target, --require-rising-frequency and --require-directions "
                         "are for the paper's targets; the measurement is the target here")
    if not args.vary:
        raise InputError("calibrate: give at least one --vary KEY=LO:HI")
    mmap, meas = load_measurement(args)
    weights = parse_signal_weights(args.signal, mmap, meas)
    cmd = _calibrate_command(args)
    with _executor(args) as ex:
        doc = calibrate_to_measurement(args.scenario, args.vary, meas, mmap, weights=weights,
                                       overrides=args.overrides, vehicle_path=args.vehicle_config, executor=ex,
                                       jobs=args.jobs, maxiter=args.maxiter, popsize=args.popsize, seed=args.seed,
                                       progress=not args.quiet, command=cmd, max_offset_s=args.max_offset,
                                       refine_rounds=args.refine)
    print_calibration(format_measurement_calibration(doc), doc, args.json)
    return EXIT_OK
