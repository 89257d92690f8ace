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
# # 07 — Transfer: the learned constraint in unseen environments
#
# *Unit 7 of the course ([COURSE.md](../COURSE.md)).*
#
# - **Goals:** explain why a constraint can transfer where a policy cannot; run the paper's test
#   protocol (a fresh Logic-CRL policy per novel environment, scored against GT there); compare
#   the learned formula with Table I's on the same test environment.
# - **Prerequisites:** units 5 and 6; the idea of transferable constraints (Jang et al. 2023,
#   "Inverse constraint learning and generalization by transferable reward decomposition").
# - **Paper:** sections V-A 1 (the test environments), V-B (test protocol), VI-A.
# - **Run time (2 shared cores, see COURSE.md):** quick 46 s at load 2-3 with the quick run in
#   `runs/quick/` (+225 s the first time); full with `cached=True` 37 s at load 3 (the shipped run
#   loads with its 10 transfers); both `make notebook` wall times, commit 94ff676; full with
#   `cached=False` as 06.

# %% [markdown]
# A policy is tied to the workspace it was trained in; a *constraint* is not. The paper's test
# (section V-B) takes the constraint ILCL learned in the training layouts, trains a fresh
# Logic-CRL policy under it in each novel environment — a 1.5x larger workspace, 1–3 regions
# per colour of random sizes, horizon $T = 50$ — and scores that policy against the ground
# truth there. No demonstrations exist in the test environments.

# %% tags=["parameters"]
# quick=True (what CI runs): the quick run's constraint, one test environment, a short training.
# quick=False: the cached paper-budget run and its shipped transfers (cached=True; a live run at
# the class budget when none is shipped), or a live run at `budget` (cached=False; "paper").
quick = False
cached = True
budget = None
seed = 0
task = "navigation-gt1"

# %%
import gymnasium as gym
import matplotlib.pyplot as plt
import numpy as np

from ilcl_lite.course import lesson_run
from ilcl_lite.envs.navigation import red_after_green
from ilcl_lite.harness import n_test_envs, score
from ilcl_lite.logic import pretty, robustness, threshold
from ilcl_lite.metrics import conjuncts, gt_misses
from ilcl_lite.rl import Policy
from ilcl_lite.task_specs import get_task
from ilcl_lite.viz import draw_navigation

spec = get_task(task)
names = spec.feature_names
phi_gt = spec.gt_formula()
run = lesson_run(task, quick=quick, cached=cached, budget=budget, seed=seed,
                 progress=not quick)
result, run_dir, budget = run.result, run.folder, run.budget
print("learned:", pretty(result.formula, names))
print("GT:     ", pretty(phi_gt, names))

# %% [markdown]
# ## 1. The test environments
# Ten fixed novel layouts (`variant=0..9`); starts and goals still vary per episode. The dashed
# rings are GT's distances, drawn around every region of the colour.

# %%
print(f"{n_test_envs(task)} test environments; the first five:")
fig, axes = plt.subplots(1, 5, figsize=(13, 2.8))
for v, ax in enumerate(axes):
    env = gym.make(spec.env_id, split="test", variant=v)
    obs, _ = env.reset(seed=0)                   # draw the start state only
    draw_navigation(ax, task, 0, obs[None], split="test", variant=v, title=f"test env {v}")
fig.tight_layout()
plt.show()

# %% [markdown]
# ## 2. The train policy in the test environments
# The selected policy, trained in the small workspace, run as is in the test environments.

# %%
zero_shot = [score(result.policy, task, split="test", variant=v, n=50) for v in range(2)]
for v, m in enumerate(zero_shot):
    print(f"train policy in test env {v}: VR {m.vr:5.1f}%  REW {m.rew:.3f}  TR {m.tr:.4f}")

# %% [markdown]
# ## 3. A fresh policy under the learned constraint
# `result.transfer` trains a fresh Logic-CRL policy under the learned formula in each test
# environment (the budget's number of them) and scores it under GT. Finished environments are
# kept in `run_dir/transfer/`, so a second run only scores. A cached run ships its transfers
# (`result.transfer_result`): nothing is trained here then.

# %%
if run.source == "cached":
    tr = result.transfer_result
    print(f"transfers shipped with the {run.label}:")
