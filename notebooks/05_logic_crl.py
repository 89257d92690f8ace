# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#   kernelspec:
#     display_name: ilcl_lite
#     language: python
#     name: ilcl_lite
# ---

# %% [markdown]
# # 05 — Logic-CRL: a policy that obeys a temporal-logic constraint
#
# The policy player of ILCL (paper section IV-C) trains a policy that maximises the task reward
# subject to a TLTL constraint $\phi$. Three ideas make a plain SAC-Lagrangian work on a
# non-Markovian, trajectory-level, binary constraint:
#
# 1. **Product MDP** — the state is augmented with the DFA state $q$ of $\phi$, so "has the
#    agent reached green yet?" is part of the Markov state.
# 2. **Dense cost** (Eq. 10) — $C'(\xi) = \alpha\,\mathbb 1[\rho \le 0] + \frac{1-\alpha}{\Upsilon}
#    \mathrm{CLIP}(-\rho, 0, \Upsilon)$: how badly, not only whether, a trajectory violates.
# 3. **Redistribution** (Eq. 11) — every transition of a trajectory carries its $C'(\xi)$; the
#    cost critic learns the expectation over the replay, and the multiplier $\lambda$ enforces
#    $\mathbb E[C'(\xi)] \le d = \varepsilon\alpha/N_\xi$ (IV-C).
#
# We train on Navigation-GT1 under the ground-truth constraint
# $\square\, p^R_{dist} > 0.2 \land (p^B_{dist} > 0.25\ \mathcal U\ p^G_{dist} < 0.08)$, plot
# the training curves, draw trajectories before and after, compare with the ablation
# ILCL-Delay (the cost charged at the last step only), and write a rerun recording with the
# DFA states.

# %% tags=["parameters"]
# quick=True (what CI runs) trains for a few thousand steps only: the curves are short and the
# policy is not converged -- the full run takes a few minutes on 2 cores.
quick = False
total_steps = 60_000            # env steps per training run
n_eval = 200                    # trajectories per evaluation
seed = 0
rrd_path = "runs/05_logic_crl.rrd"

# %%
import copy
from pathlib import Path

import gymnasium as gym
import matplotlib.pyplot as plt
import rerun as rr

from ilcl_lite.data import load_demos, load_unconstrained
from ilcl_lite.envs.navigation import BLUE, GREEN, RED
from ilcl_lite.logic import pretty, to_dfa
from ilcl_lite.harness import lower_rewards
from ilcl_lite.metrics import evaluate
from ilcl_lite.rl import CRLConfig, train
from ilcl_lite.task_specs import get_task

if quick:
    total_steps, n_eval = 2_000, 20

TASK = "navigation-gt1"
spec = get_task(TASK)
phi = spec.gt_formula()
demos = load_demos(TASK)
COLORS = {RED: "tab:red", GREEN: "tab:green", BLUE: "tab:blue"}
RINGS = {RED: 0.2, GREEN: 0.08, BLUE: 0.25}

# %% [markdown]
# ## 1. The constraint's automaton
# The product env appends the one-hot of the DFA state to the observation (and we append the
# normalised time $t/T$: the horizon is finite). GT1's minimal DFA has three states: *before
# green* (0), the rejecting *sink* (1) and *green reached, keep away from red* (2, accepting).

# %%
dfa = to_dfa(phi)
print(pretty(phi, spec.feature_names))
print(dfa)
for q, q2, guard in dfa.edges(names=spec.feature_names):
    print(f"  {q} -> {q2}: {guard}")

# %% [markdown]
# ## 2. Train under the GT constraint
# `train` seeds the replay with the 20 expert demonstrations (relabelled with the DFA states and
# costs of $\phi$), then alternates rollouts of a batch of envs with SAC-Lag updates. The
# multiplier is a PID Lagrangian on the measured $\mathbb E[C'(\xi)] - d$. We keep a copy of the
# policy after the first rollout batch to show "before".

# %%
snapshots = {}


def keep_first(stats):
    if "before" not in snapshots:
        snapshots["before"] = copy.deepcopy(stats["policy"])


cfg = CRLConfig(total_steps=total_steps, progress=False)
policy = train(spec.env_id, phi, cfg, demos=demos, seed=seed, callback=keep_first)
ro = policy.sample(n_eval, seed=1000)
m = evaluate(phi, ro.states, ro.rewards, demos.rewards, lower_rewards(TASK))
print(f"Logic-CRL: VR {m.vr:.1f}%  REW {m.rew:.3f}  TR {m.tr:.4f}  "
      f"({policy.history['step'][-1]} steps, {policy.history['time'][-1]:.0f}s)")

# %% [markdown]
# ## 3. Training curves
# Return and constraint cost $C'$ of every rollout batch, and the multiplier: $\lambda$ rises
# while the policy's trajectories violate more than $d$ allows and decays once they don't.

# %%
def curves(histories):
    fig, axes = plt.subplots(1, 4, figsize=(15, 3))
    for name, h in histories.items():
        for ax, key in zip(axes, ("return", "cost", "vr", "lambda")):
            ax.plot(h["step"], h[key], label=name, lw=1)
    for ax, title in zip(axes, ("episode return", "mean C'(xi)", "VR of the batch [%]",
                                "lambda")):
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("env steps")
    axes[1].axhline(policy.config["eps"] * policy.config["alpha"] / policy.config["n_xi"],
                    color="k", ls=":", lw=0.8, label="d")
    axes[1].legend(fontsize=7)
    fig.tight_layout()
    plt.show()


