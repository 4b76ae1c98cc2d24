"""``heli2dof train-rl``: a safe RL agent, PPO-Lagrangian, trained in ``heli2dof/Heli2DOF-v0``.

The library is skrl's JAX PPO (``pip install heli2dof[rl]``: skrl, jax, flax, optax; no torch).
The safe part is the Lagrangian: PPO maximises the shaped reward ``r - lambda c`` and the
multiplier follows dual ascent on the episodes' constraint cost,
``lambda <- min(lambda_max, max(0, lambda + eta (mean J_c - d)))`` once per PPO update, over the episodes that
ended since the previous one (none ended: no change) (the Lagrangian method of
Ray, Achiam, Amodei 2019, "Benchmarking safe exploration", in its reward-shaping form: one
critic for the shaped reward).

Definitions (one agent step is ``action_period`` = :data:`ACTION_PERIOD` s, the action held over
the environment's control periods, as :class:`heli2dof.controllers.rl.RLController` holds it):

* **reward** ``r = -(1/n) sum (e1^2 + e2^2)`` over the step's ``n`` control periods, ``e`` the
  *measured* tracking error ``y - x_d`` (rad): the environment's reward, ``-(e1^2 + e2^2) h``,
  divided by the step's duration ``n h``, so a reward is a mean squared error;
* **cost** ``c`` = the share of the step's control periods at which the true error left the
  constraint ``-Q_g < omega e < Q_f`` (the environment's ``info["cost"]``), in ``[0, 1]``;
  ``J_c`` = the episode's mean ``c`` (the share of its time outside the constraint); the cost
  limit is ``d`` = :data:`COST_LIMIT` = 0 (no violation);
* **a run that stops** (the angle leaves the rig's range, or the plant diverges: the episode
  terminates) is a failure to carry on, as in every report: it is charged as if it stayed at
  its last error and outside the constraint for the rest of the episode, the terminal reward
  ``-(lambda + |e|^2)(1 - gamma^R)/(1 - gamma)`` with ``R`` the steps left, and ``R`` violating
  steps in ``J_c``; otherwise stopping early would be the best way to stop paying the error;
* the environment runs with ``terminate_on_violation=False`` (a violation is a cost, not an end).

Nothing of this is tuned to a table: the hyper-parameters are :data:`PPO_SETTINGS` (skrl's
usual continuous-control values), fixed before the first training run.
"""

from __future__ import annotations

import io
import json
import math
import platform
import sys
import time
from pathlib import Path

import numpy as np

from ..controllers.rl import OBS_LIMITS, RLController, load_policy
from ..errors import ScenarioError

#: Seconds between two decisions of the agent (100 Hz); a whole number of control periods.
ACTION_PERIOD = 0.01
#: The cost limit d of the dual ascent (the share of an episode's time outside the constraint).
COST_LIMIT = 0.0
#: The multiplier's start and its dual-ascent step eta (per PPO update, on J_c in [0, 1]).
LAMBDA_INIT = 1.0
LAMBDA_STEP = 0.5
#: The multiplier's upper bound (OmniSafe's ``lagrangian_upper_bound``): a stopped episode counts its
#: remaining steps as violating, and an unbounded multiplier swamped the reward and diverged.
LAMBDA_MAX = 20.0
#: Hidden layers of the policy and the critic (tanh).
HIDDEN = (64, 64)
#: The policy's initial log standard deviation (on actions in [-1, 1]).
LOG_STD_INIT = -1.0
#: skrl PPO settings.
#: Environments stepped side by side (one process); a PPO batch is ``N_ENVS * rollouts`` agent steps.
N_ENVS = 16
PPO_SETTINGS = {"rollouts": 128, "learning_epochs": 10, "mini_batches": 32, "discount_factor": 0.99,
                "gae_lambda": 0.95, "learning_rate": 3e-4, "grad_norm_clip": 0.5, "ratio_clip": 0.2,
                "value_clip": 0.2, "entropy_loss_scale": 0.0, "value_loss_scale": 1.0,
                "time_limit_bootstrap": True}
#: Fixed inputs of the parity check (numpy forward pass against skrl's policy): this many.
PARITY_INPUTS = 512
#: The parity check's tolerance on the actions.
PARITY_TOL = 1e-6


