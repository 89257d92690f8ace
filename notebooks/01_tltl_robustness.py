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
# # 01 — pTLTL: formulas, robustness, thresholds
#
# *Unit 1 of the course ([COURSE.md](../COURSE.md)).*
#
# - **Goals:** read and write pTLTL formulas in the package's text syntax; compute the
#   robustness of a trajectory by hand for each operator and explain its sign; read a
#   sub-formula trace to say *why* a trajectory violates; use the monotonicity of robustness in
#   a threshold.
# - **Prerequisites:** LTL and its finite-trace variant (Baier & Katoen, *Principles of Model
#   Checking*, ch. 5; De Giacomo & Vardi 2013, "LTL and LDL on finite traces"); TLTL's robustness
#   (Li, Vasile & Belta 2017, "Reinforcement learning with temporal logic rewards"); numpy.
# - **Paper:** section III-B (TLTL, pTLTL), Eq. (1); the Table I constraints.
# - **Run time (2 shared cores, see COURSE.md):** quick 17 s, full 18 s at load 2 (`make notebook`'s
#   wall time, the kernel's start included; commit 94ff676).

# %% [markdown]
# ILCL learns constraints written in **parametric truncated linear temporal logic** (pTLTL,
# paper section III-B). A formula is a tree built from
#
# $$\phi ::= \top \mid \bot \mid \mu \mid \neg\mu \mid \phi_1 \land \phi_2 \mid \phi_1 \lor \phi_2
#   \mid \bigcirc\phi \mid \lozenge\phi \mid \square\phi \mid \phi_1\,\mathcal{U}\,\phi_2
#   \mid \phi_1\,\mathcal{R}\,\phi_2 \qquad \text{(1)}$$
#
# over atoms $\mu = (a \cdot s^{(i)} < \theta)$ that compare one state feature with a
# threshold $\theta$. The thresholds are the *parameters* that mining fits to data.
# The **robustness** $\rho(\xi, \phi)$ turns a trajectory into a number: positive when the
# trajectory satisfies the formula, and the larger, the more margin it has.
#
# This notebook: build the navigation constraints of Table I, evaluate them on a few
# hand-drawn trajectories, look at robustness over time for every sub-formula, and see what
# happens when a threshold moves.

# %% tags=["parameters"]
# quick=True (what CI runs) only coarsens the threshold sweeps
quick = False
# thresholds per 1-D sweep, and per axis of the 2-D sweep
sweep_points = 401
grid_points = 121

# %%
import matplotlib.pyplot as plt
import numpy as np
from IPython.display import Math, display

from ilcl_lite.envs.navigation import BLUE, GREEN, RED, Regions, navigation_states, polyline
from ilcl_lite.logic import (parse, pretty, robustness, robustness_trace, satisfied,
                             subformula_traces, threshold, to_latex, to_text)
from ilcl_lite.task_specs import get_task
from ilcl_lite.viz import draw_regions

if quick:
    sweep_points, grid_points = 81, 31

# %% [markdown]
# ## 1. Formulas from text
# The parser reads the syntax pinned in `docs/semantics.md`: `G F X` are always / eventually / next,
# `U R` until / release, `& | !` and, or, not (on atoms only). Precedence: unary, then `U R`,
# then `&`, then `|`. Feature names come from the task; here the 10-D navigation state
# `(x_agt, y_agt, x_goal, y_goal, pR_dist, pR_ang, pG_dist, pG_ang, pB_dist, pB_ang)`.

# %%
gt1_task, gt2_task = get_task("navigation-gt1"), get_task("navigation-gt2")
names = gt1_task.feature_names
gt1 = parse(gt1_task.gt_constraint, names)
gt2 = parse(gt2_task.gt_constraint, names)
for label, phi in (("GT1", gt1), ("GT2", gt2)):
    print(f"{label}: {to_text(phi, names)}")
    print(f"     {pretty(phi, names)}")
    print(f"     size |V(phi)| = {phi.size}, parameters theta = {phi.params}")
    display(Math(to_latex(phi, names)))

# %% [markdown]
# `str(phi)` uses the default names `s0, s1, ...` and always parses back to the same tree;
# the tree itself is an immutable, hashable value.

# %%
print(str(gt1))
assert parse(str(gt1)) == gt1
gt1

