"""Dask scaling: runs per second of a sweep against workers on a LocalCluster, one run per task
against batches of runs per task.

The workload is sweeps/benchmark_case3.toml (case 3, observer input "applied", dt = 1e-3, every
plant parameter within +-20 %, metrics and claims per run) shortened to ``--duration`` simulated
seconds (default 2 s) and ``--runs`` runs (default 2048): runs this short make the scheduler's
cost per task visible, which is what batches remove. For each number of workers a LocalCluster
of that many processes (one thread each) is started and its workers warmed (heli2dof imported,
the kernels loaded from numba's cache) before the timed sweeps, which go through
``heli2dof.analysis.sweep.execute(..., backend="dask", scheduler=...)`` exactly as
``heli2dof sweep --backend dask --scheduler ADDRESS`` runs them; the figure is the sweep's own
wall time (``SweepSummary.wall_s``: tasks, rows, Parquet writes; not the cluster's start).

The anchor, measured in the same run: the same sweep in this process, one run at a time, no
Dask (``local_runs_per_s workers=1 batch=1``); the figure draws it times min(workers, cores).

Prints ``dask_runs_per_s workers=W batch=B: X`` per point, the load average, and writes
docs/figures/dask_scaling.png (``--figure``; ``--figure ''`` for none).

Run: ``python benchmarks/dask_scaling.py [--runs 2048] [--duration 2] [--workers 1,2,4] [--batches 1,64]``.
"""

from __future__ import annotations

import argparse
import os
import platform
import re
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SPEC = ROOT / "sweeps" / "benchmark_case3.toml"


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return re.sub(r"\s+", " ", line.split(":", 1)[1]).strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def spec_text(runs: int, duration: float) -> str:
    text = re.sub(r"(?m)^samples = \d+", f"samples = {runs}", SPEC.read_text())
    return text.replace("[set]\n", f"[set]\nduration = {duration!r}\n", 1)


def timed_dask(spec, out: Path, workers: int, batch: int) -> tuple[float, int]:
    """Runs per second of ``spec`` on a new LocalCluster of ``workers`` warmed processes, and the
    runs per task the sweep used (``batch``, or less: a quarter of a worker's share at most)."""
    import json
    import logging

    from distributed import Client, LocalCluster

    from heli2dof.analysis.sweep import execute
    from heli2dof.analysis.sweep_run import _worker_init

    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                           scheduler_port=0, silence_logs=logging.ERROR)
    try:
        with Client(cluster) as client:
            # the payload the sweep sends (same folder, so the same worker context): imports, spec, kernels
            payload = {"path": spec.path, "text": spec.text, "sha": spec.sha256, "out": str(out.resolve()),
                       "keep": 0, "batch": batch}
            client.run(_worker_init, payload)
            s = execute(spec, out, backend="dask", scheduler=cluster.scheduler_address, batch=batch, progress=False)
        assert s.complete and s.ran == spec.n_runs, s
        size = json.loads((out / "manifest.json").read_text())["sessions"][-1]["batch"]
        return s.ran / s.wall_s, size
    finally:
        cluster.close()


def figure(path: Path, points: dict, sizes_of: dict, anchor: float, runs: int, duration: float, cores: int,
           load: tuple) -> None:
    from heli2dof.sim.figures import _plt, legend, save

    plt = _plt()
    fig, ax = plt.subplots(figsize=(7.0, 5.0))
    ws = sorted({w for w, _ in points})
    for b in sorted({b for _, b in points}):
        xs = [w for w in ws if (w, b) in points]
        sizes = sorted({sizes_of[w, b] for w in xs})
        ax.plot(xs, [points[w, b] for w in xs], "o-",
                label=f"--batch {b}: tasks of {'/'.join(map(str, sizes))} run{'s' * (sizes != [1])}")
    ax.plot(ws, [anchor * min(w, cores) for w in ws], "k--", lw=1,
            label=f"anchor x min(workers, {cores} cores): one run at a time, no Dask ({anchor:.0f}/s)")
    ax.set_xlabel("Dask workers (processes, one thread each)")
    ax.set_ylabel("runs per second (sweep wall time)")
    ax.set_xticks(ws)
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    legend(ax, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=1, fontsize=8, frameon=False)  # below: no point hidden
    ax.set_title(f"Dask LocalCluster on {platform.node()}: {cpu_model()}, {cores} cores\n"
                 f"{runs} runs of case 3 ({duration:g} s simulated each); load average "
                 f"{load[0]:.1f} / {load[1]:.1f} before / after", fontsize=9)
    save(fig, path.with_suffix(""), formats=("png",))
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=2048)
    ap.add_argument("--duration", type=float, default=2.0, help="simulated seconds per run (default 2)")
    ap.add_argument("--workers", default="1,2,4", help="comma-separated worker counts (default 1,2,4)")
    ap.add_argument("--batches", default="1,64", help="comma-separated runs per task (default 1,64)")
    ap.add_argument("--figure", default=str(ROOT / "docs" / "figures" / "dask_scaling.png"))
    a = ap.parse_args()
    from heli2dof.analysis.sweep import execute, parse_spec

    workers = [int(w) for w in a.workers.split(",")]
    batches = [int(b) for b in a.batches.split(",")]
    cores = len(os.sched_getaffinity(0))
    load0 = os.getloadavg()
    print(f"machine: {platform.node()}, {cpu_model()}, {cores} cores; load average at the start: "
          f"{load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f}")
    print(f"workload: sweeps/benchmark_case3.toml with {a.runs} runs of {a.duration:g} s (instead of 1000 x 50 s)")
    with tempfile.TemporaryDirectory() as tmp:
        p = Path(tmp) / "dask_scaling.toml"
        p.write_text(spec_text(a.runs, a.duration))
        spec = parse_spec(p)
        execute(spec, Path(tmp) / "warm", workers=1, batch=1, max_runs=2, progress=False)  # kernels loaded here
        s = execute(spec, Path(tmp) / "anchor", workers=1, batch=1, progress=False)
        anchor = s.ran / s.wall_s
        print(f"local_runs_per_s workers=1 batch=1: {anchor:.1f}  (anchor: this process, no Dask, no pool)")
        points, sizes = {}, {}
        for w in workers:
            for b in batches:
                t0 = time.perf_counter()
                points[w, b], sizes[w, b] = timed_dask(spec, Path(tmp) / f"w{w}-b{b}", w, b)
                print(f"dask_runs_per_s workers={w} batch={b}: {points[w, b]:.1f}  (tasks of {sizes[w, b]} runs; "
                      f"cluster, warm-up and sweep {time.perf_counter() - t0:.1f} s)", flush=True)
    load1 = os.getloadavg()
    print(f"load average at the end: {load1[0]:.2f} {load1[1]:.2f} {load1[2]:.2f}")
    if a.figure:
        figure(Path(a.figure), points, sizes, anchor, a.runs, a.duration, cores, (load0[0], load1[0]))
        print(f"wrote {a.figure}")


if __name__ == "__main__":
    main()
