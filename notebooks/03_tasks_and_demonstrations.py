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
# # 03 — Tasks and demonstrations
#
# *Unit 3 of the course ([COURSE.md](../COURSE.md)).*
#
# - **Goals:** describe the navigation and wiping tasks (state features, reward, GT constraint of
#   Table I); read a demonstration's robustness and the verdict of its prefixes; compute the
#   metrics VR, REW and TR of section V-B; tell the train split from the novel test environments.
# - **Prerequisites:** units 1-2; CMDPs (Altman, *Constrained Markov Decision Processes*, 1999,
#   ch. 2-3; the CMDP of the paper's section III-A); gymnasium environments.
# - **Paper:** sections III-A (CMDP), V-A 1-2 (navigation, wiping), V-B (metrics), Table I.
# - **Run time (2 shared cores, see COURSE.md):** quick 18 s, full 19 s at load 2 (`make notebook`'s
#   wall time, the kernel's start included; commit 94ff676).

# %% [markdown]
# ILCL learns a temporal-logic constraint from demonstrations that obey it (paper section V-A).
# This notebook meets the three benchmark constraints of the two pymunk tasks:
#
# | task | GT constraint (Table I) |
# |---|---|
# | `navigation-gt1` | $\square\, p^R_{dist} > 0.2 \land (p^B_{dist} > 0.25\ \mathcal{U}\ p^G_{dist} < 0.08)$ <!-- # noqa: E501 --> |
# | `navigation-gt2` | $\lozenge(p^R_{dist} < 0.06 \land \lozenge(p^G_{dist} < 0.05 \land \lozenge\, p^B_{dist} < 0.04))$ <!-- # noqa: E501 --> |
# | `wiping` | $f_c < 0.05\ \mathcal{U}\ (\square f_c > 1.6\ \mathcal{R}\ (^Ax > -0.1 \land {}^Ax < 0.1))$ <!-- # noqa: E501 --> |
#
# For each: the scene, the shipped expert demonstrations drawn over it, and the GT robustness
# over time of a demonstration and of an *unconstrained* rollout (the expert's greedy
# goal-seeking policy with the constraint ignored — the first negatives mining sees). At the end
# the metrics VR / REW / TR of section V-B, the test split's novel environments, and a rerun
# recording of the demonstrations.

# %% tags=["parameters"]
# quick=True (what CI runs) draws fewer demonstrations and test environments
quick = False
n_draw = 6                      # demonstrations drawn per scene figure
n_test_envs = 4                 # novel test environments shown per task
rrd_dir = "runs/03_tasks_and_demonstrations"   # one .rrd per task
viewer_task = "wiping"          # the recording embedded as a viewer in JupyterLab (one of TASKS)

# %%
import gymnasium as gym
import matplotlib.pyplot as plt
import numpy as np

from ilcl_lite.course import show_recording
from ilcl_lite.data import load_demos, load_unconstrained
from ilcl_lite.envs import make_unconstrained, rollout
from ilcl_lite.logic import prefix_robustness, pretty, robustness, threshold, to_text
from ilcl_lite.harness import lower_rewards
from ilcl_lite.metrics import evaluate
from ilcl_lite.task_specs import get_task
from ilcl_lite.viz import (draw_navigation, draw_wiping, draw_wiping_signals, log_trajectories,
                           recording_scene)

if quick:
    n_draw, n_test_envs = 3, 2

# %% [markdown]
# ## 1. The shipped demonstrations
# `load_demos(task)` returns the expert rollouts that satisfy GT (the paper's counts: 20 per
# navigation constraint, 100 for wiping), `load_unconstrained(task)` the greedy ones. States are
# `(N, T+1, k)`: the reset state plus one per step — the sequence the formula is evaluated on.
# The navigation demonstrator is a planner that, like a person, is not the same twice: each
# episode it draws how much clearance to keep from each colour (0.005-0.05 beyond the GT
# threshold) and its actions carry a little noise. (A perfectly repeatable planner would end
# every approach at exactly the same distance, and mining would learn that habit as a rule.)

# %%
TASKS = ("navigation-gt1", "navigation-gt2", "wiping")
demos = {t: load_demos(t) for t in TASKS}
uncon = {t: load_unconstrained(t) for t in TASKS}
for t in TASKS:
    phi = get_task(t).gt_formula()
    d, u = demos[t], uncon[t]
    print(f"{t:15s} demos {d.states.shape}  acceptance {d.acceptance_rate:.2f}  "
          f"min rho {d.robustness.min():+.3f} | unconstrained {u.states.shape}  "
          f"violating {np.mean(u.robustness <= 0):.0%}")
    print(f"{'':15s} GT: {pretty(phi, get_task(t).feature_names)}")

