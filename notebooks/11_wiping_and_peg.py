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
# # 11 — ILCL on wiping and peg-in-shallow-hole
#
# *Unit 11 of the course ([COURSE.md](../COURSE.md)).*
#
# - **Goals:** run the same game as on navigation (units 0 and 6) on the two manipulation tasks
#   of the paper; read a learned formula over force and contact features next to Table I's;
#   tell, from the verdicts on a probe set, which part of GT a run recovered; put a live run next
#   to the cached paper-budget run of the same task.
# - **Prerequisites:** units 3 (the wiping task), 6 (the rounds) and 8 (the peg task, its
#   formula read on a finite trace: [08_peg_in_shallow_hole.py](08_peg_in_shallow_hole.py)).
# - **Paper:** sections V-A 2 (wiping) and V-A 3 (peg-in-shallow-hole), Table I, VI-A.
# - **Run time (2 shared cores, see COURSE.md):** quick 54 s at load 2 (commit 623771e); full 477 s
#   at load 2-3 (commit e8e84cd; ILCL's quick preset live on both tasks side by side,
#   `course.live_runs`, the cached paper runs only load); `budget="class"` 587 s with nothing else
#   running (commit 68cd02c; 1230 s at load 3 beside a study training, 1270 s one task after the
#   other at load 2). Each is `make notebook`'s wall time, the kernel's start included.

# %% [markdown]
# Unit 8 read the peg formula by hand; unit 3 showed the wiping task. Here ILCL has to find
# those formulas from the demonstrations alone. Both rules are temporal in a way a state cost
# cannot express: wiping asks to *touch the board gently before pressing* (`f_c < 0.05 U ...`)
# and then to keep pressing while the sponge is in the middle band; peg asks for a *tilt first*
# (`F pth > 34.88 ...`) and a pivot that keeps the grasp. Mining sees only the features GT
# uses (`dims="gt"`, the paper's rule), so a learned formula speaks the same language as GT;
# whether it says the same thing is what the verdicts below check.

# %% tags=["parameters"]
# quick=True (what CI runs): a one-round game of 1000-step trainings per task, live (a smoke
# run). quick=False: ILCL's preset `budget` live on each task ("quick", "class" or "paper",
# `ilcl_lite.ilcl.PRESETS`; resumed from its run folder, runs/<budget>/<task>/<seed>/ below
# the paper budget). The unit card gives the measured run times.
# cached=True: show the paper-budget run shipped with the package beside it, if there is one.
quick = False
budget = "quick"                # ILCL's preset when quick is false
cached = True
seed = 0
tasks = ("wiping", "peg")

# %%
import matplotlib.pyplot as plt
import numpy as np

from ilcl_lite.course import cached_run, live_runs
from ilcl_lite.data import load_demos, load_unconstrained
from ilcl_lite.ilcl import learn, oracle_selection
from ilcl_lite.logic import pretty, robustness
from ilcl_lite.task_specs import get_task

TINY = {"rounds": 1, "n_learner": 20, "n_eval": 20, "select_samples": 2,
        "reward_only_steps": 1000, "mining": {"n_random": 20, "max_generations": 1},
        "crl": {"total_steps": 1000, "learning_starts": 500},
        "transfer_crl": {"total_steps": 1000, "learning_starts": 500}}
"""The quick parameters' game: a smoke run per task, not a learning budget."""
specs = {t: get_task(t) for t in tasks}
demos = {t: load_demos(t) for t in tasks}
unconstrained = {t: load_unconstrained(t) for t in tasks}

# %% [markdown]
# ## 1. The two tasks and their ground truth
# The demonstrations satisfy GT by construction; the unconstrained rollouts (the expert's
# goal-seeking policy with the rule ignored) are the first negatives mining sees.

# %%
for t, spec in specs.items():
    phi_gt = spec.gt_formula()
    d, u = demos[t], unconstrained[t]
    print(f"{t}: {len(d.states)} demonstrations, T = {spec.horizon_train}, "
          f"{spec.state_dim} features")
    print(f"  GT: {pretty(phi_gt, spec.feature_names)}")
    print(f"  GT accepts {np.mean(robustness(phi_gt, d.states) > 0):.0%} of the demonstrations "
          f"and {np.mean(robustness(phi_gt, u.states) > 0):.0%} of {len(u.states)} "
          f"unconstrained rollouts")

