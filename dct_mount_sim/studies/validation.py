"""Validation against the paper: targets, the comparison table, ``docs/validation.md``.

Every target is one number (or one expected direction) the paper reports for a scenario,
event window and mount variant, optionally with overrides (the Fig. 9 sweeps). All targets
are computed from 14 runs, executed in parallel (:func:`run_validation`); :func:`markdown`
renders the table deterministically (no dates, no timings), so ``docs/validation.md`` can be
regenerated and compared in a test.

"Same direction as the paper" compares each row with its reference row (the run without
mount for a with-mount row, the x1 run for a sweep row): the sign of ``ours - ours_ref``
must equal the sign of ``paper - paper_ref``. Rows without a paper number state the
direction the paper describes in words (``up``/``down``), or ``close`` (within
:data:`CLOSE_TOL` relative of the reference, the paper's "close" for the tip-in).
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field

from .metrics import DETRENDED_MIN_HZ, HF_CUTOFF_HZ

AMP = "jerk_amplitude_m_s3"
DRIVE_SUMMARY = (("a_w_m_s2", "a_w [m/s^2]"), ("vdv_m_s1_75", "VDV [m/s^1.75]"), ("kick_m_s2", "kick [m/s^2]"),
                 ("shuffle_frequency_hz", "shuffle [Hz]"), ("shuffle_damping_ratio", "shuffle zeta"),
                 ("rating", "rating"))
"""The driveability columns of the validation output (the cases without a sweep override)."""
HF = "jerk_hf_rms_m_s3"
CLOSE_TOL = 0.2
K_SCALE, C_SCALE = "mount.stiffness_scale", "mount.damping_scale"


@dataclass(frozen=True)
class Target:
    """One row of the validation table.

    Attributes
    ----------
    id : str          unique row id, e.g. ``start.launch.6dof@k=1/3``
    scenario, window : str
    mount : str       ``6dof`` (with mount) or ``rigid`` (without)
    paper : float or None   the paper's value (m/s^3)
    metric : str      metric key (default the maximum fluctuation amplitude)
    set : tuple of (key, text value)   overrides of this row (``1/3`` kept as text for display)
    ref : str or None  id of the reference row for the direction check
    expect : str or None  direction when there is no paper number: ``up``, ``down``, ``close``
    source : str      where in the paper
    """

    id: str
    scenario: str
    window: str
    mount: str
    paper: float | None
    metric: str = AMP
    set: tuple = ()
    ref: str | None = None
    expect: str | None = None
    source: str = ""

    @property
    def run_key(self) -> tuple:
        return (self.scenario, self.mount, self.set)

    @property
    def formatted_set(self) -> tuple:
        """``set`` with the values as ``--set`` text (``1/3`` -> ``repr(1 / 3)``)."""
        from . import keys as K

        return tuple((k, K.format_value(K.parse_number(v, k))) for k, v in self.set)


def _t(id_, scen, win, mount, paper, **kw) -> Target:
    return Target(id_, scen, win, mount, paper, **kw)


PAPER_TARGETS: tuple[Target, ...] = (
    _t("start.launch.rigid", "start", "launch", "rigid", 4.0, source="Sec. 3.1, Fig. 6b"),
    _t("start.launch.6dof", "start", "launch", "6dof", 54.0, ref="start.launch.rigid", source="Sec. 3.1, Fig. 6b"),
    _t("shift.shift.rigid", "shift", "shift", "rigid", 16.3, source="Sec. 3.2, Fig. 7b"),
    _t("shift.shift.6dof", "shift", "shift", "6dof", 17.2, ref="shift.shift.rigid", source="Sec. 3.2, Fig. 7b"),
    _t("shift.after_shift.rigid", "shift", "after_shift", "rigid", 13.0, source="Sec. 3.2, Fig. 7b"),
    _t("shift.after_shift.6dof", "shift", "after_shift", "6dof", 12.8, ref="shift.after_shift.rigid",
       source="Sec. 3.2, Fig. 7b"),
    _t("tip_in_out.tip_in.rigid", "tip_in_out", "tip_in", "rigid", None, source="Sec. 3.3, Fig. 8b"),
    _t("tip_in_out.tip_in.6dof", "tip_in_out", "tip_in", "6dof", None, ref="tip_in_out.tip_in.rigid",
       expect="close", source="Sec. 3.3, Fig. 8b (\"close\")"),
    _t("tip_in_out.tip_out.rigid", "tip_in_out", "tip_out", "rigid", 17.6, source="Sec. 3.3, Fig. 8b"),
    _t("tip_in_out.tip_out.6dof", "tip_in_out", "tip_out", "6dof", 34.1, ref="tip_in_out.tip_out.rigid",
       source="Sec. 3.3, Fig. 8b"),
    _t("start.launch.6dof@k=1/3", "start", "launch", "6dof", 8.2, set=((K_SCALE, "1/3"),), ref="start.launch.6dof",
       source="Sec. 4, Fig. 9a"),
    _t("start.launch.6dof@k=3", "start", "launch", "6dof", 113.0, set=((K_SCALE, "3"),), ref="start.launch.6dof",
       source="Sec. 4, Fig. 9a"),
    _t("start.launch.6dof@c=1/3", "start", "launch", "6dof", 105.0, set=((C_SCALE, "1/3"),),
       ref="start.launch.6dof", source="Sec. 4, Fig. 9b"),
    _t("start.launch.6dof@c=3", "start", "launch", "6dof", 11.0, set=((C_SCALE, "3"),), ref="start.launch.6dof",
       source="Sec. 4, Fig. 9b"),
    _t("shift.shift.6dof@k=1", "shift", "shift", "6dof", 14.9, source="Sec. 4, Fig. 9c (x1; Fig. 7b says 17.2)"),
    _t("shift.shift.6dof@k=1/3", "shift", "shift", "6dof", 14.0, set=((K_SCALE, "1/3"),), ref="shift.shift.6dof@k=1",
       source="Sec. 4, Fig. 9c"),
    _t("shift.shift.6dof@k=3", "shift", "shift", "6dof", 15.4, set=((K_SCALE, "3"),), ref="shift.shift.6dof@k=1",
       source="Sec. 4, Fig. 9c"),
    _t("shift.after_shift.6dof.hf@c=1", "shift", "after_shift", "6dof", None, metric=HF,
       source="Sec. 4, Fig. 9d (x1 reference)"),
    _t("shift.after_shift.6dof.hf@c=1/3", "shift", "after_shift", "6dof", None, metric=HF, set=((C_SCALE, "1/3"),),
       ref="shift.after_shift.6dof.hf@c=1", expect="down", source="Sec. 4, Fig. 9d (grows with damping)"),
    _t("shift.after_shift.6dof.hf@c=3", "shift", "after_shift", "6dof", None, metric=HF, set=((C_SCALE, "3"),),
       ref="shift.after_shift.6dof.hf@c=1", expect="up", source="Sec. 4, Fig. 9d (grows with damping)"),
)
"""The paper's numbers (maximum fluctuation amplitude of the jerk, m/s^3) and stated trends."""

