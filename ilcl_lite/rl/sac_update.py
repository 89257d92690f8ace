"""The SAC-Lag update of ``SACLag`` written out: forward passes and closed-form backward passes.

On the tiny networks of Logic-CRL (two hidden layers of 64, batches of 256) a CPU update is
per-operation overhead: autograd's graph, its ReLU/expand/baddbmm backward nodes and the
optimisers' per-tensor loops cost more than the matrix products.  Here the losses of one update
(the twin reward critics' and the cost critic's TD losses, the Lagrangian actor loss of
Eq. (12), the entropy temperature's loss) are differentiated by hand with autograd's
conventions at the kinks (ReLU's ``threshold_backward`` mask, ties of ``min`` halved), and the
gradients are written straight into the flat gradient buffers of ``FlatAdam``
(``ppo.FlatAdam``).  Intermediate tensors live in a workspace dict reused across updates.

Layout: an MLP of G stacked members is ``(w1, b1, w2, b2, w3, b3)`` with weights (G, in, out) and
biases (G, 1, out); inputs (G, B, in).  The critics of E members with n heads are G = E * n
stacked MLPs (head h of member e is row ``e * n + h``).  ``tests/test_sac_update.py`` checks
every gradient against autograd in float64.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F

__all__ = ["LOG_STD_MIN", "LOG_STD_MAX", "mlp", "mlp_backward", "heads_input", "squash",
           "tanh_sample", "critic_grads", "actor_grads"]

LOG_STD_MIN, LOG_STD_MAX = -5.0, 2.0
_HALF_RANGE = 0.5 * (LOG_STD_MAX - LOG_STD_MIN)
_LOG_2PI_HALF = 0.5 * math.log(2 * math.pi)
_LOG2 = math.log(2.0)


def _buf(ws: dict | None, key: str, shape, like: torch.Tensor) -> torch.Tensor:
    """The workspace tensor ``key`` of ``shape`` and the dtype of ``like`` (allocated on first
    use; a fresh tensor if ``ws`` is None).  Reusing buffers matters: a fresh megabyte-sized
    tensor per op costs its page faults, a third of an update at E = 10."""
    if ws is None:
        return torch.empty(shape, dtype=like.dtype)
    t = ws.get(key)
    if t is None or t.shape != shape or t.dtype != like.dtype:
        t = ws[key] = torch.empty(shape, dtype=like.dtype)
    return t


def mlp(x, w1, b1, w2, b2, w3, b3, ws: dict | None = None, key: str = ""):
    """Hidden activations h1, h2 (G, B, H) and the output, transposed, (G, out, B) of G stacked
    MLPs at x (G, B, in) (written into workspace ``ws`` under ``key``; None: fresh tensors).

    The output layer is computed as ``w3^T h2^T``: with one or a few outputs this product is
    several times faster than ``h2 w3`` (the batched kernels are poor at skinny outputs), and a
    critic's values (G, 1, B) are then already laid out as (E, n, B)."""
    b3t, w3t = b3.transpose(1, 2), w3.transpose(1, 2)
    if ws is None:                                      # (differentiable by autograd)
        h1 = torch.baddbmm(b1, x, w1).relu_()
        h2 = torch.baddbmm(b2, h1, w2).relu_()
        return h1, h2, torch.baddbmm(b3t, w3t, h2.transpose(1, 2))
    G, B = x.shape[:2]
    h1 = torch.baddbmm(b1, x, w1, out=_buf(ws, key + "h1", (G, B, w1.shape[2]), x)).relu_()
    h2 = torch.baddbmm(b2, h1, w2, out=_buf(ws, key + "h2", (G, B, w2.shape[2]), x)).relu_()
    return h1, h2, torch.baddbmm(b3t, w3t, h2.transpose(1, 2),
                                 out=_buf(ws, key + "o", (G, w3.shape[2], B), x))


