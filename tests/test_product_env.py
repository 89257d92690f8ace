"""ProductEnv / ProductVectorEnv: check_env, observation layout, DFA convention
(q after reset = delta(q0, L(s_0))), episode-end robustness, gymnasium.vector compatibility."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces
from gymnasium.utils.env_checker import check_env

from ilcl_lite.envs.product import ProductEnv, ProductVectorEnv
from ilcl_lite.logic import parse, robustness, to_dfa

# the point must stay right of x = 0.1 and eventually get above y = 0.8
PHI = parse("G s0 > 0.1 & F s1 > 0.8")


class PointEnv(gym.Env):
    """Toy 2-D point: obs = position in [0, 1]^2, action = displacement, 20 steps."""

    metadata = {"render_modes": []}

    def __init__(self, horizon: int = 20):
        self.observation_space = spaces.Box(0.0, 1.0, shape=(2,), dtype=np.float32)
        self.action_space = spaces.Box(-0.2, 0.2, shape=(2,), dtype=np.float32)
        self.horizon = horizon
        self._x = np.zeros(2, dtype=np.float32)
        self._t = 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self._x = self.np_random.uniform(0.0, 1.0, size=2).astype(np.float32)
        self._t = 0
        return self._x.copy(), {}

    def step(self, action):
        self._x = np.clip(self._x + np.asarray(action, dtype=np.float32), 0.0, 1.0)
        self._t += 1
        reward = float(-np.abs(self._x - 0.5).sum())
        return self._x.copy(), reward, False, self._t >= self.horizon, {}


class DictObsEnv(PointEnv):
    def __init__(self):
        super().__init__()
        self.observation_space = spaces.Dict({"x": spaces.Box(0, 1, (2,))})


def rollout(env, seed: int, steps: int):
    """(observations, infos) of ``steps`` steps with seeded random actions."""
    rng = np.random.default_rng(seed)
    obs, info = env.reset(seed=seed)
    out = [(obs, info)]
    for _ in range(steps):
        action = rng.uniform(-0.2, 0.2, size=env.action_space.shape).astype(np.float32)
        obs, _, terminated, truncated, info = env.step(action)
        out.append((obs, info))
        if np.all(np.asarray(terminated) | np.asarray(truncated)) and np.ndim(terminated) == 0:
            break
    return out


def test_check_env_passes():
    with warnings.catch_warnings():
        warnings.simplefilter("error")          # no warnings from the checker either, except
        warnings.filterwarnings("ignore", message=".*different from the unwrapped")  # "a wrapper"
        check_env(ProductEnv(PointEnv(), PHI), skip_render_check=True)


def test_observation_layout_and_convention():
    env = ProductEnv(PointEnv(), PHI)
    dfa = to_dfa(PHI)
    n = dfa.n_states
    assert env.observation_space.shape == (2 + n,)
    assert env.observation_space.dtype == np.float32
    np.testing.assert_array_equal(env.observation_space.low[2:], 0)
    np.testing.assert_array_equal(env.observation_space.high[2:], 1)
    steps = rollout(env, seed=3, steps=20)
    states = np.array([obs[:2] for obs, _ in steps], dtype=np.float64)
    q = dfa.run(states)                        # q0, then after s_0, s_1, ...
    for t, (obs, info) in enumerate(steps):
        assert env.observation_space.contains(obs)
        assert obs[2:].sum() == 1 and obs[2 + info["q"]] == 1
        assert info["q"] == q[t + 1]            # after reset: delta(q0, L(s_0))
        assert info["accepting"] == (q[t + 1] in dfa.accepting)
        assert info["in_sink"] == (q[t + 1] == dfa.sink)
    last = steps[-1][1]
    assert "robustness" in last and "robustness" not in steps[-2][1]
    assert last["robustness"] == robustness(PHI, states)
    assert last["accepting"] == (last["robustness"] > 0)
    np.testing.assert_array_equal(env.episode_states, states)


def test_accepting_matches_robustness_over_many_episodes():
    env = ProductEnv(PointEnv(), PHI)
    outcomes = set()
    for seed in range(40):
        last = rollout(env, seed=seed, steps=20)[-1][1]
        assert last["accepting"] == (last["robustness"] > 0)
        outcomes.add(bool(last["accepting"]))
    assert outcomes == {True, False}            # both cases were exercised


def test_buffer_grows_past_capacity():
    env = ProductEnv(PointEnv(horizon=150), PHI)   # no spec: capacity 64, then doubled
    steps = rollout(env, seed=0, steps=150)
    states = np.array([obs[:2] for obs, _ in steps], dtype=np.float64)
    assert env.episode_states.shape == (151, 2)
    assert steps[-1][1]["robustness"] == robustness(PHI, states)


def test_state_fn_and_errors():
    env = ProductEnv(PointEnv(), parse("G s0 < 2"), state_fn=lambda obs, info: obs[::-1])
    obs, info = env.reset(seed=0)
    assert info["accepting"]
    with pytest.raises(TypeError, match="Formula"):
        ProductEnv(PointEnv(), "G s0 < 1")
    with pytest.raises(TypeError, match="Box"):
        ProductEnv(DictObsEnv(), PHI)
    with pytest.raises(ValueError, match="index 4"):
        ProductEnv(PointEnv(), parse("G s4 < 1")).reset(seed=0)
    bad = ProductEnv(PointEnv(), PHI, state_fn=lambda obs, info: np.array([np.nan, 0.0]))
    with pytest.raises(ValueError, match="NaN"):
        bad.reset(seed=0)
    with pytest.raises(RuntimeError, match="reset"):
        ProductEnv(PointEnv(), PHI).step(np.zeros(2, dtype=np.float32))


def _vector_rollout(vec, seed: int, steps: int):
    rng = np.random.default_rng(seed)
    obs, info = vec.reset(seed=seed)
    records = [(obs, info)]
    for _ in range(steps):
        actions = rng.uniform(-0.2, 0.2, size=(vec.num_envs, 2)).astype(np.float32)
        obs, _, _, _, info = vec.step(actions)
        records.append((obs, info))
    return records


@pytest.mark.parametrize("mode", [gym.vector.AutoresetMode.NEXT_STEP,
                                  gym.vector.AutoresetMode.SAME_STEP])
def test_vector_forms_agree(mode):
    n, steps = 3, 45                            # two episodes of 20 steps and a bit
    per_env = gym.vector.SyncVectorEnv([lambda: ProductEnv(PointEnv(), PHI)] * n,
                                       autoreset_mode=mode)
    wrapped = ProductVectorEnv(gym.vector.SyncVectorEnv([PointEnv] * n, autoreset_mode=mode), PHI)
    assert wrapped.single_observation_space == per_env.single_observation_space
    assert wrapped.observation_space.shape == (n, 2 + to_dfa(PHI).n_states)
    a, b = _vector_rollout(per_env, 7, steps), _vector_rollout(wrapped, 7, steps)
    ends = 0
    for (obs_a, info_a), (obs_b, info_b) in zip(a, b):
        np.testing.assert_array_equal(obs_a, obs_b)
        np.testing.assert_array_equal(info_a["q"], info_b["q"])
        np.testing.assert_array_equal(info_a["accepting"], info_b["accepting"])
        if mode == gym.vector.AutoresetMode.NEXT_STEP:
            assert ("robustness" in info_a) == ("robustness" in info_b)
            if "robustness" in info_a:
                mask = info_a["_robustness"]
                np.testing.assert_array_equal(mask, info_b["_robustness"])
                np.testing.assert_array_equal(info_a["robustness"][mask],
                                              info_b["robustness"][mask])
                ends += int(mask.sum())
        else:
            if "robustness" in info_b:
                final = info_a["final_info"]
                mask = info_b["_robustness"]
                np.testing.assert_array_equal(final["robustness"][mask],
                                              info_b["robustness"][mask])
                np.testing.assert_array_equal(final["accepting"][mask],
                                              info_b["final_accepting"][mask])
                ends += int(mask.sum())
    assert ends == 2 * n


def test_vector_disabled_autoreset_with_mask():
    base = gym.vector.SyncVectorEnv([PointEnv] * 2,
                                    autoreset_mode=gym.vector.AutoresetMode.DISABLED)
    vec = ProductVectorEnv(base, PHI)
    obs, info = vec.reset(seed=1)
    for _ in range(20):
        obs, _, term, trunc, info = vec.step(np.zeros((2, 2), dtype=np.float32))
    assert trunc.all() and info["_robustness"].all()
    obs, info = vec.reset(options={"reset_mask": np.array([True, False])})
    dfa = to_dfa(PHI)
    assert info["q"][0] == dfa.step(0, obs[0, :2].astype(np.float64))


def test_with_navigation_env_if_available():
    envs = pytest.importorskip("ilcl_lite.envs")
    from ilcl_lite.task_specs import get_task
    spec = get_task("navigation-gt1")
    try:
        env = gym.make(spec.env_id)
    except Exception as error:  # the env package is developed in parallel
        pytest.skip(f"navigation env not available: {error}")
    product = envs.ProductEnv(env, spec.gt_formula())
    check_env(product.unwrapped)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*different from the unwrapped")
        check_env(product, skip_render_check=True)
    steps = rollout(product, seed=0, steps=spec.horizon_train + 5)
    states = np.array([obs[:spec.state_dim] for obs, _ in steps], dtype=np.float64)
    assert steps[-1][1]["robustness"] == robustness(spec.gt_formula(), states)
