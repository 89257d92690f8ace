"""Option-GAIL (Jing et al., AAAI 2021): adversarial imitation with one-step options.

Code: ``id9502/Option-GAIL`` (``model/option_gail.py``, ``model/option_discriminator.py``,
``option_gail_learn.py``).  One epoch of the original, which this module runs once per
option-PPO iteration (``ilcl_lite.rl.option_ppo``):

1. roll out the option policy (``c_t ~ pi_H(. | s_t, c_{t-1})``, ``a_t ~ pi_L(. | s_t, c_t)``);
2. infer the experts' options under the current policy (hard EM: the Viterbi path, recomputed
   every epoch; ``ilcl_lite.rl.options``);
3. train the option discriminator ``d(s, a | c_{t-1}, c_t)`` -- one MLP on ``(s, a)`` with a
   head per ``(c_{t-1}, c_t)`` pair, ``K (K+1)`` outputs (the codes' ``shared_discriminator``
   layout, ``(dim_c + 1) * dim_c``) -- by binary cross-entropy with label 1 for the policy's
   transitions and 0 for the expert's (the code's convention): 10 passes over the policy's
   transitions in minibatches of 64, each paired with as many random expert transitions, 3
   Adam steps per minibatch (lr 1e-3, the torch default the code leaves, weight decay 1e-3);
4. PPO on the reward ``r = -log sigmoid(d)`` (the code's ``gail_reward``; high where ``d`` says
   "expert").

The adversarial loop (:func:`adversarial_learn`), the transition layout (:class:`Transitions`)
and the discriminator's minibatch schedule (:class:`OptionDiscriminator`) are shared with
Hier-AIRL (``hier_airl``), whose code is a fork of Option-GAIL's.

Choices where the paper/code are silent, pinned here:

- **Features** (the ILCL paper's rule, V-B): the discriminator sees the GT constraint's
  features and the reward's (``common.constraint_features | common.reward_features``),
  standardised with the demonstrations' mean / std (std floored at 1e-3), and the executed
  normalised action ``clip(y, -1, 1)``; the policy sees the whole state (``[norm(s), t/T]``).
- **Network**: ``common.mlp`` with ReLU (the codes' activation), hidden (256, 256).
- **Scale**: the originals collect 4096 transitions per epoch; here one iteration is one
  episode in each of ``num_envs`` envs (``num_envs * T`` transitions).
- **Budgets**: ``paper`` is the code's count, 4000 epochs of 4096 transitions (``n_epoch`` of
  ``option_gail_learn.py``): ``16_384_000`` env steps (days on 2 cores; run it with a
  ``time_limit``); ``quick`` (CI) is 30 iterations of 16 episodes, 2 discriminator passes each.
- **Config**: :class:`OptionGAILConfig` holds the discriminator's settings and nests the
  policy learner's as ``ppo`` (an ``OptionPPOConfig``): ``config={"ppo": {"minibatch_size":
  200}}``; the flat keys of older versions (``minibatch_size``, ``n_options``, ...) are refused
  with that spelling.
- **Speed**: the discriminator's inputs ``[x, a]``, heads ``c' K + c`` (and Hier-AIRL's policy
  log-probabilities, fixed while it trains) are built once per update, not per minibatch; its
  Adam is ``rl.ppo.FlatAdam`` (one fused kernel over one flat buffer); every Adam step's
  gradients are the loss's backward written out (``OptionDiscriminator._step``; Hier-AIRL's
  with its gradient penalty), autograd's up to float rounding (``tests/test_fast_backprop.py``).
- **Transfer** (``train_fresh``): a fresh option policy trained by option-PPO in the new
  environment on the frozen discriminator's reward (no demonstrations there).
- **Learned cost** (``constraint_fn``): none -- the learned reward is a function of
  ``(s, a, c_{t-1}, c_t)``, not a Markovian state cost.
"""

from __future__ import annotations

import dataclasses
import logging
import time
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

from ..rl.option_ppo import OptionBatch, OptionPPOConfig, OptionPPOPolicy
from ..rl.option_ppo import train as option_ppo_train
from ..rl.ppo import FlatAdam
from ..task_specs import TaskSpec, get_task
from .common import (constraint_features, expert_data, finish, make_config, mlp, reward_features,
                     torch_threads)
from ..rl.options import INFERENCE, OptionPolicy, infer_options

__all__ = ["OptionGAILConfig", "OptionDiscriminator", "Transitions", "adversarial_learn",
           "discriminator_features", "learn", "PRESETS"]

log = logging.getLogger(__name__)