# %% [markdown]
# ## 2. A live game on each task
# `learn` plays the rounds exactly as on navigation. At quick parameters the trainings are far
# too short to learn either task (a smoke run: it shows the machinery, not the outcome); at full
# parameters the live run is ILCL's preset `budget` (the quick one unless you change it), the
# two tasks trained side by side, one core each (`live_runs`), and the cached paper-budget run
# of section 4 shows what the paper's budget gets.

# %%
if quick:
    live = {t: learn(t, budget="quick", seed=seed, config=TINY, progress=False) for t in tasks}
    labels = dict.fromkeys(tasks, "live smoke run (1 round, 1000-step trainings)")
else:
    runs = live_runs(tasks, budget, seed)
    live = {t: run.result for t, run in runs.items()}
    labels = {t: run.label for t, run in runs.items()}
for t, r in live.items():
    print(f"{t}: {labels[t]}, its rounds {sum(h['seconds'] for h in r.history):.0f} s")
    print(f"  {'k':>2s} {'fitness':>7s} {'VR':>6s} {'REW':>6s} {'err':>7s}  phi_k")
    for h in r.history:
        fit = "   -   " if h["round"] == 0 else f"{h['fitness']:7.3f}"
        print(f"  {h['round']:2d} {fit} {h['VR']:5.1f}% {h['REW']:6.3f} "
              f"{h['action_error']:7.4f}  {h['formula_unicode']}")
    print(f"  selected round {r.selected} (Eq. 13)\n")

# %% [markdown]
# ## 3. The learned formula next to GT, by verdicts
# Two formulas can differ in text and agree on every trajectory that matters, so we compare
# their verdicts on a probe set: the demonstrations, the unconstrained rollouts and 20 episodes
# of every round's policy. "Allows what GT forbids" is what the learned constraint misses;
# "forbids what GT allows" is where it is stricter than the rule.


# %%
def verdicts(result, t: str) -> dict:
    """Counts of the learned formula's verdicts against GT's on the probe set of task t."""
    phi_gt = specs[t].gt_formula()
    probes = [demos[t].states, unconstrained[t].states]
    probes += [rd.policy.sample(20, seed=7000 + rd.k, deterministic=False).states
               for rd in result.rounds]
    states = np.concatenate(probes)
    gt_ok = np.atleast_1d(robustness(phi_gt, states)) > 0
    ok = np.atleast_1d(robustness(result.formula, states)) > 0
    return {"n": len(states), "agree": float(np.mean(ok == gt_ok)),
            "misses": int(np.sum(ok & ~gt_ok)), "stricter": int(np.sum(~ok & gt_ok))}


def report(result, t: str, label: str) -> dict:
    v = verdicts(result, t)
    m = result.metrics["train"]
    names = specs[t].feature_names
    print(f"{t}, {label}: {pretty(result.formula, names)}")
    print(f"  train split: VR {m.vr:.1f}%  REW {m.rew:.3f}  TR {m.tr:.4f}  (n={m.n})")
    print(f"  verdicts agree with GT on {100 * v['agree']:.1f}% of {v['n']} probe trajectories; "
          f"it allows {v['misses']} that GT forbids and forbids {v['stricter']} that GT allows")
    if v["agree"] == 1.0:
        print("  -> on this probe set the learned formula is GT")
    elif v["misses"] > v["stricter"]:
        print("  -> it misses part of GT: its policy may do what the rule forbids")
    else:
        print("  -> it is mostly stricter than GT: it forbids behaviour the rule allows")
    return v


live_verdicts = {t: report(live[t], t, "live run") for t in tasks}

# %% [markdown]
# ## 4. The cached paper-budget runs
# A paper-budget run on these tasks takes hours on 2 cores; the package ships finished ones
# (`ilcl_lite.course.cached_run`). Each is labelled with where it came from; its test-split
# numbers are its shipped transfers (a fresh Logic-CRL policy per novel environment).