# %% [markdown]
# ## 2. What each operator computes
# On a trace $s_0..s_{T-1}$ the robustness at step $t$ looks at the suffix $t, \dots, T-1$.
# The paper neither prints nor numbers these rules: section III-B defines robustness by
# reference to TLTL (Li, Vasile & Belta 2017), so they carry no equation number here either; the
# package pins them in `docs/semantics.md`, and this course cites them as "the rules of
# section 2":
#
# $$\begin{aligned}
# \rho(s^{(i)} < \theta, t) &= \theta - s^{(i)}_t, \qquad
#   \rho(s^{(i)} > \theta, t) = s^{(i)}_t - \theta, \qquad \rho(\neg\mu, t) = -\rho(\mu, t),\\
# \rho(\phi_1 \land \phi_2, t) &= \min\big(\rho(\phi_1, t), \rho(\phi_2, t)\big), \qquad
#   \rho(\phi_1 \lor \phi_2, t) = \max\big(\rho(\phi_1, t), \rho(\phi_2, t)\big),\\
# \rho(\bigcirc\phi, t) &= \rho(\phi, t+1) \quad (-\infty \text{ at } t = T-1,
#   \text{ the strong next}),\\
# \rho(\lozenge\phi, t) &= \max_{t' \ge t} \rho(\phi, t'), \qquad
#   \rho(\square\phi, t) = \min_{t' \ge t} \rho(\phi, t'),\\
# \rho(\phi_1\,\mathcal U\,\phi_2, t) &= \max_{t' \ge t} \min\Big(\rho(\phi_2, t'),
#   \min_{t \le t'' < t'} \rho(\phi_1, t'')\Big),\\
# \rho(\phi_1\,\mathcal R\,\phi_2, t) &= \min_{t' \ge t} \max\Big(\rho(\phi_2, t'),
#   \max_{t \le t'' < t'} \rho(\phi_1, t'')\Big).
# \end{aligned}$$
#
# An empty min is $+\infty$, an empty max $-\infty$; the trace satisfies $\phi$ iff
# $\rho(\phi, 0) > 0$. Below, on a 1-D signal $x_t$ and two atoms, `x < 0.5` (robustness
# $0.5 - x_t$) and `x > 0.8` (robustness $x_t - 0.8$), each temporal operator turns the atom's
# robustness into a new curve.

# %%
t = np.arange(20)
x = 0.5 + 0.45 * np.sin(t / 3.0)
signal = x[:, None]                                    # (T, k=1)
examples = ["s0 < 0.5", "X s0 < 0.5", "F s0 > 0.8", "G s0 < 0.5", "s0 < 0.5 U s0 > 0.8",
            "s0 > 0.8 R s0 < 0.5"]
fig, axes = plt.subplots(2, 3, figsize=(12, 5), sharex=True)
for ax, text in zip(axes.flat, examples):
    rho = robustness_trace(parse(text), signal)
    ax.plot(t, x, color="0.7", label="$x_t$")
    ax.step(t, np.clip(rho, -1.5, 1.5), where="mid", color="C0", label=r"$\rho(\phi, t)$")
    ax.axhline(0, color="k", lw=0.6)
    ax.set_title(to_text(parse(text), ["x"]))
axes[0, 0].legend(loc="upper right", fontsize=7)
fig.suptitle("robustness over time of single operators (clipped at ±1.5 to show ±inf)")
fig.tight_layout()

# %% [markdown]
# ## 3. A navigation scene and four hand-drawn trajectories
# Red, green and blue discs; the agent starts bottom-left and wants the goal top-right.
# GT1 says *always stay 0.2 away from red, and stay 0.25 away from blue until you come within
# 0.08 of green*; GT2 says *touch red, then green, then blue*. The features are computed by the
# navigation task's own feature function (`p_dist` is the distance to the disc's edge).

# %%
regions = Regions(centers=np.array([[0.55, 0.5], [0.2, 0.85], [0.45, 0.2]]),
                  radii=np.array([0.05, 0.05, 0.05]), colors=np.array([RED, GREEN, BLUE]))
start, goal = np.array([0.1, 0.1]), np.array([0.9, 0.9])


def states_of(xy):
    """The 10-D navigation state sequence (T, 10) of positions (T, 2)."""
    return navigation_states(xy, goal, regions)


paths = {
    "via green": polyline(start, [0.12, 0.5], [0.2, 0.78], [0.45, 0.9], goal),
    "straight to goal": polyline(start, goal),
    "brushes blue first": polyline(start, [0.3, 0.3], [0.2, 0.78], goal),
    "red, green, blue tour": polyline(start, [0.55, 0.5], [0.2, 0.85], [0.45, 0.2], goal),
}
trajectories = np.stack([states_of(xy) for xy in paths.values()])     # (N=4, T=25, 10)

