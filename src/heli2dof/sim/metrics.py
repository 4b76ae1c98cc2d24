"""Run metrics: tracking errors, constraint events, saturation and control effort.

All metrics are computed from the recorded samples of a :class:`SimulationResult`
(every ``record_every``-th step) over the part of the run that was simulated; a run
that stopped early is measured up to its last valid sample. Errors are the tracking
errors ``z1 = x1 - x_d`` (the paper's ``e11``, ``e12`` in the figures). Values are
per axis ``[pitch, yaw]``; a metric that does not apply is ``None`` (``null`` in JSON),
never NaN.
"""

from __future__ import annotations

import math

import numpy as np

# SimulationResult (heli2dof.sim.simulate) only annotates here: importing it would tie this module
# into a cycle with simulate, whose SimulationResult.plot / metrics use this module.

#: Window length of ``final_max_abs_error``, s.
FINAL_WINDOW = 5.0
#: Band of the error settling time: |e1| stays below it from the settling time on, rad.
SETTLING_BAND = 0.01
#: Start of the "steady" window of ``iae_steady``, after the start-up transient, s.
STEADY_FROM = 5.0


def _pair(a, b) -> list[float]:
    return [float(a), float(b)]


def compute(result: SimulationResult) -> dict:
    """The metrics of one run as a JSON-ready dictionary.

    Keys: ``scenario``, ``status`` (how the run ended, :data:`heli2dof.sim.simulate.STATUSES`),
    ``message`` (what a Python controller did wrong, for ``controller_error``), ``controller``
    (the Python controller, None for a built-in law), ``end_time``, ``event_time``,
    ``event_axis``, ``event_amount`` (where and when a run that did not complete stopped: the
    singular barrier's axis and by how much its domain was left, or the angle out of range),
    ``diverged_time``; whether the output constraint held, the same for every controller:
    ``constraint_met`` (True/False, None when undecided: no constrained period in the run, or
    the run stopped before its end without a violation), ``worst_violation`` (per axis, the
    largest amount by which the true error z1 left ``(-Q_g, Q_f)`` at a plant step in
    ``[T_x, T_y)``, rad; 0 if never, None if the run had no step there),
    ``first_violation_time`` and ``violation_axis`` (the first plant step in ``[T_x, T_y)``
    with z1 on or outside a bound), ``worst_tube_violation`` (per axis, over the whole run, by
    how much ``omega z1`` left ``(-Q_g, Q_f)``, i.e. z1 left ``(-Q_g/omega, Q_f/omega)``: the
    tube a barrier enforces, wider than the constraint while omega < 1); ``max_abs_error``,
    ``max_abs_error_constrained`` (over ``[T_x, T_y)``, ``None`` when that window is
    empty or not reached), ``rmse``, ``final_max_abs_error`` (last 5 s simulated),
    ``saturation_fraction`` (share of samples with the commanded input beyond a bound),
    ``max_abs_u`` (commanded), ``control_energy`` (integral of ``S(u)^2``, V^2 s),
    ``iae``, ``ise``, ``itae`` (integrals of ``|e|``, ``e^2``, ``t |e|``), ``iae_steady`` (IAE
    from 5 s on, after the start-up transient; ``None`` if the run ends before), ``settling_time``
    (from when on ``|e1| < 0.01`` rad; ``None`` if never, or the run stopped),
    ``violation_steps`` (steps outside the tube ``-Q_g < omega z1 < Q_f``, estimated from the
    recorded samples, plus the one that ends a ``barrier_singular`` run), ``total_variation_u`` (sum of
    ``|S(u)|`` changes between samples, V: chattering), ``error_total_variation`` (rad:
    oscillation of e1), ``wall_time``, and for a controller that times its work (the MPC)
    ``controller_time_mean``, ``controller_time_p50``, ``controller_time_p99``,
    ``controller_time_max`` (s per solve, over every solve of the run, the first included),
    ``controller_solver_time_p50``, ``controller_solver_time_p99``, ``controller_solver_time_max``
    (the solver's own share of each solve) and ``controller_fallbacks``.
    """
    return MetricsAccumulator.over(result).result(result)


def _time_percentiles(prefix: str, times) -> dict:
    """``{prefix}_p50``, ``_p99``, ``_max`` of per-solve times (None without any)."""
    if not times:
        return {f"{prefix}_p50": None, f"{prefix}_p99": None, f"{prefix}_max": None}
    a = np.asarray(times, dtype=float)
    return {f"{prefix}_p50": float(np.percentile(a, 50)), f"{prefix}_p99": float(np.percentile(a, 99)),
            f"{prefix}_max": float(a.max())}


def _trapezoid(y: np.ndarray, t: np.ndarray) -> float:
    """``numpy.trapezoid(y, t)``, written out so that a run measured in one chunk gives its bits."""
    return float((np.diff(t) * (y[1:] + y[:-1]) / 2.0).sum()) if t.size > 1 else 0.0


