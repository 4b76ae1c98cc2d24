# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # Tutorial 4: a gymnasium agent
#
# `import heli2dof.envs` registers the environment `heli2dof/Heli2DOF-v0`. One step is one control
# period of the sampled loop (1 ms at the default `loop.rate` of 1000 Hz); the plant, its
# uncertainty, the disturbance, the sensor and the actuator are those of the scenario. The
# constraint is not in the reward: it is in `info["constraint_values"]`, as safe-control-gym
# and safety-gymnasium expose theirs, for a safe-RL method to use.
#
# To keep this tutorial short, the episodes are 15 s of `case1_fair` (15000 steps) instead of
# its 50 s; the constrained period [10, 30] s starts inside them.

# %%
# %matplotlib inline
import gymnasium
import matplotlib.pyplot as plt
import numpy as np
from IPython.display import display

import heli2dof.envs  # registers heli2dof/Heli2DOF-v0

env = gymnasium.make("heli2dof/Heli2DOF-v0", scenario="case1_fair", overrides={"duration": 15.0})
core = env.unwrapped
sc = core.scenario
print("action space     ", env.action_space)
print("observation space", env.observation_space.shape, env.observation_space.dtype)
print("step length h    ", core.h, "s")
print("steps per episode", round(sc.duration / core.h))

# %% [markdown]
# ## What the agent sees
#
# Actions in `[-1, 1]^2` are scaled affinely to `[u_min, u_max]` (here +-24 V) per axis. The
# observation has 10 float32 entries, each a `[pitch, yaw]` pair: the measured angles `y`, the
# measured rates `y_dot`, the reference `x_d`, its rate `x_d'` and the measured error `y - x_d`.
# `info["observation"]` is the same in full precision, as a Python controller receives it:

# %%
OBS_NAMES = ["y_pitch", "y_yaw", "y_dot_pitch", "y_dot_yaw", "xd_pitch", "xd_yaw",
             "xd_dot_pitch", "xd_dot_yaw", "e_pitch", "e_yaw"]
obs, info = env.reset(seed=0)
o = info["observation"]
full = np.concatenate([o.y, o.y_dot, o.xd, o.xd_dot, o.y - o.xd])
for name, a, b in zip(OBS_NAMES, obs, full):
    print(f"{name:13s} {a: .5f}  {b: .5f}")
assert np.allclose(obs, full, atol=1e-6)

# %% [markdown]
# ## The constraint
#
# `info["constraint_values"]` has four entries, `<= 0` where the constraint
# `-Q_g < omega e < Q_f` holds, from the true state:
# `[omega e_pitch - Q_f,pitch, -Q_g,pitch - omega e_pitch, omega e_yaw - Q_f,yaw, -Q_g,yaw - omega e_yaw]`.
# `info["constraint_violation"]` (and `info["cost"]`) is 1 when any is `>= 0`. By default the
# episode terminates there (`terminate_on_violation=True`); it truncates at the scenario's
# duration. The reward is `-(e_pitch^2 + e_yaw^2) h`, the tracking cost of the period.

# %%
print("constraint_values at t = 0:", np.round(info["constraint_values"], 4))

# %% [markdown]
# A random agent: the rotors average to nothing, the body falls and the episode ends early
# (terminated: here by the rig's range, status `out_of_range`, before any constraint violation).

# %%
obs, info = env.reset(seed=0)
rng = np.random.default_rng(0)
steps, done = 0, False
while not done:
    obs, reward, terminated, truncated, info = env.step(rng.uniform(-1, 1, 2))
    steps += 1
    done = terminated or truncated
print(f"random agent: {steps} steps ({steps * core.h:.3f} s), terminated={terminated}, "
      f"violation={info['constraint_violation']}, status {core.result().status}")

# %% [markdown]
# ## An agent that tracks
#
# Any policy from observation to action works. Here the agent is the built-in PID law
# (`heli2dof.controllers.user.BuiltinController`, the compiled law behind the Python
# interface), tuned for this scenario as `heli2dof compare` tunes `pid`; its voltages are mapped
# back to actions. A learned policy would take its place.

# %%
from heli2dof.analysis.named_controllers import configure
from heli2dof.controllers.user import BuiltinController

pid_sc = configure(sc, "pid")
agent = BuiltinController(pid_sc)
lo, hi = np.array(sc.plant.u_min), np.array(sc.plant.u_max)

