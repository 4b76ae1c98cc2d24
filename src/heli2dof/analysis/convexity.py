"""A convexity certificate over a window: can the error stay in the constraint tube there?

The reachability certificate of :mod:`heli2dof.analysis.feasibility` propagates the state from
t = 0 and loses all precision after a fraction of a second, so it cannot speak about a
transition at T_x = 10 s or T_y = 30 s. This certificate does not start from the initial
state. It argues by contradiction over a window ``[t_a, t_b]``:

*Hypothesis H*: the constraint holds on both axes throughout the window,
``Lo(t) < z(t) < Up(t)`` with ``Lo = -Q_g / omega``, ``Up = Q_f / omega`` (omega > 0).

1. **Velocity box, global.** From the initial state at rest, the damping of (1)-(2) makes the
   box ``|theta'| <= V_p``, ``|psi'| <= V_y`` invariant for every admissible input
   (:func:`invariant_velocity_box`: at its faces the acceleration points inward).
2. **Acceleration bounds.** On every grid cell, interval arithmetic over (6)-(7)
   (:func:`heli2dof.analysis.interval_bounds.acceleration_bounds`) over the positions allowed by
   H, the current velocity box, the saturation box and the disturbance gives
   ``g_lo <= z'' = x'' - x_d'' <= g_hi``.
3. **Velocity under H.** Taylor's formula with integral remainder between two grid times,
   both inside the tube, bounds ``z'`` at every grid time:
   ``z'(t_i) <= (Up_j - Lo_i - int_{t_i}^{t_j} (t_j - s) g_lo ds) / (t_j - t_i)`` and three
   companions (forward and backward, upper and lower). Steps 2 and 3 are iterated.
4. **Convexity test.** For ``t_0 < t_m < t_1`` in the window, with the Green's function
   ``G >= 0`` of the interval, ``z(t_m) = l z(t_0) + (1 - l) z(t_1) - int G z''``, so
   ``z(t_m) <= l Up_0 + (1 - l) Up_1 - int G g_lo``. If that is ``<= Lo(t_m)`` (or the mirror
   bound ``>= Up(t_m)``) for some triple, H is false: **every admissible input violates the
   constraint on some axis somewhere in the window**. A window that reaches past ``T_y`` (or
   starts before ``T_x``) says nothing about the prescribed period ``[T_x, T_y]`` alone: the
   violation may lie in the decay (or the rise) of omega. Where ``g_lo > 0`` (the error is
   forced convex) this is the statement that a convex function cannot stay long in a band.

Assumptions (as the reachability certificate, plus one): the scenario's true plant is exact;
the applied input lies in the saturation box; the disturbance is the scenario's ``d(t)``
(``disturbance="known"``, the assumption of the optimal-control bound) or any disturbance
bounded by its amplitude (``"bounded"``, the assumption of the reachability certificate).
Known functions of time (``x_d``, ``x_d'``, ``x_d''``, ``omega``, ``Q_f``, ``Q_g``, ``d``) are
enclosed on a cell by their values on a 10 times finer grid, widened by a curvature term
``h_fine^2 M / 8`` with ``M`` twice the largest second difference seen, and the interval
arithmetic is in floating point without outward rounding. So the result is a **numerical
certificate**, not a proof: sound if those enclosures hold, which is checked numerically (the
tests), not proved.
"""

from __future__ import annotations

import math

import numpy as np

from ..model import symbolic
from ..codes import AXES
from ..model.plant import DISTURBANCE_BOUND, disturbance, disturbance_stages
from ..scenario.signals import constraint_arrays as _constraint_arrays
from ..scenario.signals import reference_arrays as _reference_arrays
from .interval_bounds import acceleration_bounds

SUB = 10  # fine samples per cell for the enclosures of known functions


