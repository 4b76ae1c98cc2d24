"""Overhead of a Python controller in the sampled loop: case 3, 50 s, 1 kHz, a controller that
returns zeros.

Prints the wall time per control period with the Python controller, the same scenario's
compiled sampled loop per period (plant, sensor, recording: the work that is not overhead),
the real-time factor, and last ``python_controller_us_per_step: X``, the difference to the
compiled sampled loop with the PID law (whose own cost is tens of ns): what calling Python
once per period costs (best of several runs after a warm-up).

Run: ``python benchmarks/python_controller.py``.
"""

from __future__ import annotations

import math

import time


class Zero:
    """The trivial controller: zeros, whatever it sees."""

    def __init__(self, scenario):
        pass

    def step(self, obs):
        return (0.0, 0.0)


def _best(f, n=5):
    walls = []
    for _ in range(n):
        t0 = time.perf_counter()
        r = f()
        walls.append(time.perf_counter() - t0)
    return min(walls), r


def main() -> None:
    from heli2dof import override, scenario, simulate

    # The zero-volt controller lets the body fall past vertical: without the rig's range check the
    # run goes on for every period, which is what this overhead figure needs.
    sc = override(scenario.load("case3", ['controller.do_input="applied"']),
                  {"loop.mode": "sampled", "loop.rate": 1000.0, "plant.pitch_range": [-math.inf, math.inf],
                   "plant.yaw_range": [-math.inf, math.inf]})
    periods = sc.n_steps // sc.substeps
    simulate(override(sc, {"duration": 0.1}), controller=Zero)  # warm-up
    py, r = _best(lambda: simulate(sc, controller=Zero))
    pid = override(sc, {"controller.law": "pid"})  # the cheapest compiled law: ~the plant's own cost
    simulate(override(pid, {"duration": 0.1}))
    compiled, rc = _best(lambda: simulate(pid))
    if r.status != "completed" or rc.status != "completed":  # a run cut short would make the figure meaningless
        raise SystemExit(f"benchmark runs did not complete: {r.status}, {rc.status}")
    print(f"scenario: case3, {sc.duration:g} s, loop.rate {sc.loop.rate:g} Hz ({periods} periods), status {r.status}")
    print(f"python controller: {py / periods * 1e6:.2f} us per period, realtime_factor {sc.duration / py:.1f}")
    print(f"compiled sampled loop with the PID law (plant, sensor, recording): {compiled / periods * 1e6:.2f} us "
          "per period")
    print(f"python_controller_us_per_step: {(py - compiled) / periods * 1e6:.2f}")


if __name__ == "__main__":
    main()
