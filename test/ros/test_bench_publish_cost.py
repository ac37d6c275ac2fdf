"""benchmarks/bench_publish_cost.py runs (few messages); the figures themselves are not checked."""

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

pytestmark = pytest.mark.ros


def test_bench_publish_cost_runs(domain_id):
    proc = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "bench_publish_cost.py"), "--messages", "200",
                           "--domain-id", str(domain_id)], capture_output=True, text=True, timeout=300, cwd=str(ROOT))
    assert proc.returncode == 0, proc.stderr
    lines = [ln for ln in proc.stdout.splitlines() if "subscriber(s):" in ln]
    assert len(lines) == 4, proc.stdout
    # every subscriber received every message (reliable and, at this low rate, best-effort too)
    assert all("(200 of 200)" in ln for ln in lines[1:]), proc.stdout