obs, info = env.reset(seed=0)
agent.reset(info["observation"])
t, g, ret, done = [], [], 0.0, False
while not done:
    u = np.array(agent.step(info["observation"]))
    obs, reward, terminated, truncated, info = env.step(np.clip(2 * (u - lo) / (hi - lo) - 1, -1, 1))
    ret += reward
    t.append(info["t"])
    g.append(info["constraint_values"])
    done = terminated or truncated
g = np.array(g)
print(f"PID agent: truncated={truncated}, terminated={terminated}, return {ret:.4f}")
print("largest constraint value after T_x = 10 s:", g[np.array(t) >= 10.0].max().round(4), "(<= 0: kept)")

# %%
fig, ax = plt.subplots(figsize=(8, 3.5))
for i, name in enumerate(["omega e_p - Q_f,p", "-Q_g,p - omega e_p", "omega e_y - Q_f,y", "-Q_g,y - omega e_y"]):
    ax.plot(t, g[:, i], label=name, lw=1)
ax.axhline(0, color="k", lw=0.8)
ax.axvline(sc.constraint.T_x, color="0.5", ls=":", lw=1)
ax.set_ylim(-0.5, 0.1)
ax.set_xlabel("t (s)")
ax.set_ylabel("constraint value (rad)")
ax.set_title("info['constraint_values'] along the PID agent's episode (<= 0: constraint holds)")
ax.legend(fontsize=8, ncol=2, loc="lower right")
fig.tight_layout()
display(fig)
plt.close(fig)

# %% [markdown]
# `env.unwrapped.result()` gives the episode as a `SimulationResult`, with every signal of a
# `heli2dof run` (the same columns; `result.plot(...)` draws the same figure), so an agent's
# episode can be compared with the built-in runs:

# %%
episode = core.result()
print(episode.status, "| constraint met over [10, 15) s:", episode.constraint_met)
print("recorded signals:", len(episode.columns), "e.g.", episode.columns[:8])

# %% [markdown]
# `gymnasium.utils.env_checker.check_env` passes on this environment without warnings. The
# [gymnasium guide](../../guides/gymnasium/) has the details (seeding, errors, what a step does).

# %% [markdown]
# ## The trained safe-RL policy
#
# heli2dof ships one policy trained in this environment with the constraint as a cost
# (PPO-Lagrangian, `heli2dof train-rl case1_fair`; the budget, seed and library versions are
# recorded in the weights file). Its inference is a numpy forward pass, so it runs without the
# training extra. Here it drives the same 15 s episode through the environment: it sees the same
# observation vector (`heli2dof.controllers.rl.observation_vector` is what the environment
# returns) and decides every `action_period`, holding its action in between.

# %%
from heli2dof.controllers.rl import load_policy, observation_vector, shipped_policy_path

policy = load_policy(shipped_policy_path(sc))
meta = policy.meta
print("trained by:", meta["command"])
repeat = round(policy.action_period / core.h)
obs, info = env.reset(seed=0)
t_rl, done, k = [], False, 0
while not done:
    if k % repeat == 0:
        o = info["observation"]
        action = policy(observation_vector(o.y, o.y_dot, o.xd, o.xd_dot))
    obs, reward, terminated, truncated, info = env.step(action.astype(np.float32))
    t_rl.append(info["t"])
    done = terminated or truncated
    k += 1
print(f"RL policy: episode ended at t = {t_rl[-1]:.2f} s of {sc.duration:g} s (terminated={terminated}, "
      f"truncated={truncated}); largest constraint value {max(info['constraint_values']):.3g} (> 0: violated)")
print("status:", core.result().status, "|", core.result().message)

# %% [markdown]
# The policy does not learn to track on this budget. The environment ends an episode at the
# first constraint violation (`terminate_on_violation=True`, the default), which this policy
# reaches within seconds, while the PID agent above keeps the constraint for the whole episode.
# The episode's result says so: status `safety_stop` (a stopped run, not a completed one).
# Run through `heli2dof compare case1_fair --controllers proposed,rl`, where nothing ends a run
# at a violation, the same policy flies the body out of the rig's range (`out_of_range`).
# docs/BEYOND.md gives the paired comparison with the proposed controller over the printed start
# and eight drawn starts, with the safety metrics.
