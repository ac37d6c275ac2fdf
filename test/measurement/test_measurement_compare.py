"""compare: alignment finds the logger's time offset; the command prints, writes JSON and a plot."""

from __future__ import annotations

import json

import pytest
import yaml

from dct_mount_sim.measurement import MeasurementError, load_map, parse_map, read_measurement, synth
from dct_mount_sim.measurement.compare import compare
from dct_mount_sim.testing.cli import assert_png, run_cli
from dct_mount_sim.testing.measurement import DURATION, OFFSET_S

TOL_S = 0.002  # two raster steps


def _sim(overrides=()):
    from dct_mount_sim.params import load_config
    from dct_mount_sim.solvers.monolithic import run_monolithic

    cfg = load_config("start", [DURATION, *overrides])
    return cfg, run_monolithic(cfg).signals


@pytest.fixture(scope="module")
def sim_run():
    return _sim()


@pytest.mark.parametrize("alignment", [
    {"method": "event", "signal": "pedal", "threshold": 0.1},
    {"method": "xcorr", "signal": "pedal", "max_offset_s": 3.0},
    {"method": "event", "signal": "speed", "threshold": 0.2},
])
def test_alignment_finds_the_offset_with_changed_parameters(vehicle, sim_run, alignment):
    syn, paths = vehicle
    cfg, sig = sim_run
    mmap = parse_map(synth.map_document(paths["dbc"], alignment), paths["map"])
    doc = compare(read_measurement(paths["blf"], mmap), cfg, sig, mmap)
    err = doc["alignment"]["offset_s"] - syn.offset_s
    if alignment["signal"] == "speed":
        # the speed depends on the (changed) model: the event moves with it, by more than a raster step
        assert abs(err) > TOL_S
    else:
        assert abs(err) < TOL_S, doc["alignment"]


def test_xcorr_on_accel_finds_the_offset_of_a_same_model_vehicle(sim_run, tmp_path):
    cfg, sig = sim_run
    syn = synth.simulate_vehicle("start", [DURATION], offset_s=2.718, seed=3)
    mdf = synth.write_mdf(syn, str(tmp_path / "same.mf4"))
    mmap = parse_map(synth.map_document(None, {"method": "xcorr", "signal": "accel"}))
    doc = compare(read_measurement(mdf, mmap), cfg, sig, mmap)
    assert abs(doc["alignment"]["offset_s"] - 2.718) < TOL_S, doc["alignment"]
    assert doc["alignment"]["correlation"] > 0.99
    # the same model: errors at the noise level, the jerk metrics close
    acc = doc["signals"]["accel"]["windows"]["all"]
    assert acc["rms_error"] < 3 * synth.CHANNELS["accel"][3]
    js, jm = doc["jerk_metrics"]["simulation"]["launch"], doc["jerk_metrics"]["measurement"]["launch"]
    assert jm["jerk_amplitude_m_s3"] == pytest.approx(js["jerk_amplitude_m_s3"], rel=0.15)
    # the driveability metrics of both sides, from the unfiltered acceleration
    assert jm["a_w_m_s2"] == pytest.approx(js["a_w_m_s2"], rel=0.05)
    assert 1 <= jm["rating"] <= 10 and 1 <= js["rating"] <= 10


def test_xcorr_bound_limits_the_search(vehicle, sim_run):
    _, paths = vehicle
    cfg, sig = sim_run
    mmap = parse_map(synth.map_document(paths["dbc"], {"method": "xcorr", "signal": "pedal", "max_offset_s": 0.5}))
    meas = read_measurement(paths["blf"], mmap)
    # the true offset (1.237 s) lies outside +-0.5 s: the best offset inside is at the bound, an error
    with pytest.raises(MeasurementError, match="peaks at the edge.*(the bound)"):
        compare(meas, cfg, sig, mmap)
    doc = compare(meas, cfg, sig, mmap, max_offset_s=1.5)
    assert abs(doc["alignment"]["offset_s"] - OFFSET_S) < TOL_S


def test_measurement_shorter_than_the_scenario(vehicle):
    from dct_mount_sim.params import load_config
    from dct_mount_sim.solvers.monolithic import run_monolithic

    _, paths = vehicle
    cfg = load_config("start", ["scenario.duration_s=3.0"])
    sig = run_monolithic(cfg).signals
    mmap = parse_map(synth.map_document(paths["dbc"], {"method": "xcorr", "signal": "accel"}))
    meas = read_measurement(paths["mdf"], mmap)
    with pytest.raises(MeasurementError, match="may be shorter than the scenario"):
        compare(meas, cfg, sig, mmap)
    ev = load_map(paths["map"])   # the event on the pedal
    assert ev.alignment.method == "event"
    with pytest.raises(MeasurementError, match="measurement shorter than the scenario: .* covers"):
        compare(meas, cfg, sig, ev)