def invariant_velocity_box(sc, iterations: int = 50) -> tuple[float, float] | None:
    """``(V_p, V_y)``: a box of rates that no admissible trajectory from rest can leave.

    At ``theta' = V_p`` the pitch acceleration is at most
    ``(m g l + |L_ff| U + |L_fd| U + m l^2 V_y^2 / 2 - D_pp V_p) / J_p + d_1`` (U the larger
    saturation magnitude); at ``psi' = V_y`` the yaw acceleration is at most
    ``(|L_df| U + |L_dd| U + m l^2 V_p V_y - D_yy V_y) / J_y + d_2``. The smallest box where
    both are < 0 (and mirror-wise at the lower faces) is found by iteration; it is invariant
    because the flow points strictly inward on its faces and contains the initial rates.
    """
    p = sc.plant.true
    u = max(abs(v) for v in (*sc.plant.u_min, *sc.plant.u_max))
    if not math.isfinite(u):
        return None
    ml2 = p.m_v * p.l_a ** 2
    jp, jy_min = p.T_pp + ml2, p.T_yy
    dmax = abs(sc.disturbance.scale) * np.array(DISTURBANCE_BOUND)
    v0 = np.abs(sc.initial.x2)
    vp, vy = float(v0[0]), float(v0[1])
    for _ in range(iterations):
        vp_new = (abs(p.m_v * p.g_v * p.l_a) + (abs(p.L_ff) + abs(p.L_fd)) * u + 0.5 * ml2 * vy ** 2
                  + jp * dmax[0]) / p.D_pp
        den = p.D_yy - ml2 * vp_new
        if den <= 0:
            return None
        vy_new = ((abs(p.L_df) + abs(p.L_dd)) * u + (p.T_yy + ml2) * dmax[1]) / den
        vp_new, vy_new = max(vp_new, float(v0[0])) * 1.001, max(vy_new, float(v0[1])) * 1.001
        if abs(vp_new - vp) < 1e-9 * vp_new and abs(vy_new - vy) < 1e-9 * vy_new:
            return vp_new, vy_new
        vp, vy = vp_new, vy_new
    del jy_min
    return vp, vy


def _enclose(f_fine: np.ndarray, h_fine: float) -> tuple[np.ndarray, np.ndarray]:
    """Per cell (SUB fine steps), the range of a smooth function from its fine samples (n*SUB+1, ...)."""
    d2 = np.abs(np.diff(f_fine, 2, axis=0)).max(axis=0) / h_fine ** 2 if f_fine.shape[0] > 2 else 0.0
    pad = 2.0 * d2 * h_fine ** 2 / 8
    n = (f_fine.shape[0] - 1) // SUB
    idx = np.arange(n)[:, None] * SUB + np.arange(SUB + 1)[None, :]
    seg = f_fine[idx]
    return seg.min(axis=1) - pad, seg.max(axis=1) + pad


def _prefix(g: np.ndarray, tc: np.ndarray, h: float):
    """Prefix sums for the integrals of a piecewise-constant g (one value per cell)."""
    p0 = np.concatenate([[0.0], np.cumsum(g * h)])
    p1 = np.concatenate([[0.0], np.cumsum(g * h * (tc + h / 2))])
    return p0, p1


def _fwd(p0, p1, t, i, j):
    """int_{t_i}^{t_j} (t_j - s) g ds for i <= j (broadcasting)."""
    return t[j] * (p0[j] - p0[i]) - (p1[j] - p1[i])


def _bwd(p0, p1, t, j, i):
    """int_{t_j}^{t_i} (s - t_j) g ds for j <= i."""
    return (p1[i] - p1[j]) - t[j] * (p0[i] - p0[j])


def _velocity_bounds(t, lo, up, glo, ghi, h):
    """Bounds on z' at every grid time under H, from every other grid time of the window."""
    n = t.size
    P0l, P1l = _prefix(glo, t[:-1], h)
    P0h, P1h = _prefix(ghi, t[:-1], h)
    i = np.arange(n)[:, None]
    j = np.arange(n)[None, :]
    with np.errstate(divide="ignore", invalid="ignore"):
        dt = t[j] - t[i]
        fw = j > i
        bw = j < i
        ii, jj = np.broadcast_arrays(i, j)
        a, b = np.minimum(ii, jj), np.maximum(ii, jj)
        I_lo = _fwd(P0l, P1l, t, a, b)  # forward integrals from t_i to t_j (i < j)
        I_hi = _fwd(P0h, P1h, t, a, b)
        J_lo = _bwd(P0l, P1l, t, a, b)  # backward, from t_j to t_i (j < i)
        J_hi = _bwd(P0h, P1h, t, a, b)
        up_f = np.where(fw, (up[j] - lo[i] - I_lo) / dt, np.inf)
        lo_f = np.where(fw, (lo[j] - up[i] - I_hi) / dt, -np.inf)
        up_b = np.where(bw, (up[i] - lo[j] + J_hi) / (-dt), np.inf)
        lo_b = np.where(bw, (lo[i] - up[j] + J_lo) / (-dt), -np.inf)
    return np.minimum(up_f.min(axis=1), up_b.min(axis=1)), np.maximum(lo_f.max(axis=1), lo_b.max(axis=1))


