"""Named layouts of every array the loop, the laws, the stepper and the environment share.

The compiled kernels meet in flat float64 vectors (numba passes arrays, not records); this
module is the one place that says which slot holds what. Each layout is a family of int
constants (numba folds a module-level int into the compiled code, so a name costs nothing
against a literal) and, for the Python side, named slices of the consecutive pairs. No other
module indexes these arrays with a literal (``tests/test_layout.py`` scans ``src/`` for it).

numba's on-disk cache keys a kernel on its own file only: after changing a slot here, clear
``NUMBA_CACHE_DIR`` (or touch the kernels' files), or cached kernels keep the old numbers.

It sits in the bottom layer (beside :mod:`heli2dof.codes`, whose axis order and network input
size it uses), so the model, the components, the
controllers and the loop all read their slots from it; the modules that used to define a
family re-export its names.

Families (array, what fills it, who reads it):

* ``XP_*`` the plant component's state ``xp`` (plant (3)-(4) and the actuator lag);
* ``MEAS_*`` one sensor sample ``meas`` (:mod:`heli2dof.components.sensor`);
* ``C_*`` the controller's context ``ctx`` (:mod:`heli2dof.controllers.base`);
* ``S_*`` the law's outputs ``sig``; ``H_*`` the held command ``hold`` of the sampled loop;
* ``ENV_*`` the environment vector ``env``; ``ACC_*`` the accumulator ``acc``;
* ``O_*`` the loop's part of a recorded row (:data:`LOOP_SIGNALS`);
* ``W_*`` the sampled loop's workspace ``ws``; ``M_*`` the tuple ``model`` of a run's fixed vectors;
* ``TPP`` ... ``LDD`` the plant parameter vector, ``REF_*`` the reference's, ``CON_*`` the
  constraint's (time shift (16) and bounds), ``A_*`` the actuator's, ``SP_*`` / ``SS_*`` the
  sensor's parameters and state;
* ``P_*`` / ``XC_*`` / ``G_*`` the paper's law (backstepping): parameters, state, signals;
  ``NET_*`` its network input X (NOTES 1.8); ``LP_*``, ``PID_*``, ``LQR_*``, ``SMC_*`` the
  linear and sliding-mode laws' parameters, ``XI_*`` their integrators;
* ``OBS_*`` the gymnasium observation, ``CV_*`` its ``constraint_values``.
"""

from __future__ import annotations

from .codes import AXES, INPUT_DIM

#: The two axes (:data:`heli2dof.codes.AXES`), in the order of every per-axis pair below.
N_AXES = len(AXES)

# ---------------------------------------------------------------- plant state xp
#: ``xp``: x1 = [Theta, Psi] (3), x2 = [Theta', Psi'] (4), then the actuator lag states v.
XP_THETA, XP_PSI, XP_THETA_DOT, XP_PSI_DOT, XP_V1, XP_V2 = range(6)
N_PLANT_STATE = 6
XP_X1 = slice(XP_THETA, XP_PSI + 1)
XP_X2 = slice(XP_THETA_DOT, XP_PSI_DOT + 1)
XP_LAG = slice(XP_V1, XP_V2 + 1)

# ---------------------------------------------------------------- one sensor sample
#: ``meas``: measured angles then velocity estimates, ``[y1, y2, y1_dot, y2_dot]``.
MEAS_Y1, MEAS_Y2, MEAS_Y1_DOT, MEAS_Y2_DOT = range(4)
N_MEAS = 4

# ---------------------------------------------------------------- controller context ctx
(C_T, C_THETA, C_PSI, C_THETA_DOT, C_PSI_DOT,
 C_XD1, C_XD2, C_XD_DOT1, C_XD_DOT2, C_XD_DDOT1, C_XD_DDOT2,
 C_OMEGA, C_OMEGA_DOT, C_QF1, C_QF1_DOT, C_QF2, C_QF2_DOT, C_QG1, C_QG1_DOT, C_QG2, C_QG2_DOT,
 C_UMIN1, C_UMIN2, C_UMAX1, C_UMAX2, C_RECORD) = range(26)
