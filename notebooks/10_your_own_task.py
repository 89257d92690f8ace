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
# # 10 — ILCL on your own task: an environment, a rule and demonstrations of your own
#
# *Unit 10 of the course ([COURSE.md](../COURSE.md)).*
#
# - **Goals:** describe a task of your own to ilcl_lite (`register_task(TaskSpec(...))`: a
#   gymnasium env, feature names, a function observation -> features, test environments, an
#   optional ground truth); turn scripted rollouts into checked demonstrations
#   (`Demos.from_arrays`); run ILCL on them and read what it reports without a scripted expert
#   (REW against the demonstrations, VR under the learned constraint); compare the recovered
#   formula with the rule the demonstrator followed.
# - **Prerequisites:** units 0 and 3-6; gymnasium's environment API (`reset`, `step`, spaces:
#   https://gymnasium.farama.org/introduction/create_custom_env/).
# - **Paper:** sections IV-A (the game, Eqs. 3-5), IV-C (Eq. 13), V-B (metrics); the rule here is
#   not one of the paper's.
# - **Run time (2 shared cores, see COURSE.md):** quick 29 s; full (ILCL's quick preset, the
#   default) 182 s; `budget="class"` 524 s; all at load 2 (`make notebook` wall times, the kernel's
#   start included; commits 623771e and 94ff676).

# %% [markdown]
# The paper's four tasks ship with scripted experts and ground-truth formulas. Your own task has
# neither, necessarily: you have an environment, a reward and demonstrations of someone who
# follows a rule you may not be able to write down. This unit builds such a task from scratch.
#
# **The environment.** A cart on a rail, $x \in [-1, 1]$, starting near $0$; the action moves it
# by up to $0.15$ per step; the reward $1 - |x - 0.8|$ per step pays for being at the goal
# $x = 0.8$. **The rule** the demonstrator follows: *touch the left slope ($x < -0.5$) before
# coming near the goal ($x \ge 0.7$)*, in pTLTL $x < 0.7\ \mathcal U\ x < -0.5$. A reward-only
# policy drives straight to the goal and breaks the rule; the demonstrations pay a detour for it.

# %% tags=["parameters"]
# quick=True (what CI runs): 1000-step Logic-CRL trainings, a smoke run of the pipeline; the
# formula need not be the rule at that budget (section 4 says whether it is). quick=False:
# ILCL's preset `budget` ("quick", "class" or "paper", `ilcl_lite.ilcl.PRESETS`; section 3
# prints its rounds and steps). The unit card gives the measured run times.
quick = False
budget = "quick"                # ILCL's preset when quick is false
seed = 0
n_demos = 20

# %%
import gymnasium as gym
import numpy as np

import ilcl_lite
from ilcl_lite import TaskSpec
from ilcl_lite.data import Demos
from ilcl_lite.harness import lower_reference
from ilcl_lite.ilcl import learn
from ilcl_lite.logic import parse, pretty, robustness

T = 24            # the horizon: every episode lasts 24 steps
GOAL = 0.8


class Rail(gym.Env):
    """A cart on [-1, 1]: x += 0.15 a, reward 1 - |x - GOAL|; x_0 = start + U(-0.1, 0.1).
    Observation (1,): [x]."""

    def __init__(self, start: float = 0.0):
        self.observation_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float64)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float64)
        self.start = float(start)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.x = self.start + self.np_random.uniform(-0.1, 0.1)
        return np.array([self.x]), {}

    def step(self, action):
        self.x = float(np.clip(self.x + 0.15 * np.clip(action[0], -1, 1), -1.0, 1.0))
        return np.array([self.x]), 1.0 - abs(self.x - GOAL), False, False, {}


gym.register(id="course/Rail-v0", entry_point=Rail, max_episode_steps=T,
             disable_env_checker=True)


def features(obs):
    """Observation (1,) -> features (2,): the position and the distance to the goal."""
    return np.array([obs[0], abs(obs[0] - GOAL)])


NAMES = ("x", "d_goal")
RULE = "x < 0.7 U x < -0.5"

# %% [markdown]
# ## 1. Describe the task
# `register_task` checks the spec field by field (it plays one episode of random actions: the
# features must have the named size and the env must run the whole horizon) and makes the name
# known to `learn`, `score` and the CLI. We give the rule as the ground truth so that the
# run can be scored against it; without `gt_constraint` everything below still runs, with VR
# and TR "n/a". One test environment starts the cart at $x = 0.3$, closer to the goal.

# %%
spec = ilcl_lite.register_task(TaskSpec(
    name="rail", env_id="course/Rail-v0", feature_names=NAMES, features=features,
    horizon_train=T, gt_constraint=RULE, test_envs=[("course/Rail-v0", {"start": 0.3})]),
    replace=True)                       # replace: running the cell twice re-registers it
print(spec.name, spec.make_id, spec.feature_names, "T =", spec.horizon_train)

