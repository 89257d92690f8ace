"""Hand-written backward passes of the option baselines against autograd, in float64: the
Hier-AIRL posterior's GRU (``Posterior.nll_backprop``), option-PPO's minibatch on
``option_adam``'s buffer layout, and the Option-GAIL discriminator."""

import pytest
import torch

from ilcl_lite.baselines.hier_airl import HierAIRLConfig, Posterior
from ilcl_lite.baselines.option_gail import OptionDiscriminator, OptionGAILConfig, Transitions
from ilcl_lite.rl.option_ppo import (OptionPPOConfig, _plan, minibatch_backprop, minibatch_loss,
                                     option_adam)
from ilcl_lite.rl.options import OptionPolicy


def _transitions(N=6, T=9, f=3, K=3, seed=0):
    g = torch.Generator().manual_seed(seed)
    c = torch.randint(K, (N, T), generator=g)
    prev = torch.cat([torch.full((N, 1), K), c[:, :-1]], 1)
    x = torch.randn(N, T, f, generator=g, dtype=torch.float64)
    return Transitions(x, x[..., :2], x, x[..., :2], prev, c)


@pytest.mark.parametrize("train", [False, True])
def test_posterior_nll_backprop_is_autograd(train):
    """Gradients and loss of the GRU posterior (2 layers, dropout between them in training
    mode: the same mask, drawn from the same global generator, as ``nn.GRU``'s)."""
    torch.manual_seed(0)
    cfg = HierAIRLConfig(posterior_hidden=7, posterior_layers=2, posterior_dropout=0.3)
    q = Posterior(3, 3, cfg).double().train(train)
    tr = _transitions()
    torch.manual_seed(5)
    ref_loss = -q.log_probs(tr).mean()
    ref_loss.backward()
    ref = [p.grad.clone() for p in q.parameters()]
    state = torch.get_rng_state()
    for p in q.parameters():
        p.grad = None
    torch.manual_seed(5)
    loss = q.nll_backprop(tr)
    assert torch.equal(torch.get_rng_state(), state)          # the same draws consumed
    assert torch.allclose(loss, ref_loss.detach(), rtol=1e-12, atol=0)
    for p, g in zip(q.parameters(), ref):
        assert p.grad is not None and p.grad.shape == g.shape
        assert torch.allclose(p.grad, g, rtol=1e-9, atol=1e-13), (p.shape,
                                                                (p.grad - g).abs().max())
    assert all(float(g.abs().sum()) > 0 for g in ref)
    q.eval()
    assert torch.allclose(q.fast_log_probs(tr), q.log_probs(tr).detach(), rtol=1e-12,
                          atol=1e-14)


def test_option_ppo_backprop_on_the_stacked_layout_is_autograd():
    """``option_adam`` stacks each hidden layer of the three ensembles into one view of the
    flat buffer; the hand backward reads and writes them there (no fallback), autograd's
    gradients in float64."""
    torch.manual_seed(1)
    B, D, m, K = 40, 5, 2, 3
    net = OptionPolicy(D, m, K, hidden=(16, 8)).double()
    cfg = OptionPPOConfig(clip_coef=0.2, ent_coef_policy=0.01)
    opt = option_adam(net, cfg)
    plan = _plan(net, opt)
    assert all(v is not None for v in plan.w + plan.b + plan.gw + plan.gb)
    ob, yb = torch.randn(B, D, dtype=torch.float64), torch.randn(B, m, dtype=torch.float64)
    cp, cb = torch.randint(K + 1, (B,)), torch.randint(K, (B,))
    with torch.no_grad():
        lt, lp_lo, v_c = net.ppo_terms(ob, cp, cb, yb)
    pc = torch.softmax(torch.randn(B, K, dtype=torch.float64), -1)
    lp = torch.stack([lt.gather(1, cb[:, None])[:, 0], lp_lo], 1)
    v = torch.stack([(v_c * pc).sum(-1), v_c.gather(1, cb[:, None])[:, 0]], 1)
    mb = (ob, yb, pc, lp + 0.4 * torch.randn_like(lp), torch.randn_like(lp),
          v + 0.3 * torch.randn_like(v), torch.randn_like(v), cp, cb)
    opt.zero_grad()
    minibatch_loss(net, mb, cfg).backward()
    ref = {id(p): p.grad.clone() for p in net.parameters()}
    opt.zero_grad()
    minibatch_backprop(net, opt, mb, cfg)
    for p in net.parameters():
        assert torch.allclose(p.grad, ref[id(p)], rtol=1e-10, atol=1e-14), p.shape
    assert all(float(g.abs().sum()) > 0 for g in ref.values())
    # Adam over the stacked layout moves the parameters the stacked views show
    before = plan.w[0].clone()
    opt.step()
    assert torch.equal(plan.w[0][:K + 1], net.high.weights[0]) and not torch.equal(
        plan.w[0], before)


def test_option_gail_discriminator_backprop_is_autograd():
    torch.manual_seed(2)
    cfg = OptionGAILConfig(disc_hidden=(16, 12))
    disc = OptionDiscriminator(4, 2, 3, cfg).double()
    disc.opt = type(disc.opt)([(list(disc.net.parameters()), 1e-3)])
    disc._layer_cache = None
    B = 30
    inp = torch.randn(B, 6, dtype=torch.float64)
    head = torch.randint(12, (B,))
    target = (torch.rand(B) < 0.5).double()
    loss = torch.nn.functional.binary_cross_entropy_with_logits(
        disc.head_logits(inp, head), target)
    disc.net.zero_grad()
    loss.backward()
    ref = [p.grad.clone() for p in disc.net.parameters()]
    got = disc.backprop(inp, head, target)
    assert torch.allclose(got, loss.detach(), rtol=1e-12)
    for p, g in zip(disc.net.parameters(), ref):
        assert torch.allclose(p.grad, g, rtol=1e-10, atol=1e-14), p.shape


def test_hier_airl_discriminator_step_is_autograd():
    """BCE + gradient penalty (a double backward in autograd) by hand, in float64."""
    from ilcl_lite.baselines.hier_airl import HierAIRLDiscriminator

    torch.manual_seed(3)
    cfg = HierAIRLConfig(disc_hidden=(16, 12), posterior_hidden=4)
    disc = HierAIRLDiscriminator(4, 2, 3, cfg).double()
    disc.opt = type(disc.opt)([(list(disc.net.parameters()), 1e-3)])
    disc._layer_cache = None
    B = 30
    batch = (torch.randn(B, 6, dtype=torch.float64), torch.randint(12, (B,)),
             torch.randn(B, dtype=torch.float64), (torch.rand(B) < 0.5).double())
    bce, gp = disc._loss_terms(*batch)
    assert float(gp.detach()) > 0.1                       # the penalty matters here
    disc.net.zero_grad()
    (bce + gp).backward()
    ref = [p.grad.clone() for p in disc.net.parameters()]
    got = disc._step(batch)
    assert torch.allclose(got[0], bce.detach(), rtol=1e-12)
    assert torch.allclose(got[1], gp.detach(), rtol=1e-12)
    for p, g in zip(disc.net.parameters(), ref):
        assert torch.allclose(p.grad, g, rtol=1e-10, atol=1e-14), (p.shape,
                                                                 (p.grad - g).abs().max())
    assert all(float(g.abs().sum()) > 0 for g in ref)
