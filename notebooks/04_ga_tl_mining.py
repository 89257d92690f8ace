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
# # 04 — GA-TL-Mining: searching for a constraint
#
# *Unit 4 of the course ([COURSE.md](../COURSE.md)).*
#
# - **Goals:** compute the fitness of Eq. (6) and the size-regularised fitness of Eq. (9); fit
#   the thresholds of a formula shape to data; describe the genetic operators; run the search
#   and explain what the size penalty $\zeta$ trades.
# - **Prerequisites:** unit 1 (robustness, monotone thresholds); genetic programming over trees
#   (Koza, *Genetic Programming*, 1992, ch. 6; the ROGE algorithm, Nenzi et al. 2018, "A robust
#   genetic algorithm for learning temporal specifications from data"); dual annealing
#   (`scipy.optimize.dual_annealing`).
# - **Paper:** section IV-B, Eqs. (6)-(9).
# - **Run time (2 shared cores, see COURSE.md):** quick 25 s, full 34 s at load 2 (`make notebook`'s
#   wall time, the kernel's start included; commit 94ff676).

# %% [markdown]
# The constraint player of ILCL (paper IV-B) looks for a pTLTL formula that **accepts every
# expert demonstration** and **rejects as many learner trajectories as possible**. Its score is
# the fitness of Eq. (6),
#
# $$\mathcal{F}_k(\phi) = \frac{|\{\xi \in \Xi_{1:k} : \rho(\xi, \phi) \le 0\}|}{|\Xi_{1:k}|}
#   \cdot \prod_{\xi_E \in \Xi_E} \mathbb{1}[\rho(\xi_E, \phi) > 0], \qquad (6)$$
#
# (the paper counts $\rho < 0$; the package counts $\rho \le 0$ as violated, the pinned
# semantics, so that fitness, DFA acceptance and VR agree on ties)
#
# and a genetic algorithm searches over formula *trees* without templates; every tree's
# thresholds are fitted to the data before it is scored. Here the learner trajectories are the
# shipped *unconstrained* rollouts of navigation GT1 (straight to the goal), as in the first
# round of ILCL.

# %% tags=["parameters"]
# quick=True (what CI runs) shrinks the population and the number of generations
quick = False
seed = 0
n_random = 200
max_generations = 5

# %%
import matplotlib.pyplot as plt
import numpy as np

from ilcl_lite.data import load_demos, load_unconstrained
from ilcl_lite.logic import parse, pretty, robustness
from ilcl_lite.mining import (MiningConfig, MiningData, basis_trees, crossover,
                              fit_dual_annealing, fit_monotone, fitness, mine, mutation_a,
                              mutation_r, random_tree)
from ilcl_lite.task_specs import get_task

if quick:
    n_random, max_generations = 30, 2

# %% [markdown]
# ## 1. The data
# 20 demonstrations that satisfy GT1 and 20 unconstrained rollouts that do not. Each trajectory
# is the state sequence $s_0..s_T$ (T = 25) of the 10-D navigation state.

# %%
spec = get_task("navigation-gt1")
names = spec.feature_names
experts = load_demos(spec.name).states              # (20, 26, 10)
learners = load_unconstrained(spec.name).states     # (20, 26, 10)
print("experts", experts.shape, " learners", learners.shape)
print("GT1:", pretty(spec.gt_formula(), names))

fig, axes = plt.subplots(1, 3, figsize=(13, 3.2), sharey=True)
for ax, feature in zip(axes, ["pR_dist", "pB_dist", "pG_dist"]):
    i = names.index(feature)
    ax.plot(experts[:, :, i].T, color="C0", alpha=0.5)
    ax.plot(learners[:, :, i].T, color="C3", alpha=0.5)
    ax.set(title=feature, xlabel="t")
axes[0].plot([], color="C0", label="expert")
axes[0].plot([], color="C3", label="unconstrained")
axes[0].legend()
fig.tight_layout()

# %% [markdown]
# ## 2. Basis trees
# For each state dimension $i$ there are two parametric atoms, $s^{(i)} < \theta$ and
# $s^{(i)} > \theta$. The basis trees apply $\bigcirc, \lozenge, \square$ to each atom and
# $\mathcal{U}, \mathcal{R}$ to each ordered pair: $6\kappa + 8\kappa^2$ trees over
# $\kappa$ dimensions. We mine over the six region features (dims 4..9).