# %%
paper = {t: cached_run(t) if cached else None for t in tasks}
for t in tasks:
    r = paper[t]
    if not cached:
        print(f"{t}: cached=False, no cached run shown")
    elif r is None:
        print(f"{t}: no cached paper-budget run is shipped with this version yet "
              f"(ilcl_lite/data/cached/{t}/); only the live run above is shown")
    else:
        info = r.extra["cached"]
        report(r, t, f"cached paper-budget run ({info['command']}, commit {info['commit']}, "
                     f"{info['wall_s'] / 60:.0f} min)")
        if r.transfer_result is not None:
            m = r.transfer_result["mean"]
            print(f"  test split ({len(r.transfer_result['per_env'])} of {info['test_envs']} "
                  f"novel environments): VR {m.vr:.1f}%  REW {m.rew:.3f}  TR {m.tr:.4f}")

# %% [markdown]
# ### Which round Eq. (13) picked, and which it passed over
# Eq. (13) returns the round whose policy's actions are closest to the expert's in the expert's
# states; Table I's protocol (the "oracle", it reads GT) returns the round with the lowest GT
# VR. Where the two differ, the cached run shows what the user-facing rule misses. The
# per-round, per-phase breakdown of the action errors is in
# `benchmarks/diagnostics/results/action_error_<task>.md` (where one was measured) and the
# explanation in the closing note of `benchmarks/results/table1.md`.

# %%
for t in tasks:
    r = paper[t]
    if r is None:
        continue
    best = oracle_selection(r)
    print(f"{t} (cached): k    VR     REW   action error  phi_k")
    for h in r.history:
        mark = "".join(m for m, k in (("  <- Eq. (13)", r.selected), ("  <- lowest VR", best.round))
                       if h["round"] == k)
        print(f"  {h['round']:2d} {h['VR']:5.1f}% {h['REW']:6.3f} {h['action_error']:9.4f}     "
              f"{h['formula_unicode']}{mark}")
    chosen = r.history[r.selected]
    if best.round == r.selected:
        print(f"  Eq. (13) picked the lowest-VR round {best.round} itself\n")
    else:
        print(f"  Eq. (13) picked round {r.selected} (VR {chosen['VR']:.1f}%), not round "
              f"{best.round} (VR {best.metrics.vr:.1f}%): the action error of round "
              f"{best.round}'s policy is {r.history[best.round]['action_error']:.4f} against "
              f"{chosen['action_error']:.4f}\n")

# %% [markdown]
# ## 5. What the policies do with the features GT is about
# For each task, the features GT's atoms read, over time: the demonstrations (grey), the
# selected live policy (orange) and, when shipped, the cached paper-budget policy (blue).

# %%
for t in tasks:
    spec = specs[t]
    idx = sorted({a.index for a in spec.gt_formula().atoms})
    fig, axes = plt.subplots(1, len(idx), figsize=(3.2 * len(idx), 2.6), squeeze=False)
    runs = {"live": live[t], **({"cached paper": paper[t]} if paper[t] is not None else {})}
    rollouts = {k: r.policy.sample(5, seed=8000).states for k, r in runs.items()}
    colours = {"live": "tab:orange", "cached paper": "tab:blue"}
    for ax, j in zip(axes[0], idx):
        ax.plot(demos[t].states[:10, :, j].T, color="0.6", lw=0.8)
        for k, st in rollouts.items():
            ax.plot(st[:, :, j].T, color=colours[k], lw=1)
        ax.set(title=f"{t}: {spec.feature_names[j]}", xlabel="step t")
    fig.tight_layout()
    plt.show()
print("grey: demonstrations; orange: live policy; blue: cached paper-budget policy (if shipped)")

# %% [markdown]
# ## Summary
# - The game needs nothing task-specific: the same `learn` call mines formulas over force and
#   contact features and trains Logic-CRL policies under them.
# - Whether a learned formula is GT is a question about trajectories: the verdicts on a probe
#   set say where it is looser (misses part of GT) or stricter than the rule.
# - A live run (a one-round smoke run at quick parameters, ILCL's quick preset at full ones)
#   shows the machinery; the cached paper-budget runs show what the paper's budget recovers, and
#   `benchmarks/table1.py` how those runs were made.
# - Eq. (13), the rule a user gets, can pass over the round closest to GT: it weighs every step
#   of the horizon alike, including the steps GT says nothing about (section 4).
#
# ## Exercises

