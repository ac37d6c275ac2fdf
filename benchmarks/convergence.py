"""Step-size convergence of the jerk metrics (monolithic solver, or the in-process co-simulation).

For every scenario and mount variant the scenario is run at each step of ``--steps`` and the
jerk metrics of its event windows (:func:`dct_mount_sim.metrics.compute_metrics`:
``jerk_amplitude_m_s3``, ``jerk_max_abs_m_s3``) are compared with the run at the smallest
step (the paper's 1e-6 s by default): the table prints the metric at the reference step and
the relative error of every other step. The last lines name the largest step whose error
stays within ``--tol`` (1 %) for every scenario, variant, window and metric.

Usage::

    .venv/bin/python benchmarks/convergence.py [--steps 1e-6,2.5e-6,5e-6,1e-5]
        [--scenarios start,shift,tip_in_out] [--variants 6dof,rigid] [--runner monolithic]
        [--set KEY=VALUE ...] [--jobs 2] [--cache DIR] [--json FILE] [--quick]

The step under study is ``solver.step_s`` for the monolithic runner and ``cosim.substep_s``
for the co-simulation (both are set). Each step must divide ``cosim.h_comm_s``;
``cosim.waveform_samples`` is lowered per step when ``waveform_samples - 1`` does not divide
the sub-steps (the monolithic solver does not use it; the co-simulation then exchanges fewer
waveform samples). A step beyond the RK4
stability limit of ``solvers.stability`` is reported as ``rejected``.

Results are cached (``--cache``, default ``$TMPDIR/dct_mount_sim_convergence``) under a key
made of the complete configuration, the step, the runner and a hash of the model's source
files, so a re-run only computes what changed; a 1e-6 s run of the 6 s scenario takes a few
minutes. ``--quick`` runs short versions (a few hundredths of a second, two steps) to check
that the script works.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

DEFAULT_STEPS = (1e-6, 2.5e-6, 5e-6, 1e-5)
METRICS = ("jerk_amplitude_m_s3", "jerk_max_abs_m_s3")
QUICK = {"steps": (5e-6, 1e-5), "overrides": ["scenario.duration_s=0.06", "events.quick=[0.01, 0.06]"]}


def source_hash() -> str:
    """Hash of the model's code (physics, solvers, co-sim units, controllers, parameters)."""
    root = Path(__file__).resolve().parents[1] / "dct_mount_sim"
    h = hashlib.sha256()
    for sub in ("physics", "solvers", "cosim", "control", "params"):
        for p in sorted((root / sub).glob("*.py")):
            h.update(p.name.encode())
            h.update(p.read_bytes())
    for name in ("plant.py", "metrics.py"):
        h.update((root / name).read_bytes())
    return h.hexdigest()[:16]


def waveform_samples_for(n_sub: int, wanted: int) -> int:
    """The largest ``n <= wanted`` with ``(n - 1) | n_sub`` (at least 2)."""
    for n in range(wanted, 1, -1):
        if n_sub % (n - 1) == 0:
            return n
    return 2


def step_overrides(step: float, base_overrides: list[str], no_mount: bool, scenario: str) -> list[str]:
    from dct_mount_sim.params import load_config

    cfg = load_config(scenario, base_overrides, no_mount=no_mount)
    n_sub = cfg.cosim.h_comm_s / step
    if abs(n_sub - round(n_sub)) > 1e-6 or round(n_sub) < 1:
        raise ValueError(f"step {step:g} s does not divide cosim.h_comm_s = {cfg.cosim.h_comm_s:g} s")
    n_w = waveform_samples_for(int(round(n_sub)), cfg.cosim.waveform_samples)
    # the monolithic solver steps with solver.step_s, the co-simulation units with cosim.substep_s
    return list(base_overrides) + [f"solver.step_s={step!r}", f"cosim.substep_s={step!r}",
                                   f"cosim.waveform_samples={n_w}"]


def run_one(job: dict) -> dict:
    """Run one (scenario, variant, step) case; returns a JSON-able record."""
    from dct_mount_sim.errors import ConfigError
    from dct_mount_sim.metrics import compute_metrics
    from dct_mount_sim.solvers.stability import load_run_config

    rec = {k: job[k] for k in ("scenario", "variant", "step", "runner")}
    try:
        cfg = load_run_config(job["scenario"], job["overrides"], no_mount=job["variant"] == "rigid")
    except ConfigError as exc:
        rec.update(status="rejected", reason=str(exc))
        return rec
    if job["runner"] == "cosim":
        from dct_mount_sim.cosim.runner import run_cosim as run
    else:
        from dct_mount_sim.solvers.monolithic import run_monolithic as run
    t0 = time.perf_counter()
    try:
        res = run(cfg)
    except Exception as exc:  # a non-finite state is a result of the study, not a crash of it
        rec.update(status="failed", reason=f"{type(exc).__name__}: {exc}")
        return rec
    rec.update(status="ok", wall_s=time.perf_counter() - t0, sim_s=res.sim_time_s,
               metrics=compute_metrics(res.time, res.signals["jerk_m_s3"], cfg.scenario))
    return rec


def cache_key(job: dict, code: str) -> str:
    from dct_mount_sim.params import load_config

    try:
        cfg = repr(load_config(job["scenario"], job["overrides"], no_mount=job["variant"] == "rigid"))
    except Exception as exc:  # rejected configs are keyed by the error
        cfg = f"rejected: {exc}"
    return hashlib.sha256(f"{code}|{job['runner']}|{cfg}".encode()).hexdigest()[:24]