N_CTX = 26
#: The measured state in ``ctx``, in the order of ``meas``: ``ctx[CTX_MEAS] = meas``.
CTX_MEAS = slice(C_THETA, C_PSI_DOT + 1)
CTX_Y = slice(C_THETA, C_PSI + 1)
CTX_Y_DOT = slice(C_THETA_DOT, C_PSI_DOT + 1)
CTX_XD = slice(C_XD1, C_XD2 + 1)
CTX_XD_DOT = slice(C_XD_DOT1, C_XD_DOT2 + 1)
CTX_XD_DDOT = slice(C_XD_DDOT1, C_XD_DDOT2 + 1)
CTX_QF = slice(C_QF1, C_QF2 + 1, C_QF2 - C_QF1)  # Q_f1, Q_f2 (their rates lie between)
CTX_QG = slice(C_QG1, C_QG2 + 1, C_QG2 - C_QG1)
CTX_UMIN = slice(C_UMIN1, C_UMIN2 + 1)
CTX_UMAX = slice(C_UMAX1, C_UMAX2 + 1)

# ---------------------------------------------------------------- law outputs sig
#: ``sig``: the commanded voltages, the amount a barrier's domain was left, then the law's own
#: recorded signals from ``S_OWN`` (named by its spec).
S_U1, S_U2, S_AMOUNT = 0, 1, 2
S_OWN = 3

# ---------------------------------------------------------------- held command hold
#: ``hold`` (sampled loop, between periods): ``[u1, u2]``, the law's ``n_sig`` own signals from
#: ``H_OWN``, then the measurement the command came from (``N_MEAS`` entries, ``meas`` order)
#: at ``H_OWN + n_sig``; ``N_HOLD_FIXED + n_sig`` entries in all.
H_U1, H_U2 = 0, 1
H_OWN = 2
N_HOLD_FIXED = H_OWN + N_MEAS

# ---------------------------------------------------------------- environment env
#: ``env``: actuator limits, disturbance scale and phase, the true plant's thrust map (mode
#: code, gain k_q, dead zone per axis; :mod:`heli2dof.model.thrust`), the rig's angle ranges.
(ENV_UMIN1, ENV_UMIN2, ENV_UMAX1, ENV_UMAX2, ENV_DIST_SCALE, ENV_DIST_PHASE,
 ENV_THRUST, ENV_THRUST_GAIN, ENV_DZ1, ENV_DZ2,
 ENV_PITCH_MIN, ENV_PITCH_MAX, ENV_YAW_MIN, ENV_YAW_MAX) = range(14)
N_ENV_PARAMS = 14

# ---------------------------------------------------------------- accumulator acc
#: ``acc``, per axis: the worst amount by which omega z1 left (-Q_g, Q_f) over the run, the
#: worst -margin over [T_x, T_y) (:data:`ACC_WINDOW_NONE` if no step there), and the first
#: time in [T_x, T_y) with margin <= 0 (-1 if none).
ACC_TUBE1, ACC_TUBE2, ACC_WINDOW1, ACC_WINDOW2, ACC_FIRST1, ACC_FIRST2 = range(6)
ACC_TUBE, ACC_WINDOW, ACC_FIRST = ACC_TUBE1, ACC_WINDOW1, ACC_FIRST1
N_ACC = 6
ACC_TUBES = slice(ACC_TUBE1, ACC_TUBE2 + 1)
ACC_WINDOWS = slice(ACC_WINDOW1, ACC_WINDOW2 + 1)
ACC_FIRSTS = slice(ACC_FIRST1, ACC_FIRST2 + 1)
#: The value of an ``ACC_WINDOW*`` slot before any step fell in [T_x, T_y).
ACC_WINDOW_NONE = -1e300

