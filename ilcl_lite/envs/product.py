"""The product (PCMDP) wrapper of paper section IV-C: env state x DFA state of a constraint.

``ProductEnv(env, phi)`` wraps one gymnasium env; ``ProductVectorEnv(vec_env, phi)`` wraps a
``gymnasium.vector.VectorEnv`` and steps all DFAs in one vectorised lookup.  Wrapping each
sub-env in ``ProductEnv`` inside ``SyncVectorEnv`` works as well and gives the same DFA states.

Choices the paper leaves open, pinned here:

- **Which state the formula reads.**  By default the env's observation (the tasks' observation
  is the feature vector the formulas are written over, ``task_specs``); pass
  ``state_fn(obs, info) -> (k,)`` (``(N, k)`` for the vector form, batched ``obs``/``info``)
  to read something else.
- **DFA convention** (paper: ``q_t = delta(q_{t-1}, L(s_t))`` from ``q_0``): after ``reset`` the
  DFA state is ``delta(q_0, L(s_0))`` -- the reset state is the first letter of the trace --
  and each ``step`` advances by the label of the new state.  So after T steps the DFA has read
  ``s_0 .. s_T`` and ``info["accepting"]`` is exactly ``robustness(phi, s_0..s_T) > 0``.
- **Observation** = env observation concatenated with the one-hot of the DFA state, as a
  ``Box`` of the env observation's dtype; the one-hot part has bounds ``[0, 1]``.
- **info** (every reset and step): ``q`` (int DFA state), ``accepting`` (bool: the trace so far
  satisfies phi), ``in_sink`` (bool: the rejecting sink, phi can no longer be satisfied).  At
  the end of an episode (``terminated or truncated``) also ``robustness``: the robustness of
  phi over the whole episode ``s_0 .. s_T``.
- **Episode buffer.**  States are kept in a preallocated (capacity, k) float64 buffer (capacity
  ``max_episode_steps + 1`` when the env spec has one), doubled if an episode outgrows it.
- **Vector autoreset.**  ``ProductVectorEnv`` follows the wrapped env's
  ``metadata["autoreset_mode"]``: NEXT_STEP (gymnasium's default: the step after an episode
  ended returns the reset observation, and the DFA restarts on it), SAME_STEP (the final
  observation is read from ``info["final_obs"]``; ``state_fn`` is then called on the stacked
  final observations with an empty info), DISABLED (reset with ``options={"reset_mask": m}``).
  Vector infos use gymnasium's convention: an array per key plus a ``_key`` mask.
"""

from __future__ import annotations

from typing import Any, Callable

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..logic import Formula, robustness, to_dfa

__all__ = ["ProductEnv", "ProductVectorEnv", "product_space"]


def product_space(space: gym.Space, n_states: int) -> spaces.Box:
    """Box of ``space`` (1-D Box) concatenated with a one-hot of ``n_states`` DFA states."""
    if not isinstance(space, spaces.Box) or len(space.shape) != 1:
        raise TypeError(f"ProductEnv needs a 1-D Box observation space, got {space}")
    dtype = space.dtype
    low = np.concatenate([space.low, np.zeros(n_states)]).astype(dtype)
    high = np.concatenate([space.high, np.ones(n_states)]).astype(dtype)
    return spaces.Box(low=low, high=high, dtype=dtype)


def _check_phi(phi) -> Formula:
    if not isinstance(phi, Formula):
        raise TypeError(f"ProductEnv needs a pTLTL Formula, got {type(phi).__name__}")
    return phi


