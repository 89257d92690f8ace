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
# # 08 — Peg-in-shallow-hole
#
# *Unit 8 of the course ([COURSE.md](../COURSE.md)).*
#
# - **Goals:** read a contact-rich constraint (eventually, release, always nested) on a finite
#   trace; find the witness step of its `F`; see why a straight insertion earns the reward and
#   still violates; notice what mixed units (degrees and metres) do to robustness.
# - **Prerequisites:** units 1 and 3; rigid-body contact simulation at the level of the MuJoCo
#   documentation's "Overview" and "Computation" chapters (https://mujoco.readthedocs.io).
# - **Paper:** section V-A 3 (peg-in-shallow-hole), Table I.
# - **Run time (2 shared cores, see COURSE.md):** quick 32 s, full 36 s at load 3 (`make notebook`'s
#   wall time, the kernel's start included; commit 94ff676).

# %% [markdown]
# The contact-rich task of the paper (section V-A 3): a planar parallel-jaw gripper holds a thin
# peg (4 x 50 mm) above a shallow slot (10 mm wide, 3 mm deep) whose frame $\Sigma_h$ is tilted by
# $\theta^h$. The reward pays for bringing the peg's tip down to the slot's bottom; the
# ground-truth constraint of Table I asks for a particular *way* of inserting:
#
# $$\lozenge\big({}^{\Sigma_h}\theta^{peg} > 34.88^\circ
#   \land ({}^{\Sigma_h}\theta^{peg} < 4.217^\circ\ \mathcal{R}\ d^{peg}_{jaw} < 0.0053)
#   \land \square\, d^{peg}_{hole} < 0.0072\big)$$
#
# Read on a finite trace: at some step $t$ the peg is tilted past 34.88°, and from $t$ on
# (i) the peg stays within 7.2 mm of the hole to the end of the episode and (ii) it stays within
# 5.3 mm of a jaw up to (and including) the first step it is back below 4.217°. So: tilt, put
# the peg's corner on the hole, pivot upright about it without losing the grasp, insert. A
# straight insertion earns the same reward but never tilts — it violates the `F`.
#
# The simulation is MuJoCo (real contacts, a PD controller inside each 50 ms step); the model,
# units and every choice the paper leaves open are in the docstring of `ilcl_lite.envs.peg`.

# %% tags=["parameters"]
# quick=True (what CI runs) draws fewer frames and test rollouts
quick = False
n_frames = 6                       # snapshots of the demonstration
n_test_seeds = 5                   # expert rollouts per novel test tilt
rrd_path = "runs/08_peg_in_shallow_hole.rrd"

# %%
import os

os.environ.setdefault("MUJOCO_GL", "egl")  # headless offscreen rendering, if the GPU/driver allows


import gymnasium as gym  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ilcl_lite.data import load_demos, load_unconstrained  # noqa: E402
from ilcl_lite.envs import make_expert, make_unconstrained, rollout  # noqa: E402
from ilcl_lite.envs import peg as P  # noqa: E402
from ilcl_lite.envs.peg_expert import DEMO_PEG_RANGES  # noqa: E402
from ilcl_lite.logic import (atom_thresholds, pretty, robustness, robustness_trace,  # noqa: E402
                             threshold)
from ilcl_lite.harness import lower_rewards  # noqa: E402
from ilcl_lite.metrics import evaluate  # noqa: E402
from ilcl_lite.task_specs import get_task  # noqa: E402
from ilcl_lite.course import show_recording  # noqa: E402
from ilcl_lite.viz import (can_render, draw_feature_curves, draw_peg, draw_peg_replay,  # noqa: E402
                           log_trajectories, peg_recording)

if quick:
    n_frames, n_test_seeds = 4, 2

spec = get_task("peg")
phi = spec.gt_formula()
print("GT:", pretty(phi, spec.feature_names))
IDX = {n: i for i, n in enumerate(spec.feature_names)}
# the GT's thresholds, read from the formula: feature -> [(op, theta), ...]
print("thresholds:", atom_thresholds(phi, spec.feature_names))
TRIGGER = threshold(phi, "pth", ">", spec.feature_names)          # the F's tilt, degrees
HOLE = threshold(phi, "d_hole_peg", "<", spec.feature_names)      # metres
JAW = threshold(phi, "d_jaw_peg", "<", spec.feature_names)        # metres


def make_env(split="train", variant=None):
    kw = {} if variant is None else {"variant": variant}
    return gym.make(spec.env_id, split=split, render_mode="rgb_array", **kw)