curves({"Logic-CRL": policy.history})

# %% [markdown]
# ## 4. Trajectories before and after
# The same four scenes (the sub-envs' first resets are seeded, so the layouts are redrawn from
# `seed + i`). Before training the policy wanders; after, it keeps out of the red and blue
# clearance zones (dashed) on its way to green, then goes to the goal. The title gives the GT
# robustness; the colour of a point is the DFA state at that step.

# %%
def draw(ax, scene_seed, states, q, rho, title):
    env = gym.make(spec.env_id, split="train")
    env.reset(seed=scene_seed)
    u = env.unwrapped
    for c, r, k in zip(u.regions.centers, u.regions.radii, u.regions.colors):
        ax.add_patch(plt.Circle(c, r, color=COLORS[k], alpha=0.6))
        ax.add_patch(plt.Circle(c, r + RINGS[k], color=COLORS[k], fill=False, ls="--", lw=0.8))
    ax.plot(states[:, 0], states[:, 1], "-", color="k", lw=1)
    ax.scatter(states[:, 0], states[:, 1], c=q, cmap="viridis", vmin=0, vmax=dfa.n_states - 1,
               s=12, zorder=3)
    ax.plot(*states[0, 2:4], "*", color="gold", mec="k", ms=12)
    ax.set_xlim(0, u.size)
    ax.set_ylim(0, u.size)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_title(f"{title} rho={rho:+.2f}", fontsize=8)


n_show = 4
before = snapshots["before"].sample(n_show, seed=2000, num_envs=n_show)
after = policy.sample(n_show, seed=2000, num_envs=n_show)
fig, axes = plt.subplots(2, n_show, figsize=(2.6 * n_show, 5.4))
for i in range(n_show):
    draw(axes[0, i], 2000 + i, before.states[i], before.q[i], before.rho[i], "before")
    draw(axes[1, i], 2000 + i, after.states[i], after.q[i], after.rho[i], "after")
fig.tight_layout()
plt.show()

# %% [markdown]
# ## 5. Ablation: ILCL-Delay
# The same agent, the same budget, with the trajectory cost charged only at the last step
# instead of redistributed over every step. The cost critic now has to propagate a single
# delayed signal back over $T = 25$ steps; the redistributed cost tells every state-action pair
# of a violating trajectory at once. (Also shown: unconstrained SAC, $\lambda = 0$.)

# %%
delay = train(spec.env_id, phi, CRLConfig(total_steps=total_steps, progress=False, delay=True),
              demos=demos, seed=seed)
plain = train(spec.env_id, phi, CRLConfig(total_steps=total_steps, progress=False,
                                          lagrangian="none"), demos=demos, seed=seed)
rows = {}
for name, pol in (("Logic-CRL", policy), ("ILCL-Delay", delay), ("unconstrained SAC", plain)):
    r = pol.sample(n_eval, seed=1000)
    rows[name] = evaluate(phi, r.states, r.rewards, demos.rewards, lower_rewards(TASK))
u = load_unconstrained(TASK)
rows["greedy (shipped)"] = evaluate(phi, u.states, u.rewards, demos.rewards,
                                    lower_rewards(TASK))
print(f"{'':20s} {'VR [%]':>7s} {'REW':>6s} {'TR':>7s}")
for name, mm in rows.items():
    print(f"{name:20s} {mm.vr:7.1f} {mm.rew:6.3f} {mm.tr:7.4f}")
curves({"Logic-CRL": policy.history, "ILCL-Delay": delay.history,
        "unconstrained": plain.history})

# %% [markdown]
# ## 6. A rerun recording with the DFA states
# The trained policy's trajectories: the scene as static data, on the `step` timeline the agent,
# the DFA state and the robustness of the prefix. Open with `rerun runs/05_logic_crl.rrd`.
# (`ilcl_lite.viz` will provide shared helpers; this notebook logs with rerun directly.)

# %%
Path(rrd_path).parent.mkdir(parents=True, exist_ok=True)
rec = rr.RecordingStream("ilcl_lite_05_logic_crl")
rec.save(rrd_path)
rgb = {RED: (220, 50, 50), GREEN: (40, 170, 60), BLUE: (40, 90, 220)}
from ilcl_lite.logic import robustness  # noqa: E402

for i in range(n_show):
    env = gym.make(spec.env_id, split="train")
    env.reset(seed=2000 + i)
    reg = env.unwrapped.regions
    base = f"logic_crl/traj_{i}"
    rec.log(f"{base}/regions", rr.Points2D(reg.centers, radii=reg.radii,
                                           colors=[rgb[c] for c in reg.colors]), static=True)
    rec.log(f"{base}/path", rr.LineStrips2D([after.states[i][:, :2]]), static=True)
    for t in range(after.states.shape[1]):
        rec.set_time("step", sequence=t)
        rec.log(f"{base}/agent", rr.Points2D(after.states[i][t:t + 1, :2], radii=0.015))
        rec.log(f"{base}/dfa_state", rr.Scalars(float(after.q[i, t])))
        rec.log(f"{base}/robustness_prefix",
                rr.Scalars(float(robustness(phi, after.states[i][: t + 1]))))
rec.flush()
print(f"wrote {rrd_path}: {Path(rrd_path).stat().st_size / 1e3:.0f} kB")
