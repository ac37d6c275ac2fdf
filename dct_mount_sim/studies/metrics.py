"""Study-only jerk metrics (the shared ones are in :mod:`dct_mount_sim.metrics`)."""

from __future__ import annotations

import numpy as np

HF_CUTOFF_HZ = 30.0
"""Default cut-off of :func:`jerk_hf_rms`: above the rigid-body mount modes (< 20 Hz) and the
low-frequency driveline shuffle, below the idle firing order (25 Hz) harmonics that matter."""


def jerk_hf_rms(time_s, jerk, t0: float, t1: float, cutoff_hz: float = HF_CUTOFF_HZ) -> float:
    """RMS [m/s^3] of the high-frequency part of the jerk in ``[t0, t1]``.

    The de-meaned jerk samples of the window are transformed (``rfft``, no taper), every
    bin below ``cutoff_hz`` is set to zero, and the RMS of the inverse transform is returned
    (equivalently, by Parseval, the energy of the spectrum at and above the cut-off). This is
    the measure of the paper's Fig. 9d statement "the greater the mount damping, the greater
    the high-frequency fluctuation amplitude of the jerk" (docs/studies.md).
    """
    t = np.asarray(time_s)
    sel = (t >= t0) & (t <= t1)
    j = np.asarray(jerk, float)[sel]
    if j.size < 4:
        raise ValueError(f"window [{t0}, {t1}] s holds {j.size} samples; need at least 4")
    dt = float(np.median(np.diff(t[sel])))
    spec = np.fft.rfft(j - j.mean())
    spec[np.fft.rfftfreq(j.size, dt) < cutoff_hz] = 0.0
    hp = np.fft.irfft(spec, n=j.size)
    return float(np.sqrt(np.mean(hp * hp)))


DETRENDED_MIN_HZ = 3.0
"""Lower edge of :func:`jerk_dominant_detrended_hz`: above the launch's slow jerk trend."""


def jerk_dominant_detrended_hz(time_s, jerk, t0: float, t1: float, min_hz: float = DETRENDED_MIN_HZ,
                               pad: int = 8) -> float:
    """Frequency [Hz] of the largest spectral peak of the jerk fluctuation in ``[t0, t1]``.

    Unlike the shared ``jerk_dominant_hz`` (de-meaned only, peaks above 1 Hz, bin width
    1 / window length), the straight-line trend of the window is removed first, peaks below
    ``min_hz`` are ignored and the Hann-windowed samples are zero-padded ``pad`` times (finer
    peak location). It tracks the oscillation the mount adds rather than the launch's
    slow rise of the jerk.
    """
    t = np.asarray(time_s)
    sel = (t >= t0) & (t <= t1)
    j = np.asarray(jerk, float)[sel]
    ts = t[sel]
    if j.size < 8:
        raise ValueError(f"window [{t0}, {t1}] s holds {j.size} samples; need at least 8")
    dt = float(np.median(np.diff(ts)))
    coef = np.polyfit(ts - ts[0], j, 1)
    r = j - np.polyval(coef, ts - ts[0])
    n = pad * j.size
    spec = np.abs(np.fft.rfft(r * np.hanning(j.size), n=n))
    freqs = np.fft.rfftfreq(n, dt)
    band = freqs >= min_hz
    return float(freqs[band][np.argmax(spec[band])]) if band.any() else 0.0


def extra_window_metrics(time_s, jerk, t0: float, t1: float) -> dict:
    """The study-only metrics of one window: ``jerk_hf_rms_m_s3``, ``jerk_dominant_detrended_hz``."""
    return {"jerk_hf_rms_m_s3": jerk_hf_rms(time_s, jerk, t0, t1),
            "jerk_dominant_detrended_hz": jerk_dominant_detrended_hz(time_s, jerk, t0, t1)}
