"""The process supervisor of a launch: start, watch and stop the node processes and the recorder.

:func:`start_children` starts one process per node group (``python -m MODULE --ros-args
--params-file FILE``, or a fork of the launcher that runs ``MODULE.main``, :data:`SPAWN_MODES`).
Children run in their own session (Ctrl-C reaches only the launcher, which stops them in order:
nodes first, the recorder last so it closes a valid MCAP) and get SIGTERM if the launcher dies.

:class:`LaunchHandle` watches them: the run ends when ``sim_clock`` and every participant exited
0 (the scenario end was reached). Any child that exits otherwise (crash, kill, lockstep
timeout) stops the run within 5 s, with ``returncode`` non-zero and ``error`` naming the node.
At the end the handle asks :func:`.report.collect` for the run result.
"""

from __future__ import annotations

import ctypes
import os
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from dct_mount_sim.ros.lockstep.errors import EXIT_CONFIG  # noqa: F401 - re-exported for the launcher
from dct_mount_sim.ros.nodes import NODE_MODULES

from .report import collect, recover_recording
from .spec import COMFORT_NODE, RECORDER_NODE, LaunchError

SINGLE_PROCESS_MODULE = "dct_mount_sim.ros.single_process"
RECORDER_MODULE = "dct_mount_sim.ros.recorder_node"
"""The recorder node's module (run with ``python -m`` or in a forked child, as the other nodes)."""
RECORDER_DRIVER = NODE_MODULES["recorder"]
"""Runs RECORDER_MODULE's node with a draining loop and /sim/progress back-pressure."""
COMFORT_MODULE = NODE_MODULES["comfort"]
"""The optional live driveability node (``comfort=True``): a lockstep follower."""

STOP_GRACE_S = 2.0
"""Wall seconds a node gets after SIGINT before SIGKILL."""
RECORDER_GRACE_S = 2.5
"""Wall seconds the recorder gets after SIGINT (after the nodes are gone) before SIGKILL."""
DRAIN_S = 0.3
# after sim_clock reported the end of the run, a node that has not exited within this many wall
# seconds is stopped (SIGTERM, then SIGKILL): its work is done, it must not hold the launcher
EXIT_GRACE_S = 5.0
"""Pause between the end of the run and stopping the recorder (lets it take the last messages)."""

_CLK_TCK = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100

EXIT_NODE_FAILED = 1
EXIT_WRITE_FAILED = 3
"""Exit code of a recorder whose disk refused a write (``ros.recorder_node.EXIT_WRITE_FAILED``)."""

def _pdeathsig():  # pragma: no cover - runs in the child
    try:
        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        libc.prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except OSError:
        pass


def _child_setup_batch():  # pragma: no cover - runs in the child
    """:func:`_pdeathsig`, then ``SCHED_BATCH`` for the child and every thread it starts (Linux;
    elsewhere the normal policy stays)."""
    _pdeathsig()
    if hasattr(os, "SCHED_BATCH"):
        try:
            os.sched_setscheduler(0, os.SCHED_BATCH, os.sched_param(0))
        except OSError:
            pass


class _ForkedProcess:
    """The part of :class:`subprocess.Popen` the launcher uses, for a child forked from it."""

    def __init__(self, pid: int):
        self.pid = pid
        self.returncode: int | None = None

    def poll(self) -> int | None:
        if self.returncode is None:
            try:
                pid, status = os.waitpid(self.pid, os.WNOHANG)
            except ChildProcessError:
                self.returncode = 255  # reaped elsewhere: the status is lost
                return self.returncode
            if pid:
                self.returncode = os.waitstatus_to_exitcode(status)
        return self.returncode

    def wait(self, timeout: float | None = None) -> int:
        end = None if timeout is None else time.monotonic() + timeout
        while self.poll() is None:
            if end is not None and time.monotonic() >= end:
                raise subprocess.TimeoutExpired(str(self.pid), timeout)
            time.sleep(0.005)
        return self.returncode

    def send_signal(self, sig: int) -> None:
        if self.poll() is None:
            os.kill(self.pid, sig)

    def kill(self) -> None:
        self.send_signal(signal.SIGKILL)


