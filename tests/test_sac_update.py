"""The hand-written SAC-Lag gradients (ilcl_lite.rl.sac_update) against torch autograd, float64.

Every gradient of the update -- the stacked MLP backward, the critics' TD losses, the Lagrangian
actor loss of Eq. (12) and the entropy temperature's loss -- is compared with autograd of the
same loss written plainly, and three full ``SACLag.update`` steps of a two-member ensemble with
an autograd update (``torch.optim.Adam``, ``_foreach_lerp_`` targets).
"""

import math

import pytest
import torch

from ilcl_lite.rl.sac_lagrangian import CRLConfig, SACLag
from ilcl_lite.rl.sac_update import (LOG_STD_MAX, LOG_STD_MIN, actor_grads, critic_grads, mlp,
                                     mlp_backward)

F64 = torch.float64
TOL = dict(rtol=1e-10, atol=1e-12)


def _params(G, sizes, gen):
    out = []
    for i, o in zip(sizes, sizes[1:]):
        out += [torch.randn(G, i, o, generator=gen, dtype=F64) / math.sqrt(i),
                torch.randn(G, 1, o, generator=gen, dtype=F64) * 0.1]
    return out


def _plain_mlp(x, params):
    """The reference forward: autograd through plain matmuls, (G, B, out)."""
    w1, b1, w2, b2, w3, b3 = params
    h = torch.relu(x @ w1 + b1)
    h = torch.relu(h @ w2 + b2)
    return h @ w3 + b3


def _leaves(ts):
    return [t.detach().clone().requires_grad_(True) for t in ts]


@pytest.mark.parametrize("n_out", [1, 4])
def test_mlp_backward_matches_autograd(n_out):
    gen = torch.Generator().manual_seed(0)
    G, B, D = 3, 7, 5
    params = _params(G, [D, 6, 6, n_out], gen)
    x = torch.randn(G, B, D, generator=gen, dtype=F64)
    g = torch.randn(G, n_out, B, generator=gen, dtype=F64)        # gradient of the output^T
    ws = {}
    h1, h2, out = mlp(x, *params, ws=ws)
    grads = [torch.empty_like(p) for p in params]
    gx = mlp_backward(x, h1, h2, g, params[0], params[2], params[4], out=grads,
                      input_cols=slice(2, 5), ws=ws)
    leaves, xl = _leaves(params), x.clone().requires_grad_(True)
    ref = _plain_mlp(xl, leaves)
    torch.testing.assert_close(out, ref.transpose(1, 2), **TOL)
    ref_grads = torch.autograd.grad((ref * g.transpose(1, 2)).sum(), leaves + [xl])
    for a, b in zip(grads, ref_grads[:6]):
        torch.testing.assert_close(a, b, **TOL)
    torch.testing.assert_close(gx, ref_grads[6][..., 2:].transpose(1, 2), **TOL)


def _critics_q(x, params, n):
    """Q (E, n, B) of the E * n stacked critics at x (E, B, in), autograd."""
    E, B, d = x.shape
    xs = x.unsqueeze(1).expand(E, n, B, d).reshape(E * n, B, d)
    return _plain_mlp(xs, params).view(E, n, B)


def test_critic_grads_match_autograd():
    gen = torch.Generator().manual_seed(1)
    E, n, B, D, m = 2, 3, 9, 5, 2
    params = _params(E * n, [D + m, 8, 8, 1], gen)
    obs = torch.randn(E, B, D, generator=gen, dtype=F64)
    act = torch.rand(E, B, m, generator=gen, dtype=F64) * 2 - 1
    targets = torch.randn(E, n, B, generator=gen, dtype=F64)
    grads = [torch.empty_like(p) for p in params]
    loss = critic_grads(obs, act, targets, params, grads, ws={})
    leaves = _leaves(params)
    ref = (_critics_q(torch.cat([obs, act], -1), leaves, n) - targets).square().mean(-1).sum()
    torch.testing.assert_close(loss, ref.detach(), **TOL)
    for a, b in zip(grads, torch.autograd.grad(ref, leaves)):
        torch.testing.assert_close(a, b, **TOL)


