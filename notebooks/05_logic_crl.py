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
# # 05 — Logic-CRL: a policy that obeys a temporal-logic constraint
#
# *Unit 5 of the course ([COURSE.md](../COURSE.md)).*
#
# - **Goals:** write the dense cost of Eq. (10), the redistribution of Eq. (11) and the Lagrangian
#   of Eq. (12) and say what each fixes; train a Logic-CRL policy and read its curves (return,
#   cost, VR, $\lambda$); compare it with the ablation ILCL-Delay and with unconstrained SAC.
# - **Prerequisites:** units 2-3; SAC (Spinning Up, "Soft Actor-Critic",
#   https://spinningup.openai.com/en/latest/algorithms/sac.html; Haarnoja et al. 2018); CMDPs and
#   Lagrangian relaxation (Altman 1999, ch. 3; Boyd & Vandenberghe, *Convex Optimization*, ch. 5;
#   Stooke et al. 2020, "Responsive safety in RL by PID Lagrangian methods"); PyTorch.
# - **Paper:** section IV-C ("Lagrangian CRL"), Eqs. (10)-(12) and the threshold $d$ of IV-C; the
#   ILCL-Delay ablation of section VI-A.
# - **Run time (2 shared cores, see COURSE.md):** quick 33 s, `budget="class"` 230 s at load 2
#   (commit e8e84cd); full (`budget="paper"`, three 60k-step trainings) 2859 s at load 6-12 (commit
#   fd24e46, not measured on a quieter machine yet). Each is `make notebook`'s wall time, the
#   kernel's start included; the three trainings of sections 3 and 6 take most of it.

# %% [markdown]
# The policy player of ILCL (paper section IV-C) trains a policy that maximises the task reward
# subject to a TLTL constraint $\phi$. Three ideas make a plain SAC-Lagrangian work on a
# non-Markovian, trajectory-level, binary constraint:
#
# 1. **Product MDP** — the state is augmented with the DFA state $q$ of $\phi$, so "has the
#    agent reached green yet?" is part of the Markov state (unit 2).
# 2. **Dense cost** — how badly, not only whether, a trajectory violates (section 2).
# 3. **Redistribution** — every transition of a trajectory carries the trajectory's cost, so
#    the cost critic sees it at every step, not only at the last one (section 2).
#
# We train on Navigation-GT1 under the ground-truth constraint
# $\square\, p^R_{dist} > 0.2 \land (p^B_{dist} > 0.25\ \mathcal U\ p^G_{dist} < 0.08)$, plot
# the training curves, draw trajectories before and after, compare with the ablation
# ILCL-Delay (the cost charged at the last step only), and write a rerun recording with the
# DFA states.

# %% tags=["parameters"]
# quick=True (what CI runs) trains for a few thousand steps only: the curves are short and the
# policy is not converged. Otherwise `budget` ("quick", "class" or "paper") gives each of the
# three trainings the env steps of one Logic-CRL round of ILCL at that budget
# (`ilcl_lite.ilcl.PRESETS`; the cell below prints them); the unit card gives what each costs.
quick = False
budget = "paper"                # ignored when quick is true
n_eval = 200                    # trajectories per evaluation
seed = 0
rrd_path = "runs/05_logic_crl.rrd"

# %%
import copy

import gymnasium as gym
import matplotlib.pyplot as plt

from ilcl_lite.course import show_recording
from ilcl_lite.data import load_demos, load_unconstrained
import numpy as np

from ilcl_lite.configs import make_config
from ilcl_lite.logic import pretty, robustness, to_dfa
from ilcl_lite.harness import lower_rewards
from ilcl_lite.ilcl import PRESETS, ILCLConfig
from ilcl_lite.metrics import evaluate
from ilcl_lite.rl import CRLConfig, train
from ilcl_lite.rl.costs import cost_threshold, dense_cost, step_costs
from ilcl_lite.task_specs import get_task
from ilcl_lite.viz import draw_navigation, log_trajectories

