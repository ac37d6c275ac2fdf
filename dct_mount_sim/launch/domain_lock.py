"""One node set per ROS domain on this machine: the launcher holds an exclusive lock on a file
named after the domain id for as long as its node set runs.

With the default localhost discovery a ROS domain reaches only this machine's processes, so the
lock decides, before any process starts, whether the domain is free. The graph check of sim_clock
and the participants (another node's ``/clock``, ``/sim/status`` or port topic) stays for what the
lock cannot see: node sets on other machines (``--discovery subnet``) and nodes not started by
this launcher.

The lock is ``flock`` on ``/tmp/dct_mount_sim-domain-<id>.lock`` (machine-wide, whoever's
``TMPDIR``): the kernel releases it when the launcher exits, however it exits, so a killed launch
never leaves a stale lock. Forked children close their copy of the descriptor, so a node process
that outlives its launcher does not hold the domain for a later launch.
"""

from __future__ import annotations

import fcntl
import os
import tempfile
from pathlib import Path

from .spec import LaunchError

LOCK_DIR = Path("/tmp") if Path("/tmp").is_dir() else None
EXIT_DOMAIN_TAKEN = 1
"""Exit status of a launch refused because another node set holds its domain."""

_held: set[int] = set()  # descriptors held by this process


class DomainTaken(LaunchError):
    """Another node set runs on the requested ROS domain of this machine (nothing was started)."""

    exit_code = EXIT_DOMAIN_TAKEN


def lock_path(domain_id: int) -> Path:
    """The lock file of ``domain_id``."""
    base = LOCK_DIR if LOCK_DIR is not None else Path(tempfile.gettempdir())
    return base / f"dct_mount_sim-domain-{int(domain_id)}.lock"


class DomainLock:
    """The held lock of one domain; :meth:`release` (idempotent) frees it."""

    def __init__(self, domain_id: int, fd: int, path: Path):
        self.domain_id = domain_id
        self.path = path
        self._fd: int | None = fd

    @property
    def held(self) -> bool:
        return self._fd is not None

    def release(self) -> None:
        fd, self._fd = self._fd, None
        if fd is not None:
            _held.discard(fd)
            os.close(fd)


def _holder(fd: int) -> str:
    try:
        text = os.pread(fd, 64, 0).decode("ascii", "replace").strip()
    except OSError:
        return ""
    return f"launcher pid {text}" if text.isdigit() else ""


def acquire(domain_id: int) -> DomainLock:
    """Take the lock of ``domain_id`` or raise :class:`DomainTaken` naming the domain (and the
    holder's pid where the file says it)."""
    path = lock_path(domain_id)
    try:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
        writable = True
    except PermissionError:  # created by another user: a read-only descriptor locks as well
        try:
            fd = os.open(path, os.O_RDONLY)
        except OSError as exc:
            raise LaunchError(f"domain_id: cannot open the domain lock {path}: {exc.strerror}") from None
        writable = False
    except OSError as exc:
        raise LaunchError(f"domain_id: cannot open the domain lock {path}: {exc.strerror}") from None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        who = _holder(fd)
        os.close(fd)
        raise DomainTaken(f"another node set runs on ROS_DOMAIN_ID {domain_id} on this machine"
                          f"{f' ({who})' if who else ''}; use another --domain-id (lock {path})") from None
    except OSError as exc:
        os.close(fd)
        raise LaunchError(f"domain_id: cannot lock {path}: {exc.strerror}") from None
    if writable:
        try:
            os.ftruncate(fd, 0)
            os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        except OSError:
            pass  # the pid is only for the message of a refused launch
    _held.add(fd)
    return DomainLock(domain_id, fd, path)


def _close_in_child() -> None:  # pragma: no cover - runs in a forked child
    for fd in list(_held):
        try:
            os.close(fd)
        except OSError:
            pass
    _held.clear()


os.register_at_fork(after_in_child=_close_in_child)
