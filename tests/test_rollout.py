"""The rollout layer (ilcl_lite.rl.rollout): vector env, horizon, action scaling, runner."""

import gymnasium as gym
import numpy as np
import pytest
import torch

from ilcl_lite.logic import to_dfa
from ilcl_lite.rl import make_vector_env
from ilcl_lite.rl.rollout import (ActionScaler, EpisodeRunner, horizon_of, sampling_runner,
                                  torch_threads)
from ilcl_lite.task_specs import get_task

GT1 = get_task("navigation-gt1")


def test_action_scaler_round_trip_and_clip():
    sc = ActionScaler(gym.spaces.Box(np.array([-1.0, 0.0], np.float32),
                                   np.array([3.0, 0.5], np.float32)))
    np.testing.assert_allclose(sc.scale, [2.0, 0.25])
    np.testing.assert_allclose(sc.bias, [1.0, 0.25])
    y = np.array([[-1.0, 1.0], [0.5, -0.2]])
    np.testing.assert_allclose(sc.to_unit(sc.to_env(y)), y)
    np.testing.assert_allclose(sc.to_env(torch.tensor([[2.0, -3.0]])), [[3.0, 0.0]])  # clipped
    np.testing.assert_allclose(sc.to_unit([[5.0, 0.25]]), [[1.0, 0.0]])
    with pytest.raises(ValueError, match="bounded"):
        ActionScaler(gym.spaces.Box(-np.inf, np.inf, (2,)))


def test_runner_product_env_dfa_states_and_lockstep_equal_run():
    phi = GT1.gt_formula()
    a = EpisodeRunner(make_vector_env(GT1.env_id, 3, phi))
    assert (a.N, a.T, a.k, a.m, a.n_q) == (3, 25, 10, 2, to_dfa(phi).n_states)
    assert a.T == horizon_of(a.venv.env.envs[0])
    rng = np.random.default_rng(0)
    acts = rng.uniform(-0.15, 0.15, (25, 3, 2))
    ep = a.run(lambda s, t: acts[t], seed=0)
    assert ep.states.shape == (3, 26, 10) and ep.actions.shape == (3, 25, 2)
    np.testing.assert_array_equal(a.q, to_dfa(phi).run(ep.states)[:, 1:])
    # reset + step by hand (lockstep use) gives the same batch, plain env the same states
    b = EpisodeRunner(make_vector_env(GT1.env_id, 3))
    assert not b.product and b.q is None and b.n_q == 0
    b.reset(seed=0)
    for t in range(b.T):
        b.step(t, acts[t])
    np.testing.assert_array_equal(b.states, a.states)
    np.testing.assert_array_equal(b.rewards, a.rewards)
    a.close(), b.close()


def test_runner_refuses_early_end_and_wrong_state_dim():
    runner = EpisodeRunner(make_vector_env("Pendulum-v1", 2))      # T = 200 from the spec
    runner.T = 300                                                 # pretend a longer horizon
    with pytest.raises(ValueError, match="fixed-horizon"):
        runner.run(lambda s, t: np.zeros((2, 1)), seed=0)
    with pytest.raises(ValueError, match="state dim"):
        sampling_runner(GT1.env_id, 4, 10, state_dim=7)
    with pytest.raises(ValueError, match="num_envs"):
        make_vector_env(GT1.env_id, 0)


def test_torch_threads_restores():
    old = torch.get_num_threads()
    with torch_threads(1):
        assert torch.get_num_threads() == 1
    assert torch.get_num_threads() == old


def test_runner_steps_what_the_product_vector_env_steps():
    """Stepping the sub-envs directly and the DFAs in one lookup gives ProductVectorEnv.step's
    states, rewards and DFA states, over two batches (the second reset unseeded)."""
    phi = GT1.gt_formula()
    rng = np.random.default_rng(1)
    acts = rng.uniform(-0.2, 0.2, (2, 25, 3, 2))                 # some beyond the bounds
    runner = EpisodeRunner(make_vector_env(GT1.env_id, 3, phi))
    venv = make_vector_env(GT1.env_id, 3, phi)
    for b in range(2):
        runner.reset(seed=7 if b == 0 else None)
        obs, _ = venv.reset(seed=7 if b == 0 else None)
        for t in range(runner.T):
            runner.step(t, acts[b, t])
            obs, r, *_ = venv.step(acts[b, t])
            np.testing.assert_array_equal(runner.states[:, t + 1], obs[:, :10])
            np.testing.assert_array_equal(runner.rewards[:, t], r)
            np.testing.assert_array_equal(runner.q[:, t + 1], obs[:, 10:].argmax(1))
    runner.close(), venv.close()
