"""Co-simulation error against the communication step (prints a table; not a timed test).

For each scenario and mount variant: the jerk metrics of the in-process co-simulation runner at
H = 0.25, 0.5, 1, 2 ms relative to the monolithic solver with the same controller rate. The
monolithic reference steps at 1e-5 s (its default 2e-5 s does not divide 0.25 ms; the two differ
by at most 0.004 %, docs/solver.md), the co-simulation units at their default ``cosim.substep_s``.

    .venv/bin/python benchmarks/bench_cosim_error.py [--quick] [--scenarios start shift tip_in_out]
"""

from __future__ import annotations

import argparse
import sys

from dct_mount_sim.cosim.runner import run_cosim
from dct_mount_sim.metrics import compute_metrics
from dct_mount_sim.params import load_config
from dct_mount_sim.solvers.monolithic import run_monolithic

STEPS = ((2.5e-4, 6), (5e-4, 11), (1e-3, 21), (2e-3, 41))  # (H, waveform samples)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="0.8 s of the start scenario, two steps")
    ap.add_argument("--scenarios", nargs="+", default=["start", "shift", "tip_in_out"])
    args = ap.parse_args(argv)
    steps = STEPS[2:] if args.quick else STEPS
    scenarios = ["start"] if args.quick else args.scenarios
    extra = ["scenario.duration_s=0.8"] if args.quick else []
    print(f"{'scenario':<11} {'mount':<6} {'window':<12} {'H [ms]':>7} {'amp mono':>9} {'amp cosim':>9} "
          f"{'err amp':>8} {'err max':>8}")
    for scen in scenarios:
        for no_mount in (False, True):
            for h, w in steps:
                cfg = load_config(scen, extra + [f"cosim.h_comm_s={h}", f"cosim.waveform_samples={w}",
                                              "solver.step_s=1e-5"],
                                  no_mount=no_mount)
                a = run_monolithic(cfg)
                b = run_cosim(cfg)
                ma = compute_metrics(a.time, a.signals["jerk_m_s3"], cfg.scenario)
                mb = compute_metrics(b.time, b.signals["jerk_m_s3"], cfg.scenario)
                for win in ma:
                    ea = mb[win]["jerk_amplitude_m_s3"] / ma[win]["jerk_amplitude_m_s3"] - 1
                    em = mb[win]["jerk_max_abs_m_s3"] / ma[win]["jerk_max_abs_m_s3"] - 1
                    print(f"{scen:<11} {cfg.mount_mode:<6} {win:<12} {h * 1e3:>7.2f} "
                          f"{ma[win]['jerk_amplitude_m_s3']:>9.3f} {mb[win]['jerk_amplitude_m_s3']:>9.3f} "
                          f"{ea:>+8.2%} {em:>+8.2%}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
