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
# # 02 — From a constraint to an automaton: the DFA and the product MDP
#
# *Unit 2 of the course ([COURSE.md](../COURSE.md)).*
#
# - **Goals:** build the DFA of a TLTL formula and read its states as "what the rest of the
#   trace still owes"; predict an automaton's size from the formula; step it along a trajectory;
#   explain why the product MDP's observation $(s_t, q_t)$ makes a trajectory constraint Markovian.
# - **Prerequisites:** unit 1; finite automata (Sipser, *Introduction to the Theory of
#   Computation*, ch. 1; Baier & Katoen, ch. 4); MDPs (Sutton & Barto, *Reinforcement Learning*,
#   ch. 3); gymnasium's `Env` / `VectorEnv` interface.
# - **Paper:** section IV-C, "PCMDP" (the DFA, the labelling function, the product transition in
#   Eq. (12)'s sum).
# - **Run time (2 shared cores, see COURSE.md):** quick 17 s, full 16 s at load 2 (`make notebook`'s
#   wall time, the kernel's start included; commit 94ff676).

# %% [markdown]
# A TLTL constraint is **non-Markovian**: whether a trajectory satisfies
# `G pR_dist > 0.2 & (pB_dist > 0.25 U pG_dist < 0.08)` depends on its whole history, not on
# the current state. Logic-CRL (paper section IV-C, "PCMDP") restores the Markov property by
# running a **deterministic finite automaton** (DFA) of the formula next to the environment
# and giving the policy the automaton state as part of its observation:
#
# $$q_t = \delta_\phi\big(q_{t-1}, \mathcal{L}_\phi(s_t)\big), \qquad
#   \text{observation}_t = (s_t, \mathrm{onehot}(q_t)),$$
#
# the update the paper writes under the sum of Eq. (12).
#
# This notebook builds the DFAs of the two navigation constraints of Table I, draws them,
# steps them along a trajectory that satisfies and one that violates, checks that the DFA
# agrees with the robustness (accepted $\iff \rho > 0$), shows the product observation of a
# wrapped environment, and writes everything to a [rerun](https://rerun.io) recording.

# %% tags=["parameters"]
# quick=True (what CI runs) only uses fewer sub-envs in the vector-env example
quick = False
# sub-envs of the vector-env example (section 4)
n_envs = 8
# where the rerun recording goes (runs/ is git-ignored)
recording_path = "runs/02_automata_and_product_mdp.rrd"

# %%
import time

import gymnasium as gym
import matplotlib.pyplot as plt
import numpy as np

from ilcl_lite.course import show_recording
from ilcl_lite.envs import ProductEnv
from ilcl_lite.envs.navigation import BLUE, GREEN, RED, Regions, navigation_states, polyline
from ilcl_lite.logic import pretty, robustness, satisfied, threshold, to_dfa, to_text
from ilcl_lite.task_specs import get_task
from ilcl_lite.viz import draw_dfa, draw_regions, log_trajectories

if quick:
    n_envs = 2

# %% [markdown]
# ## 1. The DFA of a formula
# `to_dfa(phi)` builds the automaton by **formula progression**: a state is what the rest of
# the trace still has to satisfy, and reading a letter (the truth values of the atoms at one
# time step) rewrites it. The result is minimised, so each state is a genuinely different
# "situation". For GT1 there are three: *still owing green* (start), *green reached, only
# "avoid red" left* (accepting), and the rejecting **sink**, entered the moment a violation
# can no longer be repaired.

# %%
gt1_task, gt2_task = get_task("navigation-gt1"), get_task("navigation-gt2")
names = gt1_task.feature_names
gt1, gt2 = gt1_task.gt_formula(), gt2_task.gt_formula()
dfas = {"GT1": to_dfa(gt1), "GT2": to_dfa(gt2)}
for label, dfa in dfas.items():
    print(f"{label}: {pretty(dfa.formula, names)}")
    print(f"  {dfa.n_states} states, initial q{dfa.initial}, accepting "
          f"{sorted(dfa.accepting)}, rejecting sink {dfa.sink}")
    for q in range(dfa.n_states):
        print(f"    q{q}: {dfa.describe(q, names)}")

