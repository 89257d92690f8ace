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
# *Unit 0 of the course ([COURSE.md](../COURSE.md)): the whole story on one page.*
#
# - **Goals:** say what ILCL takes in (demonstrations, a reward) and gives back (a pTLTL formula
#   and a policy); run the game; read its round table (VR, REW, Eq. 13 error); judge a learned
#   constraint by scoring its policy against the ground truth.
# - **Prerequisites:** Python and numpy; RL basics (Spinning Up, "Key concepts in RL",
#   https://spinningup.openai.com/en/latest/spinningup/rl_intro.html); the rest is explained in
#   units 1-7.
# - **Paper:** the abstract, sections IV-A (the game, Eqs. 3-5), IV-C (Eq. 13), V-B (metrics).
# - **Run time (2 shared cores, see COURSE.md):** quick 100 s at load 2-3 with the quick ILCL run in
#   `runs/quick/` (+225 s the first time, which computes it; commit 623771e); full with
#   `cached=True` 469 s at load 2 (the shipped paper-budget run loads in seconds, then the 60k-step
#   policy trained under GT for comparison takes 450 s); both `make notebook` wall times; full with
#   `cached=False` hours: the paper-budget run of 3 seeds in lockstep took 1.8-2.0 h of one core per
#   seed, rounds and transfers (`benchmarks/results/table1.md`).

# %% [markdown]
# ILCL (Inverse Logic-Constraint Learning, RA-L 2025) watches an expert that obeys an *unknown*
# temporal rule and tries to recover the rule as a pTLTL formula. It plays a two-player game:
#
# - the **policy player** (Logic-CRL) trains the best-reward policy allowed by the current
#   constraint — at first no constraint at all, so it runs straight to the goal;
# - the **constraint player** (GA-TL-Mining) finds the formula that every demonstration satisfies
#   but the policies found so far violate.
#
# Each round rules out another shortcut; the aim is a policy that behaves like the expert and a
# formula that explains why. Whether this run gets there is printed in section 3, from the run.
# The page runs the game on **Navigation-GT1** (always keep away from red; keep away from blue
# until you have visited green). The notebooks 01–08 explain every piece; 06 and 07 look closer
# at the rounds and at the transfer to new environments.

# %% tags=["parameters"]
# quick=True (what CI and `make demo` run): a live run at the quick budget (2 rounds, short
# trainings), with the cached paper-budget run beside it. quick=False with cached=True shows the
# paper-budget run shipped in ilcl_lite/data/cached/ (if none is shipped: a live run at the
# `budget`, default "class", <= 20 min); cached=False trains live at `budget` (default "paper",
# hours). The unit card gives the measured times.
quick = False
cached = True
budget = None
seed = 0
task = "navigation-gt1"

# %%
from dataclasses import replace

import matplotlib.pyplot as plt
import numpy as np

from ilcl_lite.course import cached_run, lesson_run, show_recording
from ilcl_lite.data import load_demos
from ilcl_lite.envs.navigation import red_after_green
from ilcl_lite.harness import score
from ilcl_lite.logic import pretty, robustness, threshold
from ilcl_lite.metrics import gt_misses
from ilcl_lite.rl import train
from ilcl_lite.task_specs import get_task
from ilcl_lite.viz import draw_dfa, draw_navigation, log_trajectories

progress = not quick          # bars (widgets in JupyterLab) for the long runs only
spec = get_task(task)
names = spec.feature_names
demos = load_demos(task)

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
# `lesson_run` plays it with `ilcl_lite.ilcl.learn`, which runs the rounds and writes each
# finished round to the run folder (run it again, or `python -m ilcl_lite learn --resume`, and
# finished rounds are loaded instead of recomputed) -- or, at full parameters, loads the
# paper-budget run shipped with the package. The line it prints says which one you see.
# Round 0 is the reward-only policy; round $k$ mines $\phi_k$ and trains a policy under it.

# %%
run = lesson_run(task, quick=quick, cached=cached, budget=budget, seed=seed, progress=progress)
result = run.result
print(f"{'round':>5s}  {'VR':>6s} {'REW':>6s}  {'Eq.13 err':>9s}  formula")
for h in result.history:
    print(f"{h['round']:5d}  {h['VR']:5.1f}% {h['REW']:6.3f}  {h['action_error']:9.4f}  "
          f"{h['formula_unicode']}")
print(f"selected round {result.selected} (closest to the expert's actions, Eq. 13)")

