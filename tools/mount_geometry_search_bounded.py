#!/usr/bin/env python3
"""Stage 1 of the 2026-12-15 launch-jerk calibration (docs/studies.md, "Calibration record").

Like tools/mount_geometry_search.py (maximise the linear |body jerk / housing moment| at F0 Hz,
mount dampings x CSCALE, every mount within 0.6 m of the CG, Table A2 stiffnesses untouched),
but with every mount natural frequency kept inside [FLO, FHI] Hz (penalty), so that the
plausibility bound holds. Differential evolution, seed 1: deterministic.

    PYTHONPATH=. python tools/mount_geometry_search_bounded.py F0 FLO FHI [CSCALE]
"""
import os
import sys

import numpy as np
from scipy.linalg import eigh
from scipy.optimize import differential_evolution

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from mount_geometry_search import HI, LO, MASS, jerk_per_housing_moment, matrices, unpack  # noqa: E402

from dct_mount_sim.physics import mounts as mm  # noqa: E402


def main():
    f0, flo, fhi = (float(a) for a in sys.argv[1:4])
    cs = float(sys.argv[4]) if len(sys.argv) > 4 else 0.5

    def cost(x):
        pos, ori = unpack(x)
        pen = 100.0 * np.sum(np.clip(np.linalg.norm(pos, axis=1) - 0.6, 0, None))
        kk, cc = matrices(pos, ori, 1.0, cs)
        fr = np.sqrt(np.clip(eigh(kk, MASS, eigvals_only=True), 0, None)) / (2 * np.pi)
        pen += 10.0 * (max(0.0, flo - fr[0]) + max(0.0, fr[-1] - fhi))
        return -np.log(jerk_per_housing_moment(kk, cc, [f0])[0]) + pen

    r = differential_evolution(cost, list(zip(LO, HI, strict=True)), seed=1, maxiter=80, popsize=12, tol=1e-7,
                               polish=False)
    pos, ori = unpack(r.x)
    kk, _ = matrices(pos, ori)
    modes = np.sqrt(np.clip(eigh(kk, MASS, eigvals_only=True), 0, None)) / (2 * np.pi)
    print(f"F0 {f0} Hz, modes in [{flo}, {fhi}]: cost {r.fun:.3f}; modes {np.round(modes, 2).tolist()} Hz; "
          f"|p| {np.round(np.linalg.norm(pos, axis=1), 3).tolist()} m")
    print(" ".join(f"mount.{n}.position_m=[{','.join(f'{v:.3f}' for v in pos[i])}] "
                   f"mount.{n}.orientation_rad=[{','.join(f'{v:.3f}' for v in ori[i])}]"
                   for i, n in enumerate(mm.MOUNT_NAMES)))


if __name__ == "__main__":
    main()
