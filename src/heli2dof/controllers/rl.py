"""The safe reinforcement-learning baseline ``rl``: a trained policy run by a numpy forward pass.

The policy is trained by ``heli2dof train-rl`` (:mod:`heli2dof.analysis.train_rl`, the optional
``rl`` extra) in the environment ``heli2dof/Heli2DOF-v0``; it ships as a small weights file
(``controllers/data/rl_<scenario>.npz``) whose inference needs numpy only, so that the named
controller ``rl`` (``controller.law = "rl"``) runs in ``run``, ``compare``, the sweeps and the
realism ladder without the training dependency.

Matched information: the policy sees what a Python controller sees, the sensed outputs and the
reference (:func:`observation_vector`: ``y``, ``y_dot``, ``x_d``, ``x_d'`` and ``y - x_d``, the
environment's observation), never the true state, and its action in ``[-1, 1]^2`` maps affinely
onto the scenario's saturation box ``[u_min, u_max]`` (:func:`scale_action`), so it can never
command beyond the input limits. It decides every ``action_period`` seconds (stored in the file)
and holds its command in between, exactly as it was trained.

Forward pass (the deterministic policy, the Gaussian's mean):

    o_n = clip((o - mean) / (sqrt(var) + eps), -clip, clip)      (skrl's RunningStandardScaler)
    h_1 = tanh(W_1 o_n + b_1), ..., h_k = tanh(W_k h_{k-1} + b_k)
    a   = tanh(W_out h_k + b_out)                                (the Gaussian's mean, inside the box)
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from ..errors import ScenarioError
from ..layout import (
    N_OBS, OBS_E1, OBS_E2, OBS_XD1, OBS_XD2, OBS_XD_DOT1, OBS_XD_DOT2, OBS_Y1, OBS_Y1_DOT, OBS_Y2, OBS_Y2_DOT,
)

#: Bounds of the observation entries (``OBS_*`` order of :mod:`heli2dof.layout`): angles,
#: velocities, reference, its rate, error (the environment's observation space,
#: :class:`heli2dof.envs.helicopter.Heli2DOFEnv`).
OBS_LIMITS = np.array([50.0, 50.0, 500.0, 500.0, 50.0, 50.0, 500.0, 500.0, 50.0, 50.0], dtype=np.float32)

#: Where the shipped policies live (package data).
DATA_DIR = Path(__file__).resolve().parent / "data"

#: The arrays every weights file must hold besides its layers ``W<i>``, ``b<i>``.
REQUIRED = ("obs_mean", "obs_var", "meta")


def observation_vector(y, y_dot, xd, xd_dot) -> np.ndarray:
    """The 10 observation entries ``[y, y_dot, x_d, x_d', y - x_d]`` (each ``[pitch, yaw]``),
    clipped to :data:`OBS_LIMITS`, as float32: the environment's observation and the policy's input."""
    o = np.zeros(N_OBS)
    o[OBS_Y1], o[OBS_Y2] = y[0], y[1]
    o[OBS_Y1_DOT], o[OBS_Y2_DOT] = y_dot[0], y_dot[1]
    o[OBS_XD1], o[OBS_XD2] = xd[0], xd[1]
    o[OBS_XD_DOT1], o[OBS_XD_DOT2] = xd_dot[0], xd_dot[1]
    o[OBS_E1], o[OBS_E2] = y[0] - xd[0], y[1] - xd[1]
    return np.clip(o, -OBS_LIMITS, OBS_LIMITS).astype(np.float32)


def scale_action(a, lo, hi) -> np.ndarray:
    """The action ``a`` in ``[-1, 1]^2`` as voltages in ``[u_min, u_max]``: ``lo + (a + 1)/2 (hi - lo)``."""
    a = np.clip(np.asarray(a, dtype=np.float64), -1.0, 1.0)
    return np.asarray(lo, dtype=np.float64) + (a + 1.0) * 0.5 * (np.asarray(hi, dtype=np.float64)
                                                                  - np.asarray(lo, dtype=np.float64))


class Policy:
    """A deterministic MLP policy read from a weights file (see the module docstring for the pass).

    Attributes
    ----------
    layers : list of (W, b)
        Hidden layers then the output layer, all tanh, float64.
    obs_mean, obs_var : numpy.ndarray
        The observation standardiser's running mean and variance.
    meta : dict
        What the file records: the training command, seed, budget, wall time, library versions,
        reward and cost definitions, the parity check and the evaluation.
    """

    def __init__(self, layers, obs_mean, obs_var, meta: dict):
        self.layers = layers
        self.obs_mean = obs_mean
        self.obs_var = obs_var
        self.meta = meta
        self.eps = float(meta["obs_epsilon"])
        self.clip = float(meta["obs_clip"])
        self.action_period = float(meta["action_period"])

    def __call__(self, obs) -> np.ndarray:
        """The action in ``[-1, 1]`` for one observation (shape (10,)) or a batch (shape (n, 10))."""
        x = np.asarray(obs, dtype=np.float64)
        x = np.clip((x - self.obs_mean) / (np.sqrt(self.obs_var) + self.eps), -self.clip, self.clip)
        for W, b in self.layers[:-1]:
            x = np.tanh(x @ W + b)
        W, b = self.layers[-1]
        return np.tanh(x @ W + b)


def load_policy(path: str | Path) -> Policy:
    """The :class:`Policy` in ``path``; ScenarioError naming the file, the key and what was expected."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except FileNotFoundError:
        raise ScenarioError(f"{path}: no such RL weights file") from None
    except (OSError, ValueError, EOFError) as exc:
        raise ScenarioError(f"{path}: not a readable .npz weights file ({exc})") from None
    for k in REQUIRED:
        if k not in arrays:
            raise ScenarioError(f"{path}: missing array {k!r}; expected {', '.join(REQUIRED)} and W0, b0, ...")
    try:
        meta = json.loads(str(arrays["meta"]))
    except (ValueError, TypeError):
        raise ScenarioError(f"{path}: key 'meta': expected a JSON object (the training record)") from None
    if not isinstance(meta, dict):
        raise ScenarioError(f"{path}: key 'meta': expected a JSON object (the training record)")
    for k in ("obs_epsilon", "obs_clip", "action_period"):
        v = meta.get(k)
        if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v) or v < 0 \
                or (k == "action_period" and v <= 0):
            raise ScenarioError(f"{path}: meta key {k!r}: expected a finite non-negative number"
                                f"{' above 0' if k == 'action_period' else ''}, got {v!r}")
    n_in = OBS_LIMITS.shape[0]
    layers, i, width = [], 0, n_in
    while f"W{i}" in arrays:
        W, b = arrays[f"W{i}"], arrays.get(f"b{i}")
        if b is None:
            raise ScenarioError(f"{path}: missing array 'b{i}' (the bias of layer W{i})")
        if W.ndim != 2 or W.shape[0] != width or b.shape != (W.shape[1],):
            raise ScenarioError(f"{path}: key 'W{i}'/'b{i}': expected shapes ({width}, n) and (n,), "
                                f"got {W.shape} and {b.shape}")
        layers.append((W.astype(np.float64), b.astype(np.float64)))
        width = W.shape[1]
        i += 1
    if not layers:
        raise ScenarioError(f"{path}: no layer arrays 'W0', 'b0': expected an MLP")
    if width != 2:
        raise ScenarioError(f"{path}: key 'W{i - 1}': the output layer must have 2 outputs (pitch, yaw), got {width}")
    mean, var = arrays["obs_mean"].astype(np.float64), arrays["obs_var"].astype(np.float64)
    for k, v in (("obs_mean", mean), ("obs_var", var)):
        if v.shape != (n_in,):
            raise ScenarioError(f"{path}: key {k!r}: expected shape ({n_in},), got {v.shape}")
    if np.any(var < 0):
        raise ScenarioError(f"{path}: key 'obs_var': expected variances >= 0")
    if not all(np.all(np.isfinite(a)) for a in [mean, var, *(x for L in layers for x in L)]):
        raise ScenarioError(f"{path}: the weights hold NaN or infinite values; expected finite numbers")
    return Policy(layers, mean, var, meta)