class MetricsAccumulator:
    """The metrics of :func:`compute`, from a run's samples handed over chunk by chunk.

    Use it as ``simulate(scenario, on_rows=acc)``, then ``acc.result(simulation_result)``:
    the run keeps no trajectory, and the memory is that of one chunk plus the last
    :data:`FINAL_WINDOW` seconds of errors, whatever the run's length. :func:`compute` is
    this accumulator over the whole trajectory in one chunk. Sums over several chunks are
    added chunk by chunk, so they can differ from the one-chunk value in the last bits.

    Parameters
    ----------
    scenario : Scenario
        The run's scenario (input limits, constrained period).
    names : tuple of str
        Column names of the rows (:attr:`SimulationResult.names`).
    """

    _COLUMNS = ("e11", "e12", "u1", "u2", "su1", "su2", "margin1", "margin2")

    def __init__(self, scenario, names=None):
        from .loop import LOOP_SIGNALS

        names = tuple(names) if names is not None else LOOP_SIGNALS
        self.scenario = sc = scenario
        self._col = [names.index(c) for c in self._COLUMNS]
        self._lo, self._hi = sc.plant.u_min, sc.plant.u_max
        self._tx, self._ty = sc.constraint.T_x, sc.constraint.T_y
        self.n = 0
        self._prev = None  # (t, |e1|, |e2|, e1, e2, su1, su2) of the last sample: pairs straddle chunks
        z2 = np.zeros(2)
        self._max_e = z2.copy()
        self._max_e_win = z2.copy()
        self._max_u = z2.copy()
        self._sum_e2 = z2.copy()
        self._sat = np.zeros(2, dtype=np.int64)
        self._energy, self._iae, self._ise, self._itae, self._iae_steady = (z2.copy() for _ in range(5))
        self._tv_u, self._tv_e = z2.copy(), z2.copy()
        self._n_win = 0
        self._n_steady = 0
        self._outside = 0
        self._above = [False, False]  # some |e1| >= SETTLING_BAND
        self._pending = [False, False]  # the last sample seen is above the band
        self._settle = [0.0, 0.0]
        self._tail_t = np.zeros(0)
        self._tail_e = np.zeros((0, 2))

    @classmethod
    def over(cls, result: SimulationResult) -> "MetricsAccumulator":
        """The accumulator over the kept samples of ``result``, in one chunk."""
        return cls(result.scenario, result.names).update(result.t, result.signals)

    def __call__(self, t: np.ndarray, rows: np.ndarray) -> None:
        self.update(t, rows)

    def update(self, t: np.ndarray, rows: np.ndarray) -> "MetricsAccumulator":
        """Add the samples ``rows`` at times ``t`` (the run's next ones, in order)."""
        t = np.asarray(t, dtype=float)
        if t.size == 0:
            return self
        e1, e2, u1, u2, su1, su2, m1, m2 = (rows[:, c] for c in self._col)
        a1, a2 = np.abs(e1), np.abs(e2)
        self.n += t.size
        for i, (a, u) in enumerate(((a1, u1), (a2, u2))):
            self._max_e[i] = max(self._max_e[i], float(a.max()))
            self._max_u[i] = max(self._max_u[i], float(np.abs(u).max()))
            self._sat[i] += int(((u > self._hi[i]) | (u < self._lo[i])).sum())
        self._sum_e2 += (e1 ** 2).sum(), (e2 ** 2).sum()
        win = (t >= self._tx) & (t < self._ty)
        if win.any():
            self._n_win += int(win.sum())
            self._max_e_win[:] = np.maximum(self._max_e_win, (a1[win].max(), a2[win].max()))
        out = (m1 <= 0) | (m2 <= 0)
        if out.any():
            self._outside += int(out.sum())
        for i, a in enumerate((a1, a2)):
            if self._pending[i]:
                self._settle[i], self._pending[i] = float(t[0]), False
            above = np.flatnonzero(a >= SETTLING_BAND)
            if above.size:
                self._above[i] = True
                j = int(above[-1])
                if j == t.size - 1:
                    self._pending[i] = True
                else:
                    self._settle[i] = float(t[j + 1])
        # Integrals and variations over consecutive pairs, the first one straddling the chunks.
        cur = (t, a1, a2, e1, e2, su1, su2)
        tt, b1, b2, f1, f2, s1, s2 = (cur if self._prev is None else
                                       [np.concatenate(([p], c)) for p, c in zip(self._prev, cur)])
        self._prev = tuple(float(c[-1]) for c in cur)
        for i, (b, f, su) in enumerate(((b1, f1, s1), (b2, f2, s2))):
            self._energy[i] += _trapezoid(su ** 2, tt)
            self._iae[i] += _trapezoid(b, tt)
            self._ise[i] += _trapezoid(f ** 2, tt)
            self._itae[i] += _trapezoid(tt * b, tt)
            steady = tt >= STEADY_FROM
            self._iae_steady[i] += _trapezoid(b[steady], tt[steady])
            self._tv_u[i] += float(np.abs(np.diff(su)).sum())
            self._tv_e[i] += float(np.abs(np.diff(f)).sum())
        self._n_steady += int((t >= STEADY_FROM).sum())
        # The errors of the last FINAL_WINDOW s: the run may end with this chunk.
        self._tail_t = np.concatenate((self._tail_t, t))
        self._tail_e = np.concatenate((self._tail_e, np.column_stack((a1, a2))))
        keep = self._tail_t >= t[-1] - FINAL_WINDOW
        self._tail_t, self._tail_e = self._tail_t[keep], self._tail_e[keep]
        return self

    def result(self, result: SimulationResult) -> dict:
        """The metrics dictionary of :func:`compute` for the run ``result`` these samples came from."""
        sc = self.scenario
        n = self.n

        def pair(v):
            return _pair(*v) if n else None

        final = self._tail_t >= self._tail_t[-1] - FINAL_WINDOW if n else None
        firsts = [(t, ax) for t, ax in zip(result.window_first_violation, ("pitch", "yaw")) if t is not None]
        first = min(firsts) if firsts else (None, None)
        out = {
            "scenario": sc.name,
            "status": result.status,
            "message": result.message,
            "controller": result.controller,
            "end_time": result.end_time,
            "duration": sc.duration,
            "event_time": result.event_time,
            "event_axis": result.event_axis,
            "event_amount": result.event_amount,
            "diverged_time": result.event_time if result.status == "diverged" else None,
            "constraint_met": result.constraint_met,
            "worst_violation": (None if all(w is None for w in result.window_violation)
                                else [float(w or 0.0) for w in result.window_violation]),
            "first_violation_time": first[0],
            "violation_axis": first[1],
            "worst_tube_violation": _pair(*result.worst_tube_violation),
            "max_abs_error": pair(self._max_e),
            "max_abs_error_constrained": _pair(*self._max_e_win) if self._n_win else None,
            "rmse": pair(np.sqrt(self._sum_e2 / max(n, 1))),
            "final_max_abs_error": pair(self._tail_e[final].max(axis=0)) if n else None,
            "saturation_fraction": pair(self._sat / max(n, 1)),
            "max_abs_u": pair(self._max_u),
            "control_energy": _pair(*self._energy),
            "iae": _pair(*self._iae),
            "ise": _pair(*self._ise),
            "itae": _pair(*self._itae),
            "iae_steady": _pair(*self._iae_steady) if self._n_steady > 1 else None,
            "settling_time": [self._settling(i, result.status) for i in range(2)],
            "violation_steps": self._outside * sc.record_every + (1 if result.status == "barrier_singular" else 0),
            "total_variation_u": _pair(*self._tv_u),
            "error_total_variation": _pair(*self._tv_e),
            "wall_time": result.wall_time,
            "controller_time_mean": (float(np.mean(result.controller_times)) if result.controller_times else None),
            **_time_percentiles("controller_time", result.controller_times),
            **_time_percentiles("controller_solver_time", result.controller_solver_times),
            "controller_fallbacks": result.controller_fallbacks if result.controller_times else None,
        }
        _assert_no_nan(out)
        return out

    def _settling(self, i: int, status: str) -> float | None:
        """Time from which |e| stays below SETTLING_BAND to the end of a completed run."""
        if status != "completed" or not self.n:
            return None
        if not self._above[i]:
            return 0.0
        return None if self._pending[i] else self._settle[i]


def constraint_cell(met: bool | None, na: bool = False) -> str:
    """How a table shows ``constraint_met``: ``met``, ``**not met**``, ``undecided`` (``n/a``
    with ``na``: the scenario has no constrained period)."""
    if na:
        return "n/a"
    return {True: "met", False: "**not met**"}.get(met, "undecided")


def succeeded(m: dict) -> bool:
    """A run counts as a success in a success rate: it completed (a stopped run is a failure,
    whatever its scores) and did not violate the output constraint (``constraint_met`` not False)."""
    return m["status"] == "completed" and m.get("constraint_met") is not False


def _assert_no_nan(obj, key="metrics") -> None:
    if isinstance(obj, dict):
        for k, v in obj.items():
            _assert_no_nan(v, f"{key}.{k}")
    elif isinstance(obj, list):
        for v in obj:
            _assert_no_nan(v, key)
    elif isinstance(obj, float) and not math.isfinite(obj):
        raise ValueError(f"internal error: {key} is {obj}; metrics must be finite or None")