def mlp_backward(x, h1, h2, g, w1, w2, w3, out=None, input_cols: slice | None = None,
                 ws: dict | None = None, key: str = ""):
    """Backward of :func:`mlp` for the gradient g (G, out, B) of its (transposed) output.

    ``out``: six tensors shaped as ``(w1, b1, w2, b2, w3, b3)`` receiving the parameter
    gradients (None: not computed); ``input_cols``: the columns of x whose gradient is returned,
    transposed (G, c, B) (None: no input gradient)."""
    tb = torch.ops.aten.threshold_backward.grad_input
    G, n_out = g.shape[:2]
    if out is not None:
        if n_out == 1:                                 # (G, H, 1) is (G, 1, H) in memory
            torch.bmm(g, h2, out=out[4].view(G, 1, -1))
        else:                                          # (a strided out= is 6x slower)
            gw = torch.bmm(g, h2, out=_buf(ws, key + "g3", (G, n_out, h2.shape[2]), g))
            out[4].copy_(gw.transpose(1, 2))
        torch.sum(g, 2, keepdim=True, out=out[5].view(G, n_out, 1))
    g2 = _buf(ws, key + "g2", h2.shape, g)
    if n_out == 1:                                     # an outer product: elementwise
        torch.mul(g.transpose(1, 2), w3.transpose(1, 2), out=g2)
    else:
        torch.bmm(g.transpose(1, 2), w3.transpose(1, 2), out=g2)
    tb(g2, h2, 0, grad_input=g2)
    if out is not None:
        torch.bmm(h1.transpose(1, 2), g2, out=out[2])
        torch.sum(g2, 1, keepdim=True, out=out[3])
    g1 = torch.bmm(g2, w2.transpose(1, 2), out=_buf(ws, key + "g1", h1.shape, g))
    tb(g1, h1, 0, grad_input=g1)
    if out is not None:
        torch.bmm(x.transpose(1, 2), g1, out=out[0])
        torch.sum(g1, 1, keepdim=True, out=out[1])
    if input_cols is None:
        return None
    return torch.bmm(w1[:, input_cols], g1.transpose(1, 2))


def heads_input(ws: dict | None, n: int, *parts) -> torch.Tensor:
    """The critics' input (E * n, B, in): ``[part_0, part_1, ..]`` (each (E, B, .)) repeated
    for the n heads of every member, written into the workspace."""
    E, B = parts[0].shape[:2]
    width = sum(p.shape[2] for p in parts)
    xs = _buf(ws, "xs", (E * n, B, width), parts[0])
    view, start = xs.view(E, n, B, width), 0
    for p in parts:
        view[..., start:start + p.shape[2]] = p.unsqueeze(1)
        start += p.shape[2]
    return xs


def squash(out):
    """Mean (..., m), pre-squash log-std head u (..., m), its tanh and the bounded log std of
    the Gaussian from a head's output (..., 2m)."""
    mean, u = out.chunk(2, dim=-1)
    tu = torch.tanh(u)
    return mean, tu, tu.mul(_HALF_RANGE).add_(LOG_STD_MIN + _HALF_RANGE)


def tanh_sample(mean, log_std):
    """Reparameterised normalised action y = tanh(x) (..., m), its log-density (...), and the
    noise and std (..., m) of x = mean + std * noise (the backward pass needs them)."""
    noise = torch.randn(mean.shape, dtype=mean.dtype)  # (E, B, m) memory order, any layout
    std = log_std.exp()
    x = torch.addcmul(mean, std, noise)
    # log N(x) - log |dy/dx|, with log(1 - tanh^2 x) = 2 (log 2 - x - softplus(-2x)).  The
    # density is that of the normalised action y in [-1, 1]^m (as SB3): the entropy target
    # -m is then reachable whatever the action bounds (with the env's bounds, e.g. +-0.15,
    # the largest entropy would be below -m and the temperature would grow without end).
    # Summed over the m dims: 2 sum(x + softplus(-2x) - log_std / 2 - noise^2 / 4) - m c.
    half = torch.add(x, F.softplus(x * -2.0)).sub_(log_std, alpha=0.5)
    half = half.addcmul_(noise, noise, value=-0.25)
    logp = half.sum(-1).mul_(2.0).sub_(mean.shape[-1] * (_LOG_2PI_HALF + 2.0 * _LOG2))
    return torch.tanh(x), logp, noise, std


def critic_grads(obs, act, targets, params, out, ws: dict | None = None):
    """Gradients of the critics' summed TD losses ``sum_{e,h} mean_B (Q_eh(x_e) - y_eh)^2``.

    obs (E, B, D), act (E, B, m): the critics' inputs; targets (E, n, B); params the critics'
    ``(w1, .., b3)`` with G = E * n rows; the gradients go into ``out`` (six tensors shaped as
    params); ``ws`` a workspace dict.  Returns the loss (a 0-dim tensor)."""
    E, n, B = targets.shape
    xs = heads_input(ws, n, obs, act)
    h1, h2, q = mlp(xs, *params, ws=ws, key="c")
    resid = q.view(E, n, B) - targets
    g = resid.mul(2.0 / B).view(E * n, 1, B)
    mlp_backward(xs, h1, h2, g, params[0], params[2], params[4], out=out, ws=ws, key="c")
    flat = resid.view(-1)
    return torch.dot(flat, flat) / B


