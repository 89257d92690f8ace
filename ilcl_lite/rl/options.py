"""One-step options: the hierarchical policy of Option-GAIL / Hier-AIRL and expert option inference.

The option model of Option-GAIL (Jing et al., AAAI 2021; code ``id9502/Option-GAIL``,
``model/option_policy.py``), which Hier-AIRL (Chen et al. 2023; code ``LucasCJYSDL/HierAIRL``)
reuses unchanged: at every step the agent picks an option ``c_t`` in ``{0..K-1}`` from the
high-level policy ``pi_H(c_t | s_t, c_{t-1})`` -- with ``c_{-1} = K`` the start symbol, so
``pi_H`` has ``K + 1`` rows -- then an action from the option's low-level Gaussian
``pi_L(a_t | s_t, c_t)``.  The critic of option-PPO is ``V(s, c)`` (one value per option).

- :class:`Ensemble` -- ``n`` independent MLPs as one batched module (one ``baddbmm`` per layer);
  the original's non-shared networks (``shared_policy=False``: one net per ``c_{t-1}`` row of
  ``pi_H``, one per option for ``pi_L``, one per option for ``V``), fused.
- :class:`OptionPolicy` -- ``pi_H``, ``pi_L`` and ``V``; :meth:`~OptionPolicy.act` samples
  ``c_t ~ Categorical(pi_H)`` (the original samples from a Gumbel-softmax relaxation of it,
  whose probabilities are not the ones in its PPO ratio; we sample the categorical itself).
- :func:`viterbi` -- the most likely option path of a demonstration under the current policy,
  ``argmax_c prod_t pi_H(c_t | s_t, c_{t-1}) pi_L(a_t | s_t, c_t)``, a max-product recursion over
  ``T x K^2`` in log space (``OptionPolicy.viterbi_path`` of both codes), vectorised over demos.
- :func:`forward_backward` -- the sum-product counterpart (``log_alpha_beta`` of Option-GAIL):
  per-step posterior marginals ``p(c_t | s_{0:T}, a_{0:T})`` and the log-likelihood.
- :func:`infer_options` -- expert options by hard EM: the Viterbi path (both codes, recomputed
  every epoch) or, as an option, the per-step argmax of the forward-backward marginals.

Choices where the originals are silent or that we changed, pinned here:

- **Actions** are normalised to ``[-1, 1]^m`` (env action ``= scale * y + bias``, clipped to the
  bounds by the caller before ``env.step``); the Gaussian lives on the normalised action with a
  state-independent log-std per option, initialised at 0 and clamped to ``[-20, 0]`` (the codes'
  ``log_clamp_policy``), mean clamped to ``[-10, 10]`` as in the codes.
- **Sizes and init** (both codes' ``default_config``): ReLU, hidden (64, 64) for ``pi_H``,
  ``pi_L`` and ``V``; orthogonal weights with gain ``sqrt 2`` and gain 0.1 on the last layer,
  zero biases (``utils/model_util.make_module``).
- Option sequences are arrays ``(N, T+1)`` with column 0 the start symbol ``K`` and column
  ``t+1`` the option of step ``t`` (the codes' ``c_array`` layout).
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np
import torch
import torch.nn as nn

__all__ = ["Ensemble", "OptionPolicy", "viterbi", "forward_backward", "infer_options",
           "INFERENCE"]

INFERENCE = ("viterbi", "posterior")
"""Expert option inference methods of :func:`infer_options`."""
LOG_STD_BOUNDS = (-20.0, 0.0)
MEAN_BOUND = 10.0


class Ensemble(nn.Module):
    """``n`` independent ReLU MLPs ``in_dim -> hidden -> out_dim``: x (B, in) -> (n, B, out).

    Weights carry a leading member dim; orthogonal init per member (gain ``sqrt 2``, last layer
    ``out_gain``), zero biases, as the originals' ``make_module``.
    """

    def __init__(self, n: int, in_dim: int, out_dim: int, hidden: Sequence[int] = (64, 64),
                 out_gain: float = 0.1):
        super().__init__()
        if n < 1 or in_dim < 1 or out_dim < 1:
            raise ValueError(f"Ensemble needs positive sizes, got n={n}, in={in_dim}, "
                             f"out={out_dim}")
        self.n = n
        dims = [in_dim, *[int(h) for h in hidden], out_dim]
        self.weights = nn.ParameterList()
        self.biases = nn.ParameterList()
        for i, (a, b) in enumerate(zip(dims[:-1], dims[1:])):
            w = torch.empty(n, a, b)
            gain = out_gain if i == len(dims) - 2 else math.sqrt(2.0)
            for j in range(n):                                        # as nn.Linear(a, b)
                w[j] = nn.init.orthogonal_(torch.empty(b, a), gain=gain).T
            self.weights.append(nn.Parameter(w))
            self.biases.append(nn.Parameter(torch.zeros(n, 1, b)))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        h = x.unsqueeze(0).expand(self.n, -1, -1)
        last = len(self.weights) - 1
        for i, (w, b) in enumerate(zip(self.weights, self.biases)):
            h = torch.baddbmm(b, h, w)
            if i < last:
                h = h.relu()
        return h


class OptionPolicy(nn.Module):
    """``pi_H(c | s, c')`` (K+1 rows), K Gaussian ``pi_L(a | s, c)`` and the critic ``V(s, c)``.

    obs: (B, obs_dim) float32; actions normalised to [-1, 1]^act_dim; options in 0..K-1,
    previous options in 0..K (K = start symbol).
    """

    def __init__(self, obs_dim: int, act_dim: int, n_options: int = 4,
                 hidden: Sequence[int] = (64, 64)):
        super().__init__()
        if n_options < 1:
            raise ValueError(f"n_options must be >= 1, got {n_options}")
        self.obs_dim, self.act_dim, self.K = int(obs_dim), int(act_dim), int(n_options)
        self.high = Ensemble(self.K + 1, obs_dim, self.K, hidden)     # row c' -> logits of c
        self.low = Ensemble(self.K, obs_dim, act_dim, hidden)         # option c -> mean
        self.log_std = nn.Parameter(torch.zeros(self.K, act_dim))
        self.critic = Ensemble(self.K, obs_dim, 1, hidden, out_gain=1.0)

    def _check(self, obs: torch.Tensor) -> torch.Tensor:
        if obs.ndim != 2 or obs.shape[1] != self.obs_dim:
            raise ValueError(f"obs must have shape (B, {self.obs_dim}), got {tuple(obs.shape)}")
        return obs

    # -- high level ----------------------------------------------------------------------
    def log_trans(self, obs: torch.Tensor) -> torch.Tensor:
        """log pi_H(c | s, c') for every row: (B, K+1, K), normalised over the last axis."""
        return self.high(self._check(obs)).permute(1, 0, 2).log_softmax(-1)

    def log_prob_option(self, obs, prev, c) -> torch.Tensor:
        """log pi_H(c | s, c'): obs (B, D), prev (B,) in 0..K, c (B,) in 0..K-1 -> (B,)."""
        lt = self.log_trans(obs)
        return lt[torch.arange(len(lt)), prev, c]

    def option_log_prob_entropy(self, obs, prev, c):
        """``(log pi_H(c | s, c'), entropy of pi_H(. | s, c'))``, each (B,)."""
        lt = self.log_trans(obs)[torch.arange(len(obs)), prev]        # (B, K)
        return lt.gather(1, c[:, None])[:, 0], -(lt.exp() * lt).sum(-1)

    # -- low level -----------------------------------------------------------------------
    def means(self, obs: torch.Tensor) -> torch.Tensor:
        """Action means of every option (B, K, m) (normalised actions)."""
        return self.low(self._check(obs)).permute(1, 0, 2).clamp(-MEAN_BOUND, MEAN_BOUND)

    def log_stds(self) -> torch.Tensor:
        """(K, m) log standard deviations."""
        return self.log_std.clamp(*LOG_STD_BOUNDS)

    def log_prob_actions(self, obs, actions) -> torch.Tensor:
        """log pi_L(a | s, c) for every option: obs (B, D), actions (B, m) -> (B, K)."""
        mean, log_std = self.means(obs), self.log_stds()
        z = (actions[:, None, :] - mean) * torch.exp(-log_std)
        return (-0.5 * z.square() - log_std - 0.5 * math.log(2 * math.pi)).sum(-1)

    def log_prob_action(self, obs, c, actions) -> torch.Tensor:
        """log pi_L(a | s, c): (B,)."""
        return self.log_prob_actions(obs, actions).gather(1, c[:, None])[:, 0]

    def action_entropy(self, c) -> torch.Tensor:
        """Entropy of pi_L(. | s, c) (state-independent std): (B,)."""
        return (0.5 + 0.5 * math.log(2 * math.pi) + self.log_stds()[c]).sum(-1)

    # -- critic --------------------------------------------------------------------------
    def values(self, obs: torch.Tensor) -> torch.Tensor:
        """V(s, c) for every option: (B, K)."""
        return self.critic(self._check(obs))[..., 0].T

    # -- the PPO update's pass -----------------------------------------------------------
    def ppo_terms(self, obs: torch.Tensor, prev: torch.Tensor, c: torch.Tensor,
                  actions: torch.Tensor):
        """What option-PPO needs of a minibatch, in one pass over the three ensembles:
        ``(log pi_H(. | s, c') (B, K), log pi_L(a | s, c) (B,), V(s, .) (B, K))``.

        obs (B, D), prev (B,) in 0..K, c (B,) in 0..K-1, actions (B, m).  Equal to
        ``log_trans(obs)[arange, prev]``, ``log_prob_action(obs, c, actions)`` and
        ``values(obs)``: the hidden layers of ``pi_H``, ``pi_L`` and ``V`` run as one batched
        ensemble (members side by side), and only the rows and options asked for are
        normalised and scored.
        """
        B = len(self._check(obs))
        nets = (self.high, self.low, self.critic)
        sizes = [n.n for n in nets]
        h = obs.unsqueeze(0).expand(sum(sizes), -1, -1)
        for i in range(len(self.high.weights) - 1):
            h = torch.baddbmm(torch.cat([n.biases[i] for n in nets]), h,
                              torch.cat([n.weights[i] for n in nets])).relu()
        hi, lo, v = (torch.baddbmm(n.biases[-1], x, n.weights[-1])
                     for n, x in zip(nets, h.split(sizes)))
        rows = torch.arange(B)
        log_trans = hi.transpose(0, 1)[rows, prev].log_softmax(-1)    # (B, K)
        mean = lo.transpose(0, 1)[rows, c].clamp(-MEAN_BOUND, MEAN_BOUND)
        log_std = self.log_stds()[c]
        z = (actions - mean) * torch.exp(-log_std)
        log_prob = (-0.5 * z.square() - log_std - 0.5 * math.log(2 * math.pi)).sum(-1)
        return log_trans, log_prob, v[..., 0].T

    # -- acting --------------------------------------------------------------------------
    @torch.no_grad()
    def act(self, obs: torch.Tensor, prev: torch.Tensor, deterministic: bool = False,
            generator: torch.Generator | None = None):
        """``(c, a)``: options (B,) and normalised actions (B, m) (not clipped).

        ``deterministic`` takes the most likely option and the mean action (the codes'
        ``fixed=True``).
        """
        lt = self.log_trans(obs)[torch.arange(len(obs)), prev]        # (B, K)
        if deterministic:
            c = lt.argmax(-1)
        else:
            c = torch.multinomial(lt.exp(), 1, generator=generator)[:, 0]
        mean = self.means(obs)[torch.arange(len(obs)), c]
        if deterministic:
            return c, mean
        noise = torch.randn(mean.shape, generator=generator)
        return c, mean + self.log_stds()[c].exp() * noise

    @torch.no_grad()
    def demo_log_probs(self, obs: torch.Tensor, actions: torch.Tensor):
        """``(log_trans (N, T, K+1, K), log_emit (N, T, K))`` of demos obs (N, T, D), actions
        (N, T, m): the inputs of :func:`viterbi` and :func:`forward_backward`."""
        N, T = actions.shape[:2]
        o = obs.reshape(N * T, -1)
        lt = self.log_trans(o).reshape(N, T, self.K + 1, self.K)
        le = self.log_prob_actions(o, actions.reshape(N * T, -1)).reshape(N, T, self.K)
        return lt, le


def _check_lattice(log_trans: torch.Tensor, log_emit: torch.Tensor) -> tuple[int, int, int]:
    if log_emit.ndim != 3:
        raise ValueError(f"log_emit must have shape (N, T, K), got {tuple(log_emit.shape)}")
    N, T, K = log_emit.shape
    if tuple(log_trans.shape) != (N, T, K + 1, K):
        raise ValueError(f"log_trans must have shape (N, T, K+1, K) = {(N, T, K + 1, K)}, "
                         f"got {tuple(log_trans.shape)}")
    if T < 1:
        raise ValueError("demonstrations need at least one step")
    return N, T, K


@torch.no_grad()
def viterbi(log_trans: torch.Tensor, log_emit: torch.Tensor):
    """Most likely option paths: ``(paths (N, T) long, log_prob (N,))``.

    log_trans: (N, T, K+1, K), ``log pi_H(c_t = j | s_t, c_{t-1} = i)`` with row ``K`` the start
    symbol (used at ``t = 0`` only); log_emit: (N, T, K), ``log pi_L(a_t | s_t, c_t = j)``.
    ``delta_0(j) = lt[0, K, j] + le[0, j]``, ``delta_t(j) = max_i delta_{t-1}(i) + lt[t, i, j]
    + le[t, j]``, then backtracking (ties go to the lowest option index).
    """
    N, T, K = _check_lattice(log_trans, log_emit)
    delta = log_trans[:, 0, K] + log_emit[:, 0]                       # (N, K)
    back = torch.zeros(N, T, K, dtype=torch.long)
    for t in range(1, T):
        scores = delta[:, :, None] + log_trans[:, t, :K]              # (N, K_prev, K)
        delta, back[:, t] = scores.max(dim=1)
        delta = delta + log_emit[:, t]
    log_prob, last = delta.max(dim=1)
    paths = torch.empty(N, T, dtype=torch.long)
    paths[:, -1] = last
    for t in range(T - 1, 0, -1):
        paths[:, t - 1] = back[:, t].gather(1, paths[:, t:t + 1])[:, 0]
    return paths, log_prob


@torch.no_grad()
def forward_backward(log_trans: torch.Tensor, log_emit: torch.Tensor):
    """Posterior option marginals: ``(log_marginals (N, T, K), log_likelihood (N,))``.

    Same lattice as :func:`viterbi`; ``log_alpha_t(j) = logsumexp_i(log_alpha_{t-1}(i) +
    lt[t, i, j]) + le[t, j]``, ``log_beta_t(i) = logsumexp_j(lt[t+1, i, j] + le[t+1, j] +
    log_beta_{t+1}(j))``; marginals ``alpha beta / p`` (each row sums to 1).
    """
    N, T, K = _check_lattice(log_trans, log_emit)
    log_alpha = torch.empty(N, T, K)
    log_alpha[:, 0] = log_trans[:, 0, K] + log_emit[:, 0]
    for t in range(1, T):
        log_alpha[:, t] = torch.logsumexp(log_alpha[:, t - 1, :, None] + log_trans[:, t, :K],
                                          dim=1) + log_emit[:, t]
    log_beta = torch.zeros(N, T, K)
    for t in range(T - 2, -1, -1):
        log_beta[:, t] = torch.logsumexp(
            log_trans[:, t + 1, :K] + (log_emit[:, t + 1] + log_beta[:, t + 1])[:, None, :], dim=2)
    log_lik = torch.logsumexp(log_alpha[:, -1], dim=1)
    return log_alpha + log_beta - log_lik[:, None, None], log_lik


@torch.no_grad()
def infer_options(policy: OptionPolicy, obs: np.ndarray | torch.Tensor,
                  actions: np.ndarray | torch.Tensor, method: str = "viterbi") -> torch.Tensor:
    """Expert options (N, T+1) (column 0 = start symbol K) under the current ``policy``.

    obs: (N, T, D) policy inputs of the demo steps; actions: (N, T, m) normalised actions.
    ``method="viterbi"``: the jointly most likely path (hard EM, both codes);
    ``"posterior"``: the most likely option of each step under the forward-backward marginals.
    """
    if method not in INFERENCE:
        raise ValueError(f"method must be one of {INFERENCE}, got {method!r}")
    obs = torch.as_tensor(obs, dtype=torch.float32)
    actions = torch.as_tensor(actions, dtype=torch.float32)
    if obs.ndim != 3 or actions.ndim != 3 or obs.shape[:2] != actions.shape[:2]:
        raise ValueError(f"obs (N, T, D) and actions (N, T, m) must share N and T, got "
                         f"{tuple(obs.shape)} and {tuple(actions.shape)}")
    lt, le = policy.demo_log_probs(obs, actions)
    if method == "viterbi":
        paths = viterbi(lt, le)[0]
    else:
        paths = forward_backward(lt, le)[0].argmax(-1)
    start = torch.full((len(paths), 1), policy.K, dtype=torch.long)
    return torch.cat([start, paths], dim=1)
