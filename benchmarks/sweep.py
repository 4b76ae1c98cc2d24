"""Sweep throughput: N runs of case 3 (50 s, dt = 1e-3, observer input "applied", continuous)
with random plant errors (sweeps/benchmark_case3.toml), metrics only, on all cores.

Prints ``runs: N``, ``wall_s: X`` (the whole sweep: worker start-up, runs, Parquet writes) and,
as its last line, ``sweep_realtime_factor: Y`` (simulated seconds of all runs per wall second).

Run: ``python benchmarks/sweep.py [--runs 1000] [--backend local|dask] [--workers W]``.
"""

from __future__ import annotations

import argparse
import os
import re
import tempfile
import time
from pathlib import Path

SPEC = Path(__file__).resolve().parents[1] / "sweeps" / "benchmark_case3.toml"


def main() -> None:
    from heli2dof.analysis.sweep import default_workers, execute, parse_spec

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=1000)
    ap.add_argument("--backend", choices=("local", "dask"), default="local")
    ap.add_argument("--workers", type=int, default=None)
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        spec_path = Path(tmp) / "benchmark.toml"
        spec_path.write_text(re.sub(r"(?m)^samples = \d+", f"samples = {a.runs}", SPEC.read_text()))
        spec = parse_spec(spec_path)
        sc = spec.base_scenario
        assert sc["duration"] == 50.0 and sc["dt"] == 1e-3 and sc["controller"]["do_input"] == "applied"
        workers = a.workers or default_workers()
        import resource

        def cpu():
            return sum(getattr(resource.getrusage(w), f) for w in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN)
                       for f in ("ru_utime", "ru_stime"))

        c0 = cpu()
        t0 = time.perf_counter()
        s = execute(spec, Path(tmp) / "out", backend=a.backend, workers=workers, progress=False)
        wall = time.perf_counter() - t0
        cpu_s = cpu() - c0
        from heli2dof.analysis.sweep import load_table

        t = load_table(Path(tmp) / "out")
        per_run = sum(t.column("wall_time").to_pylist()) / t.num_rows
    simulated = s.total * sc["duration"]
    print(f"backend: {a.backend}, workers: {workers}; statuses: {s.statuses}")
    print(f"per-run wall time inside a worker (simulate + metrics + claims): mean {per_run:.4f} s "
          f"({sc['duration'] / per_run:.0f}x real time per worker)")
    print(f"cpu_s (all processes, reaped workers included): {cpu_s:.1f}; simulated seconds per CPU second: "
          f"{simulated / cpu_s:.0f}; load average at the end: {os.getloadavg()[0]:.2f}")
    print(f"runs: {s.total}")
    print(f"wall_s: {wall:.2f}")
    print(f"sweep_realtime_factor: {simulated / wall:.1f}")


if __name__ == "__main__":
    main()