STIFFNESS_SWEEP = ("start.launch.6dof@k=1/3", "start.launch.6dof", "start.launch.6dof@k=3")
"""Rows whose dominant jerk frequency is listed (the paper: frequency rises with stiffness)."""


def targets_by_id() -> dict:
    return {t.id: t for t in PAPER_TARGETS}


@dataclass
class Row:
    target: Target
    ours: float | None
    ratio: float | None
    same_direction: bool | None
    dominant_hz: float | None = None
    dominant_detrended_hz: float | None = None
    modes_hz: list | None = None
    error: str | None = None
    drive: dict | None = None
    """The window's driveability values (:data:`DRIVE_SUMMARY` keys; docs/metrics.md)."""


CALIBRATION_GOALS = (
    ("start.launch.6dof", 0.75, 1.25, "start with mount within 25 % of the paper's"),
    ("start.launch.rigid", 0.5, 2.0, "start without mount within a factor 2 of the paper's"),
)
"""Goals of the recalibration on the plausible layout: (row id, lowest and highest ratio ours /
paper, text). With the direction of every row and the rising de-trended launch frequency they make
the report's "Calibration goals" list."""


CALIBRATION_TARGETS = ("start.launch.6dof", "start.launch.rigid", "shift.shift.6dof", "shift.shift.rigid",
                       "shift.after_shift.6dof", "shift.after_shift.rigid")
