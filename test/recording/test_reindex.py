"""`bag reindex`: rebuild summary, indexes and metadata.yaml of bags whose writer did not finish."""

from __future__ import annotations

import subprocess
import sys
import warnings

import pytest
from bag_samples import jerk_mcap_bytes
from bag_viewers import assert_opens_everywhere

from dct_mount_sim.recording.bag_reader import BagReader
from dct_mount_sim.recording.reindex import reindex

N = 300


def _unfinished_bag(tmp_path, fraction, chunk_crcs=False):
    """A bag folder as a killed recorder leaves it: the MCAP cut at ``fraction``, no metadata.yaml."""
    folder = tmp_path / "bag"
    data = jerk_mcap_bytes(folder, chunk_crcs=chunk_crcs)
    (folder / "metadata.yaml").unlink()
    (folder / "bag.mcap").write_bytes(data[: int(len(data) * fraction)])
    return folder, data


def test_reindex_recovers_every_complete_chunk(tmp_path):
    folder, _data = _unfinished_bag(tmp_path, 0.6)
    cut_bytes = (folder / "bag.mcap").read_bytes()
    with pytest.warns(UserWarning):
        with BagReader(folder) as r:
            readable = [m.message.vector.x for m in r.messages()]
    assert 0 < len(readable) < N
    rep = reindex(folder)
    assert rep.messages == len(readable)
    assert rep.files[0].topics == {"/vehicle/jerk": len(readable)}
    assert (folder / "bag.mcap.orig").read_bytes() == cut_bytes  # the original is kept aside
    assert (folder / "metadata.yaml").is_file()
    assert "recovered" in rep.summary() and "bag.mcap.orig" in rep.summary()
    counts = assert_opens_everywhere(folder)
    assert counts == {"/vehicle/jerk": len(readable)}
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with BagReader(folder) as r:
            xs = [m.message.vector.x for m in r.messages()]
    assert xs == [float(i) for i in range(len(readable))]  # every message up to the cut, in order


def test_reindex_skips_a_damaged_chunk(tmp_path):
    from mcap.reader import make_reader

    folder, data = _unfinished_bag(tmp_path, 1.0, chunk_crcs=True)  # CRCs as ros2 bag record writes
    with open(folder / "bag.mcap", "rb") as f:
        offsets = [c.chunk_start_offset for c in make_reader(f).get_summary().chunk_indexes]
    raw = bytearray(data)
    raw[offsets[1] + 120] ^= 0xFF
    (folder / "bag.mcap").write_bytes(bytes(raw))
    rep = reindex(folder)
    assert [c.number for c in rep.files[0].damaged_chunks] == [1]
    assert 0 < N - rep.messages < N // 3
    assert "damaged chunk(s) skipped (1)" in rep.summary()
    assert assert_opens_everywhere(folder) == {"/vehicle/jerk": rep.messages}


def test_bag_reindex_command(tmp_path):
    folder, _ = _unfinished_bag(tmp_path, 0.5)
    proc = subprocess.run([sys.executable, "-m", "dct_mount_sim.cli", "bag", "reindex", str(folder)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith(f"reindexed {folder}:")
    proc = subprocess.run([sys.executable, "-m", "dct_mount_sim.cli", "bag", "reindex", str(tmp_path / "none")],
                          capture_output=True, text=True, timeout=120)
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1 and "no such file or folder" in lines[0]


@pytest.mark.parametrize("fraction", [0.55, 1.0])
def test_in_place_repair_needs_no_copy(tmp_path, fraction):
    """A full disk has no room for a rewritten copy: the file is cut after its last complete chunk
    and a new summary appended; it then opens in every reader."""
    folder, data = _unfinished_bag(tmp_path, fraction)
    size = (folder / "bag.mcap").stat().st_size
    rep = reindex(folder, mode="in_place")
    assert rep.files[0].in_place
    assert not (folder / "bag.mcap.orig").exists()
    if fraction < 1:
        assert (folder / "bag.mcap.tail").stat().st_size == size - rep.files[0].readable_bytes
    counts = assert_opens_everywhere(folder)
    assert counts == {"/vehicle/jerk": rep.messages}
    with BagReader(folder) as r:
        xs = [m.message.vector.x for m in r.messages()]
    assert xs == [float(i) for i in range(len(xs))] and len(xs) == (N if fraction == 1 else rep.messages)
    assert 0 < len(xs) <= N


def test_in_place_repair_gives_up_chunks_when_the_summary_does_not_fit(tmp_path):
    """A file at its size limit, cut right after a complete chunk: the last chunks make room."""
    import subprocess

    from mcap.reader import make_reader

    folder, data = _unfinished_bag(tmp_path, 0.7)
    with open(tmp_path / "bag" / "bag.mcap.full", "wb") as f:
        f.write(data)
    with open(tmp_path / "bag" / "bag.mcap.full", "rb") as f:
        s = make_reader(f).get_summary()
    (tmp_path / "bag" / "bag.mcap.full").unlink()
    ends = [c.chunk_start_offset + c.chunk_length + c.message_index_length for c in s.chunk_indexes]
    cut = max(e for e in ends if e < len(data) * 0.7)  # ends exactly after a chunk and its indexes
    (folder / "bag.mcap").write_bytes(data[:cut])
    code = (
        "import resource, sys; from dct_mount_sim.recording.reindex import reindex; "
        f"resource.setrlimit(resource.RLIMIT_FSIZE, ({cut + 64}, {cut + 64})); "
        f"r = reindex({str(folder)!r}); print(r.files[0].dropped_for_room, r.messages)"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    dropped, messages = (int(v) for v in proc.stdout.split())
    assert dropped >= 1 and 0 < messages
    assert assert_opens_everywhere(folder) == {"/vehicle/jerk": messages}