@dataclass
class OptionGAILConfig:
    """Option-GAIL: option-PPO and discriminator settings (defaults: the code's config)."""

    total_steps: int = 16_384_000
    """Env steps of adversarial training (paper: 4000 epochs x 4096)."""
    time_limit: float | None = None
    """Stop training (and each fresh policy's training) after this many seconds (None: no
    limit)."""
    ppo: OptionPPOConfig = field(default_factory=OptionPPOConfig)
    """Option-PPO of the policy (its defaults are Option-GAIL's code); its ``total_steps``,
    ``time_limit`` and ``progress`` are set by the method, its ``torch_threads`` covers the
    whole of ``learn`` (scoring included)."""
    disc_hidden: tuple[int, ...] = (256, 256)
    """Hidden widths of the discriminator (ReLU)."""
    disc_lr: float = 1e-3
    """Discriminator Adam learning rate."""
    disc_weight_decay: float = 1e-3
    """Discriminator Adam weight decay."""
    disc_epochs: int = 10
    """Passes over the policy's transitions per discriminator update (the code's n_step)."""
    disc_minibatch: int = 64
    """Policy transitions per discriminator minibatch (plus as many expert ones)."""
    disc_inner_steps: int = 3
    """Adam steps per discriminator minibatch."""
    disc_every: int = 1
    """Train the discriminator every this many iterations."""
    inference: str = "viterbi"
    """Expert option inference: "viterbi" (hard EM) or "posterior" (forward-backward)."""
    fresh_steps: int = 16_384_000
    """Env steps of option-PPO for a fresh policy on the frozen reward (transfer)."""
    n_eval: int = 1000
    """Deterministic train-split episodes the final policy is scored on (paper: 10^3)."""
    n_transfer_eval: int = 1000
    """Episodes per test environment of the transfer (paper: 10^3)."""

    def __post_init__(self):
        if self.inference not in INFERENCE:
            raise ValueError(f"inference must be one of {INFERENCE}, got {self.inference!r}")
        for name in ("disc_epochs", "disc_minibatch", "disc_inner_steps", "disc_every",
                     "fresh_steps", "n_eval", "n_transfer_eval"):
            if int(getattr(self, name)) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")
        if isinstance(self.ppo, dict):                  # from JSON (dataclasses.asdict)
            self.ppo = OptionPPOConfig(**self.ppo)
        if not isinstance(self.ppo, OptionPPOConfig):
            raise TypeError(f"ppo must be an OptionPPOConfig, got {type(self.ppo).__name__}")
        self.disc_hidden = tuple(int(h) for h in self.disc_hidden)

    @property
    def n_options(self) -> int:
        """Number of options K (``ppo.n_options``)."""
        return self.ppo.n_options

    def ppo_config(self, total_steps: int, progress: bool) -> OptionPPOConfig:
        """The option-PPO config of these settings for ``total_steps`` env steps."""
        return dataclasses.replace(self.ppo, total_steps=int(total_steps),
                                   time_limit=self.time_limit, progress=progress)


_QUICK = {"total_steps": 12_000, "fresh_steps": 12_000,
          "ppo": {"minibatch_size": 200, "update_epochs": 5}, "disc_epochs": 2,
          "disc_minibatch": 200, "disc_inner_steps": 1, "n_eval": 50, "n_transfer_eval": 100}
PRESETS = {"quick": _QUICK,
           "class": {**_QUICK, "total_steps": 40_000, "fresh_steps": 40_000, "disc_epochs": 3,
                     "n_eval": 100},
           "paper": {}}
"""Budget presets (``configs.make_config``): ``quick`` for CI, ``class`` for a lesson (unit 9
at budget="class": quick's settings for longer), ``paper`` the code's counts."""


# -- transitions -------------------------------------------------------------------------------
@dataclass
class Transitions:
    """Steps of N episodes as the discriminators see them, all (N, T, ...) torch tensors.

    x: (N, T, f) standardised discriminator features; a: (N, T, m) executed normalised actions;
    obs: (N, T, D) policy inputs; y: (N, T, m) the actions under the policy's density (sampled
    unclipped ones for the policy, the normalised demo actions for the expert); prev, c:
    (N, T) long options ``c_{t-1}`` (K = start) and ``c_t``.
    """

    x: torch.Tensor
    a: torch.Tensor
    obs: torch.Tensor
    y: torch.Tensor
    prev: torch.Tensor
    c: torch.Tensor

    def flat(self) -> tuple[torch.Tensor, ...]:
        """(x, a, obs, y, prev, c) with (N, T) flattened to N*T."""
        return tuple(t.reshape(-1, *t.shape[2:]) for t in
                     (self.x, self.a, self.obs, self.y, self.prev, self.c))


