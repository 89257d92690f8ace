"""Shipped demonstrations: shapes, GT satisfaction, replay, bit-for-bit regeneration, errors."""

import gymnasium as gym
import numpy as np
import pytest

from ilcl_lite.data import load_demos, load_unconstrained, save_npz
from ilcl_lite.data.make_demos import generate
from ilcl_lite.envs import navigation as nav
from ilcl_lite.envs import wiping as wip
from ilcl_lite.logic import robustness
from ilcl_lite.task_specs import get_task

TASKS = ("navigation-gt1", "navigation-gt2", "wiping")
REWARD = {"navigation-gt1": nav.navigation_reward, "navigation-gt2": nav.navigation_reward,
          "wiping": wip.wiping_reward}


@pytest.mark.parametrize("task", TASKS)
def test_shapes_and_counts(task):
    spec = get_task(task)
    d = load_demos(task)
    T, k = spec.horizon_train, spec.state_dim
    assert d.states.shape == (spec.n_demos, T + 1, k)
    assert d.actions.shape == (spec.n_demos, T, 2)
    assert d.rewards.shape == (spec.n_demos, T)
    assert d.states.dtype == np.float64 and len(d) == spec.n_demos and d.horizon == T
    assert d.env_config == {"task": task, "split": "train", "variant": None}
    assert 0 < d.acceptance_rate <= 1
    u = load_unconstrained(task)
    assert u.states.shape[1:] == (T + 1, k) and len(u) >= 10


@pytest.mark.parametrize("task", TASKS)
def test_gt_satisfied_by_every_demo_and_violated_by_unconstrained(task):
    phi = get_task(task).gt_formula()
    d, u = load_demos(task), load_unconstrained(task)
    rho = robustness(phi, d.states)
    assert np.all(rho > 0)
    np.testing.assert_allclose(rho, d.robustness)
    rho_u = robustness(phi, u.states)
    np.testing.assert_allclose(rho_u, u.robustness)
    assert np.mean(rho_u <= 0) >= 0.8


@pytest.mark.parametrize("task", TASKS)
def test_rewards_match_states(task):
    for d in (load_demos(task), load_unconstrained(task)):
        np.testing.assert_allclose(d.rewards, REWARD[task](d.states[:, 1:]), atol=1e-12)
        assert np.all(np.abs(d.actions) <= gym.make(get_task(task).env_id).action_space.high)


@pytest.mark.parametrize("task", TASKS)
def test_replay_reproduces_states(task):
    d = load_demos(task)
    env = gym.make(get_task(task).env_id, split="train")
    for i in (0, len(d) - 1):
        obs, _ = env.reset(seed=int(d.seeds[i]))
        states = [obs]
        for a in d.actions[i]:
            obs, *_ = env.step(a)
            states.append(obs)
        np.testing.assert_array_equal(np.array(states), d.states[i])


@pytest.mark.parametrize("task", TASKS)
@pytest.mark.parametrize("kind", ["expert", "unconstrained"])
def test_regeneration_is_bit_for_bit(task, kind, tmp_path):
    shipped = load_demos(task) if kind == "expert" else load_unconstrained(task)
    fresh = generate(task, kind)
    name = "demos.npz" if kind == "expert" else "unconstrained.npz"
    save_npz(tmp_path / name, fresh.to_arrays())
    from ilcl_lite.data import demo_path
    assert (tmp_path / name).read_bytes() == demo_path(task, kind).read_bytes()
    np.testing.assert_array_equal(fresh.states, shipped.states)


@pytest.mark.parametrize("task, ratio, diagonal", [("navigation-gt1", 0.996, 0.108),
                                                  ("navigation-gt2", 0.998, 0.610)])
def test_navigation_demos_walk_at_the_box_speed_close_to_the_noise_free_planner(task, ratio,
                                                                              diagonal):
    """Eq. (3) takes the expert as the best GT-satisfying behaviour: the demonstrator is the
    box-speed planner, and its margins and noise cost it only a few % of the noise-free one's
    return on the same layouts (the Euclidean planner's demos were 13% below it; the margins,
    U(0.005, 0.03), are on average below the planner's 0.02)."""
    from ilcl_lite.envs import make_expert
    from ilcl_lite.envs.experts import NavigationExpert, rollout

    assert make_expert(task, rng=0).norm == "chebyshev"
    d = load_demos(task)
    env = gym.make(get_task(task).env_id, split="train")
    box = [rollout(env, NavigationExpert(norm="chebyshev"), int(s)).rewards.sum() for s in d.seeds]
    assert d.returns.mean() / np.mean(box) == pytest.approx(ratio, abs=5e-4)   # measured
    speed = np.abs(d.actions).max(axis=2)                   # per-axis speed, (n, T)
    fast = np.linalg.norm(d.actions, axis=2)[speed > 0.14] > 1.2 * nav.V_MAX    # diagonal moves
    assert np.mean(fast) == pytest.approx(diagonal, abs=1e-3)          # measured (Euclidean: 0)


def test_errors(tmp_path):
    with pytest.raises(ValueError, match="unknown task"):
        load_demos("pong")
    with pytest.raises(ValueError, match="no expert rollouts"):
        load_demos("navigation-gt1", tmp_path / "missing.npz")
    d = load_demos("navigation-gt1")
    arrays = d.to_arrays()
    arrays["states"] = arrays["states"][:, :-1]            # one state short
    save_npz(tmp_path / "short.npz", arrays)
    with pytest.raises(ValueError, match="states has shape"):
        load_demos("navigation-gt1", tmp_path / "short.npz")
    with pytest.raises(ValueError, match="navigation-gt1"):
        load_demos("navigation-gt2", tmp_path / "short.npz")   # file of another task
    arrays = d.to_arrays()
    arrays["actions"] = arrays["actions"][..., :1]
    save_npz(tmp_path / "act.npz", arrays)
    with pytest.raises(ValueError, match="actions has shape"):
        load_demos("navigation-gt1", tmp_path / "act.npz")
    with pytest.raises(ValueError, match="no demonstration generator"):
        generate("pong")