def collect(jobs: list[dict], cache_dir: Path, n_jobs: int, log=print) -> list[dict]:
    """Records of ``jobs``, from the cache where present, else computed (and cached)."""
    cache_dir.mkdir(parents=True, exist_ok=True)
    code = source_hash()
    out: list[dict | None] = [None] * len(jobs)
    todo = []
    for i, job in enumerate(jobs):
        path = cache_dir / f"{cache_key(job, code)}.json"
        if path.is_file():
            out[i] = json.loads(path.read_text())
        else:
            todo.append((i, job, path))
    if todo:
        log(f"computing {len(todo)} of {len(jobs)} runs ({len(jobs) - len(todo)} cached in {cache_dir})")
    # the smallest steps take longest: start them first
    todo.sort(key=lambda t: t[1]["step"])

    def store(i, path, rec):
        tmp = path.with_suffix(".tmp")
        tmp.write_text(json.dumps(rec))
        os.replace(tmp, path)
        out[i] = rec
        extra = f"{rec['wall_s']:.1f} s" if rec["status"] == "ok" else rec["status"]
        log(f"  {rec['scenario']:<11} {rec['variant']:<5} step {rec['step']:.2g} s: {extra}")

    if n_jobs <= 1:
        for i, job, path in todo:
            store(i, path, run_one(job))
    else:
        with ProcessPoolExecutor(max_workers=n_jobs) as pool:
            futs = [(i, path, pool.submit(run_one, job)) for i, job, path in todo]
            for i, path, fut in futs:
                store(i, path, fut.result())
    return out  # type: ignore[return-value]


def table(records: list[dict], steps: list[float], tol: float) -> tuple[str, dict]:
    """Text table of metric values and relative errors vs the smallest step; worst error per step."""
    ref_step = min(steps)
    others = [s for s in steps if s != ref_step]
    by = {(r["scenario"], r["variant"], r["step"]): r for r in records}
    worst = {s: 0.0 for s in others}
    heads = ["scenario", "variant", "window", "metric", f"h={ref_step:.3g}"] + [f"h={s:.3g}" for s in others]
    rows = []
    for scen, var in dict.fromkeys((r["scenario"], r["variant"]) for r in records):
        ref = by.get((scen, var, ref_step))
        if ref is None or ref["status"] != "ok":
            rows.append([scen, var, "-", "-", ref["status"] if ref else "missing"] + [""] * len(others))
            for s in others:
                worst[s] = float("inf")
            continue
        for win, mref in ref["metrics"].items():
            for m in METRICS:
                v0 = mref[m]
                row = [scen, var, win, m.replace("_m_s3", ""), f"{v0:.4g}"]
                for s in others:
                    r = by.get((scen, var, s))
                    if r is None or r["status"] != "ok":
                        row.append(r["status"] if r else "missing")
                        worst[s] = float("inf")
                        continue
                    err = abs(r["metrics"][win][m] - v0) / abs(v0) if v0 != 0 else abs(r["metrics"][win][m])
                    worst[s] = max(worst[s], err)
                    row.append(f"{100 * err:.3f}%")
                rows.append(row)
    widths = [max(len(h), *(len(r[i]) for r in rows)) if rows else len(h) for i, h in enumerate(heads)]
    lines = ["  ".join(h.ljust(w) for h, w in zip(heads, widths, strict=True)),
             "  ".join("-" * w for w in widths)]
    lines += ["  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)) for r in rows]
    lines.append("")
    lines.append(f"worst relative error vs h={ref_step:.3g} s: "
                 + ", ".join(f"h={s:.3g}: {100 * worst[s]:.3f}%" for s in others))
    ok = [s for s in others if worst[s] <= tol]
    best = max(ok) if ok else None
    lines.append(f"largest step within {100 * tol:g} %: " + (f"{best:.3g} s" if best else "none"))
    return "\n".join(lines), {"worst": {f"{s:.3g}": worst[s] for s in others}, "largest_within_tol": best}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", default=",".join(f"{s:g}" for s in DEFAULT_STEPS),
                    help="comma-separated steps [s]; the smallest is the reference")
    ap.add_argument("--scenarios", default="start,shift,tip_in_out")
    ap.add_argument("--variants", default="6dof,rigid")
    ap.add_argument("--runner", choices=("monolithic", "cosim"), default="monolithic")
    ap.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--tol", type=float, default=0.01, help="relative error bound (default 0.01)")
    ap.add_argument("--jobs", type=int, default=1, help="parallel runs (processes)")
    ap.add_argument("--cache", default=os.path.join(tempfile.gettempdir(), "dct_mount_sim_convergence"))
    ap.add_argument("--json", default=None, help="write the records and the summary to this file")
    ap.add_argument("--quick", action="store_true", help="short runs, two steps (checks the script works)")
    args = ap.parse_args(argv)
    steps = sorted(float(s) for s in args.steps.split(","))
    overrides = list(args.overrides)
    if args.quick:
        steps = list(QUICK["steps"])
        overrides = QUICK["overrides"] + overrides
    jobs = []
    for scen in args.scenarios.split(","):
        for var in args.variants.split(","):
            for s in steps:
                try:
                    ov = step_overrides(s, overrides, var == "rigid", scen)
                except ValueError as exc:
                    print(f"error: {exc}", file=sys.stderr)
                    return 2
                jobs.append({"scenario": scen, "variant": var, "step": s, "runner": args.runner, "overrides": ov})
    records = collect(jobs, Path(args.cache), args.jobs)
    for r in records:
        if r["status"] != "ok":
            print(f"note: {r['scenario']} {r['variant']} step {r['step']:g}: {r['status']}: {r.get('reason', '')}")
    text, summary = table(records, steps, args.tol)
    print(f"\njerk metrics vs step ({args.runner}), relative error vs the smallest step")
    print(text)
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump({"records": records, "summary": summary, "steps": steps, "runner": args.runner}, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
