"""Option policy, Viterbi and forward-backward (ilcl_lite.rl.options)."""

import itertools
import math

import numpy as np
import pytest
import torch

from ilcl_lite.rl.options import (OptionPolicy, forward_backward, infer_options,
                                         viterbi)


@pytest.fixture(autouse=True)
def one_thread():
    """Small networks: one torch thread (2 threads on a loaded 2-core machine are ~10x slower)."""
    old = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(old)


def _random_lattice(N, T, K, seed=0):
    g = torch.Generator().manual_seed(seed)
    lt = torch.randn(N, T, K + 1, K, generator=g).log_softmax(-1)
    le = 2.0 * torch.randn(N, T, K, generator=g)
    return lt, le


def _path_log_prob(lt, le, path):
    K = le.shape[-1]
    prev, total = K, 0.0
    for t, c in enumerate(path):
        total += float(lt[t, prev, c] + le[t, c])
        prev = c
    return total


def test_viterbi_and_forward_backward_match_brute_force():
    N, T, K = 3, 5, 3
    lt, le = _random_lattice(N, T, K)
    paths, logp = viterbi(lt, le)
    log_marg, log_lik = forward_backward(lt, le)
    for n in range(N):
        scores = {p: _path_log_prob(lt[n], le[n], p) for p in itertools.product(range(K), repeat=T)}
        best = max(scores, key=scores.get)
        assert tuple(paths[n].tolist()) == best
        assert float(logp[n]) == pytest.approx(scores[best], abs=1e-4)
        all_scores = np.array(list(scores.values()))
        lik = np.logaddexp.reduce(all_scores)
        assert float(log_lik[n]) == pytest.approx(lik, abs=1e-4)
        # marginal of c_2 = 1 by enumeration
        m = np.logaddexp.reduce([s for p, s in scores.items() if p[2] == 1]) - lik
        assert float(log_marg[n, 2, 1]) == pytest.approx(m, abs=1e-4)
    assert torch.allclose(log_marg.exp().sum(-1), torch.ones(N, T), atol=1e-5)


def _two_option_policy():
    """K = 2, obs = (x, 1): option 0 pushes +0.5, option 1 pushes -0.5; sticky switching."""
    torch.manual_seed(0)
    pol = OptionPolicy(obs_dim=2, act_dim=1, n_options=2)
    with torch.no_grad():
        for p in pol.parameters():
            p.zero_()
        pol.low.biases[-1][0] = 0.5
        pol.low.biases[-1][1] = -0.5
        pol.log_std.fill_(math.log(0.2))
        # pi_H(c | s, c') = 0.9 for c = c', start symbol uniform
        stay = torch.tensor([[math.log(9.0), 0.0], [0.0, math.log(9.0)], [0.0, 0.0]])
        pol.high.biases[-1].copy_(stay[:, None, :])
    return pol


def test_viterbi_recovers_planted_two_option_sequence():
    pol = _two_option_policy()
    rng = np.random.default_rng(1)
    T = 30
    planted = np.array([0] * 8 + [1] * 12 + [0] * 10)
    acts = np.where(planted == 0, 0.5, -0.5) + 0.15 * rng.standard_normal(T)
    obs = np.stack([np.linspace(0, 1, T), np.ones(T)], axis=1)[None].astype(np.float32)
    c = infer_options(pol, obs, acts[None, :, None])
    assert c.shape == (1, T + 1)
    assert int(c[0, 0]) == 2                                   # start symbol
    np.testing.assert_array_equal(c[0, 1:].numpy(), planted)
    c_post = infer_options(pol, obs, acts[None, :, None], method="posterior")
    np.testing.assert_array_equal(c_post[0, 1:].numpy(), planted)


