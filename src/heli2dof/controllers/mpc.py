"""A preview controller: nonlinear model-predictive control with a soft output constraint.

``controller.law = "mpc"`` with its ``[mpc]`` table. At ``mpc.rate`` Hz (a divisor of the
loop's rate; the command is held in between, zero-order hold) it solves, with CasADi and
IPOPT, the multiple-shooting problem over ``N = horizon / step`` nodes::

    min  sum_j  w_error |x1_j - x_d(t_j)|^2 + w_rate |x2_j - x_d'(t_j)|^2 + w_input |u_j / u_max|^2
         + w_slack sum_j (s_j1 + s_j2) + w_slack_max s_max
    s.t. x_(j+1) = RK4_step(x_j, u_j, D_hat)        nominal plant_terms (6)-(7), like every controller,
                                                     with N u scaled by 1 - gain_margin
         x_0 = measurement
         -Q_g(t_j) - s_ji <= omega(t_j) (x1_ji - x_d,i(t_j)) <= Q_f(t_j) + s_ji,   0 <= s_ji <= s_max
         u_min <= u_j <= u_max                       the saturation, as a hard constraint

The soft constraint carries both an L1 penalty (every node) and an L-infinity one
(``s_max``): the sum of per-node slacks alone is not the minimax problem the optimal-control
bound of :mod:`heli2dof.analysis.feasibility` solves. The model error is handled by the
paper's disturbance observer (25)-(26) run at the loop rate on the applied input (without
the network term) with the prediction model's input gain ``(1 - gain_margin) N``: its
estimate ``D_hat`` of the lumped disturbance is held constant over the horizon (offset-free
MPC, whose disturbance must be estimated against the model it is added to: an observer on
the full nominal gain measures the gain error that the plan's scaled gain has already
taken off, and the plan counted it twice; until that was corrected the observer used
``N``). The reference and the constraint are known in advance (the
preview). ``gain_margin`` is robust tightening against the error in the input gain, which
an additive estimate cannot remove and which matters most under saturation: the plan
assumes the rotors deliver that fraction less torque than the nominal model says, so that
the maneuvers it plans stay within what the true plant can do. Each solve is warm-started from the previous solution shifted by one MPC period;
when IPOPT does not converge the previous solution shifted is applied instead, and the
fallbacks are counted (``fallbacks``). Solve times are kept (``solve_times``: the whole
solve, the preview parameters included; ``solver_times``: IPOPT's own wall time, without
``model_times``, CasADi's evaluations of the NLP's functions and derivatives) for the metrics
``controller_time_*`` and ``controller_solver_time_*``.

``mpc.method = "rti"`` selects the real-time iteration of the same problem instead
(:mod:`heli2dof.controllers.mpc_rti`): one Gauss-Newton step per sample on a condensed QP.
"""

from __future__ import annotations

import time

import numpy as np

from ..layout import CON_MU1, CON_MU2, CON_ORDER, CON_TX, CON_TY
from ..model import symbolic
from ..model.plant import plant_terms


def nominal_rk4(p_nom: np.ndarray, input_gain: float, h: float):
    """The prediction model of both MPCs as a CasADi Function ``rk4(x, u, d) -> x+``.

    One classical RK4 step of length ``h`` of the nominal dynamics (6)-(7) (``plant_terms``,
    the same nominal model every controller uses) with the input gain matrix ``N`` scaled by
    ``input_gain`` (``1 - gain_margin``: the plan's pessimistic input authority, robust
    tightening) and the disturbance estimate ``d`` added to the accelerations.

    Parameters
    ----------
    p_nom : numpy.ndarray
        The nominal plant parameters (``scenario.plant.nominal.vector()``).
    input_gain : float
        Factor on ``N u``.
    h : float
        Step, s.

    Returns
    -------
    casadi.Function
        SX function of ``x`` (4: Theta, Psi, Theta', Psi'), ``u`` (2, V) and ``d`` (2, rad/s^2).
    """
    return symbolic.rk4(p_nom, h, input_gain=input_gain, staged=False)