# %%
dims = [4, 5, 6, 7, 8, 9]
basis = basis_trees(dims)
print(f"{len(basis)} basis trees over {len(dims)} dimensions (6k + 8k^2 = {6 * 6 + 8 * 36})")
for phi in basis[::97]:
    print("  ", pretty(phi, names))

# %% [markdown]
# ## 3. Fitting thresholds
# Take the basis tree $\lozenge\, p^G_{dist} < \theta$. Robustness grows with $\theta$ (a `<`
# atom), so the experts accept every $\theta$ above some boundary, and the learners are rejected
# more the smaller $\theta$ is: the best threshold is the *tightest* one that still accepts
# every expert. The monotone fit finds it with a few batched evaluations; the sweep below
# shows the whole fitness curve for comparison.

# %%
data = MiningData(experts, learners)
tree = parse("F pG_dist < 0", names)
fit = fit_monotone(tree, data, np.random.default_rng(seed))
thetas = np.linspace(-0.1, 0.6, 300 if not quick else 80)
curve = fitness(robustness(tree, experts, params=thetas[:, None]),
                robustness(tree, learners, params=thetas[:, None]))
fig, ax = plt.subplots(figsize=(7, 3))
ax.plot(thetas, curve, label="fitness F(theta)")
ax.axvline(fit.formula.params[0], color="C2", ls="--",
           label=f"monotone fit: {fit.formula.params[0]:.4f} ({fit.evaluations} evaluations)")
ax.set(xlabel="theta in  F pG_dist < theta", ylabel="Eq. (6)")
ax.legend()
print(pretty(fit.formula, names), "fitness", fit.fitness)

# %% [markdown]
# With two thresholds the feasible set (every expert accepted) is a region closed under
# loosening; the best points lie on its boundary. The monotone fit searches that boundary
# along random rays and then one threshold at a time; dual annealing (the paper's choice)
# samples the whole box. Both land on the best fitness; count the evaluations.

# %%
tree2 = parse("pB_dist > 0 U pG_dist < 0", names)
grid = 60 if not quick else 25
t1, t2 = np.meshgrid(np.linspace(-0.1, 0.6, grid), np.linspace(-0.1, 0.6, grid))
params = np.stack([t1.ravel(), t2.ravel()], axis=1)
rho_e = robustness(tree2, experts, params=params)
landscape = fitness(rho_e, robustness(tree2, learners, params=params)).reshape(t1.shape)
feasible = (rho_e > 0).all(axis=1).reshape(t1.shape)
fast = fit_monotone(tree2, data, np.random.default_rng(seed))
slow = fit_dual_annealing(tree2, data, np.random.default_rng(seed), maxiter=200 if quick else 1000)
fig, ax = plt.subplots(figsize=(6, 4.5))
mesh = ax.pcolormesh(t1, t2, np.where(feasible, landscape, np.nan), shading="auto")
ax.contour(t1, t2, feasible, levels=[0.5], colors="k", linewidths=0.8)
ax.plot(*fast.formula.params, "*", color="C1", mec="k", ms=16,
        label=f"monotone ({fast.evaluations} evals)")
ax.plot(*slow.formula.params, "rx", ms=10, label=f"dual annealing ({slow.evaluations} evals)")
ax.set(xlabel="theta_1 (pB_dist > theta_1)", ylabel="theta_2 (pG_dist < theta_2)",
       title="fitness where every expert is accepted")
fig.colorbar(mesh, ax=ax)
ax.legend(loc="upper left", fontsize=8)
print("monotone      ", pretty(fast.formula, names), f"F = {fast.fitness:.3f}")
print("dual annealing", pretty(slow.formula, names), f"F = {slow.fitness:.3f}")

# %% [markdown]
# ## 4. Genetic operators
# Random trees grow from basis trees by inserting operators above random nodes. Offspring come
# from **CROSSOVER** (swap random subtrees of two parents), **MUTATION-R** (replace a node by
# one of the same kind, or remove it with its subtree) and **MUTATION-A** (insert an operator
# above a node). Every result is simplified and must be *temporally consistent*: each non-root
# node is temporal or lies below a temporal operator.

# %%
rng = np.random.default_rng(seed)
a = random_tree(basis, dims, rng)
b = random_tree(basis, dims, rng)
print("parent a      ", pretty(a, names, digits=1))
print("parent b      ", pretty(b, names, digits=1))
for child in crossover(a, b, rng):
    print("crossover     ", pretty(child, names, digits=1))
for label, op, parent in (("mutation-R    ", mutation_r, a), ("mutation-A    ", mutation_a, b)):
    child = None
    while child is None:
        child = op(parent, dims, rng)
    print(label, pretty(child, names, digits=1))