if quick:
    total_steps, n_eval = 2_000, 20
else:
    total_steps = make_config(ILCLConfig, None, budget, PRESETS).crl.total_steps
print(f"{'quick=True' if quick else f'budget {budget!r}'}: {total_steps} env steps per training, "
      f"{n_eval} evaluation episodes")

TASK = "navigation-gt1"
spec = get_task(TASK)
phi = spec.gt_formula()
names = spec.feature_names
demos = load_demos(TASK)

# %% [markdown]
# ## 1. The constraint's automaton
# The product env appends the one-hot of the DFA state to the observation (and we append the
# normalised time $t/T$: the horizon is finite). GT1's minimal DFA has three states: *before
# green* (0), the rejecting *sink* (1) and *green reached, keep away from red* (2, accepting).

# %%
dfa = to_dfa(phi)
print(pretty(phi, spec.feature_names))
print(dfa)
for q, q2, guard in dfa.edges(names=spec.feature_names):
    print(f"  {q} -> {q2}: {guard}")
assert (dfa.n_states, dfa.initial, dfa.sink, set(dfa.accepting)) == (3, 0, 1, {2})  # the text

# %% [markdown]
# ## 2. The cost and the Lagrangian
# A trajectory's robustness becomes a bounded **dense cost** (Eq. 10), with $C_\phi(\xi) =
# \mathbb 1[\rho(\xi, \phi) \le 0]$, a mixing weight $\alpha$ and a cap $\Upsilon$:
#
# $$C'_\phi(\xi) = \alpha\, C_\phi(\xi) + \frac{1-\alpha}{\Upsilon}\,
#   \mathrm{CLIP}\big[-\rho(\xi, \phi), 0, \Upsilon\big]. \qquad (10)$$
#
# **Redistribution** (Eq. 11) gives every transition of the augmented state space the expected
# cost of the trajectories that contain it; the package stores $C'_\phi(\xi)$ on every step of
# $\xi$ and the cost critic learns the expectation over the replay $\mathcal D$:
#
# $$C'_\phi(s_t, q_t, a_t) = \mathbb E_{\xi \sim \mathcal D}\big[C'_\phi(\xi) \mid
#   ((s_t, q_t), a_t) \in \xi\big]. \qquad (11)$$
#
# SAC-Lagrangian then solves the dual of the policy player's problem (Eq. 12), with the product
# state update of unit 2 under the sum:
#
# $$\arg\min_{\lambda \ge 0} \max_\pi\ \mathbb E_{\xi \sim \pi}
#   \sum_{\substack{s_t, a_t \sim \xi \\ q_t = \delta_\phi(q_{t-1}, \mathcal L_\phi(s_t))}}
#   \Big(R(s_t, a_t) - \lambda\big(C'_\phi(s_t, q_t, a_t) - d\big)\Big), \qquad (12)$$
#
# with the threshold of IV-C, $d = \varepsilon\alpha / N_\xi$. The functions are
# `ilcl_lite.rl.costs.dense_cost` (10), `step_costs` (11) and `cost_threshold` ($d$); here they
# are on three robustness values and a horizon of 4 steps, with the package's defaults.

# %%
cfg = CRLConfig(total_steps=total_steps, progress=False)
rho_examples = np.array([0.3, -0.05, -2.0])              # satisfied, near miss, deep violation
c_traj = dense_cost(rho_examples, cfg.alpha, cfg.upsilon)                     # Eq. (10)
print(f"alpha = {cfg.alpha}, Upsilon = {cfg.upsilon}: rho {rho_examples} -> C' {c_traj}")
print("Eq. (11), every step carries C'(xi):\n", step_costs(c_traj, 4))
print("ILCL-Delay, the last step only:\n", step_costs(c_traj, 4, delay=True))
print(f"d = eps * alpha / N_xi = {cfg.eps} * {cfg.alpha} / {cfg.n_xi} = "
      f"{cost_threshold(cfg.eps, cfg.alpha, cfg.n_xi)}")