# %% [markdown]
# ## 2. Scripted demonstrations
# The demonstrator drives to $x = -0.7$ until it has passed $-0.55$, then to the goal, with a
# little action noise. `Demos.from_arrays` checks the arrays against the task (shapes, finite
# values, the horizon, the feature count, the action size) and, since the task has a GT,
# computes every demonstration's robustness under it.

# %%
def demonstrate(n: int, seed: int):
    env = gym.make("course/Rail-v0")
    rng = np.random.default_rng(seed)
    S, A, R = [], [], []
    for i in range(n):
        obs, _ = env.reset(seed=seed + i)
        s, a_, r_, left = [features(obs)], [], [], False
        for _ in range(T):
            left = left or obs[0] < -0.55
            target = GOAL if left else -0.7
            a = np.clip([(target - obs[0]) / 0.15 + rng.normal(0, 0.05)], -1, 1)
            obs, r, *_ = env.step(a)
            s.append(features(obs)), a_.append(a), r_.append(r)
        S.append(s), A.append(a_), R.append(r_)
    env.close()
    return np.array(S), np.array(A), np.array(R), seed + np.arange(n)


S, A, R, seeds = demonstrate(n_demos, seed=100)
demos = Demos.from_arrays(S, A, R, task="rail", seeds=seeds)
print(f"{len(demos)} demonstrations, T = {demos.horizon}; all follow the rule: "
      f"{bool((demos.robustness > 0).all())} (min robustness {demos.robustness.min():.3f}); "
      f"mean return {demos.returns.mean():.2f}")
try:
    Demos.from_arrays(S[:, :-4], A[:, :-4], R[:, :-4], task="rail")
except ValueError as e:
    print("a wrong horizon is refused:", e)

# %% [markdown]
# ## 3. The game
# At quick parameters the trainings are too short to learn the detour reliably; the unit card
# says what the full budget costs. The round table prints, for every policy, the constraint it was
# trained under, its Eq. (6) fitness, its VR under the rule (our GT) and under its *own*
# constraint, and REW: without a scripted expert, REW maps the demonstrations' mean return to 1
# and uniformly random actions from the demonstrations' initial states to 0 (`ilcl_lite.metrics`).

# %%
if quick:
    steps = 1000
    config = {"rounds": 2, "n_learner": 30, "n_eval": 50, "select_samples": 4,
              "reward_only_steps": steps, "mining": {"n_random": 40, "max_generations": 2},
              "crl": {"total_steps": steps, "learning_starts": 500},
              "transfer_crl": {"total_steps": steps, "learning_starts": 500}}
else:
    config = {}                         # ILCL's preset `budget` as it is
result = learn("rail", budget="quick" if quick else budget, seed=seed, config=config,
               demos=demos, progress=False)
c = result.config
print(f"{'quick=True' if quick else f'ILCL preset {budget!r}'}: {c.rounds} rounds of "
      f"{c.crl.total_steps}-step Logic-CRL trainings after a {c.reward_only_steps}-step "
      f"reward-only policy; {result.wall_time:.0f} s")
print(f"{'round':>5s}  {'formula':40s} {'fitness':>7s} {'VR GT':>6s} {'VR own':>6s} {'REW':>6s}")
for h in result.history:
    print(f"{h['round']:5d}  {h['formula_unicode'][:40]:40s} {h['fitness']:7.3f} "
          f"{h['VR']:6.1f} {h['VR_own']:6.1f} {h['REW']:6.2f}")
low, where = lower_reference("rail", demos)
print(f"REW zero: random actions from {where} (mean return {low.mean():.2f}); "
      f"REW one: the demonstrations ({demos.returns.mean():.2f})")

# %% [markdown]
# ## 4. The recovered formula next to the rule
# Two formulas can differ in text and agree on every trajectory that matters, so we compare
# verdicts on a probe set: the demonstrations, every learner trajectory of the game, and
# rollouts that visit two random targets in turn (some touch the left slope first, some do not).

# %%
def probe(n: int, seed: int) -> np.ndarray:
    env = gym.make("course/Rail-v0")
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        obs, _ = env.reset(seed=seed + i)
        targets, switch = rng.uniform(-1, 1, 2), rng.integers(1, T)
        s = [features(obs)]
        for t in range(T):
            a = np.clip([(targets[int(t >= switch)] - obs[0]) / 0.15], -1, 1)
            obs, *_ = env.step(a)
            s.append(features(obs))
        out.append(s)
    env.close()
    return np.array(out)


rule = parse(RULE, names=NAMES)
learned = result.formula
learner = [r.policy.sample(20, seed=7000 + r.k, deterministic=False).states
           for r in result.rounds]
