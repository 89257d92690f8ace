"""PPO / PPO-Lagrangian (ilcl_lite.rl.ppo): GAE by hand, goal reaching, a cost limit kept."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from ilcl_lite.rl.ppo import FlatAdam, PPOConfig, RunningNorm, compute_gae, train

ENV = "ilcl_lite/Navigation-GT1-v0"
LIMIT = 2.5
"""Episode limit of the toy cost: at most 2.5 full-speed steps of travel per episode."""


def speed_cost(s, a, s2):
    """Toy cost: distance travelled in a step over the largest step (0.15 sqrt 2), in [0, 1]."""
    return np.linalg.norm(s2[:, :2] - s[:, :2], axis=1) / (0.15 * np.sqrt(2.0))


def goal_reached(ro) -> np.ndarray:
    return np.hypot(*(ro.states[:, -1, :2] - ro.states[:, -1, 2:4]).T) < 0.1


def test_compute_gae_by_hand():
    g, lam = 0.9, 0.5
    r = torch.tensor([[1.0], [0.0], [2.0]])
    v = torch.tensor([[0.5], [1.0], [0.2]])
    nv = torch.tensor([3.0])
    # no terminal: bootstrap with nv at the end
    d2 = 2.0 + g * 3.0 - 0.2
    d1 = 0.0 + g * 0.2 - 1.0
    d0 = 1.0 + g * 1.0 - 0.5
    a2, a1 = d2, d1 + g * lam * d2
    a0 = d0 + g * lam * a1
    adv, ret = compute_gae(r, v, nv, torch.zeros(3, 1), g, lam)
    assert torch.allclose(adv[:, 0], torch.tensor([a0, a1, a2]))
    assert torch.allclose(ret, adv + v)
    # terminal after the last step: no bootstrap; after step 0: nothing flows back into step 0
    dones = torch.tensor([[1.0], [0.0], [1.0]])
    adv, _ = compute_gae(r, v, nv, dones, g, lam)
    e2 = 2.0 - 0.2
    e1 = d1 + g * lam * e2
    assert torch.allclose(adv[:, 0], torch.tensor([1.0 - 0.5, e1, e2]))
    with pytest.raises(ValueError, match="compute_gae"):
        compute_gae(r, v[:2], nv, torch.zeros(3, 1), g, lam)


def test_config_rejects_bad_values():
    with pytest.raises(ValueError, match="lagrangian"):
        PPOConfig(lagrangian="adam")
    with pytest.raises(ValueError, match="cost_limit"):
        PPOConfig(cost_limit=-1.0)
    with pytest.raises(ValueError, match="needs a cost_fn"):
        train(ENV, PPOConfig(lagrangian="pid", total_steps=10, progress=False))


def test_ppo_reaches_the_goal_and_ignores_the_cost():
    """Plain PPO reaches the goal on Navigation (no constraint) and exceeds the toy limit."""
    cfg = PPOConfig(total_steps=20_000, lr=1e-3, progress=False)
    policy = train(ENV, cfg, seed=0, cost_fn=speed_cost)
    ro = policy.sample(50, seed=123)
    assert ro.states.shape == (50, 26, 10) and ro.actions.shape == (50, 25, 2)
    assert np.abs(ro.actions).max() <= 0.15 + 1e-12
    assert goal_reached(ro).mean() >= 0.9
    assert ro.costs.sum(1).mean() > 1.5 * LIMIT            # unconstrained: travels far
    # reproducible sampling
    again = policy.sample(50, seed=123)
    np.testing.assert_array_equal(ro.states, again.states)


def test_ppo_lagrangian_keeps_the_cost_below_its_limit():
    """PID PPO-Lagrangian drives the toy episode cost below its limit (plain PPO: above)."""
    cfg = PPOConfig(total_steps=20_000, lr=1e-3, lagrangian="pid", cost_limit=LIMIT,
                    pid_kp=0.5, pid_ki=0.05, pid_kd=0.1, progress=False)
    policy = train(ENV, cfg, seed=0, cost_fn=speed_cost)
    ro = policy.sample(50, seed=123)
    assert ro.costs.sum(1).mean() <= LIMIT
    assert policy.history["lambda"][-1] > 0.0
    assert policy.history["cost"][0] > LIMIT               # it started above the limit


def test_running_norm_matches_numpy():
    rng = np.random.default_rng(0)
    parts = [rng.normal(3.0, 2.0, (n, 4)) for n in (5, 50, 1)]
    norm = RunningNorm(4)
    for p in parts:
        norm.update(p)
    x = np.concatenate(parts)
    np.testing.assert_allclose(norm.mean, x.mean(0), rtol=1e-4)
    np.testing.assert_allclose(norm.var, x.var(0), rtol=1e-4)
    np.testing.assert_allclose(norm(x[:2]), (x[:2] - x.mean(0)) / x.std(0), rtol=1e-3)


def test_hooks_reach_the_learner():
    """reward_fn replaces the learning reward, obs_fn widens the input, callback stops."""
    seen = []

    def obs_fn(history, t):
        return history[:, t, 4:5] * 0.0 + t          # one extra input: the step index

    def callback(stats):
        seen.append(stats)
        return len(seen) == 2

    cfg = PPOConfig(total_steps=4_000, num_envs=4, progress=False)
    policy = train(ENV, cfg, seed=0, reward_fn=lambda s, a, s2, r: np.zeros_like(r),
                   obs_fn=obs_fn, cost_fn=speed_cost, callback=callback)
    assert len(seen) == 2 and len(policy.history["return"]) == 2
    assert np.all(policy.history["train_return"] == 0.0) and policy.history["return"][0] > 0
    assert policy.actor.mean[0].in_features == 10 + 1 + 1       # s, obs_fn, t/T
    ro = seen[0]["trajectories"]
    assert ro.states.shape == (4, 26, 10) and ro.costs.shape == (4, 25)
    np.testing.assert_allclose(ro.costs.sum(1).mean(), seen[0]["cost"])
    # the rollout PPO trains on: unclipped samples whose clip is what the env received, and
    # their log-densities; the second iteration's rollout is not the first one's buffer
    rollout = seen[0]["rollout"]
    assert rollout["inputs"].shape == (25, 4, 12) and rollout["logp"].shape == (25, 4)
    y = rollout["actions"]                                       # (T, N, m)
    assert y.shape == (25, 4, 2) and (y.abs() > 1.0).any()      # log_std -0.5: some > 1
    np.testing.assert_allclose(policy.actor.to_env(y.reshape(-1, 2)).reshape(25, 4, 2),
                               ro.actions.transpose(1, 0, 2))
    assert torch.isfinite(rollout["logp"]).all()
    assert not torch.equal(seen[1]["rollout"]["actions"], y)
    assert policy.sample(3, seed=1).states.shape == (3, 26, 10)
    with pytest.raises(ValueError, match="transition hook"):
        train(ENV, PPOConfig(total_steps=100, num_envs=2, progress=False),
              cost_fn=lambda s, a, s2: np.zeros(3))


def _two_nets():
    torch.manual_seed(0)
    return (torch.nn.Sequential(torch.nn.Linear(3, 8), torch.nn.Tanh(), torch.nn.Linear(8, 2)),
            torch.nn.Linear(3, 1))


def test_flat_adam_is_torch_adam_on_one_buffer():
    """Two learning rates, weight decay, grad clipping and a parameter without a gradient: the
    same parameters as torch.optim.Adam(fused=True) after clip_grad_norm_."""
    x = torch.randn(16, 3)
    (a1, b1), (a2, b2) = _two_nets(), _two_nets()
    extra1, extra2 = torch.nn.Parameter(torch.ones(2)), torch.nn.Parameter(torch.ones(2))
    ref = torch.optim.Adam([{"params": list(a1.parameters()) + [extra1], "lr": 1e-2},
                            {"params": list(b1.parameters()), "lr": 3e-3}],
                           weight_decay=1e-3, eps=1e-5, fused=True)
    flat = FlatAdam([(list(a2.parameters()) + [extra2], 1e-2), (list(b2.parameters()), 3e-3)],
                    weight_decay=1e-3, eps=1e-5)
    for _ in range(25):
        for a, b, opt in ((a1, b1, ref), (a2, b2, flat)):
            loss = 5.0 * a(x).square().sum() + b(x).sum()
            opt.zero_grad()
            loss.backward()
            if opt is ref:
                torch.nn.utils.clip_grad_norm_(list(a1.parameters()) + list(b1.parameters()),
                                               0.5)
                opt.step()
            else:
                opt.step(max_grad_norm=0.5)
    p1 = list(a1.parameters()) + list(b1.parameters()) + [extra1]
    p2 = list(a2.parameters()) + list(b2.parameters()) + [extra2]
    for p, q in zip(p1, p2):
        assert torch.allclose(p, q, atol=1e-6)
    assert not torch.allclose(p1[0], _two_nets()[0][0].weight)        # it did train
    # a parameter without a gradient is left alone (no weight decay either), as in torch
    assert torch.equal(extra2.detach(), torch.ones(2)) and torch.equal(extra1, extra2)
    # the parameters are views of the flat buffer: an in-place update elsewhere reaches it
    with torch.no_grad():
        b2.bias.fill_(7.0)
    assert float(flat.flat[-1]) == 7.0
    with pytest.raises(ValueError, match="distinct"):
        FlatAdam([(list(b2.parameters()), 1e-3), (list(b2.parameters()), 1e-3)])


def test_flat_adam_anneals_like_setting_the_group_lr():
    x = torch.randn(8, 3)
    (a1, _), (a2, _) = _two_nets(), _two_nets()
    ref = torch.optim.Adam(a1.parameters(), lr=1e-2, eps=1e-5, fused=True)
    flat = FlatAdam([(list(a2.parameters()), 1e-2)], eps=1e-5)
    for it in range(10):
        ref.param_groups[0]["lr"] = 1e-2 * (1.0 - it / 10)
        flat.lr_scale = 1.0 - it / 10
        for net, opt in ((a1, ref), (a2, flat)):
            opt.zero_grad()
            net(x).square().sum().backward()
            opt.step()
    for p, q in zip(a1.parameters(), a2.parameters()):
        assert torch.allclose(p, q, atol=1e-7)


def test_flat_adam_gradients_written_into_its_buffer():
    """Gradients written into ``grad_views`` (a hand-written backward) and set as ``.grad``
    step the parameters bitwise as autograd's gathered ones, grad clipping included."""
    x = torch.randn(16, 3)
    (a1, b1), (a2, b2) = _two_nets(), _two_nets()
    gather = FlatAdam([(list(a1.parameters()), 1e-2), (list(b1.parameters()), 3e-3)],
                      weight_decay=1e-3, eps=1e-5)
    inplace = FlatAdam([(list(a2.parameters()), 1e-2), (list(b2.parameters()), 3e-3)],
                       weight_decay=1e-3, eps=1e-5)
    start = inplace.flat.clone()
    for _ in range(5):
        for a, b, opt in ((a1, b1, gather), (a2, b2, inplace)):
            opt.zero_grad()
            (5.0 * a(x).square().sum() + b(x).sum()).backward()
        for p, view in zip(inplace.params, inplace.grad_views):
            view.copy_(p.grad)
            p.grad = view
        gather.step(max_grad_norm=0.5)
        inplace.step(max_grad_norm=0.5)
    assert torch.equal(gather.flat, inplace.flat) and torch.equal(gather.v, inplace.v)
    assert not torch.allclose(inplace.flat, start)                    # it did train
