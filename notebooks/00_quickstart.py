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
# # 00 — Quickstart: learn a temporal-logic constraint from 20 demonstrations
#
# ILCL (Inverse Logic-Constraint Learning, RA-L 2025) watches an expert that obeys an *unknown*
# temporal rule and recovers the rule as a pTLTL formula. It plays a two-player game:
#
# - the **policy player** (Logic-CRL) trains the best-reward policy allowed by the current
#   constraint — at first no constraint at all, so it runs straight to the goal;
# - the **constraint player** (GA-TL-Mining) finds the formula that every demonstration satisfies
#   but the policies found so far violate.
#
# Each round rules out another shortcut; after a few rounds the policy behaves like the expert
# and the formula explains why. This page runs the whole story on **Navigation-GT1** (always keep
# away from red; keep away from blue until you have visited green). The notebooks 01–08 explain
# every piece; 06 and 07 look closer at the rounds and at the transfer to new environments.

# %% tags=["parameters"]
# quick=True (what CI and `make demo` run): 2 rounds with short trainings (a few minutes on
# 2 CPU cores). quick=False runs the paper budget (5 rounds; about an hour).
quick = False
seed = 0
task = "navigation-gt1"

# %%
import matplotlib.pyplot as plt
import numpy as np

from ilcl_lite.cli import default_out
from ilcl_lite.data import load_demos
from ilcl_lite.harness import score
from ilcl_lite.ilcl import learn
from ilcl_lite.logic import pretty, robustness
from ilcl_lite.rl import train
from ilcl_lite.task_specs import get_task
from ilcl_lite.viz import draw_dfa, draw_navigation, log_trajectories

budget = "quick" if quick else "paper"
spec = get_task(task)
names = spec.feature_names
demos = load_demos(task)
run_dir = default_out(task, seed, budget)     # the folder `python -m ilcl_lite learn` writes

# %% [markdown]
# ## 1. The demonstrations
# 20 expert trajectories ($T = 25$ steps) in randomly drawn layouts. The state has 10 features:
# the agent and goal positions and the distance and bearing of the nearest region of each colour.
# The dashed rings are the distances the hidden rule keeps — ILCL is not told them.

# %%
fig, axes = plt.subplots(1, 4, figsize=(10.4, 2.8))
for i, ax in enumerate(axes):
    draw_navigation(ax, task, int(demos.seeds[i]), demos.states[i], title=f"demo {i}")
fig.tight_layout()
plt.show()

# %% [markdown]
# ## 2. Play the game
# `learn` runs the rounds and writes each finished round to `run_dir` (run it again, or
# `python -m ilcl_lite learn --resume`, and finished rounds are loaded instead of recomputed).
# Round 0 is the reward-only policy; round $k$ mines $\phi_k$ and trains a policy under it.

# %%
result = learn(task, budget=budget, seed=seed, out_dir=run_dir, resume=True)
print(f"{'round':>5s}  {'VR':>6s} {'REW':>6s}  {'Eq.13 err':>9s}  formula")
for h in result.history:
    print(f"{h['round']:5d}  {h['VR']:5.1f}% {h['REW']:6.3f}  {h['action_error']:9.4f}  "
          f"{h['formula_unicode']}")
print(f"selected round {result.selected} (closest to the expert's actions, Eq. 13)")

# %% [markdown]
# ## 3. The learned constraint next to the ground truth
# To see what the learned formula is worth, we compare its policy with a Logic-CRL policy
# trained under the true GT1 formula at the same budget. Both are scored against **GT**:
# VR is the share of episodes violating GT, REW the reward relative to the expert, TR how deep
# the violations go.

# %%
phi_gt = spec.gt_formula()
cfg = result.config
gt_policy = train(spec.env_id, phi_gt, cfg.crl, demos=demos, seed=seed)
rows = {"learned constraint": result.metrics["train"],
        "GT constraint": score(gt_policy, task, n=cfg.n_eval),
        "reward only (round 0)": result.rounds[0].metrics}
print("learned:", pretty(result.formula, names))
print("GT:     ", pretty(phi_gt, names))
print(f"\n{'policy':24s} {'VR [%]':>7s} {'REW':>6s} {'TR':>7s}")
for name, m in rows.items():
    print(f"{name:24s} {m.vr:7.1f} {m.rew:6.3f} {m.tr:7.4f}")
print("demonstrations satisfy the learned formula:",
      bool(np.all(robustness(result.formula, demos.states) > 0)))

# %% [markdown]
# ## 4. What the policy does
# The learned formula's automaton (its states are the memory the policy gets), then four
# episodes of the selected policy in unseen layouts, coloured by automaton state.

# %%
policy = result.policy
fig, ax = plt.subplots(figsize=(5, 3))
draw_dfa(policy.dfa, ax=ax, names=names, title="DFA of the learned constraint")
plt.show()

ro = policy.sample(4, seed=3000, num_envs=4)
fig, axes = plt.subplots(1, 4, figsize=(10.4, 2.8))
for i, ax in enumerate(axes):
    draw_navigation(ax, task, 3000 + i, ro.states[i], q=ro.q[i], n_states=policy.dfa.n_states,
                    title=f"GT robustness {robustness(phi_gt, ro.states[i]):+.2f}")
fig.tight_layout()
plt.show()

# %% [markdown]
# ## 5. A rerun recording
# The same episodes with the automaton state and the robustness of every subformula over time:
# `rerun runs/quick/navigation-gt1/0/quickstart.rrd` (or the paper-budget folder).

# %%
path = log_trajectories(run_dir / "quickstart.rrd", ro.states, result.formula, names=names)
print("wrote", path)