"""Rows that the adopted calibrations (of the default layout and of the fitted-geometry variant) fitted;
the launch calibration also asked for the rising de-trended frequency of the stiffness sweep and a
clutch 1 lock at 2 s (docs/studies.md, Calibration record). Every other row is a prediction."""


@dataclass
class Report:
    rows: list
    fingerprint: str
    overrides: list = field(default_factory=list)
    vehicle: str | None = None
    """The alternative vehicle YAML (``--vehicle-config``) as given, None for ``config/vehicle.yaml``."""

    def row(self, id_: str) -> Row:
        return next(r for r in self.rows if r.target.id == id_)


def run_specs_for(targets, overrides=(), vehicle_path=None) -> tuple[list, dict]:
    """Unique case specs for ``targets`` and a map run_key -> spec index."""
    from . import keys as K
    from .runner import CaseSpec

    base = K.normalize_overrides(overrides)
    specs, index = [], {}
    for t in targets:
        if t.run_key in index:
            continue
        extra = [f"{k}={v}" for k, v in t.formatted_set]
        index[t.run_key] = len(specs)
        specs.append(CaseSpec(t.scenario, tuple(base + extra), t.mount == "rigid", vehicle_path,
                              {k: v for k, v in t.set} | {"scenario": t.scenario, "mount": t.mount},
                              (), True))
    return specs, index


def value_of(target: Target, result: dict) -> tuple[float | None, str | None]:
    """(value, error) of a target in a :func:`~.runner.run_case` result."""
    if "error" in result:
        return None, result["error"]
    m = result["metrics"].get(target.window)
    if m is None:
        return None, f"window {target.window} not in the scenario"
    return float(m[target.metric]), None


def _sign(x: float) -> int:
    return (x > 0) - (x < 0)


def build_rows(targets, results_by_key: dict) -> list[Row]:
    """Rows from run results (``run_key -> run_case dict``)."""
    by_id = {t.id: t for t in targets}
    vals = {t.id: value_of(t, results_by_key[t.run_key]) for t in targets}
    rows = []
    for t in targets:
        ours, err = vals[t.id]
        res = results_by_key[t.run_key]
        ratio = ours / t.paper if (ours is not None and t.paper) else None
        same = None
        if t.ref is not None and ours is not None and vals[t.ref][0] is not None:
            ref_ours = vals[t.ref][0]
            ref_t = by_id[t.ref]
            if t.expect == "close":
                same = abs(ours / ref_ours - 1.0) <= CLOSE_TOL if ref_ours else None
            elif t.expect in ("up", "down"):
                same = _sign(ours - ref_ours) == (1 if t.expect == "up" else -1)
            elif t.paper is not None and ref_t.paper is not None:
                same = _sign(ours - ref_ours) == _sign(t.paper - ref_t.paper)
        dom = dom_dt = drive = None
        if "metrics" in res and t.window in res["metrics"]:
            wm = res["metrics"][t.window]
            dom = float(wm["jerk_dominant_hz"])
            dom_dt = wm.get("jerk_dominant_detrended_hz")
            drive = {k: wm.get(k) for k, _ in DRIVE_SUMMARY}
        rows.append(Row(t, ours, ratio, same, dom, dom_dt, res.get("modes_hz"), err, drive))
    return rows