# %% [markdown]
# ## 5. Mining
# `mine` runs the whole search: initial population (basis + random trees), then generations of
# parent selection by the size-regularised fitness of Eq. (9),
#
# $$\mathcal F^\Phi_k(\phi) = \mathcal F_k(\phi) - \zeta \Big(\frac{1}{|\Phi|}\sum_{i=1}^{|\Phi|}
#   \mathcal F_k(\phi_i)\Big) \big(|\mathcal V(\phi)| - 2\big)^2, \qquad (9)$$
#
# (`ilcl_lite.mining.regularized_fitness`, $\zeta$ = `MiningConfig.zeta`), and offspring. It
# returns the tree
# ranked first by Eq. (9), so a small tree that rejects almost every learner trajectory beats a
# large one that rejects them all through an artefact of the data. It stops when that tree accepts
# every expert and rejects every learner trajectory, or at the generation cap. This is the
# paper's search, `MiningConfig.paper()`; section 6 runs the package's default beside it.

# %%
config = MiningConfig.paper(n_random=n_random, max_generations=max_generations)
result = mine(experts, learners, names=names, dims=dims, config=config, seed=seed)
print("mined:", result)
print("text: ", result.text)
for g in result.history:
    print(f"  generation {g.index}: selected {g.selected_fitness:.3f} (size {g.selected_size})  "
          f"best {g.best_fitness:.3f}  mean {g.mean_fitness:.3f}  {g.unique_formulas} trees  "
          f"{g.evaluations:.3g} evaluations  {g.seconds:.1f}s")

# %%
fig, ax = plt.subplots(figsize=(6, 3))
ax.plot([g.index for g in result.history], [g.best_fitness for g in result.history], "o-",
        label="best")
ax.plot([g.index for g in result.history], [g.selected_fitness for g in result.history], "x--",
        label="ranked first by Eq. (9)")
ax.plot([g.index for g in result.history], [g.mean_fitness for g in result.history], "s-",
        label="population mean")
ax.set(xlabel="generation", ylabel="Eq. (6) fitness", ylim=(0, 1.05))
ax.legend()

# %% [markdown]
# ## 6. The default search: exact small trees, anytime stopping, readable thresholds
# `MiningConfig()` first searches every small tree exactly (by truth tables where the features
# take few values, here by fitting every shape of up to 3 nodes), seeds the GA with the best, runs
# generations until the best tree (highest Eq. (6) fitness, then fewest nodes) stops improving,
# and returns the smallest tree of highest fitness with each threshold moved midway into the gap
# the data leave (the paper's returns the Eq. (9) winner with thresholds a hair from the data).

# %%
anytime = mine(experts, learners, names=names, dims=dims, seed=seed,
               config=MiningConfig(n_random=n_random, max_generations=max_generations))
print("paper's GA:    ", result)
print("default search:", anytime)
report = anytime.report
print(f"searched: {report.exact_trees} trees exactly ({report.exact_method}, complete up to "
      f"{report.exact_complete_size} nodes), {report.generations} GA generations, "
      f"{report.trees_fitted} shapes fitted, {report.seconds:.1f}s; stopped: {report.stopped}")

# %% [markdown]
# ## 7. What was learned
# The first round separates the demonstrations from *straight-to-goal* behaviour, so a simple
# formula can be enough; whether it is GT1 is printed below. In ILCL the next policy is trained
# under this constraint, its trajectories join the learner set, and mining runs again (unit 6).

# %%
gt = spec.gt_formula()
for label, phi in (("mined", result.formula), ("GT1", gt)):
    print(f"{label:5s} accepts {np.mean(robustness(phi, experts) > 0):.0%} of the demos, "
          f"rejects {np.mean(robustness(phi, learners) <= 0):.0%} of the unconstrained rollouts")
is_gt = pretty(result.formula, names) == pretty(gt, names)
print(f"the mined formula has {result.formula.size} nodes, GT1 {gt.size}: "
      + ("it is GT1" if is_gt else "it is not GT1; it separates this data and no more"))
print("top of the last population (ranked by Eq. 9):")
for r in result.population[:5]:
    print(f"  {r.fitness:.3f}  size {r.formula.size:2d}  {pretty(r.formula, names)}")

