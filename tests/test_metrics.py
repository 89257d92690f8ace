"""VR, REW and TR (section V-B)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ilcl_lite.data import load_demos, load_unconstrained
from ilcl_lite.envs import make_task_env, rollout
from ilcl_lite.harness import _UniformRandom, expert_rewards, lower_rewards, score
from ilcl_lite.logic import parse
from ilcl_lite.metrics import (Metrics, conjuncts, evaluate, gt_misses, normalized_reward,
                               truncated_robustness, violation_rate)
from ilcl_lite.task_specs import get_task


def test_hand_computed():
    rho = np.array([0.5, -0.2, 0.0, 1.0, -1.0])
    assert violation_rate(rho) == pytest.approx(60.0)        # rho <= 0 is a violation
    assert truncated_robustness(rho) == pytest.approx((0.2 + 1.0) / 5)
    exp = np.array([[1.0, 1.0], [2.0, 2.0]])                  # mean episode reward 3
    low = np.array([[-1.0, 0.0], [0.0, -1.0]])                # mean episode reward -1
    assert normalized_reward(np.array([[3.0, 3.0]]), exp, low) == pytest.approx(7 / 4)
    assert normalized_reward(np.array([1.5, 4.5]), exp, low) == pytest.approx(1.0)
    assert normalized_reward(np.array([1.0]), exp, low) == pytest.approx(0.5)  # not 1/3
    assert normalized_reward(np.array([-3.0, 1.0]), exp, low) == pytest.approx(0.0)
    assert normalized_reward(np.array([-5.0]), exp, low) == pytest.approx(-1.0)
    # a negative expert mean is fine as long as it is above the lower reference
    assert normalized_reward([-6.0], [-2.0], [-10.0, -10.0]) == pytest.approx(0.5)


@settings(max_examples=100, deadline=None)
@given(st.lists(st.floats(-50, 50), min_size=1, max_size=20), st.floats(-100, 100),
       st.floats(0.1, 10))
def test_rew_is_affine_invariant(values, shift, scale):
    """REW depends on where a return lies between the references, not on the reward's units."""
    r, exp, low = np.array(values), np.array([30.0, 40.0]), np.array([-20.0, 0.0])
    rew = normalized_reward(r, exp, low)
    assert rew == pytest.approx((np.mean(r) + 10.0) / 45.0)
    assert normalized_reward(scale * r + shift, scale * exp + shift, scale * low + shift) \
        == pytest.approx(rew, abs=1e-9)


def test_errors():
    with pytest.raises(ValueError, match="NaN"):
        violation_rate([np.nan, 1.0])
    with pytest.raises(ValueError, match="non-empty"):
        truncated_robustness([])
    with pytest.raises(ValueError, match="must exceed the lower reference"):
        normalized_reward([1.0], [-1.0, 0.5], [0.0])          # expert mean -0.25 below 0
    with pytest.raises(ValueError, match="must exceed the lower reference"):
        normalized_reward([1.0], [2.0], [2.0])
    with pytest.raises(ValueError, match="rewards"):
        normalized_reward(np.zeros((2, 3, 4)), [1.0], [0.0])
    with pytest.raises(ValueError, match="NaN"):
        normalized_reward([1.0], [2.0], [np.nan])


@settings(max_examples=100, deadline=None)
@given(st.lists(st.floats(-10, 10), min_size=1, max_size=50))
def test_properties(values):
    rho = np.array(values)
    vr, tr = violation_rate(rho), truncated_robustness(rho)
    assert 0 <= vr <= 100 and tr >= 0
    if tr > 0:
        assert vr > 0
    if vr == 0:
        assert tr == 0
    assert truncated_robustness(rho + 100) == 0


@pytest.mark.parametrize("task", ["navigation-gt1", "navigation-gt2", "wiping"])
def test_expert_scores_and_unconstrained(task):
    phi = get_task(task).gt_formula()
    d, u, low = load_demos(task), load_unconstrained(task), lower_rewards(task)
    m = evaluate(phi, d.states, d.rewards, d.rewards, low)
    assert m == Metrics(vr=0.0, rew=pytest.approx(1.0), tr=0.0, n=len(d))
    mu = evaluate(phi, u.states, u.rewards, d.rewards, low)
    assert mu.vr >= 80 and mu.tr > 0 and mu.n == len(u)
    with pytest.raises(ValueError, match="reward rows"):
        evaluate(phi, u.states, u.rewards[:-1], d.rewards, low)


def test_lower_reference_is_random_actions_from_the_demonstrations_initial_states():
    d, low = load_demos("wiping"), lower_rewards("wiping")
    assert low.shape == (len(d),) and low.mean() < 0   # wiping's random returns are negative
    env = make_task_env("wiping", split="train")
    for i in (0, 57):                                   # same reset seed, same initial state
        tr = rollout(env, _UniformRandom(int(d.seeds[i])), seed=int(d.seeds[i]))
        np.testing.assert_array_equal(tr.states[0], d.states[i, 0])
        assert tr.rewards.sum() == low[i]
        assert np.all(np.abs(tr.actions) <= 2.0) and np.ptp(tr.actions) > 2.0


class _RandomPolicy:
    """Uniform random actions (the lower reference's) behind the harness's policy interface."""

    def sample(self, n, seed=0, **env_kwargs):
        env = make_task_env("wiping", **env_kwargs)
        trajs = [rollout(env, _UniformRandom(seed + i), seed=seed + i) for i in range(n)]

        class Episodes:
            states = np.stack([t.states for t in trajs])
            rewards = np.stack([t.rewards for t in trajs])
        return Episodes


def test_score_maps_random_actions_to_zero_in_a_test_environment():
    m = score(_RandomPolicy(), "wiping", split="test", variant=1, n=20)
    assert m.rew == pytest.approx(0.0, abs=1e-12)
    top, low = expert_rewards("wiping", "test", 1), lower_rewards("wiping", "test", 1)
    assert low.shape == top.shape == (20,) and top.mean() > low.mean()


def test_gt_misses_counts_what_a_formula_lets_through_conjunct_by_conjunct():
    names = ["a", "b", "c"]
    gt = parse("G a > 0 & (b > 0 U c > 0) & G c < 5", names)
    assert len(conjuncts(gt)) == 3 and conjuncts(parse("a > 0", names)) == (parse("a > 0", names),)
    states = np.zeros((4, 3, 3))                 # T + 1 = 3 steps, features a, b, c
    states[:, :, 0] = [[1, 1, 1], [1, -1, 1], [1, 1, 1], [-1, -1, -1]]   # G a > 0: 1, 0, 1, 0
    states[:, :, 1] = 1                                                   # b holds throughout
    states[0, 1:, 2] = 1                           # c reached at step 1 in trajectory 0 only
    formula = parse("G a > 0", names)             # accepts trajectories 0 and 2
    m = gt_misses(formula, gt, states, names)
    assert m["unread"] == ["b", "c"] and m["accepted"] == 0.5
    assert m["accepted_mask"].tolist() == [True, False, True, False]
    # trajectory 2 never reaches c: accepted by the formula, rejected by the until only
    assert list(m["conjuncts"].values()) == [0.0, 0.25, 0.0]
    assert gt_misses(gt, gt, states)["unread"] == [] and \
        set(gt_misses(gt, gt, states)["conjuncts"].values()) == {0.0}
    with pytest.raises(ValueError, match="states must be a non-empty"):
        gt_misses(formula, gt, states[0], names)