def _convexity_test(t, lo, up, glo, ghi, h, stride: int):
    """Search t_0 < t_m < t_1 (every ``stride``-th grid time) for a contradiction of H.

    Returns ``(margin, (t0, tm, t1), side)``: margin > 0 means the bound on z(t_m) lies outside
    the tube by that much (H is false); the largest margin found.
    """
    P0l, P1l = _prefix(glo, t[:-1], h)
    P0h, P1h = _prefix(ghi, t[:-1], h)
    k = np.arange(0, t.size, stride)
    best = (-np.inf, None, None)
    for m in k[1:-1]:
        i0 = k[k < m][:, None]
        i1 = k[k > m][None, :]
        T0, T1, Tm = t[i0], t[i1], t[m]
        lam = (T1 - Tm) / (T1 - T0)
        g_lo = lam * _bwd(P0l, P1l, t, i0, m) + (1 - lam) * _fwd(P0l, P1l, t, m, i1)
        g_hi = lam * _bwd(P0h, P1h, t, i0, m) + (1 - lam) * _fwd(P0h, P1h, t, m, i1)
        z_up = lam * up[i0] + (1 - lam) * up[i1] - g_lo  # z(t_m) <= z_up
        z_lo = lam * lo[i0] + (1 - lam) * lo[i1] - g_hi  # z(t_m) >= z_lo
        for side, marg in (("below", lo[m] - z_up), ("above", z_lo - up[m])):
            q = np.unravel_index(int(np.argmax(marg)), marg.shape)
            if marg[q] > best[0]:
                best = (float(marg[q]), (float(T0[q[0], 0]), float(Tm), float(T1[0, q[1]])), side)
    return best


def window_certificate(sc, t_a: float, t_b: float, h: float = 2e-3, disturbance_model: str = "known",
                       iterations: int = 6, stride: int = 5, widen: float = 0.0) -> dict:
    """Run the certificate on ``[t_a, t_b]``; see the module docstring.

    ``widen`` > 0 tests the tube ``-Q_g - widen < omega z < Q_f + widen`` instead: when that is
    certified, every admissible input violates the constraint by *more than* ``widen`` (in the
    units of ``omega z``, those of the optimal-control bound).

    Returns a dict with ``certified`` (True: every admissible input violates the constraint on
    some axis in the window), per axis the best convexity ``margin`` (> 0 certifies), the
    triple and side where it is largest, the velocity boxes, and how often ``z''`` has one
    sign on the window (``one_sign_share``).
    """
    n = max(2, int(round((t_b - t_a) / h)))
    t = t_a + h * np.arange(n + 1)
    hf = h / SUB
    tf = t_a + hf * np.arange(n * SUB + 1)
    xd_f = _reference_arrays(sc, tf)
    om_f, qf_f, qg_f = _constraint_arrays(sc, tf)
    if not om_f.min() > 0:
        raise ValueError(f"omega vanishes in [{t_a}, {t_b}]: the tube is unbounded there")
    lo_f, up_f = -(qg_f + widen) / om_f[:, None], (qf_f + widen) / om_f[:, None]
    lo, up = lo_f[::SUB], up_f[::SUB]  # at the grid times (H holds there strictly)
    # cell enclosures of the known functions
    pos_lo, _ = _enclose(xd_f[:, :2] + lo_f, hf)
    _, pos_hi = _enclose(xd_f[:, :2] + up_f, hf)
    xdd_lo, xdd_hi = _enclose(xd_f[:, 4:6], hf)
    xdv_lo, xdv_hi = _enclose(xd_f[:, 2:4], hf)
    d_f = np.array([disturbance(float(x), sc.disturbance.scale, sc.disturbance.phase) for x in tf])
    d_lo, d_hi = _enclose(d_f, hf)
    vbox = invariant_velocity_box(sc)
    if vbox is None:
        raise ValueError("no invariant velocity box (unbounded input or too little damping)")
    vel_lo = np.tile(-np.array(vbox), (n, 1))
    vel_hi = np.tile(np.array(vbox), (n, 1))
    known = disturbance_model == "known"
    sc_nod = sc if not known else _without_disturbance(sc)
    history = []
    for it in range(iterations + 1):
        glo = np.empty((n, 2))
        ghi = np.empty((n, 2))
        for c in range(n):
            a1, a2 = acceleration_bounds(sc_nod, (pos_lo[c, 0], pos_hi[c, 0]), (vel_lo[c, 0], vel_hi[c, 0]),
                                         (vel_lo[c, 1], vel_hi[c, 1]))
            if known:
                a1 = (a1[0] + d_lo[c, 0], a1[1] + d_hi[c, 0])
                a2 = (a2[0] + d_lo[c, 1], a2[1] + d_hi[c, 1])
            glo[c] = a1[0] - xdd_hi[c, 0], a2[0] - xdd_hi[c, 1]
            ghi[c] = a1[1] - xdd_lo[c, 0], a2[1] - xdd_lo[c, 1]
        history.append({"iteration": it, "vel_width_max": float((vel_hi - vel_lo).max())})
        if it == iterations:
            break
        # velocity bounds at grid times under H, then per cell
        new_lo, new_hi = vel_lo.copy(), vel_hi.copy()
        for ax in (0, 1):
            zu, zl = _velocity_bounds(t, lo[:, ax], up[:, ax], glo[:, ax], ghi[:, ax], h)
            if np.any(zl > zu):
                pass  # H already contradicted by the velocity bounds; the convexity test below shows it
            spread = h * np.maximum(np.abs(glo[:, ax]), np.abs(ghi[:, ax]))
            c_hi = np.maximum(zu[:-1], zu[1:]) + spread + xdv_hi[:, ax]
            c_lo = np.minimum(zl[:-1], zl[1:]) - spread + xdv_lo[:, ax]
            new_hi[:, ax] = np.minimum(vel_hi[:, ax], c_hi)
            new_lo[:, ax] = np.maximum(vel_lo[:, ax], c_lo)
        if np.any(new_lo > new_hi):
            # the velocity bounds alone contradict H on some cell
            gap = new_lo - new_hi
            c, ax = np.unravel_index(int(np.argmax(gap)), gap.shape)
            return {"window": [t_a, t_b], "certified": True, "disturbance": disturbance_model, "widen": widen,
                    "reason": "the velocity bounds under H are empty", "history": history,
                    "empty": {"axis": AXES[ax], "t": float(t[c]), "gap": float(gap[c, ax]),
                              "lower": float(new_lo[c, ax]), "upper": float(new_hi[c, ax]),
                              "cells_empty": int((gap > 0).sum())},
                    "velocity_box_global": list(vbox), "grid_step": h, **_extra(xdd_lo, xdd_hi, glo, ghi, lo, up)}
        vel_lo, vel_hi = new_lo, new_hi
    extra = _extra(xdd_lo, xdd_hi, glo, ghi, lo, up)
    axes = {}
    for ax in (0, 1):
        marg, triple, side = _convexity_test(t, lo[:, ax], up[:, ax], glo[:, ax], ghi[:, ax], h, stride)
        axes[AXES[ax]] = {"margin": marg, "triple": triple, "side": side,
                          "one_sign_share": float(np.mean((glo[:, ax] > 0) | (ghi[:, ax] < 0))),
                          "max_g_lo": float(glo[:, ax].max()), "min_g_hi": float(ghi[:, ax].min()),
                          "tube_width_min": float((up[:, ax] - lo[:, ax]).min()),
                          "velocity_half_width_max": float(0.5 * (vel_hi[:, ax] - vel_lo[:, ax]).max())}
    certified = any(a["margin"] > 0 for a in axes.values())
    return {"window": [t_a, t_b], "certified": certified, "disturbance": disturbance_model, "widen": widen,
            "reason": "convexity test" if certified else None, "axes": axes,
            "history": history, "velocity_box_global": list(vbox), "grid_step": h, **extra}


