"""Ensemble throughput (issue 23): heli2dof's batch of runs beside a hand-written C anchor of the
same work unit, measured in one run.

The work unit: case 3 with the observer fed the applied input (sweeps/benchmark_case3.toml's
base), continuous loop, RK4 at dt = 1e-3, 50 s; the runs are the sweep's first ``--runs``
samples (random +-20 % plant errors), built by heli2dof's own sweep spec code. Prints:

* ``c_scalar_realtime_factor`` (one run at a time, one core), ``c_avx2_lanes_realtime_factor_per_core``
  and, when the CPU has AVX-512, ``c_avx512_lanes_realtime_factor_per_core``: the C anchor of
  benchmarks/anchor/work_unit.c (lanes: runs in the vector lanes, glibc's libmvec), built here
  when a C compiler is present (``CC``, default ``cc``), each checked against heli2dof's runs;
* ``ensemble_realtime_factor_per_core``: :func:`heli2dof.sim.ensemble.simulate_batch` on the runs,
  metrics streamed (one :class:`~heli2dof.sim.metrics.MetricsAccumulator` per run, as a sweep
  does), in this process: runs x 50 s / wall;
* ``one_run_realtime_factor``: the same runs through :func:`~heli2dof.simulate` one by one;
* ``sweep_1000_wall_s`` and ``sweep_1000_realtime_factor``: 1000 x 50 s through the sweep engine
  on all cores (:func:`heli2dof.analysis.sweep.execute`, as benchmarks/sweep.py);
* the load average, the CPU model and the C compiler's version.

Every timed line is the best of ``--repeat`` rounds (default 3), the spread of the rounds beside
it: the rounds interleave the C builds and heli2dof's runs, so that a burst of load on a shared
machine (which moves one timing by up to 1.6x between runs seconds apart here) reaches all of
them alike, and the best of each is the one least disturbed.

The C takes every number from heli2dof: the slot names from a header written from
:mod:`heli2dof.layout`, each run's vectors from a file written from ``compose(scenario)``.

Run: ``python benchmarks/ensemble.py [--runs 64] [--lanes 16] [--repeat 3] [--skip-c] [--skip-sweep]``.
"""

from __future__ import annotations

import argparse
import os
import platform
import re
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SPEC = ROOT / "sweeps" / "benchmark_case3.toml"
SOURCE = ROOT / "benchmarks" / "anchor" / "work_unit.c"
#: Per run in the C's output, before the final state: event, step, amount, rows, sum e11^2, sum e12^2, then acc.
OUT_HEAD = 6
#: The columns of the final row the checks compare (the plant's state, the observer's estimate, ||W||).
FINAL_COLUMNS = ("theta", "psi", "theta_dot", "psi_dot", "Dhat1", "Dhat2", "W_norm")


# ------------------------------------------------------------------ the work unit's runs

class BenchmarkError(Exception):
    """A request the benchmark cannot measure (main prints it and exits with 2)."""


def work_unit_scenarios(runs: int, duration: float | None = None) -> list:
    """The first ``runs`` runs of the benchmark sweep as scenarios (its spec parsed by heli2dof,
    each run's overrides on the configured base); ``duration`` shortens them (the test)."""
    from heli2dof.analysis.named_controllers import configure
    from heli2dof.analysis.sweep_spec import parse_spec
    from heli2dof.scenario.files import override

    spec = parse_spec(SPEC)
    if runs > spec.n_runs:
        raise BenchmarkError(f"--runs {runs}: the sweep {SPEC.name} has {spec.n_runs} runs")
    out = []
    for run in range(runs):
        point, sample, ci = spec.split(run)
        base = configure(spec.base, spec.controllers[ci])
        over = dict(spec.parameters(point, sample)[1])
        if duration is not None:
            over["duration"] = duration
        out.append(override(base, over))
    return out


def unsupported(sc) -> str | None:
    """Why the C anchor cannot run ``sc`` (it is the work unit only), or None."""
    c, pl, ac = sc.controller, sc.plant, sc.actuator
    checks = {
        "loop.mode = continuous": sc.loop.mode == "continuous",
        "controller.law = backstepping": c.law == "backstepping",
        "controller.barrier = time_shift": c.barrier == "time_shift",
        "controller.basis = rbf": c.basis == "rbf",
        "controller.observer and controller.network on": c.observer and c.network,
        "network.nodes <= 64": sc.network.nodes <= 64,
        "plant.thrust = linear without dead zone": pl.thrust == "linear" and not any(pl.dead_zone),
        "no actuator lag or DAC": not any(ac.time_constant) and not any(ac.dac_step),
    }
    missing = [k for k, ok in checks.items() if not ok]
    return ", ".join(missing) if missing else None


