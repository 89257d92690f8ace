"""The scripted experts' settings machinery (``ilcl_lite.envs.scripted``) as wiping's and peg's
demonstrating experts use it: per-episode draws from their ranges, reproducible from the rng."""

import numpy as np
import pytest

import ilcl_lite.envs as envs
from ilcl_lite.envs.experts import WipingExpert
from ilcl_lite.envs.peg_expert import PegExpert
from ilcl_lite.registration import make_task_env

EXPERTS = {"wiping": WipingExpert, "peg": PegExpert}


@pytest.mark.parametrize("task", sorted(EXPERTS))
def test_demonstrating_expert_draws_its_ranges_per_episode_reproducibly(task):
    cls = EXPERTS[task]
    env = make_task_env(task, split="train")
    runs = [[envs.rollout(env, envs.make_expert(task, rng=3), s) for s in (5, 6)]
            for _ in range(2)]
    for a, b in zip(*runs):                                  # same rng, same demonstrations
        np.testing.assert_array_equal(a.actions, b.actions)
    expert, drawn = cls(rng=0), {name: [] for name in cls.DEMO_RANGES}
    assert drawn, f"{cls.__name__} draws nothing"
    for s in range(20):
        env.reset(seed=s)
        expert.reset(env)
        for name in drawn:
            drawn[name].append(expert.settings()[name])
    for name, (lo, hi) in cls.DEMO_RANGES.items():
        assert lo <= min(drawn[name]) and max(drawn[name]) <= hi
        assert np.ptp(drawn[name]) > 0.5 * (hi - lo), name
    nominal = cls()                                           # no rng: the settings as given
    env.reset(seed=0)
    nominal.reset(env)
    assert nominal.settings() == cls().settings()


@pytest.mark.parametrize("task", sorted(EXPERTS))
def test_expert_settings_and_ranges_are_checked(task):
    cls = EXPERTS[task]
    name = next(iter(cls.DEMO_RANGES))
    with pytest.raises(ValueError, match=f"range of {name} must satisfy low <= high"):
        cls(ranges={name: (2.0, 1.0)})
    with pytest.raises(ValueError, match=rf"unknown {cls.__name__} settings \['grip'\]"):
        cls(ranges={"grip": (0.0, 1.0)})
    with pytest.raises(ValueError, match=f"{cls.__name__} {name} must be finite"):
        cls(**{name: float("nan")})
    assert cls(**{name: 0.5 * sum(cls.DEMO_RANGES[name])}).settings()[name] == \
        0.5 * sum(cls.DEMO_RANGES[name])