class FeatureMap:
    """Discriminator input features: ``(states[..., idx] - mean) / std`` of the demos."""

    def __init__(self, idx: Sequence[int], demo_states: np.ndarray):
        self.idx = list(idx)
        f = demo_states[..., self.idx].reshape(-1, len(self.idx))
        self.mean = f.mean(0).astype(np.float32)
        self.std = np.maximum(f.std(0), 1e-3).astype(np.float32)

    def __call__(self, states: np.ndarray) -> torch.Tensor:
        return torch.from_numpy(((states[..., self.idx] - self.mean) / self.std)
                                .astype(np.float32))


def discriminator_features(spec: TaskSpec) -> list[int]:
    """The state indices the discriminator reads: GT's atoms' and the reward's, sorted."""
    return sorted(set(constraint_features(spec)) | set(reward_features(spec)))


# -- discriminator -----------------------------------------------------------------------------
class OptionDiscriminator(nn.Module):
    """Option-GAIL's ``d(s, a | c', c)``: x (B, f), a (B, m) -> K(K+1) logits, one per
    ``(c', c)``; label 1 = policy, 0 = expert; reward ``-log sigmoid(d)``."""

    name = "Option-GAIL"

    def __init__(self, feat_dim: int, act_dim: int, n_options: int, cfg: OptionGAILConfig):
        super().__init__()
        self.K = int(n_options)
        self.cfg = cfg
        self.net = mlp(feat_dim + act_dim, self.K * (self.K + 1), cfg.disc_hidden, nn.ReLU)
        self.opt = FlatAdam([(list(self.net.parameters()), cfg.disc_lr)],
                            weight_decay=cfg.disc_weight_decay)
        self._layer_cache: list | None = None

    def head_logits(self, inp: torch.Tensor, head: torch.Tensor) -> torch.Tensor:
        """Logits (B,) of inputs ``[x, a]`` (B, f+m) at heads ``c' K + c`` (B,)."""
        return self.net(inp).gather(1, head[:, None])[:, 0]

    def logits(self, x, a, prev, c) -> torch.Tensor:
        """The ``(c', c)`` head of the network: (B,)."""
        return self.head_logits(torch.cat([x, a], dim=-1), prev * self.K + c)

    def columns(self, tr: Transitions, net: OptionPolicy) -> tuple[torch.Tensor, ...]:
        """What :meth:`loss` reads of each transition, flat: ``(inputs [x, a] (n, f+m),
        heads c' K + c (n,))``; computed once per :meth:`update`."""
        x, a, _, _, prev, c = tr.flat()
        return torch.cat([x, a], dim=-1), prev * self.K + c

    def loss(self, sample: tuple, expert: tuple) -> torch.Tensor:
        """BCE of one minibatch (label 1 policy, 0 expert): ``sample``/``expert`` are slices of
        :meth:`columns`."""
        inp, head = (torch.cat([s, e]) for s, e in zip(sample, expert))
        target = torch.cat([torch.ones(len(sample[0])), torch.zeros(len(expert[0]))])
        return F.binary_cross_entropy_with_logits(self.head_logits(inp, head), target)

    @torch.no_grad()
    def backprop(self, inp: torch.Tensor, head: torch.Tensor,
                 target: torch.Tensor) -> torch.Tensor:
        """The BCE of one minibatch (inputs (B, f+m), heads (B,), labels (B,)) with the
        gradients of the network's parameters set by hand; returns the loss."""
        d = self._backprop(inp, head, target)
        return F.binary_cross_entropy_with_logits(d, target)

    @torch.no_grad()
    def _backprop(self, inp: torch.Tensor, head: torch.Tensor,
                  target: torch.Tensor) -> torch.Tensor:
        """:meth:`backprop` without the loss: the MLP's backward pass written out (ReLU
        mask as autograd's ``threshold_backward``; the logits' gradient has one non-zero per
        row, at its head, so its product with the last weights is that head's row scaled,
        which is what the product gives, bit for bit), what ``loss.backward()`` computes at a
        fraction of autograd's per-op overhead, the gradients written into the optimiser's
        flat gradient buffer (``FlatAdam.grad_views``, set as the ``.grad``).  Returns the
        logits (B,) of the heads."""
        layers = self._layers()
        acts, h = [inp], inp
        for i, (w, b, _, _) in enumerate(layers):
            h = torch.addmm(b, h, w.t())
            if i < len(layers) - 1:
                h = h.relu_()
            acts.append(h)
        d = h.gather(1, head[:, None])
        e = torch.sigmoid(d).sub_(target[:, None]).div_(len(d))           # (B, 1)
        w, _, gw, gb = layers[-1]
        g = torch.zeros_like(h).scatter_(1, head[:, None], e)
        torch.mm(g.t(), acts[-2], out=gw)
        torch.sum(g, 0, out=gb)
        g = torch.index_select(w, 0, head).mul_(e)                       # (B, hidden)
        for i in range(len(layers) - 2, -1, -1):
            w, _, gw, gb = layers[i]
            g = torch.ops.aten.threshold_backward(g, acts[i + 1], 0)
            if i:
                torch.mm(g.t(), acts[i], out=gw)
            else:                                       # a narrow input: (a^T g)^T is faster
                gw.copy_(torch.mm(acts[i].t(), g).t())
            torch.sum(g, 0, out=gb)
            if i:
                g = g @ w
        for (w, b, gw, gb) in layers:
            w.grad, b.grad = gw, gb
        return d[:, 0]

    def _layers(self) -> list[tuple[torch.Tensor, ...]]:
        """``(weight, bias, weight grad view, bias grad view)`` of each ``nn.Linear`` of the
        network, in order (built once: the parameters are views of the optimiser's buffer)."""
        if self._layer_cache is None:
            views = dict(zip(map(id, self.opt.params), self.opt.grad_views))
            self._layer_cache = [(lin.weight, lin.bias, views[id(lin.weight)],
                                  views[id(lin.bias)])
                                 for lin in self.net if isinstance(lin, nn.Linear)]
        return self._layer_cache

    def _batch(self, mb_s: tuple, mb_e: tuple) -> tuple:
        """One minibatch as :meth:`_step` takes it: ``(inputs, heads, labels)``, the
        sample's rows then the expert's (label 1 policy, 0 expert)."""
        inp, head = (torch.cat([a, b]) for a, b in zip(mb_s, mb_e))
        return inp, head, torch.cat([torch.ones(len(mb_s[0])), torch.zeros(len(mb_e[0]))])

    def _step(self, batch: tuple):
        """The gradients of :meth:`loss` at ``batch`` (of :meth:`_batch`) set by hand;
        returns what :meth:`_loss_value` turns into the loss (computed for the last step of
        an update only)."""
        inp, head, target = batch
        return self._backprop(inp, head, target), target

    def _loss_value(self, out) -> torch.Tensor:
        """The loss (a scalar tensor) of a :meth:`_step`'s output."""
        return F.binary_cross_entropy_with_logits(*out)

    def update(self, sample: Transitions, expert: Transitions, net: OptionPolicy,
               gen: torch.Generator) -> float:
        """``disc_epochs`` passes over the sample's transitions (minibatches paired with random
        expert transitions, ``disc_inner_steps`` Adam steps each); the last minibatch loss.
        Every step's gradients come from :meth:`_step` (the loss's backward written out)."""
        s, e = self.columns(sample, net), self.columns(expert, net)
        n_s, n_e = len(s[0]), len(e[0])
        last = None
        self.train()
        for _ in range(self.cfg.disc_epochs):
            for idx in torch.randperm(n_s, generator=gen).split(self.cfg.disc_minibatch):
                j = torch.randint(n_e, (len(idx),), generator=gen)
                batch = self._batch(tuple(t[idx] for t in s), tuple(t[j] for t in e))
                for _ in range(self.cfg.disc_inner_steps):
                    last = self._step(batch)
                    self.opt.step()
        self.eval()
        return 0.0 if last is None else float(self._loss_value(last))

    @torch.no_grad()
    def expert_prob(self, tr: Transitions, net: OptionPolicy) -> torch.Tensor:
        """The discriminator's probability that each step is the expert's: (N, T)."""
        x, a, _, _, p, c = tr.flat()
        return torch.sigmoid(-self.logits(x, a, p, c)).view(tr.c.shape)

    @torch.no_grad()
    def reward(self, tr: Transitions, net: OptionPolicy) -> torch.Tensor:
        """The code's ``gail_reward``: ``-log sigmoid(d)`` per step, (N, T)."""
        x, a, _, _, p, c = tr.flat()
        return -F.logsigmoid(self.logits(x, a, p, c)).view(tr.c.shape)

    def fresh_reward(self, tr: Transitions, net: OptionPolicy) -> torch.Tensor:
        """The frozen reward a fresh policy is trained on in a new environment (transfer)."""
        return self.reward(tr, net)

    def describe(self, feature_names: Sequence[str]) -> str:
        return (f"{self.name} option discriminator: MLP{tuple(self.cfg.disc_hidden)} on "
                f"({', '.join(feature_names)}, action) with K(K+1) = {self.K * (self.K + 1)} "
                f"heads (c_prev, c), K = {self.K}")


