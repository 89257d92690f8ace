"""Hand-drawn navigation paths: polyline spacing and the state sequence along a path."""

import numpy as np
import pytest

from ilcl_lite.envs.navigation import (BLUE, GREEN, RED, Regions, navigation_features,
                                       navigation_states, polyline)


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
