"""benchmarks/diagnostics/expert_optimality.py: its gradients are right and its optimum is a
real GT path, on GT1 and GT2."""

import gymnasium as gym
import numpy as np
import pytest
from scipy.optimize import check_grad

from ilcl_lite.envs import navigation as nav
from ilcl_lite.envs.experts import NavigationExpert, rollout
from ilcl_lite.logic import robustness
from ilcl_lite.task_specs import get_task

pytestmark = pytest.mark.diagnostics  # benchmarks/diagnostics/: make test-diagnostics


@pytest.fixture(scope="module")
def bench(load_benchmark):
    return load_benchmark("diagnostics/expert_optimality")


@pytest.fixture(scope="module")
def scene(bench):
    env = gym.make(get_task("navigation-gt1").env_id, split="train")
    tr = rollout(env, NavigationExpert(norm="chebyshev"), seed=0)
    return env, bench.Layout.of(env), tr


def test_analytic_gradients_match_finite_differences(bench, scene):
    _, layout, tr = scene
    z = np.asarray(tr.actions).ravel() + np.random.default_rng(0).normal(0, 0.01, 2 * 25)
    def relative_error(f, grad):          # forward differences: error ~1e-7 of the gradient
        return check_grad(f, grad, z) / np.linalg.norm(grad(z))

    for smooth in (0.0, bench.SMOOTH):
        assert relative_error(lambda x: bench._return_and_grad(layout, x, smooth)[0],
                              lambda x: bench._return_and_grad(layout, x, smooth)[1]) < 1e-4
    steps, red = [3, 10, 25], layout.discs[nav.RED][0]
    for i in range(len(steps)):
        assert relative_error(
            lambda x: bench._clearance(layout, x, red, steps, -1.0, 0.3)[0][i],
            lambda x: bench._clearance(layout, x, red, steps, -1.0, 0.3)[1][i]) < 1e-4


@pytest.mark.parametrize("task, visits", [("navigation-gt1", 1), ("navigation-gt2", 3)])
def test_optimum_replays_as_a_gt_path_at_least_as_good_as_the_box_planner(bench, task, visits):
    env = gym.make(get_task(task).env_id, split="train")
    tr = rollout(env, NavigationExpert(norm="chebyshev"), seed=0)
    layout = bench.Layout.of(env)
    assert float(np.sum(tr.rewards)) > 0 and tr.states.shape == (26, 10)
    start = bench.visit_steps(task, np.asarray(tr.states))
    assert len(start) == visits and all(np.diff(start) > 0) and start[0] > 0
    actions, found, solves, _ = bench.best_gt_actions(layout, np.asarray(tr.actions), start,
                                                      max_solves=1)
    assert found == start and solves == 1 and actions.shape == (25, 2)
    assert np.all(np.abs(actions) <= nav.V_MAX + 1e-9)              # inside the action box
    rho, ret = bench.replay(env, 0, actions)
    assert rho > 0                                                 # the env's own states obey GT
    # better than its start (unsmoothed, SLSQP stopped at the planner, which holds the goal,
    # the reward's cone-shaped peak, after one iteration)
    assert ret > float(np.sum(tr.rewards)) + 0.05
    assert np.isclose(ret, bench._return_and_grad(layout, actions.ravel(), 0.0)[0])  # model = env
    reached = bench.visit_steps(task, rollout(env, bench._OpenLoop(actions), seed=0).states)
    assert all(r <= f for r, f in zip(reached, found))             # each disc reached by its step


def test_visit_steps_follow_gt2s_order(bench):
    names = get_task("navigation-gt2").feature_names
    s = np.full((6, len(names)), 1.0)
    col = {c: names.index(f"p{c}_dist") for c in "RGB"}
    s[4, col["R"]] = s[1, col["G"]] = s[5, col["G"]] = s[5, col["B"]] = 0.0   # green before red
    assert bench.visit_steps("navigation-gt2", s) == (4, 5, 5)
    s[5, col["G"]] = 1.0                                          # green only before red
    assert bench.visit_steps("navigation-gt2", s) is None
    assert bench.visit_steps("navigation-gt1", s) == (1,)