# ---------------------------------------------------------------- recorded row
#: Names of the loop's recorded signals, in the order of the ``O_*`` indices; the law's own
#: signals follow at ``N_LOOP``.
LOOP_SIGNALS = (
    "theta", "psi", "theta_dot", "psi_dot",
    "theta_d", "psi_d", "theta_d_dot", "psi_d_dot", "theta_d_ddot", "psi_d_ddot",
    "e11", "e12", "omega", "omega_dot", "Qf1", "Qf2", "Qg1", "Qg2",
    "u1", "u2", "su1", "su2", "v1", "v2", "d1", "d2", "margin1", "margin2",
    "y1", "y2", "y1_dot", "y2_dot",
)
(O_THETA, O_PSI, O_THETA_DOT, O_PSI_DOT,
 O_THETA_D, O_PSI_D, O_THETA_D_DOT, O_PSI_D_DOT, O_THETA_D_DDOT, O_PSI_D_DDOT,
 O_E11, O_E12, O_OMEGA, O_OMEGA_DOT, O_QF1, O_QF2, O_QG1, O_QG2,
 O_U1, O_U2, O_SU1, O_SU2, O_V1, O_V2, O_D1, O_D2, O_MARGIN1, O_MARGIN2,
 O_Y1, O_Y2, O_Y1_DOT, O_Y2_DOT) = range(len(LOOP_SIGNALS))
N_LOOP = len(LOOP_SIGNALS)

# ---------------------------------------------------------------- sampled loop workspace ws
#: ``ws`` of the sampled loop: the row (its width ``nr`` first), then, at ``nr +`` these offsets,
#: the observation's scratch context, the plant's rate, its four RK4 stages and stage state, the
#: measurement; then the controller's state rate at ``nr + W_FIXED``.
W_ROW = 0
W_CTX = 0
W_DXP = W_CTX + N_CTX
W_K1 = W_DXP + N_PLANT_STATE
W_K2 = W_K1 + N_PLANT_STATE
W_K3 = W_K2 + N_PLANT_STATE
W_K4 = W_K3 + N_PLANT_STATE
W_XT = W_K4 + N_PLANT_STATE
W_MEAS = W_XT + N_PLANT_STATE
W_FIXED = W_MEAS + N_MEAS

# ---------------------------------------------------------------- the run's model tuple
#: The loop's entry points take a run's fixed arrays as one tuple ``model``: the true plant's
#: parameters, ``env``, the actuator's, the reference's and the constraint's vectors.
M_PLANT, M_ENV, M_AP, M_REF, M_CON = range(5)
N_MODEL = 5

# ---------------------------------------------------------------- plant parameters
#: The plant parameter vector (:meth:`heli2dof.model.plant.PlantParameters.vector`).
TPP, TYY, LA, MV, GV, DPP, DYY, LFF, LFD, LDF, LDD = range(11)
N_PLANT_PARAMS = 11

# ---------------------------------------------------------------- reference parameters
REF_TX, REF_TY, REF_STEEPNESS, REF_AMPLITUDE, REF_OFFSET = range(5)
N_REF_PARAMS = 5

# ---------------------------------------------------------------- constraint parameters con
#: ``con``: the time shift (16) (T_x, T_y, mu_1, mu_2, order m), then Q_f = a + b sin, Q_g
#: likewise per axis, and their frequency.
CON_TX, CON_TY, CON_MU1, CON_MU2, CON_ORDER = range(5)
CON_QF_A1, CON_QF_A2, CON_QF_B1, CON_QF_B2 = range(5, 9)
CON_QG_A1, CON_QG_A2, CON_QG_B1, CON_QG_B2 = range(9, 13)
CON_FREQ = 13
N_CON_PARAMS = 14

# ---------------------------------------------------------------- actuator parameters ap
A_T1, A_T2, A_DAC1, A_DAC2 = range(4)
N_AP = 4

