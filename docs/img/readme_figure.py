"""Draw docs/img/start_launch.png (the README figure) from two ``simulate --csv`` files.

    dct-mount-sim simulate start --csv out/start.csv
    dct-mount-sim simulate start --no-mount --csv out/start_rigid.csv
    python docs/img/readme_figure.py out/start.csv out/start_rigid.csv docs/img/start_launch.png
"""

from __future__ import annotations

import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

RPM = 30.0 / np.pi
EVENTS = {"launch": (0.5, 1.5), "launch_lock": (1.5, 2.5)}  # config/scenarios/start.yaml


def load(path: str) -> dict:
    with open(path) as f:
        names = [h.split(" [")[0] for h in f.readline().strip().split(",")]
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    return {n: data[:, i] for i, n in enumerate(names)}


def main(mount_csv: str, rigid_csv: str, out: str) -> None:
    m, r = load(mount_csv), load(rigid_csv)
    fig, ax = plt.subplots(3, 1, figsize=(8, 7.2), sharex=True, dpi=90)
    for a in ax:
        for i, (t0, t1) in enumerate(EVENTS.values()):
            a.axvspan(t0, t1, color=("#f2f2f2", "#e6e6e6")[i], zorder=0)
        a.grid(alpha=0.3)
    for name in EVENTS:
        ax[0].text(np.mean(EVENTS[name]), 1.02, name, transform=ax[0].get_xaxis_transform(), ha="center", fontsize=9)
    ax[0].plot(r["time_s"], r["jerk_m_s3"], color="#ff7f0e", lw=0.8, label="rigid powertrain (--no-mount)")
    ax[0].plot(m["time_s"], m["jerk_m_s3"], color="#1f77b4", lw=0.8, label="on the 6-DOF mount")
    ax[0].set_ylabel("jerk [m/s³]")
    ax[0].legend(loc="upper left", fontsize=8)
    ax[1].plot(m["time_s"], m["engine_speed_rad_s"] * RPM, color="#d62728", lw=1, label="engine")
    ax[1].plot(m["time_s"], m["clutch1_disc_speed_rad_s"] * RPM, color="#1f77b4", lw=1, label="clutch 1 disc")
    ax[1].set_ylabel("speed [rpm]")
    ax[1].legend(loc="upper left", fontsize=8)
    for name, c in (("left", "#1f77b4"), ("right", "#ff7f0e"), ("rear", "#2ca02c")):
        ax[2].plot(m["time_s"], m[f"mount_{name}_fx_n"], color=c, lw=0.8, label=f"{name} mount Fx")
    ax[2].set_ylabel("mount force [N]")
    ax[2].set_xlabel("time [s]")
    ax[2].legend(loc="upper left", fontsize=8)
    fig.suptitle("start scenario: launch in first gear (dct-mount-sim simulate start)", fontsize=11)
    fig.tight_layout()
    fig.savefig(out)


if __name__ == "__main__":
    main(*sys.argv[1:4])
