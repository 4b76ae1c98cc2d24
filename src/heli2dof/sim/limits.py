"""Checks made before any work: what a request may ask for, and the resource limits.

The limits (stated in the README, "Limits"):

* :data:`MAX_RECORDED_VALUES` recorded values in memory (samples x signals, all runs of one
  command together): 5e7, about 400 MB of float64, a trajectory.csv of about 0.9 GB; a run whose
  samples are streamed (``simulate(..., on_rows=...)``, the sweeps) keeps none and is exempt;
* :data:`MAX_STEP_WORK` RK4 steps, where a network of more than 32 nodes counts
  ``nodes / 32`` per step: 2e8, about 8 minutes at the measured speed;
* :data:`MAX_NODES` network nodes: 4096;
* :data:`MAX_SWEEP_RUNS` runs, or :data:`MAX_SWEEP_SECONDS` (a day) of estimated work, in one
  session of ``heli2dof sweep`` unless ``--max-runs`` allows more.

Above them :class:`~heli2dof.errors.ResourceLimitError` names the key and the limit.
"""

from __future__ import annotations

import math
import os
from typing import Callable

from ..errors import RequestError, ResourceLimitError

MAX_RECORDED_VALUES = 50_000_000
MAX_STEP_WORK = 200_000_000
MAX_NODES = 4096
#: Runs one session of ``heli2dof sweep`` does without ``--max-runs`` (README, Limits).
MAX_SWEEP_RUNS = 1_000_000
#: Estimated wall time of one session of ``heli2dof sweep`` without ``--max-runs``, s (a day).
MAX_SWEEP_SECONDS = 86_400.0
#: Largest run index a sweep table stores (its ``run`` column is a signed 64-bit integer).
MAX_SWEEP_INDEX = 2 ** 63 - 1
#: Nodes whose cost per step is the unit of :data:`MAX_STEP_WORK`.
REFERENCE_NODES = 32


def _n_signals(scenario=None) -> int:
    """Recorded columns of one run: the loop's, the controller's own, t and the four state bounds."""
    from ..controllers.registry import LAWS
    from .loop import N_LOOP

    if scenario is not None and scenario.controller.law in LAWS:
        own = len(LAWS[scenario.controller.law].signals)
    else:
        own = max(len(spec.signals) for spec in LAWS.values())
    return int(N_LOOP) + own + 5


def check_resources(scenario, runs: int = 1, where: str = "", streamed: bool = False) -> None:
    """Refuse a scenario whose run would exceed the limits (``runs`` runs held at once; a
    ``streamed`` run keeps no samples, so only the work and the network size are limited)."""
    pre = f"{where}: " if where else ""
    n = scenario.network.nodes
    n_sig = _n_signals(scenario)
    if n > MAX_NODES:
        raise ResourceLimitError(f"{pre}network.nodes: {n} exceeds the limit of {MAX_NODES} nodes "
                                 "(README, Limits)")
    steps = scenario.n_steps
    work = steps * max(1.0, n / REFERENCE_NODES)
    if work > MAX_STEP_WORK:
        what = f"{steps:.3g} RK4 steps" + (f" with {n} nodes" if n > REFERENCE_NODES else "")
        raise ResourceLimitError(
            f"{pre}duration / dt: {what} (duration = {scenario.duration:g} s, dt = {scenario.dt:g} s) "
            f"exceed the limit of {MAX_STEP_WORK:.0e} steps"
            + (f" of {REFERENCE_NODES} nodes" if n > REFERENCE_NODES else "")
            + " (README, Limits); shorten duration or enlarge dt")
    samples = steps // scenario.record_every + 1
    values = samples * n_sig * runs
    if values > MAX_RECORDED_VALUES and not streamed:
        raise ResourceLimitError(
            f"{pre}record_every: {samples:.3g} recorded samples x {n_sig} signals"
            + (f" x {runs} runs" if runs > 1 else "")
            + f" = {values:.3g} values exceed the limit of {MAX_RECORDED_VALUES:.0e} in memory (README, Limits); "
            f"raise record_every to at least {math.ceil(steps * n_sig * runs / MAX_RECORDED_VALUES)} "
            "or shorten duration")


