"""Can *any* admissible input meet a scenario's constraint? Three controller-free checks.

1. **Feed-forward check.** The input that makes the true plant follow ``x_d`` exactly,
   ``u_ff = N^-1 (x_d'' - B(x_d, x_d') - d)``, against the saturation box, and the
   intervals where it leaves the box. If it does, exact tracking is impossible there;
   tracking *within the band* may still be possible.

2. **Certificate** (a proof, under the assumptions below). From the scenario's initial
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
   reported as well.

The dynamics used by all three are :func:`heli2dof.plant.plant_terms`; the CasADi
problem evaluates its plain-Python form on symbols, so there is no second copy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..scenario.config import Scenario
from ..model.plant import disturbance, disturbance_stages, plant_terms, solve2
from ..model.reference import reference
from ..model.time_shift import constraint_bounds, time_shift

AXES = ("pitch", "yaw")


# ---------------------------------------------------------------------------- helpers
def _reference_arrays(sc: Scenario, t: np.ndarray) -> np.ndarray:
    ref = sc.reference.vector()
    return np.array([reference(float(ti), ref) for ti in t])


def _constraint_arrays(sc: Scenario, t: np.ndarray):
    """omega(t), Q_f(t) (n,2), Q_g(t) (n,2) on the grid."""
    c = sc.constraint
    con = c.vector()
    om = np.array([time_shift(float(ti), c.T_x, c.T_y, c.mu_1, c.mu_2, c.order)[0] for ti in t])
    q = np.array([constraint_bounds(float(ti), con) for ti in t]).reshape(-1, 8)
    return om, q[:, [0, 2]], q[:, [4, 6]]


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
def _cos_range(a: float, b: float) -> tuple[float, float]:
    """Exact range of cos on [a, b]."""
    if b - a >= 2 * math.pi:
        return -1.0, 1.0
    lo, hi = min(math.cos(a), math.cos(b)), max(math.cos(a), math.cos(b))
    if math.floor(b / (2 * math.pi)) * 2 * math.pi >= a:
        hi = 1.0
    if math.floor((b - math.pi) / (2 * math.pi)) * 2 * math.pi + math.pi >= a:
        lo = -1.0
    return lo, hi


def _mul(x, y):
    c = (x[0] * y[0], x[0] * y[1], x[1] * y[0], x[1] * y[1])
    return min(c), max(c)


def _add(*xs):
    return sum(x[0] for x in xs), sum(x[1] for x in xs)


def _scale(k, x):
    return (k * x[0], k * x[1]) if k >= 0 else (k * x[1], k * x[0])


def _sq(x):
    if x[0] <= 0 <= x[1]:
        return 0.0, max(x[0] ** 2, x[1] ** 2)
    return min(x[0] ** 2, x[1] ** 2), max(x[0] ** 2, x[1] ** 2)


def acceleration_bounds(sc: Scenario, theta, theta_dot, psi_dot) -> tuple[tuple, tuple]:
    """Interval bounds on the true plant's (pitch, yaw) accelerations, (4) with (6)-(7).

    Over pitch angle ``theta`` and rates in the given intervals, every input in the
    saturation box and every disturbance with ``|d_l| <= max_t |d_l(t)|``.
    """
    p = sc.plant.true
    lo, hi = sc.plant.u_min, sc.plant.u_max
    s1, s2 = (lo[0], hi[0]), (lo[1], hi[1])
    ml2 = p.m_v * p.l_a ** 2
    cos = _cos_range(*theta)
    sincos = _scale(0.5, _cos_range(2 * theta[0] - math.pi / 2, 2 * theta[1] - math.pi / 2))  # sin 2x / 2
    dmax = abs(sc.disturbance.scale) * np.array([0.2, 0.3])  # |d1| <= 0.2, |d2| <= 0.2 + 0.1
    jp = p.T_pp + ml2
    num1 = _add(_scale(-p.m_v * p.g_v * p.l_a, cos), _scale(-p.D_pp, theta_dot),
                _scale(-ml2, _mul(_sq(psi_dot), sincos)), _scale(p.L_ff, s1), _scale(p.L_fd, s2))
    a1 = (num1[0] / jp - dmax[0], num1[1] / jp + dmax[0])
    cos2 = _sq(cos)
    jy = (p.T_yy + ml2 * cos2[0], p.T_yy + ml2 * cos2[1])
    num2 = _add(_scale(-p.D_yy, psi_dot), _scale(2 * ml2, _mul(_mul(theta_dot, psi_dot), sincos)),
                _scale(p.L_df, s1), _scale(p.L_dd, s2))
    q = (num2[0] / jy[0], num2[0] / jy[1], num2[1] / jy[0], num2[1] / jy[1])
    a2 = (min(q) - dmax[1], max(q) + dmax[1])
    return a1, a2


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
    ``{"earliest_violation_time": t, "axis": "pitch"|"yaw"}`` and ``reach`` holds the
    tightest verified intervals of ``omega z1`` (``t``, ``lo``, ``hi``, ``horizon``).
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
    return {"earliest_violation_time": float(t[k]), "axis": axis}, reach


# ---------------------------------------------------------------- 3. best achievable
def _constraint_horizon(sc: Scenario, dt: float) -> float:
    """Last time at which omega is not negligible (plus a margin); the OCP ends there."""
    t = np.arange(0.0, sc.duration + 0.5 * dt, dt)
    om, _, _ = _constraint_arrays(sc, t)
    active = np.flatnonzero(om > 1e-12)
    if active.size == 0:
        return 0.0
    return float(min(sc.duration, t[active[-1]] + 0.2))


def solve_opti(opti):
    """``(solution, status)`` of a CasADi Opti problem: ``"solved"``, or IPOPT's return status with its
    last iterate when it did not converge."""
    try:
        return opti.solve(), "solved"
    except RuntimeError:
        return opti.debug, str(opti.stats().get("return_status", "failed"))


def best_achievable(sc: Scenario, step: float = 0.02, max_iter: int = 3000, verbose: bool = False) -> dict | None:
    """Minimal worst violation over all admissible inputs with full preview (CasADi + IPOPT).

    Returns ``None`` when no constraint is active at any time, else a dict with
    ``violation`` (s on the grid, rad; negative is a margin), ``violation_fine`` (the
    optimal input replayed on a 20x finer grid), ``t``, ``x`` (n+1, 4), ``u`` (n, 2),
    ``solver_status``, ``step``, ``horizon`` and where the optimal trajectory comes
    closest to (or furthest past) a bound: ``worst_time``, ``worst_axis``.
    """
    import casadi as ca

    try:
        ca.GlobalOptions.setNumpyMode(-1)  # numpy functions on casadi symbols, silently
    except AttributeError:  # pragma: no cover - older casadi
        pass
    horizon = _constraint_horizon(sc, step / 10)
    if horizon <= 0:
        return None
    n = max(1, int(math.ceil(horizon / step)))
    t = np.arange(n + 1) * step
    p = sc.plant.true.vector()
    terms = plant_terms.py_func

    def f(x, u, d):
        b1, b2, n11, n12, n21, n22 = terms(p, x[0], x[1], x[2], x[3])
        return ca.vertcat(x[2], x[3], b1 + n11 * u[0] + n12 * u[1] + d[0], b2 + n21 * u[0] + n22 * u[1] + d[1])

    def rk4(h):
        x, u, d = ca.SX.sym("x", 4), ca.SX.sym("u", 2), ca.SX.sym("d", 6)
        k1 = f(x, u, d[0:2])
        k2 = f(x + h / 2 * k1, u, d[2:4])
        k3 = f(x + h / 2 * k2, u, d[2:4])
        k4 = f(x + h * k3, u, d[4:6])
        return ca.Function("rk4", [x, u, d], [x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)])

    def dist(t0, h):
        return np.array(disturbance_stages(t0, h, sc.disturbance.scale, sc.disturbance.phase))

    step_fn = rk4(step)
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
    act = np.flatnonzero(om > 1e-12)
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
    opts = {"ipopt.print_level": 5 if verbose else 0, "print_time": False, "ipopt.max_iter": max_iter,
            "ipopt.tol": 1e-9, "ipopt.sb": "yes"}
    opti.solver("ipopt", opts)
    sol, status = solve_opti(opti)
    xs, us, sv = np.array(sol.value(X)), np.array(sol.value(U)).reshape(2, n), float(sol.value(s))
    th_opt = om[act, None] * (xs[:2, act].T - xd[act, :2])
    per_node = np.maximum(th_opt - qf[act], -qg[act] - th_opt)
    k_worst = int(np.argmax(per_node.max(axis=1)))
    worst_time, worst_axis = float(t[act][k_worst]), AXES[int(np.argmax(per_node[k_worst]))]
    # replay on a finer grid
    sub = 20
    fine = rk4(step / sub)
    x = xs[:, 0].copy()
    worst = -np.inf
    for k in range(n):
        for j in range(sub):
            tj = t[k] + j * step / sub
            x = np.array(fine(x, us[:, k], dist(tj, step / sub))).ravel()
            tt = tj + step / sub
            o, f_, g_ = _constraint_arrays(sc, np.array([tt]))
            if o[0] > 1e-12:
                xdt = _reference_arrays(sc, np.array([tt]))[0, :2]
                th = o[0] * (x[:2] - xdt)
                worst = max(worst, float(np.max(np.maximum(th - f_[0], -g_[0] - th))))
    return {"violation": sv, "violation_fine": worst if math.isfinite(worst) else None, "t": t,
            "x": xs.T, "u": us.T, "solver_status": status, "step": step, "horizon": horizon,
            "worst_time": worst_time, "worst_axis": worst_axis}


# ------------------------------------------------------------------------- together
@dataclass(frozen=True)
class FeasibilityReport:
    """All three checks for one scenario (see the module docstring)."""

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

    @property
    def _window_proof(self) -> dict | None:
        return next((w for w in self.windows or () if w["certified"]), None)

    @property
    def feasible(self) -> bool | None:
        """False when proven (a certificate from t = 0 or at a transition) or shown numerically
        (optimal violation > 0)."""
        if self.certificate is not None or self._window_proof is not None:
            return False
        if self.optimal is None:
            return True if (not self.optimal_skipped and not self._constrained) else None
        v = self.optimal["violation_fine"] if self.optimal["violation_fine"] is not None else self.optimal["violation"]
        if self.optimal["solver_status"] != "solved":
            return None
        return bool(v < 0 and self.optimal["violation"] < 0)

    @property
    def basis(self) -> str | None:
        """What ``feasible`` rests on: the certificate (proof) or optimal control (evidence)."""
        if self.certificate is not None:
            return "certificate (proof)"
        if self._window_proof is not None:
            return f"window certificate at {self._window_proof['transition']} (proof)"
        if self.optimal is not None and self.feasible is not None:
            return "optimal control (numerical evidence)"
        if self.feasible is True:
            return "no constraint is active at any time"
        return None

    @property
    def _constrained(self) -> bool:
        return _constraint_horizon(self.scenario, 1e-3) > 0

    def to_json(self) -> dict:
        """The content of feasibility.json (no arrays; None where a check was not run)."""
        o = self.optimal
        return {
            "scenario": self.scenario.name,
            "feasible": self.feasible,
            "basis": self.basis,
            "certificate": self.certificate,
            "certificate_horizon": None if self.reach is None else self.reach["horizon"],
            "feedforward_exceeds": self.feedforward["exceeds"],
            "feedforward_max_abs_u": self.feedforward["max_abs_u"],
            # one sign convention throughout: a signed violation is > 0 outside the constraint and < 0
            # inside it (then -value is the margin kept); best_achievable_violation is its positive part
            "best_achievable_violation": None if o is None else max(o["violation"], 0.0),
            "best_achievable_signed_violation": None if o is None else o["violation"],
            "best_achievable_signed_violation_fine_grid": None if o is None else o["violation_fine"],
            "optimal_control": None if o is None else {"step": o["step"], "horizon": o["horizon"],
                                                       "solver_status": o["solver_status"],
                                                       "worst_time": o["worst_time"], "worst_axis": o["worst_axis"]},
            "optimal_skipped": self.optimal_skipped,
            "windows": None if self.windows is None else [
                {k: w[k] for k in ("transition", "window", "certified", "proved_violation", "reason")}
                | {"window_optimum_violation": w["window_optimum"]["violation"],
                   "window_optimum_solver_status": w["window_optimum"]["solver_status"]} for w in self.windows],
            "notes": self.notes,
        }


def check(sc: Scenario, skip_optimal: bool = False, ocp_step: float = 0.02, windows: bool = False
          ) -> FeasibilityReport:
    """Run the feed-forward check, the certificate, (unless skipped) the optimal-control bound and,
    with ``windows``, the certificates around the transitions (about 10 s a window)."""
    notes = []
    ff = feedforward(sc)
    cert, reach = certificate(sc)
    if reach is None:
        notes.append("certificate not computed: the input is unbounded (no saturation), so no acceleration bound exists")
    opt = None
    if not skip_optimal:
        opt = best_achievable(sc, step=ocp_step)
        if opt is None:
            notes.append("no constraint is active at any time (omega = 0 throughout): nothing to optimise")
    wins = None
    if windows:
        from .convexity import transition_certificates

        wins = transition_certificates(sc)
        if not wins:
            notes.append("no transition window [T - 1, T + 1] lies inside (0, duration): no window certificate tried")
    return FeasibilityReport(sc, ff, cert, reach, opt, skip_optimal, notes, wins)