# %% [markdown]
# ## 3. The learned constraint next to the ground truth
# To see what the learned formula is worth, we compare its policy with a Logic-CRL policy
# trained under the true GT1 formula at the same budget (the run's Logic-CRL settings). Both are
# scored against **GT**: VR is the share of episodes violating GT, REW the reward relative to the
# expert, TR how deep the violations go.

# %%
phi_gt = spec.gt_formula()
cfg = result.config
gt_policy = train(spec.env_id, phi_gt, replace(cfg.crl, progress=progress), demos=demos,
                  seed=seed)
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
# The verdict on this run, printed from the numbers above (the expert's VR is 0% by
# construction: every demonstration satisfies GT):

# %%
learned_m, gt_m = rows["learned constraint"], rows["GT constraint"]
same = pretty(result.formula, names) == pretty(phi_gt, names)
print(f"In the {run.label} ILCL selected round {result.selected}: "
      f"{'the GT formula itself' if same else 'a formula that differs from GT'}.")
print(f"Its policy violates GT in {learned_m.vr:.1f}% of episodes at REW {learned_m.rew:.2f} "
      + ("(the expert: 0%): it behaves like the expert." if learned_m.vr <= 10 else
         "(the expert: 0%): it does not yet behave like the expert.")
      + f" The policy trained under GT itself at this budget violates in {gt_m.vr:.1f}%.")
if gt_m.vr > 10:
    print("Part of the gap is the policy player's budget, not the formula: even the true "
          "constraint is not learned to 10% here.")

# %% [markdown]
# What the learned formula fails to forbid, on 100 episodes of the selected policy: GT is the
# conjunction of the two rules it prints; for each, the share of episodes the learned formula
# accepts and the rule rejects, and the accepted episodes within GT's distance of red after
# green (GT keeps away from red for the whole episode). Then the selection: the round with the
# lowest GT VR, which ILCL cannot see, and its Eq. (13) error.

# %%
r_thr = threshold(phi_gt, "pR_dist", ">", names)


def misses(formula, policy, label):
    """Print what `formula` fails to forbid on 100 episodes of `policy`."""
    check = policy.sample(100, seed=8000).states
    miss = gt_misses(formula, phi_gt, check, names)
    print(f"{label}: GT features its formula never reads: {', '.join(miss['unread']) or 'none'}")
    for c, share in miss["conjuncts"].items():
        print(f"  accepted by it, violating {c}: {share:.0%}")
    late = miss["accepted_mask"] & red_after_green(check, phi_gt)
    print(f"  accepted, and within {r_thr} of red after green: {late.mean():.0%}")


misses(result.formula, result.policy, f"the {run.label}")
low = int(np.argmin([h["VR"] for h in result.history]))
h_low, h_sel = result.history[low], result.history[result.selected]
print(f"lowest GT VR: round {low} ({h_low['VR']:.1f}%, {h_low['formula_unicode']}), Eq. (13) "
      f"error {h_low['action_error']:.4f} against the selected round's "
      f"{h_sel['action_error']:.4f}" + (" (the same round)" if low == result.selected else ""))

# %% [markdown]
# Why a run misses part of GT, each cause measured in a benchmark file (unit 6 prints them for
# this run round by round):
#
# - the selection: Eq. (13) ranks the rounds by imitation error, not by GT;
#   `benchmarks/diagnostics/results/action_error_navigation-gt1.md` takes the paper-budget
#   seeds' errors apart, round by round, to show where a one-conjunct round acts more like the
#   expert than the round of GT's shape;
# - the policy player: `benchmarks/results/crl_navigation.md` measures Logic-CRL trained under
#   GT itself at one round's budget and beyond (the line "policy trained under GT itself" above
#   is this run's), and `benchmarks/diagnostics/results/round_policies.md` follows the cached
#   run's round policies after green (how many GT-satisfying episodes stall short of the goal,
#   and what is in their way);
# - `benchmarks/results/table1.md`: the paper-budget runs of 3 seeds, their rounds and transfers,
#   and the closing note that ties these together.

# %% [markdown]
# ## 3b. Beside it: the paper-budget run
# A live quick run takes minutes; the paper's budget (5 rounds of 60k-step trainings, 1000
# evaluation episodes) takes hours on 2 cores. The package ships one finished paper-budget run
# (`ilcl_lite.course.cached_run`), so here are the two side by side, each labelled for what it
# is: both scored against GT on the train split by their own run (quick: 100 episodes, paper:
# 1000).

# %%
paper = cached_run(task) if run.source == "live" else None
if run.source == "cached":
    print("the run above is the cached paper-budget run itself")
elif paper is None:
    print(f"no cached paper-budget run of {task} is shipped with this version yet "
          f"(ilcl_lite/data/cached/{task}/); only the {run.label} is shown")