def test_compare_cli_json_and_plot(vehicle, tmp_path, capsys):
    syn, paths = vehicle
    mp = tmp_path / "event.yaml"
    doc = synth.map_document(paths["dbc"], {"method": "event", "signal": "pedal", "threshold": 0.1})
    mp.write_text(yaml.safe_dump(doc))
    js, png = tmp_path / "c.json", tmp_path / "c.png"
    rc, out, err = run_cli(["compare", "start", "--set", DURATION, "--measurement", paths["bus_mdf"], "--map", str(mp),
                         "--json", str(js), "--plot", str(png)], capsys)
    assert rc == 0, err
    assert "offset 1.23" in out and "jerk metrics per window" in out
    d = json.loads(js.read_text())
    assert abs(d["alignment"]["offset_s"] - OFFSET_S) < TOL_S
    assert set(d["signals"]) == set(synth.CHANNELS) | {"jerk"}
    assert set(d["signals"]["accel"]["windows"]) == {"all", "launch", "launch_lock"}
    assert set(d["jerk_metrics"]["measurement"]) == {"launch", "launch_lock"}
    assert_png(png, min_bytes=20001)


@pytest.mark.parametrize("case", ["wrong_format", "missing_channel", "dbc_mismatch", "too_short", "non_monotonic",
                                  "bad_map"])
def test_compare_bad_input_one_line_exit_2_nothing_written(vehicle, tmp_path, capsys, case):
    import numpy as np
    from asammdf import MDF, Signal

    _, paths = vehicle
    meas, mp, extra, dur = paths["blf"], paths["map"], [], DURATION
    if case == "wrong_format":
        meas = str(tmp_path / "x.blf")
        (tmp_path / "x.blf").write_bytes(b"MDF     4.10" + bytes(100))
    elif case == "missing_channel":
        doc = synth.map_document(paths["dbc"])
        doc["signals"]["speed"] = {"channel": "VehSped", "unit": "km/h"}
        mp = str(tmp_path / "m.yaml")
        (tmp_path / "m.yaml").write_text(yaml.safe_dump(doc))
    elif case == "dbc_mismatch":
        other = tmp_path / "other.dbc"
        other.write_text(synth.DBC_TEXT.replace("BO_ 256 ", "BO_ 1281 ").replace("BO_ 416 ", "BO_ 1282 ")
                         .replace("BO_ 496 ", "BO_ 1283 ").replace("BO_ 992 ", "BO_ 1284 "))
        extra = ["--dbc", str(other)]
    elif case == "too_short":
        dur = "scenario.duration_s=3.0"
    elif case == "non_monotonic":
        meas = str(tmp_path / "back.mf4")
        mdf = MDF(version="4.10")
        t = np.arange(0, 4.0, 0.001)
        t[2000] = t[1990]
        mdf.append([Signal(np.zeros(t.size), t, name="accel", unit="m/s^2")])
        mdf.save(meas, overwrite=True)
        mdf.close()
        mp = None
    elif case == "bad_map":
        mp = str(tmp_path / "m.yaml")
        (tmp_path / "m.yaml").write_text("signals: [1, 2\n")
    js, png = tmp_path / "out.json", tmp_path / "out.png"
    argv = ["compare", "start", "--set", dur, "--measurement", meas, "--json", str(js), "--plot", str(png), *extra]
    if mp:
        argv += ["--map", mp]
    rc, out, err = run_cli(argv, capsys)
    assert rc == 2, (out, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("dct-mount-sim: error: "), err
    assert "Traceback" not in err
    assert not js.exists() and not png.exists()
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".tmp")] == []
    want = {"wrong_format": "not a BLF file", "missing_channel": "VehSpeed", "dbc_mismatch": "matches none",
            "too_short": "shorter than the scenario", "non_monotonic": "not monotonic", "bad_map": "not valid YAML"}
    assert want[case] in lines[0]


def test_xcorr_without_a_clear_peak_is_an_error(sim_run, tmp_path):
    import numpy as np
    from asammdf import MDF, Signal

    cfg, sig = sim_run
    t = np.arange(0.0, 4.0, 0.001)
    noise = np.random.default_rng(1).normal(0, 1, t.size)   # an accelerometer that saw nothing of the launch
    path = str(tmp_path / "noise.mf4")
    mdf = MDF(version="4.10")
    mdf.append([Signal(noise, t, name="accel", unit="m/s^2")])
    mdf.save(path, overwrite=True)
    mdf.close()
    mmap = parse_map({"signals": {"accel": {"channel": "accel"}}})
    with pytest.raises(MeasurementError, match="no alignment"):
        compare(read_measurement(path, mmap), cfg, sig, mmap)


def test_gear_change_event_aligns_a_shift(tmp_path):
    from dct_mount_sim.params import load_config
    from dct_mount_sim.solvers.monolithic import run_monolithic

    short = "scenario.duration_s=3.0"
    syn = synth.simulate_vehicle("shift", [short], offset_s=0.5, seed=5)
    blf = synth.write_can_log(syn, str(tmp_path / "shift.blf"))
    dbc = synth.write_dbc(str(tmp_path / "shift.dbc"))
    mmap = parse_map(synth.map_document(dbc, {"method": "event", "signal": "gear"}))
    assert mmap.alignment.direction == "change"
    meas = read_measurement(blf, mmap)
    assert set(meas.signals["gear"].values) == {1.0, 2.0}
    cfg = load_config("shift", [short])
    doc = compare(meas, cfg, run_monolithic(cfg).signals, mmap)
    al = doc["alignment"]
    assert 2.5 < al["event_sim_s"] < 3.0
    # the gear is logged at 100 Hz: its change is known to one frame period
    assert abs(al["offset_s"] - 0.5) <= 0.01 + 1e-9, al
    assert doc["signals"]["gear"]["windows"]["all"]["max_abs_error"] <= 1.0