fig, ax = plt.subplots(figsize=(5, 5))
draw_regions(ax, regions, "navigation-gt1")        # the discs, dashed rings at GT1's thresholds
for (label, xy), rho in zip(paths.items(), robustness(gt1, trajectories)):
    ax.plot(*xy.T, marker=".", label=f"{label}: rho(GT1) = {rho:+.3f}")
ax.plot(*goal, "y*", ms=15)
ax.set(xlim=(0, 1), ylim=(0, 1), aspect="equal", title="GT1 on four trajectories")
ax.legend(loc="lower right", fontsize=8)

# %% [markdown]
# One batched call evaluates the formula on every trajectory; `satisfied` is robustness > 0.

# %%
for phi, label in ((gt1, "GT1"), (gt2, "GT2")):
    rho = robustness(phi, trajectories)
    for name, r, ok in zip(paths, rho, satisfied(phi, trajectories)):
        print(f"{label}  {name:20s} rho = {r:+.4f}  satisfied = {ok}")

# %% [markdown]
# ## 4. Robustness of every sub-formula over time
# `subformula_traces` returns each node of the tree with its robustness at every step. The
# root at $t=0$ is the trajectory's robustness; reading the children shows *why* a path
# violates. For the "brushes blue first" path the cell below prints which part of GT1 fails, and
# when the path first enters blue's zone and first reaches green.

# %%
chosen = "brushes blue first"
parts = subformula_traces(gt1, trajectories[list(paths).index(chosen)])
fig, axes = plt.subplots(len(parts), 1, figsize=(9, 1.6 * len(parts)), sharex=True)
for ax, (node, rho) in zip(axes, parts):
    ax.step(np.arange(len(rho)), rho, where="mid")
    ax.axhline(0, color="k", lw=0.6)
    ax.set_ylabel(r"$\rho$")
    ax.set_title(to_text(node, names), fontsize=9, loc="left")
axes[-1].set_xlabel("t")
fig.suptitle(f"GT1 sub-formulas along '{chosen}'")
fig.tight_layout()
xi = trajectories[list(paths).index(chosen)]
blue = threshold(gt1, "pB_dist", ">", names)                # the until's left side
green = threshold(gt1, "pG_dist", "<", names)               # the until's right side
enters_blue = int(np.argmax(xi[:, names.index("pB_dist")] <= blue))
reaches_green = int(np.argmax(xi[:, names.index("pG_dist")] < green))
print(f"G red: rho {robustness(gt1.left, xi):+.3f} | until: rho {robustness(gt1.right, xi):+.3f}; "
      f"within {blue:g} of blue at t = {enters_blue}, within {green:g} of green at "
      f"t = {reaches_green}")
assert robustness(gt1.left, xi) > 0 >= robustness(gt1.right, xi)   # the until decides
assert enters_blue < reaches_green                                 # blue comes first

# %% [markdown]
# ## 5. Moving a threshold
# Every threshold is a parameter (`phi.params`, in a fixed pre-order; `phi.with_params`
# returns a new formula). Robustness is monotone in each threshold: non-decreasing for a
# `<` atom and non-increasing for a `>` atom. Mining exploits this to fit thresholds.
# Passing `params` of shape (M, n_params) evaluates M threshold vectors in one call.

# %%
red_margins = np.linspace(0.0, 0.4, sweep_points)
params = np.repeat(gt1.params[None], sweep_points, axis=0)
params[:, 0] = red_margins                                   # theta of "pR_dist > theta"
rho = robustness(gt1, trajectories, params=params)          # (M, N)
fig, ax = plt.subplots(figsize=(7, 3.5))
for name, curve in zip(paths, rho.T):
    ax.plot(red_margins, curve, label=name)
ax.axhline(0, color="k", lw=0.6)
ax.axvline(gt1.params[0], color="r", ls="--", lw=0.8, label=f"Table I: {gt1.params[0]:g}")
ax.set(xlabel="red margin threshold (pR_dist > theta)", ylabel="rho(GT1)",
       title="robustness is non-increasing in a '>' threshold")
ax.legend(fontsize=8)
assert (np.diff(rho, axis=0) <= 1e-12).all()

# %% [markdown]
# The largest red margin that still accepts the "via green" path is where its curve crosses
# zero; `with_params` builds that formula.

# %%
via_green = rho[:, 0]
tightest = red_margins[via_green > 0].max()
tight_gt1 = gt1.with_params(np.r_[tightest, gt1.params[1:]])
print(f"tightest red margin accepted by 'via green': {tightest:.4f}")
print("formula:", pretty(tight_gt1, names))
print("robustness:", robustness(tight_gt1, trajectories))

