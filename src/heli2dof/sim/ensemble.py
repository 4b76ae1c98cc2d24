"""Many runs of one scenario structure at once: :func:`simulate_batch`.

The API the sweep engine and the benchmarks use: runs of one structure go through the lane kernel
of :mod:`heli2dof.sim.ensemble_loop` together; every result equals the one-run path's.
"""

from __future__ import annotations

from typing import Callable, Sequence

import numpy as np

from ..scenario.config import Scenario
from .outcome import SimulationResult

#: Runs advanced together by one compiled call (at most the lane kernels' width).
from .._jit import LANE_WIDTH as LANES  # noqa: E402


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
                   lanes: int = LANES, errors: str = "raise") -> list:
    """Simulate every scenario of ``scenarios``; the results in the same order.

    Parameters
    ----------
    scenarios : sequence of Scenario
        Any runs; those of one :func:`batch_key` that are :func:`batchable` are advanced
        together, ``lanes`` at a time, by the lane kernel of :mod:`heli2dof.sim.ensemble_loop`;
        the others run one by one (:func:`~heli2dof.sim.simulate.simulate`).
    on_rows : sequence of callables or None, optional
        Per run, as ``on_rows`` of :func:`~heli2dof.sim.simulate.simulate`: stream its rows
        instead of keeping them (``None`` keeps that run's trajectory).
    lanes : int
        Runs per compiled call (>= 1).
    errors : {"raise", "return"}
        What a run that cannot start does (:class:`~heli2dof.errors.InfeasibleInitialCondition`,
        or another error of :func:`~heli2dof.sim.simulate.simulate`): raise it, or put the
        exception in that run's place of the list and go on with the others.

    Returns
    -------
    list of SimulationResult (or exceptions, with ``errors="return"``)
        Each equal to what :func:`~heli2dof.sim.simulate.simulate` returns for that run: the same
        status, event, recorded rows and accumulator, bit for bit (tests/test_ensemble.py);
        ``wall_time`` is the batch's wall time shared equally among its runs.
    """
    from ..errors import RequestError
    from .simulate import simulate

    scenarios = list(scenarios)
    sinks = list(on_rows) if on_rows is not None else [None] * len(scenarios)
    if len(sinks) != len(scenarios):
        raise RequestError(f"on_rows has {len(sinks)} entries for {len(scenarios)} scenarios")
    if isinstance(lanes, bool) or not isinstance(lanes, int) or not 1 <= lanes <= LANES:
        raise RequestError(f"lanes must be an integer from 1 to {LANES}, got {lanes!r}")
    if errors not in ("raise", "return"):
        raise RequestError(f"errors must be 'raise' or 'return', got {errors!r}")
    results: list = [None] * len(scenarios)
    groups: dict[tuple, list[int]] = {}
    for k, sc in enumerate(scenarios):
        if batchable(sc) and (sinks[k] is None) == (sinks[0] is None):
            groups.setdefault((batch_key(sc), sinks[k] is None), []).append(k)
        else:
            results[k] = _one(simulate, sc, sinks[k], errors)
    for members in groups.values():
        for b in range(0, len(members), lanes):
            idx = members[b:b + lanes]
            for k, r in zip(idx, _run_lanes([scenarios[k] for k in idx], [sinks[k] for k in idx], errors)):
                results[k] = r
    return results


def _one(simulate, sc, sink, errors):
    try:
        return simulate(sc, on_rows=sink)
    except Exception as exc:  # noqa: BLE001 - returned in the run's place when asked
        if errors == "raise":
            raise
        return exc


def _run_lanes(scenarios: list, sinks: list, errors: str) -> list:
    """One batch: compose and start each run (a run that cannot start is an error in its place),
    then the lane kernel over the runs that started."""
    results: list = [None] * len(scenarios)
    started = []
    for k, sc in enumerate(scenarios):
        try:
            started.append((k, *_start(sc, sinks[k])))
        except Exception as exc:  # noqa: BLE001 - as simulate() would raise it for this run
            if errors == "raise":
                raise
            results[k] = exc
    shapes: dict[tuple, list] = {}
    for item in started:  # equal keys give equal shapes; split if a structure option is not in the key
        _, loop, y, sensor = item
        shapes.setdefault((loop.p.shape, y.shape, loop.work.shape, loop.n_sig,
                           None if sensor is None else sensor[1].shape), []).append(item)
    for items in shapes.values():
        runner = _continuous if items[0][1].scenario.loop.mode == "continuous" else _sampled
        for item, res in zip(items, runner(items, [sinks[item[0]] for item in items])):
            results[item[0]] = res
    return results