# %% [markdown]
# ## 1. The scene at a few tilts
# Offscreen MuJoCo images (`env.render()`, `mujoco.Renderer`) when an OpenGL backend is available
# (EGL here; OSMesa elsewhere), otherwise the matplotlib drawing of the same planar geometry
# (`env.unwrapped.draw(ax)`). Both show the *world* view: the hole tilted by $\theta^h$. The train
# split tilts the hole within ±10°; the novel test environments tilt it by −90°, −45°, 45°, 90°.

# %%
env = make_env()
RENDER, why = can_render(env)                 # False without EGL / OSMesa: matplotlib instead
env.close()
print("MuJoCo offscreen rendering:", RENDER, "| MUJOCO_GL =", os.environ.get("MUJOCO_GL"),
      f"| {why}" if why else "")

scenes = [("train", None), ("test", 0), ("test", 1), ("test", 2), ("test", 3)]
fig, axes = plt.subplots(2, len(scenes), figsize=(3.2 * len(scenes), 5.6))
for k, (split, v) in enumerate(scenes):
    env = make_env(split, v)
    obs, _ = env.reset(seed=1)
    draw_peg(axes[0, k], env, f"{split} reset, theta_h = {env.unwrapped.theta_h:+.1f}",
             render=RENDER)
    policy = make_expert("peg")
    policy.reset(env)
    for _ in range(5):                         # a few expert steps: tilted, corner near the hole
        obs, *_ = env.step(policy(obs))
    draw_peg(axes[1, k], env, f"step 5, peg at {obs[IDX['pth']]:.0f} deg", render=RENDER)
    env.close()
fig.tight_layout()
plt.show()

# %% [markdown]
# ## 2. A demonstration against the GT thresholds
# `load_demos("peg")` holds the 100 expert demonstrations (T = 30, 50 ms per step). We replay the
# first from its reset seed to draw snapshots, and plot the three features of the formula with its
# thresholds (read from `phi`): the peg angle `pth` (one threshold to trigger, one to release),
# the peg–hole distance `d_hole_peg` (from the trigger to the end) and the peg–jaw distance
# `d_jaw_peg` (from the trigger until the release). The distances are signed: ~0 in contact,
# negative when MuJoCo's soft contacts sink in (how deep the grasp presses the pads into the peg
# is printed below).

# %%
demos, uncon = load_demos("peg"), load_unconstrained("peg")
print(f"demos {demos.states.shape}, acceptance {demos.acceptance_rate:.2f}, "
      f"robustness min {demos.robustness.min():+.4f} | unconstrained {uncon.states.shape}, "
      f"violating {np.mean(uncon.robustness <= 0):.0%}")

i = 0
sink = -1e3 * demos.states[:, :, IDX["d_jaw_peg"]].min(axis=1)     # (N,) mm, -min d_jaw_peg
print(f"deepest pad penetration (-min_t d_jaw_peg): demo {i} {sink[i]:.2f} mm; over the "
      f"{len(demos)} demonstrations {sink.min():.2f} to {sink.max():.2f} mm")
assert (sink > 0).all()                             # every grasp sinks into the peg somewhat
env = make_env()
times = np.linspace(0, demos.horizon, n_frames).round().astype(int)
fig, axes = plt.subplots(1, n_frames, figsize=(2.8 * n_frames, 3.0))
replayed = draw_peg_replay(axes, env, int(demos.seeds[i]), demos.actions[i], times, render=RENDER,
                           title=lambda t, s: f"t={t}  pth={s[IDX['pth']]:.0f}  "
                                              f"d_hole={1e3 * s[IDX['d_hole_peg']]:.1f} mm")
assert np.array_equal(replayed, demos.states[i])          # the replay is exact
fig.tight_layout()
plt.show()


# %%
CURVES = {"features": ("pth", "d_hole_peg", "d_jaw_peg"), "names": spec.feature_names,
          "scale": {"d_hole_peg": 1e3, "d_jaw_peg": 1e3},
          "unit": {"pth": "deg", "d_hole_peg": "mm", "d_jaw_peg": "mm"},
          "ylim": {"d_hole_peg": (-1, 2e3 * HOLE), "d_jaw_peg": (-1, 1.5e3 * JAW)}}
draw_feature_curves(phi, [demos.states[i]], [f"demo {i}"],
                    title="expert demonstration: tilt, corner on the hole, pivot, insert",
                    **CURVES)
plt.show()

