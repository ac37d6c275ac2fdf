"""The solver benchmark scripts run (short versions; no timing is asserted)."""

import os
import subprocess
import sys

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))


def _run(args, timeout=900):
    p = subprocess.run([sys.executable, *args], cwd=ROOT, capture_output=True, text=True, timeout=timeout)
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]
    return p.stdout


def test_convergence_quick_prints_table(tmp_path):
    out = _run([os.path.join("benchmarks", "convergence.py"), "--quick", "--cache", str(tmp_path / "cache"),
                "--json", str(tmp_path / "conv.json")])
    assert "jerk metrics vs step" in out
    assert "largest step within 1 %" in out
    for scen in ("start", "shift", "tip_in_out"):
        assert scen in out
    assert (tmp_path / "conv.json").is_file()
    # a second run is served from the cache
    again = _run([os.path.join("benchmarks", "convergence.py"), "--quick", "--cache", str(tmp_path / "cache")])
    assert "computing" not in again


def test_bench_solver_quick_prints_rates(tmp_path):
    out = _run([os.path.join("benchmarks", "bench_solver.py"), "--quick", "--no-compile", "--scenarios", "start",
                "--json", str(tmp_path / "bench.json")])
    assert "simulated seconds per wall second" in out
    assert "monolithic" in out and "cosim" in out
    assert (tmp_path / "bench.json").is_file()
