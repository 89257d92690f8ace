"""Hand-drawn navigation paths: polyline spacing, the state sequence along a path, and red after
green on them."""

import numpy as np
import pytest

from ilcl_lite.envs.navigation import (BLUE, GREEN, RED, Regions, navigation_features,
                                       navigation_states, polyline, red_after_green)
from ilcl_lite.logic import parse
from ilcl_lite.task_specs import get_task


def test_polyline_is_evenly_spaced_through_its_points():
    xy = polyline([0, 0], [1, 0], [1, 1], steps=5)
    np.testing.assert_allclose(xy, [[0, 0], [0.5, 0], [1, 0], [1, 0.5], [1, 1]])
    with pytest.raises(ValueError):
        polyline([0, 0], steps=5)


def test_navigation_states_layout():
    regions = Regions(centers=np.array([[0.5, 0.5], [0.2, 0.8], [0.8, 0.2]]),
                      radii=np.array([0.05, 0.05, 0.1]), colors=np.array([RED, GREEN, BLUE]))
    xy = polyline([0.1, 0.1], [0.9, 0.9], steps=7)
    states = navigation_states(xy, [0.9, 0.9], regions)
    assert states.shape == (7, 10)
    np.testing.assert_array_equal(states[:, :2], xy)
    np.testing.assert_array_equal(states[:, 2:4], np.tile([0.9, 0.9], (7, 1)))
    np.testing.assert_array_equal(states[:, 4:], navigation_features(xy, regions))
    # the path passes through the red centre: edge distance -radius there
    assert states[:, 4].min() == pytest.approx(-0.05)
    with pytest.raises(ValueError, match=r"\(T, 2\)"):
        navigation_states(np.zeros(3), [0, 0], regions)


def test_red_after_green_flags_red_only_once_green_is_reached():
    regions = Regions(centers=np.array([[0.5, 0.9], [0.5, 0.5], [0.9, 0.1]]),
                      radii=np.full(3, 0.05), colors=np.array([RED, GREEN, BLUE]))
    goal = [0.5, 0.9]
    paths = [polyline([0.1, 0.1], [0.5, 0.5], [0.5, 0.9]),       # green, then red: flagged
             polyline([0.5, 0.9], [0.5, 0.5], [0.1, 0.1]),       # red, then green only: not
             polyline([0.1, 0.1], [0.5, 0.5], [0.1, 0.9]),       # green, red never near: not
             polyline([0.1, 0.1], [0.1, 0.9], [0.5, 0.9])]       # red without green: not
    states = np.stack([navigation_states(xy, goal, regions) for xy in paths])
    gt = get_task("navigation-gt1").gt_formula()
    assert red_after_green(states, gt).tolist() == [True, False, False, False]
    # the thresholds come from the formula: with a 0.5 margin around red, green itself (0.35
    # from red's edge) is too close, so every path through green is flagged
    names = get_task("navigation-gt1").feature_names
    wide = parse("G pR_dist > 0.5 & pB_dist > 0.25 U pG_dist < 0.08", names)
    assert red_after_green(states, wide).tolist() == [True, True, True, False]
    with pytest.raises(ValueError, match=r"\(N, T\+1, 10\)"):
        red_after_green(states[0], gt)
