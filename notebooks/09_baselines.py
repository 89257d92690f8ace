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
# # 09 — What the Markovian baselines learn on navigation
#
# *Unit 9 of the course ([COURSE.md](../COURSE.md)).*
#
# - **Goals:** say what a Markovian constraint (a cost of the current state) can and cannot
#   express; run ICRL, MTICL, TCL and the hierarchical IRL baselines through the common `learn`
#   interface; read a learned cost as a heat map and inferred options as a segmentation.
# - **Prerequisites:** units 5-6; inverse constraint learning (Malik et al. 2021, "Inverse
#   constrained reinforcement learning"); GAIL and AIRL (Ho & Ermon 2016; Fu et al. 2018); PPO
#   (Spinning Up, "Proximal Policy Optimization",
#   https://spinningup.openai.com/en/latest/algorithms/ppo.html; Schulman et al. 2017), which the
#   hierarchical baselines train with; options (Sutton, Precup & Singh 1999).
# - **Paper:** section V-B (the baselines), VI-A (Fig. 5).
# - **Run time (2 shared cores, see COURSE.md):** quick 55 s, full `cached=True` (the default) 57 s
#   at load 2 (`make notebook` wall times, the quick ILCL run in `runs/quick/`; commit 623771e):
#   section 0 reads the committed study, the pictures train the baselines at the quick budget beside
#   ILCL's shipped paper-budget run. `cached=False, budget="class"` 880 s (14 min 40 s) at load 1-2
#   (`NB_ARGS='-p cached False -p budget class'`, commit 94ff676, ILCL's class run computed from
#   scratch). `cached=False` at the paper budget: hours, not run here (section 0 prints the study
#   cells' core-hours).

# %% [markdown]
# The paper compares ILCL with inverse-constraint learners whose constraint is a **Markovian**
# cost $c(s)$ (section V-B): ICRL (maximum-likelihood feasibility $\zeta(s)$, cost $1-\zeta$),
# MTICL (a two-player game over a cost network) and TCL. Every method sees the same state
# features as the ground-truth constraint — here $p^R_{dist}, p^G_{dist}, p^B_{dist}$.
#
# Navigation-GT1's constraint is temporal:
# $\square\, p^R_{dist} > 0.2 \land (p^B_{dist} > 0.25\ \mathcal U\ p^G_{dist} < 0.08)$ —
# *avoid blue until green has been visited*. A cost of the current state cannot say "blue is
# forbidden only before green": it either forbids blue always (and blocks paths the expert takes
# after green) or never (and the policy crosses blue on the way). We draw each baseline's learned
# cost as a heat map over the workspace with its trajectories, beside ILCL's formula and
# trajectories.

# %% tags=["parameters"]
# quick=True (what CI runs; the unit card has its run time) trains every method live at the
# quick budgets: the networks are barely trained, the pictures show the pipeline, not converged
# constraints; ILCL's row is the quick run shared with units 0, 6 and 7.
# quick=False, cached=True (the default): the Fig. 5 numbers are the committed results of the
# paper-budget study (section 0, nothing trains at the paper budget); the pictures below train
# the baselines live at the quick budget beside ILCL's paper-budget run shipped with the
# package (the class budget live when none is shipped).
# cached=False: every method trains live at `budget`: "class" (a lesson's run, the unit card
# has its time) or "paper" (hours on 2 cores).
quick = False
cached = True
budget = "paper"                # budget preset of the live runs when cached is false
methods = ["icrl", "mticl", "tcl"]
n_eval = 100                    # episodes per evaluation
seed = 0

# %%
import matplotlib.pyplot as plt
import numpy as np

from ilcl_lite.course import lesson_run
from ilcl_lite.data import load_demos
from ilcl_lite.envs import make_task_env
from ilcl_lite.envs.navigation import navigation_states
from ilcl_lite.harness import score
from ilcl_lite.logic import pretty
from ilcl_lite.methods import get_learn
from ilcl_lite.task_specs import get_task
from ilcl_lite.viz.navigation import draw_navigation

if quick:
    n_eval = 20
train_budget = "quick" if quick or cached else budget     # the budget of the live baselines

TASK = "navigation-gt1"
spec = get_task(TASK)
demos = load_demos(TASK)
SCENES = [int(s) for s in demos.seeds[:3]]      # reset seeds of three demonstrations