else:
    tr = result.transfer(out_dir=run_dir, progress=not quick)
for v, m in tr["per_env"].items():
    print(f"test env {v}: VR {m.vr:5.1f}%  REW {m.rew:.3f}  TR {m.tr:.4f}  (n={m.n})")
m = tr["mean"]
print(f"mean over {len(tr['per_env'])} env(s): VR {m.vr:.1f}%  REW {m.rew:.3f}  TR {m.tr:.4f}")

# %% [markdown]
# Does the constraint transfer better than the policy? Computed on the environments both
# sections scored:

# %%
common = [v for v in range(len(zero_shot)) if v in tr["per_env"]]
for v in common:
    zs, fr = zero_shot[v], tr["per_env"][v]
    verdict = ("the fresh policy under the learned constraint violates GT less"
               if fr.vr < zs.vr else "the fresh policy does not violate GT less")
    print(f"test env {v}: train policy VR {zs.vr:.1f}%, fresh policy under the learned "
          f"constraint VR {fr.vr:.1f}% -> {verdict}.")
if not common:
    print("no test environment was scored by both sections")
v0 = next(iter(tr["per_env"]))
own = Policy.load(run_dir / "transfer" / f"test_{v0}.pt").sample(50, seed=6000, split="test",
                                                                  variant=v0)
own_vr = 100 * np.mean(own.rho <= 0)          # rho: robustness of the policy's own formula
print(f"In test env {v0} the fresh policy violates the formula it was trained under in "
      f"{own_vr:.0f}% of 50 episodes (GT: {tr['per_env'][v0].vr:.0f}%).")
same = pretty(result.formula, names) == pretty(phi_gt, names)
if m.vr > 20:
    print(f"At the {budget} budget the transferred policies violate GT in {m.vr:.0f}% of test "
          f"episodes on average: the learned constraint is {'GT' if same else 'not GT'}"
          + (", and the fresh policy does not even keep its own constraint" if own_vr > 10
             else "") + ".")

# %% [markdown]
# Which part of GT the transferred formula lacks, counted on those 50 episodes of the fresh
# policy in the first test environment: GT is the conjunction of the two rules it prints; for
# each, the share of episodes the learned formula accepts and the rule rejects, and the accepted
# episodes within GT's distance of red after green (GT keeps away from red all the time).

# %%
r_thr = threshold(phi_gt, "pR_dist", ">", names)
miss = gt_misses(result.formula, phi_gt, own.states, names)
assert np.array_equal(miss["accepted_mask"], own.rho > 0)   # its own formula is the learned one
print("GT features the transferred formula never reads:", ", ".join(miss["unread"]) or "none")
for c, share in miss["conjuncts"].items():
    print(f"test env {v0}, accepted by it but violating {c}: {share:.0%}")
late = miss["accepted_mask"] & red_after_green(own.states, phi_gt)
print(f"test env {v0}, accepted and within {r_thr} of red after green: {late.mean():.0%}")

# %% [markdown]
# What the formula does not forbid, the fresh policy in a larger workspace is free to do, so a
# formula that misses part of GT transfers that miss. Where the misses come from:
#
# - `benchmarks/results/table1.md`: the paper-budget runs of 3 seeds (the cached run is seed 1),
#   their test VR / REW columns, the transfer per test environment, and the closing note;
# - `benchmarks/diagnostics/results/action_error_navigation-gt1.md`: why Eq. (13) picks the
#   round it picks (unit 6, section 5 prints it for this run);
# - `benchmarks/diagnostics/results/round_policies.md`: the cached run's round policies after
#   green, under the formula of GT's shape too;
# - `benchmarks/results/crl_navigation.md`: Logic-CRL under GT itself at one round's budget and
#   beyond, the policy player's own limit.

# %% [markdown]
# ## 4. Transferred policies at work
# Episodes of the fresh policy of the first test environment, coloured by automaton state.

# %%
v = next(iter(tr["per_env"]))
fresh = Policy.load(run_dir / "transfer" / f"test_{v}.pt")
ro = fresh.sample(4, seed=6000, num_envs=4, split="test", variant=v)
fig, axes = plt.subplots(1, 4, figsize=(10.4, 2.8))
for i, ax in enumerate(axes):
    draw_navigation(ax, task, 6000 + i, ro.states[i], q=ro.q[i], n_states=fresh.dfa.n_states,
                    split="test", variant=v,
                    title=f"GT rho {robustness(phi_gt, ro.states[i]):+.2f}")
