"""The continuous lane loop alone, in CPU time (issue 23): the whole-loop figure the speed page quotes.

A batch of ``--runs`` runs of benchmarks/ensemble.py's work unit (case 3, observer fed the
applied input, RK4 at dt = 1e-3) is started by :func:`heli2dof.sim.ensemble.simulate_batch`
itself: the arguments of its first call of
:func:`heli2dof.sim.ensemble_loop.integrate_continuous_lanes` are kept (copied as they were at the
call), and that compiled call is then timed over the first ``--steps`` steps on fresh copies of
them, ``--repeat`` times. Prints:

* ``lane_loop_ns_per_run_step``: the best round's CPU time of the thread per run and step;
* ``lane_loop_realtime_factor_per_cpu_second``: the same as simulated seconds per CPU second;
* the rounds' spread and the load average.

CPU time of the thread (``time.thread_time``), not wall time: on a shared machine it moves far
less with the load than any wall-time line, so that two trees run one after the other (interleaved,
several pairs) can be told apart by a few per cent. It leaves out what a batch does around the
kernel (composing the runs, streaming the rows to the metrics): ``benchmarks/ensemble.py`` has
those.

Run: ``python benchmarks/lane_loop.py [--runs 16] [--steps 1000] [--repeat 9]``.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from ensemble import BenchmarkError, work_unit_scenarios  # noqa: E402  (benchmarks/ is no package)


def _copy(a):
    """A deep copy of one argument of the kernel (arrays, tuples of arrays, the rest as is)."""
    if isinstance(a, np.ndarray):
        return a.copy()
    if isinstance(a, tuple):
        return tuple(_copy(b) for b in a)
    return a


def captured_call(runs: int, steps: int) -> dict:
    """The arguments of simulate_batch's first lane-kernel call on ``runs`` work-unit runs by the
    kernel's parameter names, as they were when it was made, set to run from step 0 to ``steps``
    (its record buffer sized for them)."""
    import inspect

    import heli2dof.sim.ensemble_loop as lanes
    from heli2dof.sim.ensemble import simulate_batch
    from heli2dof.sim.metrics import MetricsAccumulator

    scenarios = work_unit_scenarios(runs, duration=max(2.0, 2 * steps * 1e-3))
    kept: list = []
    kernel = lanes.integrate_continuous_lanes

    def keep(*args):
        if not kept:
            kept.extend(_copy(a) for a in args)
        return kernel(*args)

    lanes.integrate_continuous_lanes = keep  # simulate_batch imports it from the module when it runs
    try:
        simulate_batch(scenarios, on_rows=[MetricsAccumulator(sc) for sc in scenarios])
    finally:
        lanes.integrate_continuous_lanes = kernel
    if not kept:
        raise BenchmarkError("simulate_batch did not call the continuous lane kernel")
    call = dict(zip(inspect.signature(kernel.py_func).parameters, kept))  # the runs last 2 * steps or more
    call.update(i_start=0, i_stop=steps, row0=0,
                rec=np.zeros((steps // call["record_every"] + 2, *call["rec"].shape[1:])))
    return call


def time_rounds(call: dict, repeat: int) -> list[float]:
    """CPU seconds of the thread of each of ``repeat`` calls of the kernel on fresh copies of ``call``."""
    from heli2dof.sim.ensemble_loop import integrate_continuous_lanes

    integrate_continuous_lanes(*_copy(tuple(call.values())))  # a first round, not timed: the caches warm
    out = []
    for _ in range(repeat):
        fresh = _copy(tuple(call.values()))
        t0 = time.thread_time()
        integrate_continuous_lanes(*fresh)
        out.append(time.thread_time() - t0)
    return out


def main(argv=None) -> int:
    from heli2dof.sim.ensemble import LANES

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=LANES, help=f"runs in the batch (1-{LANES}, default {LANES})")
    ap.add_argument("--steps", type=int, default=1000, help="steps timed (default 1000)")
    ap.add_argument("--repeat", type=int, default=9, help="rounds, the best printed (default 9)")
    a = ap.parse_args(argv)
    if not 1 <= a.runs <= LANES or a.steps < 1 or a.repeat < 1:
        print(f"lane_loop.py: --runs must be 1-{LANES} (the compiled lane width), --steps and --repeat >= 1; "
              f"got --runs {a.runs}, --steps {a.steps}, --repeat {a.repeat}", file=sys.stderr)
        return 2
    try:
        call = captured_call(a.runs, a.steps)
    except BenchmarkError as exc:
        print(f"lane_loop.py: {exc}", file=sys.stderr)
        return 2
    print(f"load average at the start: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    rounds = time_rounds(call, a.repeat)
    best = min(rounds)
    dt = call["dt"]
    print(f"  {a.runs} runs x {a.steps} steps of the continuous lane loop, CPU time of the thread, best of "
          f"{a.repeat}: {best:.4f} s (rounds {min(rounds):.4f}-{max(rounds):.4f} s)")
    print(f"lane_loop_ns_per_run_step: {best / a.steps / a.runs * 1e9:.1f}")
    print(f"lane_loop_realtime_factor_per_cpu_second: {a.steps * dt * a.runs / best:.0f}")
    print(f"load average at the end: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