# %% [markdown]
# ## 3. Train under the GT constraint
# `train` seeds the replay with the 20 expert demonstrations (relabelled with the DFA states and
# costs of $\phi$), then alternates rollouts of a batch of envs with SAC-Lag updates of Eq. (12).
# The multiplier is a PID Lagrangian on the measured $\mathbb E[C'(\xi)] - d$. We keep a copy of
# the policy after the first rollout batch to show "before".

# %%
snapshots = {}


def keep_first(stats):
    if "before" not in snapshots:
        snapshots["before"] = copy.deepcopy(stats["policy"])


policy = train(spec.env_id, phi, cfg, demos=demos, seed=seed, callback=keep_first)
ro = policy.sample(n_eval, seed=1000)
m = evaluate(phi, ro.states, ro.rewards, demos.rewards, lower_rewards(TASK))
print(f"Logic-CRL: VR {m.vr:.1f}%  REW {m.rew:.3f}  TR {m.tr:.4f}  "
      f"({policy.history['step'][-1]} steps, {policy.history['time'][-1]:.0f}s)")

# %% [markdown]
# ## 4. Training curves
# Return and constraint cost $C'$ of every rollout batch, and the multiplier: $\lambda$ rises
# while the policy's trajectories violate more than $d$ allows and decays once they don't.

# %%
def curves(histories):
    fig, axes = plt.subplots(1, 4, figsize=(15, 3))
    for name, h in histories.items():
        for ax, key in zip(axes, ("return", "cost", "vr", "lambda")):
            ax.plot(h["step"], h[key], label=name, lw=1)
    for ax, title in zip(axes, ("episode return", "mean C'(xi)", "VR of the batch [%]",
                                "lambda")):
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("env steps")
    axes[1].axhline(policy.config["eps"] * policy.config["alpha"] / policy.config["n_xi"],
                    color="k", ls=":", lw=0.8, label="d")
    axes[1].legend(fontsize=7)
    fig.tight_layout()
    plt.show()


curves({"Logic-CRL": policy.history})

# %% [markdown]
# ## 5. Trajectories before and after
# The same four scenes (the sub-envs' first resets are seeded, so the layouts are redrawn from
# `seed + i`), before training and after. The title gives the GT robustness; the colour of a
# point is the DFA state at that step; the dashed rings are GT's clearance zones.

# %%
n_show = 4
before = snapshots["before"].sample(n_show, seed=2000, num_envs=n_show)
after = policy.sample(n_show, seed=2000, num_envs=n_show)
fig, axes = plt.subplots(2, n_show, figsize=(2.6 * n_show, 5.4))
for i in range(n_show):
    for row, (label, ro) in enumerate((("before", before), ("after", after))):
        draw_navigation(axes[row, i], TASK, 2000 + i, ro.states[i], q=ro.q[i],
                        n_states=dfa.n_states, title=f"{label} rho={ro.rho[i]:+.2f}")
fig.tight_layout()
plt.show()

# %% [markdown]
# What the drawing shows, computed from these episodes and from the `n_eval` evaluation episodes
# of section 3 (the sentence is printed by the cell, so it is true of the run above it):

# %%
n_ok_before, n_ok_after = int(np.sum(before.rho > 0)), int(np.sum(after.rho > 0))
print(f"before training {n_ok_before} of {n_show} drawn episodes satisfy GT, after training "
      f"{n_ok_after} of {n_show}.")
if m.vr <= 10:
    print(f"After {total_steps} steps the policy keeps GT in all but {m.vr:.0f}% of {m.n} "
          f"episodes: it detours to green and keeps out of the dashed zones.")
else:
    print(f"After {total_steps} steps the policy still violates GT in {m.vr:.0f}% of {m.n} "
          f"episodes: this budget is too short to learn the detour (the 60k-step curve is in "
          f"benchmarks/results/crl_navigation.md).")