# %% [markdown]
# The peg tilts past the trigger angle during the approach (how far is printed below: the
# demonstrating expert draws its tilt per episode from `DEMO_PEG_RANGES`, so that no constant of
# the script repeats in every demonstration for mining to pick up); its corner touches the slot's
# bottom while it is still tilted (`d_hole_peg` drops to ~0). The `F`'s witness $t$ is not that
# touch but the first tilted step from which both obligations hold, already close enough to the
# hole (exercise 1 computes it). From the touch the expert pivots upright about the corner at
# 10° per step, the corner pressed on the bottom and the peg held by the jaws, and ends inserted
# and upright. The robustness (printed below) is a few millimetres: the formula mixes degrees and
# metres, so the metre-valued atoms set the scale.

# %%
rho_demo = robustness(phi, demos.states[i])
jaw_margin = JAW - demos.states[i, :, IDX["d_jaw_peg"]].max()
print(f"demo {i}: robustness {rho_demo:+.4f} (in metres); the jaw atom's smallest margin over "
      f"the whole episode, {JAW:g} - max d_jaw_peg = {jaw_margin:+.4f}")
peaks = demos.states[:, :, IDX["pth"]].max(axis=1)
print(f"peak tilt: demo {i} {peaks[i]:.1f} deg; over the {len(demos)} demonstrations "
      f"{peaks.min():.1f} to {peaks.max():.1f} deg (DEMO_PEG_RANGES: {DEMO_PEG_RANGES})")
assert 0 < rho_demo < 0.01                  # positive, and on the metre scale, not the degree one

# %% [markdown]
# ## 3. An unconstrained rollout: the straight insertion
# The unconstrained policy turns the peg upright, goes straight down into the slot's centre and
# holds. What you should see (the cell asserts it): it earns *more* reward than the demonstration
# from the same start, but the peg never tilts past the trigger angle, so `F (pth > trigger &
# ...)` has no witness and the robustness is set by the degree-valued atom: at least 10 (degrees)
# below zero, for this rollout and for every shipped unconstrained rollout (the numbers are
# printed).

# %%
env = make_env()
neg = rollout(env, make_unconstrained("peg"), int(demos.seeds[i]))
print(f"straight insertion from the demo's start: robustness {robustness(phi, neg.states):+.2f}, "
      f"return {neg.rewards.sum():.1f} (demo {demos.returns[i]:.1f}); shipped unconstrained "
      f"rollouts: robustness {uncon.robustness.min():+.1f} to {uncon.robustness.max():+.1f}")
print(f"peak tilt of the straight insertion {neg.states[:, IDX['pth']].max():.1f} deg "
      f"(trigger {TRIGGER:g})")
assert neg.states[:, IDX["pth"]].max() < TRIGGER
assert neg.rewards.sum() > demos.returns[i]                      # more reward than the demo
assert robustness(phi, neg.states) <= -10 and uncon.robustness.max() <= -10   # degrees below 0
draw_feature_curves(phi, [demos.states[i], neg.states],
                    [f"demo {i}", "straight insertion, same start"],
                    title="the straight insertion violates the GT", **CURVES)
plt.show()

fig, axes = plt.subplots(1, n_frames, figsize=(2.8 * n_frames, 3.0))
draw_peg_replay(axes, env, int(demos.seeds[i]), neg.actions, times, render=RENDER)
fig.tight_layout()
plt.show()

# %% [markdown]
# ## 4. Metrics and the novel test environments
# VR / REW / TR (section V-B) of the demonstrations and of the unconstrained rollouts; then the
# scripted expert on the test split (T = 60, tilts −90°, −45°, 45°, 90°: gravity now pulls the
# peg sideways along the hole) — it still satisfies the GT, so the novel environments are
# feasible.

# %%
me = evaluate(phi, demos.states, demos.rewards, demos.rewards, lower_rewards("peg"))
mu = evaluate(phi, uncon.states, uncon.rewards, demos.rewards, lower_rewards("peg"))
print(f"expert:        VR {me.vr:5.1f}%  REW {me.rew:.2f}  TR {me.tr:.3f}  (n={me.n})")
print(f"unconstrained: VR {mu.vr:5.1f}%  REW {mu.rew:.2f}  TR {mu.tr:.3f}  (n={mu.n})")

fig, axes = plt.subplots(1, P.N_TEST_VARIANTS, figsize=(3.4 * P.N_TEST_VARIANTS, 3.2))
for v in range(P.N_TEST_VARIANTS):
    env = make_env("test", v)
    rhos = [robustness(phi, rollout(env, make_expert("peg"), s).states)
            for s in range(n_test_seeds)]
    draw_peg(axes[v], env, f"test tilt {P.TEST_TILTS[v]:+.0f}: expert rho min {min(rhos):+.4f}",
             render=RENDER)
    env.close()