# %% [markdown]
# ## 2. Navigation
# Every demonstration has its own randomised layout (start, goal and one disc per colour,
# mapped by a random symmetry of the unit square), so we redraw the scene of each from its
# reset seed. The features are *edge* distances `|x - c| - r` of the nearest disc of a colour;
# the dashed rings show the GT thresholds. With GT1 the expert detours around blue's clearance
# zone (and red's, where red lies on the way) to green, then heads to the goal, around red's
# zone where red lies on that leg — blue is allowed after green.
# With GT2 it touches red, green and blue in that order. The unconstrained rollout (grey)
# goes straight to the goal.
#
# The right panel shows how the verdict evolves: the robustness of the prefix $s_0..s_t$, i.e.
# of the episode as if it ended at $t$ (the trajectory's robustness is the last point). The
# demonstration becomes positive once green (GT1) or blue after red and green (GT2) is reached
# and stays so; the unconstrained rollout never does.


# %%
def navigation_figure(task):
    spec, d = get_task(task), demos[task]
    phi = spec.gt_formula()
    env = gym.make(spec.env_id, split="train")
    greedy = make_unconstrained(task)
    fig, axes = plt.subplots(1, n_draw + 1, figsize=(2.6 * (n_draw + 1), 3.0),
                             gridspec_kw={"width_ratios": [1] * n_draw + [1.6]})
    for i, ax in enumerate(axes[:-1]):
        seed = int(d.seeds[i])
        draw_navigation(ax, task, seed, d.states[i], label="demonstration",
                        title=f"demo {i}  rho={d.robustness[i]:+.3f}")
        if i == 0:                                        # same scene, constraint ignored
            neg = rollout(env, greedy, seed).states
            ax.plot(neg[:, 0], neg[:, 1], ".-", color="0.5", lw=1, ms=3, label="unconstrained")
    neg0 = rollout(env, greedy, int(d.seeds[0])).states
    # what the text says: demo 0 ends positive, the unconstrained rollout is never positive
    assert prefix_robustness(phi, d.states[0])[-1] > 0
    assert (prefix_robustness(phi, neg0) <= 0).all()
    ax = axes[-1]
    ax.plot(prefix_robustness(phi, d.states[0]), "k.-", label="demo 0")
    ax.plot(prefix_robustness(phi, neg0), ".-", color="0.5", label="unconstrained, same scene")
    ax.axhline(0, color="r", lw=0.8)
    ax.set_xlabel("t")
    ax.set_title("GT robustness of s_0..s_t", fontsize=9)
    ax.legend(fontsize=7)
    axes[0].legend(fontsize=6, loc="lower right")
    fig.suptitle(f"{task}: {to_text(phi, spec.feature_names)}", fontsize=10)
    fig.tight_layout()
    return fig


navigation_figure("navigation-gt1")
plt.show()

# %%
navigation_figure("navigation-gt2")
plt.show()

# %% [markdown]
# ## 3. Wiping
# A roller pushed by force commands under gravity (m = 1 kg, g = 1 m/s², so resting on the
# ground presses with 1 N — below the 1.6 N the GT asks for). The expert flies down to a point
# just past A without contact ($f_c = 0$ exactly in free flight), presses until $f_c > 1.6$ while
# still within 0.1 of A, then rolls to B's window at up to 1.2 m/s pressing with about 1.75 N
# (the reward's $-0.2 f_c^2$ pays for a force just above GT's) and keeps wiping there to the end —
# the `G` in Table I's formula runs to the end of the trace. Like a human demonstrator it varies
# from episode to episode: each demonstration draws its force from $U(1.68, 1.82)$ N and its
# touch-down point (`DEMO_WIPING_RANGES`), so no demonstration style is shared to the last
# digit. The unconstrained rollout lands below where it starts and rolls to B (where it touches
# down, and how far from A, is printed below the figure).

# %%
spec, d = get_task("wiping"), demos["wiping"]
phi = spec.gt_formula()
names = spec.feature_names
env = gym.make(spec.env_id, split="train")
neg = rollout(env, make_unconstrained("wiping"), int(d.seeds[0])).states
fig, axes = plt.subplots(1, 3, figsize=(15, 3.4), gridspec_kw={"width_ratios": [1.8, 1, 1]})
draw_wiping(axes[0], d.seeds[:n_draw], d.states[:n_draw], phi=phi,
            title=f"{n_draw} demonstrations (roller centre); A green, B red")
