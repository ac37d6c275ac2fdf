"""The compiled frame term (cosim.frame) against its numpy statement, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from dct_mount_sim.cosim.frame import _pairwise_sum, wheel_relative


def reference(wi, t_n, h, last, moment, n_w, g, hist: list):
    """The numpy statement of the wheel motion relative to the housing and its frame term."""
    t_w, ang, spd, w_acc, h_ang, h_rate, h_acc = (float(v) for v in wi)
    tau = t_n - t_w
    th = ang + spd * tau + 0.5 * w_acc * tau * tau
    om = spd + w_acc * tau
    psi = h_ang + h_rate * tau + 0.5 * h_acc * tau * tau
    psi_d = h_rate + h_acc * tau
    psi_dd = h_acc
    frame = (h_acc, 0.0, 0.0, 0.0, 0.0)
    if last is not None and abs(tau - h) < 1e-12:
        m = last[moment:moment + n_w]
        acc = g * (m - m[0])
        dt = h / (n_w - 1)
        vel = np.concatenate([[0.0], np.cumsum(0.5 * (acc[1:] + acc[:-1]) * dt)])
        psi += np.sum(0.5 * (vel[1:] + vel[:-1]) * dt)
        psi_d += vel[-1]
        psi_dd += acc[-1]
        m_ref = last[3 * n_w]
        r1 = h_acc - g * m_ref
        d1 = r1 - hist[-1] if len(hist) >= 1 else 0.0
        d2 = r1 - 2.0 * hist[-1] + hist[-2] if len(hist) >= 2 else 0.0
        hist.append(r1)
        del hist[:-2]
        frame = (g * m_ref + r1 + d1 + d2, m_ref, g, (d1 + 1.5 * d2) / h, 0.5 * d2 / (h * h))
    return np.array([0.0, th - psi, om - psi_d, w_acc - psi_dd, *frame])


@pytest.mark.parametrize("n", [1, 5, 7, 8, 9, 16, 20, 23, 64, 128])
def test_pairwise_sum_is_numpys_sum(n):
    rng = np.random.default_rng(n)
    for _ in range(50):
        a = rng.normal(size=n) * 10.0 ** rng.integers(-8, 8, size=n)
        assert _pairwise_sum(a, n) == np.sum(a)


def test_wheel_relative_gives_the_bits_of_the_numpy_statement():
    rng = np.random.default_rng(7)
    n_w, h = 21, 1e-3
    for trial in range(20):
        hist_ref: list = []
        hist = np.zeros(3)
        for n in range(6):
            t_n = n * h
            one_old = trial % 4 != 0 or n > 2  # some windows are not one tick old: no frame term
            wi = rng.normal(size=7) * [1, 10, 100, 1e3, 1e-3, 1e-1, 10]
            wi[0] = t_n - (h if one_old else 0.5 * h)
            last = None if n == 0 else rng.normal(size=4 * n_w) * 50.0
            g = 0.05 + rng.random()
            want = reference(wi, t_n, h, last, 3 * n_w, n_w, g, hist_ref)
            got = np.empty(9)
            wheel_relative(wi, t_n, h, np.zeros(4 * n_w) if last is None else last, last is not None,
                           3 * n_w, n_w, g, hist, got)
            assert np.array_equal(got, want), (trial, n, got - want)
            assert int(hist[0]) == len(hist_ref)
            assert list(hist[3 - len(hist_ref):]) == hist_ref
