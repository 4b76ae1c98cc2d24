"""Can *any* admissible input meet a scenario's constraint? Three controller-free checks.

Every verdict is given twice (:meth:`FeasibilityReport.periods`): over the **prescribed period**
``[T_x, T_y]``, where the paper claims the constraint, and over the **full tube**, which also
includes the rise of omega before ``T_x`` and its decay after ``T_y`` (where the barrier (18) still
bounds the error by ``Q / omega``, so a controller that keeps the barrier finite must keep it too).
Each verdict is for one plant, the scenario's true plant (nominal model times
``1 + plant.uncertainty``), and names its basis.

1. **Feed-forward check.** The input that makes the true plant follow ``x_d`` exactly,
   ``u_ff = N^-1 (x_d'' - B(x_d, x_d') - d)``, against the saturation box, and the
   intervals where it leaves the box. If it does, exact tracking is impossible there;
   tracking *within the band* may still be possible.

2. **Certificate** (a numerical certificate, under the assumptions below: the interval
   arithmetic is in floating point without outward rounding, so it is not called a proof).
   From the scenario's initial
   state, each axis obeys ``x'' in [a_lo, a_hi]``, where the bounds hold over the
   saturation box, every disturbance with ``|d_l| <= max |d_l(t)|`` and a state box
   that is verified to contain every reachable state up to a horizon ``T`` (a fixpoint
   iteration). Then ``x(t)`` lies in ``[x0 + v0 t + a_lo t^2/2, x0 + v0 t + a_hi t^2/2]``
   for every admissible input. If at some ``t`` the whole interval of ``omega z1`` lies
   outside ``(-Q_g, Q_f)``, *every* admissible input violates the constraint no later
   than ``t``. The earliest such grid time is reported.
   Assumptions: the true plant of the scenario (nominal model times the stated
   uncertainty) is exact; the applied input lies in ``[u_min, u_max]``; the disturbance
   is bounded by the amplitude of the scenario's d(t). The bounds use interval
   arithmetic over (6)-(7) and are outer bounds, so the certificate is sound but may
   fail to find an infeasibility that exists (it ignores the coupling of the two axes
   through the shared inputs).

3. **Best achievable** (numerical evidence, not proof). A direct-transcription
   optimal-control problem with full preview of ``x_d`` and ``d`` and the true plant
   (RK4 multiple shooting, piecewise-constant inputs, CasADi + IPOPT) minimises the
   worst constraint violation ``s = max_k max(omega z - Q_f, -Q_g - omega z)`` over the
   grid. ``s < 0`` means that an input keeps a margin ``-s`` everywhere on the grid. The
   optimal input is then replayed on a 20 times finer grid and its violation there is
   reported as well. The value IPOPT returns is the violation of *one* admissible input, an
   **achievable** violation: an *upper* bound on the best achievable (a local optimiser may
   miss a better input). Only a certificate gives a lower bound. With ``period`` the
   constraint is imposed only on the nodes in that period (the prescribed period's check).

The dynamics used by all three are :func:`heli2dof.model.plant.plant_terms`; the CasADi
problem is :mod:`heli2dof.model.symbolic`, its plain-Python form on symbols, so there is no second copy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from ..scenario.config import Scenario
from ..model import symbolic
from ..codes import AXES
from ..model.plant import disturbance, disturbance_stages, plant_terms, solve2
from ..scenario.signals import constraint_arrays as _constraint_arrays  # noqa: F401 - used here and by convexity
from ..scenario.signals import reference_arrays as _reference_arrays  # noqa: F401
from .interval_bounds import acceleration_bounds  # also heli2dof.analysis.feasibility.acceleration_bounds


# ---------------------------------------------------------------------------- helpers
def true_intervals(mask: np.ndarray, t: np.ndarray) -> list[list[float]]:
    """``[[t_start, t_end], ...]`` of the runs where ``mask`` is true."""
    out = []
    if not mask.any():
        return out
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    for a, b in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1):
        out.append([float(t[a]), float(t[b])])
    return out


# ------------------------------------------------------------------- 1. feed-forward
def feedforward(sc: Scenario, dt: float = 1e-3) -> dict:
    """The exact-tracking input on the true plant and where it leaves the saturation box."""
    t = np.arange(0.0, sc.duration + 0.5 * dt, dt)
    xd = _reference_arrays(sc, t)
    p = sc.plant.true.vector()
    u = np.empty((t.size, 2))
    for k, tk in enumerate(t):
        th, ps, thd, psd, thdd, psdd = xd[k]
        b1, b2, n11, n12, n21, n22 = plant_terms(p, th, ps, thd, psd)
        d1, d2 = disturbance(tk, sc.disturbance.scale, sc.disturbance.phase)
        u[k] = solve2(n11, n12, n21, n22, thdd - b1 - d1, psdd - b2 - d2)
    lo, hi = np.array(sc.plant.u_min), np.array(sc.plant.u_max)
    exceeds = ((u < lo) | (u > hi)).any(axis=1)
    return {"t": t, "u": u, "exceeds": true_intervals(exceeds, t),
            "max_abs_u": [float(np.abs(u[:, 0]).max()), float(np.abs(u[:, 1]).max())]}


# --------------------------------------------------------------------- 2. certificate
def _reach(x0, v0, a, t):
    """Position and velocity intervals of x'' in [a_lo, a_hi] from (x0, v0): exact outer bounds."""
    return (x0 + v0 * t + 0.5 * a[0] * t * t, x0 + v0 * t + 0.5 * a[1] * t * t,
            v0 + a[0] * t, v0 + a[1] * t)


def _hull(lo, hi):
    return float(np.min(lo)), float(np.max(hi))


def reachable(sc: Scenario, horizon: float, dt: float = 1e-4, iterations: int = 60):
    """Reachable position intervals of both axes on ``[0, horizon]``, or None if unverified.

    Fixpoint: start from the initial state; bound the accelerations over the current state
    box; take the hull of the resulting reachable positions and velocities over
    ``[0, horizon]`` (the grid includes the vertex of each parabola); repeat until the box
    no longer grows. Returns ``(t, lo (n,2), hi (n,2), accel_bounds)``.
    """
    if not all(math.isfinite(v) for v in (*sc.plant.u_min, *sc.plant.u_max)):
        return None
    x0 = np.array(sc.initial.x1)
    v0 = np.array(sc.initial.x2)
    t = np.arange(0.0, horizon + 0.5 * dt, dt)
    box = {"th": (x0[0], x0[0]), "thd": (v0[0], v0[0]), "psd": (v0[1], v0[1])}
    for _ in range(iterations):
        a = acceleration_bounds(sc, box["th"], box["thd"], box["psd"])
        xs = []
        for i in (0, 1):
            lo, hi, vlo, vhi = _reach(x0[i], v0[i], a[i], t)
            tv = []
            for ai in a[i]:  # vertex of each parabola inside the horizon (rigorous hull)
                if ai != 0 and 0 < -v0[i] / ai < horizon:
                    tv.append(-v0[i] / ai)
            extra_lo, extra_hi, _, _ = _reach(x0[i], v0[i], a[i], np.array(tv + [0.0]))
            xs.append((np.concatenate([lo, extra_lo, extra_hi]), np.concatenate([hi, extra_lo, extra_hi]),
                       vlo, vhi))
        new = {"th": _hull(xs[0][0], xs[0][1]), "thd": _hull(xs[0][2], xs[0][3]), "psd": _hull(xs[1][2], xs[1][3])}
        grown = any(new[k][0] < box[k][0] or new[k][1] > box[k][1] for k in box)
        if not grown:
            lo = np.column_stack([_reach(x0[i], v0[i], a[i], t)[0] for i in (0, 1)])
            hi = np.column_stack([_reach(x0[i], v0[i], a[i], t)[1] for i in (0, 1)])
            return t, lo, hi, a
        pad = 1e-9
        box = {k: (min(box[k][0], new[k][0]) - pad, max(box[k][1], new[k][1]) + pad) for k in box}
        if max(abs(v) for k in ("thd", "psd") for v in box[k]) > 1e3:
            return None  # the box keeps growing: this horizon cannot be verified
    return None


#: Horizons tried by :func:`certificate`; each verified one gives valid outer bounds.
HORIZONS = (10.0, 5.0, 2.0, 1.0, 0.5, 0.2, 0.1, 0.05)


def certificate(sc: Scenario, dt: float = 1e-4):
    """Earliest grid time at which every admissible input has violated the constraint.

    Returns ``(certificate or None, reach)`` where ``certificate`` is
    ``{"earliest_violation_time": t, "axis": "pitch"|"yaw", "earliest_in_period": t or None,
    "axis_in_period": ...}`` (the first grid time inside the prescribed period ``[T_x, T_y]`` at
    which every input violates, None when there is none within the verified horizon) and
    ``reach`` holds the tightest verified intervals of ``omega z1`` (``t``, ``lo``, ``hi``,
    ``horizon``).
    """
    best = None
    for T in HORIZONS:
        T = min(T, sc.duration)
        r = reachable(sc, T, dt)
        if r is None:
            continue
        t, lo, hi, _ = r
        if best is None:
            best = {"t": t, "lo": lo, "hi": hi, "horizon": T}
        else:  # intersect: every verified bound is valid, keep the tightest
            n = t.size
            best["lo"][:n] = np.maximum(best["lo"][:n], lo)
            best["hi"][:n] = np.minimum(best["hi"][:n], hi)
    if best is None:
        return None, None
    t = best["t"]
    xd = _reference_arrays(sc, t)[:, :2]
    om, qf, qg = _constraint_arrays(sc, t)
    z_lo, z_hi = best["lo"] - xd, best["hi"] - xd
    th_lo, th_hi = om[:, None] * z_lo, om[:, None] * z_hi
    certain = (th_hi <= -qg) | (th_lo >= qf)
    reach = {"t": t, "z_lo": z_lo, "z_hi": z_hi, "omega": om, "Qf": qf, "Qg": qg, "horizon": best["horizon"]}
    hit = certain.any(axis=1)
    if not hit.any():
        return None, reach
    k = int(np.argmax(hit))
    axis = AXES[int(np.argmax(certain[k]))]
    in_period = hit & (t >= sc.constraint.T_x) & (t <= sc.constraint.T_y)
    kp = int(np.argmax(in_period)) if in_period.any() else None
    return {"earliest_violation_time": float(t[k]), "axis": axis,
            "earliest_in_period": None if kp is None else float(t[kp]),
            "axis_in_period": None if kp is None else AXES[int(np.argmax(certain[kp]))]}, reach


# ---------------------------------------------------------------- 3. best achievable
def _constraint_horizon(sc: Scenario, dt: float) -> float:
    """Last time at which omega is not negligible (plus a margin); the OCP ends there."""
    t = np.arange(0.0, sc.duration + 0.5 * dt, dt)
    om, _, _ = _constraint_arrays(sc, t)
    active = np.flatnonzero(om > 1e-12)
    if active.size == 0:
        return 0.0
    return float(min(sc.duration, t[active[-1]] + 0.2))


def best_achievable(sc: Scenario, step: float = 0.02, max_iter: int = 3000, verbose: bool = False,
                    period: tuple[float, float] | None = None) -> dict | None:
    """Smallest worst violation IPOPT finds over admissible inputs with full preview (CasADi + IPOPT).

    The value is achieved by the input returned: an achievable violation, an *upper* bound on the
    best achievable (numerical evidence, not a proof). With ``period = (t_a, t_b)`` the constraint
    is imposed only at the nodes with ``t_a <= t <= t_b`` (and the problem ends at ``t_b``).

    Returns ``None`` when no constraint is active at any time (in the period), else a dict with
    ``violation`` (s on the grid, rad; negative is a margin), ``violation_fine`` (the
    optimal input replayed on a 20x finer grid), ``t``, ``x`` (n+1, 4), ``u`` (n, 2),
    ``solver_status``, ``step``, ``horizon`` and where the optimal trajectory comes
    closest to (or furthest past) a bound: ``worst_time``, ``worst_axis``.
    """
    ca = symbolic.casadi()
    horizon = _constraint_horizon(sc, step / 10)
    if period is not None:
        horizon = min(horizon, float(period[1]))
    if horizon <= 0:
        return None
    n = max(1, int(math.ceil(horizon / step)))
    t = np.arange(n + 1) * step
    p = sc.plant.true.vector()
    def dist(t0, h):
        return np.array(disturbance_stages(t0, h, sc.disturbance.scale, sc.disturbance.phase))

    step_fn = symbolic.rk4(p, step)
    xd = _reference_arrays(sc, t)
    om, qf, qg = _constraint_arrays(sc, t)
    lo, hi = np.array(sc.plant.u_min), np.array(sc.plant.u_max)

    opti = ca.Opti()
    X = opti.variable(4, n + 1)
    U = opti.variable(2, n)
    s = opti.variable()
    opti.subject_to(X[:, 0] == np.array([*sc.initial.x1, *sc.initial.x2]))
    D = np.column_stack([dist(t[k], step) for k in range(n)])
    Xn = step_fn.map(n)(X[:, :n], U, D)
    opti.subject_to(X[:, 1:] == Xn)
    for i in (0, 1):
        if math.isfinite(lo[i]):
            opti.subject_to(U[i, :] >= lo[i])
        if math.isfinite(hi[i]):
            opti.subject_to(U[i, :] <= hi[i])
    in_period = (np.ones(t.size, bool) if period is None
                 else (t >= period[0] - 1e-9 * step) & (t <= period[1] + 1e-9 * step))
    act = np.flatnonzero((om > 1e-12) & in_period)
    if act.size == 0:
        return None
    for i in (0, 1):
        th = (X[i, act] - xd[act, i].reshape(1, -1)) * om[act].reshape(1, -1)
        opti.subject_to(th - qf[act, i].reshape(1, -1) <= s)
        opti.subject_to(-qg[act, i].reshape(1, -1) - th <= s)
    bound = np.minimum(np.abs(lo), np.abs(hi))
    scale = np.where(np.isfinite(bound), np.maximum(bound, 1.0), 1.0)  # smoothing term in units of the bound
    du = U[:, 1:] - U[:, :-1]
    opti.minimize(s + 1e-8 * ca.sumsqr(du / scale.reshape(2, 1)))
    # warm start on the reference and the clipped feed-forward input
    ff = feedforward(sc, dt=step)
    opti.set_initial(X, np.vstack([xd[:, 0], xd[:, 1], xd[:, 2], xd[:, 3]]))
    opti.set_initial(U, np.clip(ff["u"][:n].T, lo.reshape(2, 1), hi.reshape(2, 1)))
    opti.set_initial(s, 0.1)
    opti.solver("ipopt", {**symbolic.IPOPT_OPTIONS, "ipopt.print_level": 5 if verbose else 0,
                          "ipopt.max_iter": max_iter})
    sol, status = symbolic.solve_opti(opti)
    xs, us, sv = np.array(sol.value(X)), np.array(sol.value(U)).reshape(2, n), float(sol.value(s))
    th_opt = om[act, None] * (xs[:2, act].T - xd[act, :2])
    per_node = np.maximum(th_opt - qf[act], -qg[act] - th_opt)
    k_worst = int(np.argmax(per_node.max(axis=1)))
    worst_time, worst_axis = float(t[act][k_worst]), AXES[int(np.argmax(per_node[k_worst]))]
    # replay on a finer grid
    sub = 20
    fine = symbolic.rk4(p, step / sub)
    x = xs[:, 0].copy()
    worst = -np.inf
    for k in range(n):
        for j in range(sub):
            tj = t[k] + j * step / sub
            x = np.array(fine(x, us[:, k], dist(tj, step / sub))).ravel()
            tt = tj + step / sub
            o, f_, g_ = _constraint_arrays(sc, np.array([tt]))
            if o[0] > 1e-12 and (period is None or period[0] <= tt <= period[1]):
                xdt = _reference_arrays(sc, np.array([tt]))[0, :2]
                th = o[0] * (x[:2] - xdt)
                worst = max(worst, float(np.max(np.maximum(th - f_[0], -g_[0] - th))))
    return {"violation": sv, "violation_fine": worst if math.isfinite(worst) else None, "t": t,
            "x": xs.T, "u": us.T, "solver_status": status, "step": step, "horizon": horizon,
            "worst_time": worst_time, "worst_axis": worst_axis,
            "period": None if period is None else [float(period[0]), float(period[1])]}


# ------------------------------------------------------------------------- together
#: The plant every verdict is for, in words (the certificate and the optimum hold for this plant only).
TRUE_PLANT = "the scenario's true plant (nominal model times 1 + plant.uncertainty)"
NOMINAL_PLANT = "the nominal plant (no uncertainty)"


def _signed(o: dict | None) -> float | None:
    """The worse of the grid and the fine-grid signed violation of an optimal-control result."""
    if o is None:
        return None
    return max(o["violation"], o["violation_fine"]) if o["violation_fine"] is not None else o["violation"]


def _certificate_basis(cert: dict) -> str:
    del cert  # one basis for every reachability certificate: its interval bounds are not outward-rounded
    return "reachability certificate (numerical certificate: floating-point interval bounds)"


def _window_basis(w: dict) -> str:
    a, b = w["window"]
    return (f"window certificate on [{a:g}, {b:g}] s (numerical certificate: the known functions of time are "
            "enclosed from a finer grid)")


@dataclass(frozen=True)
class FeasibilityReport:
    """All three checks for one scenario and one plant (see the module docstring)."""

    scenario: Scenario
    feedforward: dict
    certificate: dict | None
    reach: dict | None
    optimal: dict | None = None
    optimal_skipped: bool = True
    notes: list = field(default_factory=list)
    #: The certificates on [T - 1, T + 1] around T_x and T_y (:func:`heli2dof.analysis.convexity.
    #: transition_certificates`), None when not asked for.
    windows: list | None = None
    #: The optimal-control check over the prescribed period alone, when the full tube's was not
    #: feasible (a feasible full tube is feasible in the period with the same input).
    optimal_period: dict | None = None
    #: The same checks for the nominal plant (:func:`check` with ``nominal``), else None.
    nominal: "FeasibilityReport | None" = None
    plant: str = TRUE_PLANT

    @property
    def prescribed_period(self) -> tuple[float, float] | None:
        """``(T_x, T_y)``, or None when the scenario has none (``T_y <= T_x``, case 3)."""
        c = self.scenario.constraint
        return (float(c.T_x), float(c.T_y)) if c.T_y > c.T_x else None

    def _optimum_verdict(self, o: dict | None, what: str) -> tuple[bool | None, str | None]:
        if o is None or o["solver_status"] != "solved":
            return None, None
        v = _signed(o)
        return bool(v < 0 and o["violation"] < 0), f"optimal control over {what} (numerical evidence)"

    def _full_tube(self) -> tuple[bool | None, str | None]:
        if self.certificate is not None:
            return False, _certificate_basis(self.certificate)
        w = next((w for w in self.windows or () if w["certified"]), None)
        if w is not None:
            return False, _window_basis(w)
        if self.optimal is None:
            if not self.optimal_skipped and not self._constrained:
                return True, "no constraint is active at any time"
            return None, None
        return self._optimum_verdict(self.optimal, "the full tube")

    def _prescribed(self) -> tuple[bool | None, str | None]:
        p = self.prescribed_period
        if p is None:
            return None, "no prescribed period (T_y <= T_x)"
        if self.certificate is not None and self.certificate.get("earliest_in_period") is not None:
            return False, _certificate_basis(self.certificate)
        w = next((w for w in self.windows or () if w["certified"] and p[0] <= w["window"][0]
                  and w["window"][1] <= p[1]), None)
        if w is not None:
            return False, _window_basis(w)
        full, basis = self._optimum_verdict(self.optimal, "the full tube")
        if full:  # the input that keeps the whole tube keeps the period
            return True, basis
        if self.optimal_period is not None:
            return self._optimum_verdict(self.optimal_period, f"[{p[0]:g}, {p[1]:g}] s only")
        return None, None

    def periods(self) -> dict:
        """The two verdicts, each with the window it covers and its basis: ``prescribed`` ([T_x, T_y],
        where the paper claims the constraint) and ``full_tube`` (wherever omega > 0, including the
        rise before T_x and the decay after T_y)."""
        pf, pb = self._prescribed()
        ff, fb = self._full_tube()
        h = _constraint_horizon(self.scenario, 1e-3)
        return {"prescribed": {"window": None if self.prescribed_period is None else list(self.prescribed_period),
                               "feasible": pf, "basis": pb},
                "full_tube": {"window": [0.0, h] if h > 0 else None, "feasible": ff, "basis": fb}}

    @property
    def feasible(self) -> bool | None:
        """The full tube's verdict (see :meth:`periods` for the prescribed period's): False when a
        certificate or the optimal-control check (violation > 0) says so, True when an input keeps it."""
        return self._full_tube()[0]

    @property
    def basis(self) -> str | None:
        """What ``feasible`` rests on (a certificate, or optimal control as numerical evidence)."""
        return self._full_tube()[1]

    @property
    def _constrained(self) -> bool:
        return _constraint_horizon(self.scenario, 1e-3) > 0

    def to_json(self) -> dict:
        """The content of feasibility.json (no arrays; None where a check was not run)."""
        o = self.optimal
        op = self.optimal_period
        out = {
            "scenario": self.scenario.name,
            "plant": self.plant,
            "feasible": self.feasible,
            "basis": self.basis,
            "periods": self.periods(),
            "certificate": self.certificate,
            "certificate_horizon": None if self.reach is None else self.reach["horizon"],
            "feedforward_exceeds": self.feedforward["exceeds"],
            "feedforward_max_abs_u": self.feedforward["max_abs_u"],
            # one sign convention throughout: a signed violation is > 0 outside the constraint and < 0
            # inside it (then -value is the margin kept); best_achievable_violation is its positive part.
            # It is the violation of the input IPOPT returned: achievable, an upper bound on the best.
            "best_achievable_violation": None if o is None else max(o["violation"], 0.0),
            "best_achievable_signed_violation": None if o is None else o["violation"],
            "best_achievable_signed_violation_fine_grid": None if o is None else o["violation_fine"],
            "optimal_control": None if o is None else {"step": o["step"], "horizon": o["horizon"],
                                                       "solver_status": o["solver_status"],
                                                       "worst_time": o["worst_time"], "worst_axis": o["worst_axis"]},
            "optimal_control_prescribed_period": None if op is None else {
                k: op[k] for k in ("period", "step", "horizon", "solver_status", "worst_time", "worst_axis",
                                   "violation", "violation_fine")},
            "optimal_skipped": self.optimal_skipped,
            "windows": None if self.windows is None else [
                {k: w[k] for k in ("transition", "window", "inside_period", "certified", "proved_violation", "reason")}
                | {"window_optimum_violation": w["window_optimum"]["violation"],
                   "window_optimum_solver_status": w["window_optimum"]["solver_status"]} for w in self.windows],
            "notes": self.notes,
        }
        if self.nominal is not None:
            out["nominal"] = {k: v for k, v in self.nominal.to_json().items() if k not in ("scenario", "nominal")}
        return out


def check(sc: Scenario, skip_optimal: bool = False, ocp_step: float = 0.02, windows: bool = False,
          nominal: bool = False) -> FeasibilityReport:
    """Run the feed-forward check, the certificate, (unless skipped) the optimal-control check (and,
    when the full tube is not shown feasible, the same over the prescribed period alone) and, with
    ``windows``, the certificates around the transitions (about 10 s a window); with ``nominal``
    all of it once more for the nominal plant (``report.nominal``). A true plant with a nonlinear
    thrust map is refused (InputError): every check here models the torque as linear."""
    from ..model.thrust import require_linear

    require_linear(sc.plant, "feasibility")
    rep = _check(sc, skip_optimal, ocp_step, windows)
    if nominal:
        from ..scenario.variants import nominal_plant

        rep = replace(rep, nominal=replace(_check(nominal_plant(sc), skip_optimal, ocp_step, windows),
                                           plant=NOMINAL_PLANT))
    return rep


def _check(sc: Scenario, skip_optimal: bool, ocp_step: float, windows: bool) -> FeasibilityReport:
    notes = []
    ff = feedforward(sc)
    cert, reach = certificate(sc)
    if reach is None:
        notes.append("certificate not computed: the input is unbounded (no saturation), so no acceleration bound exists")
    opt = opt_period = None
    c = sc.constraint
    if not skip_optimal:
        opt = best_achievable(sc, step=ocp_step)
        if opt is None:
            notes.append("no constraint is active at any time (omega = 0 throughout): nothing to optimise")
        elif c.T_y > c.T_x and not (opt["solver_status"] == "solved" and _signed(opt) < 0 and opt["violation"] < 0):
            opt_period = best_achievable(sc, step=ocp_step, period=(c.T_x, c.T_y))
    wins = None
    if windows:
        from .convexity import transition_certificates

        wins = transition_certificates(sc)
        if not wins:
            notes.append("no transition window [T - 1, T + 1] lies inside (0, duration): no window certificate tried")
    return FeasibilityReport(sc, ff, cert, reach, opt, skip_optimal, notes, wins, opt_period)
