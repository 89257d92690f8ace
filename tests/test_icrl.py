"""ICRL (ilcl_lite.baselines.icrl): importance weights by hand, the MLE step, end to end."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
import torch

from ilcl_lite.baselines.common import constraint_features, reward_features
from ilcl_lite.baselines.icrl import (ICRLConfig, FeasibilityNet, backward_step,
                                      importance_weights, learn)

TASK = "navigation-gt1"


def test_importance_weights_by_hand():
    eps = 1e-5
    old = torch.tensor([[0.5, 0.5], [0.8, 0.4]], dtype=torch.float64)
    new = torch.tensor([[0.25, 0.5], [0.8, 0.8]], dtype=torch.float64)
    # trajectory products of (new + eps) / (old + eps)
    p0 = (0.25 + eps) / (0.5 + eps) * 1.0
    p1 = 1.0 * (0.8 + eps) / (0.4 + eps)
    w, kl_on, kl_no = importance_weights(old, new, eps)
    mean = (p0 + p1) / 2
    np.testing.assert_allclose(w.numpy(), [p0 / mean, p1 / mean], rtol=1e-6)
    assert w.sum().item() == pytest.approx(2.0)
    assert kl_on == pytest.approx(-(math.log(p0) + math.log(p1)) / 2, rel=1e-6)
    assert kl_no == pytest.approx(((p0 - mean) * math.log(p0) + (p1 - mean) * math.log(p1))
                                  / 2 / mean, rel=1e-6)
    # unchanged network: unit weights, zero KLs
    w, kl_on, kl_no = importance_weights(old, old, eps)
    np.testing.assert_allclose(w.numpy(), 1.0)
    assert kl_on == 0.0 and kl_no == 0.0


def test_importance_weights_are_finite_for_long_trajectories():
    """Log space: a product of 200 ratios of 1e-3 would underflow in float32."""
    old = torch.full((3, 200), 0.9)
    new = old.clone()
    new[0] = 0.9e-3
    w, kl_on, _ = importance_weights(old, new)
    assert torch.isfinite(w).all() and w[0] < 1e-30 and w[1:].sum().item() == pytest.approx(3.0)
    assert math.isfinite(kl_on) and kl_on > 0
    with pytest.raises(ValueError, match="zeta_old"):
        importance_weights(old, new[:, :5])


def test_backward_step_separates_expert_from_nominal():
    """Expert states at x > 0, nominal at x < 0: zeta rises on the expert and falls elsewhere."""
    torch.manual_seed(0)
    net = FeasibilityNet(1, (16,))
    opt = torch.optim.Adam(net.parameters(), lr=1e-2, eps=1e-5)
    expert = torch.rand(200, 1) + 0.1
    nominal = -torch.rand(10, 20, 1) - 0.1
    cfg = ICRLConfig(backward_iters=100, cn_lr=1e-2, target_kl_old_new=1e9,
                     target_kl_new_old=1e9)
    with torch.no_grad():
        before = net(expert).mean().item()
    stats = backward_step(net, opt, expert, nominal, cfg)
    with torch.no_grad():
        assert net(expert).mean() > max(before, 0.7)
        assert net(nominal.reshape(-1, 1)).mean() < 1e-3
    assert stats["early_stop"] == 100
    # a tight KL target stops the backward pass early
    net2 = FeasibilityNet(1, (16,))
    opt2 = torch.optim.Adam(net2.parameters(), lr=1e-2, eps=1e-5)
    stats = backward_step(net2, opt2, expert, nominal,
                          ICRLConfig(backward_iters=100, cn_lr=1e-2, target_kl_new_old=1e-3))
    assert stats["early_stop"] < 100


def test_feature_selection_follows_the_paper_rule():
    assert constraint_features(TASK) == (4, 6, 8)          # pR_dist, pG_dist, pB_dist
    assert reward_features(TASK) == (0, 1, 2, 3)
    assert reward_features("wiping") == (2, 8)
    assert reward_features("peg") == (7,)


def test_icrl_quick_end_to_end():
    t0 = time.perf_counter()
    res = learn(TASK, "quick", seed=0, progress=False)
    wall = time.perf_counter() - t0
    m = res.metrics["train"]
    assert m.n == 50 and all(math.isfinite(x) for x in (m.vr, m.rew, m.tr))
    assert len(res.history) == 4                            # quick: 4 forward/backward rounds
    assert 0 < res.wall_time <= wall
    states = np.random.default_rng(0).uniform(0, 1, (7, 3, 10))
    c = res.constraint_fn(states)
    assert c.shape == (7, 3) and np.all((c >= 0) & (c <= 1))
    # the cost reads only the GT-constraint features: changing the others changes nothing
    other = states.copy()
    other[..., [0, 1, 2, 3, 5, 7, 9]] += 0.3
    np.testing.assert_array_equal(res.constraint_fn(other), c)
    assert "pR_dist" in res.constraint and res.to_json()["metrics"]["train"]["n"] == 50
    with pytest.raises(ValueError, match="unknown ICRLConfig fields"):
        learn(TASK, "quick", config={"n_iter": 2})
    with pytest.raises(ValueError, match="budget"):
        learn(TASK, "fast")


def test_config_nests_the_ppo_config():
    """cfg.ppo is a PPOConfig; a dict merges into the preset's (the Lagrangian stays on)."""
    from ilcl_lite.baselines.common import make_config
    from ilcl_lite.baselines.icrl import PRESETS
    from ilcl_lite.rl.ppo import PPOConfig

    cfg = make_config(ICRLConfig, {"ppo": {"target_kl": 0.05}}, "quick", PRESETS)
    assert isinstance(cfg.ppo, PPOConfig)
    assert (cfg.ppo.lagrangian, cfg.ppo.lr, cfg.ppo.target_kl) == ("pid", 1e-3, 0.05)
    run = cfg.ppo_config(4000, progress=False)
    assert (run.total_steps, run.lagrangian, run.cost_limit) == (4000, "pid", 0.0)
    import dataclasses
    import json

    assert ICRLConfig(**json.loads(json.dumps(dataclasses.asdict(cfg)))) == cfg
    with pytest.raises(ValueError, match="torch_threads is a setting of its 'ppo' config"):
        make_config(ICRLConfig, {"torch_threads": 2}, "quick", PRESETS)
