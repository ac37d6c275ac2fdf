"""Lockstep throughput of the ROS node set (prints figures; not a timed test).

Runs the launcher (:func:`dct_mount_sim.launch.start`) free-running (rtf 0) at the configured
communication step (1 ms by default) in several layouts and reports ticks per wall second of
the lockstep phase (from sim_clock's summary: first grant to last tick), i.e. without process
start-up:

* ``real``: the real units (physics) in the default layout, with and without recording;
* ``floor``: the physics-free testing units (same nodes, ports, sizes, topics), the
  middleware floor of the same topology;
* the defaults' contributions (human bursts, ``SCHED_BATCH``, lead and /clock period) one at a
  time, and all of them off (the untuned settings: normal scheduling, lead 50, /clock every 10
  ticks, no bursts);
* single-process variants, the clock-gated variant (``lead_ticks = clock_period_ticks = 1``,
  two message hops per tick) and, with ``--loops``, the executor-based wait loops.

With ``--layouts per-node,single,...`` it runs only the layout table instead: for each
``launch --layout`` (which nodes share a process), the real units and the testing units (the
middleware floor of the same layout), with and without recording, interleaved round by round,
and prints them side by side with the real / floor ratio and the CPU per tick; with
``--controller`` also the real units with one outside controller process attached
(``without shift_controller`` and ``examples/minimal_controller.py`` on ``dct_mount_sim.client``).

Usage::

    .venv/bin/python benchmarks/bench_lockstep.py [--duration 2.0] [--repeat 3] [--quick] [--loops]
    .venv/bin/python benchmarks/bench_lockstep.py --layouts per-node,single,plant-control,units-clock
    .venv/bin/python benchmarks/bench_lockstep.py --layouts per-node,plant-clock --controller --no-record-cases

The machine is shared and noisy: each case runs ``--repeat`` times and the best and median
figures are printed. Real time at 1 ms is 1000 ticks/s.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from dct_mount_sim.launch import LaunchError, start  # noqa: E402

TESTING = "dct_mount_sim.testing.units"


_BASELINE: dict = {}


def _launch(scenario, backend, duration, record, domain, kw):
    with tempfile.TemporaryDirectory(prefix="bench_lockstep_") as tmp:
        h = start(scenario, backend=backend, overrides=[f"scenario.duration_s={duration}"], rtf=0.0,
                  record=record, record_dir=os.path.join(tmp, "bag") if record else None,
                  domain_id=domain, timeout_s=60.0, **kw)
        rc = h.wait(timeout=600)
        if rc is None:
            h.stop()
        return rc, h


def run_case(label: str, repeat: int, duration: float, domain: int, backend: str = "dct_mount_sim",
             record: bool = False, **kw) -> dict:
    """Run one case ``repeat`` times; print and return best / median ticks per second.

    Also prints the CPU time per tick of all processes together (ms), from the difference to a
    1-tick run of the same layout (start-up and shutdown cancel out): less sensitive to other
    load on the machine than ticks per second.
    """
    scenario = "start" if backend == "dct_mount_sim" else "dummy"
    rates, rtfs, cpus = [], [], []
    key = (backend, record, tuple(sorted(kw.items())))
    try:
        if key not in _BASELINE:
            rc, h = _launch(scenario, backend, 0.001, record, domain, kw)
            _BASELINE[key] = (sum(h.result["cpu_s"].values()), h.n_ticks) if rc == 0 else None
        for _ in range(repeat):
            rc, h = _launch(scenario, backend, duration, record, domain, kw)
            if rc != 0:
                print(f"{label:<64} FAILED: {h.error}", flush=True)
                return {"label": label, "best": 0.0, "median": 0.0}
            rates.append(float(h.result.get("ticks_per_s") or 0.0))
            rtfs.append(float(h.result.get("rtf") or 0.0))
            base = _BASELINE.get(key)
            if base:
                cpus.append((sum(h.result["cpu_s"].values()) - base[0]) / max(h.n_ticks - base[1], 1) * 1e3)
    except LaunchError as exc:
        print(f"{label:<64} FAILED: {exc}", flush=True)
        return {"label": label, "best": 0.0, "median": 0.0}
    best, med = max(rates), statistics.median(rates)
    cpu = f"  CPU {statistics.median(cpus):.2f} ms/tick" if cpus else ""
    print(f"{label:<64} best {best:6.0f} ticks/s  median {med:6.0f}  (rtf best {max(rtfs):.2f}){cpu}", flush=True)
    return {"label": label, "best": best, "median": med}


def _launch_with_controller(duration, record, domain, kw):
    """A launch without the built-in shift controller, with examples/minimal_controller.py (on
    dct_mount_sim.client) as the outside controller process; (rc, handle, controller CPU s)."""
    import subprocess

    from dct_mount_sim.launch.supervisor import child_env

    example = os.path.join(os.path.dirname(__file__), "..", "examples", "minimal_controller.py")
    with tempfile.TemporaryDirectory(prefix="bench_lockstep_") as tmp:
        h = start("start", overrides=[f"scenario.duration_s={duration}"], rtf=0.0, record=record,
                  record_dir=os.path.join(tmp, "bag") if record else None, domain_id=domain, timeout_s=60.0,
                  without=("shift_controller",), **kw)
        ctrl = subprocess.Popen([sys.executable, example, f"scenario.duration_s={duration}"],
                                env=child_env(domain, "localhost"), stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL)
        rc = h.wait(timeout=600)
        if rc is None:
            h.stop()
        usage, deadline = None, time.monotonic() + (5.0 if rc != 0 else 30.0)
        while usage is None:
            pid, status, ru = os.wait4(ctrl.pid, os.WNOHANG)
            if pid:
                usage, ctrl.returncode = ru, os.waitstatus_to_exitcode(status)
            elif time.monotonic() > deadline:
                ctrl.kill()
                deadline = float("inf")
            else:
                time.sleep(0.05)
        if ctrl.returncode != 0 and rc == 0:
            rc = 1
        return rc, h, usage.ru_utime + usage.ru_stime


def layout_table(args) -> int:
    """Each layout against the floor of the same layout, side by side in one run (interleaved);
    with ``--controller`` also each layout's real units with an outside controller process."""
    layouts = args.layouts.split(",")
    records = (True,) if args.no_record_cases else (True, False)
    kinds = ("dct_mount_sim", TESTING) + (("controller",) if args.controller else ())
    cases = [(lay, rec, be) for rec in records for lay in layouts for be in kinds]
    rates: dict = {c: [] for c in cases}
    cpus: dict = {c: [] for c in cases}
    per_process: dict = {c: {} for c in cases}  # case -> process name -> [CPU ms/tick]
    base: dict = {}
    base_process: dict = {}
    print(f"layout benchmark: {args.duration} s sim per run, 1 ms exchange, free-running, best/median of "
          f"{args.repeat} (interleaved); {os.cpu_count()} CPUs; load {os.getloadavg()[0]:.2f}", flush=True)
    t0 = time.monotonic()

    def one(lay, rec, be, duration):
        if be == "controller":
            rc, h, ctrl_cpu = _launch_with_controller(duration, rec, args.domain_id, {"layout": lay})
        else:
            rc, h = _launch("start" if be == "dct_mount_sim" else "dummy", be, duration, rec, args.domain_id,
                            {"layout": lay})
            ctrl_cpu = 0.0
        return rc, h, sum(h.result.get("cpu_s", {}).values()) + ctrl_cpu if h.result else 0.0

    for _ in range(args.repeat):
        for c in cases:
            lay, rec, be = c
            try:
                if c not in base:  # CPU of a 1-tick run: start-up and shutdown, taken off below
                    rc, h, cpu = one(lay, rec, be, 0.001)
                    base[c] = (cpu, h.n_ticks) if rc == 0 else None
                    base_process[c] = dict(h.result.get("cpu_s", {})) if rc == 0 else {}
                rc, h, cpu = one(lay, rec, be, args.duration)
            except LaunchError as exc:
                print(f"{lay}: {exc}")
                return 2
            if rc != 0:
                print(f"{lay} {'recording' if rec else 'no recording'} {be}: FAILED: {h.error}", flush=True)
                rates[c].append(0.0)
                continue
            if rec and not h.result.get("recording_complete"):
                print(f"{lay} recording {be}: bag incomplete: {h.result.get('recording_missing')}", flush=True)
            rates[c].append(float(h.result.get("ticks_per_s") or 0.0))
            if base.get(c):
                ticks = max(h.n_ticks - base[c][1], 1)
                cpus[c].append((cpu - base[c][0]) / ticks * 1e3)
                for name, v in h.result.get("cpu_s", {}).items():
                    if name in base_process[c]:
                        per_process[c].setdefault(name, []).append((v - base_process[c][name]) / ticks * 1e3)

    def med(c, what):
        v = what[c]
        return statistics.median(v) if v else float("nan")

    ctrl = f" {'+controller best':>16} {'median':>7} {'CPU':>5}" if args.controller else ""
    print(f"\n{'layout':<44} {'rec':<5} {'real best':>9} {'median':>7} {'CPU':>5} {'floor best':>10} "
          f"{'median':>7} {'CPU':>5} {'real/floor':>10}{ctrl}")
    for rec in records:
        for lay in layouts:
            r, f = (lay, rec, "dct_mount_sim"), (lay, rec, TESTING)
            rm, fm = med(r, rates), med(f, rates)
            line = (f"{lay:<44} {str(rec):<5} {max(rates[r]):9.0f} {rm:7.0f} {med(r, cpus):5.2f} "
                    f"{max(rates[f]):10.0f} {fm:7.0f} {med(f, cpus):5.2f} {rm / fm if fm > 0 else float('nan'):10.2f}")
            if args.controller:
                k = (lay, rec, "controller")
                line += f" {max(rates[k]):16.0f} {med(k, rates):7.0f} {med(k, cpus):5.2f}"
            print(line)
    print("ticks/s of the lockstep phase (first grant to last tick); 1000 ticks/s = 1.0x real time at 1 ms; "
          "CPU = ms of CPU per tick of all processes together (median; a 1-tick run of the same case taken off)")
    if args.controller:
        print("+controller: the real units without shift_controller, examples/minimal_controller.py "
              "(dct_mount_sim.client) as an outside process; its CPU is included")
    print("CPU per launched process, ms/tick (median):")
    for c in cases:
        if per_process[c]:
            lay, rec, be = c
            print(f"  {lay} {'recording' if rec else 'no recording'} {'floor' if be == TESTING else be}: "
                  + ", ".join(f"{n} {statistics.median(v):.3f}" for n, v in per_process[c].items()))
    print(f"load average after: {os.getloadavg()[0]:.2f}; total wall time {time.monotonic() - t0:.0f} s")
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--duration", type=float, default=2.0, help="sim seconds per run (default 2.0)")
    ap.add_argument("--repeat", type=int, default=3, help="runs per case (default 3)")
    ap.add_argument("--quick", action="store_true", help="only the headline cases")
    ap.add_argument("--loops", action="store_true", help="also the executor / events wait loops")
    ap.add_argument("--domain-id", type=int, default=100, help="ROS_DOMAIN_ID of the runs (default 100)")
    ap.add_argument("--layouts", default=None, help="comma-separated launch --layout values: the layout table only")
    ap.add_argument("--no-record-cases", action="store_true", help="layout table: only the recorded runs")
    ap.add_argument("--controller", action="store_true",
                    help="layout table: also each layout with an outside controller (examples/minimal_controller.py)")
    args = ap.parse_args(argv)
    if args.layouts:
        return layout_table(args)
    print(f"lockstep benchmark: {args.duration} s sim per run at the configured h_comm_s (1 ms), "
          f"best/median of {args.repeat}; {os.cpu_count()} CPUs; load {os.getloadavg()[0]:.2f}", flush=True)
    t0 = time.monotonic()
    r = lambda label, **kw: run_case(label, args.repeat, args.duration, args.domain_id, **kw)  # noqa: E731
    real_rec = r("real, default layout, recording", record=True)
    floor_rec = r("floor (no physics), default layout, recording", backend=TESTING, record=True)
    real = r("real, default layout, no recording")
    floor = r("floor (no physics), default layout, no recording", backend=TESTING)
    real_sp = r("real, single-process, no recording", single_process=True)
    if not args.quick:
        r("real, single-process, recording", single_process=True, record=True)
        r("real, default layout, recording, human topics every 10 ticks", record=True, human_period_ticks=10)
        r("real, default layout, recording, no human bursts (human_burst_ticks 1)", record=True, human_burst_ticks=1)
        r("real, default layout, recording, normal scheduling (sched other)", record=True, sched="other")
        r("real, default layout, recording, untuned (other, lead 50, /clock 10, no bursts)", record=True,
          sched="other", lead_ticks=50, clock_period_ticks=10, human_burst_ticks=1)
        r("floor, single-process, no recording", backend=TESTING, single_process=True)
        r("floor, default layout, clock-gated (lead 1, /clock every tick)", backend=TESTING, lead_ticks=1,
          clock_period_ticks=1)
        r("floor, default layout, data-driven, /clock every tick (lead 50)", backend=TESTING, clock_period_ticks=1)
        r("real, default layout, clock-gated (lead 1, /clock every tick)", lead_ticks=1, clock_period_ticks=1)
    if args.loops:
        r("floor, default layout, loop=executor (SingleThreadedExecutor)", backend=TESTING, loop="executor")
        r("floor, default layout, loop=events (EventsExecutor)", backend=TESTING, loop="events")
        r("floor, single-process, loop=events (EventsExecutor)", backend=TESTING, single_process=True, loop="events")
    print()
    for a, b in ((real_rec, floor_rec), (real, floor)):
        if b["best"] > 0:
            print(f"ratio {a['label']!r} / {b['label']!r}: {a['best'] / b['best']:.2f} (best), "
                  f"{a['median'] / max(b['median'], 1e-9):.2f} (median)")
    if real["best"] > 0:
        print(f"single-process / default layout (real, no recording): {real_sp['best'] / real['best']:.2f}")
    target = 2000.0
    print(f"target: real, default layout, recording >= {target:.0f} ticks/s (2.0x real time at 1 ms): "
          f"{'met' if real_rec['best'] >= target else 'NOT met'} ({real_rec['best']:.0f} ticks/s best)")
    print(f"total benchmark wall time {time.monotonic() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
