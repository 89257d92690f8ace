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
# # 06 — The rounds of the game on Navigation-GT1
#
# ILCL alternates two players (paper IV-A, Eqs. 3–5):
#
# - **GA-TL-Mining** (Eq. 4) finds the formula $\phi_k$ that accepts every demonstration and
#   rejects as many trajectories of the policies found so far, $\Xi_{1:k}$, as it can;
# - **Logic-CRL** (Eq. 5) trains the best-reward policy $\pi_{k+1}$ that obeys $\phi_k$; its
#   trajectories that obey $\phi_k$ join the learner set — if they still differ from the expert,
#   the next formula must rule them out too.
#
# Round 0 is the reward-only policy $\pi_1$. At the end, Eq. (13) picks the round whose policy
# acts most like the expert on the expert's own states. This notebook opens the rounds of a run
# (the one notebook 00 or `python -m ilcl_lite learn` wrote; it is computed if missing).

# %% tags=["parameters"]
# quick=True (what CI runs) uses the quick budget's run (2 rounds); quick=False the paper run.
quick = False
seed = 0
task = "navigation-gt1"
n_show = 3                       # episodes drawn per round

# %%
import matplotlib.pyplot as plt
import numpy as np

from ilcl_lite.cli import default_out
from ilcl_lite.data import load_demos
from ilcl_lite.ilcl import learn
from ilcl_lite.logic import pretty, robustness
from ilcl_lite.task_specs import get_task
from ilcl_lite.viz import draw_navigation, plot_rounds

budget = "quick" if quick else "paper"
spec = get_task(task)
names = spec.feature_names
demos = load_demos(task)
phi_gt = spec.gt_formula()
result = learn(task, budget=budget, seed=seed, out_dir=default_out(task, seed, budget),
               resume=True)

# %% [markdown]
# ## 1. Formula, fitness and violation per round
# Fitness is Eq. (6) on the learner set the formula was mined against (the share of learner
# trajectories it rejects; 0 if it rejected a demonstration). VR and REW score each round's
# policy against the **ground truth** — the learner never sees those numbers.

# %%
print(f"{'k':>2s} {'fitness':>7s} {'|Xi|':>5s} {'VR':>6s} {'REW':>6s} {'TR':>7s} "
      f"{'err':>7s}  phi_k")
for h in result.history:
    fit = "   -   " if h["round"] == 0 else f"{h['fitness']:7.3f}"
    print(f"{h['round']:2d} {fit} {h['n_learner']:5d} {h['VR']:5.1f}% {h['REW']:6.3f} "
          f"{h['TR']:7.4f} {h['action_error']:7.4f}  {h['formula_unicode']}")
print("\nGT:", pretty(phi_gt, names))
fig = plot_rounds(result.history, result.selected, title="ILCL rounds (circled: Eq. 13 choice)")
plt.show()

# %% [markdown]
# ## 2. Each formula against the data
# Every round's formula must accept all 20 demonstrations (the constraint player's hard
# requirement); how many trajectories of each earlier policy it rejects shows the game at work:
# a later formula rejects what the earlier policies got away with.

# %%
learner = [r.policy.sample(50, seed=4000, deterministic=False) for r in result.rounds]
print("rejected share of each policy's trajectories  (rows: formula phi_k, columns: policy)")
print("        " + " ".join(f"pi_{j + 1:<4d}" for j in range(len(result.rounds))) + "  demos")
for r in result.rounds[1:]:
    rej = [np.mean(robustness(r.formula, ro.states) <= 0) for ro in learner]
    ok = np.all(robustness(r.formula, demos.states) > 0)
    print(f"phi_{r.k:<3d} " + " ".join(f"{x:7.2f}" for x in rej)
          + f"  {'all ok' if ok else 'VIOLATED'}")

# %% [markdown]
# ## 3. Trajectories per round
# The same scenes for every round's policy, coloured by the state of the automaton of the
# formula it was trained under. Round 0 heads straight for the goal; later rounds learn to
# visit green first and to keep away from red and blue.

# %%
rows = len(result.rounds)
fig, axes = plt.subplots(rows, n_show, figsize=(2.5 * n_show, 2.5 * rows), squeeze=False)
for r in result.rounds:
    ro = r.policy.sample(n_show, seed=5000, num_envs=n_show)
    for i in range(n_show):
        rho = robustness(phi_gt, ro.states[i])
        draw_navigation(axes[r.k, i], task, 5000 + i, ro.states[i], q=ro.q[i],
                        n_states=r.policy.dfa.n_states,
                        title=f"round {r.k}: GT rho {rho:+.2f}")
fig.tight_layout()
plt.show()

# %% [markdown]
# ## 4. The selection (Eq. 13)
# The expert-action error $\mathbb E\,\|a_E - a\|_2$ of every policy on the demonstrations'
# states; the smallest wins and its formula is ILCL's answer.

# %%
for r in result.rounds:
    mark = "  <- selected" if r.k == result.selected else ""
    print(f"round {r.k}: error {r.action_error:.4f}  {pretty(r.formula, names)}{mark}")
