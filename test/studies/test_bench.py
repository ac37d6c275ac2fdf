"""benchmarks/bench_sweep.py runs (quick mode); the figures themselves are not checked."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_bench_sweep_quick_runs():
    proc = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "bench_sweep.py"), "--quick", "--duration", "0.3"],
                          capture_output=True, text=True, timeout=600, cwd=str(ROOT))
    assert proc.returncode == 0, proc.stderr
    assert "ratio sweep / one run" in proc.stdout and "9 cases" in proc.stdout
