"""The real-time MPC: one Gauss-Newton SQP step per sample on a condensed QP (``mpc.method = "rti"``).

The same optimal-control problem as the IPOPT MPC (:mod:`heli2dof.controllers.mpc`: the
nominal model (6)-(7) through :func:`~heli2dof.controllers.mpc.nominal_rk4` with the input
authority scaled by ``1 - gain_margin``, the observer's estimate ``D_hat`` held over the
horizon, the cost on the tracking error, the velocity error and the input, the constraint
-Q_g < omega z1 < Q_f soft with an L1 slack per node and an L-infinity slack, the saturation
hard), solved by real-time iteration (Diehl, Bock and Schloeder 2005): at each sample

1. the previous input sequence shifted by one MPC period, ``U_bar``, is simulated from the
   measured state with the nominal model (single shooting), which gives the predicted states
   ``X(U_bar)`` and their sensitivity ``G = dX/dU`` (4N x 2N, lower block-triangular) from one
   CasADi Function (SX, forward-mode Jacobian of the rollout, built once);
2. the Gauss-Newton QP in ``z = (dU, S, s_max)`` (the states condensed out)::

       min  |W^(1/2) (r(U_bar) + J dU)|^2 + w_slack sum S + w_slack_max s_max
       s.t. -Q_g - S <= omega (e + G_e dU) <= Q_f + S,   0 <= S <= s_max,
            u_min <= U_bar + dU <= u_max

   is handed to DAQP (a dual active-set solver for dense QPs), and
3. ``U = U_bar + dU`` (a full step, no line search); ``u_0`` is applied.

The first solve of a run iterates steps 1-3 up to ``max_iter`` times (until the step is
below 1e-6 V), so that the later single steps start from a converged plan. When DAQP does
not return an optimal solution (or a non-finite one), ``U_bar`` is kept and its first input
applied: a fallback, counted. Per solve, ``solve_times`` holds the whole solve,
``solver_times`` the QP solver's own share (the ``daqp.solve`` calls) and ``model_times``
the CasADi rollout with its stage Jacobians and the condensing; the rest is Python (the
preview parameters, the QP's assembly).
"""

from __future__ import annotations

import time

import numpy as np

from .mpc import PreviewMPC, nominal_rk4

#: DAQP's exit flag for an optimal solution (1; 2 is "optimal, soft constraints violated").
_DAQP_OPTIMAL = (1, 2)
#: Step size below which the first solve's SQP iterations stop, V.
FIRST_SOLVE_STEP_TOL = 1e-6


def stage_function(p_nom: np.ndarray, input_gain: float, h: float, n: int):
    """The rollout and its stage Jacobians as one CasADi Function ``(x0, U, d) -> (X, A, B)``.

    Parameters
    ----------
    p_nom, input_gain, h
        As :func:`~heli2dof.controllers.mpc.nominal_rk4`.
    n : int
        Number of prediction nodes N.

    Returns
    -------
    casadi.Function
        ``X`` (4N): the states at nodes 1..N, node after node (Theta, Psi, Theta', Psi');
        ``A`` (4 x 4N), ``B`` (4 x 2N): ``A_j = dF/dx``, ``B_j = dF/du`` of the RK4 step ``F`` at
        ``(x_j, u_j)``, side by side (the Jacobians of one stage are built symbolically once and
        inlined along the rollout: 30 k SX instructions for N = 30, about 0.15 ms per call).
    """
    import casadi as ca

    step = nominal_rk4(p_nom, input_gain, h)
    x, u, d = ca.SX.sym("x", 4), ca.SX.sym("u", 2), ca.SX.sym("d", 2)
    xn = step(x, u, d)
    stage = ca.Function("stage", [x, u, d], [xn, ca.jacobian(xn, x), ca.jacobian(xn, u)])
    x0, U = ca.SX.sym("x0", 4), ca.SX.sym("U", 2 * n)
    xs, As, Bs, xj = [], [], [], x0
    for j in range(n):
        xj_next, A, B = stage(xj, U[2 * j:2 * j + 2], d)
        xs.append(xj_next)
        As.append(A)
        Bs.append(B)
        xj = xj_next
    return ca.Function("stages", [x0, U, d], [ca.vertcat(*xs), ca.horzcat(*As), ca.horzcat(*Bs)],
                       ["x0", "U", "d"], ["X", "A", "B"])


