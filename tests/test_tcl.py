"""TCL (ilcl_lite.baselines.tcl): shaping and AIRL logits by hand, the game end to end."""

from __future__ import annotations

import dataclasses
import json
import math
import time

import numpy as np
import pytest
import torch

from ilcl_lite.baselines.common import make_config
from ilcl_lite.baselines.tcl import (PRESETS, ConstraintReward, PrimaryReward, TCLConfig,
                                     airl_logits, learn)
from ilcl_lite.rl.ppo import PPOConfig
from ilcl_lite.data import load_demos


def test_shaped_constraint_reward_and_airl_logits_by_hand():
    torch.manual_seed(0)
    f = ConstraintReward(3, hidden=(8,), potential_hidden=(8,), gamma=0.9)
    x, x2 = torch.randn(5, 3), torch.randn(5, 3)
    done = torch.tensor([0.0, 0.0, 1.0, 0.0, 1.0])
    with torch.no_grad():
        r, phi, phi2 = f.r(x)[:, 0], f.phi(x)[:, 0], f.phi(x2)[:, 0]
        expected = r + 0.9 * (1 - done) * phi2 - phi        # zero potential after the end
        torch.testing.assert_close(f(x, x2, done), expected)
        torch.testing.assert_close(f.base(x), r)           # transfer: the unshaped r_c(s)
    # AIRL: logit = f_c + sg(r_p) - log pi; the gradient reaches f_c only
    p = PrimaryReward(2, 2, hidden=(8,))
    rp = p(torch.randn(5, 2), torch.randn(5, 2), torch.randn(5, 2))
    fc = f(x, x2, done)
    logp = torch.randn(5)
    logits = airl_logits(fc, rp, logp)
    torch.testing.assert_close(logits, fc + rp - logp)
    logits.sum().backward()
    assert all(q.grad is None for q in p.parameters())
    assert all(q.grad is not None for q in f.r.parameters())


def test_config_rejects_bad_values():
    with pytest.raises(ValueError, match="batch_size"):
        TCLConfig(batch_size=0)
    with pytest.raises(ValueError, match="target_kl"):
        TCLConfig(ppo=PPOConfig(target_kl=None))
    with pytest.raises(ValueError, match="hidden is a setting of its 'ppo' config"):
        learn("navigation-gt1", config={"hidden": (32, 32)})       # the flat layout of old
    with pytest.raises(ValueError, match="unknown TCLConfig fields"):
        learn("navigation-gt1", config={"epochs": 3})
    with pytest.raises(TypeError, match="config must be"):
        learn("navigation-gt1", config=3)


def test_tcl_quick_navigation_gt1_end_to_end():
    """The quick budget runs the game, scores finite VR / REW / TR, and transfers."""
    torch.set_num_threads(1)
    t0 = time.perf_counter()
    res = learn("navigation-gt1", budget="quick", seed=0, progress=False)
    m = res.metrics["train"]
    assert m.n == 50 and all(math.isfinite(v) for v in (m.vr, m.rew, m.tr))
    assert 0.0 <= m.vr <= 100.0 and m.tr >= 0.0
    cfg = TCLConfig(**res.extra["config"])
    assert len(res.history) == cfg.total_steps // (cfg.ppo.num_envs * 25)   # a round per iter
    assert all(math.isfinite(h["disc_loss"]) and 0 <= h["disc_acc"] <= 1 for h in res.history)
    assert math.isfinite(res.extra["alpha"]) and math.isfinite(res.extra["beta"])
    cost = res.constraint_fn(load_demos("navigation-gt1").states)
    assert cost.shape == (20, 26) and np.isfinite(cost).all()
    assert time.perf_counter() - t0 < 40.0
    tr = res.transfer(variants=1, n=10, progress=False)
    mt = tr["mean"]
    assert mt.n == 10 and all(math.isfinite(v) for v in (mt.vr, mt.rew, mt.tr))


def test_config_nests_the_ppo_config():
    cfg = make_config(TCLConfig, {"ppo": {"lr": 1e-3}}, "quick", PRESETS)
    assert (cfg.ppo.lr, cfg.ppo.update_epochs, cfg.ppo.ent_coef, cfg.batch_size) == \
        (1e-3, 5, 1e-2, 100)
    run = cfg.ppo_config(4000, horizon=25)
    assert (run.total_steps, run.num_minibatches, run.clip_vloss) == (4000, 4, False)
    assert TCLConfig(**json.loads(json.dumps(dataclasses.asdict(cfg)))) == cfg