def test_viterbi_smooths_where_per_step_argmax_flips():
    # one ambiguous action inside a long option-0 segment: sticky switching keeps option 0
    pol = _two_option_policy()
    acts = np.full(20, 0.5)
    acts[10] = -0.05
    obs = np.ones((1, 20, 2), np.float32)
    lt, le = pol.demo_log_probs(torch.as_tensor(obs), torch.as_tensor(acts[None, :, None],
                                                                       dtype=torch.float32))
    assert int(le[0, 10].argmax()) == 1                        # locally option 1 is likelier
    assert viterbi(lt, le)[0][0].tolist() == [0] * 20


def test_option_policy_shapes_and_probabilities():
    torch.manual_seed(0)
    pol = OptionPolicy(obs_dim=5, act_dim=3, n_options=4)
    obs = torch.randn(7, 5)
    lt = pol.log_trans(obs)
    assert lt.shape == (7, 5, 4)
    assert torch.allclose(lt.exp().sum(-1), torch.ones(7, 5), atol=1e-6)
    prev = torch.tensor([4, 0, 1, 2, 3, 4, 0])
    c, a = pol.act(obs, prev, generator=torch.Generator().manual_seed(0))
    assert c.shape == (7,) and a.shape == (7, 3) and int(c.max()) < 4
    # the Gaussian log-density agrees with torch.distributions
    dist = torch.distributions.Normal(pol.means(obs)[torch.arange(7), c], pol.log_stds()[c].exp())
    assert torch.allclose(pol.log_prob_action(obs, c, a), dist.log_prob(a).sum(-1), atol=1e-5)
    assert torch.allclose(pol.action_entropy(c), dist.entropy().sum(-1), atol=1e-5)
    assert pol.values(obs).shape == (7, 4)
    # deterministic acting: argmax option, mean action
    c_det, a_det = pol.act(obs, prev, deterministic=True)
    assert torch.equal(c_det, lt[torch.arange(7), prev].argmax(-1))
    assert torch.allclose(a_det, pol.means(obs)[torch.arange(7), c_det])
    # categorical sampling follows pi_H
    o1 = obs[:1].expand(4000, -1)
    c_many, _ = pol.act(o1, torch.full((4000,), 4), generator=torch.Generator().manual_seed(1))
    freq = torch.bincount(c_many, minlength=4).float() / 4000
    assert torch.allclose(freq, lt[0, 4].exp(), atol=0.03)


def test_ppo_terms_is_the_three_ensembles_in_one_pass():
    """option-PPO's fused pass equals log_trans / log_prob_action / values, gradients too."""
    torch.manual_seed(0)
    pol = OptionPolicy(obs_dim=5, act_dim=3, n_options=4, hidden=(16, 8))
    with torch.no_grad():
        for p in pol.parameters():                             # non-trivial biases, log_std
            p.add_(0.3 * torch.randn_like(p))
    obs, y = torch.randn(9, 5), torch.randn(9, 3)
    prev, c = torch.tensor([4, 0, 1, 2, 3, 4, 0, 1, 2]), torch.tensor([0, 1, 2, 3, 0, 1, 2, 3, 0])
    lt, lp, v = pol.ppo_terms(obs, prev, c, y)
    ref = (pol.log_trans(obs)[torch.arange(9), prev], pol.log_prob_action(obs, c, y),
           pol.values(obs))
    for got, want in zip((lt, lp, v), ref):
        assert got.shape == want.shape and torch.allclose(got, want, atol=1e-5)
    grads = []
    for terms in ((lt, lp, v), ref):
        loss = sum((w * t).sum() for w, t in zip((0.3, -1.0, 0.7), terms))
        grads.append(torch.autograd.grad(loss, list(pol.parameters())))
    for g_fused, g_ref in zip(*grads):
        assert torch.allclose(g_fused, g_ref, atol=1e-5)
    assert any(g.abs().sum() > 0 for g in grads[0])