# ---------------------------------------------------------------- sensor parameters sp, state ss
(SP_Q1, SP_Q2, SP_STD1, SP_STD2, SP_FILTER, SP_A11, SP_A12, SP_A21, SP_A22, SP_B1, SP_B2, SP_DELAY) = range(12)
N_SP = 12
SP_QS = slice(SP_Q1, SP_Q2 + 1)
SP_STDS = slice(SP_STD1, SP_STD2 + 1)
SP_A = slice(SP_A11, SP_A22 + 1)
SP_B = slice(SP_B1, SP_B2 + 1)
#: ``ss``: the velocity filter's state ``[f0, f1]`` of each axis, the delay ring's index, then the
#: ring of samples (``N_MEAS`` each, ``meas`` order).
SS_F1, SS_F1_RATE, SS_F2, SS_F2_RATE, SS_INDEX = range(5)
SS_F = SS_F1
SS_RING = 5
SS_FILTERS = slice(SS_F1, SS_F2_RATE + 1)
SS_RINGS = slice(SS_RING, None)

# ---------------------------------------------------------------- the paper's law (backstepping)
(P_K1_1, P_K1_2, P_K2_1, P_K2_2, P_TAU, P_MD1, P_MD2, P_GAIN_W, P_SIGMA_W, P_VARIANCE, P_DO_INPUT,
 P_BASIS, P_BARRIER, P_USE_OBSERVER, P_USE_NETWORK, P_ATV_BETA, P_ATV_P, P_ATV_WIDE,
 P_NODES, P_V0, P_DV, P_RATIO) = range(22)
#: The nominal plant vector (``N_PLANT_PARAMS`` entries), then the centres, (nodes, NET_DIM) row-major.
P_PLANT = 22
P_CENTRES = P_PLANT + N_PLANT_PARAMS
#: ``xc``: varrho of the observer (26), alpha_M of the DSC filter (40), then W_hat (46) from
#: ``XC_W``, row-major (nodes, 2).
XC_VARRHO1, XC_VARRHO2, XC_ALPHA_M1, XC_ALPHA_M2 = range(4)
XC_VARRHO, XC_ALPHA_M = XC_VARRHO1, XC_ALPHA_M1
XC_W = 4
XC_VARRHOS = slice(XC_VARRHO1, XC_VARRHO2 + 1)
XC_ALPHA_MS = slice(XC_ALPHA_M1, XC_ALPHA_M2 + 1)
XC_WS = slice(XC_W, None)
#: Names of the law's own signals, ``sig[S_OWN:]``, in the order of the ``G_*`` indices.
BACKSTEPPING_SIGNALS = ("xi1", "xi2", "Dhat1", "Dhat2", "W_norm", "alpha1", "alpha2", "e21", "e22")
(G_XI1, G_XI2, G_DHAT1, G_DHAT2, G_WNORM, G_ALPHA1, G_ALPHA2, G_E21, G_E22) = range(
    S_OWN, S_OWN + len(BACKSTEPPING_SIGNALS))
#: The network input X = [x1, x2, x_d, x_d'] (NOTES 1.8), from ``BW_X`` of the law's ``work``.
(NET_THETA, NET_PSI, NET_THETA_DOT, NET_PSI_DOT, NET_XD1, NET_XD2, NET_XD_DOT1, NET_XD_DOT2) = range(8)
NET_DIM = INPUT_DIM
assert NET_DIM == NET_XD_DOT2 + 1
#: The law's ``work``: what one part of the law hands the next (plant terms B, N of (6)-(7) at
#: the measured state, the cross terms and filter rates, the network output W^T H), the
#: scratch of the batched network (``BW_G1`` .. ``BW_DIRECT``: e2_i / M_Di of (46), the basis's
#: recurrence and sums), then X (``BW_X``, ``NET_DIM``
#: entries) and H(X) (``BW_H``, ``nodes`` entries).
(BW_B1, BW_B2, BW_N11, BW_N12, BW_N21, BW_N22, BW_C1, BW_C2, BW_DAM1, BW_DAM2, BW_WH1, BW_WH2,
 BW_G1, BW_G2, BW_HQ, BW_RQ, BW_DMIN, BW_SUM, BW_DIRECT) = range(19)