# %% [markdown]
# Two thresholds at once: which (red margin, green radius) pairs does the "via green" path
# satisfy? A grid of M = grid_points² parameter vectors, again in one call.

# %%
margins, greens = np.meshgrid(np.linspace(0, 0.4, grid_points), np.linspace(0, 0.3, grid_points))
grid = np.repeat(gt1.params[None], margins.size, axis=0)
grid[:, 0], grid[:, 2] = margins.ravel(), greens.ravel()       # pre-order: red, blue, green
ok = satisfied(gt1, trajectories[0], params=grid).reshape(margins.shape)
fig, ax = plt.subplots(figsize=(5, 4))
ax.pcolormesh(margins, greens, ok, cmap="Greens", shading="auto")
ax.plot(*gt1.params[[0, 2]], "r*", ms=12, label="Table I")
ax.set(xlabel="red margin (pR_dist > theta_0)", ylabel="green radius (pG_dist < theta_2)",
       title="'via green' satisfies GT1 (green area)")
ax.legend()
print(f"{ok.mean():.1%} of the grid accepts the path")

# %% [markdown]
# ## Summary
# - A pTLTL formula is an immutable tree over threshold atoms; `parse`, `pretty`, `to_latex`
#   read and print it, `phi.params` / `phi.with_params` expose the thresholds.
# - Robustness is computed bottom-up by the min/max rules of section 2; its sign
#   is satisfaction (strictly positive) or violation (`<= 0`), its size the margin.
# - `subformula_traces` shows which sub-formula decides a verdict; robustness is monotone in
#   every threshold, which is what mining (unit 4) uses to fit thresholds.
#
# ## Exercises

# %% [markdown] tags=["exercise"]
# **Exercise 1 (until by hand).** Implement $\rho(\phi_1\,\mathcal U\,\phi_2, t)$ for all $t$
# in numpy, straight from the rule of section 2, given the two traces
# $\rho(\phi_1, \cdot)$ and $\rho(\phi_2, \cdot)$ of shape (T,). Check it against
# `robustness_trace(parse("s0 < 0.5 U s0 > 0.8"), ...)` on the signal of section 2 and on 100
# random signals. Then: why is the last step's value $\rho(\phi_2, T-1)$, whatever $\phi_1$ is?

# %% tags=["solution"]
def until_trace(rho1, rho2):
    """rho(phi1 U phi2, t) for t = 0..T-1 of the traces rho(phi1, .), rho(phi2, .) (T,)."""
    T = len(rho1)
    out = np.full(T, -np.inf)
    for t in range(T):
        for t2 in range(t, T):
            out[t] = max(out[t], min(rho2[t2], np.min(rho1[t:t2], initial=np.inf)))
    return out


u_formula = parse("s0 < 0.5 U s0 > 0.8")
rng = np.random.default_rng(0)
signals = [x] + [rng.uniform(0.0, 1.0, 20) for _ in range(100)]
for sig in signals:
    ours = until_trace(0.5 - sig, sig - 0.8)
    assert np.allclose(ours, robustness_trace(u_formula, sig[:, None]))
    assert ours[-1] == sig[-1] - 0.8              # t' = T-1: the min over t'' is empty (+inf)
print(f"until by hand == package on {len(signals)} signals")

# %% [markdown] tags=["exercise"]
# **Exercise 2 (release is the dual of until).** Negation is only allowed on atoms (positive
# normal form), yet $\phi_1\,\mathcal R\,\phi_2 \equiv \neg(\neg\phi_1\,\mathcal U\,\neg\phi_2)$.
# Show from the rules of section 2 that
# $\rho(\phi_1 \mathcal R \phi_2, t) = -\rho(\neg\phi_1 \mathcal U \neg\phi_2, t)$ and check
# it numerically for `s0 > 0.8 R s0 < 0.5` on the same signals (the negation of an atom is the
# atom with the other comparison).

# %% tags=["solution"]
release = parse("s0 > 0.8 R s0 < 0.5")
negated_until = parse("s0 < 0.8 U s0 > 0.5")          # !(x > 0.8) U !(x < 0.5)
for sig in signals:
    lhs = robustness_trace(release, sig[:, None])
    rhs = -robustness_trace(negated_until, sig[:, None])
    assert np.allclose(lhs, rhs)
print("release == -(negated until) on", len(signals), "signals: min <-> max swap under negation")