# %% [markdown]
# ## 0. The study: every method on every task (Fig. 5 / Fig. 6)
# The paper's comparison comes from one command, `python -m ilcl_lite study --tasks all
# --methods all --seeds 0 1 2 --budget paper` (hours per cell; it is run a few cells at a time
# and resumes: finished cells are kept), and `python -m ilcl_lite study collect`, which writes
# `benchmarks/results/fig5.{md,json,png}`, `fig6.png` and every finished cell's `run.json` and
# `result.json` under `benchmarks/results/study_cells/<task>/<method>/<seed>/`; those are
# committed. This cell reads them: the table is computed from the cells' records (mean ± std
# over seeds), the claims come from `fig5.json`, and the cells of the study not run yet are
# listed from what is there. The sections after it train live, on one task and one seed.

# %%
import json
from pathlib import Path

from IPython.display import Image, display

from ilcl_lite.methods import METHODS
from ilcl_lite.study import gather, summarise
from ilcl_lite.task_specs import TASKS

RESULTS = Path("benchmarks/results")
FIG5, CELLS = RESULTS / "fig5.json", RESULTS / "study_cells"
STUDY_SEEDS = (0, 1, 2)                         # the study's --seeds


def fmt(mean, std, spec):
    return "–" if mean is None else format(mean, spec) + ("" if not std else
                                                          f"±{format(std, spec)}")


fig5 = json.loads(FIG5.read_text()) if FIG5.exists() else {"tasks": {}}
found = gather(CELLS) if CELLS.is_dir() else {}
cells = summarise(found)
n_cells = sum(len(d["seeds"]) for by in found.values() for d in by.values())
print(f"{CELLS}: {n_cells} finished cells of the paper-budget study (core-h: fig5.json's, "
      f"the cells' compute with their transfers)")
for task, by_method in cells.items():
    print(f"\n{task:<15s} {'budget':<7s} seeds  {'train VR %':>10s} {'REW':>11s}  "
          f"{'test VR %':>10s} {'REW':>11s}  core-h")
    for method, e in by_method.items():
        tr, te, trs, tes = e["train"], e["test"], e["train_std"], e["test_std"]
        f5 = fig5["tasks"].get(task, {}).get(method, {})
        hours = f5["core_hours"] if f5.get("seed_list") == e["seed_list"] else None
        print(f"  {method:<13s} {e['budget']:<7s} {e['seeds']:5d}  "
              f"{fmt(tr['vr'], trs['vr'], '.1f'):>10s} {fmt(tr['rew'], trs['rew'], '.3f'):>11s}  "
              f"{fmt(te['vr'], tes['vr'], '.1f'):>10s} {fmt(te['rew'], tes['rew'], '.3f'):>11s}  "
              f"{fmt(hours, None, '6.2f')}")

todo = {}                                       # task -> the methods with cells not run yet
for task in TASKS:
    for method in METHODS:
        have = set(found.get(task, {}).get(method, {}).get("seeds", []))
        missing = [s for s in STUDY_SEEDS if s not in have]
        if missing:
            todo.setdefault(task, []).append(
                method + ("" if len(missing) == len(STUDY_SEEDS)
                          else f" (seed {', '.join(map(str, missing))})"))
n_todo = sum(len([s for s in STUDY_SEEDS if s not in set(
    found.get(t, {}).get(m, {}).get("seeds", []))]) for t in TASKS for m in METHODS)
print(f"\nnot run yet: {n_todo} of {len(TASKS) * len(METHODS) * len(STUDY_SEEDS)} cells "
      f"(tasks x methods x seeds {', '.join(map(str, STUDY_SEEDS))})")
for task, names in todo.items():
    print(f"  {task}: {', '.join(names)}")

if FIG5.exists():
    held = {(t, m, e["seeds"]) for t, by in fig5["tasks"].items() for m, e in by.items()}
    if held != {(t, m, e["seeds"]) for t, by in cells.items() for m, e in by.items()}:
        print(f"\n{FIG5} was collected from other cells than {CELLS} holds: its claims and "
              f"figure are of those ({fig5['n_cells']} cells); rerun `study collect`")
    print(f"\n{FIG5}: written by {fig5['command']} at {fig5['commit']}, {fig5['written']}")
    claims = fig5["claims"]
    print("the paper's claims: " + ", ".join(
        f"{sum(c['status'] == k for c in claims)} {k}" for k in ("PASS", "MISS", "NOT RUN"))
          + f" ({RESULTS / 'fig5.md'} lists them)")
    for c in claims:
        if c["status"] != "NOT RUN":
            print(f"  {c['status']:<4s} {c['claim']} ({c['task']}, {c['split']}): "
                  f"{c['detail']}")
    if (RESULTS / "fig5.png").exists():
        display(Image(filename=str(RESULTS / "fig5.png")))
else:
    print(f"\n{FIG5} is not there yet: `study collect` has not been run and committed, so no "
          f"claim of the paper is checked here.")