# %% [markdown]
# ## Summary
# - Eq. (6) scores a formula by the share of learner trajectories it rejects, and by zero if it
#   rejects a single demonstration; thresholds are fitted before a shape is scored.
# - The GA grows, crosses and mutates formula trees; Eq. (9) subtracts a size penalty scaled by
#   the population's mean fitness, so a small tree can beat a larger, slightly fitter one.
# - On the first round's data (unconstrained rollouts) a small formula can be enough (section 7
#   prints what this run mined); the rounds of unit 6 add the learner trajectories that ask for
#   more.
#
# ## Exercises

# %% [markdown] tags=["exercise"]
# **Exercise 1 (Eq. 6 by hand).** Compute the fitness of the formula mined in section 5 from its
# robustness on `experts` and `learners` alone (no `fitness` function), and compare with
# `result.fitness`.

# %% tags=["solution"]
rho_experts = robustness(result.formula, experts)
rho_learners = robustness(result.formula, learners)
f_hand = float(np.mean(rho_learners <= 0)) * float(np.all(rho_experts > 0))
print(f"Eq. (6) by hand {f_hand:.4f}, mine() reports {result.fitness:.4f}")
assert np.isclose(f_hand, result.fitness)

# %% [markdown] tags=["exercise"]
# **Exercise 2 (change $\zeta$, watch the formula change).** Make mining harder: add the GT2
# demonstrations (they touch red, so they violate GT1) to the learner set and mine over the red and
# the green distance (dims 4 and 6), with the paper's search at a small size (20 random trees, 1
# generation), once at the default $\zeta$ (`MiningConfig.zeta`) and once again at $\zeta = 1$.
# Print both winners with their Eq. (6) fitness and size. Which tree wins at large $\zeta$, and what
# does it give up? Then, on one fixed population (the first run's last one), re-rank by Eq. (9) for
# $\zeta \in \{0, 0.01, 0.1, 1\}$: prove that there the winner's $(|\mathcal V| - 2)^2$ can never
# grow with $\zeta$ (compare the two winners' inequalities; so neither can its size when no tree has
# fewer than 2 nodes), and check it. Why does the proof not cover two separate mining runs?

# %% tags=["solution"]
from ilcl_lite.mining import regularized_fitness  # noqa: E402

harder = np.concatenate([learners, load_demos("navigation-gt2").states])
runs = {}
for zeta in (MiningConfig().zeta, 1.0):
    runs[zeta] = mine(experts, harder, names=names, dims=[4, 6], seed=seed,
                      config=MiningConfig.paper(n_random=20, max_generations=1, zeta=zeta,
                                                progress=False))
    w = runs[zeta]
    print(f"mined at zeta {zeta:4.2f}: F = {w.fitness:.3f}, size {w.formula.size}, "
          f"{len(w.history) - 1} generations  {pretty(w.formula, names)}")
small, large = runs.values()
assert large.formula.size <= small.formula.size      # the direction Eq. (9) pushes, this run
print(f"zeta 1 returns a tree {small.formula.size - large.formula.size} node(s) smaller and "
      f"gives up {small.fitness - large.fitness:.3f} of Eq. (6) fitness: it rejects "
      f"{np.mean(robustness(large.formula, harder) <= 0):.0%} of the learner trajectories "
      f"instead of {np.mean(robustness(small.formula, harder) <= 0):.0%}")
# the second part, on one population: re-rank the first run's last population
F = np.array([r.fitness for r in small.population])
sizes = np.array([r.formula.size for r in small.population])
winners = []
for zeta in (0.0, 0.01, 0.1, 1.0):
    w = int(np.argmax(regularized_fitness(F, sizes, zeta)))
    winners.append(sizes[w])
    print(f"re-ranked at zeta {zeta:5.2f}: F = {F[w]:.3f}, size {sizes[w]}  "
          f"{pretty(small.population[w].formula, names)}")
# winners w1 (zeta1) and w2 (zeta2 > zeta1) of one population: adding their two optimality
# inequalities gives (zeta2 - zeta1) * mean F * (P(w1) - P(w2)) >= 0 with P = (size - 2)^2, so
# P(w2) <= P(w1): the winner's distance from 2 nodes never grows (with no tree below 2 nodes,
# its size never grows). Two mining runs evolve different populations (Eq. (9) also picks the
# parents), so between runs the size ordering is an observation, not a theorem.
penalty = [int((n - 2) ** 2) for n in winners]
print(f"smallest tree in the population: {sizes.min()} node(s); winners' (size - 2)^2: {penalty}")
assert all(b <= a for a, b in zip(penalty, penalty[1:]))
if sizes.min() >= 2:
    assert all(b <= a for a, b in zip(winners, winners[1:]))