class ProductEnv(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """Product MDP of an env and the DFA of a pTLTL constraint (paper IV-C, PCMDP).

    ## Description
    Runs ``env`` unchanged and advances the minimal DFA of ``phi`` by the label of every state,
    so a policy sees the constraint's progress as part of a Markov state.

    ## Action Space
    That of ``env``.

    ## Observation Space
    | part | shape | meaning |
    |------|-------|---------|
    | 0 .. d-1 | (d,) | the env observation |
    | d .. d+n-1 | (n,) | one-hot of the DFA state (n = ``dfa.n_states``), bounds [0, 1] |

    ## Rewards, Starting State, Episode End
    Those of ``env``.  ``info`` carries ``q``, ``accepting``, ``in_sink``, and ``robustness`` of
    phi over the episode's states when it ends (module docstring).

    ## Arguments
    ``env``: a gymnasium env with a 1-D Box observation space; ``phi``: the constraint;
    ``state_fn(obs, info) -> (k,)``: the state the formula reads (default: the observation).
    """

    def __init__(self, env: gym.Env, phi: Formula,
                 state_fn: Callable[[Any, dict], np.ndarray] | None = None):
        gym.utils.RecordConstructorArgs.__init__(self, phi=phi, state_fn=state_fn)
        gym.Wrapper.__init__(self, env)
        self.phi = _check_phi(phi)
        self.dfa = to_dfa(phi)
        self.observation_space = product_space(env.observation_space, self.dfa.n_states)
        self._state_fn = state_fn
        self._onehot = np.eye(self.dfa.n_states, dtype=self.observation_space.dtype)
        spec = getattr(env, "spec", None)
        steps = getattr(spec, "max_episode_steps", None) if spec is not None else None
        self._capacity = int(steps) + 1 if steps else 64
        self._buffer: np.ndarray | None = None
        self._t = 0
        self._q = self.dfa.initial

    @property
    def q(self) -> int:
        """The current DFA state."""
        return self._q

    @property
    def episode_states(self) -> np.ndarray:
        """The states of the current episode so far, (T+1, k) (a view; copy to keep it)."""
        if self._buffer is None:
            raise RuntimeError("ProductEnv: call reset() first")
        return self._buffer[: self._t]

    def _state(self, obs, info) -> np.ndarray:
        state = obs if self._state_fn is None else self._state_fn(obs, info)
        state = np.asarray(state, dtype=np.float64)
        if state.ndim != 1:
            raise ValueError(f"ProductEnv: the state the formula reads must be 1-D, got shape "
                             f"{state.shape}")
        return state

    def _record(self, state: np.ndarray) -> None:
        if self._buffer is None or self._buffer.shape[1] != state.shape[0]:
            self._buffer = np.empty((self._capacity, state.shape[0]))
        if self._t == self._buffer.shape[0]:
            grown = np.empty((2 * self._t, state.shape[0]))
            grown[: self._t] = self._buffer
            self._buffer = grown
        self._buffer[self._t] = state
        self._t += 1

    def _observe(self, obs, info: dict) -> np.ndarray:
        info["q"] = self._q
        info["accepting"] = self._q in self.dfa.accepting
        info["in_sink"] = self._q == self.dfa.sink
        return np.concatenate([np.asarray(obs, dtype=self._onehot.dtype), self._onehot[self._q]])

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        obs, info = self.env.reset(seed=seed, options=options)
        info = dict(info)
        state = self._state(obs, info)
        self._t = 0
        self._q = self.dfa.step(self.dfa.initial, state)
        self._record(state)
        return self._observe(obs, info), info

    def step(self, action):
        if self._buffer is None:
            raise RuntimeError("ProductEnv: call reset() before step()")
        obs, reward, terminated, truncated, info = self.env.step(action)
        info = dict(info)
        state = self._state(obs, info)
        self._q = self.dfa.step(self._q, state)
        self._record(state)
        if terminated or truncated:
            info["robustness"] = float(robustness(self.phi, self._buffer[: self._t]))
        return self._observe(obs, info), reward, terminated, truncated, info


class ProductVectorEnv(gym.vector.VectorWrapper):
    """``ProductEnv`` for a whole ``VectorEnv``: DFAs of all sub-envs stepped in one lookup.

    Observations (N, d + n_states); infos ``q`` (N,) int, ``accepting`` (N,), ``in_sink`` (N,),
    and ``robustness`` (N,) with mask ``_robustness`` for the sub-envs whose episode ended.
    ``state_fn(obs (N, d), info) -> (N, k)`` as in ``ProductEnv``.
    """

    def __init__(self, env: gym.vector.VectorEnv, phi: Formula,
                 state_fn: Callable[[Any, dict], np.ndarray] | None = None):
        super().__init__(env)
        self.phi = _check_phi(phi)
        self.dfa = to_dfa(phi)
        self.single_observation_space = product_space(env.single_observation_space,
                                                      self.dfa.n_states)
        self.observation_space = gym.vector.utils.batch_space(self.single_observation_space,
                                                              env.num_envs)
        self._state_fn = state_fn
        self._onehot = np.eye(self.dfa.n_states, dtype=self.single_observation_space.dtype)
        mode = env.metadata.get("autoreset_mode", gym.vector.AutoresetMode.NEXT_STEP)
        self._mode = gym.vector.AutoresetMode(mode)
        n = env.num_envs
        self._q = np.zeros(n, dtype=np.int64)
        self._t = np.zeros(n, dtype=np.int64)
        self._done = np.zeros(n, dtype=bool)
        self._buffer: np.ndarray | None = None
        self._capacity = 64

    def _states(self, obs, info) -> np.ndarray:
        states = obs if self._state_fn is None else self._state_fn(obs, info)
        states = np.asarray(states, dtype=np.float64)
        if states.ndim != 2 or states.shape[0] != self.num_envs:
            raise ValueError(f"ProductVectorEnv: states must have shape ({self.num_envs}, k), "
                             f"got {states.shape}")
        return states

    def _record(self, rows: np.ndarray, states: np.ndarray) -> None:
        k = states.shape[1]
        if self._buffer is None or self._buffer.shape[2] != k:
            self._buffer = np.empty((self.num_envs, self._capacity, k))
        need = int(self._t[rows].max(initial=-1)) + 1
        if need > self._buffer.shape[1]:
            grown = np.empty((self.num_envs, 2 * self._buffer.shape[1], k))
            grown[:, : self._buffer.shape[1]] = self._buffer
            self._buffer = grown
        self._buffer[rows, self._t[rows]] = states
        self._t[rows] += 1

    def _restart(self, rows: np.ndarray, states: np.ndarray) -> None:
        """Start the DFA of sub-envs ``rows`` on their reset states."""
        self._t[rows] = 0
        self._q[rows] = self.dfa.step(np.zeros(len(rows), dtype=np.int64), states)
        self._record(rows, states)

    def _observe(self, obs, info: dict) -> np.ndarray:
        info["q"] = self._q.copy()
        info["accepting"] = self.dfa.accepting_mask[self._q]
        info["in_sink"] = (self._q == self.dfa.sink) if self.dfa.sink is not None else \
            np.zeros(self.num_envs, dtype=bool)
        return np.concatenate([np.asarray(obs, dtype=self._onehot.dtype), self._onehot[self._q]],
                              axis=1)

    def _final_robustness(self, info: dict, ended: np.ndarray) -> None:
        rho = np.full(self.num_envs, np.nan)
        rows = np.flatnonzero(ended)
        for length in np.unique(self._t[rows]):             # one batched call per length
            same = rows[self._t[rows] == length]
            rho[same] = robustness(self.phi, self._buffer[same, :length])
        info["robustness"] = rho
        info["_robustness"] = ended.copy()

    def reset(self, *, seed=None, options: dict | None = None):
        mask = None if options is None else options.get("reset_mask")
        obs, info = self.env.reset(seed=seed, options=options)
        info = dict(info)
        states = self._states(obs, info)
        rows = np.arange(self.num_envs) if mask is None else np.flatnonzero(mask)
        self._restart(rows, states[rows])
        self._done[rows] = False
        return self._observe(obs, info), info

    def step(self, actions):
        if self._buffer is None:
            raise RuntimeError("ProductVectorEnv: call reset() before step()")
        obs, reward, terminated, truncated, info = self.env.step(actions)
        info = dict(info)
        states = self._states(obs, info)
        ended = np.asarray(terminated) | np.asarray(truncated)
        restarted = self._done if self._mode == gym.vector.AutoresetMode.NEXT_STEP else \
            np.zeros(self.num_envs, dtype=bool)
        going = np.flatnonzero(~restarted)
        if self._mode == gym.vector.AutoresetMode.SAME_STEP and ended.any():
            # the obs of an ended sub-env is already the next episode's reset obs
            done_rows = np.flatnonzero(ended)
            final = self._states_final(info, done_rows, states)
            cont = np.flatnonzero(~ended)
            self._q[cont] = self.dfa.step(self._q[cont], states[cont])
            self._record(cont, states[cont])
            self._q[done_rows] = self.dfa.step(self._q[done_rows], final)
            self._record(done_rows, final)
            self._final_robustness(info, ended)
            info["final_q"] = self._q.copy()
            info["final_accepting"] = self.dfa.accepting_mask[self._q]
            self._restart(done_rows, states[done_rows])
            return self._observe(obs, info), reward, terminated, truncated, info
        if restarted.any():
            rows = np.flatnonzero(restarted)
            self._restart(rows, states[rows])
        self._q[going] = self.dfa.step(self._q[going], states[going])
        self._record(going, states[going])
        if ended.any():
            self._final_robustness(info, ended)
        self._done = ended.copy()
        return self._observe(obs, info), reward, terminated, truncated, info

    def _states_final(self, info: dict, rows: np.ndarray, states: np.ndarray) -> np.ndarray:
        final_obs = info["final_obs"]
        stacked = np.stack([np.asarray(final_obs[i]) for i in rows])
        if self._state_fn is None:
            return stacked.astype(np.float64)
        return np.asarray(self._state_fn(stacked, {}), dtype=np.float64)