def test_bad_inputs_raise():
    pol = OptionPolicy(obs_dim=3, act_dim=2, n_options=2)
    with pytest.raises(ValueError, match="obs must have shape"):
        pol.log_trans(torch.zeros(4, 5))
    with pytest.raises(ValueError, match="method"):
        infer_options(pol, np.zeros((1, 4, 3)), np.zeros((1, 4, 2)), method="soft")
    with pytest.raises(ValueError, match="share N and T"):
        infer_options(pol, np.zeros((1, 4, 3)), np.zeros((1, 5, 2)))
    with pytest.raises(ValueError, match="log_trans must have shape"):
        viterbi(torch.zeros(1, 4, 2, 2), torch.zeros(1, 4, 2))


@pytest.mark.parametrize("ent_coef_policy", [0.0, 0.05])
def test_option_ppo_backprop_by_hand_is_autograd(ent_coef_policy):
    """option-PPO's hand-written minibatch backward: autograd's gradients of the loss, with
    ratios and values on both sides of their clips, a clamped log-std and clamped means."""
    from ilcl_lite.rl.option_ppo import (OptionPPOConfig, minibatch_backprop, minibatch_loss)
    from ilcl_lite.rl.ppo import FlatAdam

    torch.manual_seed(0)
    B, D, m, K = 48, 5, 2, 3
    net = OptionPolicy(D, m, K, hidden=(16, 8))
    with torch.no_grad():
        net.log_std[0, 0] = 0.5                        # above the clamp: no gradient
        net.log_std[1] = torch.tensor([-0.3, -1.0])
        net.low.biases[-1][2, 0, 0] = 12.0             # option 2's first mean clamped at 10
    opt = FlatAdam([(list(net.high.parameters()), 1e-3),
                    (list(net.low.parameters()) + [net.log_std], 1e-3),
                    (list(net.critic.parameters()), 1e-3)])
    cfg = OptionPPOConfig(ent_coef_policy=ent_coef_policy, clip_coef=0.2)
    ob, yb = torch.randn(B, D), torch.randn(B, m) * 2
    cp, cb = torch.randint(K + 1, (B,)), torch.randint(K, (B,))
    with torch.no_grad():
        lt, lp_lo, v_c = net.ppo_terms(ob, cp, cb, yb)
    pc = torch.softmax(torch.randn(B, K), -1)
    lp = torch.stack([lt.gather(1, cb[:, None])[:, 0], lp_lo], 1)
    old_lp = lp + 0.4 * torch.randn(B, 2)              # ratios inside and outside [0.8, 1.2]
    ab, rb = torch.randn(B, 2), torch.randn(B, 2)
    v = torch.stack([(v_c * pc).sum(-1), v_c.gather(1, cb[:, None])[:, 0]], 1)
    old_v = v + 0.3 * torch.randn(B, 2)                # values inside and outside the clip
    mb = (ob, yb, pc, old_lp, ab, old_v, rb, cp, cb)
    ratio = (lp - old_lp).exp()
    assert bool(((ratio < 0.8) | (ratio > 1.2)).any()) and bool(((ratio > 0.8) &
                                                                 (ratio < 1.2)).any())
    opt.zero_grad()
    minibatch_loss(net, mb, cfg).backward()
    ref = [p.grad.clone() for p in opt.params]
    opt.zero_grad()
    minibatch_backprop(net, opt, mb, cfg)
    for p, g in zip(opt.params, ref):
        assert p.grad is not None and p.grad.shape == g.shape
        assert torch.allclose(p.grad, g, rtol=1e-5, atol=1e-7), (p.shape, (p.grad - g).abs().max())
    # the clamps: no gradient beyond them, some elsewhere
    assert float(net.log_std.grad[0, 0]) == 0.0 and float(net.log_std.grad[1].abs().min()) > 0
    assert float(net.low.biases[-1].grad[2, 0, 0]) == 0.0
    assert float(net.low.biases[-1].grad[2, 0, 1]) != 0.0
    assert all(float(g.abs().sum()) > 0 for g in ref)
