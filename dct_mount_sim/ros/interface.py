"""The node set's ROS interface, described from the code: ``dct-mount-sim interface [--json]``.

Everything comes from the unit declarations (:mod:`dct_mount_sim.cosim.units`, fields in
:mod:`dct_mount_sim.cosim.ports`) and the topic table (:mod:`dct_mount_sim.ros.topics`):
nodes, topics with type, QoS, publishers and subscribers, and each lockstep topic's fields
with offsets and units. :func:`render_markdown` gives the tables that ``docs/interfaces.md``
holds between ``<!-- generated: NAME -->`` / ``<!-- end generated: NAME -->`` markers;
``dct-mount-sim interface --write docs/interfaces.md`` regenerates them and
``test/users/test_interface_doc.py`` fails when they differ. Imports no rclpy.
"""

from __future__ import annotations

import argparse
import json
import re
import sys

from . import backend as B
from . import topics as T
from .nodes import NODE_MODULES

QOS_TEXT = {
    "port": f"reliable, transient local, keep last {T.PORT_QOS_DEPTH}",
    "human": f"reliable, volatile, keep last {T.HUMAN_QOS_DEPTH}",
    "clock": "reliable, volatile, keep last 10",
    "status": "reliable, volatile, keep last 10",
    "progress": "reliable, transient local, keep last 100",
    "feed": f"reliable, volatile, keep last {T.FEED_QOS_DEPTH}",
}
"""QoS of each topic kind, as the profile functions of :mod:`dct_mount_sim.ros.topics` build it
(``test/users/test_interface_doc.py`` checks the two agree)."""


def describe(scenario: str = "start") -> dict:
    """The whole interface as a JSON-able dict (sizes for the scenario's ``cosim.waveform_samples``)."""
    config, units = B.load(B.get_backend(B.DEFAULT_BACKEND), scenario)
    w = int(config.cosim.waveform_samples)
    readers: dict[str, list[str]] = {}
    for uname, u in units.items():
        for s in u.inputs:
            readers.setdefault(s.name, []).append(uname)
    recorded = T.recorded_topics()
    topics: list[dict] = []
    bundles: list[dict] = []
    for uname, u in units.items():
        for ot in T.output_topics(uname, u.outputs):
            subs = sorted({r for p, _o, _s in ot.ports for r in readers.get(p, [])})
            if ot.topic in recorded:
                subs.append("recorder")
            topics.append({"topic": ot.topic, "type": T.JOINT_STATE, "kind": "command" if ot.names else "port",
                           "qos": QOS_TEXT["port"], "publishers": [uname], "subscribers": subs})
            ports = []
            for spec, (pname, off, size) in zip(ot.specs, ot.ports, strict=True):
                lay_w1 = _sizes_w(spec, w + 1)
                fields = []
                for f, (fo, fs, unit) in spec.layout().items():
                    desc = next(x.description for x in spec.field_list() if x.name == f)
                    fields.append({"name": f, "offset": off + fo, "size": fs, "unit": unit,
                                   "per_waveform_sample": lay_w1[f] != fs, "description": desc})
                ports.append({"port": pname, "offset": off, "size": size,
                              "size_symbol": _symbol(size, sum(lay_w1.values()), w),
                              "read_by": sorted(readers.get(pname, [])), "fields": fields})
            bundles.append({"topic": ot.topic, "unit": uname, "array": ot.field, "names": list(ot.names),
                            "size": ot.size, "ports": ports})
    for h in T.HUMAN_TOPICS:  # the recorder takes them from the feed (below)
        topics.append({"topic": h.topic, "type": h.type_name, "kind": "human", "qos": QOS_TEXT["human"],
                       "publishers": [h.unit], "subscribers": [], "content": h.description,
                       "frame": h.frame})
    topics.append({"topic": T.FEED_TOPIC, "type": T.UINT8_MULTI_ARRAY, "kind": "feed", "qos": QOS_TEXT["feed"],
                   "publishers": sorted({h.unit for h in T.HUMAN_TOPICS} | {u for u, _p in T.COMMAND_PORTS},
                                        key=list(units).index),
                   "subscribers": ["recorder"]})
    participants = list(units)
    topics.append({"topic": T.CLOCK_TOPIC, "type": T.CLOCK, "kind": "clock", "qos": QOS_TEXT["clock"],
                   "publishers": ["sim_clock"], "subscribers": participants + ["recorder"]})
    topics.append({"topic": T.STATUS_TOPIC, "type": T.DIAGNOSTIC_ARRAY, "kind": "status", "qos": QOS_TEXT["status"],
                   "publishers": ["sim_clock"] + participants, "subscribers": ["recorder"]})
    topics.append({"topic": T.PROGRESS_TOPIC, "type": T.JOINT_STATE, "kind": "progress",
                   "qos": QOS_TEXT["progress"], "publishers": participants + ["recorder", "comfort"],
                   "subscribers": ["sim_clock"]})
    topics.append({"topic": T.COMFORT_TOPIC, "type": T.DIAGNOSTIC_ARRAY, "kind": "comfort",
                   "qos": QOS_TEXT["human"], "publishers": ["comfort"], "subscribers": ["recorder"],
                   "optional": "launch --comfort"})
    for t in topics:  # the comfort node (optional) takes the acceleration
        if t["topic"] == "/vehicle/accel":
            t["subscribers"] = t["subscribers"] + ["comfort"]
    nodes = []
    for n in list(units) + ["sim_clock", "recorder", "comfort"]:
        pubs = [t["topic"] for t in topics if n in t["publishers"]]
        subs = [t["topic"] for t in topics if n in t["subscribers"]]
        nodes.append({"node": n, "module": NODE_MODULES[n], "unit": n if n in units else None,
                      "publishes": pubs, "subscribes": subs})
    return {"scenario": scenario, "h_comm_s": float(config.cosim.h_comm_s), "waveform_samples": w,
            "nodes": nodes, "topics": topics, "bundles": bundles,
            "recorded_topics": sorted(recorded)}