def _extra(xdd_lo, xdd_hi, glo, ghi, lo, up) -> dict:
    """Scale of the problem on the window: the reference's largest acceleration, the smallest
    half-range of the plant's acceleration bound (what the inputs can change, at most), the narrowest tube."""
    return {"xdd_max": [float(max(np.abs(xdd_lo[:, a]).max(), np.abs(xdd_hi[:, a]).max())) for a in (0, 1)],
            "authority": [float(0.5 * (ghi[:, a] - glo[:, a]).max()) for a in (0, 1)],
            "tube_width_min": float((up - lo).min())}


def _without_disturbance(sc):
    from ..scenario.files import override

    return override(sc, {"disturbance.scale": 0.0})


def largest_certified_violation(sc, t_a: float, t_b: float, tol: float = 1e-3, **kw) -> float:
    """The largest ``widen`` (bisection to ``tol``) for which the window is certified; 0 if only
    the plain tube is, -1 if not even that: every admissible input then violates by more than it."""
    if not window_certificate(sc, t_a, t_b, **kw)["certified"]:
        return -1.0
    lo, hi = 0.0, 0.2
    if window_certificate(sc, t_a, t_b, widen=hi, **kw)["certified"]:
        return hi
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if window_certificate(sc, t_a, t_b, widen=mid, **kw)["certified"]:
            lo = mid
        else:
            hi = mid
    return lo