def actor_grads(obs, actor, critics, ent, lam, target_entropy: float, out, ent_out,
                ws: dict | None = None, qc_bounds: tuple[float, float] | None = None):
    """Gradients of the actor loss of Eq. (12) and of the entropy temperature's loss.

    Actor loss ``sum_e mean_B (ent_e log pi - min(Q1, Q2) + lam_e Q_C)`` (n = 4 heads: ``Q_C =
    max(C1, C2)``; ``qc_bounds``: ``Q_C`` clamped to them) at actions sampled at
    obs (E, B, D) (critic weights held fixed; ``lam`` is None or zero-width for plain SAC);
    temperature loss ``-sum_e log_ent_e (mean_B log pi + target_entropy)`` (log pi held fixed).
    ``actor``/``critics``: ``(w1, .., b3)`` of E and E * n stacked MLPs; ent, lam (E, 1).
    Gradients into ``out`` (six tensors shaped as actor) and ``ent_out`` (E,); ``ws`` a
    workspace dict.  Returns the actor loss (a 0-dim tensor)."""
    E, B, D = obs.shape
    G = critics[0].shape[0]
    n = G // E
    h1, h2, head = mlp(obs, *actor, ws=ws, key="a")
    mean, tu, log_std = squash(head.transpose(1, 2))
    y, logp, noise, std = tanh_sample(mean, log_std)
    xs = heads_input(ws, n, obs, y)
    c1, c2, qa = mlp(xs, *critics, ws=ws, key="c")
    qa = qa.view(E, n, B)
    q0, q1 = qa[:, 0], qa[:, 1]
    qmin = torch.minimum(q0, q1)
    loss = torch.addcmul(qmin.neg(), ent, logp)                        # (E, B)
    # min's gradient as autograd's: to the smaller head, halved on ties.  With s = sign(q1 -
    # q0), head 0 gets -(1 + s) / 2B and head 1 (s - 1) / 2B
    s = torch.sub(q1, q0).sign_().unsqueeze(1)                         # (E, 1, B)
    g_q = _buf(ws, "g_q", (E, n, B), obs)
    coef = torch.tensor([[-0.5 / B], [0.5 / B]], dtype=obs.dtype)
    torch.mul(s, coef, out=g_q[:, :2]).add_(-0.5 / B)
    if n > 2:                             # the cost heads: one, or twins seen through max
        qc = qa[:, 2] if n == 3 else torch.maximum(qa[:, 2], qa[:, 3])
        g_c = lam * (1.0 / B)                                          # (E, 1)
        if qc_bounds is not None:         # lam * clamp(Q_C, lo, hi): no gradient outside
            g_c = g_c * ((qc > qc_bounds[0]) & (qc < qc_bounds[1]))
            qc = qc.clamp(*qc_bounds)
        loss.addcmul_(lam, qc)
        if n == 3:
            g_q[:, 2] = g_c
        else:                             # max's gradient as autograd's (ties halved)
            sc = torch.sub(qa[:, 3], qa[:, 2]).sign_()
            g_q[:, 2] = g_c * (1.0 - sc) * 0.5
            g_q[:, 3] = g_c * (1.0 + sc) * 0.5
    g_y = mlp_backward(xs, c1, c2, g_q.view(G, 1, B), critics[0], critics[2], critics[4],
                       input_cols=slice(D, None), ws=ws, key="c").view(E, n, -1, B).sum(1) \
        .transpose(1, 2)
    # y = tanh(x), logp's x terms: d/dx -2 (log 2 - x - softplus(-2x)) = 2 tanh(x)
    g_lp = ent.unsqueeze(-1) * (1.0 / B)                               # (E, 1, 1)
    g_x = torch.addcmul(g_y, g_y * y, y, value=-1.0).addcmul_(y, g_lp, value=2.0)
    # x = mean + exp(log_std) noise; logp's -log_std; log_std = a + b (tanh(u) + 1)
    g_ls = (g_x * std).mul_(noise).sub_(g_lp)
    g_ls = torch.addcmul(g_ls, g_ls * tu, tu, value=-1.0).mul_(_HALF_RANGE)
    g_head = torch.cat([g_x.transpose(1, 2), g_ls.transpose(1, 2)], 1)   # (E, 2m, B)
    mlp_backward(obs, h1, h2, g_head, actor[0], actor[2], actor[4], out=out, ws=ws, key="a")
    torch.add(logp.mean(-1), target_entropy, out=ent_out).neg_()
    return loss.sum() / B
