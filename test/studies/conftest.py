"""Shared helpers of the study tests: short runs (scenario.duration_s ~0.8 s), few cases."""

from __future__ import annotations

import pytest

SHORT = "scenario.duration_s=0.8"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def run_cli(argv, capsys):
    """``dct-mount-sim ARGV`` in-process -> (exit code, stdout, stderr)."""
    from dct_mount_sim.cli import main

    rc = main(list(argv))
    out = capsys.readouterr()
    return rc, out.out, out.err


def assert_png(path, min_bytes=5000):
    with open(path, "rb") as fh:
        data = fh.read()
    assert data[:8] == PNG_MAGIC, path
    assert len(data) >= min_bytes, (path, len(data))


@pytest.fixture(scope="session")
def pool():
    """One spawned two-worker pool shared by the tests (start-up paid once)."""
    from dct_mount_sim.studies.runner import make_executor

    ex = make_executor(2)
    yield ex
    ex.shutdown(wait=True, cancel_futures=True)