def extra_missing() -> str | None:
    """None when the ``rl`` extra is importable, else the one-line reason."""
    missing = []
    for mod in ("skrl", "jax", "flax", "optax"):
        try:
            __import__(mod)
        except ImportError:
            missing.append(mod)
    if missing:
        return (f"train-rl needs the optional 'rl' extra (missing: {', '.join(missing)}); "
                "install it with: pip install 'heli2dof[rl]'")
    return None


def _versions() -> dict:
    import importlib.metadata as md

    out = {"python": platform.python_version()}
    for pkg in ("skrl", "jax", "jaxlib", "flax", "optax", "numpy", "gymnasium"):
        try:
            out[pkg] = md.version(pkg)
        except md.PackageNotFoundError:
            out[pkg] = None
    return out


def _models(env_obs_space, env_act_space):
    import flax.linen as nn
    import jax.numpy as jnp
    from skrl.models.jax import DeterministicMixin, GaussianMixin, Model

    class Policy(GaussianMixin, Model):
        def __init__(self, observation_space, action_space, device=None, **kwargs):
            Model.__init__(self, observation_space=observation_space, action_space=action_space, device=device,
                           **kwargs)
            GaussianMixin.__init__(self, clip_actions=True, clip_log_std=True, min_log_std=-5.0, max_log_std=0.5,
                                   reduction="sum")

        @nn.compact
        def __call__(self, inputs, role):
            x = inputs["observations"]
            for i, w in enumerate(HIDDEN):
                x = nn.tanh(nn.Dense(w, name=f"hidden{i}")(x))
            # tanh: the mean stays inside the action box, so a clipped action's log-probability stays
            # finite (an unbounded mean drifted beyond +-1 and the PPO ratio overflowed to NaN)
            x = nn.tanh(nn.Dense(self.num_actions, name="out", kernel_init=nn.initializers.normal(0.01))(x))
            log_std = self.param("log_std", lambda _: jnp.full(self.num_actions, LOG_STD_INIT))
            return x, {"log_std": log_std}

    class Value(DeterministicMixin, Model):
        def __init__(self, observation_space, action_space, device=None, **kwargs):
            Model.__init__(self, observation_space=observation_space, action_space=action_space, device=device,
                           **kwargs)
            DeterministicMixin.__init__(self, clip_actions=False)

        @nn.compact
        def __call__(self, inputs, role):
            x = inputs["observations"]
            for i, w in enumerate(HIDDEN):
                x = nn.tanh(nn.Dense(w, name=f"hidden{i}")(x))
            return nn.Dense(1, name="out")(x), {}

    return Policy(env_obs_space, env_act_space), Value(env_obs_space, env_act_space)


def export_arrays(agent) -> dict:
    """The policy's weights and the observation standardiser as numpy arrays (the weights file's layout)."""
    params = agent.policy.state_dict.params["params"]
    out = {}
    names = [f"hidden{i}" for i in range(len(HIDDEN))] + ["out"]
    for i, n in enumerate(names):
        out[f"W{i}"] = np.asarray(params[n]["kernel"], dtype=np.float64)
        out[f"b{i}"] = np.asarray(params[n]["bias"], dtype=np.float64)
    pre = agent._observation_preprocessor
    out["obs_mean"] = np.asarray(pre.running_mean, dtype=np.float64)
    out["obs_var"] = np.asarray(pre.running_variance, dtype=np.float64)
    return out


def library_actions(agent, obs: np.ndarray) -> np.ndarray:
    """skrl's deterministic action (the Gaussian's mean after its own standardiser) for ``obs``, clipped
    to the action box as the environment clips it."""
    import jax.numpy as jnp

    x = agent._observation_preprocessor(jnp.asarray(obs, dtype=jnp.float32))
    mean, _ = agent.policy.apply(agent.policy.state_dict.params, {"observations": x}, "policy")
    return np.clip(np.asarray(mean, dtype=np.float64), -1.0, 1.0)