else:
    side = {f"live {run.budget} run": result, "cached paper run": paper}
    print(f"{'':18s} {'VR [%]':>7s} {'REW':>6s} {'TR':>7s}  formula")
    for label, r in side.items():
        m = r.metrics["train"]
        print(f"{label:18s} {m.vr:7.1f} {m.rew:6.3f} {m.tr:7.4f}  {pretty(r.formula, names)}")
    if paper.transfer_result is not None:
        m = paper.transfer_result["mean"]
        print(f"cached paper run, test split ({len(paper.transfer_result['per_env'])} novel "
              f"environments): VR {m.vr:.1f}%  REW {m.rew:.3f}  TR {m.tr:.4f}")
    print(f"cached: {paper.extra['cached']['command']} (commit {paper.extra['cached']['commit']},"
          f" {paper.extra['cached']['wall_s'] / 60:.0f} min)")
    misses(paper.formula, paper.policy, "cached paper run")       # as in section 3
    fig, axes = plt.subplots(2, 4, figsize=(10.4, 5.6))
    for row, (label, r) in zip(axes, side.items()):
        ro_side = r.policy.sample(4, seed=3000, num_envs=4)
        for i, ax in enumerate(row):
            draw_navigation(ax, task, 3000 + i, ro_side.states[i], q=ro_side.q[i],
                            n_states=r.policy.dfa.n_states,
                            title=f"{label}: GT rho {robustness(phi_gt, ro_side.states[i]):+.2f}")
    fig.tight_layout()
    plt.show()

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
# The same episodes with the automaton state and the robustness of every subformula over time,
# in a rerun recording (`rerun runs/00_quickstart.rrd`; inline below when JupyterLab has
# `rerun-sdk[notebook]`), and as a static figure of its two main tracks.

# %%
path = log_trajectories("runs/00_quickstart.rrd", ro.states, result.formula, names=names)
fig = show_recording(path, ro.states, result.formula, names=names)

# %% [markdown]
# ## Summary
# - ILCL alternates mining a formula that the demonstrations satisfy and the learner's
#   trajectories violate (unit 4) with training a policy under it (unit 5); Eq. (13) picks the
#   round whose policy acts most like the expert (unit 6).
# - A learned formula is judged by its policy's VR / REW / TR against GT, next to a policy trained
#   under GT itself at the same budget, which separates the constraint from the training budget.
# - The learned constraint, not the policy, is what transfers to new environments (unit 7).
#
# ## Exercises

# %% [markdown] tags=["exercise"]
# **Exercise 1 (what the formula misses).** Sample 20 episodes of the selected policy
# (`policy.sample(20, seed=7000)`) and sort them into the four cells "satisfies / violates the
# learned formula" x "satisfies / violates GT". Which cell holds what the learned formula fails
# to forbid? Which cell would be empty if the learned formula implied GT?

# %% tags=["solution"]
episodes = policy.sample(20, seed=7000)
ok_learned = robustness(result.formula, episodes.states) > 0
ok_gt = robustness(phi_gt, episodes.states) > 0
table = {(a, b): int(np.sum((ok_learned == a) & (ok_gt == b)))
         for a in (True, False) for b in (True, False)}
print(f"{'':22s} {'GT ok':>6s} {'GT violated':>12s}")
for a in (True, False):
    print(f"{'learned ok' if a else 'learned violated':22s} {table[a, True]:6d} "
          f"{table[a, False]:12d}")
print(f"missed by the learned formula (learned ok, GT violated): {table[True, False]}")
assert sum(table.values()) == 20
# a rollout carries the robustness of the formula its policy was trained under
assert np.array_equal(episodes.rho > 0, robustness(policy.phi, episodes.states) > 0)

# %% [markdown] tags=["exercise"]
# **Exercise 2 (the tightest demonstration).** Every formula the constraint player returns must
# accept all demonstrations (Eq. 6 is 0 otherwise). Find the demonstration with the smallest
# robustness under the learned formula and draw it: what part of its path sets the margin?

# %% tags=["solution"]
rho_demos = robustness(result.formula, demos.states)
tight = int(np.argmin(rho_demos))
print(f"demo {tight} has the smallest margin, rho = {rho_demos[tight]:+.4f}")
assert rho_demos.min() > 0
fig, ax = plt.subplots(figsize=(3, 3))
draw_navigation(ax, task, int(demos.seeds[tight]), demos.states[tight],
                title=f"demo {tight}: rho(learned) {rho_demos[tight]:+.3f}")
plt.show()