# %% [markdown] tags=["exercise"]
# **Exercise 1 (the features of a formula).** List the features each task's learned formula
# reads and those GT reads. Why can the learned formula never read a feature GT does not?
# (Look up `ILCLConfig.dims`.) Which GT features does it leave out?

# %% tags=["solution"]
for t in tasks:
    spec = specs[t]
    gt_features = {spec.feature_names[a.index] for a in spec.gt_formula().atoms}
    used = {spec.feature_names[a.index] for a in live[t].formula.atoms}
    print(f"{t}: learned reads {sorted(used) or 'nothing (true)'}; GT reads "
          f"{sorted(gt_features)}; left out: {sorted(gt_features - used)}")
    assert used <= gt_features                       # dims="gt": mining sees GT's features only
    assert live[t].config.dims == "gt"

# %% [markdown] tags=["exercise"]
# **Exercise 2 (the constraint player's hard requirement).** Check that every round's formula
# accepts every demonstration (Eq. 4's constraint), and count how many of the unconstrained
# rollouts each rejects. Does a formula that rejects more unconstrained rollouts mean a better
# constraint? (Compare with GT's count from section 1.)

# %% tags=["solution"]
for t in tasks:
    phi_gt = specs[t].gt_formula()
    gt_rejects = int(np.sum(robustness(phi_gt, unconstrained[t].states) <= 0))
    for rd in live[t].rounds[1:]:
        assert np.all(robustness(rd.formula, demos[t].states) > 0), (t, rd.k)
        rejects = int(np.sum(robustness(rd.formula, unconstrained[t].states) <= 0))
        print(f"{t} round {rd.k}: rejects {rejects} of {len(unconstrained[t].states)} "
              f"unconstrained rollouts (GT: {gt_rejects})")
print("rejecting more is not better by itself: a formula can reject what GT allows "
      "(section 3's 'forbids ... that GT allows')")

# %% [markdown] tags=["exercise"]
# **Exercise 3 (what Eq. (13) weighs).** On peg (the cached run if one is shipped, else the live
# one), take the mean actions of the Eq. (13) round's policy and of the lowest-VR round's policy
# in the expert's states (`ilcl_lite.ilcl.actions_on_demos`) and split their error against the
# expert's actions over the four quarters of the horizon. In which quarter does the lowest-VR
# round lose most? What do the demonstrations do there (the spread of their actions per
# quarter)? Does GT say anything about that part of the episode?

# %% tags=["solution"]
from ilcl_lite.ilcl import actions_on_demos

r = paper["peg"] if paper.get("peg") is not None else live["peg"]
best = oracle_selection(r)
expert = np.asarray(demos["peg"].actions)                              # (N, T, m)
quarters = np.array_split(np.arange(expert.shape[1]), 4)


def error_per_quarter(k: int) -> np.ndarray:
    """Mean-action error of round k's policy per quarter of the horizon, shape (4,)."""
    _, at_mean = actions_on_demos(r.rounds[k].policy, demos["peg"])    # (N, T, m)
    err = np.linalg.norm(at_mean - expert, axis=-1)                   # (N, T)
    per_q = np.array([err[:, q].mean() for q in quarters])
    weights = np.array([len(q) for q in quarters]) / err.shape[1]
    assert np.isclose(per_q @ weights, err.mean())                    # the quarters add up
    return per_q


picked, lowest = error_per_quarter(r.selected), error_per_quarter(best.round)
spread = [float(expert[:, q].std(0).mean()) for q in quarters]
assert r.history[r.selected]["action_error"] <= r.history[best.round]["action_error"]
print(f"Eq. (13) round {r.selected}: error per quarter {np.round(picked, 3)}")
print(f"lowest-VR round {best.round}: error per quarter {np.round(lowest, 3)}")
print(f"the demonstrations' spread per quarter: {np.round(spread, 3)}")
worst = int(np.argmax(lowest - picked))
print(f"the lowest-VR round loses most in quarter {worst + 1} "
      f"({lowest[worst] - picked[worst]:+.3f}), where the demonstrations spread by "
      f"{spread[worst]:.3f}")

