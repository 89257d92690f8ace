"""Trajectory replay buffer in the product space (s, q) with constraint redistribution.

Whole fixed-horizon trajectories are stored (the trajectory cost is only known once a trajectory
ends): the raw states ``s_0..s_T`` (kept float64 for relabelling), the DFA states, the actions,
the rewards, the trajectory cost ``C'(xi)`` (Eq. 10) and its step costs (Eq. 11: uniform, or the
last step only with ``delay=True``).  Network inputs are stored once, float32, flattened
time-major per trajectory: ``obs[i*(T+1) + t] = [s_t, onehot(q_t), t/T]`` (time feature
optional, see ``sac_lagrangian``); the one-hot has ``q_slots >= n_states`` columns (the members
of an ensemble, whose formulas' DFAs differ in size, share one padded input width).

DFA convention (as ``envs.product``): ``q_t`` is the DFA state after reading ``s_0..s_t``, i.e.
``dfa.run(states)[:, 1:]``.

Slots: trajectories added with ``persistent=True`` (the expert demonstrations and earlier
feasible trajectories, paper IV-C last paragraph) are never overwritten; the others go to a ring
over the remaining slots.  ``relabel(phi)`` recomputes DFA states, costs and inputs of everything
stored for a new formula.  Sampling draws uniform (trajectory, step) pairs into preallocated
tensors (no per-sample allocation), or into tensors the caller passes (an ensemble's
``(E, B, ...)`` batch, one member per row); ``persistent_ratio`` of every batch is drawn from the
persistent slots only (0 = uniform over everything stored).

Accepting-state rewards (``reward_cap``, paper IV-C: the PCMDPs considered "assign high rewards
exclusively to acceptance states"): the reward of step t is stored as ``min(r_t, reward_cap)``
wherever ``q_{t+1}`` is not accepting, so reward-seeking outside the constraint's accepting
states earns nothing above the cap.  The env's rewards are kept and re-capped on ``relabel``.
"""

from __future__ import annotations

import numpy as np
import torch

from ..logic import Formula, robustness, to_dfa
from .costs import dense_cost, step_costs

__all__ = ["TrajectoryBuffer"]


