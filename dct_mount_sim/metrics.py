"""Jerk metrics, the same everywhere (simulate, launch, sweeps, validation).

For each event window ``[t0, t1]`` of a scenario, on the jerk samples inside it:

* ``jerk_amplitude_m_s3`` -- the *maximum fluctuation amplitude*: half the peak-to-peak
  value, ``(max j - min j) / 2``. This is how this project reads the paper's undefined
  "maximum fluctuation amplitude of the jerk" (docs/model.md).
* ``jerk_max_abs_m_s3`` -- ``max |j|``.
* ``jerk_dominant_hz`` -- frequency of the largest peak of the Hann-windowed spectrum of the
  de-meaned jerk, above ``min_hz`` (1 Hz).
* ``jerk_rms_m_s3`` -- RMS of the de-meaned jerk.
"""

from __future__ import annotations

import numpy as np


def window_metrics(time_s: np.ndarray, jerk: np.ndarray, t0: float, t1: float, min_hz: float = 1.0) -> dict:
    """Metrics of one window; raises ValueError when fewer than 4 samples fall inside."""
    sel = (time_s >= t0) & (time_s <= t1)
    j = np.asarray(jerk)[sel]
    t = np.asarray(time_s)[sel]
    if j.size < 4:
        raise ValueError(f"window [{t0}, {t1}] s holds {j.size} samples; need at least 4")
    dt = float(np.median(np.diff(t)))
    jm = j - j.mean()
    spec = np.abs(np.fft.rfft(jm * np.hanning(j.size)))
    freqs = np.fft.rfftfreq(j.size, dt)
    band = freqs >= min_hz
    dom = float(freqs[band][np.argmax(spec[band])]) if band.any() else 0.0
    return {
        "jerk_amplitude_m_s3": float(0.5 * (j.max() - j.min())),
        "jerk_max_abs_m_s3": float(np.abs(j).max()),
        "jerk_dominant_hz": dom,
        "jerk_rms_m_s3": float(np.sqrt(np.mean(jm * jm))),
    }


def compute_metrics(time_s, jerk, events) -> dict:
    """Metrics for each event window.

    Parameters
    ----------
    time_s, jerk : array (n,)
    events : iterable of (name, t0, t1), or a Scenario (its ``events`` are used)
    """
    ev = getattr(events, "events", events)
    return {name: window_metrics(np.asarray(time_s), np.asarray(jerk), t0, t1) for name, t0, t1 in ev}


def format_table(metrics: dict, title: str = "") -> str:
    """Plain-text table of a metrics dict (one row per window)."""
    cols = ("jerk_amplitude_m_s3", "jerk_max_abs_m_s3", "jerk_dominant_hz", "jerk_rms_m_s3")
    heads = ("window", "amplitude [m/s^3]", "max |jerk| [m/s^3]", "dominant [Hz]", "rms [m/s^3]")
    rows = [[name] + [f"{m[c]:.3f}" for c in cols] for name, m in metrics.items()]
    widths = [max(len(h), *(len(r[i]) for r in rows)) if rows else len(h) for i, h in enumerate(heads)]
    lines = [title] if title else []
    lines.append("  ".join(h.ljust(w) for h, w in zip(heads, widths, strict=True)))
    lines.append("  ".join("-" * w for w in widths))
    for r in rows:
        lines.append("  ".join(v.ljust(w) for v, w in zip(r, widths, strict=True)))
    return "\n".join(lines)
