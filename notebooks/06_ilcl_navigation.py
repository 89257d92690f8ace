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
# *Unit 6 of the course ([COURSE.md](../COURSE.md)).*
#
# - **Goals:** state the two players' problems, Eqs. (4) and (5), and the selection of Eq. (13);
#   read a run round by round (formula, fitness, learner set, VR, action error); explain from the
#   numbers why Eq. (13) picked the round it picked, and where the run misses GT.
# - **Prerequisites:** units 4 and 5; two-player zero-sum games and best responses (Kim et al.
#   2024, "Learning shared safety constraints from multi-task demonstrations", the game ILCL
#   builds on); the problem (3).
# - **Paper:** section IV-A (Eqs. 3-5), the end of IV-C (Eq. 13), section VI-A.
# - **Run time (2 shared cores, see COURSE.md):** quick 35 s with the quick run in `runs/quick/`
#   (+225 s the first time); full with `cached=True` 96 s at load 3-4 (the shipped paper-budget
#   run loads); full with `cached=False` hours (3 seeds in lockstep: 1.8-2.0 h of one core per
#   seed, rounds and transfers, `benchmarks/results/table1.md`).

# %% [markdown]
# ILCL replaces the intractable problem (3) by a game of two players (paper IV-A):
#
# - **GA-TL-Mining**, the constraint player, finds the constraint that penalises the policies
#   found so far while the expert never violates it,
#   $$C_{\phi,k} = \arg\max_{C_\phi} \sum_{i \le k} \mathbb E_{\xi \sim \pi_i}[C_\phi(\xi)]
#     \quad \text{s.t.} \quad \mathbb E_{\xi \sim \pi_E}[C_\phi(\xi)] = 0; \qquad (4)$$
# - **Logic-CRL**, the policy player, finds the best-reward policy that obeys it,
#   $$\pi_{k+1} = \arg\max_\pi \mathbb E_{\xi \sim \pi}[R(\xi)] \quad \text{s.t.} \quad
#     \mathbb E_{\xi \sim \pi}[C_{\phi,k}(\xi)] = 0. \qquad (5)$$
#
# Its trajectories that obey $\phi_k$ join the learner set $\Xi_{1:k}$ — if they still differ
# from the expert, the next formula must rule them out too. Round 0 is the reward-only policy
# $\pi_1$. At the end, Eq. (13) picks the round whose policy acts most like the expert on the
# expert's own states. This notebook opens the rounds of a run: at quick parameters the quick
# run notebook 00 or `python -m ilcl_lite learn --budget quick` wrote (computed if missing); at
# full parameters the paper-budget run shipped with the package (`cached=True`; a live run at
# the class budget when none is shipped) or, with `cached=False`, a live run at `budget`.

# %% tags=["parameters"]
# quick=True (what CI runs) uses the quick budget's run (2 rounds); quick=False the cached
# paper-budget run (cached=True) or a live run at `budget` (cached=False; default "paper").
quick = False
cached = True
budget = None
seed = 0
task = "navigation-gt1"
n_show = 3                       # episodes drawn per round

# %%
import matplotlib.pyplot as plt
import numpy as np

from ilcl_lite.course import lesson_run
from ilcl_lite.data import load_demos
from ilcl_lite.logic import pretty, robustness
from ilcl_lite.task_specs import get_task
from ilcl_lite.viz import draw_navigation, plot_rounds

spec = get_task(task)
names = spec.feature_names
demos = load_demos(task)
phi_gt = spec.gt_formula()
run = lesson_run(task, quick=quick, cached=cached, budget=budget, seed=seed,
                 progress=not quick)
result = run.result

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
fig = plot_rounds(result.history, result.selected,
                  title=f"ILCL rounds of the {run.budget}-budget run ({run.source}; circled: "
                        f"Eq. 13 choice)")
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
# formula it was trained under. What each round's policy does is counted on the 50 episodes of
# section 2 below the figure.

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

