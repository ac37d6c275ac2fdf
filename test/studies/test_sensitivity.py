"""sensitivity: Sobol and Morris through SALib on the simulator, groups, failed cases, bad input."""

from __future__ import annotations

import json

import numpy as np
import pytest

from dct_mount_sim.testing.cli import SHORT, assert_png, run_cli

pytest.importorskip("SALib", reason="SALib not installed")

from dct_mount_sim.errors import InputError  # noqa: E402
from dct_mount_sim.studies import sensitivity as S  # noqa: E402


def test_sobol_indices_of_a_known_function():
    """The sampling/analysis pair, on y = 4 x1 + x2 (x uniform on [0, 1]): S1 = 16/17, 1/17."""
    prob = S.problem_of([("a", 0.0, 1.0), ("b", 0.0, 1.0), ("c", 0.0, 1.0)], [])
    x = S.sample(prob, "sobol", 1024, seed=2)
    assert x.shape == (1024 * (3 + 2), 3)
    res = S.analyze(prob, "sobol", x, 4 * x[:, 0] + x[:, 1], seed=2)["factors"]
    assert res["a"]["S1"] == pytest.approx(16 / 17, abs=0.05) and res["b"]["S1"] == pytest.approx(1 / 17, abs=0.03)
    assert abs(res["c"]["ST"]) < 0.01 and res["a"]["ST_conf"] > 0


def test_groups_make_one_factor():
    prob = S.problem_of([("p[0]", 0, 1), ("p[1]", 0, 1), ("k", 0, 1)], [("p", ["p[0]", "p[1]"])])
    assert S.factors_of(prob) == ["p", "k"]
    x = S.sample(prob, "sobol", 16, seed=1)
    assert x.shape == (16 * (2 + 2), 3)
    with pytest.raises(InputError, match="not a --vary key"):
        S.problem_of([("k", 0, 1)], [("g", ["q"])])


@pytest.mark.parametrize("method, n, msg", [("sobol", 8, "at least 16 base samples"),
                                            ("sobol", 48, "a power of 2 (e.g. 32 or 64)"),
                                            ("morris", 3, "at least 4 trajectories")])
def test_too_few_samples(method, n, msg):
    with pytest.raises(InputError) as exc:
        S.check_samples(method, n)
    assert msg in str(exc.value)


def test_sobol_cli_on_the_simulator(tmp_path, capsys):
    js, png = tmp_path / "s.json", tmp_path / "s.png"
    rc, out, err = run_cli(["sensitivity", "start", "--vary", "mount.stiffness_scale=0.5:2",
                            "--vary", "mount.left.position_m[2]=0.40:0.49",
                            "--vary", "mount.left.position_m[0]=-0.3:-0.2",
                            "--group", "left_position=mount.left.position_m[2],mount.left.position_m[0]",
                            "--samples", "16", "--set", SHORT, "--jobs", "2", "--json", str(js), "--plot", str(png)],
                           capsys)
    assert rc == 0, err
    doc = json.loads(js.read_text())
    assert doc["runs"] == 16 * (2 + 2) == len(doc["cases"]) and not doc["failed"]
    assert doc["factors"] == ["mount.stiffness_scale", "left_position"]
    # the cases realise the sampled values
    pos = [c["set"]["mount.left.position_m[2]"] for c in doc["cases"]]
    assert 0.40 <= min(pos) and max(pos) <= 0.49
    amp = doc["indices"]["launch.jerk_amplitude_m_s3"]["factors"]
    for f in doc["factors"]:
        assert set(amp[f]) == {"S1", "S1_conf", "ST", "ST_conf"}
    # a stiffness range of 4x moves the launch jerk more than a 9-cm / 10-cm shift of the left mount
    # (Fig. 9a effect): compared on the main effects; with the mesh ripple the window maximum also
    # carries a part that varies irregularly with every key, which the total indices share out
    assert amp["mount.stiffness_scale"]["S1"] > amp["left_position"]["S1"] + 0.2
    assert "S1 95% CI" in out and "launch.jerk_amplitude_m_s3" in out
    assert_png(png)


def test_morris_and_failed_cases(pool, tmp_path, capsys):
    doc = S.sensitivity("start", ["mount.stiffness_scale=0.5:2", "mount.damping_scale=0.5:2"], samples=4,
                        method="morris", overrides=[SHORT], executor=pool, progress=False)
    assert doc["runs"] == 4 * 3 and doc["indices"]
    fac = doc["indices"]["launch.jerk_amplitude_m_s3"]["factors"]
    assert fac["mount.stiffness_scale"]["mu_star"] > 0 and fac["mount.damping_scale"]["sigma"] is not None
    # a range that makes the stiffness negative: those cases fail, the others run, no indices, exit 1
    js = tmp_path / "f.json"
    rc, out, err = run_cli(["sensitivity", "start", "--vary", "mount.stiffness_scale=-1:2", "--vary",
                            "mount.damping_scale=0.5:2", "--method", "morris", "--samples", "4", "--set", SHORT,
                            "--jobs", "2",
                            "--json", str(js), "--quiet"], capsys)
    assert rc == 1
    d = json.loads(js.read_text())
    bad = [c for c in d["cases"] if "error" in c]
    assert bad and len(bad) < len(d["cases"]) and d["indices"] is None
    assert all(c["set"]["mount.stiffness_scale"] <= 0 for c in bad)
    assert all(c["set"]["mount.stiffness_scale"] > 0 for c in d["cases"] if "metrics" in c)
    assert "indices need every case" in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("argv, msg", [
    (["--vary", "mount.stiffness_scale=0.5:2", "--vary", "mount.damping_scale=0.5:2", "--samples", "8"],
     "--samples 8: Sobol (Saltelli) sampling needs at least 16"),
    (["--vary", "mount.stiffness_scale=0.5:2", "--vary", "mount.damping_scale=0.5:2", "--method", "morris",
      "--samples", "2"], "--samples 2: Morris screening needs at least 4"),
    (["--vary", "mount.stifness_scale=0.5:2", "--vary", "mount.damping_scale=0.5:2"],
     "--vary mount.stifness_scale: unknown key"),
    (["--vary", "mount.left.position_m=0.1:0.2", "--vary", "mount.damping_scale=0.5:2"], "is a list"),
    (["--vary", "mount.stiffness_scale=0.5:2"], "at least two factors"),
    (["--vary", "mount.stiffness_scale=2:1", "--vary", "mount.damping_scale=0.5:2"], "must be below"),
    (["--vary", "mount.stiffness_scale=0.5:2", "--vary", "mount.damping_scale=0.5:2", "--metric", "jerk_nothing"],
     "--metric jerk_nothing: unknown metric"),
])
def test_sensitivity_bad_input(argv, msg, capsys):
    rc, out, err = run_cli(["sensitivity", "start", "--set", SHORT, "--jobs", "1", *argv], capsys)
    assert rc == 2, err
    assert msg in err and len(err.strip().splitlines()) == 1 and out == ""


def test_constant_metric_has_no_indices():
    prob = S.problem_of([("a", 0.0, 1.0), ("b", 0.0, 1.0)], [])
    x = S.sample(prob, "sobol", 16, seed=1)
    r = S.analyze(prob, "sobol", x, np.ones(len(x)), seed=1)
    assert r["constant"] and r["factors"] == {"a": None, "b": None}
