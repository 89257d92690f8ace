"""The rollout layer every agent of ``ilcl_lite.rl`` steps its envs with (SAC-Lag, PPO, option-PPO).

- :func:`make_vector_env` -- ``num_envs`` copies of a registered env as one ``SyncVectorEnv``
  with autoreset disabled (the runner resets every T), wrapped in the product env of a formula
  when ``phi`` is given (``ProductVectorEnv``: the DFA state rides along with the state).
- :func:`horizon_of` -- the fixed horizon T of an env.
- :class:`ActionScaler` -- normalised actions ``y in [-1, 1]^m`` <-> env actions of a bounded
  ``Box``: ``env = scale * clip(y, -1, 1) + bias``.
- :class:`EpisodeRunner` -- whole fixed-horizon episodes of a vector env into preallocated arrays:
  ``run(act)`` for one batch, or ``reset`` + ``step`` per step when several runners go in
  lockstep (the members of an ensemble, one runner each).  A batch of episodes is an
  :class:`~ilcl_lite.rl.episodes.Episodes` (states (N, T+1, k), actions (N, T, m), rewards
  (N, T)); with a product env the runner also fills ``q`` (N, T+1), the DFA states.
- :func:`sampling_runner` -- a runner over ``min(num_envs, n)`` envs to sample ``n`` episodes.
- :func:`torch_threads` -- run a block with n torch intra-op threads (tiny networks on a shared
  CPU: one thread is many times faster than two).

Every env here has a fixed horizon T and never terminates; an env that ends early raises.
"""

from __future__ import annotations

from contextlib import contextmanager
from typing import Callable

import gymnasium as gym
import numpy as np
import torch

from .episodes import Episodes

__all__ = ["make_vector_env", "horizon_of", "ActionScaler", "EpisodeRunner", "sampling_runner",
           "torch_threads"]


def make_vector_env(env_id: str, num_envs: int, phi=None, **env_kwargs):
    """``num_envs`` copies of ``env_id`` (``gym.make(env_id, **env_kwargs)``) as a
    ``SyncVectorEnv`` with autoreset disabled; with a pTLTL ``phi``, wrapped in
    ``ProductVectorEnv(venv, phi)`` (observation ``[s, onehot(q)]``)."""
    from ..envs import register_envs

    if int(num_envs) < 1:
        raise ValueError(f"num_envs must be >= 1, got {num_envs}")
    register_envs()
    fns = [lambda: gym.make(env_id, **env_kwargs) for _ in range(int(num_envs))]
    venv = gym.vector.SyncVectorEnv(fns, autoreset_mode=gym.vector.AutoresetMode.DISABLED)
    if phi is None:
        return venv
    from ..envs.product import ProductVectorEnv

    return ProductVectorEnv(venv, phi)


def horizon_of(env) -> int:
    """The fixed horizon T of an env (``unwrapped.horizon`` or ``spec.max_episode_steps``)."""
    T = getattr(env.unwrapped, "horizon", None)
    if T is None and env.spec is not None:
        T = env.spec.max_episode_steps
    if not T:
        raise ValueError("the agents here need a fixed-horizon env: the env has neither a "
                         "`horizon` attribute nor spec.max_episode_steps")
    return int(T)


class ActionScaler:
    """Normalised actions ``y`` (..., m) in [-1, 1] <-> env actions of a bounded Box (..., m).

    ``low``, ``high``, ``scale = (high - low) / 2``, ``bias = (high + low) / 2`` are float64
    (exact bounds).  ``to_env(y) = scale * clip(y, -1, 1) + bias``; ``to_unit(a) =
    clip((a - bias) / scale, -1, 1)`` (expert actions outside the bounds are clipped).
    """

    def __init__(self, space: gym.spaces.Box):
        if not isinstance(space, gym.spaces.Box) or len(space.shape) != 1:
            raise ValueError(f"the agents here need a 1-D Box action space, got {space}")
        low, high = space.low.astype(np.float64), space.high.astype(np.float64)
        if not (np.isfinite(low).all() and np.isfinite(high).all()):
            raise ValueError("the agents here need a bounded Box action space")
        self.low, self.high = low, high
        self.scale, self.bias = (high - low) / 2.0, (high + low) / 2.0

    @property
    def dim(self) -> int:
        return int(self.low.shape[0])

    def to_env(self, y) -> np.ndarray:
        """Env actions (float64) of normalised actions (numpy or torch)."""
        if isinstance(y, torch.Tensor):
            y = y.detach().numpy()
        return np.clip(np.asarray(y, dtype=np.float64), -1.0, 1.0) * self.scale + self.bias

    def to_unit(self, a) -> np.ndarray:
        """Normalised actions (float64, clipped to [-1, 1]) of env actions."""
        return np.clip((np.asarray(a, dtype=np.float64) - self.bias) / self.scale, -1.0, 1.0)