def _chunk(sc: Scenario, keep: bool) -> int:
    """Plant steps (continuous) or control periods (sampled) per compiled call: those of
    :func:`~heli2dof.sim.simulate.simulate` without a progress callback, so that each run's
    rows reach its ``on_rows`` in the same chunks (a metric summed chunk by chunk is then the
    same to the last bit) and its noise is drawn in the same blocks."""
    from .simulate import _chunk_seconds

    seconds = _chunk_seconds(sc, 1.0, None, keep)
    if sc.loop.mode == "continuous":
        return max(1, int(round(seconds / sc.dt)))
    return max(1, int(round(seconds * sc.loop.rate)))


def _start(sc: Scenario, sink) -> tuple:
    """``(loop, y, sensor)`` of a run at t = 0 as :func:`~heli2dof.sim.simulate.simulate` starts it:
    ``y = [xp, xc]``; ``sensor = (rng, ss, noise)`` in the sampled loop (the controller starts
    from the sensor's first measurement), else None."""
    from ..components import sensor as _sensor
    from ..layout import CTX_MEAS, N_MEAS
    from .compose import compose, initial_plant, start_controller
    from .limits import check_simulation_request

    sc = check_simulation_request(sc, progress=None, chunk_seconds=1.0, on_rows=sink)
    keep = sink is None
    loop = compose(sc)
    xp = initial_plant(sc)
    ctx0, row0 = loop.context(0.0, xp)
    sensor = None
    if sc.loop.mode == "sampled":
        rng = np.random.default_rng(sc.seed)
        ss = _sensor.initial_state(loop.sp, xp)
        noise = _sensor.noise_block(rng, min(_chunk(sc, keep), sc.n_steps // sc.substeps) or 1)
        meas = np.zeros(N_MEAS)
        _sensor.sense(xp, loop.sp, ss.copy(), noise[0], meas)  # what the controller sees at t = 0
        ctx0[CTX_MEAS] = meas
        sensor = (rng, ss, noise)
    xc = start_controller(loop, xp, ctx0, row0)
    return loop, np.concatenate([xp, xc]), sensor


def _stack(vectors) -> np.ndarray:
    """Per-run vectors as the ``(fields, LANE_WIDTH)`` C array of the lane kernels (the columns
    past the last run repeat it: they are computed, never read)."""
    from .._jit import LANE_WIDTH

    vectors = list(vectors)
    vectors += [vectors[-1]] * (LANE_WIDTH - len(vectors))
    return np.ascontiguousarray(np.stack(vectors, axis=1), dtype=np.float64)


def _continuous(items: list, sinks: list) -> list:
    """The continuous loop of a batch (:func:`heli2dof.sim.ensemble_loop.integrate_continuous_lanes`)."""
    import time

    from ..controllers.lanes import LANE_LAWS
    from ..layout import N_LOOP
    from .ensemble_loop import N_IWS, N_OUT, OUT_EVENT, continuous_lanes_buffers, integrate_continuous_lanes
    from .loop import new_accumulator

    loops = [item[1] for item in items]
    sc = loops[0].scenario
    n = len(items)
    keep = sinks[0] is None
    n_total, every, dt = sc.n_steps, sc.record_every, sc.dt
    chunk = _chunk(sc, keep)
    y = _stack([item[2] for item in items])
    model, p, work = _stacked_model(loops)
    n_sig = loops[0].n_sig
    nr = N_LOOP + n_sig
    rec = np.zeros((n_total // every + 1 if keep else chunk // every + 2, nr, LANES))
    acc = _stack([new_accumulator() for _ in loops])
    bufs = continuous_lanes_buffers(y.shape[0], nr, n_sig, LANES)
    iws = np.zeros((N_IWS, LANES), dtype=np.int64)
    out = np.zeros((N_OUT, LANES))
    out[OUT_EVENT] = -1.0
    law = LANE_LAWS[sc.controller.law]
    start = time.perf_counter()
    i = 0
    while True:
        stop = min(i + chunk, n_total)
        first = 0 if keep else -(-i // every)
        was_running = out[OUT_EVENT] < 0.0
        running = integrate_continuous_lanes(law, y, i, stop, n_total, dt, every, rec, first, acc, model, p, work,
                                             n_sig, bufs, iws, out, n)
        if not keep:
            _stream(sinks, rec, first, i, stop, n_total, every, dt, out, was_running)
        if running == 0 or stop == n_total:
            break
        i = stop
    wall = (time.perf_counter() - start) / n
    return _results(loops, rec, acc, out, stop, wall, keep)


def _stacked_model(loops) -> tuple:
    """The model tuple (``M_*``), ``p`` and ``work`` of a batch as ``(fields, N)`` arrays."""
    from ..layout import M_AP, M_CON, M_ENV, M_PLANT, M_REF, N_MODEL

    model = [None] * N_MODEL
    for slot, name in ((M_PLANT, "plant_true"), (M_ENV, "env"), (M_AP, "ap"), (M_REF, "ref"), (M_CON, "con")):
        model[slot] = _stack([getattr(lp, name) for lp in loops])
    return tuple(model), _stack([lp.p for lp in loops]), _stack([lp.work for lp in loops])


def _sampled(items: list, sinks: list) -> list:
    """The sampled loop of a batch (:func:`heli2dof.sim.ensemble_loop.integrate_sampled_lanes`), each
    run's sensor noise drawn from its own seed in the blocks the one-run loop draws it in."""
    import time

    from ..components import sensor as _sensor
    from ..controllers.lanes import LANE_LAWS
    from ..layout import N_HOLD_FIXED, N_LOOP, N_PLANT_STATE, S_OWN
    from .ensemble_loop import N_IWS, N_OUT, OUT_EVENT, integrate_sampled_lanes, sampled_lanes_buffers
    from .loop import new_accumulator

    loops = [item[1] for item in items]
    sc = loops[0].scenario
    n = len(items)
    keep = sinks[0] is None
    n_total, every, dt, sub = sc.n_steps, sc.record_every, sc.dt, sc.substeps
    n_periods = n_total // sub
    chunk = _chunk(sc, keep)
    y = _stack([item[2] for item in items])
    xp = np.ascontiguousarray(y[:N_PLANT_STATE])
    xc = np.ascontiguousarray(y[N_PLANT_STATE:])
    rngs = [item[3][0] for item in items]
    ss = _stack([item[3][1] for item in items])
    noise = _stack_noise([item[3][2] for item in items])
    model, p, work = _stacked_model(loops)
    sp = _stack([lp.sp for lp in loops])
    n_sig = loops[0].n_sig
    nr = N_LOOP + n_sig
    rec = np.zeros((n_total // every + 1 if keep else chunk * sub // every + 2, nr, LANES))
    acc = _stack([new_accumulator() for _ in loops])
    hold = np.zeros((N_HOLD_FIXED + n_sig, LANES))
    sig = np.zeros((S_OWN + n_sig, LANES))
    bufs = sampled_lanes_buffers(nr, xc.shape[0], LANES)
    iws = np.zeros((N_IWS, LANES), dtype=np.int64)
    out = np.zeros((N_OUT, LANES))
    out[OUT_EVENT] = -1.0
    law = LANE_LAWS[sc.controller.law]
    start = time.perf_counter()
    period = 0
    while True:
        stop = min(period + chunk, n_periods)
        first = 0 if keep else -(-(period * sub) // every)
        was_running = out[OUT_EVENT] < 0.0
        running = integrate_sampled_lanes(law, xp, xc, period, stop, n_periods, sub, dt, every, rec, first, acc, model,
                                          p, work, sp, ss, noise, hold, sig, bufs, iws, out, n)
        if not keep:
            _stream(sinks, rec, first, period * sub, stop * sub, n_total, every, dt, out, was_running)
        if running == 0 or stop == n_periods:
            break
        period = stop
        block = min(chunk, n_periods - period)
        noise = _stack_noise([_sensor.noise_block(g, block) for g in rngs])
    wall = (time.perf_counter() - start) / n
    return _results(loops, rec, acc, out, stop * sub, wall, keep)


def _stack_noise(blocks) -> np.ndarray:
    """Per-run noise blocks ``(periods, 2)`` as the ``(periods, 2, LANE_WIDTH)`` array of the kernel."""
    blocks = list(blocks) + [blocks[-1]] * (LANES - len(blocks))
    return np.ascontiguousarray(np.stack(blocks, axis=2))


def _event_of(out, r: int, stop: int) -> tuple[int, int, float]:
    """``(event, step, amount)`` of run ``r`` as the one-run kernel returns it (a run still going at
    the end of a chunk: ``(EV_OK, stop, 0)``)."""
    from ..controllers.base import EV_OK
    from .ensemble_loop import OUT_AMOUNT, OUT_EVENT, OUT_STEP

    if out[OUT_EVENT, r] < 0.0:
        return EV_OK, stop, 0.0
    return int(out[OUT_EVENT, r]), int(out[OUT_STEP, r]), float(out[OUT_AMOUNT, r])


def _stream(sinks, rec, first, s0, s1, n_total, every, dt, out, was_running) -> None:
    """Each run that was going at the start of this chunk hands its rows on (:func:`stream_chunk`)."""
    from .outcome import stream_chunk

    for r, sink in enumerate(sinks):
        if was_running[r]:
            event, step, _ = _event_of(out, r, s1)
            stream_chunk(sink, rec[:, :, r], first, s0, s1, n_total, every, dt, event, step)


def _results(loops, rec, acc, out, stop, wall, keep) -> list:
    from .outcome import result_from_record

    res = []
    for r, loop in enumerate(loops):
        event, step, amount = _event_of(out, r, stop)
        res.append(result_from_record(loop.scenario, rec[:, :, r] if keep else rec[:0, :, r], acc[:, r].copy(), event,
                                      step, amount, wall, loop.names, kept=keep))
    return res