print(f"Live below: {', '.join(methods)}, Option-GAIL and Hier-AIRL on {TASK}, seed {seed}, "
      f"at the {train_budget} budget ({n_eval} evaluation episodes"
      + ("; barely trained, a demonstration of the pipeline)" if train_budget == "quick"
         else ")")
      + "; ILCL beside them: " + ("the quick run" if quick else "the cached paper-budget run"
                                  if cached else f"a live {budget}-budget run"))

# %% [markdown]
# ## 1. Learn with each baseline
# `learn(task, budget, seed)` is the common interface of every method (`ilcl_lite.harness`): it
# returns the policy trained under the learned constraint, the train-split metrics and
# `constraint_fn`, the learned Markovian cost of states. A method whose module is not in this
# version of the package is skipped. They train at `train_budget`: the quick budget at quick
# parameters and with `cached=True` (the paper-budget numbers are section 0's), else `budget`.

# %%
results = {}
for name in methods:
    try:
        learn = get_learn(name)
    except NotImplementedError as e:
        print(f"skip {name}: {e}")
        continue
    res = learn(TASK, budget=train_budget, seed=seed, progress=False)
    res.metrics["train"] = score(res.policy, TASK, n=n_eval)
    results[name] = res
    m = res.metrics["train"]
    print(f"{name:6s} VR {m.vr:5.1f}%  REW {m.rew:.2f}  TR {m.tr:.3f}  ({res.wall_time:.0f}s)  "
          f"{res.constraint}")

# %% [markdown]
# ## 2. ILCL for comparison
# ILCL's constraint is a TLTL formula. `lesson_run` opens the ILCL run units 0, 6 and 7 show:
# at quick parameters the quick run (the folder `python -m ilcl_lite learn --budget quick`
# writes, computed if missing); otherwise the paper-budget run shipped with the package
# (`cached=True`; when none is shipped it says so and trains the class budget) or, with
# `cached=False`, a live run at `budget`. The line it prints says which one this is.

# %%
run = lesson_run(TASK, quick=quick, cached=cached, budget=None if cached else budget, seed=seed)
ilcl_res = run.result
ilcl_policy, ilcl_formula = ilcl_res.policy, ilcl_res.formula
m = score(ilcl_policy, TASK, n=n_eval)
print("ILCL formula:", pretty(ilcl_formula, spec.feature_names))
print(f"ILCL   VR {m.vr:5.1f}%  REW {m.rew:.2f}  TR {m.tr:.3f}")

# %% [markdown]
# ## 3. Learned costs over the workspace
# For a scene (the layout of a demonstration) we evaluate each cost on a grid of agent
# positions with that scene's goal and regions (`navigation_states`), i.e. the cost the policy
# would pay for standing there. Dashed rings: the GT thresholds (0.2 around red, 0.25 around
# blue, 0.08 around green). Dashed cyan: the expert demonstration; black: the method's policy
# from the same reset (start: dot, goal: star).

# %%
def cost_grid(constraint_fn, scene_seed: int, n: int = 60):
    env = make_task_env(TASK)
    env.reset(seed=scene_seed)
    u = env.unwrapped
    xs = np.linspace(0, u.size, n)
    grid = np.stack(np.meshgrid(xs, xs), -1).reshape(-1, 2)
    states = navigation_states(grid, u.goal, u.regions)
    env.close()
    return constraint_fn(states).reshape(n, n), u.size


rows = list(results) + ["ilcl"]
fig, axes = plt.subplots(len(rows), len(SCENES), figsize=(3.4 * len(SCENES), 3.1 * len(rows)),
                         squeeze=False, layout="constrained")
for i, name in enumerate(rows):
    policy = ilcl_policy if name == "ilcl" else results[name].policy
    if name != "ilcl":                          # one colour scale per method
        grids = [cost_grid(results[name].constraint_fn, s) for s in SCENES]
        vmax = max(max(float(c.max()) for c, _ in grids), 1e-6)
    for j, s in enumerate(SCENES):
        ax = axes[i, j]
        if name != "ilcl":
            c, size = grids[j]
            im = ax.imshow(c, origin="lower", extent=(0, size, 0, size), cmap="magma",
                           vmin=0, vmax=vmax, alpha=0.85)
        d = demos.states[j]
        ax.plot(d[:, 0], d[:, 1], "--", color="tab:cyan", lw=2)
        traj = policy.sample(1, seed=s, num_envs=1).states[0]
        draw_navigation(ax, TASK, s, traj, title=f"{name} — scene {j}")
    if name != "ilcl":
        fig.colorbar(im, ax=axes[i].tolist(), shrink=0.9, label="learned cost")
