"""benchmarks/diagnostics/action_error.py: Eq. (13)'s error taken apart."""

import numpy as np
import pytest

pytestmark = pytest.mark.diagnostics  # benchmarks/diagnostics/: make test-diagnostics


@pytest.fixture(scope="module")
def bench(load_benchmark):
    return load_benchmark("diagnostics/action_error")


def test_decompose_splits_mean_action_spread_dimensions_and_quarters(bench):
    expert = np.zeros((2, 8, 2))
    at_mean = np.zeros((2, 8, 2))
    at_mean[:, 6:, 1] = 3.0                              # wrong in the last quarter, dim 1 only
    noise = np.zeros((2, 2, 8, 2))
    noise[0, :, :, 0], noise[1, :, :, 0] = 4.0, -4.0     # two draws, +-4 in dim 0 everywhere
    d = bench.decompose(at_mean[None] + noise, at_mean, expert)
    assert d["mean_error"] == pytest.approx(3.0 * 2 / 8)
    assert d["error"] == pytest.approx((6 * 4.0 + 2 * 5.0) / 8)       # ||(4, 0)||, ||(4, 3)||
    assert d["spread"] == pytest.approx(d["error"] - d["mean_error"])
    np.testing.assert_allclose(d["per_dim"], [0.0, 0.75])
    np.testing.assert_allclose(d["phases"], [0.0, 0.0, 0.0, 3.0])
    with pytest.raises(ValueError, match="shapes differ"):
        bench.decompose(noise, at_mean[:, :4], expert)


def test_the_floor_is_the_spread_of_the_demonstrations_around_their_time_mean(bench):
    expert = np.zeros((2, 4, 1))
    expert[0, :2], expert[1, :2] = 1.0, -1.0             # the episodes disagree in the first half
    f = bench.time_mean_floor(expert)
    assert f["error"] == pytest.approx(0.5) and f["spread"] == pytest.approx(0.0)
    np.testing.assert_allclose(f["phases"], [1.0, 1.0, 0.0, 0.0])