def config_fingerprint(vehicle_path=None) -> str:
    """sha256 (first 12 hex) of the vehicle YAML and the scenario YAMLs the targets use."""
    from pathlib import Path

    from ..params.loader import config_dir, resolve_scenario_path, scenario_files

    h = hashlib.sha256()
    paths = [Path(vehicle_path) if vehicle_path else config_dir() / "vehicle.yaml"]
    for s in sorted({t.scenario for t in PAPER_TARGETS}):
        paths += scenario_files(resolve_scenario_path(s))  # with the base files it builds on
    for p in paths:
        h.update(p.name.encode())
        h.update(p.read_bytes())
    return h.hexdigest()[:12]


def run_validation(*, executor=None, jobs=None, overrides=(), vehicle_path=None, progress=True,
                   targets=PAPER_TARGETS) -> Report:
    """Run every target case (in parallel) and return the comparison :class:`Report`."""
    from .sweep import run_specs

    specs, index = run_specs_for(targets, overrides, vehicle_path)
    results = run_specs(specs, executor=executor, jobs=jobs, progress=progress, label="validate")
    by_key = {k: results[i] for k, i in index.items()}
    from . import keys as K

    return Report(build_rows(targets, by_key), config_fingerprint(vehicle_path), K.normalize_overrides(overrides),
                  str(vehicle_path) if vehicle_path else None)


# ---------------------------------------------------------------- rendering
def fmt_num(v: float | None, digits: int = 4) -> str:
    if v is None:
        return "-"
    if v != 0 and abs(v) >= 10 ** digits:
        return f"{v:.0f}"
    return f"{v:.{digits}g}"


def _case_text(t: Target) -> str:
    mount = "with mount" if t.mount == "6dof" else "without mount"
    extra = ", ".join(f"{'stiffness' if k == K_SCALE else 'damping' if k == C_SCALE else k} x{v}" for k, v in t.set)
    return f"{t.scenario} / {mount}" + (f" / {extra}" if extra else "")


def _direction_text(row: Row) -> str:
    t = row.target
    if t.ref is None:
        return "(reference)"
    if row.same_direction is None:
        return "n/a"
    word = {"close": "close", "up": "up", "down": "down"}.get(t.expect or "", "")
    return ("yes" if row.same_direction else "**no**") + (f" ({word})" if word else "")


def table_rows(report: Report) -> list[list[str]]:
    out = []
    for r in report.rows:
        t = r.target
        metric = "amplitude" if t.metric == AMP else f"HF RMS >{HF_CUTOFF_HZ:g} Hz"
        ours = fmt_num(r.ours) if r.error is None else f"failed: {r.error}"
        out.append([_case_text(t), t.window, metric, fmt_num(t.paper, 3) if t.paper is not None else "-",
                    ours, fmt_num(r.ratio, 3), _direction_text(r), t.source])
    return out


def drive_rows(report: Report) -> list[list[str]]:
    """One row per (scenario, window, mount) case without a sweep override: its driveability values."""
    out, seen = [], set()
    for r in report.rows:
        t = r.target
        key = (t.scenario, t.window, t.mount)
        if t.set or key in seen or r.drive is None:
            continue
        seen.add(key)
        out.append([_case_text(t), t.window] + [fmt_num(r.drive.get(k), 3) for k, _ in DRIVE_SUMMARY])
    return out


def _rising(report: Report) -> bool | None:
    doms = [report.row(rid).dominant_detrended_hz for rid in STIFFNESS_SWEEP]
    if any(d is None for d in doms):
        return None
    return all(b > a for a, b in zip(doms, doms[1:], strict=False))


def direction_counts(report: Report) -> tuple[int, int]:
    """(rows in the paper's direction, rows whose direction is checked)."""
    checked = [r for r in report.rows if r.same_direction is not None]
    return sum(1 for r in checked if r.same_direction), len(checked)