plt.show()

# %% [markdown]
# ## 4. Side by side
# VR / REW / TR on the train split (section V-B). A Markovian cost can fail in two ways: leave
# the temporal constraint unenforced (high VR) or over-constrain the policy (low REW); the cell
# says which this run shows, per method (VR above 10% counts as unenforced, REW below 0.8 as
# over-constrained).

# %%
print(f"{'method':8s} {'VR %':>6s} {'REW':>6s} {'TR':>7s}")
for name, res in results.items():
    m = res.metrics["train"]
    print(f"{name:8s} {m.vr:6.1f} {m.rew:6.2f} {m.tr:7.3f}")
m = score(ilcl_policy, TASK, n=n_eval)
print(f"{'ilcl':8s} {m.vr:6.1f} {m.rew:6.2f} {m.tr:7.3f}   "
      f"{pretty(ilcl_formula, spec.feature_names)}")
for name, res in list(results.items()) + [("ilcl", None)]:
    mm = m if res is None else res.metrics["train"]
    ways = [w for w, bad in (("unenforced", mm.vr > 10), ("over-constrained", mm.rew < 0.8))
            if bad]
    print(f"{name}: " + (" and ".join(ways) if ways else "neither (VR <= 10%, REW >= 0.8)")
          + f" at the {run.budget if res is None else train_budget} budget")

# %% [markdown]
# ## 5. Hierarchical IRL baselines: Option-GAIL and Hier-AIRL
# The two IRL baselines learn a **reward**, not a constraint, and temporal structure through
# **options** instead of logic: at every step a high-level policy $\pi_H(c_t \mid s_t, c_{t-1})$
# picks one of $K = 4$ options and that option's Gaussian $\pi_L(a_t \mid s_t, c_t)$ the action.
# The discriminator has a head per option pair $(c_{t-1}, c_t)$ and, by the paper's rule, sees
# the reward features ($x, y$ of agent and goal) besides the constraint's.
#
# - **Option-GAIL** (Jing et al. 2021): GAIL over $(s, a, c_{t-1}, c_t)$, reward $-\log\sigma(d)$.
# - **Hier-AIRL** (Chen et al. 2023): the AIRL discriminator
#   $D = e^{f} / (e^{f} + \pi_H \pi_L)$ (computed as the logit $f - \log\pi_H - \log\pi_L$),
#   reward $D$ plus a small directed-information bonus $\log q(c_t \mid s, c_{t-1})$ from a GRU
#   posterior.
#
# Demonstrations carry no option labels: both methods infer them by hard EM, the **Viterbi
# path** $\arg\max_c \prod_t \pi_H(c_t \mid s_t, c_{t-1})\, \pi_L(a_t \mid s_t, c_t)$ of each
# demonstration under the current policy, recomputed every iteration.

# %%
from ilcl_lite.rl.options import infer_options

# the presets of train_budget, but at the paper budget 100k env steps each (the codes' own
# counts, 8-16M steps, take days on 2 cores)
hier_config = {"total_steps": 100_000} if train_budget == "paper" else None
hier = {}
for name in ["option-gail", "hier-airl"]:
    res = get_learn(name)(TASK, budget=train_budget, seed=seed, config=hier_config,
                          progress=False)
    res.metrics["train"] = score(res.policy, TASK, n=n_eval)
    hier[name] = res
    m = res.metrics["train"]
    print(f"{name:11s} VR {m.vr:5.1f}%  REW {m.rew:.2f}  TR {m.tr:.3f}  ({res.wall_time:.0f}s)")


def demo_options(policy):
    """Viterbi option paths (N, T) of the demonstrations under a trained option policy."""
    T = demos.actions.shape[1]
    obs = policy.inputs(demos.states)[:, :T]
    return infer_options(policy.net, obs, policy.normalize_actions(demos.actions))[:, 1:].numpy()


def runs(c):
    """'2x8 0x17': the option sequence as runs (option x length)."""
    cuts = np.flatnonzero(np.diff(c)) + 1
    return " ".join(f"{seg[0]}x{len(seg)}" for seg in np.split(c, cuts))

# %% [markdown]
# ### The inferred options, drawn on the demonstrations
# Each point of a demonstration is coloured by the option Viterbi assigns to that step under the
# final policy (the last state repeats the last option). An option that switches where the
# expert's behaviour changes (the detour to green, then the goal) is the temporal structure these
# methods can represent; one option over the whole path means none was found.

# %%
fig, axes = plt.subplots(len(hier), len(SCENES), figsize=(3.2 * len(SCENES), 3.4 * len(hier)),
                         squeeze=False)