def has_policy(scenario) -> bool:
    """Is there a shipped policy for ``scenario`` (:func:`shipped_policy_path`)?"""
    try:
        shipped_policy_path(scenario)
    except ScenarioError:
        return False
    return True


def shipped_policy_path(scenario) -> Path:
    """The shipped weights file for ``scenario``: ``rl_<name>.npz`` for the scenario's name or the
    name it was derived from (``case1_fair_draw3`` uses ``rl_case1_fair.npz``); ScenarioError naming
    the files there are when none fits (the agent is trained per scenario)."""
    name = str(scenario.name)
    files = sorted(DATA_DIR.glob("rl_*.npz"))
    trained = sorted((p.stem[3:] for p in files), key=len, reverse=True)
    for t in trained:
        if name == t or name.startswith(t + "_") or name.startswith(t + "+"):
            return DATA_DIR / f"rl_{t}.npz"
    raise ScenarioError(f"controller 'rl': no trained policy for scenario {name!r}; shipped: "
                        f"{', '.join(trained) or 'none'} (train one with 'heli2dof train-rl {name}')")


class RLController:
    """The trained policy as a Python controller (:mod:`heli2dof.controllers.user`).

    Parameters
    ----------
    scenario : Scenario
        Run in its sampled loop; the policy decides every ``action_period`` s, which must be a
        whole number of control periods.
    weights : str or Path, optional
        A weights file; default the shipped one for the scenario (:func:`shipped_policy_path`).
    """

    def __init__(self, scenario, weights: str | Path | None = None):
        path = Path(weights) if weights is not None else shipped_policy_path(scenario)
        self.policy = load_policy(path)
        self.path = path
        h = scenario.substeps * scenario.dt
        ratio = self.policy.action_period / h
        self.repeat = int(round(ratio))
        if self.repeat < 1 or abs(ratio - self.repeat) > 1e-9 * max(1.0, ratio):
            raise ScenarioError(f"{path}: meta key 'action_period' ({self.policy.action_period:g} s) must be a whole "
                                f"number of the scenario's control periods ({h:g} s, loop.rate)")
        self.k = 0
        self.u = (0.0, 0.0)

    def reset(self, obs) -> None:
        """Restart the decision counter: the first :meth:`step` after it queries the policy."""
        self.k = 0

    def step(self, obs):
        """Every ``repeat``-th control period (one ``action_period``) the policy's action on
        :func:`observation_vector` of ``obs``, scaled to ``[u_min, u_max]`` (:func:`scale_action`);
        the last one held in between. Returns ``(u1, u2)``, V."""
        if self.k % self.repeat == 0:
            a = self.policy(observation_vector(obs.y, obs.y_dot, obs.xd, obs.xd_dot))
            u = scale_action(a, obs.u_min, obs.u_max)
            self.u = (float(u[0]), float(u[1]))
        self.k += 1
        return self.u


def spec():
    """The registry's entry: the trained policy behind ``controller.law = "rl"`` (a Python controller)."""
    from .base import ControllerSpec
    from .linear import pid_law

    return ControllerSpec(name="rl", law=pid_law, signals=(), parameters=lambda sc: np.zeros(1),
                          n_states=lambda sc: 0, initial_state=lambda sc, ctx0, p: np.zeros(0),
                          work_size=lambda sc: 1, barrier=lambda sc: False, python=RLController)
