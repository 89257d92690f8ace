"""Logic-CRL: SAC-Lagrangian on the product MDP with constraint redistribution (paper IV-C).

One algorithm, top to bottom (CleanRL's ``sac_continuous_action.py`` layout): the config, the
networks (``Actor``; ``Critics`` = twin reward critics and the cost critic as one batched
module), the ``Policy`` (actor + the DFA + the input layout; sample, save, load), the rollout
runner over a batch of envs, the update step, and ``train``.

SAC (Haarnoja et al. 2018): twin critics with target networks, tanh-squashed Gaussian actor,
automatic entropy temperature.  SAC-Lag (Ha et al. 2021): a cost critic ``Q_C`` and a multiplier
``lambda >= 0``; the actor maximises ``min(Q1, Q2) - lambda Q_C - ent * log pi`` (Eq. 12 with the
step costs of Eq. 11), lambda is moved by the measured violation ``mean C'(xi) - d``
(``lagrange``).

Choices the paper leaves open, pinned here:

- **Constants.**  ``alpha = 0.5`` (Eq. 10 mix), ``Upsilon = 1`` (robustness cap, about the scale of
  the navigation features), ``eps = 0.5`` and ``N_xi = 10`` (IV-C: ``d = 0.025``, i.e. at most
  ``eps / N_xi = 5%`` violating trajectories are tolerated by the dual).
- **What lambda compares with d.**  Every step of a trajectory carries ``C'(xi)`` (Eq. 11), so the
  per-step constraint of Eq. (12) is ``E[C'(xi)] <= d``.  The multiplier update uses the mean
  ``C'(xi)`` of the trajectories the current policy just finished (a batch of ``num_envs``), not
  a critic estimate: it is unbiased and on the same scale as d for any discount.  ILCL-Delay
  (``delay=True``) changes only the step costs the critic learns from; its lambda sees the same
  measured ``C'(xi)``.
- **Cost critic.**  One head (no twin), TD target ``c + gamma_c (1 - done) Q_C'(s', a')`` with
  ``gamma_c = gamma = 0.99``: discounted like the reward so the actor trades the two on the same
  horizon; ``Q_C(s_t, a_t) ~ C'(xi) (1 - gamma^(T-t)) / (1 - gamma)``.
- **Finite horizon, time feature.**  The PCMDP has a fixed horizon T and no termination.  The
  network input is ``[s, onehot(q), t/T]``: with the normalised time the augmented state
  ``(s, q, t)`` is Markov for a finite-horizon policy (paper IV-C note), so the end of the horizon
  is a true terminal of that MDP and the critics do not bootstrap at the last step.  With
  ``time_feature=False`` the time limit is treated as a truncation (bootstrap at the last step),
  as infinite-horizon SAC does.
- **Multiplier update.**  ``lagrangian="pid"`` (default, Stooke et al. 2020) or ``"gradient"``
  (projected dual ascent) or ``"none"`` (unconstrained SAC, the baseline; no cost critic).
- **Replay initialisation** (IV-C, last paragraph).  ``demos`` (expert trajectories) and
  ``feasible`` (earlier trajectories; only those satisfying ``phi`` are kept) are relabelled with
  ``phi``'s DFA states and costs and stored in slots that are never overwritten.  Beyond the
  paper's initialisation, a share ``demo_ratio`` of every batch is drawn from these slots (as
  RLPD / DDPGfD do): with uniform replay the 20 demonstrations drown among the policy's own
  trajectories within a few thousand steps and learning the constrained detour was too slow.
- **Actions.**  The actor, the critics and the replay work with normalised actions in
  ``[-1, 1]^m`` (env action = ``scale * y + bias``); the entropy is that of the normalised action,
  target ``-m``.  Expert actions are normalised (and clipped to the bounds) when stored.
- **Sizes, update ratio, threads** (measured on 2 cores, ``benchmarks/sac.py``): see the
  defaults of ``CRLConfig``.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import gymnasium as gym
import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F
from tqdm.auto import tqdm

from ..logic import Formula, parse, robustness, to_dfa
from .buffer import TrajectoryBuffer
from .costs import cost_threshold
from .episodes import Episodes
from .lagrange import make_lagrange

__all__ = ["CRLConfig", "Actor", "Critics", "Policy", "Rollouts", "train", "sample_trajectories",
           "make_vector_env"]

log = logging.getLogger(__name__)


@dataclass
class CRLConfig:
    """Hyper-parameters of Logic-CRL (SAC-Lag).  Paper values where the paper gives them."""

    total_steps: int = 60_000
    """Environment steps of training (all envs together)."""
    time_limit: float | None = None
    """Stop training after this many seconds (None: no limit)."""
    num_envs: int = 8
    """Envs stepped together (a manual batch; one trajectory each per rollout)."""
    hidden: int = 64
    """Width of the two hidden layers of actor and critics."""
    batch_size: int = 256
    """Transitions per gradient step."""
    utd: float = 0.6
    """Gradient steps per env step; 0.6 chosen by measurement (40k steps fit the 3-min budget;
    0.5/0.7 worse)."""
    gamma: float = 0.99
    """Reward discount."""
    cost_gamma: float = 0.99
    """Cost discount of the cost critic."""
    tau: float = 0.005
    """Polyak factor of the target critics."""
    actor_lr: float = 4e-3
    """Adam learning rate of the actor; 4e-3 chosen by measurement on GT1
    (1e-3..3e-3 learned slower)."""
    critic_lr: float = 4e-3
    """Adam learning rate of the critics; 4e-3 chosen by measurement (as actor_lr)."""
    ent_lr: float = 3e-4
    """Adam learning rate of the log entropy temperature."""
    ent_init: float = 0.1
    """Initial entropy temperature."""
    target_entropy: float | None = None
    """Entropy target (None: -action_dim)."""
    learning_starts: int = 1000
    """Env steps with uniform random actions before the first gradient step."""
    buffer_size: int = 1_000_000
    """Replay capacity in transitions (rounded down to whole trajectories)."""
    demo_ratio: float = 0.25
    """Share of every batch from the expert/feasible slots (0: uniform); 0.25 by measurement
    (0.1, 0.5 worse)."""
    alpha: float = 0.5
    """Eq. (10): weight of the binary violation in the dense cost C' (paper: in [0, 1])."""
    upsilon: float = 1.0
    """Eq. (10): cap Upsilon of the negative robustness."""
    eps: float = 0.5
    """IV-C: d = eps * alpha / N_xi, eps < 1."""
    n_xi: int = 10
    """IV-C: N_xi, trajectories per evaluation of the policy."""
    lagrangian: str = "pid"
    """Multiplier update: "pid" (Stooke et al. 2020), "gradient" (dual ascent) or "none"."""
    lambda_init: float = 0.0
    """Initial multiplier."""
    lambda_lr: float = 0.5
    """Dual ascent step ("gradient")."""
    pid_kp: float = 1.0
    """PID proportional gain."""
    pid_ki: float = 0.1
    """PID integral gain."""
    pid_kd: float = 0.0
    """PID derivative gain."""
    delay: bool = False
    """ILCL-Delay ablation: charge C'(xi) at the last step only instead of Eq. (11)."""
    time_feature: bool = True
    """Append t/T to the network input (finite-horizon PCMDP)."""
    torch_threads: int | None = 1
    """torch intra-op threads in training (None: as is); 1 by measurement
    (2 threads: 6x slower updates)."""
    progress: bool = True
    """Show the tqdm bar (return, cost, lambda, VR)."""

    def __post_init__(self):
        if self.lagrangian not in ("pid", "gradient", "none"):
            raise ValueError(
                f"lagrangian must be 'pid', 'gradient' or 'none', got {self.lagrangian!r}")
        for name in ("total_steps", "num_envs", "hidden", "batch_size", "n_xi"):
            if int(getattr(self, name)) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")
        if self.utd < 0:
            raise ValueError(f"utd must be >= 0, got {self.utd}")