i_red, i_green, i_blue = (names.index(f) for f in ("pR_dist", "pG_dist", "pB_dist"))
for r, ro in zip(result.rounds, learner):
    st = ro.states
    reached = st[:, :, i_green] < 0.08
    green_at = np.where(reached.any(1), reached.argmax(1), st.shape[1])
    before_green = np.arange(st.shape[1])[None] < green_at[:, None]
    too_close_blue = ((st[:, :, i_blue] <= 0.25) & before_green).any(1)
    too_close_red = (st[:, :, i_red] <= 0.2).any(1)
    vr = 100 * np.mean(robustness(phi_gt, st) <= 0)
    print(f"round {r.k}: {reached.any(1).mean():4.0%} of episodes reach green, "
          f"{too_close_blue.mean():4.0%} come within 0.25 of blue before green, "
          f"{too_close_red.mean():4.0%} within 0.2 of red; GT violated in {vr:.0f}%")

# %% [markdown]
# ## 4. The selection (Eq. 13)
# The expert-action error of every policy on the demonstrations' states; the smallest wins and
# its formula is ILCL's answer:
#
# $$\pi_{i+1} = \arg\min_{\pi_{i+1} \in [\pi_1, \dots, \pi_{N+1}]}
#   \mathbb E_{(s_E, a_E) \sim \Xi_E,\ a \sim \pi_{i+1}(\cdot \mid s_E)} \|a_E - a\|_2.
#   \qquad (13)$$

# %%
for r in result.rounds:
    mark = "  <- selected" if r.k == result.selected else ""
    print(f"round {r.k}: error {r.action_error:.4f}  {pretty(r.formula, names)}{mark}")

# %% [markdown]
# ## Summary
# - A round mines $\phi_k$ against everything the earlier policies did (Eq. 4), then trains the
#   best policy under it (Eq. 5); the learner set only grows.
# - The learner never sees GT: Eq. (13) chooses by imitation error on the demonstrations' states,
#   which need not be the round with the lowest GT violation.
# - Where this run misses part of GT is printed in sections 1 and 3; the paper-budget rounds and
#   their diagnosis are in `benchmarks/results/table1.md` and
#   `benchmarks/diagnostics/results/`.
#
# ## Exercises

# %% [markdown] tags=["exercise"]
# **Exercise 1 (why this round?).** Recompute Eq. (13)'s choice from the rounds' action errors,
# and the margin to the runner-up. Then find the round whose policy violates GT least (the VR
# column, which ILCL cannot see). Do they agree? If not, what does the imitation error reward
# that GT does not ask for (or the other way round)?

# %% tags=["solution"]
errors = np.array([r.action_error for r in result.rounds])
chosen = int(np.argmin(errors))
assert chosen == result.selected
order = np.argsort(errors)
runner_up = int(order[1]) if len(order) > 1 else None
vrs = np.array([h["VR"] for h in result.history])
least_vr = int(np.argmin(vrs))
print(f"Eq. (13) picks round {chosen} (error {errors[chosen]:.4f})"
      + (f"; runner-up round {runner_up} at {errors[runner_up]:.4f} "
         f"(+{errors[runner_up] - errors[chosen]:.4f})" if runner_up is not None else ""))
print(f"lowest GT VR: round {least_vr} ({vrs[least_vr]:.1f}%); the chosen round has "
      f"{vrs[chosen]:.1f}% -> " + ("they agree" if least_vr == chosen else "they differ"))

# %% [markdown] tags=["exercise"]
# **Exercise 2 (the constraint of Eq. 4).** Check the constraint player's hard requirement for
# every round (each $\phi_k$ accepts every demonstration), and that the learner set never
# shrinks. What would a formula that rejected one demonstration score under Eq. (6)?

# %% tags=["solution"]
for r in result.rounds[1:]:
    assert np.all(robustness(r.formula, demos.states) > 0), r.k
sizes = [h["n_learner"] for h in result.history]
assert all(b >= a for a, b in zip(sizes, sizes[1:]))
print("every phi_k accepts all", len(demos.states), "demonstrations; learner set sizes", sizes)
# a formula rejecting one demonstration has Eq. (6) fitness 0: the product of indicators is 0
