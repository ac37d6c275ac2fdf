"""Validation table and calibration machinery; the committed docs/validation.md is regenerated."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from dct_mount_sim.studies import validation as V
from dct_mount_sim.studies.calibrate import paper_targets, parse_target, yaml_snippet
from dct_mount_sim.testing.cli import SHORT, run_cli

ROOT = Path(__file__).resolve().parents[2]
DOC = ROOT / "docs" / "validation.md"

FAKE = {  # target id -> value; rows sharing a run share its values
    "start.launch.rigid": 5.0, "start.launch.6dof": 50.0, "shift.shift.rigid": 16.0, "shift.shift.6dof": 18.0,
    "shift.after_shift.rigid": 13.0, "shift.after_shift.6dof": 14.0,  # paper: down; this says up
    "tip_in_out.tip_in.rigid": 10.0, "tip_in_out.tip_in.6dof": 11.0, "tip_in_out.tip_out.rigid": 17.0,
    "tip_in_out.tip_out.6dof": 30.0, "start.launch.6dof@k=1/3": 9.0, "start.launch.6dof@k=3": 100.0,
    "start.launch.6dof@c=1/3": 90.0, "start.launch.6dof@c=3": 12.0, "shift.shift.6dof@k=1": 18.0,
    "shift.shift.6dof@k=1/3": 17.0, "shift.shift.6dof@k=3": 19.0, "shift.after_shift.6dof.hf@c=1": 2.0,
    "shift.after_shift.6dof.hf@c=1/3": 1.0, "shift.after_shift.6dof.hf@c=3": 3.0,
}


def fake_results(fail_key=None):
    out = {}
    for t in V.PAPER_TARGETS:
        r = out.setdefault(t.run_key, {"metrics": {}, "modes_hz": [5.0, 6.0, 7.0, 8.0, 9.0, 12.0]})
        m = r["metrics"].setdefault(t.window, {"jerk_dominant_hz": 2.0, "jerk_dominant_detrended_hz": 10.0})
        m[t.metric] = FAKE[t.id]
    for t in V.PAPER_TARGETS:  # the detrended frequency rises with stiffness
        if t.id in V.STIFFNESS_SWEEP:
            out[t.run_key]["metrics"][t.window]["jerk_dominant_detrended_hz"] = 10.0 + V.STIFFNESS_SWEEP.index(t.id)
    if fail_key is not None:
        out[fail_key] = {"error": "SimulationError: state became non-finite"}
    return out


def test_targets_table_has_the_paper_numbers():
    ids = {t.id: t for t in V.PAPER_TARGETS}
    assert ids["start.launch.6dof"].paper == 54 and ids["start.launch.rigid"].paper == 4
    assert ids["shift.shift.rigid"].paper == 16.3 and ids["shift.shift.6dof"].paper == 17.2
    assert ids["shift.after_shift.rigid"].paper == 13 and ids["shift.after_shift.6dof"].paper == 12.8
    assert ids["tip_in_out.tip_out.rigid"].paper == 17.6 and ids["tip_in_out.tip_out.6dof"].paper == 34.1
    assert [ids[i].paper for i in ("start.launch.6dof@k=1/3", "start.launch.6dof", "start.launch.6dof@k=3")] == [
        8.2, 54, 113]
    assert [ids[i].paper for i in ("start.launch.6dof@c=1/3", "start.launch.6dof", "start.launch.6dof@c=3")] == [
        105, 54, 11]
    assert [ids[i].paper for i in ("shift.shift.6dof@k=1/3", "shift.shift.6dof@k=1", "shift.shift.6dof@k=3")] == [
        14, 14.9, 15.4]
    assert len(ids) == len(V.PAPER_TARGETS)
    specs, index = V.run_specs_for(V.PAPER_TARGETS)
    assert len(specs) == 14 and all(s.extra_metrics for s in specs)  # shared runs are run once


def test_rows_ratio_and_direction():
    rows = {r.target.id: r for r in V.build_rows(V.PAPER_TARGETS, fake_results())}
    assert rows["start.launch.6dof"].ratio == pytest.approx(50 / 54)
    assert rows["start.launch.rigid"].same_direction is None  # reference row
    assert rows["start.launch.6dof"].same_direction is True
    assert rows["shift.after_shift.6dof"].same_direction is False
    assert rows["tip_in_out.tip_in.6dof"].same_direction is True  # within 20 %: "close"
    assert rows["shift.after_shift.6dof.hf@c=1/3"].same_direction is True
    assert rows["shift.after_shift.6dof.hf@c=3"].same_direction is True
    assert rows["shift.shift.6dof@k=1/3"].same_direction is True
    report = V.Report(list(rows.values()), "abc")
    md = V.markdown(report)
    drive = V.drive_rows(report)
    assert len(drive) == 10  # one per scenario window and mount variant without a sweep override
    assert md.count("\n| ") == (len(V.PAPER_TARGETS) + 2) + (len(V.STIFFNESS_SWEEP) + 2) + (len(drive) + 2)
    assert "| start / with mount / stiffness x1/3 | launch | amplitude | 8.2 | 9 | 1.1 | yes |" in md
    assert "De-trended dominant frequency rises with stiffness: yes." in md
    assert "**no**" in md  # the after_shift row
    assert "validate --write docs/validation.md" in md and "vehicle-config" not in md
    targets = md.split("Calibration targets (fitted): ", 1)[1].split(";", 1)[0]
    assert targets.startswith("start / without mount (launch), start / with mount (launch), shift / without mount")
    assert "stiffness" not in targets  # the sweep rows are predictions
    assert "Rows outside a factor 2 of the paper: none." in md  # every fake number is within a factor 2
    variant = V.markdown(V.Report(list(rows.values()), "abc", [], "config/variants/paper_fit_geometry.yaml"))
    assert "`dct-mount-sim validate --vehicle-config config/variants/paper_fit_geometry.yaml --write FILE`" in variant
    assert "validate --write docs/validation.md" not in variant


def test_calibration_goals_say_met_or_not_met():
    rows = {r.target.id: r for r in V.build_rows(V.PAPER_TARGETS, fake_results())}
    md = V.markdown(V.Report(list(rows.values()), "abc"))
    assert "* start with mount within 25 % of the paper's: 50 against 54 (ratio 0.926): met" in md
    assert "* start without mount within a factor 2 of the paper's: 5 against 4 (ratio 1.25): met" in md
    assert "* every checked row in the paper's direction: 12 of 13: **not met**" in md  # the after_shift row
    assert "* de-trended launch frequency rising with stiffness: met" in md
    text = V.format_text(V.Report(list(rows.values()), "abc"))  # the terminal gets the same list
    assert "* every checked row in the paper's direction: 12 of 13: not met" in text
    low = fake_results()
    for t in V.PAPER_TARGETS:
        if t.id == "start.launch.6dof":
            low[t.run_key]["metrics"][t.window][t.metric] = 35.0  # 0.648 of 54: outside 25 %
    rows = {r.target.id: r for r in V.build_rows(V.PAPER_TARGETS, low)}
    md = V.markdown(V.Report(list(rows.values()), "abc"))
    assert "* start with mount within 25 % of the paper's: 35 against 54 (ratio 0.648): **not met**" in md
    # a failed run is a goal not met, not an error of the report
    key = next(t.run_key for t in V.PAPER_TARGETS if t.id == "start.launch.rigid")
    rows = {r.target.id: r for r in V.build_rows(V.PAPER_TARGETS, fake_results(fail_key=key))}
    md = V.markdown(V.Report(list(rows.values()), "abc"))
    assert "* start without mount within a factor 2 of the paper's:" in md
    assert md.split("* start without mount within a factor 2 of the paper's:", 1)[1].split("\n", 1)[0].endswith(
        "**not met**")


def test_failed_run_is_shown():
    key = next(t.run_key for t in V.PAPER_TARGETS if t.id == "start.launch.6dof@k=3")
    rows = {r.target.id: r for r in V.build_rows(V.PAPER_TARGETS, fake_results(fail_key=key))}
    r = rows["start.launch.6dof@k=3"]
    assert r.ours is None and r.same_direction is None and "SimulationError" in r.error
    assert "failed: SimulationError" in V.markdown(V.Report(list(rows.values()), "abc"))


_NUM = re.compile(r"-?\d+(?:\.\d+)?(?:e[-+]?\d+)?")


def _fingerprint(text):
    m = re.search(r"fingerprint `([0-9a-f]+)`", text)
    return m.group(1) if m else None


@pytest.mark.slow
def test_committed_validation_doc_matches_a_fresh_run():
    """Regenerates docs/validation.md (14 runs in parallel) and compares it with the committed file."""
    assert DOC.is_file(), "docs/validation.md missing: run dct-mount-sim validate --write docs/validation.md"
    committed = DOC.read_text()
    fresh = V.markdown(V.run_validation(progress=False))
    hint = "re-run `dct-mount-sim validate --write docs/validation.md` and commit it"
    assert _fingerprint(committed) == _fingerprint(fresh), f"config/ changed since the doc was generated: {hint}"
    a, b = _fingerprint(committed), _fingerprint(fresh)
    committed, fresh = committed.replace(a, "FP"), fresh.replace(b, "FP")
    assert _NUM.split(committed) == _NUM.split(fresh), f"table text differs: {hint}"
    for x, y in zip(_NUM.findall(committed), _NUM.findall(fresh), strict=True):
        assert float(x) == pytest.approx(float(y), rel=1.5e-2, abs=1e-9), f"{x} vs {y}: {hint}"


def test_parse_targets():
    t = parse_target("start.launch.6dof@mount.stiffness_scale=1/3=8.2")
    assert (t.scenario, t.window, t.mount, t.value) == ("start", "launch", "6dof", 8.2)
    assert t.set == (("mount.stiffness_scale", repr(1 / 3)),) and t.metric == "jerk_amplitude_m_s3"
    assert parse_target("shift.after_shift.6dof.jerk_hf_rms=2").metric == "jerk_hf_rms_m_s3"
    numeric = [x for x in V.PAPER_TARGETS if x.paper is not None]
    assert len(paper_targets()) == len(numeric)


def test_yaml_snippet_nesting():
    doc = {"provenance": {"date": "2030-01-02T00:00:00+00:00"}, "targets": [{"case": "start.launch.6dof", "value": 54}],
           "best": {"set": {"mount.damping_scale": 0.5, "mount.left.damping_n_s_per_m[0]": 300.0,
                            "engine.rod_ratio": 0.31, "controller.speed_pid_kp": 0.03}}}
    text = yaml_snippet(doc)
    assert "engine:\n  rod_ratio: {value: 0.31" in text and "mount:\n  damping_scale: {value: 0.5" in text
    assert "calibrated 2030-01-02" in text and "mount.left.damping_n_s_per_m: [0] = 300" in text
    assert "controller:\n  speed_pid_kp: 0.03" in text
    doc["best"]["overrides"] = ["mount.left.damping_n_s_per_m=[300.0, 600.0, 500.0]"]
    assert "  left:\n    damping_n_s_per_m: {value: [300, 600, 500]" in yaml_snippet(doc)


def test_calibrate_cli_tiny(tmp_path, capsys):
    js = tmp_path / "cal.json"
    rc, out, err = run_cli(["calibrate", "--vary", "mount.damping_scale=0.5:2", "--target", "start.launch.6dof=5",
                            "--target", "start.launch.rigid=4", "--set", SHORT, "--maxiter", "0", "--popsize", "2",
                            "--jobs", "2", "--json", str(js)], capsys)
    assert rc == 0, err
    doc = json.loads(js.read_text())
    best = doc["best"]
    assert 0.5 <= best["set"]["mount.damping_scale"] <= 2.0
    assert best["cost"] >= 0 and best["cost"] <= doc["baseline"]["cost"]
    assert {r["case"] for r in best["achieved"]} == {"start.launch.6dof", "start.launch.rigid"}
    assert all(r["ratio"] > 0 for r in best["achieved"])
    prov = doc["provenance"]
    assert prov["date"] and prov["config_fingerprint"] and "calibrate" in prov["command"]
    assert [t["value"] for t in doc["targets"]] == [5.0, 4.0]
    assert "YAML to paste" in out and "damping_scale: {value:" in out
    assert "calibrate [" in err  # progress bar


def test_calibrate_bad_targets(capsys):
    for args, frag in ((["--target", "start.launch=3"], "SCENARIO.WINDOW.MOUNT"),
                       (["--target", "start.nope.6dof=3"], "no window 'nope'"),
                       (["--target", "start.launch.6dof@mount.damping_scale=2=3"], "also set by a target"),
                       (["--target", "start.launch.6dof.speed=3"], "unknown metric")):
        rc, _, err = run_cli(["calibrate", "--vary", "mount.damping_scale=0.5:2", *args], capsys)
        assert rc == 2 and frag in err and len(err.strip().splitlines()) == 1