# %% [markdown]
# The drawing puts states left to right by distance from the start; a double circle is
# accepting, grey is the sink. An edge's guard says which atom values take it (a false atom
# `x < c` is written `x ≥ c`: the comparisons are strict, exactly like robustness > 0).

# %%
fig, axes = plt.subplots(2, 1, figsize=(11, 9))
for ax, (label, dfa) in zip(axes, dfas.items()):
    draw_dfa(dfa, ax, names, title=f"{label}: {to_text(dfa.formula, names)}")
fig.tight_layout()

# %% [markdown]
# Building is cheap (the cell prints the time per call it measured), and the automaton is cached
# by the formula's *shape*: changing thresholds — what mining does all the time — only changes
# the labelling (the cell asserts that the new formula gets the same table).

# %%
start = time.perf_counter()
for _ in range(100):
    shifted = to_dfa(gt1.with_params(gt1.params + 0.05))
print(f"to_dfa with new thresholds: {(time.perf_counter() - start) * 10:.3f} ms per call")
print("same automaton object:", shifted.table is dfas["GT1"].table,
      "| thresholds now", shifted.formula.params)
assert shifted.table is dfas["GT1"].table

# %% [markdown]
# ## 2. Labelling: from a state to a letter
# The DFA's alphabet is $2^{AP}$: one bit per distinct atom. `dfa.label(s)` gives those bits
# with the same strict comparisons as the robustness, so a tie (`x == c`) makes `x < c`
# false *and* `!(x < c)` false — both have robustness 0, which is not > 0.

# %%
dfa = dfas["GT1"]
print("atoms (propositions):", [pretty(a, names) for a in dfa.literals])
blue = threshold(gt1, "pB_dist", ">", names)
state = np.zeros(10)
state[[4, 6, 8]] = [0.5, 0.05, blue]          # far from red, near green, exactly at blue's
print(f"pB_dist = {blue:g}, the threshold of '{pretty(gt1.right.left, names)}'")
print("label:", dict(zip([pretty(a, names) for a in dfa.literals], dfa.label(state))))

# %% [markdown]
# ## 3. Stepping along trajectories
# A navigation scene with one disc of each colour and hand-drawn paths; the 10-D states are
# computed with the navigation task's own feature function. `dfa.run(states)` applies the
# product state update (under the sum of Eq. 12) step by step,
#
# $$q_{t} = \delta_\phi\big(q_{t-1}, \mathcal L_\phi(s_t)\big), \quad t = 0, \dots, T-1,$$
#
# and returns $q_{-1} = q_{0,\phi}$ (the initial state) followed by the state after each step
# (T+1 values); a trajectory is accepted iff its last state is in $F_\phi$.

# %%
regions = Regions(centers=np.array([[0.55, 0.5], [0.2, 0.85], [0.45, 0.2]]),
                  radii=np.array([0.05, 0.05, 0.05]), colors=np.array([RED, GREEN, BLUE]))
start_xy, goal = np.array([0.1, 0.1]), np.array([0.9, 0.9])


def states_of(xy):
    """The 10-D navigation state sequence (T, 10) of positions (T, 2)."""
    return navigation_states(xy, goal, regions)


paths = {
    "via green (satisfies GT1)": polyline(start_xy, [0.12, 0.5], [0.2, 0.78], [0.45, 0.9], goal),
    "straight to goal (violates GT1)": polyline(start_xy, goal),
    "red, green, blue tour (satisfies GT2)": polyline(start_xy, [0.55, 0.5], [0.2, 0.85],
                                                      [0.45, 0.2], goal),
    "green, then blue only (violates GT2)": polyline(start_xy, [0.2, 0.85], [0.45, 0.2], goal),
}
trajectories = np.stack([states_of(xy) for xy in paths.values()])   # (N=4, T=25, 10)
which = {"GT1": [0, 1], "GT2": [2, 3]}
tasks = {"GT1": gt1_task.name, "GT2": gt2_task.name}