class EpisodeRunner:
    """Whole fixed-horizon episodes of a vector env (plain or ``ProductVectorEnv``).

    Attributes: ``N`` envs, horizon ``T``, state dim ``k`` (the wrapped env's observation),
    action dim ``m``, ``n_q`` DFA states (0 without a product env), ``scaler`` (an
    :class:`ActionScaler` of the action space, ``None`` if it is unbounded), and the arrays of
    the current batch, overwritten by the next: ``states`` (N, T+1, k), ``actions`` (N, T, m)
    (env units, as stepped), ``rewards`` (N, T), ``q`` (N, T+1) int (product env only: the DFA
    state after ``s_0..s_t``, i.e. ``dfa.run(states)[:, 1:]``).

    Two ways to drive it: ``run(act)`` steps one batch with a policy callback; or
    ``reset(seed)`` then ``step(t, actions)`` for ``t = 0..T-1`` (several runners in lockstep).
    Seeding: pass ``seed`` to the first reset only (gymnasium seeds env i with ``seed + i``,
    later resets continue the envs' streams).
    """

    def __init__(self, venv):
        from ..envs.product import ProductVectorEnv

        self.venv = venv
        self.product = isinstance(venv, ProductVectorEnv)
        base = venv.env if self.product else venv
        self.N = venv.num_envs
        self.T = horizon_of(base.envs[0])
        self.k = base.single_observation_space.shape[0]
        self.m = venv.single_action_space.shape[0]
        self.n_q = venv.dfa.n_states if self.product else 0
        try:
            self.scaler = ActionScaler(venv.single_action_space)
        except ValueError:
            self.scaler = None
        self.states = np.zeros((self.N, self.T + 1, self.k))
        self.actions = np.zeros((self.N, self.T, self.m))
        self.rewards = np.zeros((self.N, self.T))
        self.q = np.zeros((self.N, self.T + 1), dtype=np.int64) if self.product else None
        self._envs = base.envs
        if getattr(venv, "_state_fn", None) is not None:
            raise ValueError("EpisodeRunner: a product env with a state_fn is not supported "
                             "(the DFA reads the observation)")

    @property
    def dfa(self):
        """The DFA of the product env's formula (product env only)."""
        return self.venv.dfa

    def _observe(self, obs, t: int) -> None:
        self.states[:, t] = obs[:, : self.k]
        if self.product:
            self.q[:, t] = np.argmax(obs[:, self.k:], axis=1)

    def reset(self, seed: int | None = None) -> None:
        """Start a batch: reset every env and fill ``states[:, 0]`` (and ``q[:, 0]``)."""
        obs, _ = self.venv.reset(seed=seed)
        self._observe(obs, 0)

    def step(self, t: int, actions) -> None:
        """Step every env with env actions (N, m) at step ``t``; fills ``actions[:, t]``,
        ``rewards[:, t]`` and ``states[:, t + 1]`` (and ``q[:, t + 1]``).

        Each sub-env's ``step`` is called directly, skipping ``SyncVectorEnv.step``'s merge of
        the info dicts (about half of a Navigation vector step; nothing here reads infos), and
        the DFAs advance in one vectorised lookup as ``ProductVectorEnv`` advances them (its
        own per-step bookkeeping is skipped; the next ``reset`` restarts it): the same envs,
        actions and order, so the same episodes.
        """
        self.actions[:, t] = actions
        for i, env in enumerate(self._envs):
            obs, r, term, trunc, _ = env.step(self.actions[i, t])
            if term or (t < self.T - 1 and trunc):
                raise ValueError(f"the agents here need fixed-horizon episodes of T={self.T} "
                                 f"steps; an env ended at step {t + 1}")
            self.rewards[i, t] = r
            self.states[i, t + 1] = obs
        if self.product:
            self.q[:, t + 1] = self.venv.dfa.step(self.q[:, t], self.states[:, t + 1])

    def run(self, act: Callable[[np.ndarray, int], np.ndarray], seed: int | None = None,
            per_step: Callable[[int], None] | None = None) -> Episodes:
        """One episode per env.  ``act(states (N, T+1, k), t) -> env actions (N, m)`` with
        ``states[:, :t+1]`` (and ``self.q[:, :t+1]``) filled; ``per_step(t)`` after step t.
        Returns the batch as ``Episodes`` of the runner's arrays (copy them to keep them)."""
        self.reset(seed)
        for t in range(self.T):
            self.step(t, act(self.states, t))
            if per_step is not None:
                per_step(t)
        return self.episodes

    @property
    def episodes(self) -> Episodes:
        """The current batch (views of the runner's arrays)."""
        return Episodes(self.states, self.actions, self.rewards)

    def close(self) -> None:
        self.venv.close()


def sampling_runner(env_id: str, n: int, num_envs: int, state_dim: int, phi=None,
                    **env_kwargs) -> EpisodeRunner:
    """An :class:`EpisodeRunner` over ``min(num_envs, n)`` envs (product env of ``phi`` if
    given) for sampling ``n`` episodes of a policy with ``state_dim`` state inputs (checked
    against the env); ``runner.close()`` after."""
    if n < 1:
        raise ValueError(f"n must be >= 1, got {n}")
    runner = EpisodeRunner(make_vector_env(env_id, min(num_envs, n), phi, **env_kwargs))
    if runner.k != state_dim:
        runner.close()
        raise ValueError(f"env {env_id} has state dim {runner.k}, the policy {state_dim}")
    return runner


@contextmanager
def torch_threads(n: int | None):
    """``torch.set_num_threads(n)`` inside the block (``None``/0: unchanged), restored after."""
    old = torch.get_num_threads()
    if n:
        torch.set_num_threads(int(n))
    try:
        yield
    finally:
        torch.set_num_threads(old)