def layout_header() -> str:
    """``#define``s of every int slot of :mod:`heli2dof.layout`, the loop's event codes and the
    accumulator's empty window: what work_unit.c includes as heli2dof_layout.h."""
    import heli2dof.controllers.base as base
    import heli2dof.layout as layout

    lines = ["/* written by benchmarks/ensemble.py from heli2dof.layout and heli2dof.controllers.base */"]
    lines += [f"#define {k} {v}" for k, v in vars(layout).items() if k.isupper() and type(v) is int]
    lines += [f"#define {k} {v}" for k, v in vars(base).items() if k.startswith("EV_") and type(v) is int]
    lines.append(f"#define ACC_WINDOW_NONE ({layout.ACC_WINDOW_NONE!r})")
    return "\n".join(lines) + "\n"


def write_parameters(scenarios: list, path: Path) -> int:
    """The runs' vectors as work_unit.c reads them (float64: the header, then per run plant_true,
    env, ap, ref, con, p, y0), from heli2dof's composed loops; returns the state's length."""
    from heli2dof.layout import P_CENTRES
    from heli2dof.sim.compose import compose, initial_state

    first = scenarios[0]
    blocks, n_state, n_p, centres = [], None, None, None
    for sc in scenarios:
        why = unsupported(sc)
        if why is not None:
            raise BenchmarkError(f"the C anchor runs the work unit only; this scenario needs {why}")
        if (sc.n_steps, sc.record_every, sc.dt) != (first.n_steps, first.record_every, first.dt):
            raise BenchmarkError("the C anchor's runs share n_steps, record_every and dt")
        loop = compose(sc)
        centres = loop.p[P_CENTRES:] if centres is None else centres
        if not np.array_equal(loop.p[P_CENTRES:], centres):
            raise BenchmarkError("the C anchor's runs share the network's centres (network.nodes, centre_min, centre_max)")
        y0 = initial_state(sc, loop)
        n_state, n_p = y0.shape[0], loop.p.shape[0]
        blocks += [loop.plant_true, loop.env, loop.ap, loop.ref, loop.con, loop.p, y0]
    head = np.array([len(scenarios), first.n_steps, first.record_every, n_state, n_p, first.dt])
    np.concatenate([head, *blocks]).astype(np.float64).tofile(path)
    return n_state


# ------------------------------------------------------------------ building and running the C

@dataclass(frozen=True)
class Variant:
    """One build of work_unit.c: its name, runs per group (``LANES``) and compiler flags."""

    name: str
    lanes: int
    flags: tuple


def variants(cpu_flags: set[str]) -> list[Variant]:
    """The builds this CPU can run: the scalar anchor, AVX2 lanes, AVX-512 lanes (if present);
    a group of lanes is two vector registers wide (two independent chains hide the latency)."""
    fast = ("-O3", "-ffast-math", "-fopenmp-simd")
    out = [Variant("scalar", 1, (*fast, "-march=native"))]
    if {"avx2", "fma"} <= cpu_flags:
        out.append(Variant("avx2_lanes", 8, (*fast, "-mavx2", "-mfma", "-mprefer-vector-width=256")))
    if "avx512f" in cpu_flags:
        out.append(Variant("avx512_lanes", 16, (*fast, "-march=native", "-mprefer-vector-width=512")))
    return out


#: heli2dof's arithmetic in C: no fast-math, no contraction into FMA (numba contracts nothing).
EXACT = Variant("scalar_exact", 1, ("-O2", "-ffp-contract=off"))


def compiler() -> str | None:
    """The C compiler (``CC``, else ``cc``), or None when there is none."""
    cc = os.environ.get("CC", "cc")
    return cc if shutil.which(cc) else None


def compiler_version(cc: str) -> str:
    return subprocess.run([cc, "--version"], capture_output=True, text=True).stdout.splitlines()[0]


def build(cc: str, variant: Variant, work: Path) -> Path:
    """Compile work_unit.c as ``variant`` in ``work`` (with the layout header); the binary."""
    (work / "heli2dof_layout.h").write_text(layout_header())
    exe = work / f"work_unit_{variant.name}"
    cmd = [cc, "-std=c99", *variant.flags, f"-DLANES={variant.lanes}", f"-I{work}", "-o", str(exe), str(SOURCE), "-lm"]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        raise BenchmarkError(f"{' '.join(cmd)} failed:\n{r.stderr}")
    return exe


