"""Damaged bags: a chunk with flipped bytes, a file cut by its last byte, metadata.yaml paths
that leave the bag folder; read with the project's reader and replayed."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import warnings

import pytest
import yaml
from bag_samples import jerk_mcap_bytes

from dct_mount_sim.recording.bag_reader import BagReader
from dct_mount_sim.recording.errors import BagError, DamagedChunkWarning, TruncatedBagWarning

N = 300


def _chunk_offsets(path):
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        return [c.chunk_start_offset for c in make_reader(f).get_summary().chunk_indexes]


@pytest.fixture
def damaged_bag(tmp_path):
    """A bag folder whose third chunk has bytes flipped in its data (metadata.yaml kept); the file
    carries chunk CRCs as ``ros2 bag record`` writes them."""
    folder = tmp_path / "bag"
    data = bytearray(jerk_mcap_bytes(folder, chunk_crcs=True))
    mcap = folder / "bag.mcap"
    offsets = _chunk_offsets(mcap)
    assert len(offsets) > 4
    at = offsets[2] + 120  # inside the chunk's records (past its header fields)
    for k in range(4):
        data[at + k] ^= 0xFF
    mcap.write_bytes(bytes(data))
    return folder


def test_damaged_chunk_is_skipped_with_a_warning_naming_it(damaged_bag):
    with pytest.warns(DamagedChunkWarning, match=r"chunk 2 at byte \d+ .*damaged \(incorrect chunk CRC"):
        r = BagReader(damaged_bag)
    with r:
        xs = [m.message.vector.x for m in r.messages()]
        assert len(r.damaged_chunks) == 1
        assert 0 < N - len(xs) < N // 3  # one chunk's messages are lost, the rest is read
        assert xs == sorted(xs) and xs[0] == 0.0 and xs[-1] == float(N - 1)
        assert r.topics["/vehicle/jerk"].message_count == len(xs)


def test_file_cut_by_its_last_byte_warns(tmp_path):
    data = jerk_mcap_bytes(tmp_path / "b")
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[:-1])
    with pytest.warns(TruncatedBagWarning, match="cut short"):
        r = BagReader(cut)
    with r:
        assert r.truncated
        assert [m.message.vector.x for m in r.messages()] == [float(i) for i in range(N)]


def test_complete_bag_has_no_warning(tmp_path):
    jerk_mcap_bytes(tmp_path / "b")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with BagReader(tmp_path / "b") as r:
            assert r.message_count == N and not r.damaged_chunks


@pytest.mark.parametrize("entry", ["/etc/passwd", "../outside.mcap", "sub/../../outside.mcap"])
def test_metadata_paths_must_stay_in_the_bag_folder(tmp_path, entry):
    folder = tmp_path / "bag"
    jerk_mcap_bytes(folder)
    shutil.copy(folder / "bag.mcap", tmp_path / "outside.mcap")
    meta = folder / "metadata.yaml"
    doc = yaml.safe_load(meta.read_text())
    doc["rosbag2_bagfile_information"]["relative_file_paths"] = [entry]
    meta.write_text(yaml.safe_dump(doc))
    with pytest.raises(BagError, match="points outside the bag folder") as exc:
        BagReader(folder)
    assert "\n" not in str(exc.value)


def test_metadata_path_through_a_link_is_refused(tmp_path):
    folder = tmp_path / "bag"
    jerk_mcap_bytes(folder)
    shutil.copy(folder / "bag.mcap", tmp_path / "outside.mcap")
    os.symlink(tmp_path / "outside.mcap", folder / "link.mcap")
    meta = folder / "metadata.yaml"
    doc = yaml.safe_load(meta.read_text())
    doc["rosbag2_bagfile_information"]["relative_file_paths"] = ["link.mcap"]
    meta.write_text(yaml.safe_dump(doc))
    with pytest.raises(BagError, match="leads outside the bag folder"):
        BagReader(folder)


def test_metadata_alias_bomb_is_refused(tmp_path):
    folder = tmp_path / "bag"
    jerk_mcap_bytes(folder)
    (folder / "metadata.yaml").write_text("a: &a [x, x]\nb: [*a, *a]\n")
    with pytest.raises(BagError, match="anchors and aliases"):
        BagReader(folder)


def _replay(bag, domain):
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    return subprocess.run([sys.executable, "-m", "dct_mount_sim.cli", "replay", str(bag), "--rate", "0",
                           "--no-clock"], capture_output=True, text=True, timeout=120, env=env)


@pytest.mark.ros
@pytest.mark.e2e
def test_replay_of_damaged_and_cut_bags_warns_and_plays_the_rest(damaged_bag, tmp_path, ros_domain):
    proc = _replay(damaged_bag, ros_domain)
    assert proc.returncode == 0, proc.stderr
    warn = [ln for ln in proc.stderr.splitlines() if ln.startswith("replay: warning:")]
    assert len(warn) == 1 and "chunk 2" in warn[0] and "incorrect chunk CRC" in warn[0]
    published = int(proc.stderr.split("published ")[1].split()[0])
    assert 0 < N - published < N // 3
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(jerk_mcap_bytes(tmp_path / "c")[:-1])
    proc = _replay(cut, ros_domain)
    assert proc.returncode == 0, proc.stderr
    assert "replay: warning:" in proc.stderr and "cut short" in proc.stderr
    assert f"published {N} message(s)" in proc.stderr
    meta_bag = tmp_path / "c"
    doc = yaml.safe_load((meta_bag / "metadata.yaml").read_text())
    doc["rosbag2_bagfile_information"]["relative_file_paths"] = ["../cut.mcap"]
    (meta_bag / "metadata.yaml").write_text(yaml.safe_dump(doc))
    proc = _replay(meta_bag, ros_domain)
    assert proc.returncode != 0
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "points outside the bag folder" in lines[0]