@pytest.mark.parametrize("n", [3, 4, 2])     # SAC-Lag (one or twin cost heads), plain SAC
def test_actor_and_temperature_grads_match_autograd(n):
    gen = torch.Generator().manual_seed(2)
    E, B, D, m, H = 2, 11, 6, 2, 8
    actor = _params(E, [D, H, H, 2 * m], gen)
    critics = _params(E * n, [D + m, H, H, 1], gen)
    obs = torch.randn(E, B, D, generator=gen, dtype=F64)
    ent = torch.tensor([[0.3], [0.05]], dtype=F64)
    lam = torch.tensor([[0.7], [2.5]], dtype=F64)
    log_ent = torch.log(ent[:, 0]).requires_grad_(True)
    target_entropy = -float(m)
    grads, g_ent = [torch.empty_like(p) for p in actor], torch.empty(E, dtype=F64)
    torch.manual_seed(7)
    loss = actor_grads(obs, actor, critics, ent, lam, target_entropy, grads, g_ent, ws={})
    # the reference: SAC's tanh-Gaussian written plainly, the same noise
    leaves = _leaves(actor)
    mean, u = _plain_mlp(obs, leaves).chunk(2, -1)
    log_std = LOG_STD_MIN + 0.5 * (LOG_STD_MAX - LOG_STD_MIN) * (torch.tanh(u) + 1)
    torch.manual_seed(7)
    noise = torch.randn(mean.shape, dtype=F64)
    x = mean + log_std.exp() * noise
    y = torch.tanh(x)
    logp = (torch.distributions.Normal(mean, log_std.exp()).log_prob(x)
            - torch.log(1 - y.square())).sum(-1)
    q = _critics_q(torch.cat([obs, y], -1), critics, n)              # critics held fixed
    ref = ent * logp - torch.minimum(q[:, 0], q[:, 1])
    if n == 3:
        ref = ref + lam * q[:, 2]
    if n == 4:                                                       # pessimistic cost twins
        ref = ref + lam * torch.maximum(q[:, 2], q[:, 3])
    ref = ref.mean(-1).sum()
    ent_loss = -(log_ent * (logp.detach().mean(-1) + target_entropy)).sum()
    torch.testing.assert_close(loss, ref.detach(), rtol=1e-10, atol=1e-10)
    for a, b in zip(grads, torch.autograd.grad(ref, leaves)):
        torch.testing.assert_close(a, b, **TOL)
    torch.testing.assert_close(g_ent, torch.autograd.grad(ent_loss, log_ent)[0], **TOL)
    assert not torch.allclose(grads[0][0], torch.zeros_like(grads[0][0]))


def test_clipped_cost_value_grads_match_autograd():
    """With ``qc_bounds`` the actor's loss holds lam * clamp(Q_C): samples whose Q_C is outside
    the range give the actor no cost gradient (autograd's clamp)."""
    gen = torch.Generator().manual_seed(5)
    E, B, D, m, H, n = 2, 40, 6, 2, 8, 3
    actor = _params(E, [D, H, H, 2 * m], gen)
    critics = _params(E * n, [D + m, H, H, 1], gen)
    obs = torch.randn(E, B, D, generator=gen, dtype=F64)
    ent, lam = torch.tensor([[0.3], [0.05]], dtype=F64), torch.tensor([[0.7], [2.5]], dtype=F64)
    grads, g_ent = [torch.empty_like(p) for p in actor], torch.empty(E, dtype=F64)
    torch.manual_seed(7)
    leaves = _leaves(actor)
    mean, u = _plain_mlp(obs, leaves).chunk(2, -1)
    log_std = LOG_STD_MIN + 0.5 * (LOG_STD_MAX - LOG_STD_MIN) * (torch.tanh(u) + 1)
    noise = torch.randn(mean.shape, dtype=F64)
    y = torch.tanh(mean + log_std.exp() * noise)
    q = _critics_q(torch.cat([obs, y], -1), critics, n)
    lo, hi = (float(q[:, 2].detach().quantile(p)) for p in (0.3, 0.8))   # clip half of them
    torch.manual_seed(7)
    loss = actor_grads(obs, actor, critics, ent, lam, -2.0, grads, g_ent, ws={},
                       qc_bounds=(lo, hi))
    x = mean + log_std.exp() * noise
    logp = (torch.distributions.Normal(mean, log_std.exp()).log_prob(x)
            - torch.log(1 - y.square())).sum(-1)
    ref = (ent * logp - torch.minimum(q[:, 0], q[:, 1]) + lam * q[:, 2].clamp(lo, hi))
    ref = ref.mean(-1).sum()
    torch.testing.assert_close(loss, ref.detach(), rtol=1e-10, atol=1e-10)
    for a, b in zip(grads, torch.autograd.grad(ref, leaves)):
        torch.testing.assert_close(a, b, **TOL)
    unclipped = [torch.empty_like(p) for p in actor]
    torch.manual_seed(7)
    actor_grads(obs, actor, critics, ent, lam, -2.0, unclipped, g_ent, ws={})
    assert not torch.allclose(grads[0], unclipped[0])             # the clip changes the step


