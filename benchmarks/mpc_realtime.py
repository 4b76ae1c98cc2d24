"""Per-solve times of the real-time MPC (``mpc.method = "rti"``) at 50 Hz and 500 Hz, with the
IPOPT MPC at 50 Hz as the anchor, in one run.

Each controller runs one closed loop of ``--scenario`` (default case1_fair, ``--duration``
seconds, default its full 50 s) and every solve is timed: the whole solve (what the loop
waits for), the solver's own share (RTI: the ``daqp.solve`` calls; IPOPT: its wall time
less CasADi's evaluations), the prediction model's evaluation (RTI: the rollout, its stage
Jacobians and the condensing; IPOPT: the NLP's functions and derivatives), and the rest
(Python: the preview parameters, for RTI the QP's assembly). Printed: p50, p99 and max over every solve of the run
(the first solve included: RTI iterates it to convergence), the share of solves over the
period, and the load average of the machine before and after, because the machine may be
shared: a p99 measured while other jobs run includes their preemptions.

Where the tail comes from, three more figures per solve:

* **CPU time** of the solve (``time.thread_time``, this thread's own): the work itself. A
  wall time far above it is time the thread was not running (preempted by other processes,
  or waiting), which no change to the controller can remove;
* **the first solve** apart: RTI iterates it to convergence (a warm-up by design, up to
  ``mpc.max_iter`` QPs), so the figures "after the first" are the real-time iterations;
* **garbage collections** that ran inside a solve (``gc.callbacks``), and with ``--gc-off`` the
  same run with the collector frozen and disabled around the loop (``gc.freeze(); gc.disable()``),
  to show whether collection pauses matter.

Run: ``python benchmarks/mpc_realtime.py [--scenario case1_fair] [--duration 50] [--gc-off]
[--only-rti]``.
"""

from __future__ import annotations

import argparse
import gc
import os
import time

import numpy as np


def _row(label: str, a, period: float | None = None) -> str:
    a = 1e3 * np.asarray(a, dtype=float)
    over = "" if period is None else f"  over {1e3 * period:.0f} ms: {np.mean(a > 1e3 * period):.2%}"
    return (f"  {label:<24} p50 {np.percentile(a, 50):7.3f}  p99 {np.percentile(a, 99):7.3f}  "
            f"max {a.max():7.3f} ms{over}")


class _Timed:
    """Wraps a controller's ``_solve``: the CPU time of each solve and the collections inside it."""

    def __init__(self, c):
        self.cpu: list[float] = []
        self.gc_in_solve = 0
        self._inside = False
        inner = c._solve

        def solve(obs):
            self._inside = True
            t0 = time.thread_time()
            inner(obs)
            self.cpu.append(time.thread_time() - t0)
            self._inside = False

        c._solve = solve
        gc.callbacks.append(self._on_gc)

    def _on_gc(self, phase, info) -> None:
        if phase == "start" and self._inside:
            self.gc_in_solve += 1

    def close(self) -> None:
        gc.callbacks.remove(self._on_gc)


def main(argv=None) -> None:
    from heli2dof import load_scenario, override
    from heli2dof.controllers.registry import mpc_controller
    from heli2dof.sim.simulate import as_sampled, simulate_python

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="case1_fair")
    ap.add_argument("--duration", type=float, default=None)
    ap.add_argument("--gc-off", action="store_true", help="freeze and disable the garbage collector around each run")
    ap.add_argument("--only-rti", action="store_true", help="leave out the IPOPT anchor")
    args = ap.parse_args(argv)
    base = load_scenario(args.scenario)
    if args.duration is not None:
        base = override(base, {"duration": args.duration})
    print(f"{args.scenario}, {base.duration:g} s; load average before: "
          + " ".join(f"{x:.2f}" for x in os.getloadavg()) + f" on {os.cpu_count()} cores")
    runs = [("RTI at 50 Hz", {"mpc.method": "rti"}), ("RTI at 500 Hz", {"mpc.method": "rti", "mpc.rate": 500.0})]
    if not args.only_rti:
        runs.append(("IPOPT at 50 Hz (anchor)", {"mpc.method": "ipopt"}))
    for label, keys in runs:
        sc = as_sampled(override(base, {"controller.law": "mpc", **keys}))
        c = mpc_controller(sc)
        timed = _Timed(c)
        if args.gc_off:
            gc.collect()
            gc.freeze()
            gc.disable()
        try:
            r = simulate_python(sc, c, name="mpc")
        finally:
            if args.gc_off:
                gc.enable()
                gc.unfreeze()
            timed.close()
        total = np.asarray(c.solve_times)
        solver = np.asarray(c.solver_times)
        period = 1.0 / sc.mpc.rate
        print(f"{label}{' (gc off)' if args.gc_off else ''}: {total.size} solves, {c.fallbacks} fallbacks, status "
              f"{r.status}; first solve {1e3 * total[0]:.2f} ms; {timed.gc_in_solve} collections inside a solve")
        print(_row("whole solve", total, period))
        print(_row("whole, after the first", total[1:], period))
        print(_row("CPU time of the solve", timed.cpu))
        print(_row("CPU, after the first", timed.cpu[1:]))
        print(_row("solver (QP / IPOPT)", solver))
        model = np.asarray(c.model_times)
        print(_row("model (CasADi evals)", model))
        print(_row("Python (rest)", total - solver - model))
    print("load average after: " + " ".join(f"{x:.2f}" for x in os.getloadavg())
          + " (a load above the core count means the machine was shared while this ran)")


if __name__ == "__main__":
    main()