class PreviewMPC:
    """What both MPCs share: the sampling, the observer, the preview parameters, the timing.

    Subclasses build their solver in ``_build()`` and implement ``_solve(obs)``, which sets
    ``self.u`` (the command held until the next solve), appends the time of the whole solve
    to ``solve_times``, the solver's own share of it to ``solver_times`` and the prediction
    model's evaluation (CasADi: the functions and derivatives) to ``model_times`` (s; the rest
    is Python), and counts ``fallbacks``.
    """

    def __init__(self, scenario):
        self.scenario = sc = scenario
        m = sc.mpc
        self.cfg = m
        self.every = int(round(sc.loop.rate / m.rate))
        self.n = int(round(m.horizon / m.step))
        self.h_loop = sc.substeps * sc.dt
        self.lo, self.hi = np.array(sc.plant.u_min, dtype=float), np.array(sc.plant.u_max, dtype=float)
        self.p_nom = sc.plant.nominal.vector()
        self.md = np.array(sc.observer.M_D, dtype=float)
        self.input_gain = 1.0 - m.gain_margin  # the prediction model's; the observer uses the same
        umax = np.maximum(np.abs(self.lo), np.abs(self.hi))
        self.umax = np.where(np.isfinite(umax), umax, 24.0)  # the input weight's scale
        # an unbounded input is boxed far outside any sensible command (solvers want finite bounds)
        self.lo_u = np.where(np.isfinite(self.lo), self.lo, -1e6)
        self.hi_u = np.where(np.isfinite(self.hi), self.hi, 1e6)
        self.solve_times: list[float] = []
        self.solver_times: list[float] = []
        self.model_times: list[float] = []
        self.fallbacks = 0
        self.calls = 0
        self._build()

    def _build(self) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def _solve(self, obs) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    @property
    def shift(self) -> int:
        """Whole prediction steps one MPC period moves the horizon on by (0 above 1 / step Hz)."""
        return max(0, int(round((self.every * self.h_loop) / self.cfg.step)))

    # ------------------------------------------------------------------ pieces
    def _parameters(self, obs) -> np.ndarray:
        from ..model.reference import reference
        from ..model.time_shift import constraint_bounds, time_shift

        sc = self.scenario
        ref, con = sc.reference.vector(), sc.constraint.vector()
        P = np.empty(6 + 9 * self.n)
        P[0:2] = obs.y
        P[2:4] = obs.y_dot
        P[4:6] = self.dhat
        for j in range(self.n):
            t = obs.t + (j + 1) * self.cfg.step
            r = reference(t, ref)
            om, _ = time_shift(t, con[CON_TX], con[CON_TY], con[CON_MU1], con[CON_MU2], con[CON_ORDER])
            b = constraint_bounds(t, con)
            P[6 + 9 * j:6 + 9 * (j + 1)] = [r[0], r[1], r[2], r[3], om, b[0], b[2], b[4], b[6]]
        return P

    def _observer(self, obs) -> None:
        """(26) on the applied input S(u) of this period with the prediction model's input gain,
        without the network term: one Euler step."""
        b1, b2, n11, n12, n21, n22 = plant_terms(self.p_nom, obs.y[0], obs.y[1], obs.y_dot[0], obs.y_dot[1])
        su = self.input_gain * np.clip(self.u, self.lo, self.hi)
        drift = np.array([b1 + n11 * su[0] + n12 * su[1], b2 + n21 * su[0] + n22 * su[1]])
        self.rho = self.rho + self.h_loop * (-self.md * (drift + self.dhat))

    # ------------------------------------------------------------------ controller interface
    def reset(self, obs) -> None:
        """Start at t = 0: the observer state ``rho = -M_D y_dot`` (so ``D_hat(0) = 0``), the
        estimate, the held command, the sample counter and the slack zeroed, then the solver's own
        reset (its warm start)."""
        self.rho = -self.md * obs.y_dot  # D_hat(0) = 0 (NOTES 1.4)
        self.dhat = np.zeros(2)
        self.u = np.zeros(2)
        self.k = 0
        self.slack = 0.0
        self._reset()

    def _reset(self) -> None:
        """The solver's own state at t = 0 (its warm start)."""

    def signals(self) -> dict[str, float]:
        """``Dhat1``, ``Dhat2`` (the disturbance estimate), ``mpc_slack`` (the largest softening of
        either axis's constraint in the last solve that set it: IPOPT's ``s_max``, the real-time
        iteration's larger per-axis slack) and ``mpc_fallbacks`` (the failed solves so far)."""
        return {"Dhat1": float(self.dhat[0]), "Dhat2": float(self.dhat[1]), "mpc_slack": self.slack,
                "mpc_fallbacks": float(self.fallbacks)}

    def step(self, obs):
        """One control period: ``D_hat`` from the observer (25); every ``every``-th period a new solve
        (``_solve``), else the command held; then one Euler step of the observer (26) on the applied
        input. Returns the held command ``(u1, u2)``, V."""
        self.dhat = self.rho + self.md * obs.y_dot  # (25)
        if self.k % self.every == 0:
            self._solve(obs)
        self._observer(obs)
        self.k += 1
        return float(self.u[0]), float(self.u[1])