fig, axes = plt.subplots(2, 3, figsize=(14, 8), gridspec_kw={"width_ratios": [1, 1.4, 1.4]})
for row, (label, idx) in enumerate(which.items()):
    dfa = dfas[label]
    dfa_formula = dfa.formula
    ax = axes[row, 0]
    draw_regions(ax, regions, tasks[label])          # the discs, rings at the GT's thresholds
    q = dfa.run(trajectories[idx])                                     # (2, T+1)
    for j, i in enumerate(idx):
        name = list(paths)[i]
        ax.plot(*paths[name].T, marker=".", label=name)
        ok = dfa.accepts(trajectories[i])
        assert ok == satisfied(dfa_formula, trajectories[i])         # DFA == robustness > 0
        axes[row, 1 + j].step(np.arange(q.shape[1]), q[j], where="post", color=f"C{j}")
        axes[row, 1 + j].set(title=f"{name}\naccepted = {ok}, "
                                   f"rho = {robustness(dfa_formula, trajectories[i]):+.3f}",
                             xlabel="t (0 = before s_0)", ylabel="DFA state",
                             yticks=range(dfa.n_states))
    ax.plot(*goal, "y*", ms=15)
    ax.set(xlim=(0, 1), ylim=(0, 1), aspect="equal", title=f"{label} on two paths")
    ax.legend(loc="lower right", fontsize=7)
fig.tight_layout()

# %% [markdown]
# On a whole batch the run is vectorised over trajectories (one table lookup per time step),
# and acceptance agrees with the robustness on every trajectory — here the four above plus
# the 20 shipped GT1 demonstrations, which all satisfy GT1.

# %%
from ilcl_lite.data import load_demos  # noqa: E402

demos = load_demos("navigation-gt1")
for label, batch, what in (("GT1", trajectories, "hand-drawn"), ("GT2", trajectories, "hand-drawn"),
                           ("GT1", demos.states, "GT1 demos")):
    dfa = dfas[label]
    agree = np.array_equal(dfa.accepts(batch), satisfied(dfa.formula, batch))
    print(f"{label} on {what:10s}: accepted {dfa.accepts(batch).astype(int)}, "
          f"agrees with robustness: {agree}")
    assert agree

# %% [markdown]
# ## 4. The product MDP
# The PCMDP of IV-C: state $(s_t, q_t) \in \mathcal S \times \mathcal Q_\phi$, and each step
# applies $q_{t+1} = \delta_\phi(q_t, \mathcal L_\phi(s_{t+1}))$ after the env's own transition.
# `ProductEnv(env, phi)` wraps a gymnasium env: its observation is the env observation
# followed by the one-hot DFA state, and `info` carries `q`, `accepting` and `in_sink`; when
# an episode ends, `info["robustness"]` is the robustness of phi over the whole episode
# $s_0..s_T$ (the reset state counts: after `reset` the DFA has already read $s_0$).

# %%
env = ProductEnv(gym.make(gt1_task.env_id), gt1)
print("observation space:", env.observation_space.shape,
      f"= {env.env.observation_space.shape[0]} features + {env.dfa.n_states} DFA states")
obs, info = env.reset(seed=0)
print(f"reset: q = {info['q']}, one-hot part = {obs[-env.dfa.n_states:]}")
env.action_space.seed(0)
for t in range(1000):
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
    if t < 3 or terminated or truncated:
        print(f"step {t + 1:2d}: q = {info['q']}, accepting = {info['accepting']}, "
              f"in_sink = {info['in_sink']}, one-hot = {obs[-env.dfa.n_states:]}")
    if terminated or truncated:
        print(f"episode over: robustness = {info['robustness']:+.3f} "
              f"(accepting = {info['accepting']})")
        break

# %% [markdown]
# It works with vectorised envs too: wrap each sub-env (`SyncVectorEnv([lambda:
# ProductEnv(...)] * n)`), or wrap the vector env once with `ProductVectorEnv`, which steps
# all the DFAs in one lookup.

# %%
from ilcl_lite.envs import ProductVectorEnv  # noqa: E402

vec = ProductVectorEnv(gym.vector.SyncVectorEnv([lambda: gym.make(gt1_task.env_id)] * n_envs),
                       gt1)
obs, info = vec.reset(seed=1)
print("vector observation:", obs.shape, f"| q of the {n_envs} envs:", info["q"])
vec.action_space.seed(1)
for _ in range(gt1_task.horizon_train):
    obs, reward, terminated, truncated, info = vec.step(vec.action_space.sample())
print("after one episode: robustness", np.round(info["robustness"], 3),
      "| accepting", info["accepting"])