# -- networks ----------------------------------------------------------------------------
LOG_STD_MIN, LOG_STD_MAX = -5.0, 2.0


class Actor(nn.Module):
    """Tanh-squashed Gaussian policy: obs (B, D) -> action in [low, high] (B, m)."""

    def __init__(self, obs_dim: int, act_dim: int, hidden: int, low, high):
        super().__init__()
        self.net = nn.Sequential(nn.Linear(obs_dim, hidden), nn.ReLU(),
                                 nn.Linear(hidden, hidden), nn.ReLU(),
                                 nn.Linear(hidden, 2 * act_dim))
        low = torch.as_tensor(np.asarray(low, dtype=np.float32))
        high = torch.as_tensor(np.asarray(high, dtype=np.float32))
        self.register_buffer("scale", (high - low) / 2)
        self.register_buffer("bias", (high + low) / 2)
        self.act_dim = act_dim

    def forward(self, obs):
        mean, log_std = self.net(obs).chunk(2, dim=-1)
        log_std = LOG_STD_MIN + 0.5 * (LOG_STD_MAX - LOG_STD_MIN) * (torch.tanh(log_std) + 1)
        return mean, log_std

    def sample(self, obs):
        """Reparameterised *normalised* action y in [-1, 1]^m (B, m) and its log-density (B,)."""
        mean, log_std = self(obs)
        noise = torch.randn_like(mean)
        x = mean + log_std.exp() * noise
        y = torch.tanh(x)
        # log N(x) - log |dy/dx|, with log(1 - tanh^2 x) = 2 (log 2 - x - softplus(-2x)).  The
        # density is that of the normalised action y in [-1, 1]^m (as SB3): the entropy target
        # -m is then reachable whatever the action bounds (with the env's bounds, e.g. +-0.15,
        # the largest entropy would be below -m and the temperature would grow without end).
        logp = (-0.5 * noise.square() - log_std - 0.5 * math.log(2 * math.pi)
                - 2.0 * (math.log(2.0) - x - F.softplus(-2.0 * x))).sum(-1)
        return y, logp

    def deterministic(self, obs):
        """Mean action, normalised (B, m)."""
        mean, _ = self(obs)
        return torch.tanh(mean)

    def to_env(self, y):
        """Env action of a normalised action."""
        return y * self.scale + self.bias