def _fork_child(module: str, argv: list[str], env: dict, log_path: Path, setup) -> _ForkedProcess:
    """Fork; the child becomes ``python -m module argv...`` without a new interpreter: its own
    session, stdout/stderr to ``log_path``, ``env`` as its environment, ``setup()`` (scheduling
    policy, parent-death signal), then ``module.main(argv)`` and ``os._exit`` with its code."""
    sys.stdout.flush()
    sys.stderr.flush()
    pid = os.fork()
    if pid:
        return _ForkedProcess(pid)
    code = 1
    try:  # pragma: no cover - runs in the child
        os.setsid()
        fd = os.open(str(log_path), os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        null = os.open(os.devnull, os.O_RDONLY)
        os.dup2(null, 0)
        os.dup2(fd, 1)
        os.dup2(fd, 2)
        os.closerange(3, 1 << 16)
        # fresh streams on the new descriptors (the parent's may be wrapped, e.g. by pytest)
        sys.stdin = open(0, closefd=False)  # noqa: SIM115
        sys.stdout = open(1, "w", buffering=1, closefd=False)  # noqa: SIM115
        sys.stderr = open(2, "w", buffering=1, closefd=False)  # noqa: SIM115
        signal.signal(signal.SIGINT, signal.default_int_handler)
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        os.environ.clear()
        os.environ.update(env)
        setup()
        sys.argv = list(argv)
        import importlib

        # the node's module by name: the name a spawned child runs with ``python -m``
        rc = importlib.import_module(module).main(list(argv))
        code = int(rc or 0)
    except SystemExit as exc:  # pragma: no cover
        code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    except BaseException:  # pragma: no cover - report like an interpreter would
        import traceback

        traceback.print_exc()
        code = 1
    finally:  # pragma: no cover
        try:
            sys.stdout.flush()
            sys.stderr.flush()
        finally:
            os._exit(code)


def _describe_exit(code: int) -> str:
    if code < 0:
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    if code > 128:
        try:
            return f"exit code {code} ({signal.Signals(code - 128).name})"
        except ValueError:
            pass
    return f"exit code {code}"


def _proc_stat(pid) -> list[str]:
    """The fields of ``/proc/<pid>/stat`` after the command name: ``[0]`` the state, ``[11]`` /
    ``[12]`` user / system CPU, ``[19]`` the start time (clock ticks). OSError without ``/proc``."""
    with open(f"/proc/{pid}/stat") as f:
        return f.read().rsplit(")", 1)[1].split()


@dataclass
class _Child:
    name: str
    role: str  # "node" | "recorder"
    proc: subprocess.Popen
    log_path: Path
    nodes: tuple[str, ...] = ()
    cpu_s: float = 0.0
    """Last seen user + system CPU time of the process (s), from /proc."""

    stopped_since: float | None = None
    """Monotonic time the process was first seen stopped (state T: SIGSTOP, SIGTSTP), None if running."""
    stopped_s: float = 0.0
    """Longest time the process was seen stopped (s)."""

    def sample_cpu(self) -> None:
        try:
            fields = _proc_stat(self.proc.pid)
            self.cpu_s = (int(fields[11]) + int(fields[12])) / _CLK_TCK
            state = fields[0]
        except (OSError, IndexError, ValueError):
            return
        now = time.monotonic()
        if state in ("T", "t"):
            if self.stopped_since is None:
                self.stopped_since = now
            self.stopped_s = max(self.stopped_s, now - self.stopped_since)
        else:
            self.stopped_since = None

    def is_stopped(self) -> bool:
        """The process is stopped now (state T in /proc)."""
        try:
            return _proc_stat(self.proc.pid)[0] in ("T", "t")
        except (OSError, IndexError):
            return False

    def tail(self, n: int = 6) -> str:
        try:
            lines = self.log_path.read_text(errors="replace").strip().splitlines()
        except OSError:
            return ""
        return "\n".join(lines[-n:])


@dataclass
class LaunchHandle:
    """A running (or finished) launch. Use :meth:`wait` and :meth:`stop`."""

    scenario: str
    config: object
    n_ticks: int
    run_dir: Path
    domain_id: int
    recording_path: str | None
    results_dir: Path
    single_process: bool
    rtf: float
    without: tuple[str, ...]
    keep_run_dir: bool
    human_period_ticks: int = 1
    layout: tuple = ()
    """Process groups: the node names of each node process."""
    t_command: float | None = None
    """Start of the launch command (``time.monotonic()`` scale): ``startup_s`` counts from here."""
    compiled_kernels: bool = False
    spawn: str = "exec"
    children: list[_Child] = field(default_factory=list)
    returncode: int | None = None
    error: str | None = None
    result: dict | None = None
    t_start: float = field(default_factory=time.monotonic)
    _stop_signal: int | None = None
    _next_cpu_sample: float = 0.0
    _finishing: bool = False
    _clock_done_at: float | None = None
    _stuck_after_end: list = field(default_factory=list)
    reindex_report: str | None = None
    """Report of the reindex run on the bag after a recorder failure (None: not needed)."""
    domain_lock: object | None = None
    """The launcher's lock of its ROS domain (:mod:`.domain_lock`), released when the run ends."""

    # ------------------------------------------------------------------------------------------
    def request_stop(self, signum: int = signal.SIGINT) -> None:
        """Ask :meth:`wait` to stop everything (safe to call from a signal handler)."""
        self._stop_signal = signum

    def poll(self) -> int | None:
        """Check the children once; returns the return code when the run is over, else None."""
        if self.returncode is not None:
            return self.returncode
        if self._stop_signal is not None:
            self._shutdown()
            self.error = f"stopped by {signal.Signals(self._stop_signal).name}"
            self.returncode = 128 + self._stop_signal
            return self.returncode
        nodes = [c for c in self.children if c.role == "node"]
        now = time.monotonic()
        sample = now >= self._next_cpu_sample
        if sample:
            self._next_cpu_sample = now + 0.2
        for c in self.children:
            code = c.proc.poll()
            if code is None:
                if sample:
                    c.sample_cpu()
                continue
            if c.role == "recorder" or code != 0:
                who = f"node '{c.name}'" if c.role == "node" else f"recorder '{c.name}'"
                if c.nodes and len(c.nodes) > 1:
                    who = f"process '{c.name}' (nodes {', '.join(c.nodes)})"
                detail = c.tail(1)
                self.error = f"{who} exited unexpectedly ({_describe_exit(code)})" + (
                    f": {detail}" if detail else "")
                if c.role == "recorder" and code == EXIT_WRITE_FAILED:
                    said = [ln for ln in c.tail(20).splitlines() if ln.startswith("recorder: bag ")]
                    if said:  # one line naming the disk and the bag
                        self.error = said[-1].removeprefix("recorder: ")
                stalled = self._stopped_children(exclude=c)
                if stalled and c.role == "node":
                    self.error += f" -- {stalled}"
                self._shutdown()
                self.returncode = EXIT_NODE_FAILED
                return self.returncode
        clock = [c for c in nodes if "sim_clock" in (c.nodes or (c.name,))]  # alone or in a group
        if clock and clock[0].proc.poll() == 0:
            if self._clock_done_at is None:
                self._clock_done_at = now
            elif now - self._clock_done_at > EXIT_GRACE_S:
                stuck = [c for c in nodes if c.proc.poll() is None]
                for c in stuck:
                    print(f"launch: warning: node '{c.name}' had not exited {EXIT_GRACE_S:g} s after the end "
                          "of the run; stopping it", file=sys.stderr, flush=True)
                    _signal(c.proc, signal.SIGTERM)
                _wait_all([c.proc for c in stuck], 2.0)
                for c in stuck:
                    if c.proc.poll() is None:
                        c.proc.kill()
                _wait_all([c.proc for c in stuck], 2.0)
                self._stuck_after_end = [c.name for c in stuck]
        if all(c.proc.poll() == 0 for c in nodes) or (
                self._stuck_after_end and all(c.proc.poll() is not None for c in nodes)):
            time.sleep(DRAIN_S)
            rec_ok = self._stop_recorder()
            self.returncode = 0 if rec_ok else EXIT_NODE_FAILED
            self._finish()
            return self.returncode
        return None

    def wait(self, timeout: float | None = None) -> int | None:
        """Block until the run ends (or ``timeout`` wall seconds pass: returns None then)."""
        t_end = None if timeout is None else time.monotonic() + timeout
        while True:
            rc = self.poll()
            if rc is not None:
                return rc
            if t_end is not None and time.monotonic() >= t_end:
                return None
            time.sleep(0.02)

    def stop(self) -> int:
        """Stop everything now (nodes first, then the recorder); returns the return code."""
        if self.returncode is None:
            self.request_stop(signal.SIGINT)
            self.poll()
        return self.returncode

    # ------------------------------------------------------------------------------------------
    def _shutdown(self) -> None:
        nodes = [c for c in self.children if c.role == "node" and c.proc.poll() is None]
        for c in nodes:
            _signal(c.proc, signal.SIGCONT)  # a stopped process handles SIGINT only once resumed
            _signal(c.proc, signal.SIGINT)
        _wait_all([c.proc for c in nodes], STOP_GRACE_S)
        self._stop_recorder()
        self._finish(failed=True)

    def _stopped_children(self, exclude=None) -> str:
        """'<name> was stopped (SIGSTOP) for N s' for children seen stopped during the run: a stopped
        process starves the lockstep, so the ones that time out are not the cause."""
        parts = [f"{c.name} was stopped (SIGSTOP) for {c.stopped_s:.0f} s"
                 for c in self.children if c is not exclude and c.stopped_s >= 0.5]
        if not parts:
            return ""
        return "; ".join(parts) + ": the participants waiting on it timed out"

    def _stop_recorder(self) -> bool:
        ok = True
        for c in self.children:
            if c.role != "recorder":
                continue
            if c.proc.poll() is None:
                if c.is_stopped():
                    # a stopped recorder is resumed first, so it drains and closes its bag
                    print(f"launch: recorder '{c.name}' is stopped (SIGSTOP); resuming it to close the bag",
                          file=sys.stderr, flush=True)
                _signal(c.proc, signal.SIGCONT)
                _signal(c.proc, signal.SIGINT)
                _wait_all([c.proc], RECORDER_GRACE_S)
            code = c.proc.poll()
            if code not in (0, 128 + signal.SIGINT, -signal.SIGINT) and self.error is None:
                self.error = f"recorder '{c.name}' failed ({_describe_exit(code)}): {c.tail(1)}"
                ok = False
        if self.reindex_report is None:
            self.reindex_report = recover_recording(self.recording_path)
        return ok

    def _finish(self, failed: bool = False) -> None:
        if self._finishing:
            return
        self._finishing = True
        if self.domain_lock is not None:  # the children are gone: the domain is free again
            self.domain_lock.release()
        wall = time.monotonic() - self.t_start
        self.result = collect(self, wall)
        if not failed and self.result.get("recording_complete") is False and self.error is None:
            short = self.result.get("recording_short") or [self.result.get("recording_error", "")]
            self.error = (f"recording incomplete ({len(short)} topics short): {'; '.join(short[:3])}"
                          f"{' ...' if len(short) > 3 else ''}")
            if self.returncode == 0:
                self.returncode = EXIT_NODE_FAILED
        if self.error is None and not failed and not self.keep_run_dir:
            shutil.rmtree(self.run_dir, ignore_errors=True)



def _signal(proc: subprocess.Popen, sig: int) -> None:
    try:
        proc.send_signal(sig)
    except (ProcessLookupError, OSError):
        pass


def _wait_all(procs, grace: float) -> None:
    t_end = time.monotonic() + grace
    for p in procs:
        try:
            p.wait(timeout=max(0.0, t_end - time.monotonic()))
        except subprocess.TimeoutExpired:
            pass
    for p in procs:
        if p.poll() is None:
            p.kill()
            try:
                p.wait(timeout=1.0)
            except subprocess.TimeoutExpired:
                pass




PROFILE_VARS = ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")
"""Environment variables naming a Fast DDS XML profile file (Fast DDS 2.x reads the first, 3.x the second)."""


def loopback_profile() -> Path | None:
    """``config/dds/fastdds_loopback.xml``: UDP limited to 127.0.0.1, shared memory on."""
    from dct_mount_sim.params import config_dir

    try:
        p = config_dir() / "dds" / "fastdds_loopback.xml"
    except ValueError:  # ConfigError: no config folder
        return None
    return p if p.is_file() else None


def apply_loopback_profile(env: dict) -> bool:
    """Keep the node set's DDS traffic on the loopback interface (default discovery).

    With Fast DDS (the default RMW) and no profile file of the user's, the loopback profile is
    set and ``ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT`` lets it decide the transports
    (``LOCALHOST`` keeps initial-peer sockets on every interface, measured with
    ``test/ros/test_network_exposure.py``). Otherwise (another RMW, a profile file already set)
    ``LOCALHOST`` stays. Returns True when the profile was applied.
    """
    rmw = env.get("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp") or "rmw_fastrtps_cpp"
    profile = loopback_profile()
    if rmw != "rmw_fastrtps_cpp" or profile is None or any(env.get(v) for v in PROFILE_VARS):
        return False
    for v in PROFILE_VARS:
        env[v] = str(profile)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "SYSTEM_DEFAULT"
    return True


def process_start_monotonic() -> float:
    """When this process started, on the ``time.monotonic()`` scale (Linux ``/proc``; elsewhere
    the time of the first call). The start of the launch command for ``startup_s``."""
    global _PROCESS_START
    if _PROCESS_START is None:
        try:
            start_ticks = int(_proc_stat("self")[19])
            boot_now = time.clock_gettime(time.CLOCK_BOOTTIME)
            _PROCESS_START = time.monotonic() - (boot_now - start_ticks / _CLK_TCK)
        except (OSError, IndexError, ValueError, AttributeError):
            _PROCESS_START = time.monotonic()
    return _PROCESS_START


_PROCESS_START: float | None = None



def child_env(domain: int, discovery: str) -> dict:
    """The environment of every child: the launcher's, with ``ROS_DOMAIN_ID``, the discovery
    range (``localhost``: the loopback profile, :func:`apply_loopback_profile`) and unbuffered
    output."""
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST" if discovery == "localhost" else "SUBNET"
    env.pop("ROS_LOCALHOST_ONLY", None)
    if discovery == "localhost":
        apply_loopback_profile(env)
    env["PYTHONUNBUFFERED"] = "1"
    return env


def start_children(handle: LaunchHandle, params: Path, env: dict, *, forking: bool, sched: str,
                   python: str | None, record: bool, record_pace: bool, comfort: bool) -> None:
    """Start the recorder (``record``), the comfort node (``comfort``) and one process per node
    group of ``handle.layout``, all with ``--ros-args --params-file params``; each child is
    appended to ``handle.children`` as it starts. A child that cannot be started stops the ones
    started before it and raises :class:`LaunchError`."""
    logs = handle.run_dir / "logs"
    logs.mkdir(exist_ok=True)
    ros_args = ["--ros-args", "--params-file", str(params)]
    py = python or sys.executable
    batch = _child_setup_batch if sched == "batch" else _pdeathsig

    def spawn(name, role, module, extra=(), nodes=(), setup=batch):
        log = logs / f"{name}.log"
        if forking:
            proc = _fork_child(module, [module, *extra, *ros_args], env, log, setup)
            handle.children.append(_Child(name, role, proc, log, tuple(nodes)))
            return
        f = open(log, "wb")  # noqa: SIM115 - handed to the child
        try:
            proc = subprocess.Popen([py, "-m", module, *extra, *ros_args], stdout=f, stderr=subprocess.STDOUT,
                                    stdin=subprocess.DEVNULL, env=env, start_new_session=True,
                                    preexec_fn=setup, cwd=os.getcwd())
        finally:
            f.close()
        handle.children.append(_Child(name, role, proc, log, tuple(nodes)))

    groups = handle.layout
    try:
        if record:
            spawn(RECORDER_NODE, "recorder", RECORDER_DRIVER if record_pace else RECORDER_MODULE)
        if comfort:
            spawn(COMFORT_NODE, "node", COMFORT_MODULE)
        for g in groups:
            # paced to wall time, the clock's process keeps the normal policy: its deadline wake-up
            # preempts a running SCHED_BATCH thread instead of waiting for its slice to end
            setup = _pdeathsig if handle.rtf > 0 and "sim_clock" in g else batch
            if len(g) == 1:
                spawn(g[0], "node", NODE_MODULES[g[0]], setup=setup)
            else:
                name = "single_process" if len(groups) == 1 else "+".join(g)
                spawn(name, "node", SINGLE_PROCESS_MODULE, ["--units", ",".join(g)], g, setup=setup)
    except OSError as exc:
        handle.request_stop()
        handle.poll()
        raise LaunchError(f"start: cannot start a node process: {exc}") from None
