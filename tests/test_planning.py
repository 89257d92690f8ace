"""The navigation planner's lengths and walking speed: Euclidean and Chebyshev (action box)."""

import gymnasium as gym
import numpy as np
import pytest

from ilcl_lite.envs import navigation as nav
from ilcl_lite.envs.experts import NavigationExpert, rollout
from ilcl_lite.envs.planning import (path_length, resample_path, segment_disc_clearance,
                                     shortest_path)
from ilcl_lite.logic import robustness
from ilcl_lite.task_specs import get_task


def test_path_length_in_both_norms():
    path = np.array([[0.0, 0.0], [0.3, 0.4], [0.3, 1.0]])
    assert path_length(path) == pytest.approx(0.5 + 0.6)
    assert path_length(path, "chebyshev") == pytest.approx(0.4 + 0.6)
    with pytest.raises(ValueError, match="norm"):
        path_length(path, "manhattan")


@pytest.mark.parametrize("norm, bound", [("euclidean", lambda d: np.linalg.norm(d, axis=1)),
                                         ("chebyshev", lambda d: np.abs(d).max(axis=1))])
def test_resample_walks_at_top_speed_of_its_norm(norm, bound):
    legs = [np.array([[0.0, 0.0], [1.0, 1.0]]), np.array([[1.0, 1.0], [1.0, 0.2], [0.5, 0.0]])]
    step = 0.15
    pts = resample_path(legs, step, norm)
    d = np.diff(np.concatenate([[[0.0, 0.0]], pts]), axis=0)
    assert np.all(bound(d) <= step * (1 + 1e-12))
    n_first = int(np.ceil(path_length(legs[0], norm) / step))
    n_second = int(np.ceil(path_length(legs[1], norm) / step - 1e-9))
    assert len(pts) == n_first + n_second
    np.testing.assert_allclose(pts[n_first - 1], [1.0, 1.0])     # every leg end is visited
    np.testing.assert_allclose(pts[-1], [0.5, 0.0])
    # on a straight leg every step but the last moves exactly at the top speed
    np.testing.assert_allclose(bound(d[:n_first - 1]), step, rtol=1e-9)


def test_diagonal_takes_fewer_steps_at_box_speed():
    leg = [np.array([[0.0, 0.0], [1.0, 1.0]])]
    assert len(resample_path(leg, 0.15)) == 10                   # ceil(sqrt(2) / 0.15)
    assert len(resample_path(leg, 0.15, "chebyshev")) == 7        # ceil(1 / 0.15)


def test_chebyshev_shortest_path_clears_discs_and_is_no_longer_in_its_norm():
    centers, radii = np.array([[0.5, 0.45]]), np.array([0.2])
    start, target = np.array([0.1, 0.1]), np.array([0.9, 0.9])
    eu = shortest_path(start, target, centers, radii)
    ch = shortest_path(start, target, centers, radii, norm="chebyshev")
    for p in (eu, ch):
        np.testing.assert_allclose(p[[0, -1]], [start, target])
        assert np.all(segment_disc_clearance(p[:-1], p[1:], centers) >= radii * (1 - 1e-9))
    assert path_length(ch, "chebyshev") <= path_length(eu, "chebyshev") + 1e-12
    assert path_length(eu) <= path_length(ch) + 1e-12
    with pytest.raises(ValueError, match="norm"):
        shortest_path(start, target, centers, radii, norm="l1")


def test_box_speed_expert_satisfies_gt_and_beats_the_euclidean_walk():
    spec = get_task("navigation-gt1")
    env = gym.make(spec.env_id, split="train")
    gt = spec.gt_formula()
    gains = []
    for seed in range(5):
        tr = rollout(env, NavigationExpert(norm="chebyshev"), seed=seed)
        slow = rollout(env, NavigationExpert(), seed=seed)
        assert np.abs(tr.actions).max() <= nav.V_MAX
        assert robustness(gt, np.asarray(tr.states)[None])[0] == pytest.approx(0.02, abs=1e-6)
        gains.append(np.sum(tr.rewards) - np.sum(slow.rewards))
    assert min(gains) >= 0
    assert max(gains) > 0.5            # a diagonal route reaches green a step sooner
    with pytest.raises(ValueError, match="norm"):
        NavigationExpert(norm="l2")