def window_optimum(sc, t_a: float, t_b: float, step: float = 0.01) -> dict:
    """The numerical counterpart of :func:`window_certificate` (evidence, not proof).

    Minimises the worst signed violation ``s`` of ``-Q_g < omega z < Q_f`` on the grid of
    ``[t_a, t_b]`` over admissible piecewise-constant inputs *and* over the state at ``t_a``
    (positions anywhere in the tube, rates in the invariant box): the smallest violation any
    trajectory that reaches the window inside the tube can achieve (CasADi + IPOPT, RK4).
    A certificate with ``widen = delta`` can be sound only if this optimum is ``> delta``.
    """
    ca = symbolic.casadi()
    n = max(1, int(round((t_b - t_a) / step)))
    t = t_a + step * np.arange(n + 1)
    rk4 = symbolic.rk4(sc.plant.true.vector(), step)
    D = np.column_stack([disturbance_stages(tk, step, sc.disturbance.scale, sc.disturbance.phase) for tk in t[:-1]])
    xd = _reference_arrays(sc, t)
    om, qf, qg = _constraint_arrays(sc, t)
    vbox = invariant_velocity_box(sc)
    opti = ca.Opti()
    X = opti.variable(4, n + 1)
    U = opti.variable(2, n)
    s = opti.variable()
    opti.subject_to(X[:, 1:] == rk4.map(n)(X[:, :n], U, D))
    for i in (0, 1):
        opti.subject_to(opti.bounded(sc.plant.u_min[i], U[i, :], sc.plant.u_max[i]))
        opti.subject_to(opti.bounded(-vbox[i], X[2 + i, 0], vbox[i]))
        th = (X[i, :] - xd[:, i].reshape(1, -1)) * om.reshape(1, -1)
        opti.subject_to(th - qf[:, i].reshape(1, -1) <= s)
        opti.subject_to(-qg[:, i].reshape(1, -1) - th <= s)
    opti.subject_to(s <= 0.5)
    opti.minimize(s)
    opti.set_initial(X, xd[:, :4].T)
    opti.set_initial(s, 0.1)
    opti.solver("ipopt", dict(symbolic.IPOPT_OPTIONS))
    sol, status = symbolic.solve_opti(opti)
    return {"window": [t_a, t_b], "step": step, "violation": float(sol.value(s)), "solver_status": status}


#: Half-width of the window around each transition time (fixed, not searched per case).
HALF_WINDOW = 1.0


def transition_windows(sc) -> list[tuple[str, float, float]]:
    """``(name, t_a, t_b)`` of the windows :func:`transition_certificates` tries: ``[T - 1, T + 1]``
    around each transition ``T`` in {T_x, T_y} (they cross into the rise or the decay of omega),
    and ``[T_y - 2, T_y]``, which lies inside the prescribed period (named ``"before T_y"``); each
    only when it lies inside ``(0, duration)`` and, for the last two, ``T_y > T_x``."""
    c = sc.constraint
    out = []
    for name, T in (("T_x", c.T_x), ("T_y", c.T_y)):
        if HALF_WINDOW < T < sc.duration - HALF_WINDOW and not (name == "T_y" and c.T_y <= c.T_x):
            out.append((name, T - HALF_WINDOW, T + HALF_WINDOW))
    if c.T_y > c.T_x and c.T_y - 2 * HALF_WINDOW >= c.T_x and c.T_y - 2 * HALF_WINDOW > 0 and c.T_y <= sc.duration:
        out.append(("before T_y", c.T_y - 2 * HALF_WINDOW, c.T_y))
    return out


def transition_certificates(sc, tol: float = 1e-3) -> list[dict]:
    """The certificate on each window of :func:`transition_windows`, with the largest violation it
    certifies and the window's optimum (:func:`window_optimum`) beside it; for the scenario's true
    plant, as the reachability certificate. Each entry says whether its window lies inside the
    prescribed period (``inside_period``): only such a window speaks about ``[T_x, T_y]`` alone."""
    c = sc.constraint
    out = []
    for name, t_a, t_b in transition_windows(sc):
        r = window_certificate(sc, t_a, t_b)
        proved = largest_certified_violation(sc, t_a, t_b, tol=tol) if r["certified"] else None
        out.append({"transition": name, "window": [t_a, t_b], "certified": r["certified"],
                    "inside_period": bool(c.T_x <= t_a and t_b <= c.T_y),
                    "proved_violation": proved, "reason": r.get("reason"),
                    "axes": r.get("axes"), "empty": r.get("empty"), "grid_step": r.get("grid_step"),
                    "velocity_box_global": r["velocity_box_global"], "xdd_max": r["xdd_max"],
                    "authority": r["authority"], "tube_width_min": r["tube_width_min"],
                    "window_optimum": window_optimum(sc, t_a, t_b)})
    return out
