"""Mesh stiffness with its real variation: contact ratios from each pair's geometry, the ripple
per gear pair (docs/model.md table, ``dct-mount-sim modes``) and the mesh damping on each mesh's
mode in the assembled chain."""

import math
import re
from pathlib import Path

import numpy as np
import pytest

from dct_mount_sim.params import load_config
from dct_mount_sim.physics.driveline import DrivelineData, chain_matrices, mesh_ripple_table
from dct_mount_sim.physics.gears import contact_ratios, gear_slot

DOC = Path(__file__).resolve().parents[2] / "docs" / "model.md"


@pytest.fixture(scope="module")
def table():
    return mesh_ripple_table(load_config("start", ["gears.mesh_harmonics=3"]))


def test_contact_ratios_of_a_textbook_pair():
    # 20 deg spur pair, module 2 mm, 20/40 teeth, standard addendum: eps_alpha = 1.64 (textbook value)
    ea, eb = contact_ratios(0.020, 0.040, 20, math.radians(20), 0.0, 0.02)
    assert ea == pytest.approx(1.64, abs=0.01) and eb == 0.0
    # overlap ratio b sin(beta) / (pi m_n)
    _, eb = contact_ratios(0.020, 0.040, 20, math.radians(20), math.radians(25), 0.02)
    assert eb == pytest.approx(0.02 * math.sin(math.radians(25)) / (math.pi * 0.002 * math.cos(math.radians(25))))


def test_helical_ripple_per_pair_is_substantial(table):
    assert len(table) == 10
    for row in table:
        assert 1.3 < row["contact_ratio"] < 1.8 and 1.0 < row["overlap_ratio"] < 1.6, row
        assert 5.0 < row["ripple_percent"] < 30.0, row


def test_spur_form_gives_the_papers_ripple():
    for row in mesh_ripple_table(load_config("start", ["gears.helix_angle_rad=0", "gears.mesh_harmonics=3"])):
        assert row["overlap_ratio"] == 0.0
        assert 70.0 < row["ripple_percent"] < 80.0, row


def test_docs_table_matches(table):
    text = DOC.read_text()
    for row in table:
        m = re.search(rf"^ *\| {row['pair']} \| (\d+) \| ([\d.]+) \| ([\d.]+) \| ([\d.]+) \| ([\d.]+) \|", text, re.M)
        assert m, f"docs/model.md has no ripple row for {row['pair']}"
        assert int(m.group(1)) == round(row["pinion_teeth"])
        assert float(m.group(2)) == pytest.approx(row["contact_ratio"], abs=0.0051)
        assert float(m.group(3)) == pytest.approx(row["overlap_ratio"], abs=0.0051)
        assert float(m.group(4)) == pytest.approx(row["ripple_percent"], abs=0.051)
        assert float(m.group(5)) == pytest.approx(row["mesh_mode_hz"], abs=0.51)


def test_mesh_mode_gets_its_damping_ratio():
    """The final-drive mesh mode (both discs free, launch gears) gets about the configured damping
    ratio; with the pair's own equivalent mass (the 0.0009 kg m^2 ring gear) it had 0.1 %."""
    cfg = load_config("start")
    dd = DrivelineData(cfg)
    zeta = cfg.gears.mesh_damping_ratio
    inertia, kk, cc, _ = chain_matrices(dd, gear_slot(0, 1), gear_slot(1, 2))
    n = len(inertia)
    a = np.zeros((2 * n, 2 * n))
    a[:n, n:] = np.eye(n)
    a[n:, :n] = -kk / inertia[:, None]
    a[n:, n:] = -cc / inertia[:, None]
    lam = np.linalg.eigvals(a)
    f_mode = dd.mesh_mode_hz[(0, -1)]
    near = [x for x in lam if x.imag > 0 and abs(abs(x) / (2 * math.pi) - f_mode) < 0.1 * f_mode]
    assert near, (f_mode, sorted(abs(lam) / (2 * math.pi)))
    z = -near[0].real / abs(near[0])
    assert 0.7 * zeta < z < 1.3 * zeta, (z, zeta)
