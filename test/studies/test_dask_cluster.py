"""Studies on a real Dask cluster: ``dask scheduler`` and two ``dask worker`` processes on localhost.

Checks that ``--dask tcp://...`` gives the local results bit for bit, that a worker killed in the
middle of a sweep loses no case, that an unreachable scheduler is a one-line error (exit 2), and
that a case carries its configuration (it runs after its YAML files are gone).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from dct_mount_sim.testing.cli import SHORT, run_cli

pytest.importorskip("dask.distributed", reason="dask[distributed] not installed")
pytestmark = pytest.mark.e2e

BIN = Path(sys.executable).parent
CLI = str(BIN / "dct-mount-sim")


def _env():
    env = dict(os.environ)
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
        env[var] = "1"
    return env


def _wait_file(path: Path, proc, timeout_s: float) -> None:
    t_end = time.monotonic() + timeout_s
    while not path.is_file() or path.stat().st_size == 0:
        if proc.poll() is not None:
            raise RuntimeError(f"dask scheduler exited ({proc.returncode})")
        if time.monotonic() > t_end:
            raise TimeoutError(f"no scheduler file {path}")
        time.sleep(0.1)


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    """(address, [worker Popen]): a scheduler on a free port and two single-threaded workers."""
    from dask.distributed import Client

    d = tmp_path_factory.mktemp("dask")
    sfile = d / "scheduler.json"
    logs = []
    procs = []

    def start(args, name):
        log = open(d / f"{name}.log", "w")  # noqa: SIM115 - closed at teardown
        logs.append(log)
        p = subprocess.Popen([str(BIN / "dask"), *args], stdout=log, stderr=subprocess.STDOUT, env=_env(), cwd=d)
        procs.append(p)
        return p

    try:
        sched = start(["scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                       "--scheduler-file", str(sfile)], "scheduler")
        _wait_file(sfile, sched, 60)
        address = json.loads(sfile.read_text())["address"]
        workers = [start(["worker", address, "--nthreads", "1", "--no-nanny", "--no-dashboard",
                          "--host", "127.0.0.1", "--name", f"w{i}"], f"worker{i}") for i in range(2)]
        with Client(address, timeout="30s") as client:
            client.wait_for_workers(2, timeout=90)
        yield address, workers
    finally:
        for p in reversed(procs):
            if p.poll() is None:
                p.send_signal(signal.SIGTERM)
        for p in reversed(procs):
            try:
                p.wait(timeout=15)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        for log in logs:
            log.close()


GRID = ["--vary", "mount.stiffness_scale=1/3,1,3", "--vary", "mount.damping_scale=-1,1"]


def test_cluster_sweep_bit_identical_to_local(cluster, tmp_path, capsys):
    address, _ = cluster
    a, b = tmp_path / "local.json", tmp_path / "dask.json"
    rc, _, err = run_cli(["sweep", "start", *GRID, "--set", SHORT, "--jobs", "1", "--json", str(a), "--quiet"], capsys)
    assert rc == 0, err
    rc, out, err = run_cli(["sweep", "start", *GRID, "--set", SHORT, "--dask", address, "--json", str(b)], capsys)
    assert rc == 0, err
    assert "6/6 cases" in err  # the progress bar, fed by the cluster's futures
    local, dask = json.loads(a.read_text())["cases"], json.loads(b.read_text())["cases"]
    assert [c["set"] for c in local] == [c["set"] for c in dask]
    for x, y in zip(local, dask, strict=True):
        # failing cases (negative damping) keep their error; the others agree bit for bit
        assert ("error" in x) == ("error" in y) == (x["set"]["mount.damping_scale"] < 0)
        assert x.get("error") == y.get("error")
        assert x.get("metrics") == y.get("metrics") and x.get("modes_hz") == y.get("modes_hz")
    assert sum("metrics" in c for c in dask) == 3


def test_killed_worker_loses_no_case(cluster, tmp_path):
    address, workers = cluster
    js = tmp_path / "kill.json"
    n = 10
    values = ",".join(f"{0.5 + 0.1 * i:.1f}" for i in range(n))
    proc = subprocess.Popen([CLI, "sweep", "start", "--vary", f"mount.stiffness_scale={values}", "--set",
                             "scenario.duration_s=1.6", "--dask", address, "--json", str(js)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=_env())
    # kill one worker as soon as the first case has come back (the others are queued or running)
    line = proc.stderr.readline()
    while line and "cases" not in line:
        line = proc.stderr.readline()
    assert "1/10 cases" in line, line
    workers[0].kill()
    workers[0].wait()
    out, err = proc.communicate(timeout=240)
    assert proc.returncode == 0, err
    cases = json.loads(js.read_text())["cases"]
    assert [c["set"]["mount.stiffness_scale"] for c in cases] == pytest.approx([0.5 + 0.1 * i for i in range(n)])
    assert all("metrics" in c for c in cases), [c.get("error") for c in cases]
    assert "10/10 cases" in err


def test_unreachable_scheduler_is_one_line_exit_2():
    import socket

    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    res = subprocess.run([CLI, "sweep", "start", "--vary", "mount.stiffness_scale=1,3", "--dask",
                          f"tcp://127.0.0.1:{port}"], capture_output=True, text=True, timeout=120, env=_env())
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"dct-mount-sim: error: --dask tcp://127.0.0.1:{port}: "), res.stderr
    assert res.stdout == ""


def test_scheduler_connection_is_bounded_by_the_connect_timeout(monkeypatch):
    """The bound on an unreachable scheduler is the client's connect timeout (at most 10 s), not
    dask's default (30 s): checked on the arguments, since wall times on a shared machine are not."""
    import dask.distributed

    from dct_mount_sim.errors import InputError
    from dct_mount_sim.studies import runner

    seen = {}

    def refusing_client(address, timeout=None, **kw):
        seen.update(address=address, timeout=timeout)
        raise OSError(f"Timed out trying to connect to {address} after {timeout}")

    monkeypatch.setattr(dask.distributed, "Client", refusing_client)
    with pytest.raises(InputError, match=r"^--dask tcp://127.0.0.1:9: cannot reach the scheduler"):
        with runner.open_dask("tcp://127.0.0.1:9"):
            pass
    assert seen["address"] == "tcp://127.0.0.1:9"
    assert seen["timeout"] == f"{runner.DASK_CONNECT_TIMEOUT_S}s" and runner.DASK_CONNECT_TIMEOUT_S <= 10