def test_gap_line_states_the_10_percent_rule(bench):
    assert bench.gap_line(9.5, 10.0) == ("demonstrations 5.0% below the best GT-satisfying "
                                         "return (9.500 vs 10.000; within 10%)")
    assert "NOT within 10%" in bench.gap_line(8.9, 10.0)


@pytest.mark.parametrize("task, shape", [("wiping", (12, 51, 9)), ("peg", (12, 31, 22))])
def test_episodes_start_where_the_learner_samples_do(bench, task, shape):
    from ilcl_lite.ilcl import expert_returns

    expert = bench.expert_class(task)()
    states, ret = bench.episodes(task, expert, 12)                 # 12 > 10 envs: resets go on
    assert states.shape == shape and ret.shape == (12,) and np.all(np.isfinite(ret))
    # expert_returns rebuilds each learner episode's initial state and raises if one differs
    # (its expert is the demonstrating one, which varies per episode: its returns differ)
    assert expert_returns(task, states[:, 0], seed=bench.EVAL_SEED,
                          num_envs=bench.SAMPLER_ENVS).shape == (12,)
    with pytest.raises(ValueError):
        expert_returns(task, states[::-1, 0], seed=bench.EVAL_SEED, num_envs=bench.SAMPLER_ENVS)


def test_coordinate_search_keeps_the_robustness_margin(bench, monkeypatch):
    shipped = {k: v for k, v in bench.WipingExpert().settings().items() if k in bench.WIPING_GRID}
    low = bench.search_score("wiping", dict(shipped, f_target=1.55), 4)   # pays more, breaks GT
    start = bench.search_score("wiping", shipped, 4)
    assert low["mean"] > start["mean"] and low["rho_min"] <= 0 < start["rho_min"]
    monkeypatch.setattr(bench, "WIPING_GRID", {"f_target": (1.55, 1.75, 1.9)})
    found, score, evaluated = bench.coordinate_search("wiping", shipped, 4, margin=0.0)
    assert found == shipped and score["mean"] == start["mean"] and evaluated == 3


def test_wiping_expert_settings_are_checked(bench):
    assert bench.WipingExpert(f_target=1.8).settings()["f_target"] == 1.8
    with pytest.raises(ValueError, match="unknown WipingExpert settings \\['speed'\\]"):
        bench.WipingExpert(speed=1.0)
    with pytest.raises(ValueError, match="v_wipe must be finite and >= 0"):
        bench.WipingExpert(v_wipe=-1.0)
    with pytest.raises(ValueError, match="no searched expert for task 'navigation-gt1'"):
        bench.search_grid("navigation-gt1")


def test_peg_robustness_is_in_deg_and_mm(bench):
    """The raw robustness's minimum is a distance's (m) whatever the tilt's margin (deg)."""
    names = get_task("peg").feature_names
    col = {k: names.index(k) for k in ("pth", "d_hole_peg", "d_jaw_peg")}
    s = np.zeros((1, 4, len(names)))
    s[0, :, col["pth"]] = [0.0, 36.88, 20.0, 0.0]       # tilted 2 deg past 34.88, then upright
    s[0, :, col["d_hole_peg"]] = [0.0, 0.0, 0.0, 0.004]  # 7.2 mm threshold: 3.2 mm margin
    s[0, :, col["d_jaw_peg"]] = 0.0                      # held: 5.3 mm margin
    raw = robustness(get_task("peg").gt_formula(), s)[0]
    assert raw == pytest.approx(0.0032)
    assert bench.gt_robustness("peg", s)[0] == pytest.approx(2.0)
    s[0, 3, col["d_hole_peg"]] = 0.0066                  # 0.6 mm margin: below the tilt's
    assert bench.gt_robustness("peg", s)[0] == pytest.approx(0.6)
    assert bench.gt_robustness("wiping", np.zeros((1, 3, 9)))[0] == robustness(
        get_task("wiping").gt_formula(), np.zeros((1, 3, 9)))[0]