class TrajectoryBuffer:
    """Replay of whole trajectories of horizon T; see the module docstring.

    Arguments: ``capacity`` (trajectories), ``horizon`` T, ``state_dim`` k, ``act_dim`` m,
    ``phi`` (the constraint), ``alpha``/``upsilon`` (Eq. 10), ``delay`` (ILCL-Delay),
    ``time_feature`` (append t/T to the inputs), ``batch_size`` (of ``sample``), ``seed``,
    ``persistent_ratio`` (share of each batch drawn from the persistent slots), ``q_slots``
    (width of the DFA one-hot in the inputs, >= the DFA's states; None: exactly its states),
    ``reward_cap`` (the cap of rewards outside accepting DFA states; None: no cap).
    """

    def __init__(self, capacity: int, horizon: int, state_dim: int, act_dim: int, phi: Formula,
                 alpha: float = 0.5, upsilon: float = 1.0, delay: bool = False,
                 time_feature: bool = True, batch_size: int = 256, seed: int = 0,
                 persistent_ratio: float = 0.0, q_slots: int | None = None,
                 reward_cap: float | None = None):
        if capacity < 1 or horizon < 1 or state_dim < 1 or act_dim < 1 or batch_size < 1:
            raise ValueError("capacity, horizon, state_dim, act_dim and batch_size must be >= 1")
        self.capacity, self.T = int(capacity), int(horizon)
        self.k, self.m = int(state_dim), int(act_dim)
        self.alpha, self.upsilon, self.delay = float(alpha), float(upsilon), bool(delay)
        self.time_feature = bool(time_feature)
        self.batch_size = int(batch_size)
        if not 0.0 <= persistent_ratio <= 1.0:
            raise ValueError(f"persistent_ratio must be in [0, 1], got {persistent_ratio}")
        self.n_from_persistent = int(round(persistent_ratio * self.batch_size))
        if q_slots is not None and int(q_slots) < 1:
            raise ValueError(f"q_slots must be >= 1, got {q_slots}")
        self._q_slots = None if q_slots is None else int(q_slots)
        if reward_cap is not None and not np.isfinite(reward_cap):
            raise ValueError(f"reward_cap must be a finite number or None, got {reward_cap}")
        self.reward_cap = None if reward_cap is None else float(reward_cap)
        T = self.T
        self.states = np.zeros((self.capacity, T + 1, self.k))
        self.q = np.zeros((self.capacity, T + 1), dtype=np.int64)
        self.traj_cost = np.zeros(self.capacity)
        self.rho = np.zeros(self.capacity)
        self.actions = torch.zeros(self.capacity * T, self.m)
        self.rewards = torch.zeros(self.capacity * T)
        self.env_rewards = np.zeros((self.capacity, T))      # as the env gave them (uncapped)
        self.costs = torch.zeros(self.capacity * T)
        self._costs_np = self.costs.numpy().reshape(self.capacity, T)
        self.size = 0
        self.n_persistent = 0
        self._next = 0
        self._gen = torch.Generator().manual_seed(int(seed))
        self._time = (np.arange(T + 1) / T).astype(np.float32)
        B = self.batch_size
        self._i = torch.zeros(B, dtype=torch.int64)
        self._t = torch.zeros(B, dtype=torch.int64)
        self._fo = torch.zeros(B, dtype=torch.int64)
        self._fa = torch.zeros(B, dtype=torch.int64)
        self._out_act = torch.zeros(B, self.m)
        self._out_rew = torch.zeros(B)
        self._out_cost = torch.zeros(B)
        self._out_done = torch.zeros(B)
        self._done_bool = torch.zeros(B, dtype=torch.bool)
        self._set_formula(phi)

    # -- formula -------------------------------------------------------------------------
    def _set_formula(self, phi: Formula) -> None:
        if not isinstance(phi, Formula):
            raise TypeError(f"phi must be a pTLTL Formula, got {type(phi).__name__}")
        if phi.max_index >= self.k:
            raise ValueError(f"formula reads state index {phi.max_index} but states have "
                             f"k={self.k} features")
        self.phi = phi
        self.dfa = to_dfa(phi)
        self.n_q = self.dfa.n_states
        self.q_slots = self.n_q if self._q_slots is None else self._q_slots
        if self.n_q > self.q_slots:
            raise ValueError(f"the DFA of {phi} has {self.n_q} states, more than the "
                             f"q_slots={self.q_slots} one-hot columns of the inputs")
        self.obs_dim = self.k + self.q_slots + int(self.time_feature)
        self.obs = torch.zeros(self.capacity * (self.T + 1), self.obs_dim)
        self._obs_np = self.obs.numpy().reshape(self.capacity, self.T + 1, self.obs_dim)
        B = self.batch_size
        self._out_obs = torch.zeros(B, self.obs_dim)
        self._out_next = torch.zeros(B, self.obs_dim)

    def relabel(self, phi: Formula) -> None:
        """Recompute DFA states, costs and inputs of every stored trajectory under ``phi``."""
        self._set_formula(phi)
        if self.size:
            self._label(np.arange(self.size))

    def _label(self, rows: np.ndarray) -> None:
        states = self.states[rows]
        q = self.dfa.run(states)[:, 1:]                     # q_t after s_0..s_t, (n, T+1)
        self.q[rows] = q
        rho = np.atleast_1d(robustness(self.phi, states))
        self.rho[rows] = rho
        c = dense_cost(rho, self.alpha, self.upsilon)       # Eq. (10)
        self.traj_cost[rows] = c
        self._costs_np[rows] = step_costs(c, self.T, self.delay)   # Eq. (11) (or Delay)
        r = self.env_rewards[rows]
        if self.reward_cap is not None:                     # IV-C: reward in accepting states
            r = np.where(self.dfa.accepting_mask[q[:, 1:]], r, np.minimum(r, self.reward_cap))
        self.rewards.numpy().reshape(self.capacity, self.T)[rows] = r
        o = self._obs_np
        o[rows, :, : self.k] = states
        o[rows, :, self.k: self.k + self.q_slots] = 0.0
        o[rows[:, None], np.arange(self.T + 1)[None, :], self.k + q] = 1.0
        if self.time_feature:
            o[rows, :, -1] = self._time

    # -- adding --------------------------------------------------------------------------
    def add(self, states, actions, rewards, persistent: bool = False) -> np.ndarray:
        """Store trajectories: states (N, T+1, k), actions (N, T, m), rewards (N, T).

        Returns their trajectory costs ``C'(xi)`` (N,).  ``persistent`` slots are never
        overwritten and must be added before any other trajectory.
        """
        states = np.asarray(states, dtype=np.float64)
        actions = np.asarray(actions, dtype=np.float64)
        rewards = np.asarray(rewards, dtype=np.float64)
        n, T, k, m = states.shape[0] if states.ndim == 3 else -1, self.T, self.k, self.m
        if states.shape != (n, T + 1, k) or actions.shape != (n, T, m) or rewards.shape != (n, T):
            raise ValueError(f"expected states (N, {T + 1}, {k}), actions (N, {T}, {m}), rewards "
                             f"(N, {T}); got {states.shape}, {actions.shape}, {rewards.shape}")
        if not (np.isfinite(actions).all() and np.isfinite(rewards).all()):
            raise ValueError("actions and rewards must be finite")
        if persistent:
            if self.size > self.n_persistent:
                raise ValueError("persistent trajectories must be added before any other")
            if self.n_persistent + n >= self.capacity:
                raise ValueError(f"{self.n_persistent + n} persistent trajectories leave no room "
                                 f"in a buffer of capacity {self.capacity}")
            rows = np.arange(self.n_persistent, self.n_persistent + n)
            self.n_persistent += n
            self._next = self.n_persistent
        else:
            ring = self.capacity - self.n_persistent
            if n > ring:
                raise ValueError(f"cannot add {n} trajectories to a ring of {ring} slots")
            if self._next < self.n_persistent:
                self._next = self.n_persistent
            rows = self.n_persistent + (self._next - self.n_persistent + np.arange(n)) % ring
            self._next = int(self.n_persistent + (rows[-1] + 1 - self.n_persistent) % ring)
        self.states[rows] = states
        a = self.actions.numpy().reshape(self.capacity, T, m)
        a[rows] = actions
        self.env_rewards[rows] = rewards
        self._label(rows)
        self.last_rows = rows
        self.size = max(self.size, int(rows.max()) + 1)
        return self.traj_cost[rows].copy()

    # -- sampling ------------------------------------------------------------------------
    def sample(self, out: tuple | None = None):
        """A batch ``(obs, actions, rewards, costs, next_obs, done)`` of uniform transitions.

        Tensors of shapes (B, D), (B, m), (B,), (B,), (B, D), (B,), float32, overwritten by the
        next call; ``out``: six contiguous tensors of these shapes to write into instead (then
        returned).  ``done`` is 1 at the last step of the horizon.
        """
        if self.size == 0:
            raise ValueError("cannot sample from an empty buffer")
        T = self.T
        torch.randint(0, self.size, (self.batch_size,), generator=self._gen, out=self._i)
        nd = self.n_from_persistent if self.n_persistent else 0
        if nd:      # a fixed share of every batch from the persistent (expert/feasible) slots
            self._i[:nd].random_(0, self.n_persistent, generator=self._gen)
        torch.randint(0, T, (self.batch_size,), generator=self._gen, out=self._t)
        torch.mul(self._i, T + 1, out=self._fo).add_(self._t)
        torch.mul(self._i, T, out=self._fa).add_(self._t)
        o_obs, o_act, o_rew, o_cost, o_next, o_done = out if out is not None else (
            self._out_obs, self._out_act, self._out_rew, self._out_cost, self._out_next,
            self._out_done)
        torch.index_select(self.obs, 0, self._fo, out=o_obs)
        torch.index_select(self.obs, 0, self._fo.add_(1), out=o_next)
        torch.index_select(self.actions, 0, self._fa, out=o_act)
        torch.index_select(self.rewards, 0, self._fa, out=o_rew)
        torch.index_select(self.costs, 0, self._fa, out=o_cost)
        torch.eq(self._t, T - 1, out=self._done_bool)
        o_done.copy_(self._done_bool)
        return o_obs, o_act, o_rew, o_cost, o_next, o_done

    def step_costs_of(self, rows) -> np.ndarray:
        """Stored step costs (n, T) of trajectory slots ``rows``."""
        return self._costs_np[np.asarray(rows)].copy()