def _sizes_w(spec, w: int) -> dict[str, int]:
    """Field sizes of ``spec`` were W = ``w`` (tells the fields that scale with W)."""
    from ..cosim.ports import port_fields

    if not spec.fields:
        return {f.name: f.size for f in spec.field_list()}
    return {f.name: f.size for f in port_fields(spec.name, w)}


def _symbol(size: int, size_w1: int, w: int) -> str:
    """``"4W"`` when the size grows with W (by size_w1 - size per sample), else the number."""
    per = size_w1 - size
    if per == 0:
        return str(size)
    rest = size - per * w
    head = "W" if per == 1 else f"{per}W"
    return head if rest == 0 else f"{head} + {rest}"


# markdown -------------------------------------------------------------------------------------
def _code(items) -> str:
    return ", ".join(f"`{x}`" for x in items) if items else "-"


def render_markdown(desc: dict) -> dict[str, str]:
    """Generated tables of docs/interfaces.md: name -> markdown (no trailing newline)."""
    out = {}
    rows = ["| node | module (`python -m ...`) | steps unit | publishes | subscribes |",
            "| --- | --- | --- | --- | --- |"]
    for n in desc["nodes"]:
        rows.append(f"| `{n['node']}` | `{n['module']}` | {n['unit'] or '-'} | {_code(n['publishes'])} | "
                    f"{_code(n['subscribes'])} |")
    out["nodes"] = "\n".join(rows)
    rows = ["| topic | type | QoS | publishers | subscribers |", "| --- | --- | --- | --- | --- |"]
    for t in desc["topics"]:
        rows.append(f"| `{t['topic']}` | `{t['type']}` | {t['qos']} | {_code(t['publishers'])} | "
                    f"{_code(t['subscribers'])} |")
    out["topics"] = "\n".join(rows)
    w = desc["waveform_samples"]
    rows = ["| unit | port | size | topic | slice | read by |", "| --- | --- | --- | --- | --- | --- |"]
    for b in desc["bundles"]:
        for p in b["ports"]:
            rows.append(f"| `{b['unit']}` | `{p['port']}` | {p['size_symbol']} | `{b['topic']}` | "
                        f"{b['array']}[{p['offset']}:{p['offset'] + p['size']}] | {', '.join(p['read_by']) or '-'} |")
    out["ports"] = "\n".join(rows)
    rows = ["| topic | port | field | offset | size | unit | meaning |",
            "| --- | --- | --- | --- | --- | --- | --- |"]
    for b in desc["bundles"]:
        for p in b["ports"]:
            for f in p["fields"]:
                size = "W" if f["per_waveform_sample"] else str(f["size"])
                off = f["offset"]
                rng = f"{off}" if f["size"] == 1 else f"{off}:{off + f['size']}"
                rows.append(f"| `{b['topic']}` | `{p['port']}` | `{f['name']}` | {rng} | {size} | {f['unit']} | "
                            f"{f['description']} |")
    out["fields"] = "\n".join(rows)
    rows = ["| topic | type | publisher | content (units) | frame |", "| --- | --- | --- | --- | --- |"]
    for t in desc["topics"]:
        if t["kind"] == "human":
            rows.append(f"| `{t['topic']}` | `{t['type']}` | {t['publishers'][0]} | {t['content']} | "
                        f"{t['frame'] or '-'} |")
    out["human"] = "\n".join(rows)
    rows = ["| topic | type | `name` | array | fields (units) |", "| --- | --- | --- | --- | --- |"]
    for b in desc["bundles"]:
        if b["names"]:
            fields = "; ".join(f"`{f['name']}` {f['unit']}: {f['description']}"
                               for p in b["ports"] for f in p["fields"])
            rows.append(f"| `{b['topic']}` | `sensor_msgs/msg/JointState` | `[{', '.join(b['names'])}]` | "
                        f"`{b['array']}` | {fields} |")
    out["commands"] = "\n".join(rows)
    out["sizes"] = (f"Bundle sizes for W = {w}: " + ", ".join(f"`{b['topic']}` {b['size']} values"
                                                               for b in desc["bundles"]) + ".")
    return out


