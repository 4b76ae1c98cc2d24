"""Many runs of one scenario structure at once: :func:`simulate_batch`.

The API the sweep engine and the benchmarks use. (First commit: the reference implementation,
one :func:`~heli2dof.sim.simulate.simulate` call per run; the lane-batched kernel replaces its
inside, not its signature.)
"""

from __future__ import annotations

from typing import Callable, Sequence

import numpy as np

from ..scenario.config import Scenario
from .outcome import SimulationResult

#: Runs advanced together by one compiled call (the batch width of a lane group).
LANES = 64


def batchable(scenario: Scenario) -> bool:
    """Can ``scenario`` run in the batched loop? (A compiled law: not the MPC, not the RL policy,
    not a Python controller.)"""
    from ..controllers.registry import LAWS

    return isinstance(scenario, Scenario) and LAWS[scenario.controller.law].python is None


def batch_key(scenario: Scenario) -> tuple:
    """Runs with equal keys share a batch: the same law, structure, loop mode, rates and lengths."""
    c, n = scenario.controller, scenario.network
    return (c.law, c.basis, c.barrier, c.observer, c.network, n.nodes, scenario.loop.mode, scenario.loop.rate,
            scenario.dt, scenario.duration, scenario.record_every)


def simulate_batch(scenarios: Sequence[Scenario], *,
                   on_rows: Sequence[Callable[[np.ndarray, np.ndarray], None] | None] | None = None,
                   lanes: int = LANES) -> list[SimulationResult]:
    """Simulate every scenario of ``scenarios``; the results in the same order.

    Parameters
    ----------
    scenarios : sequence of Scenario
        Any runs; those of one :func:`batch_key` that are :func:`batchable` are advanced
        together, ``lanes`` at a time; the others run one by one (the reference path).
    on_rows : sequence of callables or None, optional
        Per run, as ``on_rows`` of :func:`~heli2dof.sim.simulate.simulate`: stream its rows
        instead of keeping them (``None`` keeps that run's trajectory).
    lanes : int
        Runs per compiled call.

    Returns
    -------
    list of SimulationResult
        Each equal to what :func:`~heli2dof.sim.simulate.simulate` returns for that run.
    """
    from .simulate import simulate

    scenarios = list(scenarios)
    sinks = list(on_rows) if on_rows is not None else [None] * len(scenarios)
    if len(sinks) != len(scenarios):
        raise ValueError(f"on_rows has {len(sinks)} entries for {len(scenarios)} scenarios")
    return [simulate(sc, on_rows=f) for sc, f in zip(scenarios, sinks)]
