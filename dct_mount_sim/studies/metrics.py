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
    peak location). A peak is a local maximum of the (padded) amplitude spectrum: the flank of
    the slow trend's spectrum at ``min_hz`` is not one. It tracks the oscillation the mount
    adds rather than the launch's slow rise of the jerk. 0.0 if the band holds no peak.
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
    inner = np.arange(1, spec.size - 1)
    peaks = inner[(spec[inner] >= spec[inner - 1]) & (spec[inner] >= spec[inner + 1]) & (freqs[inner] >= min_hz)]
    return float(freqs[peaks[np.argmax(spec[peaks])]]) if peaks.size else 0.0


def first_lock_time_s(time_s, locked, t0: float, t1: float) -> float | None:
    """Time [s] of the first open -> locked transition of a clutch inside ``[t0, t1]``.

    Parameters
    ----------
    time_s, locked : array (n,)
        Sample times and the clutch's lock flag (non-zero = locked).

    Returns
    -------
    float or None
        The first sample time ``t_i`` in the window with ``locked[i]`` set and
        ``locked[i - 1]`` clear; ``None`` when the clutch does not lock in the window.
    """
    t = np.asarray(time_s)
    lk = np.asarray(locked) > 0.5
    rising = np.flatnonzero(lk[1:] & ~lk[:-1]) + 1
    rising = rising[(t[rising] >= t0) & (t[rising] <= t1)]
    return float(t[rising[0]]) if rising.size else None


def extra_window_metrics(time_s, jerk, t0: float, t1: float, clutch1_locked=None) -> dict:
    """The study-only metrics of one window.

    ``jerk_hf_rms_m_s3``, ``jerk_dominant_detrended_hz`` and, when ``clutch1_locked`` is given,
    ``clutch1_lock_time_s`` (:func:`first_lock_time_s`; ``None`` if clutch 1 does not lock in
    the window).
    """
    out = {"jerk_hf_rms_m_s3": jerk_hf_rms(time_s, jerk, t0, t1),
           "jerk_dominant_detrended_hz": jerk_dominant_detrended_hz(time_s, jerk, t0, t1)}
    if clutch1_locked is not None:
        out["clutch1_lock_time_s"] = first_lock_time_s(time_s, clutch1_locked, t0, t1)
    return out
