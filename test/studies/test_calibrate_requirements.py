"""Calibration requirements beyond amplitude targets: rising frequency, directions, lock time."""

from __future__ import annotations

import json

import numpy as np
import pytest
from test_validation import fake_results

from dct_mount_sim.studies import calibrate as C
from dct_mount_sim.studies import validation as V
from dct_mount_sim.studies.metrics import first_lock_time_s, jerk_dominant_detrended_hz
from dct_mount_sim.testing.cli import SHORT, run_cli


def test_frequency_rise_term():
    assert C.RISE_MARGIN_HZ == 2.0
    assert C.frequency_rise_term([28.0, 31.0, 39.0]) == 0.0
    assert C.frequency_rise_term([28.0, 29.0, 39.0]) == pytest.approx(0.5)  # half the margin short
    assert C.frequency_rise_term([30.0, 30.0, 40.0]) == pytest.approx(1.0)  # flat step
    assert C.frequency_rise_term([31.0, 30.0, 40.0]) == pytest.approx(1.5)  # a fall costs more
    assert C.frequency_rise_term([28.0, None, 39.0]) == C.FAILED_TERM


def test_first_lock_time():
    t = np.arange(0.0, 3.0, 0.001)
    locked = ((t >= 1.8) & (t < 2.6)) | (t >= 2.9)
    assert first_lock_time_s(t, locked, 1.5, 2.5) == pytest.approx(1.8)
    assert first_lock_time_s(t, locked, 2.0, 3.0) == pytest.approx(2.9)  # locked on entry is no lock event
    assert first_lock_time_s(t, locked, 0.0, 1.5) is None
    assert first_lock_time_s(t, np.ones_like(t), 0.0, 3.0) is None


def test_detrended_frequency_ignores_the_trend_flank():
    # a large slow bump (its spectrum falls through the 3 Hz band edge) and a small 20 Hz ripple
    t = np.arange(0.0, 1.0, 1e-3)
    jerk = 40.0 * np.exp(-(((t - 0.4) / 0.15) ** 2)) + 2.0 * np.sin(2 * np.pi * 20.0 * t)
    assert jerk_dominant_detrended_hz(t, jerk, 0.0, 1.0) == pytest.approx(20.0, abs=0.2)


def test_lock_time_target_and_missing_value():
    t = C.parse_target("start.launch_lock.6dof.clutch1_lock_time=2")
    assert t.metric == "clutch1_lock_time_s" and t.window == "launch_lock" and t.value == 2.0
    ok = {"metrics": {"launch_lock": {"clutch1_lock_time_s": 1.8}}}
    cost, rows = C.cost_terms([t], {t.run_key: ok})
    assert cost == pytest.approx(np.log(0.9) ** 2) and rows[0]["ratio"] == pytest.approx(0.9)
    never = {"metrics": {"launch_lock": {"clutch1_lock_time_s": None}}}
    cost, rows = C.cost_terms([t], {t.run_key: never})
    assert cost == C.FAILED_TERM and "does not lock" in rows[0]["error"]


def _by_cal_key(results_by_validation_key):
    return {C._cal_key(t): results_by_validation_key[t.run_key] for t in V.PAPER_TARGETS}


def test_direction_rows_and_term():
    rows = C.direction_rows({"shift"})
    ids = [t.id for t in rows]
    assert all(t.scenario == "shift" for t in rows)
    assert "shift.shift.rigid" in ids and "shift.after_shift.6dof.hf@c=3" in ids  # references come along
    assert not any(i.startswith("start.") for i in ids)
    # the fake results put shift after_shift with mount above without (the paper: below)
    cost, bad = C.direction_term(rows, _by_cal_key(fake_results()))
    assert bad == ["shift.after_shift.6dof"] and cost == C.DIRECTION_TERM
    start_rows = C.direction_rows({"start"})
    cost, bad = C.direction_term(start_rows, _by_cal_key(fake_results()))
    assert (cost, bad) == (0.0, [])
    # a failed reference run: the rows that need it cannot be checked, each costs the term
    failing = next(t for t in V.PAPER_TARGETS if t.id == "start.launch.rigid").run_key
    cost, bad = C.direction_term(start_rows, _by_cal_key(fake_results(fail_key=failing)))
    assert "start.launch.6dof" in bad and cost == C.DIRECTION_TERM * len(bad)


def test_calibrate_with_requirements_cli(tmp_path, capsys):
    js = tmp_path / "cal.json"
    rc, out, err = run_cli(["calibrate", "--vary", "controller.clutch_force_ramp_s=0.3:0.6",
                            "--target", "start.launch.6dof=54", "--require-rising-frequency", "--require-directions",
                            "--set", SHORT, "--maxiter", "0", "--popsize", "2", "--jobs", "2", "--quiet",
                            "--json", str(js)], capsys)
    assert rc == 0, err
    doc = json.loads(js.read_text())
    prov = doc["provenance"]
    assert prov["require_rising_frequency"] is True and prov["rise_margin_hz"] == C.RISE_MARGIN_HZ
    assert {"start.launch.6dof@k=3", "start.launch.6dof@c=1/3"} <= set(prov["require_directions"])
    assert "--require-rising-frequency" in prov["command"] and "--require-directions" in prov["command"]
    assert prov["runs"] == 6 * len(doc["history"])  # 6dof, rigid, stiffness x1/3 and x3, damping x1/3 and x3
    for rec in doc["history"]:
        assert len(rec["frequency_hz"]) == 3 and all(f is not None and f > 0 for f in rec["frequency_hz"])
        amp = sum(np.log(r["ratio"]) ** 2 for r in rec["achieved"]) / len(rec["achieved"])
        expected = amp + C.frequency_rise_term(rec["frequency_hz"]) + C.DIRECTION_TERM * len(rec["wrong_direction"])
        assert rec["cost"] == pytest.approx(expected)
    assert "dominant launch frequency x1/3, x1, x3:" in out and "rows against the paper's direction:" in out


def test_calibrate_requirement_clashes_are_one_line_errors(capsys):
    for args, frag in ((["--vary", "mount.stiffness_scale=0.5:2", "--require-rising-frequency"],
                        "--require-rising-frequency sweeps it"),
                       (["--vary", "mount.damping_scale=0.5:2", "--require-directions"],
                        "--require-directions runs the validation rows that set it")):
        rc, _, err = run_cli(["calibrate", *args, "--target", "start.launch.6dof=54"], capsys)
        assert rc == 2 and frag in err and len(err.strip().splitlines()) == 1