class Critics(nn.Module):
    """``n`` independent MLP critics as one batched module: x (B, in) -> (n, B).

    Weights have a leading ensemble dim and each layer is one ``baddbmm``; heads 0 and 1 are the
    twin reward critics, head 2 (if n = 3) the cost critic.
    """

    def __init__(self, in_dim: int, hidden: int, n: int):
        super().__init__()
        self.n = n

        def layer(fan_in, fan_out):
            bound = 1.0 / math.sqrt(fan_in)      # nn.Linear's default init
            w = nn.Parameter(torch.empty(n, fan_in, fan_out).uniform_(-bound, bound))
            b = nn.Parameter(torch.empty(n, 1, fan_out).uniform_(-bound, bound))
            return w, b

        self.w1, self.b1 = layer(in_dim, hidden)
        self.w2, self.b2 = layer(hidden, hidden)
        self.w3, self.b3 = layer(hidden, 1)

    def forward(self, x, params=None):
        w1, b1, w2, b2, w3, b3 = params if params is not None else (
            self.w1, self.b1, self.w2, self.b2, self.w3, self.b3)
        h = torch.baddbmm(b1, x.unsqueeze(0).expand(self.n, -1, -1), w1).relu_()
        h = torch.baddbmm(b2, h, w2).relu_()
        return torch.baddbmm(b3, h, w3).squeeze(-1)


# -- policy ------------------------------------------------------------------------------
@dataclass
class Rollouts(Episodes):
    """Episodes of a policy (states, actions, rewards) with q (N, T+1), the DFA states of the
    policy's formula, and rho (N,), its robustness."""

    q: np.ndarray
    rho: np.ndarray