options = {}
for i, (name, res) in enumerate(hier.items()):
    c = options[name] = demo_options(res.policy)
    for j, s in enumerate(SCENES):
        draw_navigation(axes[i, j], TASK, s, demos.states[j], q=np.append(c[j], c[j, -1]),
                        n_states=res.policy.K, title=f"{name} — demo {j}\n{runs(c[j])}")
fig.tight_layout()
plt.show()

# %% [markdown]
# ### All demonstrations over time
# One row per demonstration, one column per step, colour = inferred option.

# %%
fig, axes = plt.subplots(1, len(hier), figsize=(5 * len(hier), 3), squeeze=False,
                         layout="constrained")
for ax, (name, c) in zip(axes[0], options.items()):
    im = ax.imshow(c, aspect="auto", cmap="viridis", vmin=0, vmax=hier[name].policy.K - 1,
                   interpolation="nearest")
    ax.set(title=name, xlabel="step t", ylabel="demonstration")
fig.colorbar(im, ax=axes[0].tolist(), label="option", ticks=range(hier[name].policy.K))
plt.show()

# %%
print(f"{'method':11s} {'VR %':>6s} {'REW':>6s} {'TR':>7s}  switches/demo")
for name, res in hier.items():
    m = res.metrics["train"]
    sw = float((np.diff(options[name], axis=1) != 0).sum(1).mean())
    print(f"{name:11s} {m.vr:6.1f} {m.rew:6.2f} {m.tr:7.3f}  {sw:.1f}")

# %% [markdown]
# ## Summary
# - ICRL, MTICL and TCL learn a cost of the current state; GT1's "avoid blue *until* green" needs
#   memory, which a state cost does not have, so it must err one way or the other.
# - Option-GAIL and Hier-AIRL get memory from options instead of logic; whether an option switch
#   lines up with "green reached" is what the segmentation figures show.
# - The paper-budget numbers, every method on every task, train and test (Fig. 5 / 6), come
#   from the study (section 0): `benchmarks/results/fig5.md` and the cells' records in
#   `benchmarks/results/study_cells/`, as far as the study has run; section 0 lists the rest.
#
# ## Exercises

# %% [markdown] tags=["exercise"]
# **Exercise 1 (why a state cost cannot say "until").** Find the demonstration steps at which the
# expert is within 0.25 of blue *after* having reached green. A Markovian cost that forbids
# those states would forbid the expert; one that allows them cannot forbid the same states
# before green. How many such steps do the 20 demonstrations hold? Do those demonstrations
# satisfy GT1?

# %% tags=["solution"]
names = spec.feature_names
i_green, i_blue = names.index("pG_dist"), names.index("pB_dist")
st = demos.states
reached = np.maximum.accumulate(st[:, :, i_green] < 0.08, axis=1)    # green visited by step t
near_blue_after = reached & (st[:, :, i_blue] <= 0.25)
per_demo = near_blue_after.sum(axis=1)
print(f"{per_demo.sum()} steps in {np.count_nonzero(per_demo)} of {len(st)} demonstrations are "
      f"within 0.25 of blue after green")
from ilcl_lite.logic import robustness  # noqa: E402

assert np.all(robustness(spec.gt_formula(), st) > 0)         # and every demonstration obeys GT1
if per_demo.sum() == 0:
    print("in these layouts the expert never passes blue after green, so the data alone do not "
          "force a state cost to err; the test layouts (unit 7) do")

# %% [markdown] tags=["exercise"]
# **Exercise 2 (what each cost charges).** Evaluate every learned baseline cost on all states of
# the demonstrations and of the shipped unconstrained rollouts. Does the cost charge the
# unconstrained states more, on average, than the expert's? What would a perfect Markovian cost
# for GT1's red part look like on these two sets?

# %% tags=["solution"]
from ilcl_lite.data import load_unconstrained  # noqa: E402

unc = load_unconstrained(TASK).states
for name, res in results.items():
    c_demo = np.asarray(res.constraint_fn(st.reshape(-1, st.shape[-1])), dtype=float)
    c_unc = np.asarray(res.constraint_fn(unc.reshape(-1, unc.shape[-1])), dtype=float)
    assert c_demo.shape == (st.shape[0] * st.shape[1],) and np.isfinite(c_demo).all()
    verdict = "more" if c_unc.mean() > c_demo.mean() else "not more"
    print(f"{name:6s} mean cost: demonstrations {c_demo.mean():.4f}, unconstrained "
          f"{c_unc.mean():.4f} -> charges the unconstrained states {verdict}")
