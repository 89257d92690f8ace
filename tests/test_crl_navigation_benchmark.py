"""benchmarks/crl_navigation.py's failure breakdown (why GT1 episodes violate)."""

import numpy as np
import pytest

from ilcl_lite.data import load_demos
from ilcl_lite.task_specs import get_task

GT1 = get_task("navigation-gt1")


@pytest.fixture(scope="module")
def bench(load_benchmark):
    return load_benchmark("crl_navigation")


def test_failures_of_the_demonstrations_are_none(bench):
    why = bench.failures(load_demos(GT1.name).states)
    assert why["red"] == why["blue"] == why["no_green"] == 0.0
    assert why["goal_dist"] < 0.05                           # the experts end at the goal


def test_failures_name_each_kind_of_violation(bench):
    names = list(GT1.feature_names)
    s = load_demos(GT1.name).states[:4].copy()
    red, green, blue = (names.index(f) for f in ("pR_dist", "pG_dist", "pB_dist"))
    first_green = (s[:, :, green] < 0.087).argmax(1)
    s[0, -1, red] = 0.1                                       # touches red at the end
    s[1, first_green[1], blue] = 0.2                          # blue at the first green step
    s[2, -1, blue] = 0.2                                      # blue after green: allowed
    s[3, :, green] = 0.5                                      # never reaches green
    s[3, :, :2] = s[3, :, 2:4] + 0.3                          # and ends 0.3*sqrt(2) off goal
    why = bench.failures(s)
    assert why["red"] == 0.25 and why["blue"] == 0.25 and why["no_green"] == 0.25
    assert why["goal_dist"] == pytest.approx(np.median(
        np.linalg.norm(s[:, -1, :2] - s[:, -1, 2:4], axis=1)))