class Policy:
    """A trained Logic-CRL policy: the actor, its formula (DFA) and its input layout.

    Input of the actor: ``[s, onehot(q), t/T]`` (time only if ``time_feature``), float32.
    ``history`` holds the training curves (dict of arrays, one entry per rollout batch).
    """

    def __init__(self, actor: Actor, phi: Formula, state_dim: int, time_feature: bool,
                 env_id: str | None = None, env_kwargs: dict | None = None,
                 config: dict | None = None, history: dict | None = None):
        self.actor = actor.eval()
        self.phi = phi
        self.dfa = to_dfa(phi)
        self.state_dim = int(state_dim)
        self.time_feature = bool(time_feature)
        self.env_id = env_id
        self.env_kwargs = dict(env_kwargs or {})
        self.config = dict(config or {})
        self.history = history or {}

    @property
    def obs_dim(self) -> int:
        return self.state_dim + self.dfa.n_states + int(self.time_feature)

    def inputs(self, states, q, t_frac) -> torch.Tensor:
        """Actor inputs (N, D) from states (N, k), DFA states (N,), time fractions (N,)."""
        states = np.asarray(states, dtype=np.float32)
        out = torch.zeros(states.shape[0], self.obs_dim)
        o = out.numpy()
        o[:, : self.state_dim] = states
        o[np.arange(len(o)), self.state_dim + np.asarray(q)] = 1.0
        if self.time_feature:
            o[:, -1] = t_frac
        return out

    @torch.no_grad()
    def act(self, obs: torch.Tensor, deterministic: bool = True) -> np.ndarray:
        """Actions (N, m) for actor inputs (N, D)."""
        y = self.actor.deterministic(obs) if deterministic else self.actor.sample(obs)[0]
        return self.actor.to_env(y).numpy()

    def sample(self, n: int, seed: int = 0, deterministic: bool = True,
               env_id: str | None = None, num_envs: int = 10, **env_kwargs) -> Rollouts:
        """``n`` trajectories of this policy (see :func:`sample_trajectories`)."""
        return sample_trajectories(self, n, seed=seed, deterministic=deterministic,
                                   env_id=env_id, num_envs=num_envs, **env_kwargs)

    def save(self, path) -> None:
        """Write the actor and everything needed to rebuild the policy to ``path`` (torch file)."""
        actor = self.actor
        torch.save({
            "actor": actor.state_dict(),
            "obs_dim": self.obs_dim, "act_dim": actor.act_dim,
            "hidden": actor.net[0].out_features,
            "low": (actor.bias - actor.scale).tolist(), "high": (actor.bias + actor.scale).tolist(),
            "phi": str(self.phi), "state_dim": self.state_dim, "time_feature": self.time_feature,
            "env_id": self.env_id, "env_kwargs": self.env_kwargs, "config": self.config,
            "history": {k: np.asarray(v).tolist() for k, v in self.history.items()},
        }, Path(path))

    @classmethod
    def load(cls, path) -> "Policy":
        """The policy saved by :meth:`save`."""
        d = torch.load(Path(path), map_location="cpu", weights_only=True)
        actor = Actor(d["obs_dim"], d["act_dim"], d["hidden"], d["low"], d["high"])
        actor.load_state_dict(d["actor"])
        return cls(actor, parse(d["phi"]), d["state_dim"], d["time_feature"], d["env_id"],
                   d["env_kwargs"], d["config"],
                   {k: np.asarray(v) for k, v in d["history"].items()})


# -- rollouts over a batch of envs -------------------------------------------------------
def make_vector_env(env_id: str, phi: Formula, num_envs: int, **env_kwargs):
    """``ProductVectorEnv(SyncVectorEnv([...]), phi)`` with autoreset disabled
    (we reset every T)."""
    from ..envs import register_envs
    from ..envs.product import ProductVectorEnv

    register_envs()
    fns = [lambda: gym.make(env_id, **env_kwargs) for _ in range(num_envs)]
    venv = gym.vector.SyncVectorEnv(fns, autoreset_mode=gym.vector.AutoresetMode.DISABLED)
    return ProductVectorEnv(venv, phi)


def _horizon(venv) -> int:
    env = venv.env.envs[0]
    T = getattr(env.unwrapped, "horizon", None)
    if T is None and env.spec is not None:
        T = env.spec.max_episode_steps
    if not T:
        raise ValueError("Logic-CRL needs a fixed-horizon env: the env has neither a `horizon` "
                         "attribute nor spec.max_episode_steps")
    return int(T)


class _Runner:
    """Steps a ProductVectorEnv for whole fixed-horizon episodes into preallocated arrays."""

    def __init__(self, venv, time_feature: bool):
        self.venv = venv
        self.N = venv.num_envs
        self.T = _horizon(venv)
        self.k = venv.env.single_observation_space.shape[0]
        self.m = venv.single_action_space.shape[0]
        self.n_q = venv.dfa.n_states
        self.D = self.k + self.n_q + int(time_feature)
        self.time_feature = time_feature
        self.states = np.zeros((self.N, self.T + 1, self.k))
        self.actions = np.zeros((self.N, self.T, self.m))
        self.rewards = np.zeros((self.N, self.T))
        self.q = np.zeros((self.N, self.T + 1), dtype=np.int64)
        self.obs = torch.zeros(self.N, self.D)
        self._obs_np = self.obs.numpy()
        self._seeded = False

    def _observe(self, pobs, t):
        self.states[:, t] = pobs[:, : self.k]
        self.q[:, t] = np.argmax(pobs[:, self.k:], axis=1)
        self._obs_np[:, : self.k + self.n_q] = pobs
        if self.time_feature:
            self._obs_np[:, -1] = t / self.T

    def run(self, act: Callable[[torch.Tensor], np.ndarray], seed: int | None = None,
            per_step: Callable[[], None] | None = None):
        """One episode per env; ``act(obs (N, D)) -> (N, m)``; ``per_step()`` after every step."""
        pobs, _ = self.venv.reset(seed=seed if not self._seeded else None)
        self._seeded = True
        self._observe(pobs, 0)
        for t in range(self.T):
            a = act(self.obs)
            self.actions[:, t] = a
            pobs, r, term, trunc, _ = self.venv.step(a)
            if np.any(term) or (t < self.T - 1 and np.any(trunc)):
                raise ValueError(f"Logic-CRL needs fixed-horizon episodes of T={self.T} steps; "
                                 f"an env ended at step {t + 1}")
            self.rewards[:, t] = r
            self._observe(pobs, t + 1)
            if per_step is not None:
                per_step()
        return self.states, self.actions, self.rewards, self.q


