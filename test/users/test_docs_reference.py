"""Docs, configuration and code comments are reference, not a work diary (docs/testing.md).

Every text file under the scanned folders is searched for words that only mean something to
someone who followed the project's development (numbered rounds or stages of work, work
sittings, references to a tracker item, dated section headings) and for pointers that leave the
repository (a relative link out of it, a folder beside it). The patterns and samples below are
written so that this file does not itself contain the phrases it looks for. CHANGELOG.md is
the one place for history and is not scanned. Physical stages (the DMF's first stage, the four
RK4 stages) and POSIX sessions (a child "in its own session") are not diary words and do not
match.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SCANNED = ["README.md", "docs", "config", "dct_mount_sim", "tools", "benchmarks", "examples", "scripts"]
SUFFIXES = {".md", ".py", ".yaml", ".yml", ".json", ".xml", ".sh", ".txt", ".cfg", ".toml"}
EXEMPT = {"CHANGELOG.md"}

PATTERNS = {
    "a session of work": re.compile(r"\bsessions?\b", re.IGNORECASE),
    "a numbered round of work": re.compile(r"\brounds? [0-9]", re.IGNORECASE),
    "a numbered stage of work": re.compile(r"\bstages?[- ][0-9]", re.IGNORECASE),
    "an issue number": re.compile(r"\bissue [0-9#]|\bissue #", re.IGNORECASE),
    "a reference to a tracker item": re.compile(r"\bthe\s+issue\b", re.IGNORECASE),
    "superseded work": re.compile(r"\bsuperseded\b", re.IGNORECASE),
    "a dated heading": re.compile(r"^#+ .*\b20[0-9]{2}-[0-9]{2}-[0-9]{2}", re.MULTILINE),
    "a link out of the repository": re.compile(r"\]\(\.\./\.\./|\.\./shared/|/work/shared|\bNOTES\.md\b"),
}
# Terms that contain a pattern's word with another meaning: removed before matching.
ALLOWED = re.compile(r"\b(own|new|GUI)[\s_]+session\b|start_new_session|scope=\"session\"", re.IGNORECASE)


def diary_hits(root: Path) -> list[str]:
    """``file:line: kind: text`` of every diary word under ``root``'s scanned folders."""
    hits = []
    files = []
    for name in SCANNED:
        p = root / name
        files += [p] if p.is_file() else sorted(f for f in p.rglob("*") if f.is_file() and f.suffix in SUFFIXES)
    for f in files:
        if f.name in EXEMPT or {"__pycache__", "node_modules", ".venv"} & set(f.relative_to(root).parts):
            continue
        text = ALLOWED.sub(lambda m: "x" * len(m.group(0)), f.read_text(encoding="utf-8", errors="replace"))
        for kind, pattern in PATTERNS.items():
            for m in pattern.finditer(text):
                line = text.count("\n", 0, m.start()) + 1
                hits.append(f"{f.relative_to(root)}:{line}: {kind}: {text.splitlines()[line - 1].strip()[:100]}")
    return hits


def test_no_diary_words_in_docs_config_or_code():
    hits = diary_hits(ROOT)
    assert not hits, "diary words (say what is true now; history goes to CHANGELOG.md):\n" + "\n".join(hits)


def _diary(template: str) -> str:
    """A diary sample from ``template``: ``{S}``, ``{T}`` and ``{I}`` stand for the three words."""
    return template.format(S="sess" + "ion", T="Sta" + "ge", I="the " + "issue")


@pytest.mark.parametrize("text", [_diary(t) for t in [
    "### 2026-12-15, {S} 4: adopted calibration", "{T} 2 (launch; 1280 runs)", "in round 3 we",
    "{I} lists the amplitudes", "see issue 13", "superseded by the fit below",
    "the paper (`../shared/paper/NOTES.md`)", "[paper](../../paper.txt)",
]])
def test_diary_patterns_catch_diary_text(tmp_path, text):
    (tmp_path / "docs").mkdir()
    (tmp_path / "docs" / "x.md").write_text(f"intro\n{text}\n")
    assert diary_hits(tmp_path), text


@pytest.mark.parametrize("text", [
    "the DMF's first stage and the four RK4 stages", "children run in their own session",
    "subprocess.Popen(cmd, start_new_session=True)", "interleaved round by round", "round(t * 1e9)",
    "measured at commit c73652c", "https://github.com/foxglove/ros-foxglove-bridge/issues/382",
])
def test_diary_patterns_leave_reference_text_alone(tmp_path, text):
    (tmp_path / "docs").mkdir()
    (tmp_path / "docs" / "x.md").write_text(f"intro\n{text}\n")
    assert not diary_hits(tmp_path), text
