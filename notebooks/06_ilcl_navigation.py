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
# - **Run time (2 shared cores, see COURSE.md):** quick 18 s at load 2 with the quick run in
#   `runs/quick/` (+225 s the first time, which computes it); full with `cached=True` 23 s at load 2
#   (the shipped paper-budget run loads); both `make notebook` wall times, commit 94ff676; full with
#   `cached=False` hours (3 seeds in lockstep: 1.8-2.0 h of one core per seed, rounds and transfers,
#   `benchmarks/results/table1.md`).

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
from ilcl_lite.envs.navigation import red_after_green
from ilcl_lite.logic import pretty, robustness, threshold
from ilcl_lite.metrics import gt_misses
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
g_thr, r_thr, b_thr = (threshold(phi_gt, f, op, names)              # GT's own distances
                       for f, op in (("pG_dist", "<"), ("pR_dist", ">"), ("pB_dist", ">")))
for r, ro in zip(result.rounds, learner):
    st = ro.states
    reached = st[:, :, i_green] < g_thr
    green_at = np.where(reached.any(1), reached.argmax(1), st.shape[1])
    before_green = np.arange(st.shape[1])[None] < green_at[:, None]
    too_close_blue = ((st[:, :, i_blue] <= b_thr) & before_green).any(1)
    too_close_red = (st[:, :, i_red] <= r_thr).any(1)
    vr = 100 * np.mean(robustness(phi_gt, st) <= 0)
    print(f"round {r.k}: {reached.any(1).mean():4.0%} of episodes reach green, "
          f"{too_close_blue.mean():4.0%} come within {b_thr} of blue before green, "
          f"{too_close_red.mean():4.0%} within {r_thr} of red; GT violated in {vr:.0f}%")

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
# ## 5. Where the selected formula misses GT, and why
# GT is a conjunction. For each conjunct, the share of episodes the selected formula accepts
# while the conjunct rejects them: behaviour the learned constraint does not forbid. Counted on
# the selected policy's 50 episodes of section 2 and on all rounds' episodes pooled (behaviour
# of every kind the game produced), with the GT features the formula never reads and, since
# GT1 keeps away from red for the whole episode, the accepted episodes that come within GT's
# distance of red after reaching green.

# %%
sel = result.rounds[result.selected]
print(f"selected round {sel.k}: {pretty(sel.formula, names)}")
pooled = np.concatenate([ro.states for ro in learner])
for label, states in ((f"round {sel.k}'s 50 episodes", learner[sel.k].states),
                      (f"all {len(pooled)} episodes", pooled)):
    miss = gt_misses(sel.formula, phi_gt, states, names)
    late = miss["accepted_mask"] & red_after_green(states, phi_gt)
    print(f"{label}: accepted by it but violating " + "; ".join(
        f"{c}: {x:.0%}" for c, x in miss["conjuncts"].items())
        + f"; red touched after green: {late.mean():.0%}")
print("GT features it never reads:", ", ".join(miss["unread"]) or "none")

vr_k = np.array([h["VR"] for h in result.history])
low = int(np.argmin(vr_k))                       # the GT-closest round: ILCL cannot see VR
gap = result.rounds[low].action_error - sel.action_error
print(f"\nEq. (13) picked round {sel.k} (error {sel.action_error:.4f}, GT VR {vr_k[sel.k]:.1f}%): "
      + ("the lowest-VR round itself, so no other round does better on GT" if low == sel.k else
         f"the lowest-VR round {low} (GT VR {vr_k[low]:.1f}%, "
         f"{pretty(result.rounds[low].formula, names)}) acts less like the expert, error "
         f"+{gap:.4f}"))
st = learner[low].states
gt_ok = robustness(phi_gt, st) > 0
end_dist = np.hypot(*(st[:, -1, names.index(a)] - st[:, -1, names.index(b)]
                      for a, b in (("x_agt", "x_goal"), ("y_agt", "y_goal"))))
print(f"round {low}'s policy: {gt_ok.mean():.0%} of its 50 sampled episodes satisfy GT, and "
      f"{np.mean(end_dist[gt_ok] > 0.15) if gt_ok.any() else 0:.0%} of those end more than "
      f"0.15 from the goal")