class MPCController(PreviewMPC):
    """The IPOPT MPC (``mpc.method = "ipopt"``) as a Python controller of the sampled loop
    (:mod:`heli2dof.controllers.user`)."""

    def _build(self) -> None:
        import casadi as ca

        m, n = self.cfg, self.n
        step = nominal_rk4(self.p_nom, 1.0 - m.gain_margin, m.step)

        X = ca.SX.sym("X", 4, n + 1)
        U = ca.SX.sym("U", 2, n)
        S = ca.SX.sym("S", 2, n)
        smax = ca.SX.sym("smax")
        # parameters: x0 (4), D_hat (2), per node j = 1..n: xd (2), xd' (2), omega, Qf (2), Qg (2)
        P = ca.SX.sym("P", 6 + 9 * n)
        x0, dh = P[0:4], P[4:6]
        umax = self.umax
        cost = 0
        g, self.lbg, self.ubg = [X[:, 0] - x0], [0.0] * 4, [0.0] * 4
        for j in range(n):
            g.append(X[:, j + 1] - step(X[:, j], U[:, j], dh))
            self.lbg += [0.0] * 4
            self.ubg += [0.0] * 4
            q = P[6 + 9 * j:6 + 9 * (j + 1)]
            xd, xdd, om, qf, qg = q[0:2], q[2:4], q[4], q[5:7], q[7:9]
            e = X[0:2, j + 1] - xd
            cost += m.w_error * ca.sumsqr(e) + m.w_rate * ca.sumsqr(X[2:4, j + 1] - xdd)
            cost += m.w_input * ca.sumsqr(U[:, j] / umax)
            cost += m.w_slack * (S[0, j] + S[1, j])
            for i in range(2):
                th = om * e[i]
                g += [th - qf[i] - S[i, j], -qg[i] - th - S[i, j], S[i, j] - smax]
                self.lbg += [-ca.inf, -ca.inf, -ca.inf]
                self.ubg += [0.0, 0.0, 0.0]
        cost += m.w_slack_max * smax
        w = ca.vertcat(ca.vec(X), ca.vec(U), ca.vec(S), smax)
        self.nx, self.nu, self.ns = 4 * (n + 1), 2 * n, 2 * n
        opts = {"expand": True, "print_time": 0, "record_time": True, "ipopt.print_level": 0, "ipopt.sb": "yes",
                "ipopt.max_iter": m.max_iter, "ipopt.tol": m.tol, "ipopt.acceptable_tol": 1e3 * m.tol,
                "ipopt.warm_start_init_point": "yes", "ipopt.mu_init": 1e-3}
        self.solver = ca.nlpsol("mpc", "ipopt", {"x": w, "p": P, "f": cost, "g": ca.vertcat(*g)}, opts)
        lbx = np.full(w.shape[0], -np.inf)
        ubx = np.full(w.shape[0], np.inf)
        lbx[self.nx:self.nx + self.nu] = np.tile(self.lo_u, n)
        ubx[self.nx:self.nx + self.nu] = np.tile(self.hi_u, n)
        lbx[self.nx + self.nu:] = 0.0
        self.lbx, self.ubx = lbx, ubx

    def _reset(self) -> None:
        self.w0 = None
        self.lam_g = None

    def _solve(self, obs) -> None:
        t0 = time.perf_counter()
        self._solve_ipopt(obs)
        self.solve_times.append(time.perf_counter() - t0)

    def _solve_ipopt(self, obs) -> None:
        n, nx, nu = self.n, self.nx, self.nu
        P = self._parameters(obs)
        if self.w0 is None:
            x0 = np.concatenate([obs.y, obs.y_dot])
            w0 = np.concatenate([np.tile(x0, n + 1), np.zeros(nu + self.ns + 1)])
        else:
            w0 = self._shifted(self.w0)
        args = {"x0": w0, "p": P, "lbx": self.lbx, "ubx": self.ubx, "lbg": self.lbg, "ubg": self.ubg}
        if self.lam_g is not None:
            args["lam_g0"] = self.lam_g
        sol = self.solver(**args)
        stats = self.solver.stats()
        model = sum(v for k, v in stats.items() if k.startswith("t_wall_nlp_"))  # CasADi's evaluations
        self.model_times.append(float(model))
        self.solver_times.append(float(stats.get("t_wall_total", 0.0)) - model)
        self.calls += 1
        status = stats["return_status"]
        w = np.asarray(sol["x"]).ravel()
        if status in ("Solve_Succeeded", "Solved_To_Acceptable_Level") and np.all(np.isfinite(w)):
            self.w0 = w
            self.lam_g = np.asarray(sol["lam_g"]).ravel()
            self.u = w[nx:nx + 2].copy()
            self.slack = float(w[-1])
        else:
            self.fallbacks += 1
            if self.w0 is not None:
                self.w0 = self._shifted(self.w0)
                self.u = self.w0[nx:nx + 2].copy()

    def _shifted(self, w: np.ndarray) -> np.ndarray:
        """The previous solution moved on by one MPC period (whole prediction steps, last repeated)."""
        n, nx, nu = self.n, self.nx, self.nu
        shift = self.shift
        X = w[:nx].reshape(n + 1, 4)
        U = w[nx:nx + nu].reshape(n, 2)
        S = w[nx + nu:nx + nu + self.ns].reshape(n, 2)
        if shift:
            X = np.vstack([X[shift:], np.repeat(X[-1:], shift, axis=0)])
            U = np.vstack([U[shift:], np.repeat(U[-1:], shift, axis=0)])
            S = np.vstack([S[shift:], np.repeat(S[-1:], shift, axis=0)])
        return np.concatenate([X.ravel(), U.ravel(), S.ravel(), w[-1:]])