# -- the adversarial loop ----------------------------------------------------------------------
def adversarial_learn(method: str, task: str | TaskSpec, budget: str, seed: int, cfg,
                      progress: bool,
                      make_disc: Callable[[int, int], OptionDiscriminator]):
    """The shared Option-GAIL / Hier-AIRL loop; returns the :class:`MethodResult`.

    ``make_disc(feat_dim, act_dim)`` builds the method's discriminator.  Runs with
    ``cfg.ppo.torch_threads`` torch threads (scoring included; small networks on a shared CPU).
    """
    with torch_threads(cfg.ppo.torch_threads):
        return _adversarial_learn(method, get_task(task), budget, seed, cfg, progress,
                                  make_disc)


def _adversarial_learn(method: str, spec: TaskSpec, budget, seed, cfg, progress, make_disc):
    t_start = time.perf_counter()
    torch.manual_seed(seed)
    np.random.seed(seed)
    demo_s, demo_a = expert_data(spec)
    T = demo_a.shape[1]
    idx = discriminator_features(spec)
    feats = FeatureMap(idx, demo_s)
    disc = make_disc(len(idx), demo_a.shape[2])
    gen = torch.Generator().manual_seed(int(seed))
    history: list[dict] = []
    demo_options: dict = {}
    demo_x = feats(demo_s[:, :-1])

    def on_policy(batch: OptionBatch) -> Transitions:
        return Transitions(feats(batch.states[:, :-1]), batch.executed, batch.obs[:, :-1],
                           batch.y, batch.options[:, :-1], batch.options[:, 1:])

    def reward_fn(batch: OptionBatch, policy: OptionPPOPolicy) -> np.ndarray:
        it = len(history)
        sample = on_policy(batch)
        # expert options under the current policy (hard EM, every iteration)
        obs = policy.inputs(demo_s)[:, :T]
        y = torch.from_numpy(policy.normalize_actions(demo_a))
        c = infer_options(policy.net, obs, y, cfg.inference)
        expert = Transitions(demo_x, y, obs, y, c[:, :-1], c[:, 1:])
        demo_options["last"] = c
        rec = {"iteration": it, "switches_per_demo": float((c[:, 2:] != c[:, 1:-1])
                                                           .sum(1).float().mean())}
        if it % cfg.disc_every == 0:
            rec["disc_loss"] = disc.update(sample, expert, policy.net, gen)
        rec["d_expert"] = float(disc.expert_prob(expert, policy.net).mean())
        rec["d_policy"] = float(disc.expert_prob(sample, policy.net).mean())
        history.append(rec)
        return disc.reward(sample, policy.net).numpy()

    def callback(stats):
        history[-1].update(step=stats["step"], time=stats["time"], env_return=stats["return"],
                           train_return=stats["train_return"])

    policy = option_ppo_train(spec.env_id, reward_fn, cfg.ppo_config(cfg.total_steps, progress),
                              seed=seed, callback=callback)

    def train_fresh(env_kwargs: dict, fresh_seed: int) -> OptionPPOPolicy:
        def frozen(batch, pol):
            return disc.fresh_reward(on_policy(batch), pol.net).numpy()
        return option_ppo_train(spec.env_id, frozen, cfg.ppo_config(cfg.fresh_steps, progress),
                                seed=fresh_seed, env_kwargs=env_kwargs)

    names = [spec.feature_names[i] for i in idx]
    return finish(method, spec, seed, budget, policy, t_start,
                  constraint=disc.describe(names), history=history, train_fresh=train_fresh,
                  extra={"config": dataclasses.asdict(cfg), "features": names,
                         "demo_options": demo_options["last"][:, 1:].tolist()},
                  n_eval=cfg.n_eval, n_transfer=cfg.n_transfer_eval)


def learn(task: str | TaskSpec, budget: str = "quick", seed: int = 0, config=None,
          progress: bool = True):
    """Option-GAIL on ``task``: the option policy, its train-split metrics and transfer."""
    cfg = make_config(OptionGAILConfig, config, budget, PRESETS)
    return adversarial_learn("option-gail", get_task(task), budget, seed, cfg, progress,
                             lambda f, m: OptionDiscriminator(f, m, cfg.n_options, cfg))
