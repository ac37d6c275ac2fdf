"""dct_mount_sim.live.foxglove_bridge: a WebSocket client sees the channels and messages of a running node set."""

from __future__ import annotations

import asyncio
import json
import struct
import subprocess
import sys

import pytest
from userlib import ROOT, ros_env, stop

pytestmark = [pytest.mark.ros, pytest.mark.e2e]

TESTING = "dct_mount_sim.testing.units"  # physics-free units: same topics, fast start


def _start_bridge(domain: int, *args: str) -> tuple[subprocess.Popen, int]:
    proc = subprocess.Popen([sys.executable, "-m", "dct_mount_sim.live.foxglove_bridge", "--port", "0", *args],
                            env=ros_env(domain), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            cwd=str(ROOT))
    line = proc.stdout.readline()
    if "listening on ws://" not in line:
        out = line + stop(proc)
        pytest.fail(f"bridge did not start: {out}")
    port = int(line.split("listening on ws://", 1)[1].split()[0].rsplit(":", 1)[1])
    return proc, port


async def _client(port: int, launch, want=("/vehicle/jerk", "/mount/left/wrench", "/clock"), timeout=120.0):
    import websockets

    async with websockets.connect(f"ws://127.0.0.1:{port}", subprotocols=["foxglove.sdk.v1"],
                                  max_size=None) as ws:
        info = json.loads(await asyncio.wait_for(ws.recv(), 10))
        assert info["op"] == "serverInfo" and "time" in info["capabilities"]
        channels, got, times = {}, {}, []
        loop = asyncio.get_running_loop()
        t_end = loop.time() + timeout
        # until every wanted topic and a server time arrived: the bridge sends the time of a
        # /clock before its data, but not necessarily on the same queue, so the data of the first
        # /clock seen may come before its time message
        while loop.time() < t_end and not (all(t in got for t in want) and times):
            try:
                m = await asyncio.wait_for(ws.recv(), 1.0)
            except TimeoutError:
                continue
            if isinstance(m, str):
                d = json.loads(m)
                if d["op"] == "advertise":
                    channels.update({c["id"]: c for c in d["channels"]})
                    await ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                        {"id": c["id"], "channelId": c["id"]} for c in d["channels"]]}))
                    launch()  # the node set starts once we listen
            elif m[0] == 1:  # message data: opcode, subscription id u32, log time u64, payload
                sub, log_time = struct.unpack_from("<IQ", m, 1)
                topic = channels[sub]["topic"]
                got.setdefault(topic, m[13:])
            elif m[0] == 2:  # time
                times.append(struct.unpack_from("<Q", m, 1)[0])
        return channels, got, times


def test_bridge_streams_a_running_node_set(user_domain):
    from rclpy.serialization import deserialize_message

    from dct_mount_sim.launch import start
    from dct_mount_sim.ros.topics import message_class, recorded_topics

    bridge, port = _start_bridge(user_domain, "--max-rate", "50")
    handle = []

    def launch():
        if not handle:
            handle.append(start("dummy", backend=TESTING, overrides=["scenario.duration_s=3.0"], record=False,
                                domain_id=user_domain, rtf=0.5, timeout_s=30.0))

    try:
        channels, got, times = asyncio.run(_client(port, launch))
        rc = handle[0].wait(timeout=120) if handle else None
    finally:
        for h in handle:
            if h.returncode is None:
                h.stop()
        out = stop(bridge)
    assert rc == 0, handle[0].error if handle else "never launched"
    # every recorded topic is advertised with its ROS 2 schema and CDR encoding
    by_topic = {c["topic"]: c for c in channels.values()}
    assert set(by_topic) == set(recorded_topics())
    for topic, type_name in recorded_topics().items():
        c = by_topic[topic]
        assert (c["encoding"], c["schemaEncoding"], c["schemaName"]) == ("cdr", "ros2msg", type_name)
    assert "MSG: geometry_msgs/Vector3" in by_topic["/vehicle/jerk"]["schema"]
    # messages arrive and are the CDR of the advertised type
    for topic in ("/vehicle/jerk", "/mount/left/wrench", "/clock"):
        assert topic in got, f"no message on {topic}; got {sorted(got)}\n{out}"
        deserialize_message(got[topic], message_class(recorded_topics()[topic]))
    assert times, "no server time (from /clock)"
    assert "forwarded" in out
