"""The node set's sockets: loopback only with the default discovery, opened with --discovery subnet."""

from __future__ import annotations

import glob
import os
import socket
import struct

import pytest
from ros_helpers import TESTING, wait_for_clock

from dct_mount_sim.launch import start
from dct_mount_sim.launch.launcher import PROFILE_VARS, apply_loopback_profile

pytestmark = [pytest.mark.ros, pytest.mark.e2e]
MULTICAST_GROUP = "239.255.0.1"  # the DDS discovery group; its socket receives only where it is joined


def _addr(hex_addr: str) -> str:
    ip, _port = hex_addr.split(":")
    if len(ip) == 8:
        return socket.inet_ntoa(struct.pack("<I", int(ip, 16)))
    raw = bytes.fromhex(ip)
    return socket.inet_ntop(socket.AF_INET6, b"".join(raw[i:i + 4][::-1] for i in range(0, 16, 4)))


def sockets_of(pid: int) -> list[tuple[str, str]]:
    """(protocol, local address) of every UDP/TCP socket the process holds (/proc/PID/fd + /proc/PID/net)."""
    inodes = set()
    for fd in glob.glob(f"/proc/{pid}/fd/*"):
        try:
            link = os.readlink(fd)
        except OSError:
            continue
        if link.startswith("socket:["):
            inodes.add(link[8:-1])
    out = []
    for proto in ("udp", "udp6", "tcp", "tcp6"):
        try:
            lines = open(f"/proc/{pid}/net/{proto}").read().splitlines()[1:]  # noqa: SIM115
        except OSError:
            continue
        for line in lines:
            f = line.split()
            if f[9] in inodes:
                out.append((proto, _addr(f[1])))
    return out


def _run_sockets(domain_id, discovery):
    h = start("dummy", backend=TESTING, overrides=["scenario.duration_s=600"], record=False,
              domain_id=domain_id, rtf=1.0, timeout_s=30.0, discovery=discovery)
    try:
        # an outside node (no profile) sees the clock
        assert wait_for_clock(domain_id, 0.2, handle=h), f"the run did not start: {h.error}"
        return {"+".join(c.nodes or (c.name,)): sockets_of(c.proc.pid) for c in h.children}
    finally:
        h.stop()


def test_default_discovery_binds_loopback_only(domain_id, monkeypatch):
    for v in PROFILE_VARS:
        monkeypatch.delenv(v, raising=False)
    monkeypatch.delenv("RMW_IMPLEMENTATION", raising=False)
    per_process = _run_sockets(domain_id, "localhost")
    held = {node for name in per_process for node in name.split("+")}  # keys: a process's nodes joined by '+'
    assert held >= {"engine", "driveline", "mount_vehicle", "shift_controller", "driver", "sim_clock"}
    for name, socks in per_process.items():
        assert socks, f"{name}: no socket found"
        bad = [s for s in socks if not (s[1].startswith("127.") or s[1] in ("::1", MULTICAST_GROUP))]
        assert not bad, f"{name}: sockets outside loopback: {bad}"


def test_subnet_discovery_opens_other_interfaces(domain_id, monkeypatch):
    for v in PROFILE_VARS:
        monkeypatch.delenv(v, raising=False)
    per_node = _run_sockets(domain_id, "subnet")
    assert any(not s[1].startswith("127.") and s[1] != MULTICAST_GROUP
               for socks in per_node.values() for s in socks)


def test_profile_choice(monkeypatch):
    env = {}
    assert apply_loopback_profile(env) and env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SYSTEM_DEFAULT"
    assert all(env[v].endswith("config/dds/fastdds_loopback.xml") for v in PROFILE_VARS)
    env = {"FASTRTPS_DEFAULT_PROFILES_FILE": "/mine.xml", "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    assert not apply_loopback_profile(env) and env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    env = {"RMW_IMPLEMENTATION": "rmw_cyclonedds_cpp", "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    assert not apply_loopback_profile(env) and "FASTRTPS_DEFAULT_PROFILES_FILE" not in env