def sample_trajectories(policy: Policy, n: int, seed: int = 0, deterministic: bool = True,
                        env_id: str | None = None, num_envs: int = 10,
                        **env_kwargs) -> Rollouts:
    """``n`` trajectories of ``policy`` in ``env_id`` (default: the env it was trained in).

    ``env_kwargs`` override the training env's arguments (e.g. ``split="test"``).  The env
    batch is reset with ``seed`` once, so the result is reproducible.  ``deterministic`` uses
    the mean action.
    """
    if n < 1:
        raise ValueError(f"n must be >= 1, got {n}")
    env_id = env_id or policy.env_id
    if env_id is None:
        raise ValueError("the policy has no env_id; pass env_id=")
    kwargs = {**policy.env_kwargs, **env_kwargs}
    num_envs = min(num_envs, n)
    venv = make_vector_env(env_id, policy.phi, num_envs, **kwargs)
    runner = _Runner(venv, policy.time_feature)
    if runner.k != policy.state_dim:
        raise ValueError(f"env {env_id} has state dim {runner.k}, the policy {policy.state_dim}")
    out = []
    for b in range(math.ceil(n / num_envs)):
        s, a, r, q = runner.run(lambda o: policy.act(o, deterministic), seed=seed)
        out.append((s.copy(), a.copy(), r.copy(), q.copy()))
    venv.close()
    s, a, r, q = (np.concatenate(x)[:n] for x in zip(*out))
    return Rollouts(s, a, r, q, np.atleast_1d(robustness(policy.phi, s)))


# -- training ----------------------------------------------------------------------------
def _as_trajectories(data, name: str, k: int, T: int, m: int):
    """(states, actions, rewards) arrays of a Demos-like object / Rollouts / list of them."""
    if data is None:
        return None
    items = data if isinstance(data, (list, tuple)) else [data]
    parts = []
    for item in items:
        try:
            s, a, r = item.states, item.actions, item.rewards
        except AttributeError:
            raise TypeError(f"{name} must have .states, .actions and .rewards (e.g. "
                            f"load_demos(task)), got {type(item).__name__}") from None
        s, a, r = np.asarray(s, float), np.asarray(a, float), np.asarray(r, float)
        if s.ndim != 3 or s.shape[1:] != (T + 1, k) or a.shape != (len(s), T, m) \
                or r.shape != (len(s), T):
            raise ValueError(f"{name}: expected states (N, {T + 1}, {k}), actions (N, {T}, {m}), "
                             f"rewards (N, {T}) for this env; got {s.shape}, {a.shape}, {r.shape}")
        parts.append((s, a, r))
    return tuple(np.concatenate(x) for x in zip(*parts))


