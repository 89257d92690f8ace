"""MTICL (ilcl_lite.baselines.mticl): the constraint regression by hand, the game end to end."""

from __future__ import annotations

import dataclasses
import json
import math
import time

import numpy as np
import pytest
import torch

from ilcl_lite.baselines.common import make_config
from ilcl_lite.baselines.mticl import (PRESETS, MTICLConfig, ConstraintNet, fit_constraint, learn,
                                       step_cost)
from ilcl_lite.data import load_demos, load_unconstrained


@pytest.fixture(autouse=True)
def one_thread():
    old = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(old)


def _fit(expert, learner, steps=400):
    torch.manual_seed(0)
    net = ConstraintNet(1, hidden=())                       # the original's linear constraint
    loss = fit_constraint(net, np.asarray(expert, float)[:, None],
                          np.asarray(learner, float)[:, None], steps=steps, batch=4096,
                          lr=0.02, generator=torch.Generator().manual_seed(0))
    c0, c1 = net.numpy(np.array([[0.0], [1.0]]))
    return c0, c1, loss


def test_regression_targets_on_a_toy_by_hand():
    """Expert at x = 0, learner rounds at x = 0 then x = 1, linear c = w x + b.

    Equal batches from both sides, so the loss is ``(b + 1)^2 + 1/2 (b - 1)^2 +
    1/2 (w + b - 1)^2`` (the learner half splits between its two rounds): minimised by
    ``w + b = 1`` and ``2 (b + 1) + (b - 1) = 0``, i.e. ``c(0) = -1/3``, ``c(1) = 1``; the
    minimum is ``(2/3)^2 + (2/3)^2 / 2 = 2/3``.  With the first round only (learner = expert
    states), c(0) is the mean of the labels, 0."""
    c0, c1, loss = _fit(np.zeros(200), np.concatenate([np.zeros(100), np.ones(100)]))
    assert c0 == pytest.approx(-1 / 3, abs=0.05)
    assert c1 == pytest.approx(1.0, abs=0.05)
    assert loss == pytest.approx(2 / 3, abs=0.05)
    c0, _, loss = _fit(np.zeros(200), np.zeros(100))
    assert c0 == pytest.approx(0.0, abs=0.05)
    assert loss == pytest.approx(1.0, abs=0.05)
    # separable: the targets themselves
    c0, c1, loss = _fit(np.zeros(200), np.ones(100))
    assert (c0, c1) == (pytest.approx(-1.0, abs=0.03), pytest.approx(1.0, abs=0.03))
    assert loss < 1e-3


def test_step_cost_and_bad_input():
    c = torch.tensor([-2.0, 0.0, math.e - 1.0])
    assert torch.allclose(step_cost(c), torch.tensor([0.0, 0.0, 1.0]))
    net = ConstraintNet(3)
    with pytest.raises(ValueError, match="learner samples"):
        fit_constraint(net, np.zeros((5, 3)), np.zeros((0, 3)), 1, 8, 1e-3, torch.Generator())
    with pytest.raises(ValueError, match="3 columns"):
        net.numpy(np.zeros((4, 2)))
    with pytest.raises(ValueError, match="unknown MTICLConfig fields"):
        learn("navigation-gt1", config={"roundz": 2})
    with pytest.raises(ValueError, match="rounds"):
        MTICLConfig(rounds=0)
    with pytest.raises(ValueError, match="num_envs is a setting of its 'ppo' config"):
        learn("navigation-gt1", config={"num_envs": 4})            # the flat layout of old


def test_config_nests_the_ppo_config():
    cfg = make_config(MTICLConfig, {"ppo": {"lr": 1e-3}}, "quick", PRESETS)
    assert (cfg.ppo.lr, cfg.ppo.hidden, cfg.ppo.gae_lambda, cfg.ppo.max_grad_norm) == \
        (1e-3, (64, 64), 0.97, 0.02)
    run = cfg.ppo_config(4000, cost_limit=1.5)
    assert (run.total_steps, run.cost_limit, run.lagrangian, run.pid_kd) == (4000, 1.5, "pid",
                                                                             0.1)
    assert MTICLConfig(**json.loads(json.dumps(dataclasses.asdict(cfg)))) == cfg
    assert MTICLConfig().limit(3) == pytest.approx(0.07)
    assert MTICLConfig().limit(20) == 0.0


def test_mticl_quick_navigation_gt1_end_to_end():
    """The quick budget learns a constraint, scores finite VR / REW / TR, and transfers."""
    t0 = time.perf_counter()
    res = learn("navigation-gt1", budget="quick", seed=0, progress=False)
    m = res.metrics["train"]
    assert m.n == 50 and all(math.isfinite(v) for v in (m.vr, m.rew, m.tr))
    assert 0.0 <= m.vr <= 100.0 and m.tr >= 0.0
    assert [h["round"] for h in res.history] == [0, 1, 2]
    assert res.history[1]["learner_samples"] == 2 * res.history[0]["learner_samples"]
    # the annealed limit reaches 0 in the last round; the expert's cost is the offset
    assert res.history[-1]["limit"] == 0.0 and res.history[0]["limit"] == pytest.approx(2.5)
    # the learned cost separates the expert from the (GT-violating) greedy rollouts
    expert = res.constraint_fn(load_demos("navigation-gt1").states[:, 1:])
    greedy = res.constraint_fn(load_unconstrained("navigation-gt1").states[:, 1:])
    assert expert.shape == (20, 25) and np.all(expert >= 0)
    assert expert.sum(1).mean() < greedy.sum(1).mean()
    assert res.extra["expert_cost"] == pytest.approx(expert.sum(1).mean(), rel=1e-5)
    # the learner policy observes the constraint value and its costs are the learned ones
    ro = res.policy.sample(4, seed=1)
    np.testing.assert_allclose(ro.costs, res.constraint_fn(ro.states[:, 1:]), rtol=1e-6)
    assert time.perf_counter() - t0 < 40.0
    tr = res.transfer(variants=1, n=10, progress=False)
    mt = tr["mean"]
    assert mt.n == 10 and all(math.isfinite(v) for v in (mt.vr, mt.rew, mt.tr))