def test_min_ties_share_the_gradient_as_autograd():
    """Identical twin heads tie everywhere: autograd halves min's gradient, so must we."""
    gen = torch.Generator().manual_seed(3)
    E, B, D, m, H = 1, 5, 4, 2, 6
    actor = _params(E, [D, H, H, 2 * m], gen)
    head = _params(1, [D + m, H, H, 1], gen)
    critics = [torch.cat([p, p, 2 * p]) for p in head]               # Q1 == Q2
    obs = torch.randn(E, B, D, generator=gen, dtype=F64)
    ent, lam = torch.tensor([[0.2]], dtype=F64), torch.tensor([[0.0]], dtype=F64)
    grads, g_ent = [torch.empty_like(p) for p in actor], torch.empty(E, dtype=F64)
    torch.manual_seed(0)
    actor_grads(obs, actor, critics, ent, lam, -2.0, grads, g_ent)
    leaves = _leaves(actor)
    torch.manual_seed(0)
    mean, u = _plain_mlp(obs, leaves).chunk(2, -1)
    log_std = LOG_STD_MIN + 0.5 * (LOG_STD_MAX - LOG_STD_MIN) * (torch.tanh(u) + 1)
    noise = torch.randn(mean.shape, dtype=F64)
    x = mean + log_std.exp() * noise
    y = torch.tanh(x)
    logp = (torch.distributions.Normal(mean, log_std.exp()).log_prob(x)
            - torch.log(1 - y.square())).sum(-1)
    q = _critics_q(torch.cat([obs, y], -1), critics, 3)
    ref = (ent * logp - torch.minimum(q[:, 0], q[:, 1])).mean(-1).sum()
    for a, b in zip(grads, torch.autograd.grad(ref, leaves)):
        torch.testing.assert_close(a, b, **TOL)