def train(env_id: str, phi: Formula, config: CRLConfig | None = None, demos=None, feasible=None,
          seed: int = 0, env_kwargs: dict | None = None,
          callback: Callable[[dict], Any] | None = None) -> Policy:
    """Train a Logic-CRL policy under constraint ``phi`` in ``env_id``; returns the ``Policy``.

    ``demos``: expert trajectories (``load_demos(task)``, or anything with ``.states`` (N, T+1, k),
    ``.actions`` (N, T, m), ``.rewards`` (N, T)); ``feasible``: earlier trajectories, of which
    those satisfying ``phi`` are kept.  Both are relabelled with ``phi`` and stored permanently in
    the replay.  ``callback(stats)`` is called after every rollout batch with the entries of
    ``Policy.history`` and ``stats["policy"]``, the current policy (sharing the live actor; it is
    put in eval mode); a true return value stops training.
    """
    config = config or CRLConfig()
    if not isinstance(phi, Formula):
        raise TypeError(f"phi must be a pTLTL Formula, got {type(phi).__name__}")
    env_kwargs = dict(env_kwargs or {})
    old_threads = torch.get_num_threads()
    if config.torch_threads:
        torch.set_num_threads(config.torch_threads)
    try:
        return _train(env_id, phi, config, demos, feasible, seed, env_kwargs, callback)
    finally:
        torch.set_num_threads(old_threads)


