"""ISO 2631-1 / ISO 8041 frequency weightings (Wd, Wk) as time-domain digital filters.

The weighting ``W(s) = H_h(s) H_l(s) H_t(s) H_s(s)`` is the product of (ISO 8041:2005, Table 3.1
of its parameters; ISO 2631-1:1997, Annex A):

* band-limiting high-pass, 2nd-order Butterworth at ``f1`` (0.4 Hz):
  ``H_h = s^2 / (s^2 + w1 s / Q1 + w1^2)``, ``Q1 = 1/sqrt(2)``;
* band-limiting low-pass, 2nd-order Butterworth at ``f2`` (100 Hz):
  ``H_l = w2^2 / (s^2 + w2 s / Q2 + w2^2)``, ``Q2 = 1/sqrt(2)``;
* acceleration-velocity transition ``H_t = (1 + s / w3) / (1 + s / (Q4 w4) + s^2 / w4^2)``;
* upward step (Wk only) ``H_s = (s^2 + w5 s / Q5 + w5^2) / (s^2 + w6 s / Q6 + w6^2)`` (gain
  ``(f5 / f6)^2`` below ``f5``, 1 above ``f6``).

Each section becomes a 2nd-order digital section by the bilinear transform, prewarped at its
own corner frequency (so the 100 Hz band limit lands at 100 Hz also at low sample rates); the
cascade runs with :func:`scipy.signal.sosfilt` at :data:`FILTER_RATE_HZ` (1 kHz) or above: a trace
sampled slower is first upsampled by an integer factor (polyphase, :func:`scipy.signal.resample_poly`)
and the weighted trace is read back at its own samples, because near the Nyquist frequency the
bilinear transform bends the gain (at 250 Hz directly: -2.6 dB at 80 Hz). The lowest sample rate
accepted is :data:`MIN_SAMPLE_RATE_HZ` (250 Hz): the nominal band reaches 80 Hz, and the
resampling filter keeps the gain flat to about 0.8 x the Nyquist frequency.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import signal

from ..errors import DriveabilityError

MIN_SAMPLE_RATE_HZ = 250.0
FILTER_RATE_HZ = 1000.0


@dataclass(frozen=True)
class Weighting:
    """Parameters of one ISO 8041 frequency weighting (frequencies in Hz; ``inf`` = section absent)."""

    name: str
    f1_hz: float
    f2_hz: float
    f3_hz: float
    f4_hz: float
    q4: float
    f5_hz: float = math.inf
    q5: float = 1.0
    f6_hz: float = math.inf
    q6: float = 1.0
    gain: float = 1.0


WEIGHTINGS = {
    # horizontal (x, y) whole-body vibration, seated/standing/recumbent (ISO 2631-1, 6.4; ISO 8041 Table 3.1)
    "Wd": Weighting("Wd", 0.4, 100.0, 2.0, 2.0, 0.63),
    # vertical (z) whole-body vibration (ISO 2631-1, 6.4; ISO 8041 Table 3.1)
    "Wk": Weighting("Wk", 0.4, 100.0, 12.5, 12.5, 0.63, 2.37, 0.91, 3.35, 0.91),
}
Q_BUTTERWORTH = 1.0 / math.sqrt(2.0)


def get_weighting(name: str) -> Weighting:
    try:
        return WEIGHTINGS[name]
    except KeyError:
        raise DriveabilityError(f"weighting '{name}': unknown (choose from {', '.join(WEIGHTINGS)})") from None


def analog_gain(name: str, freq_hz) -> np.ndarray:
    """|W(j 2 pi f)| of the analog definition (the reference the digital filter is checked against)."""
    w = get_weighting(name)
    s = 2j * np.pi * np.asarray(freq_hz, float)
    w1, w2, w3, w4 = (2 * np.pi * f for f in (w.f1_hz, w.f2_hz, w.f3_hz, w.f4_hz))
    h = s**2 / (s**2 + w1 * s / Q_BUTTERWORTH + w1**2)
    h = h * w2**2 / (s**2 + w2 * s / Q_BUTTERWORTH + w2**2)
    h = h * (1 + s / w3) / (1 + s / (w.q4 * w4) + (s / w4) ** 2)
    if math.isfinite(w.f5_hz):
        w5, w6 = 2 * np.pi * w.f5_hz, 2 * np.pi * w.f6_hz
        h = h * (s**2 + w5 * s / w.q5 + w5**2) / (s**2 + w6 * s / w.q6 + w6**2)
    return np.abs(w.gain * h)


def _bilinear_section(b_s, a_s, fs: float, f_warp: float) -> np.ndarray:
    """One analog biquad ``b_s(s) / a_s(s)`` (coefficients of s^2, s, 1) -> digital sos row, with
    the frequency axis prewarped so that ``f_warp`` maps onto itself."""
    wc = 2 * np.pi * f_warp
    k = wc / math.tan(wc / (2 * fs))  # replaces 2 fs in s = k (z - 1) / (z + 1)
    b2, b1, b0 = b_s
    a2, a1, a0 = a_s
    # s = k (1 - z^-1) / (1 + z^-1); multiply through by (1 + z^-1)^2
    num = np.array([b2 * k * k + b1 * k + b0, 2 * (b0 - b2 * k * k), b2 * k * k - b1 * k + b0])
    den = np.array([a2 * k * k + a1 * k + a0, 2 * (a0 - a2 * k * k), a2 * k * k - a1 * k + a0])
    return np.concatenate([num / den[0], den / den[0]])


def weighting_sos(name: str, fs_hz: float) -> np.ndarray:
    """Second-order sections of the digital weighting ``name`` at sample rate ``fs_hz``."""
    if not fs_hz >= MIN_SAMPLE_RATE_HZ:
        raise DriveabilityError(f"sample rate {fs_hz:g} Hz: below {MIN_SAMPLE_RATE_HZ:g} Hz, too low for the "
                                f"{name} weighting (its band limit is 100 Hz)")
    w = get_weighting(name)
    w1, w2, w3, w4 = (2 * np.pi * f for f in (w.f1_hz, w.f2_hz, w.f3_hz, w.f4_hz))
    q = Q_BUTTERWORTH
    rows = [
        _bilinear_section((1.0, 0.0, 0.0), (1.0, w1 / q, w1 * w1), fs_hz, w.f1_hz),
        _bilinear_section((0.0, 0.0, w2 * w2), (1.0, w2 / q, w2 * w2), fs_hz, w.f2_hz),
        _bilinear_section((0.0, 1.0 / w3, 1.0), (1.0 / w4**2, 1.0 / (w.q4 * w4), 1.0), fs_hz, w.f4_hz),
    ]
    if math.isfinite(w.f5_hz):
        w5, w6 = 2 * np.pi * w.f5_hz, 2 * np.pi * w.f6_hz
        rows.append(_bilinear_section((1.0, w5 / w.q5, w5 * w5), (1.0, w6 / w.q6, w6 * w6), fs_hz,
                                      math.sqrt(w.f5_hz * w.f6_hz)))
    sos = np.array(rows)
    sos[0, :3] *= w.gain
    return sos


def digital_gain(name: str, freq_hz, fs_hz: float) -> np.ndarray:
    """|W(e^{j 2 pi f / fs})| of the digital filter :func:`weighting_sos` builds for ``fs_hz``."""
    _, h = signal.sosfreqz(weighting_sos(name, fs_hz), worN=np.asarray(freq_hz, float), fs=fs_hz)
    return np.abs(h)


def apply_weighting(accel_m_s2, fs_hz: float, name: str = "Wd") -> np.ndarray:
    """The weighted acceleration [m/s^2] of a uniformly sampled trace.

    The filter starts in its steady state for the first sample (as if the trace had held that
    value before it began), so a constant initial level gives no start-up transient.
    """
    x = np.asarray(accel_m_s2, float)
    if not fs_hz >= MIN_SAMPLE_RATE_HZ:
        weighting_sos(name, fs_hz)  # raises the one-line error
    up = max(1, math.ceil(FILTER_RATE_HZ / fs_hz - 1e-9))
    xf = signal.resample_poly(x, up, 1, padtype="line") if up > 1 else x
    sos = weighting_sos(name, fs_hz * up)
    zi = signal.sosfilt_zi(sos) * xf[0]
    y, _ = signal.sosfilt(sos, xf, zi=zi)
    return y[::up] if up > 1 else y