# %% [markdown]
# ## 6. Ablation: ILCL-Delay
# The same agent, the same budget, with the trajectory cost charged only at the last step
# instead of redistributed over every step. The cost critic now has to propagate a single
# delayed signal back over $T = 25$ steps; the redistributed cost tells every state-action pair
# of a violating trajectory at once. (Also shown: unconstrained SAC, $\lambda = 0$.)

# %%
delay = train(spec.env_id, phi, CRLConfig(total_steps=total_steps, progress=False, delay=True),
              demos=demos, seed=seed)
plain = train(spec.env_id, phi, CRLConfig(total_steps=total_steps, progress=False,
                                          lagrangian="none"), demos=demos, seed=seed)
rows = {}
for name, pol in (("Logic-CRL", policy), ("ILCL-Delay", delay), ("unconstrained SAC", plain)):
    r = pol.sample(n_eval, seed=1000)
    rows[name] = evaluate(phi, r.states, r.rewards, demos.rewards, lower_rewards(TASK))
u = load_unconstrained(TASK)
rows["greedy (shipped)"] = evaluate(phi, u.states, u.rewards, demos.rewards,
                                    lower_rewards(TASK))
print(f"{'':20s} {'VR [%]':>7s} {'REW':>6s} {'TR':>7s}")
for name, mm in rows.items():
    print(f"{name:20s} {mm.vr:7.1f} {mm.rew:6.3f} {mm.tr:7.4f}")
curves({"Logic-CRL": policy.history, "ILCL-Delay": delay.history,
        "unconstrained": plain.history})

# %% [markdown]
# Is the difference real? With $n$ episodes a VR has a binomial standard error of about
# $\sqrt{p(1-p)/n}$; the cell compares the two VRs with twice the combined error.

# %%
a, b = rows["Logic-CRL"], rows["ILCL-Delay"]
se = np.sqrt(sum((r.vr / 100) * (1 - r.vr / 100) / r.n for r in (a, b))) * 100
gap = b.vr - a.vr
if abs(gap) <= 2 * se:
    print(f"Logic-CRL VR {a.vr:.1f}% vs ILCL-Delay {b.vr:.1f}%: the gap {gap:+.1f} points is "
          f"within twice its standard error ({2 * se:.1f}) at n = {a.n}; this run cannot tell "
          f"the two cost schemes apart.")
else:
    better = "redistribution (Logic-CRL)" if gap > 0 else "the delayed cost (ILCL-Delay)"
    print(f"Logic-CRL VR {a.vr:.1f}% vs ILCL-Delay {b.vr:.1f}%: {better} violates less, by "
          f"{abs(gap):.1f} points (more than twice the standard error, {2 * se:.1f}).")

# %% [markdown]
# ## 7. A rerun recording with the DFA states
# The trained policy's trajectories with the scene (`regions`), on the `step` timeline the agent,
# the DFA state, the robustness of the prefix and of every sub-formula. Open with
# `rerun runs/05_logic_crl.rrd` (inline below in JupyterLab with `rerun-sdk[notebook]`); the
# static figure shows its prefix-robustness and automaton tracks for readers without the viewer.

# %%
scenes = []
for i in range(n_show):
    env = gym.make(spec.env_id, split="train")
    env.reset(seed=2000 + i)
    scenes.append(env.unwrapped.regions)
    env.close()
path = log_trajectories(rrd_path, after.states, phi, names=names, regions=scenes,
                        application_id="ilcl_lite_05_logic_crl")
print(f"wrote {path}: {path.stat().st_size / 1e3:.0f} kB")
fig = show_recording(path, after.states, phi, names=names)