def train(scenario, *, seed: int, steps: int, output: Path, command: str, log=print) -> dict:
    """Train the agent on ``scenario`` for ``steps`` agent steps from ``seed``; write the weights file.

    Returns the record written into the file's ``meta`` (also printed in part by ``log``).
    """
    why = extra_missing()
    if why:
        raise ScenarioError(why)
    import jax
    from skrl.utils import set_seed

    from ..envs.helicopter import Heli2DOFEnv

    jax.config.update("jax_platforms", "cpu")
    load_at_start = _load()  # before any work: the machine as training found it
    set_seed(int(seed))
    env = Heli2DOFEnv(scenario, terminate_on_violation=False)
    sc = env.scenario
    ratio = ACTION_PERIOD / env.h
    repeat = int(round(ratio))
    if repeat < 1 or abs(ratio - repeat) > 1e-9 * ratio:
        raise ScenarioError(f"{sc.name}: loop.rate: the agent's period {ACTION_PERIOD:g} s must be a whole number "
                            f"of control periods (got {env.h:g} s)")
    agent = _agent(env, output)
    envs = [env] + [Heli2DOFEnv(sc, terminate_on_violation=False) for _ in range(N_ENVS - 1)]
    run = _Run(sc, envs, repeat, int(seed), log)
    run.loop(agent, -(-steps // N_ENVS))
    agent.training = False
    run.load_at_start = load_at_start
    return _finish(agent, run, Path(output), command, log)


def _agent(env, output):
    """skrl's PPO with :data:`PPO_SETTINGS`, observation and value standardisers, nothing logged."""
    from skrl.agents.jax.ppo import PPO, PPO_CFG
    from skrl.memories.jax import RandomMemory
    from skrl.resources.preprocessors.jax import RunningStandardScaler

    policy, value = _models(env.observation_space, env.action_space)
    policy.init_state_dict(role="policy")
    value.init_state_dict(role="value")
    cfg = PPO_CFG(**PPO_SETTINGS, observation_preprocessor=RunningStandardScaler,
                  observation_preprocessor_kwargs={"size": env.observation_space},
                  value_preprocessor=RunningStandardScaler, value_preprocessor_kwargs={"size": 1},
                  experiment={"write_interval": 0, "checkpoint_interval": 0,
                              "directory": str(Path(output).parent / ".skrl")})
    memory = RandomMemory(memory_size=PPO_SETTINGS["rollouts"], num_envs=N_ENVS)
    agent = PPO(models={"policy": policy, "value": value}, memory=memory, observation_space=env.observation_space,
                action_space=env.action_space, cfg=cfg)
    agent.init()
    agent.enable_training_mode(True) if hasattr(agent, "enable_training_mode") else None
    agent.training = True
    return agent


class _Run:
    """The environments, the multiplier and the episode book-keeping of one training run."""

    def __init__(self, sc, envs, repeat: int, seed: int, log):
        self.sc, self.envs, self.repeat, self.seed, self.log = sc, envs, repeat, seed, log
        self.n_ep = int(round(sc.duration / ACTION_PERIOD))
        self.gamma = PPO_SETTINGS["discount_factor"]
        self.lam = LAMBDA_INIT
        self.episodes: list[dict] = []
        self.kept_obs: list[np.ndarray] = []
        self.window: list[float] = []  # J_c of the episodes ended since the last multiplier update
        self.resets = 0
        n = len(envs)
        self.ep_r, self.ep_c, self.ep_n = np.zeros(n), np.zeros(n), np.zeros(n, dtype=int)
        self.t0 = self.last_log = time.perf_counter()
        self.steps = 0

    def _reset(self, e):
        o, _ = e.reset(seed=self.seed + self.resets)
        self.resets += 1
        return o

    def loop(self, agent, rounds: int) -> None:
        """``rounds`` agent steps of every environment, a PPO update every ``rollouts`` of them."""
        import jax.numpy as jnp

        n_env = len(self.envs)
        o = np.empty((n_env, OBS_LIMITS.shape[0]), dtype=np.float32)
        for i, e in enumerate(self.envs):
            o[i] = self._reset(e)
        for t in range(rounds):
            obs = jnp.asarray(o)
            agent.pre_interaction(timestep=t, timesteps=rounds)
            actions, _ = agent.act(obs, None, timestep=t, timesteps=rounds)
            acts = np.asarray(actions, dtype=np.float64)
            if not np.all(np.isfinite(acts)):
                raise ScenarioError(f"train-rl {self.sc.name}: training diverged: the policy gave a non-finite "
                                    f"action at agent step {t * n_env}; nothing was written")
            shaped = np.zeros((n_env, 1))
            stopped_v = np.zeros((n_env, 1), dtype=bool)
            trunc_v = np.zeros((n_env, 1), dtype=bool)
            o_next = np.empty_like(o)  # the observation after the step (the final one at an episode's end)
            o_act = np.empty_like(o)   # what the agent acts on next (the new episode's first observation)
            for i, e in enumerate(self.envs):
                shaped[i, 0], stopped_v[i, 0], trunc_v[i, 0], o_next[i], o_act[i] = \
                    self._step(i, e, acts[i], t, rounds)
            agent.record_transition(observations=obs, states=None, actions=actions,
                                    rewards=jnp.asarray(shaped, dtype=jnp.float32),
                                    next_observations=jnp.asarray(o_next), next_states=None,
                                    terminated=jnp.asarray(stopped_v), truncated=jnp.asarray(trunc_v),
                                    infos={}, timestep=t, timesteps=rounds)
            agent.post_interaction(timestep=t, timesteps=rounds)
            if (t + 1) % PPO_SETTINGS["rollouts"] == 0 and self.window:  # dual ascent beside each PPO update
                self.lam = min(LAMBDA_MAX, max(0.0, self.lam + LAMBDA_STEP * (float(np.mean(self.window))
                                                                               - COST_LIMIT)))
                self.window = []
            if len(self.kept_obs) < PARITY_INPUTS // 2 and t % 97 == 0:
                self.kept_obs.append(o_next[0].copy())
            o = o_act
        self.steps = rounds * n_env
        self.wall = time.perf_counter() - self.t0

    def _step(self, i: int, e, a, t: int, rounds: int):
        """One agent step of environment ``i``: (shaped reward, stopped, truncated, next obs, obs to act on)."""
        r_sum, c_sum, done, stopped = 0.0, 0.0, False, False
        for _ in range(self.repeat):
            oi, r_env, term, trunc, info = e.step(a)
            r_sum += r_env
            c_sum += info["cost"]
            if term or trunc:
                done, stopped = True, bool(term)
                break
        r = r_sum / (self.repeat * e.h)  # a mean squared error over the step
        c = c_sum / self.repeat
        self.ep_r[i] += r
        self.ep_c[i] += c
        self.ep_n[i] += 1
        left = max(0, self.n_ep - int(self.ep_n[i]))
        sh = r - self.lam * c
        if stopped:
            e2 = float(oi[8] ** 2 + oi[9] ** 2)
            sh -= (self.lam + e2) * (1.0 - self.gamma ** left) / (1.0 - self.gamma)
        o_act = oi
        if done:
            self._episode_end(i, stopped, left, info, t, rounds)
            o_act = self._reset(e)
        return sh, stopped, done and not stopped, oi, o_act

    def _episode_end(self, i: int, stopped: bool, left: int, info: dict, t: int, rounds: int) -> None:
        extra = left if stopped else 0
        J_c = (self.ep_c[i] + extra) / max(1, self.ep_n[i] + extra)
        mse = float(-self.ep_r[i] / self.ep_n[i])
        self.episodes.append({"episode": len(self.episodes), "steps": int(self.ep_n[i]), "mse": mse,
                              "J_c": float(J_c), "stopped": stopped, "lambda": self.lam, "t_end": float(info["t"])})
        self.window.append(J_c)
        if time.perf_counter() - self.last_log > 10.0 or len(self.episodes) == 1:
            self.last_log = time.perf_counter()
            n_env = len(self.envs)
            self.log(f"train-rl {self.sc.name}: step {(t + 1) * n_env}/{rounds * n_env} "
                     f"({100 * (t + 1) / rounds:.0f} %), episode {len(self.episodes)}: "
                     f"{'stopped' if stopped else 'ran'} to t = {info['t']:.2f} s, mean squared error "
                     f"{mse:.4g} rad^2, J_c {J_c:.3f}, lambda {self.lam:.3g}, "
                     f"{time.perf_counter() - self.t0:.0f} s")
        self.ep_r[i] = self.ep_c[i] = 0.0
        self.ep_n[i] = 0


def _parity_inputs(run: _Run) -> np.ndarray:
    """The parity check's fixed inputs: visited observations and uniform draws in the observation box."""
    rng = np.random.default_rng(run.seed)
    n_rand = PARITY_INPUTS - len(run.kept_obs)
    box = rng.uniform(-1.0, 1.0, size=(n_rand, OBS_LIMITS.shape[0])) * np.minimum(OBS_LIMITS, 2.0)
    return np.vstack([np.array(run.kept_obs, dtype=np.float32).reshape(-1, OBS_LIMITS.shape[0]),
                      box.astype(np.float32)])


def _save(output: Path, arrays: dict, meta: dict) -> None:
    from ..storage import write_bytes

    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays, meta=np.array(json.dumps(meta)))
    output.parent.mkdir(parents=True, exist_ok=True)
    write_bytes(output, buf.getvalue())


def _finish(agent, run: _Run, output: Path, command: str, log) -> dict:
    """Write the weights file with its record, check numpy against skrl, evaluate, write it again."""
    sc, steps, repeat = run.sc, run.steps, run.repeat
    arrays = export_arrays(agent)
    pre = agent._observation_preprocessor
    inputs = _parity_inputs(run)
    meta = {
        "library": "skrl (JAX) PPO with a Lagrange multiplier on the episode constraint cost (reward shaping)",
        "scenario": sc.name, "seed": run.seed, "steps": int(steps), "environment_steps": int(steps) * repeat,
        "action_period": ACTION_PERIOD, "action_repeat": repeat, "episode_steps": run.n_ep,
        "episodes": len(run.episodes), "wall_time_s": run.wall, "command": command, "versions": _versions(),
        "load_average_at_start": getattr(run, "load_at_start", None), "load_average_at_end": _load(), "cpus": _cpus(),
        "obs_epsilon": float(pre.epsilon), "obs_clip": float(pre.clip_threshold),
        "hidden": list(HIDDEN), "ppo": PPO_SETTINGS, "lambda_init": LAMBDA_INIT, "lambda_step": LAMBDA_STEP,
        "lambda_max": LAMBDA_MAX,
        "cost_limit": COST_LIMIT, "lambda_final": run.lam, "log_std_final":
            np.asarray(agent.policy.state_dict.params["params"]["log_std"]).tolist(),
        "reward": "-(1/n) sum (e1^2 + e2^2) over the step's n control periods (measured error), rad^2",
        "cost": "share of the step's control periods outside -Q_g < omega e < Q_f (true error)",
        "history": run.episodes,
    }
    _save(output, arrays, meta)
    numpy_policy = load_policy(output)
    diff = float(np.max(np.abs(numpy_policy(inputs) - library_actions(agent, inputs))))
    meta["parity"] = {"inputs": int(inputs.shape[0]), "max_abs_difference": diff, "tolerance": PARITY_TOL,
                      "passed": bool(diff <= PARITY_TOL)}
    meta["evaluation"] = evaluate(sc, output)
    _save(output, arrays, meta)
    log(f"train-rl {sc.name}: {steps} agent steps ({steps * repeat} environment steps), {len(run.episodes)} "
        f"episodes, {run.wall:.0f} s wall; parity numpy vs skrl max |da| = {diff:.3g} "
        f"({'ok' if diff <= PARITY_TOL else 'FAILED'}); evaluation from the printed start: "
        f"{meta['evaluation']['summary']}")
    log(f"wrote {output}")
    if diff > PARITY_TOL:
        raise ScenarioError(f"{output}: the numpy forward pass differs from skrl's policy by {diff:.3g} "
                            f"(> {PARITY_TOL:g}); the file is written but must not be shipped")
    return meta


def evaluate(sc, weights: Path) -> dict:
    """The deterministic policy of ``weights`` from the scenario's printed start (one run): status and
    the metrics the reports use."""
    from ..sim.simulate import simulate_python

    from ..sim.metrics import compute

    res = simulate_python(sc, lambda s: RLController(s, weights=weights), name="rl")
    m = compute(res)
    keep = ("iae", "rmse", "max_abs_error_constrained", "worst_violation", "violation_steps", "constraint_met",
            "control_energy")
    out = {k: m.get(k) for k in keep}
    out["status"] = res.status
    out["end_time"] = float(res.end_time)
    out["summary"] = (f"{res.status} to t = {out['end_time']:.2f} s, IAE {m.get('iae')}, "
                      f"worst violation {m.get('worst_violation')}")
    return json.loads(json.dumps(out, default=float))


def _load() -> float | None:
    try:
        return float(open("/proc/loadavg").read().split()[0])
    except OSError:
        return None


def _cpus() -> int:
    import os

    return os.cpu_count() or 1


def main_command(scenario: str, seed: int, steps: int, output: str | None, sets=()) -> str:
    """The command line that reproduces a training run (recorded in the weights file)."""
    parts = ["heli2dof", "train-rl", scenario, "--seed", str(seed), "--steps", str(steps)]
    parts += [f"--set {s}" for s in sets]
    if output:
        parts += ["--output", str(output)]
    return " ".join(parts)


if __name__ == "__main__":  # pragma: no cover
    sys.exit("use: heli2dof train-rl SCENARIO")