def goal_lines(report: Report) -> list[str]:
    """The "Calibration goals" list: each goal, the figure reached and met / **not met**."""
    n_yes, n_checked = direction_counts(report)
    def verdict(ok):
        return "met" if ok else "**not met**"
    out = ["Calibration goals (the reasons for a goal not met and the best figures found: docs/studies.md,",
           "Calibration record):", ""]
    for rid, lo, hi, text in CALIBRATION_GOALS:
        r = report.row(rid)
        ok = r.ratio is not None and lo <= r.ratio <= hi
        out.append(f"* {text}: {fmt_num(r.ours)} against {fmt_num(r.target.paper, 3)} "
                   f"(ratio {fmt_num(r.ratio, 3)}): {verdict(ok)}")
    out.append(f"* every checked row in the paper's direction: {n_yes} of {n_checked}: "
               f"{verdict(n_yes == n_checked)}")
    rising = _rising(report)
    if rising is not None:
        out.append(f"* de-trended launch frequency rising with stiffness: {verdict(rising)}")
    return out


def markdown(report: Report) -> str:
    """``docs/validation.md`` (deterministic)."""
    lines = [
        "# Validation against the paper",
        "",
    ]
    if report.vehicle:
        lines += [
            f"Generated by `dct-mount-sim validate --vehicle-config {report.vehicle} --write FILE` from",
            f"`{report.vehicle}` and the scenarios in `config/` (fingerprint `{report.fingerprint}`: sha256 of the",
            "vehicle YAML and the scenario files)"
            + (f" with `--set {' '.join(report.overrides)}`" if report.overrides else "") + ".",
            "It is not checked by a test; re-run the command above after changing parameters or physics.",
        ]
    else:
        lines += [
            "Generated by `dct-mount-sim validate --write docs/validation.md` from the configuration in",
            f"`config/` (fingerprint `{report.fingerprint}`: sha256 of `vehicle.yaml` and the scenario files)"
            + (f" with `--set {' '.join(report.overrides)}`" if report.overrides else "") + ".",
            "Do not edit by hand: `test/studies/test_validation.py` regenerates it and fails when the numbers",
            "no longer match (re-run the command above after changing parameters or physics).",
        ]
    lines += ["",
        "Metric: `jerk_amplitude_m_s3`, the maximum fluctuation amplitude of the jerk in the event window,",
        "half the peak-to-peak value (`dct_mount_sim/metrics.py`). HF RMS: RMS of the jerk above",
        f"{HF_CUTOFF_HZ:g} Hz in the window (docs/studies.md). Ratio = ours / paper. \"Same direction\" compares",
        "each row with its reference row (without mount for a with-mount row, x1 for a sweep row) as the",
        "paper does; `close` means within "
        f"{100 * CLOSE_TOL:.0f} % of the reference; `up`/`down` are the paper's words for rows",
        "without a number.",
        "",
        "| case | window | metric | paper [m/s^3] | ours [m/s^3] | ratio | same direction as the paper? | source |",
        "| --- | --- | --- | ---: | ---: | ---: | --- | --- |",
    ]
    for r in table_rows(report):
        lines.append("| " + " | ".join(r) + " |")
    n_yes, n_checked = direction_counts(report)
    within = [r for r in report.rows if r.ratio is not None and 0.5 <= r.ratio <= 2.0]
    n_num = sum(1 for r in report.rows if r.ratio is not None)
    lines += [
        "",
        f"Summary: {n_yes} of {n_checked} checked directions agree with the paper; {len(within)} of {n_num} "
        "numbers are within a factor 2 of the paper's.",
        "",
        "Calibration targets (fitted): " + ", ".join(
            f"{_case_text(r.target)} ({r.target.window})" for r in report.rows if r.target.id in CALIBRATION_TARGETS)
        + "; every other row is a prediction. Rows outside a factor 2 of the paper: " + (", ".join(
            f"{_case_text(r.target)} ({r.target.window}) {fmt_num(r.ours)} against {fmt_num(r.target.paper, 3)}"
            for r in report.rows if r.ratio is not None and not 0.5 <= r.ratio <= 2.0) or "none")
        + ". The reasons, and the goals the calibration did not reach: docs/studies.md, Calibration record.",
        "",
    ]
    lines += goal_lines(report)
    lines += [
        "",
        "## Dominant jerk frequency in the start stiffness sweep",
        "",
        "The paper (Fig. 9a): the greater the mount stiffness, the greater the amplitude *and the frequency*",
        "of the jerk fluctuation. `jerk_dominant_hz` (shared metric): largest peak above 1 Hz of the",
        "Hann-windowed spectrum of the de-meaned jerk in the `launch` window; its bin width is 1 / window",
        "length and the launch's slow jerk trend can dominate it. `de-trended`: the same after removing",
        f"the window's straight-line trend, peaks above {DETRENDED_MIN_HZ:g} Hz, 8x zero padding",
        "(`jerk_dominant_detrended_hz`, docs/studies.md). Mount modes from `modal_analysis`.",
        "",
        "| stiffness scale | amplitude [m/s^3] | jerk_dominant_hz [Hz] | de-trended [Hz] | mount modes [Hz] |",
        "| ---: | ---: | ---: | ---: | --- |",
    ]
    for rid in STIFFNESS_SWEEP:
        r = report.row(rid)
        scale = dict(r.target.set).get(K_SCALE, "1")
        modes = "-" if not r.modes_hz else f"{min(r.modes_hz):.3g} .. {max(r.modes_hz):.3g}"
        lines.append(f"| x{scale} | {fmt_num(r.ours)} | {fmt_num(r.dominant_hz)} | "
                     f"{fmt_num(r.dominant_detrended_hz)} | {modes} |")
    rising = _rising(report)
    if rising is not None:
        lines += ["", "De-trended dominant frequency rises with stiffness: " + ("yes." if rising else "**no**.")]
    lines += ["", "## Driveability of the validation cases", "",
              "The paper reports jerk only; these are the project's driveability metrics of the same windows",
              "(ISO 2631-1 Wd-weighted RMS, vibration dose value, kick, shuffle fit, rating 1-10; definitions",
              "and the rating's transfer functions in docs/metrics.md). `-`: no value (no shuffle found).", "",
              "| case | window | " + " | ".join(h for _, h in DRIVE_SUMMARY) + " |",
              "| --- | --- | " + " | ".join("---:" for _ in DRIVE_SUMMARY) + " |"]
    lines += ["| " + " | ".join(r) + " |" for r in drive_rows(report)]
    lines.append("")
    return "\n".join(lines)


def format_text(report: Report) -> str:
    """Plain-text version of the table for the terminal."""
    heads = ["case", "window", "metric", "paper", "ours", "ratio", "same dir.", "source"]
    rows = [[c.replace("**", "") for c in r] for r in table_rows(report)]
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(heads)]
    out = ["  ".join(h.ljust(w) for h, w in zip(heads, widths, strict=True)),
           "  ".join("-" * w for w in widths)]
    out += ["  ".join(v.ljust(w) for v, w in zip(r, widths, strict=True)).rstrip() for r in rows]
    drows = drive_rows(report)
    if drows:
        dheads = ["case", "window"] + [h for _, h in DRIVE_SUMMARY]
        dw = [max(len(h), *(len(r[i]) for r in drows)) for i, h in enumerate(dheads)]
        out += ["", "driveability (docs/metrics.md)", "  ".join(h.ljust(w) for h, w in zip(dheads, dw, strict=True)),
                "  ".join("-" * w for w in dw)]
        out += ["  ".join(v.ljust(w) for v, w in zip(r, dw, strict=True)).rstrip() for r in drows]
    out += [""] + [line.replace("**", "") for line in goal_lines(report)]
    return "\n".join(out)