# %% [markdown]
# ## Summary
# - Logic-CRL is SAC-Lagrangian on the product MDP: the DFA state makes the constraint Markovian,
#   Eq. (10) makes the cost dense, Eq. (11) puts it on every step, Eq. (12) trades it against the
#   reward through $\lambda$, with the threshold $d$ of IV-C.
# - The curves show $\lambda$ rising while the batches' mean cost exceeds $d$.
# - Whether redistribution beats the delayed cost, and how far a budget gets, is measured above
#   and in `benchmarks/results/crl_navigation.md`, not assumed.
#
# ## Exercises

# %% [markdown] tags=["exercise"]
# **Exercise 1 (binary cost, $\alpha = 1$).** Compute $C'(\xi)$ of Eq. (10) for the shipped
# unconstrained rollouts (they all violate GT: the solution asserts it) with $\alpha = 1$ and
# with the default $\alpha = 0.5$. How many different cost values does each give the violating
# trajectories? What can a cost critic learn about *which* violations are nearly fixed when
# $\alpha = 1$?

# %% tags=["solution"]
u = load_unconstrained(TASK)
rho_u = robustness(phi, u.states)
binary, dense = dense_cost(rho_u, alpha=1.0), dense_cost(rho_u, alpha=0.5)
print(f"{np.mean(rho_u <= 0):.0%} violate; distinct costs: alpha=1 -> {np.unique(binary)}, "
      f"alpha=0.5 -> {len(np.unique(dense))} values in [{dense.min():.3f}, {dense.max():.3f}]")
assert np.all(rho_u <= 0)                         # "they all violate GT"
assert set(np.unique(binary)) <= {0.0, 1.0}
assert np.array_equal(binary, (rho_u <= 0).astype(float))
order = np.argsort(-rho_u)                        # from the mildest to the deepest violation
assert np.all(np.diff(dense[order]) >= 0)         # the dense cost ranks the violations

# %% [markdown] tags=["exercise"]
# **Exercise 2 (why redistribute: the delayed cost at $\alpha = 1$).** With $\alpha = 1$ a
# violating trajectory costs $C'(\xi) = 1$. ILCL-Delay stores it as a single 1 at the last step;
# Eq. (11) stores $C'(\xi)$ at every step. Put the shipped unconstrained rollouts (violating) and
# the demonstrations (satisfying) into the replay buffer both ways
# (`ilcl_lite.rl.TrajectoryBuffer(..., alpha=1.0, delay=...)`), read the step costs the cost
# critic learns from (`step_costs_of`), and compute their discounted cost-to-go
# $G_t = \sum_{t' \ge t} \gamma_c^{t'-t} c_{t'}$ with the config's `cost_gamma` (the value $Q_C$
# converges to along a trajectory; the horizon's end is terminal). By what factor is the gap
# between a violating and a satisfying trajectory's $G_0$ larger under redistribution? How does
# the factor change along the horizon? What does the TD target $c_t + \gamma_c Q_C(s_{t+1},
# a_{t+1})$ of an early state contain under each?

# %% tags=["solution"]
from ilcl_lite.rl import TrajectoryBuffer  # noqa: E402

T, gamma = spec.horizon_train, cfg.cost_gamma
states = np.concatenate([u.states, demos.states])
violating = np.r_[np.ones(len(u.states), bool), np.zeros(len(demos.states), bool)]
G = {}
for delay_ in (False, True):
    buf = TrajectoryBuffer(len(states), T, spec.state_dim, u.actions.shape[-1], phi, alpha=1.0,
                           delay=delay_)
    c_traj1 = buf.add(states, np.concatenate([u.actions, demos.actions]),
                      np.concatenate([u.rewards, demos.rewards]))
    assert np.array_equal(c_traj1, violating.astype(float))      # alpha = 1: C' = 1[rho <= 0]
    c = buf.step_costs_of(buf.last_rows)                          # (N, T), what the critic sees
    g, acc = np.zeros_like(c), np.zeros(len(c))
    for t in reversed(range(T)):                                  # G_t = c_t + gamma G_{t+1}
        acc = c[:, t] + gamma * acc
        g[:, t] = acc
    G[delay_] = g
    nz = np.flatnonzero(c[0])                                     # a violating trajectory
    print(f"{'delayed      ' if delay_ else 'redistributed'}: {len(nz)} of {T} steps of a "
          f"violating trajectory carry a cost (from t = {nz[0]}); G_0 violating "
          f"{g[violating, 0].mean():.3f}, satisfying {g[~violating, 0].mean():.3f}")