probes = np.concatenate([demos.states, *learner, probe(200, seed=9000)])
v_rule = np.atleast_1d(robustness(rule, probes)) > 0
v_learned = np.atleast_1d(robustness(learned, probes)) > 0
agree = float(np.mean(v_rule == v_learned))
print(f"rule (the demonstrator's):  {pretty(rule, NAMES)}")
print(f"recovered (Eq. 13, round {result.selected}): {pretty(learned, NAMES)}")
print(f"verdicts agree on {100 * agree:.1f}% of {len(probes)} probe trajectories "
      f"({int(v_rule.sum())} satisfy the rule)")
if agree == 1.0:
    print("-> on this probe set the recovered formula is the rule")
else:
    fp = int(np.sum(v_learned & ~v_rule))
    fn = int(np.sum(~v_learned & v_rule))
    more = (" (quick=False trains ILCL's quick preset, budget='class' its class preset)"
            if quick else " (budget='class' trains longer)" if budget == "quick" else "")
    print(f"-> not the rule at this budget: it allows {fp} trajectories the rule forbids and "
          f"forbids {fn} the rule allows" + more)

# %% [markdown]
# ## Summary
# - `register_task(TaskSpec(name, env_id, feature_names, horizon_train, features=...,
#   gt_constraint=..., test_envs=...))` makes any fixed-horizon gymnasium env with a bounded Box
#   action space a task; `Demos.from_arrays` turns arrays into checked demonstrations.
# - `learn(name, demos=...)` plays the same game as on the paper's tasks. Without a scripted
#   expert REW is measured against the demonstrations; without a GT only VR under the learned
#   constraint is reported (VR / TR "n/a"), and `learner_filter` is refused.
# - Whether the recovered formula is the rule is a question about trajectories, so we compare
#   verdicts, and we say so when the budget falls short. Mining only has to separate the
#   demonstrations from the learners' trajectories: a formula such as "eventually touch the
#   left" accepts every demonstration as the until does, and only trajectories that reach the
#   goal first and touch the left later tell the two apart.
# - The same task from the command line: `python -m ilcl_lite learn --env-id module:Rail-v0
#   --demos demos.npz --features x d_goal --gt "x < 0.7 U x < -0.5"` (with an env whose
#   observation is already the features).
#
# ## Exercises

# %% [markdown] tags=["exercise"]
# **Exercise 1 (REW by hand).** REW of the selected policy is
# $(\bar R - \bar R_{low}) / (\bar R_{demo} - \bar R_{low})$. Recompute it from 50 deterministic
# episodes of `result.policy` (the harness's evaluation seed `harness.EVAL_SEED`), the
# demonstrations' returns and `lower_reference`, and check it equals what the run recorded.
# Why can REW exceed 1 here, and does a REW above 1 mean the rule was broken?

# %% tags=["solution"]
from ilcl_lite import harness  # noqa: E402

ro = result.policy.sample(result.config.n_eval, seed=harness.EVAL_SEED)
rew = (ro.rewards.sum(1).mean() - low.mean()) / (demos.returns.mean() - low.mean())
print(f"REW by hand {rew:.4f}, recorded {result.metrics['train'].rew:.4f}")
assert np.isclose(rew, result.metrics["train"].rew)
broken = float(np.mean(np.atleast_1d(robustness(rule, ro.states)) <= 0))
if rew <= 1:
    print("this policy earns no more than the demonstrations")
elif broken > 0:
    print(f"REW > 1: it out-earns the demonstrations by skipping the detour in "
          f"{100 * broken:.0f}% of its episodes (breaking the rule)")
else:
    print("REW > 1 with the rule kept in every episode: its detour is tighter than the noisy "
          "demonstrator's")

# %% [markdown] tags=["exercise"]
# **Exercise 2 (the same task without a ground truth).** Register the rail as a second task
# `rail-nogt` without `gt_constraint`, and score the selected policy on it with
# `harness.score(..., demos=)`. Which numbers are still there, and which are "n/a"? Does the
# violation rate under the learned constraint depend on the GT?

# %% tags=["solution"]
nogt = ilcl_lite.register_task(TaskSpec(name="rail-nogt", env_id="course/Rail-v0",
                                        feature_names=NAMES, features=features,
                                        horizon_train=T), replace=True)
m_gt = harness.score(result.policy, "rail", n=30, demos=demos)
m_nogt = harness.score(result.policy, "rail-nogt", n=30, demos=demos)
print(f"with GT:    VR {m_gt.vr}, TR {m_gt.tr}, REW {m_gt.rew:.3f}, VR own {m_gt.vr_own}")
print(f"without GT: VR {m_nogt.vr}, TR {m_nogt.tr}, REW {m_nogt.rew:.3f}, "
      f"VR own {m_nogt.vr_own}")
assert m_nogt.vr is None and m_nogt.tr is None
assert m_nogt.rew == m_gt.rew and m_nogt.vr_own == m_gt.vr_own     # neither reads the GT
ilcl_lite.unregister_task("rail-nogt")