_MARK = re.compile(r"<!-- generated: (\w+) -->\n(.*?)<!-- end generated: \1 -->", re.S)


def update_markdown(text: str, tables: dict[str, str]) -> str:
    """``text`` with every generated block replaced by ``tables[name]`` (ValueError if unknown)."""
    def repl(m):
        name = m.group(1)
        if name not in tables:
            raise ValueError(f"generated block '{name}': no such table (known: {', '.join(tables)})")
        return f"<!-- generated: {name} -->\n{tables[name]}\n<!-- end generated: {name} -->"

    return _MARK.sub(repl, text)


def generated_blocks(text: str) -> dict[str, str]:
    """name -> content of the generated blocks of ``text`` (without the final newline)."""
    return {m.group(1): m.group(2).removesuffix("\n") for m in _MARK.finditer(text)}


def _text(desc: dict) -> str:
    lines = [f"dct_mount_sim ROS interface (h_comm_s {desc['h_comm_s']:g} s, W = {desc['waveform_samples']})", "",
             "topics:"]
    for t in desc["topics"]:
        lines.append(f"  {t['topic']}  [{t['type']}]  QoS {t['qos']}")
        lines.append(f"      publishers: {', '.join(t['publishers'])}; subscribers: {', '.join(t['subscribers'])}")
    lines += ["", "lockstep topics (JointState; fields with offsets in the carried array):"]
    for b in desc["bundles"]:
        names = f", name {b['names']}" if b["names"] else ""
        lines.append(f"  {b['topic']}  ({b['unit']}, {b['size']} values in {b['array']}{names})")
        for p in b["ports"]:
            lines.append(f"    {p['port']}  [{p['offset']}:{p['offset'] + p['size']}]  read by "
                         f"{', '.join(p['read_by']) or '-'}")
            for f in p["fields"]:
                rng = f"{f['offset']}" if f["size"] == 1 else f"{f['offset']}:{f['offset'] + f['size']}"
                lines.append(f"      {rng:>9}  {f['name']:<20} {f['unit']:<8} {f['description']}")
    return "\n".join(lines)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="dct-mount-sim interface", description=__doc__.splitlines()[0])
    add_arguments(p)
    return run(p.parse_args(argv))


def add_arguments(p: argparse.ArgumentParser) -> argparse.ArgumentParser:
    p.add_argument("--json", action="store_true", help="print the interface as JSON")
    p.add_argument("--scenario", default="start", help="scenario whose configuration sets W (default start)")
    p.add_argument("--write", metavar="FILE", default=None,
                   help="regenerate the generated tables of FILE (docs/interfaces.md) in place")
    return p


def run(args) -> int:
    try:
        desc = describe(args.scenario)
    except B.BackendError as exc:
        print(f"dct-mount-sim interface: {exc}", file=sys.stderr)
        return 2
    if args.write:
        try:
            with open(args.write) as f:
                text = f.read()
        except OSError as exc:
            print(f"dct-mount-sim interface: --write {args.write}: {exc.strerror}", file=sys.stderr)
            return 2
        try:
            new = update_markdown(text, render_markdown(desc))
        except ValueError as exc:
            print(f"dct-mount-sim interface: --write {args.write}: {exc}", file=sys.stderr)
            return 2
        if not generated_blocks(text):
            print(f"dct-mount-sim interface: --write {args.write}: no '<!-- generated: NAME -->' block",
                  file=sys.stderr)
            return 2
        if new != text:
            with open(args.write, "w") as f:
                f.write(new)
        print(f"{args.write}: {len(generated_blocks(text))} generated tables "
              f"{'updated' if new != text else 'already current'}")
        return 0
    print(json.dumps(desc, indent=1) if args.json else _text(desc))
    return 0


if __name__ == "__main__":
    sys.exit(main())