BW_X = 19
BW_H = BW_X + NET_DIM
#: The column of W_hat (``xc[XC_W + N_AXES q + W_PITCH / W_YAW]``) that drives each axis.
W_PITCH, W_YAW = range(N_AXES)
#: The column of a batched ``(fields, runs)`` array a batched kernel reads a structure option from
#: (``P_BASIS``, ``C_RECORD``, ...): every run of a batch has the same.
LANE_STRUCTURE = 0

# ---------------------------------------------------------------- linear and sliding-mode laws
#: ``p`` of PID, LQR and SMC: ``LP_GAINS`` gain slots, then the nominal plant vector.
LP_GAINS = 12
LP_PLANT = LP_GAINS
PID_KP1, PID_KP2, PID_KI1, PID_KI2, PID_KD1, PID_KD2 = range(6)
N_PID_GAINS = 6
SMC_LAM1, SMC_LAM2, SMC_K1, SMC_K2, SMC_ETA1, SMC_ETA2, SMC_PHI1, SMC_PHI2 = range(8)
N_SMC_GAINS = 8
#: The sliding-mode law's own signals (the sliding variables), from ``S_OWN``.
SMC_SIGNALS = ("s1", "s2")
SMC_S1, SMC_S2 = range(2)
#: LQR's K (2 x 6) row-major: row ``LQR_ROW1`` / ``LQR_ROW2`` (u1, u2), column the state
#: ``[z1_1, z1_2, dz1, dz2, int z1_1, int z1_2]``.
LQR_ROW1, LQR_ROW2 = 0, 6
LQR_Z1, LQR_Z2, LQR_DZ1, LQR_DZ2, LQR_I1, LQR_I2 = range(6)
N_LQR_GAINS = 12
#: ``xc`` of PID and LQR: the integral of z1 per axis.
XI_1, XI_2 = range(2)
N_XI = 2

# ---------------------------------------------------------------- gymnasium environment
#: The observation (float32): measured angles and velocities, reference and its rate, and the
#: measured tracking error ``y - x_d``, each ``[pitch, yaw]``.
OBS_NAMES = ("y1", "y2", "y1_dot", "y2_dot", "xd1", "xd2", "xd_dot1", "xd_dot2", "e1", "e2")
(OBS_Y1, OBS_Y2, OBS_Y1_DOT, OBS_Y2_DOT, OBS_XD1, OBS_XD2, OBS_XD_DOT1, OBS_XD_DOT2,
 OBS_E1, OBS_E2) = range(len(OBS_NAMES))
N_OBS = len(OBS_NAMES)
#: ``info["constraint_values"]``: ``omega e - Q_f`` and ``-Q_g - omega e`` of pitch, then of yaw.
CV_NAMES = ("upper1", "lower1", "upper2", "lower2")
CV_UPPER1, CV_LOWER1, CV_UPPER2, CV_LOWER2 = range(len(CV_NAMES))
N_CV = len(CV_NAMES)


def _check() -> None:
    """The layouts that are copied as blocks must stay consecutive and in the same order."""
    assert (C_PSI, C_THETA_DOT, C_PSI_DOT) == (C_THETA + 1, C_THETA + 2, C_THETA + 3)
    assert (MEAS_Y2, MEAS_Y1_DOT, MEAS_Y2_DOT) == (MEAS_Y1 + 1, MEAS_Y1 + 2, MEAS_Y1 + 3)
    assert CTX_MEAS.stop - CTX_MEAS.start == N_MEAS
    assert SS_RING == SS_INDEX + 1 and W_FIXED == N_CTX + 6 * N_PLANT_STATE + N_MEAS
    assert N_PID_GAINS <= LP_GAINS and N_SMC_GAINS <= LP_GAINS and N_LQR_GAINS == LP_GAINS


_check()
