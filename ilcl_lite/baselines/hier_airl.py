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


PRESETS = {"quick": {"total_steps": 8000, "fresh_steps": 8000,
                     "ppo": {"minibatch_size": 200, "update_epochs": 5}, "disc_epochs": 2,
                     "disc_minibatch": 200, "disc_every": 2, "posterior_steps": 5, "n_eval": 50,
                     "n_transfer_eval": 100},
           "paper": {}}
"""Budget presets (``configs.make_config``): ``quick`` for CI, ``paper`` the code's counts."""


class Posterior(nn.Module):
    """``q(c_t | s_{1:t+1}, c_{-1:t-1})``: GRU over ``(x_{t+1}, onehot(c_{t-1}))`` -> K logits."""

    def __init__(self, feat_dim: int, n_options: int, cfg: HierAIRLConfig):
        super().__init__()
        self.K = int(n_options)
        self.gru = nn.GRU(feat_dim + self.K + 1, cfg.posterior_hidden, cfg.posterior_layers,
                          dropout=cfg.posterior_dropout if cfg.posterior_layers > 1 else 0.0)
        self.out = nn.Linear(cfg.posterior_hidden, self.K)

    def log_probs(self, tr: Transitions) -> torch.Tensor:
        """``log q(c_t | ...)`` of the recorded options, steps 0..T-2: (N, T-1)."""
        inp = torch.cat([tr.x[:, 1:], F.one_hot(tr.prev[:, :-1], self.K + 1).float()], dim=-1)
        h, _ = self.gru(inp.transpose(0, 1))                          # (T-1, N, H)
        logp = self.out(h.relu()).log_softmax(-1).transpose(0, 1)      # (N, T-1, K)
        return logp.gather(2, tr.c[:, :-1, None])[..., 0]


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
        ``(x, a)``, one minibatch (slices of :meth:`columns`)."""
        inp, head, log_pi = (torch.cat([s, e]) for s, e in zip(sample, expert))
        target = torch.cat([torch.zeros(len(sample[0])), torch.ones(len(expert[0]))])
        inp = inp.detach().requires_grad_()
        f = self.head_logits(inp, head)
        bce = F.binary_cross_entropy_with_logits(f - log_pi, target)
        (g,) = torch.autograd.grad(f.sum(), [inp], create_graph=True)
        return bce + self.cfg.gp_weight * (g.square().sum(-1).sqrt() - 1.0).square().mean()

    def update(self, sample: Transitions, expert: Transitions, net: OptionPolicy,
               gen: torch.Generator) -> float:
        """Posterior NLL steps on the policy's own options, then the discriminator passes."""
        self.posterior.train()
        for _ in range(self.cfg.posterior_steps):
            nll = -self.posterior.log_probs(sample).mean()
            self.posterior_opt.zero_grad(set_to_none=True)
            nll.backward()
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
        r[:, :-1] += self.cfg.bonus_coef * self.posterior.log_probs(tr)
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
