"""Fixtures of the study tests (short runs: ``dct_mount_sim.testing.cli.SHORT``, few cases)."""

from __future__ import annotations

import pytest


@pytest.fixture(scope="session")
def pool():
    """One spawned two-worker pool shared by the tests (start-up paid once)."""
    from dct_mount_sim.studies.runner import make_executor

    ex = make_executor(2)
    yield ex
    ex.shutdown(wait=True, cancel_futures=True)
