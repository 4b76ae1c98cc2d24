"""Real-time timing on the digital twin: deadline misses, jitter and compute per law at 500 Hz and 1 kHz.

Runs the bare sleep-then-spin loopback UDP round trip (the anchor: what this machine's scheduler
allows, measured in the same run) and then the proposed law, PID, LQR and the MPC on case1_fair
against the twin process (the configurations of docs/RIG.md), and prints one line each, then the
machine's load average. Goals (issue 20, idle machine): 500 Hz misses <= 0.1 % and jitter p99 <=
100 us; 1 kHz misses <= 1 %.

Run: ``python benchmarks/rig.py [SECONDS]`` (default 4 s per configuration).
"""

from __future__ import annotations

import os
import sys


def main() -> None:
    from heli2dof.reports.rig import CONTROLLERS, RATES, rig_scenario, run_twin
    from heli2dof.rig.anchor import round_trip_loop

    seconds = float(sys.argv[1]) if len(sys.argv) > 1 else 4.0
    print(f"load average before: {os.getloadavg()[0]:.2f} (2 cores)")

    def line(name, rate, t):
        print(f"{name:<8} {rate:>6g} Hz  misses {100 * t['deadline_miss_fraction']:7.3f} %  skipped {t['skipped_periods']:>5}  "
              f"jitter p50 {1e6 * t['jitter_p50_s']:7.0f} us  p99 {1e6 * t['jitter_p99_s']:7.0f} us  "
              f"compute p99 {1e6 * t['compute_p99_s']:7.0f} us", flush=True)

    for rate in RATES:
        line("anchor", rate, round_trip_loop(rate, seconds))
    for ctl in CONTROLLERS:
        for rate in RATES:
            line(ctl, rate, run_twin(rig_scenario(ctl, rate, seconds)).timing)
    print(f"load average after: {os.getloadavg()[0]:.2f} (2 cores)")


if __name__ == "__main__":
    main()