# %% [markdown]
# ## 5. A rerun recording
# `log_trajectories` writes the trajectories to a `.rrd` file: positions over time, the DFA
# state as a scalar track, and the robustness of every sub-formula. Open it with
# `rerun runs/02_automata_and_product_mdp.rrd` (the `rerun` viewer is installed with the
# `rerun-sdk` package) and scrub the `step` timeline; in JupyterLab with `rerun-sdk[notebook]`
# the viewer is embedded below. The static figure shows its two main tracks, the prefix
# robustness and the automaton state, for readers without the viewer.

# %%
path = log_trajectories(recording_path, trajectories[which["GT1"]], gt1, names=names)
print(f"wrote {path} ({path.stat().st_size / 1024:.1f} KiB)")
fig = show_recording(path, trajectories[which["GT1"]], gt1, names=names)

# %% [markdown]
# ## Summary
# - `to_dfa(phi)` builds a minimal DFA by formula progression; a state is what the rest of the
#   trace still has to satisfy, the sink is "violated for good", and thresholds only change the
#   labelling, not the automaton.
# - The product state update $q_t = \delta_\phi(q_{t-1}, \mathcal L_\phi(s_t))$ runs the DFA
#   beside the env; acceptance agrees with robustness > 0 on every trajectory.
# - `ProductEnv` / `ProductVectorEnv` expose $(s_t, \mathrm{onehot}(q_t))$, the Markov state of
#   the PCMDP that Logic-CRL (unit 5) trains on.
#
# ## Exercises

# %% [markdown] tags=["exercise"]
# **Exercise 1 (predict, then build).** Before calling `to_dfa`, predict how many states the DFA
# of GT2 $= \lozenge(p^R_{dist} < 0.06 \land \lozenge(p^G_{dist} < 0.05 \land \lozenge\,
# p^B_{dist} < 0.04))$ has, which are accepting, and whether it has a rejecting sink. Write the
# prediction down as numbers, then check it. (Hint: list what the rest of the trace still owes
# after each visit.)

# %% tags=["solution"]
# What is still owed: red, green and blue / green and blue / blue / nothing. Nothing can be
# violated for good (an "eventually" can always still happen later), so there is no sink, and
# only "nothing owed" is accepting.
owed = ["red, green, blue", "green, blue", "blue", "nothing"]
predicted_states, predicted_accepting, predicted_sink = len(owed), 1, None
gt2_dfa = to_dfa(gt2)
print(f"predicted {predicted_states} states, built {gt2_dfa.n_states}; accepting "
      f"{sorted(gt2_dfa.accepting)}, sink {gt2_dfa.sink}")
assert gt2_dfa.n_states == predicted_states
assert len(gt2_dfa.accepting) == predicted_accepting and gt2_dfa.sink is predicted_sink
for q in range(gt2_dfa.n_states):
    print(f"  q{q}: {gt2_dfa.describe(q, names)}")

# %% [markdown] tags=["exercise"]
# **Exercise 2 (the parts of GT1).** GT1 is a conjunction of `G pR_dist > 0.2` and
# `pB_dist > 0.25 U pG_dist < 0.08`. Predict the size of each part's DFA and of their product;
# why does the minimal DFA of GT1 have fewer states than the product? Then check, and check that
# the product env of GT2 has an observation of 10 + (GT2's state count) entries.

# %% tags=["solution"]
red_part = to_dfa(gt1.left)               # G pR_dist > 0.2: ok / sink
until_part = to_dfa(gt1.right)            # owe green / done / sink
print("G red:", red_part.n_states, "states | until:", until_part.n_states, "states | GT1:",
      dfas["GT1"].n_states, "states")
assert (red_part.n_states, until_part.n_states) == (2, 3)
# the product has 2 x 3 = 6 pairs, but every pair with a sink component is the same rejecting
# situation, so they merge into one: (ok, owe green), (ok, done) and the sink
assert dfas["GT1"].n_states == 1 + (red_part.n_states - 1) * (until_part.n_states - 1)
env2 = ProductEnv(gym.make(gt2_task.env_id), gt2)
assert env2.observation_space.shape == (10 + gt2_dfa.n_states,)
print("GT2 product observation:", env2.observation_space.shape)