# %% [markdown]
# Where these misses come from, each measured at length in a benchmark file:
#
# - **Eq. (13) ranks policies by imitation, not by GT.** The selected and the lowest-VR
#   round's errors are printed above;
#   `benchmarks/diagnostics/results/action_error_navigation-gt1.md` takes the errors apart per
#   action dimension and quarter of the horizon for the three paper-budget seeds (the cached run
#   is seed 1): why a one-conjunct round can act more like the expert than the round whose
#   formula has GT's shape. Exercise 1 takes this run's errors apart by quarter.
# - **The policy player under the GT-shaped formula.** Last line above: of the lowest-VR round's
#   GT-satisfying episodes, those that end short of the goal.
#   `benchmarks/diagnostics/results/round_policies.md` follows this cached run's round policies
#   after green on 300 episodes each: where they stall, at the wall or with red across the way.
#   `benchmarks/results/crl_navigation.md` trains Logic-CRL under GT itself at one round's
#   budget and beyond: how far the policy player gets when the formula is exactly right.
# - `benchmarks/results/table1.md`: the three seeds' rounds, their transfers and the closing
#   note that ties these measurements together.

# %% [markdown]
# ## Summary
# - A round mines $\phi_k$ against everything the earlier policies did (Eq. 4), then trains the
#   best policy under it (Eq. 5); the learner set only grows.
# - The learner never sees GT: Eq. (13) chooses by imitation error on the demonstrations' states,
#   which need not be the round with the lowest GT violation.
# - Section 5 prints which part of GT the selected formula does not forbid, and the two causes
#   of a miss (the selection, the policy player), with the files that diagnose each.
#
# ## Exercises

# %% [markdown] tags=["exercise"]
# **Exercise 1 (why this round?).** Recompute Eq. (13)'s errors from the rounds' policies
# (`ilcl_lite.ilcl.expert_action_error` with the run's `select_samples`, seeded as the game
# seeded round k: `round_seed(result.seed, k)`), then its choice and the margin to the
# runner-up. Find the round whose policy violates GT least (the VR column, which ILCL cannot
# see). Do they agree? If not, split both rounds' errors by quarter of the horizon
# (`actions_on_demos`): where does the lowest-VR round lose, and what does the imitation error
# reward there that GT does not ask for?

# %% tags=["solution"]
from ilcl_lite.ilcl import actions_on_demos, expert_action_error, round_seed  # noqa: E402

n_draws = result.config.select_samples
errors = np.array([expert_action_error(r.policy, demos, n_draws, seed=round_seed(result.seed, r.k))
                   for r in result.rounds])
assert np.allclose(errors, [r.action_error for r in result.rounds], rtol=0, atol=1e-9)
chosen = int(np.argmin(errors))
assert chosen == result.selected and np.all(errors[chosen] <= errors)
order = np.argsort(errors)
runner_up = int(order[1]) if len(order) > 1 else None
vrs = np.array([h["VR"] for h in result.history])
least_vr = int(np.argmin(vrs))
assert vrs[chosen] == result.metrics["train"].vr
print(f"Eq. (13) picks round {chosen} (error {errors[chosen]:.4f})"
      + (f"; runner-up round {runner_up} at {errors[runner_up]:.4f} "
         f"(+{errors[runner_up] - errors[chosen]:.4f})" if runner_up is not None else ""))
print(f"lowest GT VR: round {least_vr} ({vrs[least_vr]:.1f}%); the chosen round has "
      f"{vrs[chosen]:.1f}% -> " + ("they agree" if least_vr == chosen else "they differ"))
for k in dict.fromkeys((chosen, least_vr)):
    drawn, _ = actions_on_demos(result.rounds[k].policy, demos, n_draws,
                                seed=round_seed(result.seed, k))
    per_step = np.linalg.norm(drawn - np.asarray(demos.actions)[None], axis=-1).mean((0, 1))
    assert np.isclose(per_step.mean(), errors[k])          # the same error, step by step
    print(f"round {k}: error per quarter of the horizon "
          + " ".join(f"{q.mean():.4f}" for q in np.array_split(per_step, 4)))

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
