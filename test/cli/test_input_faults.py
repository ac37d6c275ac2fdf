"""Bad configuration input: one-line errors and exit 2 from `simulate` and `launch` alike."""

import os
import subprocess
import sys

import pytest
import yaml

from dct_mount_sim import safe_yaml
from dct_mount_sim.cli import main

ALIAS_BOMB = "\n".join(
    ["a: &a [x, x, x, x, x, x, x, x, x, x]"]
    + [f"{chr(98 + i)}: &{chr(98 + i)} [{', '.join(['*' + chr(97 + i)] * 10)}]" for i in range(7)]
) + "\n"


def _cli(*argv, timeout=120):
    proc = subprocess.run([sys.executable, "-m", "dct_mount_sim.cli", *argv], capture_output=True, text=True,
                          timeout=timeout)
    lines = proc.stderr.strip().splitlines()
    return proc.returncode, lines


def _one_line_exit_2(rc, lines, fragment):
    assert rc == 2, lines
    assert len(lines) == 1, lines
    assert fragment in lines[0]
    assert "Traceback" not in lines[0]


def test_binary_vehicle_file(tmp_path):
    bad = tmp_path / "garbage.yaml"
    bad.write_bytes(bytes(range(256)) * 8)
    _one_line_exit_2(*_cli("simulate", "start", "--vehicle-config", str(bad)), "is not UTF-8 text")


def test_folder_as_vehicle_file(tmp_path):
    _one_line_exit_2(*_cli("simulate", "start", "--vehicle-config", str(tmp_path)), "is a folder")


def test_alias_bomb_refused_at_once(tmp_path):
    bomb = tmp_path / "bomb.yaml"
    bomb.write_text(ALIAS_BOMB)
    rc, lines = _cli("simulate", "start", "--vehicle-config", str(bomb), timeout=60)  # refused, not expanded
    _one_line_exit_2(rc, lines, "aliases")


def test_alias_in_set_value_refused():
    rc, lines = _cli("simulate", "start", "--set", "driver.pedal=[&p [0, 0], *p]")
    _one_line_exit_2(rc, lines, "--set driver.pedal: cannot parse value")


def test_safe_loader_counts_nodes(monkeypatch):
    assert safe_yaml.load_text("[1, 2, 3]") == [1, 2, 3]
    monkeypatch.setattr(safe_yaml, "MAX_NODES", 50)
    with pytest.raises(safe_yaml.YamlLimitError, match="more than 50 YAML nodes"):
        safe_yaml.load_text("[" + ", ".join(["1"] * 100) + "]")


def test_safe_loader_size_bound(tmp_path, monkeypatch):
    big = tmp_path / "big.yaml"
    big.write_text("a: " + "x" * 5000 + "\n")
    monkeypatch.setattr(safe_yaml, "MAX_BYTES", 4096)
    with pytest.raises(safe_yaml.YamlLimitError, match="larger than"):
        safe_yaml.load_file(big)
    with pytest.raises(yaml.YAMLError):
        safe_yaml.load_text(big.read_text())


def _launch_error(capsys, *argv):
    rc = main(["launch", "start", "--no-record", *argv])
    err = capsys.readouterr().err.strip().splitlines()
    return rc, err


def _simulate_error(capsys, *argv):
    rc = main(["simulate", "start", *argv])
    err = capsys.readouterr().err.strip().splitlines()
    return rc, err


@pytest.mark.parametrize("override, fragment", [
    ("controller.clutch_clamp_force_n=1e12", "controller.clutch_clamp_force_n: must be in 0..20000 N"),
    ("driver.pedal=[[0, 0], [1, 1.5]]", "driver.pedal[1]: pedal must be in 0..1"),
    ("controller.tip_throttle_high=2", "controller.tip_throttle_high: must be in 0..1"),
    ("scenario.name=a/b", "scenario.name: must not contain '/'"),
    ("scenario.name=" + "n" * 100_000, "scenario.name: must be 1..100 characters"),
])
def test_same_range_check_in_simulate_and_launch(capsys, override, fragment):
    rc_s, err_s = _simulate_error(capsys, "--set", override)
    rc_l, err_l = _launch_error(capsys, "--set", override)
    assert rc_s == 2 and rc_l == 2
    assert len(err_s) == 1 and len(err_l) == 1, (err_s, err_l)
    assert fragment in err_s[0] and fragment in err_l[0]
    # the same reason, word for word, after the command prefix
    assert err_s[0].split(": ", 2)[-1] == err_l[0].split(": ", 1)[-1]


def test_record_dir_is_a_regular_file(tmp_path, capsys):
    f = tmp_path / "taken"
    f.write_text("x")
    rc = main(["launch", "start", "--record-dir", str(f)])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "exists and is not a folder" in err[0]
    assert f.read_text() == "x"
    rc = main(["launch", "start", "--record-dir", str(f / "bag")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "is not a folder" in err[0]
    assert os.path.isfile(f)