@dataclass
class COutcome:
    """What one C binary did with the runs: its simulation wall time and per-run results."""

    wall: float
    cpu: float
    events: np.ndarray
    steps: np.ndarray      # the step each run ended at
    rmse: np.ndarray       # (runs, 2)
    final: np.ndarray      # (runs, len(FINAL_COLUMNS))
    tube: np.ndarray       # (runs, 2)


def run_c(exe: Path, params: Path, n_state: int, scenarios: list) -> COutcome:
    """Run ``exe`` on the parameter file; its wall time (as the C measured it) and results."""
    from heli2dof.layout import ACC_TUBES, N_ACC, N_PLANT_STATE, P_MD1, P_MD2, XC_VARRHOS, XC_WS, XP_X1, XP_X2

    out = params.with_suffix(f".{exe.name}.out")
    r = subprocess.run([str(exe), str(params), str(out)], capture_output=True, text=True)
    if r.returncode != 0:
        raise BenchmarkError(f"{exe.name} failed ({r.returncode}): {r.stderr}")
    wall = float(re.search(r"wall_s: (\S+)", r.stdout).group(1))
    cpu = float(re.search(r"cpu_s: (\S+)", r.stdout).group(1))
    o = np.fromfile(out, dtype=np.float64).reshape(len(scenarios), OUT_HEAD + N_ACC + n_state)
    y = o[:, OUT_HEAD + N_ACC:]
    xc = y[:, N_PLANT_STATE:]
    from heli2dof.sim.compose import compose

    md = np.array([compose(sc).p[[P_MD1, P_MD2]] for sc in scenarios])
    final = np.column_stack([y[:, XP_X1], y[:, XP_X2], xc[:, XC_VARRHOS] + md * y[:, XP_X2],
                             np.sqrt((xc[:, XC_WS] ** 2).sum(axis=1))])
    rmse = np.sqrt(o[:, 4:6] / np.maximum(o[:, 3:4], 1.0))
    return COutcome(wall, cpu, o[:, 0].astype(int), o[:, 1].astype(int), rmse, final, o[:, OUT_HEAD:OUT_HEAD + N_ACC][:, ACC_TUBES])


# ------------------------------------------------------------------ heli2dof's runs

class _Streamed:
    """``on_rows`` of one run: its MetricsAccumulator, and a copy of the last row (the final state)."""

    def __init__(self, sc):
        from heli2dof.sim.metrics import MetricsAccumulator

        self.acc = MetricsAccumulator(sc)
        self.last = None

    def __call__(self, t, rows):
        self.acc(t, rows)
        if len(rows):
            self.last = rows[-1].copy()


@dataclass
class Reference:
    """heli2dof's outcome of the runs: statuses, RMSE, final row values, tube violations."""

    wall: float
    cpu: float
    statuses: list
    steps: np.ndarray
    rmse: np.ndarray
    final: np.ndarray
    tube: np.ndarray


def _reference(scenarios: list, results: list, sinks: list, wall: float, cpu: float) -> Reference:
    from heli2dof.layout import LOOP_SIGNALS, BACKSTEPPING_SIGNALS

    names = (*LOOP_SIGNALS, *BACKSTEPPING_SIGNALS)
    cols = [names.index(c) for c in FINAL_COLUMNS]
    rmse = np.array([s.acc.result(r)["rmse"] for s, r in zip(sinks, results)], dtype=float)
    final = np.array([s.last[cols] for s in sinks])
    tube = np.array([r.worst_tube_violation for r in results], dtype=float)
    steps = np.array([sc.n_steps if r.event_time is None else round(r.event_time / sc.dt)
                      for sc, r in zip(scenarios, results)])
    return Reference(wall, cpu, [r.status for r in results], steps, rmse, final, tube)


def run_batch(scenarios: list, lanes: int) -> Reference:
    """``simulate_batch`` on the runs, metrics streamed; timed."""
    from heli2dof.sim.ensemble import simulate_batch

    sinks = [_Streamed(sc) for sc in scenarios]
    t0, c0 = time.perf_counter(), time.process_time()
    results = simulate_batch(scenarios, on_rows=sinks, lanes=lanes)
    return _reference(scenarios, results, sinks, time.perf_counter() - t0, time.process_time() - c0)


def run_one_by_one(scenarios: list) -> Reference:
    """The runs through ``simulate`` one at a time, metrics streamed; timed."""
    from heli2dof import simulate

    sinks = [_Streamed(sc) for sc in scenarios]
    t0, c0 = time.perf_counter(), time.process_time()
    results = [simulate(sc, on_rows=s) for sc, s in zip(scenarios, sinks)]
    return _reference(scenarios, results, sinks, time.perf_counter() - t0, time.process_time() - c0)


