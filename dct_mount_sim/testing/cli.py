"""``dct-mount-sim`` run in-process by the tests, and checks of what it writes."""

from __future__ import annotations

SHORT = "scenario.duration_s=0.8"
"""Override that keeps a study test's runs short (0.8 s of sim time)."""
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def run_cli(argv, capsys):
    """``dct-mount-sim ARGV`` in-process -> (exit code, stdout, stderr); ``capsys`` is pytest's fixture."""
    from ..cli import main

    rc = main(list(argv))
    out = capsys.readouterr()
    return rc, out.out, out.err


def assert_png(path, min_bytes: int = 5000) -> None:
    """``path`` is a PNG file of at least ``min_bytes`` bytes (AssertionError otherwise)."""
    with open(path, "rb") as fh:
        data = fh.read()
    assert data[:8] == PNG_MAGIC, path
    assert len(data) >= min_bytes, (path, len(data))
