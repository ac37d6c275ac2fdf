"""tolerance: sampling, statistics against the cases, limits, failed samples, bad input."""

from __future__ import annotations

import json

import numpy as np
import pytest

from dct_mount_sim.errors import InputError
from dct_mount_sim.studies import tolerance as T
from dct_mount_sim.testing.cli import SHORT, assert_png, run_cli


def test_lhs_is_stratified_and_seeded():
    u = T.unit_samples(40, 3, "lhs", seed=7)
    for j in range(3):  # one sample in each 1/40 slice of every key
        assert sorted(np.floor(u[:, j] * 40).astype(int)) == list(range(40))
    assert np.array_equal(u, T.unit_samples(40, 3, "lhs", seed=7))
    assert not np.array_equal(u, T.unit_samples(40, 3, "lhs", seed=8))
    m = T.unit_samples(40, 3, "mc", seed=7)
    assert m.shape == (40, 3) and m.min() >= 0 and m.max() < 1


@pytest.mark.parametrize("text, key, pct", [("a.b=±15", "a.b", 15.0), ("a.b=+-2.5", "a.b", 2.5),
                                            ("a.b=15%", "a.b", 15.0), ("a.b[1]=±1e1 %", "a.b[1]", 10.0)])
def test_parse_spread(text, key, pct):
    assert T.parse_spread(text) == (key, pct)


@pytest.mark.parametrize("text", ["a.b", "a.b=x", "a.b=±0", "a.b=-5", "=5"])
def test_parse_spread_rejects(text):
    with pytest.raises(InputError):
        T.parse_spread(text)


def test_stats_and_exceedance():
    v = np.arange(1.0, 101.0)
    s = T.stats_of(v, nominal=50.0, limit=90.0)
    assert s["mean"] == 50.5 and s["p50"] == 50.5 and s["std"] == pytest.approx(np.std(v, ddof=1))
    assert s["limit"]["exceed"] == 10 and s["limit"]["p_exceed"] == 0.1
    lo, hi = s["limit"]["ci95"]
    assert lo < 0.1 < hi and hi - lo < 0.15


def test_tolerance_cli_failed_samples_limits_and_plot(tmp_path, capsys):
    js, png = tmp_path / "tol.json", tmp_path / "tol.png"
    # ±150 % drives part of the stiffness samples negative: those cases fail, the rest are summarised
    rc, out, err = run_cli(["tolerance", "start", "--spread", "mount.stiffness_scale=±150", "--spread",
                            "mount.damping_scale=±15", "--samples", "20", "--set", SHORT, "--jobs", "2",
                            "--limit", "jerk_amplitude_m_s3=30", "--json", str(js), "--plot", str(png)], capsys)
    assert rc == 0, err
    doc = json.loads(js.read_text())
    cases = doc["cases"]
    assert len(cases) == 20 and doc["n_failed"] == len(doc["failed"]) > 0
    for c in cases:
        k = c["set"]["mount.stiffness_scale"]
        assert -0.5 <= k <= 2.5
        assert ("error" in c) == (k <= 0)
        if "error" in c:
            assert c["error"].startswith("ConfigError: mount.stiffness_scale")
    ok = [c for c in cases if "metrics" in c]
    amp = np.array([c["metrics"]["launch"]["jerk_amplitude_m_s3"] for c in ok])
    st = doc["stats"]["launch.jerk_amplitude_m_s3"]
    assert st["n"] == len(ok) and st["mean"] == pytest.approx(amp.mean())
    assert st["p5"] <= st["p50"] <= st["p95"]
    assert st["limit"]["exceed"] == int((amp > 30).sum())
    assert doc["most_influential"]["key"] == "mount.stiffness_scale"
    assert "failed" in out and "P(launch.jerk_amplitude_m_s3 > 30)" in out
    assert_png(png)


def test_tolerance_metrics_follow_the_shared_metrics_path(pool):
    doc = T.tolerance("start", ["mount.damping_scale=±10"], samples=20, method="mc", seed=3,
                      overrides=[SHORT], executor=pool, progress=False)
    names = {n.split(".", 1)[1] for n in doc["stats"]}
    launch = doc["cases"][0]["metrics"]["launch"]
    # every metric the case reports a value for has statistics (the driveability keys are None
    # in a window the shortened run covers for less than 0.5 s)
    case_names = {k for k, v in launch.items() if v is not None}
    assert "jerk_amplitude_m_s3" in case_names and "a_w_m_s2" in launch
    assert names == case_names
    vals = [c["set"]["mount.damping_scale"] for c in doc["cases"]]
    assert min(vals) >= 0.9 and max(vals) <= 1.1 and len(set(vals)) == 20


@pytest.mark.parametrize("argv, msg", [
    (["--spread", "mount.stiffness_scale=±15", "--samples", "10"], "--samples 10: tolerance needs at least 20"),
    (["--spread", "mount.stifness_scale=±15"], "--spread mount.stifness_scale: unknown key"),
    (["--spread", "mount.stiffness_scale=lots"], "--spread mount.stiffness_scale: expected ±PCT"),
    (["--spread", "mount.stiffness_scale=±15", "--limit", "launch.nothing=3"],
     "--limit launch.nothing: unknown metric"),
    (["--spread", "engine.harmonic_phases_rad[0]=±15"], "nominal value is 0"),
    ([], "give at least one --spread"),
])
def test_tolerance_bad_input(argv, msg, capsys):
    rc, out, err = run_cli(["tolerance", "start", "--set", SHORT, "--jobs", "1", *argv], capsys)
    assert rc == 2, err
    assert msg in err and len(err.strip().splitlines()) == 1 and out == ""