def condense(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """The sensitivity ``G = dX/dU`` (4N x 2N, lower block-triangular) of the rollout from its
    stage Jacobians: ``G_j = A_j G_(j-1) + B_j E_j`` (the states condensed out; ``x_0`` is fixed).

    Parameters
    ----------
    A, B : numpy.ndarray
        (4, 4N) and (4, 2N) from :func:`stage_function`.
    """
    n = B.shape[1] // 2
    G = np.zeros((4 * n, 2 * n))
    for j in range(n):
        if j:
            G[4 * j:4 * j + 4, :2 * j] = A[:, 4 * j:4 * j + 4] @ G[4 * j - 4:4 * j, :2 * j]
        G[4 * j:4 * j + 4, 2 * j:2 * j + 2] = B[:, 2 * j:2 * j + 2]
    return G


class CondensedQP:
    """The Gauss-Newton QP of one real-time iteration, condensed onto ``z = (dU, s)``.

    ``s = (s_1, s_2)`` is the constraint's slack per axis, an L-infinity slack over the horizon
    (the minimax violation the optimal-control bound of :mod:`heli2dof.analysis.feasibility`
    minimises), weighted by ``w_slack_max``; the IPOPT MPC's per-node L1 slacks are left out of
    the QP (60 more variables and rows, which would cost DAQP ten times as long). Built from the
    rollout ``X``, its sensitivity ``G``, the input guess ``U_bar`` and the preview (reference,
    constraint) at the nodes; the arrays are DAQP's (``0.5 z'Hz + f'z``,
    ``blower <= (z; A z) <= bupper``: the first ``nz`` bounds are simple bounds on ``z``).
    """

    def __init__(self, H, f, A, bupper, blower):
        self.H, self.f, self.A, self.bupper, self.blower = H, f, A, bupper, blower

    @classmethod
    def build(cls, cfg, X, G, U_bar, ref, om, qf, qg, umax, lo_u, hi_u) -> "CondensedQP":
        """The QP's arrays.

        Parameters
        ----------
        cfg : heli2dof.scenario.config.MPC
            The weights.
        X, G : numpy.ndarray
            Rollout (4N) and sensitivity (4N x 2N) at ``U_bar``.
        U_bar : numpy.ndarray
            The input guess (2N).
        ref : numpy.ndarray
            (N, 4): x_d and x_d' at the nodes 1..N.
        om, qf, qg : numpy.ndarray
            (N,), (N, 2), (N, 2): omega, Q_f, Q_g at the nodes.
        umax, lo_u, hi_u : numpy.ndarray
            The input scale and the saturation box (2).
        """
        n = U_bar.size // 2
        Xn = X.reshape(n, 4)
        Gn = G.reshape(n, 4, 2 * n)
        e = (Xn[:, 0:2] - ref[:, 0:2]).ravel()  # z1 at the nodes, node after node (2N)
        r = (Xn[:, 2:4] - ref[:, 2:4]).ravel()
        Ge = Gn[:, 0:2, :].reshape(2 * n, 2 * n)
        Gr = Gn[:, 2:4, :].reshape(2 * n, 2 * n)
        wu = cfg.w_input / np.tile(umax, n) ** 2
        nu = 2 * n
        nz = nu + 2
        H = np.zeros((nz, nz))
        H[:nu, :nu] = 2.0 * (cfg.w_error * Ge.T @ Ge + cfg.w_rate * Gr.T @ Gr)
        H[np.arange(nu), np.arange(nu)] += 2.0 * wu
        f = np.empty(nz)
        f[:nu] = 2.0 * (cfg.w_error * Ge.T @ e + cfg.w_rate * Gr.T @ r + wu * U_bar)
        f[nu:] = cfg.w_slack_max
        omr = np.repeat(om, 2)
        axis = np.tile(np.eye(2), (n, 1))  # row (j, i) -> the slack of axis i
        A = np.empty((2 * nu, nz))
        A[:nu, :nu] = omr[:, None] * Ge  # omega (e + Ge dU) - s_i <= Q_f
        A[nu:, :nu] = -A[:nu, :nu]  # -omega (e + Ge dU) - s_i <= Q_g
        A[:nu, nu:] = -axis
        A[nu:, nu:] = -axis
        bu = np.empty(nz + 2 * nu)
        bl = np.full(nz + 2 * nu, -np.inf)
        bu[:nu] = np.tile(hi_u, n) - U_bar
        bl[:nu] = np.tile(lo_u, n) - U_bar
        bu[nu:nz] = np.inf
        bl[nu:nz] = 0.0
        bu[nz:nz + nu] = qf.ravel() - omr * e
        bu[nz + nu:] = qg.ravel() + omr * e
        return cls(H, f, A, bu, bl)

    def solve(self):
        """DAQP on the QP: ``(z, ok)``; ``ok`` when DAQP reports an optimal, finite solution."""
        import daqp

        # eps_prox < 0: DAQP regularises the singular directions itself (the slacks' cost is linear)
        z, _, flag, _ = daqp.solve(self.H, self.f, self.A, self.bupper, self.blower, eps_prox=-1)
        z = np.asarray(z, dtype=float)
        return z, bool(flag in _DAQP_OPTIMAL and np.all(np.isfinite(z)))


class RTIController(PreviewMPC):
    """The real-time-iteration MPC (``mpc.method = "rti"``), a Python controller of the sampled loop."""

    def _build(self) -> None:
        try:
            import daqp  # noqa: F401  (checked here, at the start of a run, not at the first solve)
        except ImportError as exc:  # pragma: no cover - depends on the installation
            from ..errors import ControllerError

            raise ControllerError("mpc.method = \"rti\" needs the QP solver DAQP (a dependency of "
                                  "heli2dof): pip install daqp") from exc
        m = self.cfg
        self.stages = stage_function(self.p_nom, 1.0 - m.gain_margin, m.step, self.n)

    def _reset(self) -> None:
        self.U = None

    def _guess(self) -> np.ndarray:
        """``U_bar``: the previous plan shifted by one MPC period (last input repeated)."""
        if self.U is None:
            return np.zeros(2 * self.n)
        s = self.shift
        if not s:
            return self.U.copy()
        U = self.U.reshape(self.n, 2)
        return np.vstack([U[s:], np.repeat(U[-1:], s, axis=0)]).ravel()

    def qp(self, obs, U_bar: np.ndarray) -> CondensedQP:
        """The condensed QP of a real-time iteration at ``U_bar`` for the observation ``obs``."""
        n = self.n
        P = self._parameters(obs)
        q = P[6:].reshape(n, 9)
        t0 = time.perf_counter()
        X, A, B = self.stages(P[0:4], U_bar, P[4:6])
        G = condense(np.asarray(A), np.asarray(B))
        self._lin = time.perf_counter() - t0
        return CondensedQP.build(self.cfg, np.asarray(X).ravel(), G, U_bar, q[:, 0:4], q[:, 4],
                                 q[:, 5:7], q[:, 7:9], self.umax, self.lo_u, self.hi_u)

    def _solve(self, obs) -> None:
        t0 = time.perf_counter()
        first = self.U is None
        U_bar = self._guess()
        solver = lin = 0.0
        for _ in range(self.cfg.max_iter if first else 1):
            qp = self.qp(obs, U_bar)
            lin += self._lin
            ts = time.perf_counter()
            z, ok = qp.solve()
            solver += time.perf_counter() - ts
            if not ok:
                self.fallbacks += 1
                break
            dU = z[:2 * self.n]
            U_bar = U_bar + dU
            # the largest of the axes' slacks s = (s_1, s_2) behind dU: what the IPOPT MPC reports as
            # s_max, the worst softening of either axis (z[-1] alone was the yaw axis's)
            self.slack = float(np.max(z[2 * self.n:]))
            if np.max(np.abs(dU)) < FIRST_SOLVE_STEP_TOL:
                break
        self.U = U_bar
        self.u = U_bar[0:2].copy()
        self.calls += 1
        self.solve_times.append(time.perf_counter() - t0)
        self.solver_times.append(solver)
        self.model_times.append(lin)