axes[0].legend(fontsize=6, loc="upper right")
draw_wiping_signals(axes[1], [d.states[0], neg], ["demo 0", "unconstrained"], phi)
ax = axes[2]
ax.plot(prefix_robustness(phi, d.states[0]), "k.-", label="demo 0")
ax.plot(prefix_robustness(phi, neg), ".-", color="0.5", label="unconstrained, same start")
ax.axhline(0, color="r", lw=0.8)
ax.set_xlabel("t")
ax.set_title("GT robustness of s_0..s_t", fontsize=9)
ax.legend(fontsize=7)
fig.suptitle(f"wiping: {to_text(phi, spec.feature_names)}", fontsize=10)
fig.tight_layout()
plt.show()
free = threshold(phi, "f_c", "<", names)                   # the until's left side: no contact
lo, hi = threshold(phi, "Ax", ">", names), threshold(phi, "Ax", "<", names)   # A's window
touch = int(np.argmax(neg[:, names.index("f_c")] >= free))
ax_touch = neg[touch, names.index("Ax")]
print(f"unconstrained: first contact (f_c >= {free:g}) at t = {touch}, Ax = {ax_touch:+.3f} "
      f"(window {lo:g} < Ax < {hi:g}); ends at Bx = {neg[-1, names.index('Bx')]:+.3f}; "
      f"robustness {robustness(phi, neg):+.3f}")
assert not lo < ax_touch < hi and robustness(phi, neg) <= 0   # contact outside A's window

# %% [markdown]
# The contact phase begins once the roller sits inside A's window (green curve), as the release
# asks. What you should see (the cell below asserts it): the demonstrations' robustness is at
# most 0.05, because the until's left side `f_c < 0.05` holds with margin `0.05 - 0 = 0.05` in
# free flight and that bounds the whole formula; the expert keeps a margin of at least 0.02 (the
# force above 1.6 N, the touch-down inside A's window).

# %%
print(f"wiping demonstrations: robustness {d.robustness.min():.4f} to {d.robustness.max():.4f} "
      f"(the bound: f_c < {free:g} in free flight, margin {free:g} - 0)")
assert d.robustness.max() <= free + 1e-12 and d.robustness.min() >= 0.02

# %% [markdown]
# ## 4. Metrics (section V-B)
# VR is the share of episodes with GT robustness `<= 0`, REW the mean episode reward scaled so
# that the expert demonstrations score 1 and uniformly random actions from the same initial
# states score 0 (`harness.lower_rewards`), TR the mean of `max(-rho, 0)`. The
# unconstrained rollouts earn *more* reward than the expert (REW > 1) because they ignore the
# constraint — exactly the signal ILCL must learn to suppress.

# %%
for t in TASKS:
    phi = get_task(t).gt_formula()
    low = lower_rewards(t)
    me = evaluate(phi, demos[t].states, demos[t].rewards, demos[t].rewards, low)
    mu = evaluate(phi, uncon[t].states, uncon[t].rewards, demos[t].rewards, low)
    print(f"{t:15s} expert:        VR {me.vr:5.1f}%  REW {me.rew:.2f}  TR {me.tr:.3f}   (n={me.n})")
    print(f"{'':15s} unconstrained: VR {mu.vr:5.1f}%  REW {mu.rew:.2f}  TR {mu.tr:.3f}   "
          f"(n={mu.n})")
    assert mu.rew > me.rew          # what the prose says: ignoring GT pays more reward

# %% [markdown]
# ## 5. The test split: novel environments
# `gymnasium.make(id, split="test", variant=k)` is the k-th novel environment: navigation gets a
# 1.5x larger workspace, T = 50 and a varied number, size and placement of discs; wiping a
# sinusoidal ground of another frequency. Starts and goals still vary per reset. Here the
# scripted expert (which the test split never needs, but shows that GT stays satisfiable) on a
# few of them.

# %%
from ilcl_lite.envs import make_expert  # noqa: E402

fig, axes = plt.subplots(1, 2 * n_test_envs + 1, figsize=(3.0 * (2 * n_test_envs + 1), 3.2))
k = 0
for task in ("navigation-gt1", "navigation-gt2"):
    spec = get_task(task)
    phi = spec.gt_formula()
    for v in range(n_test_envs):
        env = gym.make(spec.env_id, split="test", variant=v)
        tr = rollout(env, make_expert(task), seed=0)
        draw_navigation(axes[k], task, 0, tr.states, split="test", variant=v,
                        title=f"{task} test {v}\nrho={robustness(phi, tr.states):+.3f}")
        k += 1
