"""Option-GAIL (ilcl_lite.baselines.option_gail) and option-PPO (ilcl_lite.rl.option_ppo)."""

import dataclasses
import json
import math

import numpy as np
import pytest
import torch

from ilcl_lite.baselines.common import make_config
from ilcl_lite.baselines.hier_airl import PRESETS as HA_PRESETS
from ilcl_lite.baselines.hier_airl import HierAIRLConfig
from ilcl_lite.baselines.option_gail import (PRESETS, OptionDiscriminator, OptionGAILConfig,
                                             Transitions, learn)
from ilcl_lite.rl.option_ppo import OptionPPOConfig
from ilcl_lite.rl.options import OptionPolicy

from test_options import one_thread  # noqa: F401  (autouse fixture)


def toy_transitions(net: OptionPolicy, expert: bool, N=16, T=10, seed=0) -> Transitions:
    """Expert: x ~ N(+3, 0.3), action +0.5, options 0 then 1; policy: x ~ N(-3, 0.3),
    actions and options of the untrained option policy ``net``."""
    g = torch.Generator().manual_seed(seed)
    x = torch.randn(N, T, 2, generator=g) * 0.3 + (3.0 if expert else -3.0)
    obs = torch.cat([x, torch.ones(N, T, 1)], dim=-1)
    if expert:
        y = torch.full((N, T, 2), 0.5)
        c = torch.cat([torch.zeros(N, T // 2), torch.ones(N, T - T // 2)], 1).long()
    else:
        c, y = net.act(obs.reshape(N * T, 3), torch.full((N * T,), net.K), generator=g)
        c, y = c.reshape(N, T), y.reshape(N, T, 2)
    prev = torch.cat([torch.full((N, 1), net.K), c[:, :-1]], dim=1)
    return Transitions(x, y.clamp(-1, 1), obs, y, prev, c)


def test_discriminator_separates_expert_from_untrained_policy():
    torch.manual_seed(0)
    net = OptionPolicy(obs_dim=3, act_dim=2, n_options=2)
    cfg = OptionGAILConfig(disc_hidden=(64, 64), disc_epochs=20, disc_minibatch=40)
    disc = OptionDiscriminator(2, 2, 2, cfg)
    expert, sample = toy_transitions(net, True), toy_transitions(net, False, seed=1)
    gen = torch.Generator().manual_seed(0)
    before = disc.reward(expert, net).mean() - disc.reward(sample, net).mean()
    disc.update(sample, expert, net, gen)
    assert disc.expert_prob(expert, net).mean() > 0.9
    assert disc.expert_prob(sample, net).mean() < 0.1
    # the reward -log sigmoid(d) is larger on the expert's steps after training
    after = disc.reward(expert, net).mean() - disc.reward(sample, net).mean()
    assert after > 1.0 > abs(float(before))
    r = disc.reward(sample, net)
    assert r.shape == (16, 10) and bool((r >= 0).all())


def test_backprop_by_hand_is_autograd():
    """The discriminator's hand-written backward pass: autograd's loss and gradients."""
    torch.manual_seed(0)
    disc = OptionDiscriminator(3, 2, 3, OptionGAILConfig(disc_hidden=(16, 8)))
    inp, head = torch.randn(40, 5), torch.randint(12, (40,))
    target = torch.cat([torch.ones(20), torch.zeros(20)])
    loss = disc.backprop(inp, head, target)
    by_hand = [p.grad.clone() for p in disc.net.parameters()]
    disc.opt.zero_grad()
    ref = disc.loss((inp[:20], head[:20]), (inp[20:], head[20:]))
    ref.backward()
    assert torch.allclose(loss, ref.detach())
    for g, p in zip(by_hand, disc.net.parameters()):
        assert g.shape == p.shape and torch.allclose(g, p.grad, atol=1e-7)
    assert all(g.abs().sum() > 0 for g in by_hand)


def test_heads_are_per_option_pair():
    torch.manual_seed(0)
    disc = OptionDiscriminator(2, 1, 3, OptionGAILConfig(disc_hidden=(8,)))
    x, a = torch.randn(5, 2), torch.randn(5, 1)
    full = disc.net(torch.cat([x, a], -1)).view(5, 4, 3)
    prev, c = torch.tensor([3, 0, 1, 2, 3]), torch.tensor([0, 2, 1, 0, 2])
    assert torch.equal(disc.logits(x, a, prev, c), full[torch.arange(5), prev, c])


def test_config_checks():
    with pytest.raises(ValueError, match="inference"):
        OptionGAILConfig(inference="soft")
    with pytest.raises(ValueError, match="unknown OptionGAILConfig fields"):
        learn("navigation-gt1", config={"n_opts": 3})


def test_config_nests_the_option_ppo_config():
    """The option-PPO settings live in cfg.ppo: merged with the preset's, in JSON, refused flat."""
    cfg = make_config(OptionGAILConfig, {"ppo": {"update_epochs": 3}, "disc_epochs": 4},
                      "quick", PRESETS)
    assert isinstance(cfg.ppo, OptionPPOConfig)
    assert (cfg.ppo.minibatch_size, cfg.ppo.update_epochs, cfg.disc_epochs) == (200, 3, 4)
    assert cfg.ppo.ent_coef_option == 1e-2 and cfg.n_options == cfg.ppo.n_options == 4
    run = cfg.ppo_config(1234, progress=False)
    assert (run.total_steps, run.update_epochs, run.progress) == (1234, 3, False)
    assert cfg.ppo.total_steps != 1234                                   # cfg is not changed
    assert OptionGAILConfig(**json.loads(json.dumps(dataclasses.asdict(cfg)))) == cfg
    ha = make_config(HierAIRLConfig, None, "paper", HA_PRESETS)
    assert (ha.ppo.minibatch_size, ha.ppo.ent_coef_option) == (256, 1e-4)
    with pytest.raises(ValueError, match=r"minibatch_size is a setting of its 'ppo' config"):
        make_config(OptionGAILConfig, {"minibatch_size": 100}, "quick", PRESETS)
    with pytest.raises(ValueError, match=r"unknown OptionPPOConfig fields in .*ppo: mb"):
        make_config(OptionGAILConfig, {"ppo": {"mb": 1}}, "quick", PRESETS)
    with pytest.raises(TypeError, match="OptionPPOConfig"):
        OptionGAILConfig(ppo=3)


def test_option_gail_quick_end_to_end_navigation_gt1():
    res = learn("navigation-gt1", budget="quick", seed=0, progress=False)
    m = res.metrics["train"]
    assert m.n == 50
    assert all(math.isfinite(v) for v in (m.vr, m.rew, m.tr))
    assert 0.0 <= m.vr <= 100.0 and m.tr >= 0.0
    assert len(res.history) == 30 and math.isfinite(res.history[-1]["disc_loss"])
    assert 0.0 <= res.history[-1]["d_expert"] <= 1.0
    demo_c = np.asarray(res.extra["demo_options"])
    assert demo_c.shape == (20, 25) and demo_c.min() >= 0 and demo_c.max() < 4
    assert "Option-GAIL" in res.constraint and "pR_dist" in res.constraint
    json.dumps(res.to_json())
    # the policy samples reproducibly; options start from the start symbol
    a, b = res.policy.sample(4, seed=3), res.policy.sample(4, seed=3)
    np.testing.assert_array_equal(a.states, b.states)
    assert a.options.shape == (4, 26) and (a.options[:, 0] == 4).all()
    assert a.states.shape == (4, 26, 10) and np.abs(a.actions).max() <= 0.15 + 1e-9
