"""benchmarks/diagnostics/expert_optimality.py: its gradients are right and its optimum is a
real GT path."""

import gymnasium as gym
import numpy as np
import pytest
from scipy.optimize import check_grad

from ilcl_lite.envs import navigation as nav
from ilcl_lite.envs.experts import NavigationExpert, rollout
from ilcl_lite.task_specs import get_task

pytestmark = pytest.mark.diagnostics  # benchmarks/diagnostics/: make test-diagnostics


@pytest.fixture(scope="module")
def bench(load_benchmark):
    return load_benchmark("diagnostics/expert_optimality")


@pytest.fixture(scope="module")
def scene(bench):
    env = gym.make(get_task("navigation-gt1").env_id, split="train")
    tr = rollout(env, NavigationExpert(), seed=0)
    return env, bench.Layout.of(env), tr


def test_analytic_gradients_match_finite_differences(bench, scene):
    _, layout, tr = scene
    z = np.asarray(tr.actions).ravel() + np.random.default_rng(0).normal(0, 0.01, 2 * 25)
    def relative_error(f, grad):          # forward differences: error ~1e-7 of the gradient
        return check_grad(f, grad, z) / np.linalg.norm(grad(z))

    assert relative_error(lambda x: bench._return_and_grad(layout, x)[0],
                          lambda x: bench._return_and_grad(layout, x)[1]) < 1e-4
    steps = [3, 10, 25]
    for i in range(len(steps)):
        assert relative_error(
            lambda x: bench._clearance(layout, x, layout.red[0], steps, -1.0, 0.3)[0][i],
            lambda x: bench._clearance(layout, x, layout.red[0], steps, -1.0, 0.3)[1][i]) < 1e-4


def test_optimum_replays_as_a_gt_path_at_least_as_good_as_the_planner(bench, scene):
    env, layout, tr = scene
    assert float(np.sum(tr.rewards)) > 0 and tr.states.shape == (26, 10)
    green = int(np.argmax(np.asarray(tr.states)[:, bench.PG_DIST] < 0.08))
    assert green > 0                                               # the planner reaches green
    actions, t_green, converged = bench.best_gt_actions(layout, np.asarray(tr.actions), [green])
    assert converged == 1 and t_green == green and actions.shape == (25, 2)
    assert np.all(np.abs(actions) <= nav.V_MAX + 1e-9)              # inside the action box
    rho, ret = bench.replay(env, 0, actions)
    assert rho > 0                                                 # the env's own states obey GT
    assert ret >= float(np.sum(tr.rewards)) - 1e-6                 # never worse than its start
    assert np.isclose(ret, bench._return_and_grad(layout, actions.ravel())[0])  # model == env
