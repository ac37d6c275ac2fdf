"""The initial state's root finder: best float roots, clear errors, the same initial states as
scipy's brentq gives for the shipped configurations."""

import math

import numpy as np
import pytest

from dct_mount_sim.params import load_config
from dct_mount_sim.params.loader import config_dir
from dct_mount_sim.physics import steady
from dct_mount_sim.physics.driveline import DrivelineData
from dct_mount_sim.physics.roots import RootError, bracketed_root


def test_the_root_is_the_best_float():
    for f in (lambda x: x * x - 2.0, lambda x: x ** 3 - 2.0, lambda x: math.exp(x) - 3.0):
        r = bracketed_root(f, 0.0, 2.0)
        lo, hi = math.nextafter(r, -math.inf), math.nextafter(r, math.inf)
        assert abs(f(r)) <= min(abs(f(lo)), abs(f(hi)))
        assert f(lo) * f(r) <= 0.0 or f(r) * f(hi) <= 0.0  # the sign changes next to it
    assert bracketed_root(lambda x: x - 0.25, 1.0, 0.0) == 0.25  # ends in either order
    assert bracketed_root(lambda x: x, 0.0, 1.0) == 0.0  # a zero at an end


def test_a_decreasing_function_and_a_root_near_zero():
    assert bracketed_root(lambda x: 1e-300 - x, -1.0, 1.0) == pytest.approx(1e-300, rel=1e-15)
    assert bracketed_root(lambda x: math.cos(x), 0.0, 3.0) == pytest.approx(math.pi / 2, abs=2e-16)


@pytest.mark.parametrize("f, says", [
    (lambda x: x * x + 1.0, "same sign at both ends"),
    (lambda x: math.inf, "not finite at the bracket ends"),
    (lambda x: (x - 0.7) if x != 0.0 else math.nan, "not finite at 0.0"),
])
def test_no_sign_change_or_no_finite_value_is_refused(f, says):
    with pytest.raises(RootError, match=f"^throttle: f (has|is) .*{says}"):
        bracketed_root(f, -1.0, 1.0, "throttle")


VEHICLES = [None, str(config_dir() / "variants" / "paper_fit_geometry.yaml")]


@pytest.mark.parametrize("vehicle", VEHICLES, ids=["default", "paper_fit_geometry"])
@pytest.mark.parametrize("scenario", ["start", "shift", "tip_in_out"])
def test_initial_states_are_those_of_brentq(monkeypatch, scenario, vehicle):
    """Every root the initial state needs, in the shipped scenarios and vehicles, is the float
    scipy.optimize.brentq returned there, so the switch changed no result."""
    from scipy.optimize import brentq

    cfg = load_config(scenario, vehicle_path=vehicle)
    dd = DrivelineData(cfg)
    ours = steady.initial_state(cfg, dd)
    roots = []

    xtol = {"throttle for the mean torque": 1e-12, "dual-mass flywheel twist": 1e-14}  # as they were

    def with_brentq(f, a, b, what):
        r = brentq(f, min(a, b), max(a, b), xtol=xtol[what])
        roots.append(r)
        return r

    monkeypatch.setattr(steady, "bracketed_root", with_brentq)
    theirs = steady.initial_state(cfg, dd)
    assert roots, "the initial state found no root"
    for name in ("theta", "omega", "xm", "mode", "slots"):
        np.testing.assert_array_equal(getattr(ours, name), getattr(theirs, name), err_msg=name)
    assert (ours.throttle, ours.idle_throttle) == (theirs.throttle, theirs.idle_throttle)