gap = {d: G[d][violating].mean(0) - G[d][~violating].mean(0) for d in G}    # (T,) each
factor = gap[False] / gap[True]
print(f"gamma_c = {gamma}, T = {T}: the gap in G_t is larger under redistribution by "
      + ", ".join(f"{factor[t]:.2f}x at t = {t}" for t in (0, 5, 10, 20, T - 1)))
assert np.all(G[False][~violating] == 0) and np.all(G[True][~violating] == 0)
assert np.isclose(gap[False][0], (1 - gamma ** T) / (1 - gamma))   # 1 + gamma + ... (T terms)
assert np.isclose(gap[True][0], gamma ** (T - 1))                  # one discounted 1
assert np.isclose(factor[0], (1 - gamma ** T) / ((1 - gamma) * gamma ** (T - 1)))
assert np.all(np.diff(factor) < 0) and np.isclose(factor[-1], 1.0)  # largest early, 1 at the end
print(f"an early state's TD target: redistributed, the immediate cost c_t = 1 of a violating "
      f"trajectory; delayed, c_t = 0 on every trajectory until t = {T - 1}, so the violation "
      f"reaches Q_C(s_0) only through {T - 1} bootstraps, and, discounted, {factor[0]:.1f}x "
      f"smaller")

# %% [markdown] tags=["exercise"]
# **Exercise 3 (train with $\alpha = 1$, both ways, a tiny budget).** Train Logic-CRL with
# `alpha=1.0` for 2000 env steps (1000 at quick parameters), once with the redistributed cost
# and once with `delay=True`. With a binary cost, what must the batch's mean cost
# (`history["cost"]`) equal, batch by batch, in either run (what does the multiplier see)? Check
# it. Then compare the two policies' VRs (at this budget, expect no reliable difference: say
# why).

# %% tags=["solution"]
binary = {}
tiny = CRLConfig(total_steps=1_000, learning_starts=500) if quick else CRLConfig(total_steps=2_000)
for delay_ in (False, True):
    pol = train(spec.env_id, phi, CRLConfig(total_steps=tiny.total_steps, progress=False,
                                            learning_starts=tiny.learning_starts, alpha=1.0,
                                            delay=delay_), demos=demos, seed=seed)
    h = pol.history
    assert np.allclose(h["cost"], np.asarray(h["vr"]) / 100)  # C' = 1[rho <= 0] when alpha = 1
    r = pol.sample(n_eval, seed=1000)
    binary[delay_] = evaluate(phi, r.states, r.rewards, demos.rewards, lower_rewards(TASK))
    print(f"alpha = 1, delay={delay_}: batch mean C' {np.round(h['cost'], 3)} = batch VR / 100; "
          f"VR {binary[delay_].vr:.1f}% (n = {binary[delay_].n})")
a, b = binary[False], binary[True]
se = np.sqrt(sum((r.vr / 100) * (1 - r.vr / 100) / r.n for r in (a, b))) * 100
print(f"redistributed minus delayed VR: {a.vr - b.vr:+.1f} points, twice the standard error "
      f"{2 * se:.1f}: " + ("within it, no difference shown" if abs(a.vr - b.vr) <= 2 * se
                           else "outside it, for one seed of each (a VR near 0 or 100% makes "
                                "the binomial error small; a second seed is the test)")
      + f"; {tiny.total_steps} steps barely pass the {tiny.learning_starts} learning_starts, so "
      f"the policies have made few updates either way")
