"""Hier-AIRL (Chen et al. 2023, "Option-aware adversarial inverse RL"): AIRL with one-step options.

Code: ``LucasCJYSDL/HierAIRL`` (``HierAIRL_*/model/MHA_option_il.py`` class ``MHAOptionAIRL``,
``utils/model_util.py`` ``GRUPosterior``, ``run_main.py``, ``default_config.py``), a fork of
Option-GAIL's code: the same option policy, option-PPO and Viterbi inference, so this module
runs Option-GAIL's adversarial loop (``option_gail.adversarial_learn``) with another
discriminator:

- **AIRL discriminator** over options, ``D = exp f / (exp f + pi_H(c | s, c') pi_L(a | s, c))``
  with ``f(s, a | c', c)`` the ``(c', c)`` head of one MLP with ``K (K+1)`` outputs.  The code
  forms ``exp(f)`` and the product of probabilities and overflows/underflows for confident
  policies; we use the logit ``f - log pi_H - log pi_L`` and ``binary_cross_entropy_with_logits``
  (the same loss, exactly, in log space).  Labels: expert 1, policy 0 (the code's "huge
  difference compared with gail"); the policy's log-probabilities are detached.
- **Gradient penalty** ``10 (||grad_(s,a) f|| - 1)^2`` at the minibatch's points (the code's
  ``gradient_penalty(..., lam=10.)``; it differentiates the sum of all ``K (K+1)`` heads, we the
  head in use).
- Schedule (``run_main.py``, ``default_config.py``): the discriminator is trained every 3rd
  epoch, 10 passes in minibatches of 256 with 1 Adam step each (lr 1e-3, weight decay 3e-5);
  PPO minibatch 256, option entropy 1e-4, paper budget 2000 epochs x 4096 transitions.
- **Reward**: ``D`` itself (the code's ``reward = d``), plus the **directed-information bonus**
  ``alpha log q(c_t | s_{1:t+1}, c_{-1:t-1})`` with ``alpha = 1e-4`` (the code's
  ``alpha_2 = lambda_entropy_option``) on every step but the last (0 there, as the code).
  ``q`` is the posterior: a GRU (2 layers, 64 units, dropout 0.2), input ``(s_{t+1},
  onehot(c_{t-1}))`` (K+1 classes), ReLU, linear to K logits; trained before every
  discriminator update for 10 Adam steps (lr 1e-3, weight decay 1e-3) on the negative
  log-likelihood of the policy's own options.

Choices where the paper/code are silent or that we changed, pinned here:

- The posterior sees the discriminator's features (GT constraint + reward features,
  standardised; the ILCL paper's rule, since its bonus is part of the learned reward), not the
  raw state, and is trained on all of an iteration's episodes as one batch per step (the code:
  one episode per step, 10 sweeps); evaluated without dropout.
- **Transfer** (``train_fresh``): a fresh option policy on the frozen ``sigmoid(f)`` -- the
  reward of the code's transfer experiment (``HierAIRL_Point_Corridor_transfer``,
  ``d = exp_f / (exp_f + 1)``), AIRL's policy-independent reward.
- ``quick`` (CI): 20 iterations of 16 episodes, the discriminator every 2nd with 2 passes.
- **Speed**: the posterior's training steps run ``nn.GRU``'s kernel forward and a hand-written
  backward through time (``Posterior.nll_backprop``; the dropout mask drawn as ``nn.GRU``
  draws it), the discriminator's BCE + penalty a hand-written double backward
  (``HierAIRLDiscriminator._step``): autograd's gradients up to float rounding.
- Everything else as ``option_gail`` (features, network builder, transitions).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import torch
import torch.nn as nn
import torch.nn.functional as F

from .common import make_config
from .option_gail import OptionDiscriminator, OptionGAILConfig, Transitions, adversarial_learn
from ..rl.option_ppo import OptionPPOConfig
from ..rl.options import OptionPolicy
from ..task_specs import TaskSpec, get_task

__all__ = ["HierAIRLConfig", "HierAIRLDiscriminator", "Posterior", "learn", "PRESETS"]


@dataclass
class HierAIRLConfig(OptionGAILConfig):
    """Hier-AIRL: Option-GAIL's settings with the code's defaults, plus AIRL and posterior."""

    total_steps: int = 8_192_000
    """Env steps of adversarial training (paper: 2000 epochs x 4096)."""
    ppo: OptionPPOConfig = field(default_factory=lambda: OptionPPOConfig(
        minibatch_size=256, ent_coef_option=1e-4))
    """Option-PPO of the policy: Option-GAIL's with the code's minibatch 256 and option
    entropy 1e-4."""
    disc_weight_decay: float = 3e-5
    """Discriminator Adam weight decay."""
    disc_minibatch: int = 256
    """Policy transitions per discriminator minibatch (plus as many expert ones)."""
    disc_inner_steps: int = 1
    """Adam steps per discriminator minibatch."""
    disc_every: int = 3
    """Train the discriminator (and the posterior) every this many iterations."""
    fresh_steps: int = 8_192_000
    """Env steps of option-PPO for a fresh policy on the frozen reward (transfer)."""
    gp_weight: float = 10.0
    """Weight of the gradient penalty on the discriminator."""
    posterior_hidden: int = 64
    """GRU units of the posterior q(c | s, c')."""
    posterior_layers: int = 2
    """GRU layers of the posterior."""
    posterior_dropout: float = 0.2
    """Dropout between the GRU layers (training only)."""
    posterior_steps: int = 10
    """Adam steps on the posterior before every discriminator update."""
    posterior_lr: float = 1e-3
    """Posterior Adam learning rate."""
    bonus_coef: float = 1e-4
    """alpha: weight of the directed-information bonus log q in the reward."""


_QUICK = {"total_steps": 8000, "fresh_steps": 8000,
          "ppo": {"minibatch_size": 200, "update_epochs": 5}, "disc_epochs": 2,
          "disc_minibatch": 200, "disc_every": 2, "posterior_steps": 5, "n_eval": 50,
          "n_transfer_eval": 100}
PRESETS = {"quick": _QUICK,
           "class": {**_QUICK, "total_steps": 30_000, "fresh_steps": 30_000, "disc_epochs": 3,
                     "n_eval": 100},
           "paper": {}}
"""Budget presets (``configs.make_config``): ``quick`` for CI, ``class`` for a lesson (unit 9
at budget="class": quick's settings for longer), ``paper`` the code's counts."""


class Posterior(nn.Module):
    """``q(c_t | s_{1:t+1}, c_{-1:t-1})``: GRU over ``(x_{t+1}, onehot(c_{t-1}))`` -> K logits."""

    def __init__(self, feat_dim: int, n_options: int, cfg: HierAIRLConfig):
        super().__init__()
        self.K = int(n_options)
        self.gru = nn.GRU(feat_dim + self.K + 1, cfg.posterior_hidden, cfg.posterior_layers,
                          dropout=cfg.posterior_dropout if cfg.posterior_layers > 1 else 0.0)
        self.out = nn.Linear(cfg.posterior_hidden, self.K)

    def log_probs(self, tr: Transitions) -> torch.Tensor:
        """``log q(c_t | ...)`` of the recorded options, steps 0..T-2: (N, T-1) (``nn.GRU``
        and autograd: the definition; training and the reward run :meth:`nll_backprop` and
        :meth:`fast_log_probs`, the same function written out)."""
        inp = self._inputs(tr)
        h, _ = self.gru(inp.transpose(0, 1))                          # (T-1, N, H)
        logp = self.out(h.relu()).log_softmax(-1).transpose(0, 1)      # (N, T-1, K)
        return logp.gather(2, tr.c[:, :-1, None])[..., 0]

    def _inputs(self, tr: Transitions) -> torch.Tensor:
        """``(x_{t+1}, onehot(c_{t-1}))`` of steps 0..T-2: (N, T-1, f+K+1)."""
        return torch.cat([tr.x[:, 1:], F.one_hot(tr.prev[:, :-1], self.K + 1).to(tr.x.dtype)],
                         dim=-1)

    def _layer(self, i: int) -> tuple[torch.Tensor, ...]:
        g = self.gru
        return tuple(getattr(g, f"{n}_l{i}") for n in ("weight_ih", "weight_hh", "bias_ih",
                                                       "bias_hh"))

    @torch.no_grad()
    def _forward(self, tr: Transitions, tape: list) -> torch.Tensor:
        """``nn.GRU``'s forward a layer at a time (its kernel, ``torch._VF.gru``, on each
        layer's weights; the dropout between layers in training mode drawn as ``nn.GRU``
        draws it, ``torch.dropout``'s mask from the global generator), ReLU, the linear
        head: log q of every option (T-1, N, K).  ``tape`` collects, per layer, its input,
        output and dropout scale (None: none), then the head's input."""
        x = self._inputs(tr).transpose(0, 1)                          # (S, N, I)
        N, H, n_layers = x.shape[1], self.gru.hidden_size, self.gru.num_layers
        p_drop = self.gru.dropout if self.training else 0.0
        for i in range(n_layers):
            out, _ = torch._VF.gru(x, x.new_zeros(1, N, H), list(self._layer(i)), True, 1,
                                   0.0, False, False, False)
            noise = None
            if p_drop and i < n_layers - 1:             # at::dropout's CPU path, as nn.GRU's
                noise = torch.empty_like(out).bernoulli_(1 - p_drop).div_(1 - p_drop)
            tape.append((x, out, noise))
            x = out if noise is None else out * noise
        o = x.relu()
        tape.append(o)
        logits = torch.addmm(self.out.bias, o.flatten(0, 1), self.out.weight.t())
        return logits.log_softmax(-1).view(*o.shape[:2], self.K)

    @torch.no_grad()
    def fast_log_probs(self, tr: Transitions) -> torch.Tensor:
        """:meth:`log_probs` without autograd: (N, T-1)."""
        return self.log_probs(tr)

    @torch.no_grad()
    def nll_backprop(self, tr: Transitions) -> torch.Tensor:
        """``-log_probs(tr).mean()`` with the parameters' ``.grad`` set to its gradient by
        hand; returns the loss.  The forward is ``nn.GRU``'s kernel; the backward through
        time is written out: each layer's gates recomputed from its outputs at once, then
        the one sequential part, ``dh_{t-1} = dh_t z_t + (dh_t M_t) W_hh`` (``M_t`` the
        gates' derivatives, all steps at once), a step at a time.  Autograd's gradients up
        to float rounding at a fraction of its per-op cost."""
        tape: list = []
        logp = self._forward(tr, tape)                                # (S, N, K)
        S, N, K = logp.shape
        H = self.gru.hidden_size
        cc = tr.c[:, :-1].T[..., None]                                # (S, N, 1)
        nll = -logp.gather(2, cc).mean()
        g = logp.exp().scatter_add_(2, cc, torch.full_like(logp[..., :1], -1.0))
        g = g.div_(S * N).view(S * N, K)                              # d nll / d logits
        o = tape.pop().flatten(0, 1)
        grads = {self.out.weight: g.t() @ o, self.out.bias: g.sum(0)}
        dx = torch.ops.aten.threshold_backward(g @ self.out.weight, o, 0).view(S, N, H)
        for i in range(self.gru.num_layers - 1, -1, -1):
            w_ih, w_hh, b_ih, b_hh = self._layer(i)
            x, out, noise = tape[i]
            dout = dx if noise is None else dx * noise
            h_prev = torch.cat([out.new_zeros(1, N, H), out[:-1]]).flatten(0, 1)
            gi = torch.addmm(b_ih, x.flatten(0, 1), w_ih.t())          # (S N, 3H)
            gh = torch.addmm(b_hh, h_prev, w_hh.t())
            rz = (gi[:, :2 * H] + gh[:, :2 * H]).sigmoid_()
            r, z = rz[:, :H], rz[:, H:]
            n = torch.addcmul(gi[:, 2 * H:], gh[:, 2 * H:], r).tanh_()
            a_n = (1 - z) * (1 - n * n)                    # d h' / d (pre-tanh n)
            m = torch.cat([a_n * gh[:, 2 * H:] * (r * (1 - r)),        # d h' / d pre-r
                           (h_prev - n) * (z * (1 - z)),               # d h' / d pre-z
                           a_n * r], 1).view(S, N, 3, H)               # d h' / d (W_hn h)
            z = z.reshape(S, N, H)
            dgh, dh = x.new_empty(S, N, 3, H), x.new_empty(S, N, H)
            carry = x.new_zeros(N, H)
            for t in range(S - 1, -1, -1):
                torch.add(dout[t], carry, out=dh[t])
                torch.mul(m[t], dh[t, :, None], out=dgh[t])
                carry = torch.addmm(dh[t] * z[t], dgh[t].view(N, 3 * H), w_hh)
            dgh2 = dgh.view(S * N, 3 * H)
            dgi2 = torch.cat([dgh2[:, :2 * H], dh.view(S * N, H) * a_n], 1)
            grads[w_hh] = dgh2.t() @ h_prev
            grads[b_hh] = dgh2.sum(0)
            grads[w_ih] = dgi2.t() @ x.flatten(0, 1)
            grads[b_ih] = dgi2.sum(0)
            if i:
                dx = (dgi2 @ w_ih).view(S, N, -1)
        for q in self.parameters():
            q.grad = grads[q]
        return nll


class HierAIRLDiscriminator(OptionDiscriminator):
    """Hier-AIRL's option AIRL discriminator with the directed-information posterior."""

    name = "Hier-AIRL"

    def __init__(self, feat_dim: int, act_dim: int, n_options: int, cfg: HierAIRLConfig):
        super().__init__(feat_dim, act_dim, n_options, cfg)
        self.posterior = Posterior(feat_dim, n_options, cfg)
        self.posterior_opt = torch.optim.Adam(self.posterior.parameters(), lr=cfg.posterior_lr,
                                              weight_decay=1e-3)

    def airl_logit(self, x, a, obs, y, prev, c, net: OptionPolicy) -> torch.Tensor:
        """``log D - log(1 - D) = f - log pi_H(c | s, c') - log pi_L(a | s, c)``: (B,)."""
        f = self.logits(x, a, prev, c)
        with torch.no_grad():
            log_pi = net.log_prob_option(obs, prev, c) + net.log_prob_action(obs, c, y)
        return f - log_pi

    def columns(self, tr: Transitions, net: OptionPolicy) -> tuple[torch.Tensor, ...]:
        """``(inputs [x, a], heads, log pi_H(c | s, c') + log pi_L(a | s, c))``, flat: the
        policy is fixed while the discriminator trains, so its log-probabilities are too."""
        x, a, obs, y, prev, c = tr.flat()
        with torch.no_grad():
            log_pi = net.log_prob_option(obs, prev, c) + net.log_prob_action(obs, c, y)
        return torch.cat([x, a], dim=-1), prev * self.K + c, log_pi

    def loss(self, sample: tuple, expert: tuple) -> torch.Tensor:
        """AIRL BCE (expert 1, policy 0) plus the gradient penalty on ``f``'s gradient in
        ``(x, a)``, one minibatch (slices of :meth:`columns`): the definition (autograd)."""
        return sum(self._loss_terms(*self._batch(sample, expert)))

    def _loss_terms(self, inp, head, log_pi, target) -> tuple[torch.Tensor, torch.Tensor]:
        """``(bce, penalty)`` of a :meth:`_batch`, differentiable."""
        inp = inp.detach().requires_grad_()
        f = self.head_logits(inp, head)
        bce = F.binary_cross_entropy_with_logits(f - log_pi, target)
        (g,) = torch.autograd.grad(f.sum(), [inp], create_graph=True)
        return bce, self.cfg.gp_weight * (g.square().sum(-1).sqrt() - 1.0).square().mean()

    def _batch(self, mb_s: tuple, mb_e: tuple) -> tuple:
        """``(inputs, heads, log pi, labels)``: the sample's rows (label 0) then the
        expert's (label 1)."""
        inp, head, log_pi = (torch.cat([a, b]) for a, b in zip(mb_s, mb_e))
        return inp, head, log_pi, torch.cat([torch.zeros(len(mb_s[0])),
                                             torch.ones(len(mb_e[0]))])

    @torch.no_grad()
    def _step(self, batch: tuple):
        """The gradients of :meth:`loss` (AIRL BCE + gradient penalty) set by hand.  With
        ``u_2 = W_2[head] * m_2``, ``u_1 = (u_2 W_1) * m_1`` (``m_i`` the ReLU masks) the
        penalised gradient is ``grad_x f = u_1 W_0``; the BCE's backward is ``e u_2``,
        ``e u_1`` (``e`` the logit's gradient), the penalty's runs back through ``W_0``,
        ``W_1`` and ``W_2[head]`` (the masks are constant, as autograd's double backward
        of ReLU has them).  Autograd's gradients up to float rounding; returns
        ``(bce, penalty)``."""
        if len(self._layers()) != 3:                    # not two hidden layers: autograd
            with torch.enable_grad():
                bce, gp = self._loss_terms(*batch)
                self.opt.zero_grad()
                (bce + gp).backward()
            return bce.detach(), gp.detach()
        inp, head, log_pi, target = batch
        (w0, b0, gw0, gb0), (w1, b1, gw1, gb1), (w2, b2, gw2, gb2) = self._layers()
        B, lam = len(inp), self.cfg.gp_weight
        h1 = torch.addmm(b0, inp, w0.t()).relu_()
        h2 = torch.addmm(b1, h1, w1.t()).relu_()
        f = torch.addmm(b2, h2, w2.t()).gather(1, head[:, None])[:, 0]
        z = f - log_pi
        bce = F.binary_cross_entropy_with_logits(z, target)
        e = (torch.sigmoid(z) - target).div_(B)[:, None]              # d bce / d f, (B, 1)
        u2 = torch.ops.aten.threshold_backward(torch.index_select(w2, 0, head), h2, 0)
        u1 = torch.ops.aten.threshold_backward(u2 @ w1, h1, 0)
        gx = u1 @ w0                                                  # grad_x f, (B, in)
        norm = gx.square().sum(-1).sqrt()
        gp = lam * (norm - 1.0).square().mean()
        G = gx * ((2.0 * lam / B) * (norm - 1.0) / norm)[:, None]    # d gp / d grad_x f
        du1 = torch.ops.aten.threshold_backward(G @ w0.t(), h1, 0)
        du2 = torch.ops.aten.threshold_backward(du1 @ w1.t(), h2, 0)
        # last layer: the BCE at the heads, the penalty's W_2[head] rows
        gout = h2.new_zeros(B, w2.shape[0]).scatter_(1, head[:, None], e)
        torch.mm(gout.t(), h2, out=gw2)
        gw2.index_add_(0, head, du2)
        torch.sum(gout, 0, out=gb2)
        d2 = u2 * e                                                   # BCE at layer 2
        torch.addmm(torch.mm(d2.t(), h1), u2.t(), du1, out=gw1)
        torch.sum(d2, 0, out=gb1)
        d1 = u1 * e                                                   # BCE at layer 1
        torch.addmm(torch.mm(d1.t(), inp), u1.t(), G, out=gw0)
        torch.sum(d1, 0, out=gb0)
        for w, b, gw, gb in self._layers():
            w.grad, b.grad = gw, gb
        return bce, gp

    def _loss_value(self, out) -> torch.Tensor:
        """BCE + penalty of a :meth:`_step`'s output."""
        return out[0] + out[1]

    def update(self, sample: Transitions, expert: Transitions, net: OptionPolicy,
               gen: torch.Generator) -> float:
        """Posterior NLL steps on the policy's own options, then the discriminator passes."""
        self.posterior.train()
        for _ in range(self.cfg.posterior_steps):
            self.posterior.nll_backprop(sample)            # sets the gradients
            self.posterior_opt.step()
        self.posterior.eval()
        return super().update(sample, expert, net, gen)

    @torch.no_grad()
    def expert_prob(self, tr: Transitions, net: OptionPolicy) -> torch.Tensor:
        """``D`` of every step: (N, T)."""
        return torch.sigmoid(self.airl_logit(*tr.flat(), net)).view(tr.c.shape)

    @torch.no_grad()
    def reward(self, tr: Transitions, net: OptionPolicy) -> torch.Tensor:
        """``D + alpha log q(c_t | ...)`` (no bonus on the last step): (N, T)."""
        r = self.expert_prob(tr, net)
        r[:, :-1] += self.cfg.bonus_coef * self.posterior.fast_log_probs(tr)
        return r

    @torch.no_grad()
    def fresh_reward(self, tr: Transitions, net: OptionPolicy) -> torch.Tensor:
        """``sigmoid(f)``: the policy-independent reward of the code's transfer runs, (N, T)."""
        x, a, _, _, p, c = tr.flat()
        return torch.sigmoid(self.logits(x, a, p, c)).view(tr.c.shape)

    def describe(self, feature_names) -> str:
        return (super().describe(feature_names) + "; AIRL logit f - log pi_H - log pi_L, "
                f"GRU posterior q(c | s, c') bonus {self.cfg.bonus_coef:g}")


def learn(task: str | TaskSpec, budget: str = "quick", seed: int = 0, config=None,
          progress: bool = True):
    """Hier-AIRL on ``task``: the option policy, its train-split metrics and transfer."""
    cfg = make_config(HierAIRLConfig, config, budget, PRESETS)
    return adversarial_learn("hier-airl", get_task(task), budget, seed, cfg, progress,
                             lambda f, m: HierAIRLDiscriminator(f, m, cfg.n_options, cfg))
