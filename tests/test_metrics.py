"""VR, REW and TR (section V-B)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ilcl_lite.data import load_demos, load_unconstrained
from ilcl_lite.metrics import (Metrics, evaluate, normalized_reward, truncated_robustness,
                               violation_rate)
from ilcl_lite.task_specs import get_task


def test_hand_computed():
    rho = np.array([0.5, -0.2, 0.0, 1.0, -1.0])
    assert violation_rate(rho) == pytest.approx(60.0)        # rho <= 0 is a violation
    assert truncated_robustness(rho) == pytest.approx((0.2 + 1.0) / 5)
    exp = np.array([[1.0, 1.0], [2.0, 2.0]])                  # mean episode reward 3
    assert normalized_reward(np.array([[3.0, 3.0]]), exp) == pytest.approx(2.0)
    assert normalized_reward(np.array([1.5, 4.5]), exp) == pytest.approx(1.0)


def test_errors():
    with pytest.raises(ValueError, match="NaN"):
        violation_rate([np.nan, 1.0])
    with pytest.raises(ValueError, match="non-empty"):
        truncated_robustness([])
    with pytest.raises(ValueError, match="positive"):
        normalized_reward([1.0], [-1.0, 0.5])
    with pytest.raises(ValueError, match="rewards"):
        normalized_reward(np.zeros((2, 3, 4)), [1.0])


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
    d, u = load_demos(task), load_unconstrained(task)
    m = evaluate(phi, d.states, d.rewards, d.rewards)
    assert m == Metrics(vr=0.0, rew=pytest.approx(1.0), tr=0.0, n=len(d))
    mu = evaluate(phi, u.states, u.rewards, d.rewards)
    assert mu.vr >= 80 and mu.tr > 0 and mu.n == len(u)
    with pytest.raises(ValueError, match="reward rows"):
        evaluate(phi, u.states, u.rewards[:-1], d.rewards)
