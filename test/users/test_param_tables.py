"""docs/interfaces.md's parameter tables (all nodes, participants, sim_clock) name every ROS
parameter the nodes declare, with the code's default, and no other."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

pytest.importorskip("rclpy")

from dct_mount_sim.ros.nodes import base  # noqa: E402

DOC = Path(__file__).resolve().parents[2] / "docs" / "interfaces.md"
TABLES = {"All nodes": base.COMMON_PARAMS, "Participants": {**base.PARTICIPANT_PARAMS},
          "`sim_clock`:": base.CLOCK_PARAMS}
NOT_DECLARED = {"use_sim_time", "topics.<key>"}  # rclpy's own; the topic remaps (per key, own table)


def _table_after(text: str, heading: str) -> dict[str, str]:
    start = text.index("\n" + heading) + 1
    rows = {}
    for line in text[start:].splitlines()[1:]:
        if not line.strip() and rows:
            break
        m = re.match(r"\| `([^`]+)` \| [^|]+ \| ([^|]+) \|", line)
        if m:
            rows[m.group(1)] = m.group(2).strip()
    return rows


def _doc_default(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f"`{value}`" if value else '`""`'
    if isinstance(value, (int, float)):
        return repr(value)
    return "`[]`"  # an unset string array


@pytest.mark.parametrize("heading", list(TABLES))
def test_parameter_table_matches_the_code(heading):
    rows = _table_after(DOC.read_text(), heading)
    code = TABLES[heading]
    documented = set(rows) - NOT_DECLARED
    assert documented == set(code), (f"docs/interfaces.md '{heading}': missing {sorted(set(code) - documented)}, "
                                     f"extra {sorted(documented - set(code))}")
    for name, (default, _) in code.items():
        assert rows[name] == _doc_default(default), f"{heading} {name}: doc {rows[name]} vs code {default!r}"