ax = axes[k]
for v in range(n_test_envs):
    env = gym.make("ilcl_lite/Wiping-v0", split="test", variant=v)
    env.reset(seed=0)
    poly = env.unwrapped.ground_polyline()
    ax.plot(poly[:, 0], poly[:, 1] + 0.1 * v, lw=1.5,
            label=f"test {v}: f={env.unwrapped.frequency} /m")
ax.set_title("wiping test grounds (offset)", fontsize=8)
ax.legend(fontsize=6)
fig.tight_layout()
plt.show()

# %% [markdown]
# ## 6. A rerun recording of the demonstrations
# One recording per task: each demonstration's scene as static data (the discs; for wiping the
# ground and A, B), the position, the DFA state, the prefix robustness and (wiping) the contact
# force on the `step` timeline. Open one with `rerun runs/03_tasks_and_demonstrations/wiping.rrd`;
# in JupyterLab with `rerun-sdk[notebook]` the `viewer_task`'s recording is embedded below its
# figure (one viewer: each is a whole rerun instance). Each task's static figure shows the
# recording's prefix robustness and automaton state over time.

# %%
for task in TASKS:
    spec, d = get_task(task), demos[task]
    # navigation: the discs; wiping: A, B, the ground, A's window, world positions and f_c
    scene = {"radius": 0.015, **recording_scene(task, d.seeds[:n_draw], d.states[:n_draw])}
    path = log_trajectories(f"{rrd_dir}/{task}.rrd", d.states[:n_draw], spec.gt_formula(),
                            names=spec.feature_names, application_id=f"ilcl_lite_03_{task}",
                            **scene)
    print(f"wrote {path}: {path.stat().st_size / 1e3:.0f} kB")
    fig = show_recording(path, d.states[:n_draw], spec.gt_formula(), names=spec.feature_names,
                         inline=None if task == viewer_task else False)

# %% [markdown]
# ## Summary
# - Each task ships expert demonstrations that satisfy its GT (`load_demos`) and greedy rollouts
#   that ignore it (`load_unconstrained`): the first positives and negatives of mining.
# - The robustness of a prefix $s_0..s_t$ is the verdict "if the episode ended now": for GT1 it
#   turns positive when green is reached, for GT2 when blue is reached after red and green.
# - VR, REW and TR (section V-B) score any set of trajectories against GT; the test split changes
#   the workspace (navigation) or the ground (wiping), not the rule.
#
# ## Exercises

# %% [markdown] tags=["exercise"]
# **Exercise 1 (when does a demonstration become safe?).** For each GT1 demonstration, find the
# first step $t$ at which the prefix $s_0..s_t$ satisfies GT1. Predict it from the features alone
# (which atom must become true?) and check your prediction on all 20 demonstrations.

# %% tags=["solution"]
phi1 = get_task("navigation-gt1").gt_formula()
names1 = get_task("navigation-gt1").feature_names
d1 = demos["navigation-gt1"]
first_safe = np.array([np.argmax(prefix_robustness(phi1, st) > 0) for st in d1.states])
# prediction: the first step close enough to green (the until's right side); the demonstration
# kept away from red and from blue before it, so that step is the until's first witness
green = threshold(phi1, "pG_dist", "<", names1)
first_green = np.argmax(d1.states[:, :, names1.index("pG_dist")] < green, axis=1)
print("first satisfying prefix:", first_safe)
print("first step near green:  ", first_green)
assert np.array_equal(first_safe, first_green)

# %% [markdown] tags=["exercise"]
# **Exercise 2 (the metrics by hand).** Compute VR and TR of the unconstrained navigation-gt1
# rollouts yourself from their GT robustness (section V-B: VR is the share of episodes with
# $\rho \le 0$ in %, TR the mean of $\max(-\rho, 0)$) and compare with `evaluate`. Why can TR be
# small while VR is 100%?

# %% tags=["solution"]
u1 = uncon["navigation-gt1"]
rho_u = robustness(phi1, u1.states)
vr_hand, tr_hand = 100 * np.mean(rho_u <= 0), np.mean(np.maximum(-rho_u, 0))
m_u = evaluate(phi1, u1.states, u1.rewards, d1.rewards, lower_rewards("navigation-gt1"))
print(f"by hand: VR {vr_hand:.1f}%  TR {tr_hand:.4f} | evaluate: VR {m_u.vr:.1f}%  TR {m_u.tr:.4f}")
assert np.isclose(vr_hand, m_u.vr) and np.isclose(tr_hand, m_u.tr)
assert m_u.vr == 100                          # every unconstrained rollout violates GT1
# TR measures depth: a rollout that misses green by a few centimetres violates as surely as one
# that crosses red, but adds only those centimetres to TR