def warm_up(scenarios: list) -> None:
    """Load every compiled kernel from numba's cache before anything is timed."""
    from heli2dof import simulate
    from heli2dof.scenario.files import override
    from heli2dof.sim.ensemble import simulate_batch

    short = [override(sc, {"duration": 0.05}) for sc in scenarios[:2]]
    simulate(short[0], on_rows=_Streamed(short[0]))
    simulate_batch(short, on_rows=[_Streamed(sc) for sc in short])


def _relative(a: np.ndarray, b: np.ndarray) -> float:
    """The largest ``|a - b| / |b|`` (``|a - b|`` where b is 0)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    scale = np.where(b == 0.0, 1.0, np.abs(b))
    return float(np.max(np.abs(a - b) / scale)) if a.size else 0.0


def agreement(got, ref: Reference) -> dict:
    """How closely ``got`` (a COutcome or Reference) reproduces ``ref``: whether every run ended
    the same way at the same step; the largest relative difference of the final row values (of
    the runs that completed: a stopped run's last row is its last recorded one), of the RMSE of
    either axis and of the tube violations."""
    from heli2dof.controllers.base import EV_OK

    if isinstance(got, COutcome):
        same_end = all((e == EV_OK) == (s == "completed") for e, s in zip(got.events, ref.statuses))
    else:
        same_end = got.statuses == ref.statuses
    same_end = bool(same_end and np.array_equal(got.steps, ref.steps))
    done = np.array([s == "completed" for s in ref.statuses])
    return {"final": _relative(got.final[done], ref.final[done]), "rmse": _relative(got.rmse, ref.rmse),
            "tube": _relative(got.tube, ref.tube), "same_end": same_end, "completed": int(done.sum())}


def _describe(a: dict) -> str:
    return (f"every run ends the same way at the same step: {a['same_end']}; final state of the "
            f"{a['completed']} completed runs max rel diff {a['final']:.2e}, RMSE max rel diff {a['rmse']:.2e}, "
            f"tube violation {a['tube']:.2e}")


# ------------------------------------------------------------------ the sweep

@dataclass
class SweepRound:
    """One round of the sweep line (what :class:`Best` keeps of it: its wall time)."""

    wall: float


def sweep_wall(runs: int) -> tuple[float, int]:
    """``runs`` x 50 s through the sweep engine on all cores (as benchmarks/sweep.py): wall, workers."""
    from heli2dof.analysis.sweep import default_workers, execute, parse_spec

    with tempfile.TemporaryDirectory() as tmp:
        spec_path = Path(tmp) / "benchmark.toml"
        spec_path.write_text(re.sub(r"(?m)^samples = \d+", f"samples = {runs}", SPEC.read_text()))
        spec = parse_spec(spec_path)
        workers = default_workers()
        t0 = time.perf_counter()
        s = execute(spec, Path(tmp) / "out", backend="local", workers=workers, progress=False)
        wall = time.perf_counter() - t0
    if s.total != runs:
        raise BenchmarkError(f"the sweep ran {s.total} of {runs} runs: {s.statuses}")
    return wall, workers


# ------------------------------------------------------------------ the benchmark

def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def cpu_flags() -> set[str]:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("flags"):
                return set(line.split(":", 1)[1].split())
    except OSError:
        pass
    return set()


class Best:
    """The fastest of the rounds of one timed line (by wall time), and every round's wall time."""

    def __init__(self):
        self.best = None
        self.walls: list[float] = []

    def add(self, outcome):
        self.walls.append(outcome.wall)
        if self.best is None or outcome.wall < self.best.wall:
            self.best = outcome

    def spread(self) -> str:
        n = len(self.walls)
        return (f"best of {n}: {min(self.walls):.3f} s wall (rounds {min(self.walls):.3f}-{max(self.walls):.3f})"
                if n > 1 else f"{self.walls[0]:.3f} s wall")


def c_label(v: Variant) -> str:
    """The printed figure's name of a build of the anchor."""
    return {"scalar": "c_scalar_realtime_factor", "avx2_lanes": "c_avx2_lanes_realtime_factor_per_core",
            "avx512_lanes": "c_avx512_lanes_realtime_factor_per_core"}.get(v.name, f"c_{v.name}_realtime_factor")


def print_c(v: Variant, got: Best, ref: Reference, simulated: float) -> None:
    """A build's figures: its best round, the spread of the rounds, its agreement with heli2dof."""
    b = got.best
    print(f"  C {v.name} ({v.lanes} runs per group, {' '.join(v.flags)}): {got.spread()}, "
          f"{b.cpu:.3f} s CPU ({simulated / b.cpu:.0f}x real time per CPU second); against heli2dof: "
          f"{_describe(agreement(b, ref))}")
    print(f"{c_label(v)}: {simulated / b.wall:.0f}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=64, help="runs of the work unit (default 64)")
    ap.add_argument("--lanes", type=int, default=None, help="simulate_batch's lanes (default its LANES)")
    ap.add_argument("--skip-c", action="store_true", help="no C anchor")
    ap.add_argument("--skip-sweep", action="store_true", help="no 1000-run sweep")
    ap.add_argument("--sweep-runs", type=int, default=1000, help="runs of the sweep (default 1000)")
    ap.add_argument("--repeat", type=int, default=3, help="rounds of every timed line, the best printed (default 3)")
    a = ap.parse_args(argv)
    from heli2dof.sim.ensemble import LANES

    if a.runs < 1 or a.sweep_runs < 1 or a.repeat < 1 or (a.lanes is not None and not 1 <= a.lanes <= LANES):
        print(f"ensemble.py: --runs, --sweep-runs and --repeat must be >= 1 and --lanes from 1 to {LANES} (the "
              f"compiled lane width), got --runs {a.runs}, --sweep-runs {a.sweep_runs}, --repeat {a.repeat}, "
              f"--lanes {a.lanes}", file=sys.stderr)
        return 2
    try:
        measure(a)
    except BenchmarkError as exc:
        print(f"ensemble.py: {exc}", file=sys.stderr)
        return 2
    return 0


def measure(a: argparse.Namespace) -> None:
    """Every figure of the module docstring, printed as it is measured."""
    from heli2dof.sim.ensemble import LANES

    lanes = a.lanes or LANES
    cc = None if a.skip_c else compiler()
    print(f"cpu: {cpu_model()} ({os.cpu_count()} logical cores); python {platform.python_version()}")
    print(f"c compiler: {compiler_version(cc) if cc else 'none (C anchor skipped)' if not a.skip_c else 'skipped'}")
    print(f"load average at the start: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    scenarios = work_unit_scenarios(a.runs)
    simulated = len(scenarios) * scenarios[0].duration
    warm_up(scenarios)
    one, batch = Best(), Best()
    with tempfile.TemporaryDirectory() as tmp:
        builds = []
        if cc:
            work = Path(tmp)
            params = work / "runs.bin"
            n_state = write_parameters(scenarios, params)
            builds = [(v, build(cc, v, work), Best()) for v in [EXACT, *variants(cpu_flags())]]
        for k in range(a.repeat):  # rounds interleaved: a burst of load reaches every line alike
            print(f"  round {k + 1} of {a.repeat}: load average {os.getloadavg()[0]:.2f}", flush=True)
            one.add(run_one_by_one(scenarios))
            batch.add(run_batch(scenarios, lanes))
            for _, exe, got in builds:
                got.add(run_c(exe, params, n_state, scenarios))
    print(f"  heli2dof: {a.runs} runs x {scenarios[0].duration:g} s; statuses {sorted(set(one.best.statuses))}; "
          f"simulate_batch (lanes {lanes}) against simulate: {_describe(agreement(batch.best, one.best))}")
    for v, _, got in builds:
        print_c(v, got, one.best, simulated)
    for name, r in (("simulate_batch", batch), ("simulate one by one", one)):
        print(f"  {name}: {r.spread()}, {r.best.cpu:.3f} s CPU ({simulated / r.best.cpu:.0f}x real time per CPU second)")
    print(f"ensemble_realtime_factor_per_core: {simulated / batch.best.wall:.0f}")
    print(f"one_run_realtime_factor: {simulated / one.best.wall:.0f}")
    if not a.skip_sweep:
        sweep = Best()
        for _ in range(a.repeat):
            wall, workers = sweep_wall(a.sweep_runs)
            sweep.add(SweepRound(wall))
        print(f"  sweep: {a.sweep_runs} runs on {workers} workers (local backend): {sweep.spread()}")
        print(f"sweep_{a.sweep_runs}_wall_s: {sweep.best.wall:.2f}")
        print(f"sweep_{a.sweep_runs}_realtime_factor: {a.sweep_runs * scenarios[0].duration / sweep.best.wall:.0f}")
    print(f"load average at the end: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")

if __name__ == "__main__":
    sys.exit(main())
