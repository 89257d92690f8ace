"""benchmarks/crl_navigation.py: the failure breakdown (why GT1 episodes violate), the results
file names and the --task flag."""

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


def test_results_path_and_task_flag(bench, capsys):
    assert bench.results_path(GT1.name, []).name == "crl_navigation.md"
    assert bench.results_path(GT1.name, ["hidden=128"]).name == "crl_navigation_hidden-128.md"
    assert bench.results_path("peg", ["hidden=128", "utd=1"]).name == "crl_peg_hidden-128_utd-1.md"
    with pytest.raises(SystemExit) as e:
        bench.main(["--task", "nope", "--steps", "10"])
    assert e.value.code == 2
    assert "--task: unknown task 'nope'" in capsys.readouterr().err


def test_a_tiny_run_on_another_task_has_no_breakdown(bench):
    curves, wall = bench.curves([0], 600, 600, 4, {"learning_starts": 200, "num_envs": 2},
                                task="wiping")
    (only,) = curves[0]
    assert only["step"] >= 600 and 0.0 <= only["vr"] <= 100.0 and "red" not in only
    assert wall > 0