@pytest.mark.parametrize("bounds, twins", [(True, False), (False, False), (True, True)])
def test_update_step_matches_an_autograd_update(bounds, twins):
    """Three ``SACLag.update`` steps of two members equal three autograd SAC-Lag steps (with
    ``cost_bounds``: Q_C clipped to [0, 1 / (1 - cost_gamma)] in the target and the actor)."""
    old = torch.get_default_dtype()
    torch.set_default_dtype(F64)
    try:
        cfg = CRLConfig(hidden=8, batch_size=16, progress=False, cost_bounds=bounds,
                        cost_critics=2 if twins else 1)
        n = 4 if twins else 3
        hi = 1.0 / (1.0 - cfg.cost_gamma)

        def clip(qc):
            return qc.clamp(0.0, hi) if bounds else qc
        E, D, m, B = 2, 6, 2, cfg.batch_size
        agent = SACLag(cfg, D, m, seeds=[0, 1])
        lam = torch.tensor([[0.4], [1.5]])
        agent.lam = lam
        actor = _leaves(agent.actor.params())
        critics = _leaves(agent.critic_params)
        target = [p.detach().clone() for p in agent.target_params]
        log_ent = torch.full((E,), math.log(cfg.ent_init), requires_grad=True)
        a_opt = torch.optim.Adam(actor, lr=cfg.actor_lr)
        c_opt = torch.optim.Adam(critics, lr=cfg.critic_lr)
        e_opt = torch.optim.Adam([log_ent], lr=cfg.ent_lr)

        def sample(o):
            mean, u = _plain_mlp(o, actor).chunk(2, -1)
            log_std = LOG_STD_MIN + 0.5 * (LOG_STD_MAX - LOG_STD_MIN) * (torch.tanh(u) + 1)
            noise = torch.randn(mean.shape)
            x = mean + log_std.exp() * noise
            y = torch.tanh(x)
            return y, (torch.distributions.Normal(mean, log_std.exp()).log_prob(x)
                       - torch.log(1 - y.square())).sum(-1)

        def ref_update(obs, act, rew, cost, nobs, done):
            ent = log_ent.detach().exp()[:, None]
            with torch.no_grad():
                na, nlogp = sample(nobs)
                qt = _critics_q(torch.cat([nobs, na], -1), target, n)
                y = rew + cfg.gamma * (1 - done) * (torch.minimum(qt[:, 0], qt[:, 1])
                                                    - ent * nlogp)
                qc = torch.maximum(qt[:, 2], qt[:, 3]) if twins else qt[:, 2]
                yc = cost + cfg.cost_gamma * (1 - done) * clip(qc)
            q = _critics_q(torch.cat([obs, act], -1), critics, n)
            q_loss = (q - torch.stack([y, y] + [yc] * (n - 2), 1)).square().mean(-1).sum()
            c_opt.zero_grad()
            q_loss.backward()
            c_opt.step()
            a, logp = sample(obs)
            qa = _critics_q(torch.cat([obs, a], -1), [p.detach() for p in critics], n)
            qc = torch.maximum(qa[:, 2], qa[:, 3]) if twins else qa[:, 2]
            a_loss = (ent * logp - torch.minimum(qa[:, 0], qa[:, 1]) + lam * clip(qc)) \
                .mean(-1).sum()
            e_loss = -(log_ent * (logp.detach().mean(-1) - m)).sum()
            a_opt.zero_grad()
            e_opt.zero_grad()
            (a_loss + e_loss).backward()
            a_opt.step()
            e_opt.step()
            with torch.no_grad():
                torch._foreach_lerp_(target, [p.detach() for p in critics], cfg.tau)
            return q_loss.item() / E, a_loss.item() / E

        gen = torch.Generator().manual_seed(4)
        for i in range(3):
            batch = [torch.randn(E, B, D, generator=gen), torch.rand(E, B, m, generator=gen) * 2
                     - 1, torch.randn(E, B, generator=gen), torch.rand(E, B, generator=gen),
                     torch.randn(E, B, D, generator=gen),
                     (torch.rand(E, B, generator=gen) < 0.2).to(F64)]
            torch.manual_seed(10 + i)
            stats = agent.update(batch)
            torch.manual_seed(10 + i)
            q_loss, a_loss = ref_update(*batch)
            assert stats["q_loss"] == pytest.approx(q_loss, rel=1e-10)
            assert stats["actor_loss"] == pytest.approx(a_loss, rel=1e-10)
        close = dict(rtol=1e-9, atol=1e-11)
        for a, b in zip(agent.actor.params(), actor):
            torch.testing.assert_close(a, b.detach(), **close)
        for a, b in zip(agent.critic_params + agent.target_params, critics + target):
            torch.testing.assert_close(a, b.detach(), **close)
        torch.testing.assert_close(agent.log_ent.detach(), log_ent.detach(), **close)
        assert stats["ent"] == pytest.approx(float(log_ent.detach().exp().mean()), rel=1e-10)
        assert not torch.allclose(agent.critic_params[2], agent.target_params[2])
    finally:
        torch.set_default_dtype(old)
