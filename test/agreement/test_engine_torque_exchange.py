"""The engine torque crosses the engine/driveline cut as a waveform on the engine's prediction of
the crank motion plus its crank-speed and crank-angle derivatives; the driveline corrects it to
its own crank motion (docs/cosim.md, "The engine torque and its linearisation").

The reciprocating torque grows with the crank speed squared, and the crank speed oscillates
with the firing orders: the torque of a held speed is biased, on the mean, against the torque
of the actual speed. Uncorrected, that bias is -0.29 N m over a 1 ms window in `tip_in_out`
and the co-simulation's engine speed falls 0.31 rad/s behind the monolithic run's in 3 s of
constant throttle; corrected, it stays within 0.0011 rad/s (docs/model.md, Gears).
"""

import numpy as np
import pytest

from dct_mount_sim.cosim.runner import run_cosim
from dct_mount_sim.params import load_config
from dct_mount_sim.physics.engine import engine_torque
from dct_mount_sim.physics.steady import initial_state
from dct_mount_sim.plant import Plant
from dct_mount_sim.solvers.kernels import WHEEL_LEN, driveline_rhs, engine_torque_wave, torque_wave_len
from dct_mount_sim.solvers.monolithic import run_monolithic

DRIFT_BOUND_RAD_S = 0.01
"""Mean engine-speed difference allowed over 2.75-3 s of `tip_in_out`: 0.0011 rad/s is measured
(with and without the mount), the held-speed bias gave 0.31 rad/s; a bias of a thirtieth of
that one fails."""


def test_driveline_sees_the_engine_torque_of_its_own_crank_motion():
    """Away from the engine's predicted crank motion (speed 1 rad/s and angle 1 mrad off, the
    largest departures over two ticks in `tip_in_out`) the driveline's engine torque is the
    engine torque law at its own crank state within 0.005 N m (the second-order remainder,
    1.6e-3 N m measured), and within a tenth of the error of the uncorrected waveform value."""
    cfg = load_config("tip_in_out")
    p = Plant(cfg)
    dd = p.driveline
    n_w, h_comm = 21, 1e-3
    throttle, theta_c, omega_c, offset = 0.3, 1.3, 230.0, 1e-3  # between map breakpoints
    wave = np.zeros(torque_wave_len(n_w))
    engine_torque_wave(offset, n_w, h_comm, np.array([theta_c, omega_c]), throttle, p.engine_p, p.map_throttle,
                       p.map_speed, p.map_torque, wave)
    exact = lambda th, om: engine_torque(th, om, throttle, p.engine_p, p.map_throttle, p.map_speed,  # noqa: E731
                                         p.map_torque)
    init = initial_state(cfg, dd)
    mode = init.mode.copy()
    mode[:2] = 0.0  # both clutches open: the engine torque does not depend on them
    xd = np.zeros(30)
    out = np.zeros(9)
    for t_rel, d_om, d_th in ((0.0, 1.0, 0.001), (0.4e-3, -1.0, 0.001), (1e-3, 1.0, -0.001)):
        th = theta_c + omega_c * (offset + t_rel) + d_th
        om = omega_c + d_om
        xd[0], xd[15] = th, om
        driveline_rhs(xd, t_rel, wave, n_w, h_comm, np.zeros(WHEEL_LEN), 0.0, 0.0, init.slots[0], init.slots[1], mode,
                      dd.dp, dd.springs, dd.stage_angles, dd.stage_stiffness, dd.inertia, dd.sign, dd.gear_table,
                      dd.fd_table, cfg.vehicle.wheel_radius_m, np.zeros(15), np.zeros(30), out)
        held = exact(th - d_th, omega_c)  # the waveform's own value: the predicted crank motion
        err, held_err = abs(out[4] - exact(th, om)), abs(held - exact(th, om))
        assert err < 0.005 and err < 0.1 * held_err, (t_rel, err, held_err)


@pytest.mark.slow
@pytest.mark.parametrize("no_mount", [False, True], ids=["6dof", "rigid"])
def test_no_slow_engine_speed_drift_between_the_runners(no_mount):
    cfg = load_config("tip_in_out", ["scenario.duration_s=3.0"], no_mount=no_mount)
    mono, cos = run_monolithic(cfg), run_cosim(cfg)
    window = (mono.time >= 2.75) & (mono.time <= 3.0)
    drift = np.mean(cos.signals["engine_speed_rad_s"][window] - mono.signals["engine_speed_rad_s"][window])
    assert abs(drift) < DRIFT_BOUND_RAD_S, f"{cfg.mount_mode}: mean engine speed {drift:+.4f} rad/s off"
