"""Closed-loop speed: case 3 of Section IV, 50 s at dt = 1e-3, observer input "applied".

Prints the cold-start time of a fresh process with a warm on-disk numba cache, the same
work in the sampled loop at 1 kHz with the sensor off (``sampled_realtime_factor: Y``),
then, as its last line, the continuous loop's ``realtime_factor: X`` (simulated seconds
per wall-clock second, best of several runs after a warm-up).

Run: ``make bench`` (or ``python benchmarks/closed_loop.py``).
"""

from __future__ import annotations

import os
import subprocess
import sys
import time

COLD = (
    "import time; t0 = time.perf_counter();"
    "from heli2dof import simulate, scenario;"
    "sc = scenario.load('case3', ['controller.do_input=\"applied\"', 'duration=0.01']);"
    "simulate(sc); print(time.perf_counter() - t0)"
)


def main() -> None:
    from heli2dof import override, scenario, simulate

    sc = scenario.load("case3", ['controller.do_input="applied"'])
    assert sc.duration == 50.0 and sc.dt == 1e-3 and sc.loop.mode == "continuous"
    sampled = override(sc, {"loop.mode": "sampled", "loop.rate": 1000.0})
    simulate(sc)  # warm-up: compiles or loads the cache
    simulate(sampled)
    cold = [float(subprocess.run([sys.executable, "-c", COLD], capture_output=True, text=True, check=True,
                                 env=os.environ).stdout) for _ in range(3)]
    walls = []
    for _ in range(7):
        t0 = time.perf_counter()
        r = simulate(sc)
        walls.append(time.perf_counter() - t0)
    best = min(walls)
    swalls = []
    for _ in range(7):
        t0 = time.perf_counter()
        rs = simulate(sampled)
        swalls.append(time.perf_counter() - t0)
    print(f"scenario: case3, observer input applied, {sc.duration:g} s at dt = {sc.dt:g} "
          f"({sc.n_steps} RK4 steps, {4 * sc.n_steps} right-hand-side evaluations), status {r.status}")
    print(f"cold_start_s (fresh process, warm cache, import + load + 10 ms run): min {min(cold):.3f}, "
          f"max {max(cold):.3f}")
    print(f"wall_s per run: best {best:.4f}, median {sorted(walls)[len(walls) // 2]:.4f}")
    print(f"ns per right-hand-side evaluation: {best / (4 * sc.n_steps) * 1e9:.0f}")
    print(f"sampled (1 kHz ZOH, ideal sensor), status {rs.status}: wall_s best {min(swalls):.4f}, "
          f"median {sorted(swalls)[len(swalls) // 2]:.4f}")
    print(f"sampled_realtime_factor: {sc.duration / min(swalls):.1f}")
    print(f"realtime_factor: {sc.duration / best:.1f}")


if __name__ == "__main__":
    main()