fig.tight_layout()
plt.show()

# %% [markdown]
# ## Summary
# - The test protocol trains a *fresh* policy under the learned formula in each novel
#   environment: the formula, not the policy, is what ILCL transfers.
# - A transferred policy can only be as good as the formula (does it mean GT?) and the training
#   budget (does the policy learn the formula it is given?); this page prints both.
#
# ## Exercises

# %% [markdown] tags=["exercise"]
# **Exercise 1 (transfer Table I's formula).** Train, in the first test environment and with a
# tiny budget (2000 env steps, the same seed), one fresh policy under GT's formula (Table I's
# ground-truth column) and one under the learned formula, and score both against GT. Recompute
# each VR from the episodes `score` draws (`policy.sample(50, seed=harness.EVAL_SEED, ...)`)
# and split it by GT's conjuncts. Which gap do you measure: the formula's, or the budget's?
# What would you need to run to tell them apart?

# %% tags=["solution"]
from dataclasses import replace  # noqa: E402

from ilcl_lite.harness import EVAL_SEED  # noqa: E402
from ilcl_lite.rl import train  # noqa: E402

tiny = replace(result.config.transfer_crl, total_steps=2_000, progress=False)
env_kwargs = {"split": "test", "variant": v}
pair = train(spec.env_id, [result.formula, phi_gt], tiny, seed=[seed, seed],
             env_kwargs=env_kwargs)
scores = {}
for label, pol, phi in (("learned", pair[0], result.formula), ("Table I (GT)", pair[1], phi_gt)):
    assert pretty(pol.phi, names) == pretty(phi, names)
    mm = scores[label] = score(pol, task, split="test", variant=v, n=50)
    eps = pol.sample(50, seed=EVAL_SEED, **env_kwargs)           # the episodes score drew
    broken = np.stack([robustness(c, eps.states) <= 0                # (conjunct, episode)
                       for c in conjuncts(phi_gt)])
    assert np.isclose(mm.vr, 100 * np.mean(robustness(phi_gt, eps.states) <= 0))
    assert np.isclose(mm.vr, 100 * np.mean(broken.any(0)))   # GT fails iff a conjunct fails
    assert np.isclose(mm.vr_own, 100 * np.mean(eps.rho <= 0)) and mm.n == 50
    print(f"{label:13s} formula, 2000 steps, test env {v}: VR {mm.vr:5.1f}%  REW {mm.rew:.3f}; "
          + ", ".join(f"{pretty(c, names)} broken in {b.mean():.0%}"
                      for c, b in zip(conjuncts(phi_gt), broken)))
d = scores["learned"].vr - scores["Table I (GT)"].vr
print(f"learned minus GT-trained VR: {d:+.1f} points -> "
      + ("the GT-trained policy violates at least as often: at this budget the gap is the budget's"
         if d <= 0 else "the learned formula's policy violates more; only a budget at which "
         "the GT-trained policy keeps GT would tell how much of that is the formula's"))

# %% [markdown] tags=["exercise"]
# **Exercise 2 (no training: the formulas on the expert).** Roll out the scripted expert (it is
# written for GT) in the first test environment from 10 starts and count how many of its
# episodes GT and the learned formula accept. If the learned formula rejected an expert episode,
# what would a fresh policy under it be forbidden to do?

# %% tags=["solution"]
from ilcl_lite.envs import make_expert, rollout  # noqa: E402
from ilcl_lite.logic import to_dfa  # noqa: E402

test_env = gym.make(spec.env_id, split="test", variant=v)
expert_states = np.stack([rollout(test_env, make_expert(task), s).states for s in range(10)])
acc_gt = robustness(phi_gt, expert_states) > 0
acc_learned = robustness(result.formula, expert_states) > 0
print(f"test env {v}: GT accepts {acc_gt.sum()}/10 expert episodes, the learned formula "
      f"{acc_learned.sum()}/10")
assert np.array_equal(to_dfa(result.formula).accepts(expert_states), acc_learned)
