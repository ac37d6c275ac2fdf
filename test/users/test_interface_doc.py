"""The interface description comes from the code: named port fields, `dct-mount-sim interface`,
and the generated tables of docs/interfaces.md."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from dct_mount_sim.cosim.ports import JOINT_NAMES
from dct_mount_sim.cosim.units import build_units
from dct_mount_sim.params import load_config
from dct_mount_sim.ros import interface as I
from dct_mount_sim.ros import topics as T

ROOT = Path(__file__).resolve().parents[2]
DOC = ROOT / "docs" / "interfaces.md"


def test_docs_interfaces_tables_match_the_code():
    text = DOC.read_text()
    blocks = I.generated_blocks(text)
    tables = I.render_markdown(I.describe())
    assert set(blocks) == set(tables), "docs/interfaces.md lacks or has extra generated blocks"
    for name, table in tables.items():
        assert blocks[name] == table, (f"docs/interfaces.md table '{name}' differs from the code: run "
                                       "`dct-mount-sim interface --write docs/interfaces.md`")


def test_write_regenerates_a_stale_table(tmp_path):
    doc = tmp_path / "i.md"
    doc.write_text("x\n<!-- generated: ports -->\n| stale |\n<!-- end generated: ports -->\ny\n")
    r = subprocess.run([sys.executable, "-m", "dct_mount_sim.cli", "interface", "--write", str(doc)],
                       capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    new = doc.read_text()
    assert "| stale |" not in new and "`reaction_waveform` | 4W | `/cosim/driveline/outputs` | position[4:88]" in new
    assert new.startswith("x\n") and new.endswith("y\n")


def test_bundle_sizes_and_offsets_are_those_of_the_running_units():
    cfg = load_config("start")
    units = build_units(cfg)
    desc = I.describe()
    for b in desc["bundles"]:
        unit = units[b["unit"]]
        ot = next(o for o in T.output_topics(b["unit"], unit.outputs) if o.topic == b["topic"])
        out = unit.initial_outputs(unit.initial_state())
        vec = np.concatenate([out[p] for p, _o, _s in ot.ports])
        assert b["size"] == vec.size
        covered = np.zeros(vec.size, int)
        for p in b["ports"]:
            for f in p["fields"]:
                covered[f["offset"]:f["offset"] + f["size"]] += 1
                np.testing.assert_array_equal(vec[f["offset"]:f["offset"] + f["size"]],
                                              np.atleast_1d(unit_spec(unit, p["port"]).get(out[p["port"]], f["name"])))
        assert (covered == 1).all(), f"{b['topic']}: fields do not tile the vector once"
    sizes = {b["topic"]: b["size"] for b in desc["bundles"]}
    assert sizes["/cosim/driveline/outputs"] == 4 + 4 * 21 + 46 + 12 + 3
    assert sizes["/cosim/mount_vehicle/outputs"] == 7 + 7 + 10 + 7 + 13


def unit_spec(unit, port):
    return next(s for s in unit.outputs if s.name == port)


def test_named_fields_mean_what_they_say():
    """Physical cross-checks between ports, by name only."""
    cfg = load_config("start")
    units = build_units(cfg)
    dl = units["driveline"]
    out = dl.initial_outputs(dl.initial_state())
    cs, js, crank = (unit_spec(dl, p) for p in ("clutch_states", "joint_states", "crank_state"))
    speed = js.get(out["joint_states"], "speed")
    assert cs.get(out["clutch_states"], "drum_speed") == speed[JOINT_NAMES.index("clutch_drum")]
    assert crank.get(out["crank_state"], "speed") == speed[JOINT_NAMES.index("crank")]
    assert cs.get(out["clutch_states"], "clutch1_slip") == pytest.approx(
        speed[JOINT_NAMES.index("clutch_drum")] - speed[JOINT_NAMES.index("clutch1_disc")])
    with pytest.raises(KeyError, match="no field 'nope'"):
        cs.slice("nope")


def test_qos_text_agrees_with_the_profiles():
    pytest.importorskip("rclpy")
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

    def text(q):
        rel = "reliable" if q.reliability == ReliabilityPolicy.RELIABLE else "best effort"
        dur = "transient local" if q.durability == DurabilityPolicy.TRANSIENT_LOCAL else "volatile"
        return f"{rel}, {dur}, keep last {q.depth}"

    assert I.QOS_TEXT == {"port": text(T.port_qos()), "human": text(T.human_qos()), "clock": text(T.clock_pub_qos()),
                          "status": text(T.status_qos()), "progress": text(T.progress_qos()),
                          "feed": text(T.feed_qos())}


def test_interface_cli_json_and_bad_scenario():
    r = subprocess.run([sys.executable, "-m", "dct_mount_sim.cli", "interface", "--json"], capture_output=True,
                       text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    cmd = next(t for t in d["topics"] if t["topic"] == "/dct/clutch_command")
    assert cmd["publishers"] == ["shift_controller"] and "driveline" in cmd["subscribers"]
    b = next(b for b in d["bundles"] if b["topic"] == "/cosim/mount_vehicle/outputs")
    vs = next(p for p in b["ports"] if p["port"] == "vehicle_state")
    jerk = next(f for f in vs["fields"] if f["name"] == "jerk")
    assert (jerk["offset"], jerk["unit"]) == (7 + 4, "m/s^3")
    r = subprocess.run([sys.executable, "-m", "dct_mount_sim.cli", "interface", "--scenario", "nope"],
                       capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 2 and "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1