def check_simulation_request(scenario, progress: Callable | None = None, chunk_seconds: float = 1.0,
                             on_rows: Callable | None = None):
    """The arguments of :func:`heli2dof.simulate`, checked; returns the :class:`Scenario` to run.

    A shipped scenario name or a TOML path is loaded (``simulate("case1")``); anything else
    that is not a :class:`~heli2dof.scenario.config.Scenario` is a :class:`RequestError`.
    """
    from ..scenario.config import Scenario

    if isinstance(scenario, (str, os.PathLike)):
        from ..scenario.files import load

        scenario = load(scenario)
    if not isinstance(scenario, Scenario):
        raise RequestError(f"simulate() needs a heli2dof.Scenario (e.g. heli2dof.load_scenario('case1')) "
                           f"or a scenario name or path, got {type(scenario).__name__} {_short_repr(scenario)}")
    if progress is not None and not callable(progress):
        raise RequestError(f"simulate(progress=...) must be callable as progress(t, duration), "
                           f"got {type(progress).__name__}")
    if on_rows is not None and not callable(on_rows):
        raise RequestError(f"simulate(on_rows=...) must be callable as on_rows(t, rows), got {type(on_rows).__name__}")
    if isinstance(chunk_seconds, bool) or not isinstance(chunk_seconds, (int, float)) \
            or not (math.isfinite(chunk_seconds) and chunk_seconds > 0):
        raise RequestError(f"simulate(chunk_seconds=...) must be a finite number > 0, got {chunk_seconds!r}")
    check_resources(scenario, streamed=on_rows is not None)
    return scenario


def check_ocp_step(step, scenario) -> float:
    """``feasibility --ocp-step``: finite, > 0, and at most :data:`MAX_OCP_INTERVALS` grid intervals
    over the constrained part of the run (up to where omega falls below 1e-12 after ``T_y``)."""
    from ..errors import ScenarioError

    if isinstance(step, bool) or not isinstance(step, (int, float)) or not math.isfinite(step) or step <= 0:
        raise ScenarioError(f"--ocp-step: expected a finite number of seconds > 0, got {step!r}")
    c = scenario.constraint
    tail = c.mu_2 * (2.0 * math.log(1e12)) ** (1.0 / (2.0 * c.order))
    horizon = min(scenario.duration, c.T_y + tail + 0.2)
    if horizon / step > MAX_OCP_INTERVALS:
        raise ScenarioError(f"--ocp-step {step:g}: {horizon / step:.3g} grid intervals over the {horizon:.4g} s "
                            f"horizon exceed the limit of {MAX_OCP_INTERVALS} (README, Limits); use at least "
                            f"{horizon / MAX_OCP_INTERVALS:.3g} s")
    return float(step)


#: Largest optimal-control grid (duration / --ocp-step) of ``heli2dof feasibility``.
MAX_OCP_INTERVALS = 20_000
#: Longest duration ``heli2dof feasibility`` accepts (its checks sample at 1 ms and 0.1 ms), s.
MAX_FEASIBILITY_DURATION = 1_000.0


def check_feasibility_request(scenario) -> None:
    """The bounds of ``heli2dof feasibility`` beyond :func:`check_resources`."""
    if scenario.duration > MAX_FEASIBILITY_DURATION:
        raise ResourceLimitError(f"duration: {scenario.duration:g} s exceeds the limit of "
                                 f"{MAX_FEASIBILITY_DURATION:g} s for feasibility (README, Limits)")
    check_resources(scenario)


def _short_repr(obj) -> str:
    r = repr(obj)
    return r if len(r) <= 60 else r[:57] + "..."