def _train(env_id, phi, cfg: CRLConfig, demos, feasible, seed, env_kwargs, callback):
    torch.manual_seed(seed)
    np.random.seed(seed)
    venv = make_vector_env(env_id, phi, cfg.num_envs, **env_kwargs)
    runner = _Runner(venv, cfg.time_feature)
    N, T, k, m, D = runner.N, runner.T, runner.k, runner.m, runner.D
    space = venv.single_action_space
    low, high = space.low.astype(np.float32), space.high.astype(np.float32)
    if not (np.isfinite(low).all() and np.isfinite(high).all()):
        raise ValueError("Logic-CRL needs a bounded Box action space")
    constrained = cfg.lagrangian != "none"

    # replay of whole trajectories in the product space, expert + feasible first (IV-C)
    capacity = max(cfg.buffer_size // T, 4 * N)
    buf = TrajectoryBuffer(capacity, T, k, m, phi, cfg.alpha, cfg.upsilon, cfg.delay,
                           cfg.time_feature, cfg.batch_size, seed, cfg.demo_ratio)
    # the replay and the critics see normalised actions in [-1, 1] (env actions are clipped)
    centre, half = (high + low) / 2.0, (high - low) / 2.0

    def to_unit(a):
        return np.clip((a - centre) / half, -1.0, 1.0)

    expert = _as_trajectories(demos, "demos", k, T, m)
    if expert is not None:
        buf.add(expert[0], to_unit(expert[1]), expert[2], persistent=True)
    earlier = _as_trajectories(feasible, "feasible", k, T, m)
    if earlier is not None:
        ok = np.atleast_1d(robustness(phi, earlier[0])) > 0
        if ok.any():
            buf.add(earlier[0][ok], to_unit(earlier[1][ok]), earlier[2][ok], persistent=True)

    # networks
    actor = Actor(D, m, cfg.hidden, low, high)
    n_heads = 3 if constrained else 2
    critics = Critics(D + m, cfg.hidden, n_heads)
    target = Critics(D + m, cfg.hidden, n_heads)
    target.load_state_dict(critics.state_dict())
    for p in target.parameters():
        p.requires_grad_(False)
    critic_params, target_params = list(critics.parameters()), list(target.parameters())
    critic_opt = torch.optim.Adam(critic_params, lr=cfg.critic_lr, fused=True)
    actor_opt = torch.optim.Adam(actor.parameters(), lr=cfg.actor_lr, fused=True)
    log_ent = torch.tensor([math.log(cfg.ent_init)], requires_grad=True)
    ent_opt = torch.optim.Adam([log_ent], lr=cfg.ent_lr, fused=True)
    target_entropy = -float(m) if cfg.target_entropy is None else float(cfg.target_entropy)
    d = cost_threshold(cfg.eps, cfg.alpha, cfg.n_xi)                     # d of IV-C
    lagrange = make_lagrange(cfg.lagrangian, d, lr=cfg.lambda_lr, init=cfg.lambda_init,
                             kp=cfg.pid_kp, ki=cfg.pid_ki, kd=cfg.pid_kd) if constrained else None
    x_in = torch.zeros(cfg.batch_size, D + m)
    xn_in = torch.zeros(cfg.batch_size, D + m)
    state = {"lam": lagrange.value if constrained else 0.0, "ent": cfg.ent_init,
             "updates": 0, "pending": 0.0, "q_loss": float("nan")}

    def update():
        obs, act, rew, cost, nobs, done = buf.sample()
        ent = state["ent"]
        notdone = 1.0 - done
        # critic targets: twin min minus entropy for R, plain TD for the cost
        with torch.no_grad():
            na, nlogp = actor.sample(nobs)
            xn_in[:, :D] = nobs
            xn_in[:, D:] = na
            qt = target(xn_in)
            y = rew + cfg.gamma * notdone * (torch.minimum(qt[0], qt[1]) - ent * nlogp)
            if constrained:
                yc = cost + cfg.cost_gamma * notdone * qt[2]     # Eq. (11) step costs
                targets = torch.stack([y, y, yc])
            else:
                targets = torch.stack([y, y])
        x_in[:, :D] = obs
        x_in[:, D:] = act
        q = critics(x_in)
        q_loss = (q - targets).square().mean(1).sum()    # sum of the heads' MSEs, one op chain
        critic_opt.zero_grad(set_to_none=True)
        q_loss.backward()
        critic_opt.step()
        # actor: max  min(Q1, Q2) - lambda Q_C - ent log pi   (Eq. 12); critic weights detached
        a, logp = actor.sample(obs)
        qa = critics(torch.cat([obs, a], 1), [p.detach() for p in critic_params])
        actor_loss = ent * logp - torch.minimum(qa[0], qa[1])
        if constrained:
            actor_loss = actor_loss + state["lam"] * qa[2]
        actor_loss = actor_loss.mean()
        # entropy temperature (its loss sees logp detached: one backward for both, grads apart)
        ent_loss = -(log_ent * (logp.detach().mean() + target_entropy)).sum()
        actor_opt.zero_grad(set_to_none=True)
        ent_opt.zero_grad(set_to_none=True)
        (actor_loss + ent_loss).backward()
        actor_opt.step()
        ent_opt.step()
        state["ent"] = float(log_ent.detach().exp())
        with torch.no_grad():
            torch._foreach_lerp_(target_params, critic_params, cfg.tau)
        state["updates"] += 1

    steps = 0

    def per_step():
        nonlocal steps
        steps += N
        if steps >= cfg.learning_starts and buf.size > 0:
            state["pending"] += cfg.utd * N
            while state["pending"] >= 1.0:
                update()
                state["pending"] -= 1.0

    def act(obs):
        if steps < cfg.learning_starts:
            return np.random.uniform(low, high, size=(N, m))
        with torch.no_grad():
            return actor.to_env(actor.sample(obs)[0]).numpy()

    hist: dict[str, list] = {k_: [] for k_ in ("step", "time", "return", "cost", "vr", "lambda",
                                                 "ent", "updates")}
    t0 = time.perf_counter()
    bar = tqdm(total=cfg.total_steps, disable=not cfg.progress, desc="Logic-CRL", unit="step")
    first = True
    while steps < cfg.total_steps:
        if cfg.time_limit is not None and time.perf_counter() - t0 > cfg.time_limit:
            log.info("time limit %.0fs reached after %d steps", cfg.time_limit, steps)
            break
        s, a, r, _ = runner.run(act, seed=seed if first else None, per_step=per_step)
        first = False
        traj_cost = buf.add(s, to_unit(a), r)                 # Eq. (10) + (11), relabelled q
        jc = float(traj_cost.mean())
        vr = float(100.0 * np.mean(buf.rho[buf.last_rows] <= 0.0))
        if constrained:
            state["lam"] = lagrange.update(jc)                # lambda <- violation of E[C'] <= d
        stats = {"step": steps, "time": time.perf_counter() - t0,
                 "return": float(r.sum(1).mean()), "cost": jc, "vr": vr,
                 "lambda": state["lam"], "ent": state["ent"], "updates": state["updates"]}
        for key, v in stats.items():
            hist[key].append(v)
        bar.update(min(N * T, cfg.total_steps - bar.n))
        bar.set_postfix(ret=f"{stats['return']:.2f}", cost=f"{jc:.3f}", lam=f"{state['lam']:.3f}",
                        VR=f"{vr:.0f}%")
        if callback is not None and callback({**stats, "policy": Policy(
                actor, phi, k, cfg.time_feature, env_id, env_kwargs)}):
            log.info("stopped by the callback after %d steps", steps)
            actor.train()
            break
        actor.train()
    bar.close()
    venv.close()
    log.info("Logic-CRL: %d env steps, %d updates in %.1fs", steps, state["updates"],
             time.perf_counter() - t0)
    config = dataclasses.asdict(cfg)
    return Policy(actor, phi, k, cfg.time_feature, env_id, env_kwargs, config,
                  {key: np.asarray(v) for key, v in hist.items()})