fig.tight_layout()
plt.show()

# %% [markdown]
# ## 5. A rerun recording
# The demonstration and the straight insertion on the `step` timeline: the camera image (or, without
# offscreen rendering, the planar outlines), the peg angle and both contact distances with their
# thresholds. Open it with `rerun runs/08_peg_in_shallow_hole.rrd` (inline below in JupyterLab with
# `rerun-sdk[notebook]`); the static figure shows its prefix-robustness and automaton tracks.

# %%
runs_to_log = (("demo", demos.actions[i]), ("straight_insertion", neg.actions))
env = make_env()
states, scene = peg_recording(env, int(demos.seeds[i]), [a for _, a in runs_to_log],
                              render=RENDER)                       # states (2, T+1, 22)
env.close()
assert np.array_equal(states[0], demos.states[i])                  # the replay is exact
path = log_trajectories(rrd_path, states, phi, names=spec.feature_names,
                        application_id="ilcl_lite_08_peg", **scene)
print(f"wrote {path} ({', '.join(n for n, _ in runs_to_log)} as trajectories 0, 1): "
      f"{path.stat().st_size / 1e3:.0f} kB")
fig = show_recording(path, states, phi, names=spec.feature_names,
                     title="0: demo, 1: straight insertion")

# %% [markdown]
# ## Summary
# - Table I's peg formula is read on a finite trace: an `F` whose witness step starts two
#   obligations, one up to a release and one to the end of the episode.
# - The straight insertion reaches the reward without the tilt: reward alone cannot tell the
#   expert's way of inserting from a shortcut, the constraint does.
# - The robustness mixes degrees and metres, so its size is set by the metre-valued atoms; its
#   sign does not depend on the units.
#
# ## Exercises

# %% [markdown] tags=["exercise"]
# **Exercise 1 (the witness of `F`).** For demonstration 0, compute the robustness trace of the
# formula under the `F` and find the first step at which it is positive: the `F`'s witness.
# Check that the formula's robustness is the maximum of that trace, and that the peg is tilted
# past the trigger angle at the witness. Does the witness come before or after the step at which
# the corner touches the slot's bottom (`d_hole_peg` below 0.5 mm)? Why may it come earlier?

# %% tags=["solution"]
inner = phi.child                                       # phi = F (inner)
inner_trace = robustness_trace(inner, demos.states[i])
witness = int(np.argmax(inner_trace > 0))
print(f"witness step {witness}: pth = {demos.states[i, witness, IDX['pth']]:.1f} deg, "
      f"d_hole_peg = {1e3 * demos.states[i, witness, IDX['d_hole_peg']]:.2f} mm")
assert inner_trace[witness] > 0 and np.all(inner_trace[:witness] <= 0)
assert np.isclose(robustness(phi, demos.states[i]), inner_trace.max())     # F is a max
assert demos.states[i, witness, IDX["pth"]] > TRIGGER
touch = int(np.argmax(demos.states[i, :, IDX["d_hole_peg"]] < 5e-4))
print(f"the corner touches at step {touch}: the witness comes "
      f"{'before' if witness < touch else 'at or after'} it (the always-part asks only "
      f"d_hole_peg < {1e3 * HOLE:g} mm)")

# %% [markdown] tags=["exercise"]
# **Exercise 2 (units).** Express the two distances in millimetres instead of metres (scale the
# features and their thresholds by 1000) and recompute the robustness of the demonstrations and
# of the unconstrained rollouts. Which numbers change, and which verdicts? Why?

# %% tags=["solution"]
metres = [IDX["d_hole_peg"], IDX["d_jaw_peg"]]
scale = np.ones(len(spec.feature_names))
scale[metres] = 1e3
phi_mm = phi.with_params(np.array([a.threshold * scale[a.index] for a in phi.atoms]))
for label, batch in (("demos", demos.states), ("unconstrained", uncon.states)):
    rho_m, rho_mm = robustness(phi, batch), robustness(phi_mm, batch * scale)
    print(f"{label:13s} rho in metres: median {np.median(rho_m):+.4f} | in mm: median "
          f"{np.median(rho_mm):+.3f}; same verdicts: {np.array_equal(rho_m > 0, rho_mm > 0)}")
    assert np.array_equal(rho_m > 0, rho_mm > 0)   # a positive scaling of a feature keeps signs