@pytest.mark.parametrize("addr, msg", [("localhost:8786", "expected a scheduler address"),
                                       ("local:0", "expected local:N"),
                                       ("tcp://host", "expected a scheduler address")])
def test_bad_dask_address(addr, msg, capsys):
    rc, out, err = run_cli(["sweep", "start", "--vary", "mount.stiffness_scale=1,3", "--dask", addr], capsys)
    assert rc == 2 and msg in err and len(err.strip().splitlines()) == 1


def test_dask_with_jobs_is_bad_input(capsys):
    rc, _, err = run_cli(["sweep", "start", "--vary", "mount.stiffness_scale=1,3", "--dask", "local:2",
                          "--jobs", "2"], capsys)
    assert rc == 2 and "not with --jobs" in err


def test_case_carries_its_configuration(tmp_path):
    """An embedded case runs after its scenario and vehicle files are deleted, with the same result."""
    from dct_mount_sim.params.loader import config_dir
    from dct_mount_sim.studies.runner import CaseSpec, embed_config, run_case

    scen, veh = tmp_path / "mine.yaml", tmp_path / "veh.yaml"
    scen.write_text((config_dir() / "scenarios" / "start.yaml").read_text().replace("name: start\n", ""))
    veh.write_text((config_dir() / "vehicle.yaml").read_text())
    spec = CaseSpec(str(scen), (SHORT, "mount.stiffness_scale=2.0"), False, str(veh), {"k": 1})
    direct = run_case(spec)
    portable = embed_config(spec)
    scen.unlink()
    veh.unlink()
    assert "error" in run_case(spec)  # the plain spec needs the files
    moved = run_case(portable)
    assert "error" not in moved, moved.get("error")
    assert moved["metrics"] == direct["metrics"] and moved["modes_hz"] == direct["modes_hz"]
    assert portable.scenario == "mine"  # the scenario keeps its name (the file stem)


def _json_of(argv, path, capsys):
    rc, _, err = run_cli([*argv, "--json", str(path), "--quiet"], capsys)
    assert rc == 0, err
    return json.loads(path.read_text())


def _strip_times(doc):
    if isinstance(doc, dict):
        return {k: _strip_times(v) for k, v in doc.items() if not k.endswith("wall_time_s")}
    if isinstance(doc, list):
        return [_strip_times(v) for v in doc]
    return doc


@pytest.mark.parametrize("argv", [
    ["tolerance", "start", "--spread", "mount.stiffness_scale=±15", "--spread", "mount.damping_scale=±15",
     "--samples", "20", "--set", SHORT],
    ["sensitivity", "start", "--vary", "mount.stiffness_scale=0.8:1.2", "--vary", "mount.damping_scale=0.8:1.2",
     "--method", "morris", "--samples", "4", "--set", SHORT],
    ["optimize", "start", "--vary", "mount.damping_scale=0.5:2", "--maxiter", "1", "--popsize", "5",
     "--constraint", "none", "--set", SHORT],
], ids=["tolerance", "sensitivity", "optimize"])
def test_studies_on_the_cluster_equal_local(cluster, argv, tmp_path, capsys):
    address, _ = cluster
    local = _json_of([*argv, "--jobs", "1"], tmp_path / "l.json", capsys)
    remote = _json_of([*argv, "--dask", address], tmp_path / "d.json", capsys)
    assert _strip_times(local) == _strip_times(remote)


def test_local_cluster_option(tmp_path, capsys):
    doc = _json_of(["sweep", "start", "--vary", "mount.stiffness_scale=1,2", "--set", SHORT, "--dask", "local:1"],
                   tmp_path / "s.json", capsys)
    assert [c["set"]["mount.stiffness_scale"] for c in doc["cases"]] == [1.0, 2.0]
    assert all("metrics" in c for c in doc["cases"])
