"""Pieces every baseline shares: which features a method sees, configs, networks, the result.

The paper's rule (section V-B): "all methods receive the same features for the ground-truth
constraints. IRL baselines additionally get reward-related features to learn their rewards."

- :func:`constraint_features` -- the state indices the task's GT formula reads (the atoms of
  ``get_task(task).gt_formula()``, sorted); navigation-gt1: ``pR_dist, pG_dist, pB_dist``.
- :func:`reward_features` -- the state indices the env reward is a function of, read off the
  reward definitions of the envs (``navigation_reward``, ``wiping_reward``, ``peg_reward``):

  ============== ===================================== ==========================================
  task           features                              reward
  ============== ===================================== ==========================================
  navigation-*   ``x_agt, y_agt, x_goal, y_goal``      ``1 - tanh(5 |x_agt - x_goal|)``
  wiping         ``Bx, f_c``                           ``R_goal(Bx) + R_contact(f_c) - 0.2 f_c^2``
  peg            ``py``                                ``1 - tanh(5 |py - py*|) + 5 1(inserted)``
  ============== ===================================== ==========================================

- :func:`select` -- ``states[..., idx]`` with a shape check (works for (N, T+1, k), (B, k), ...).
- :func:`mlp` -- the MLP every baseline network is built from (tanh hidden layers, as the
  original ICRL/MTICL code, SB3's ``create_mlp`` with ``nn.Tanh``).
- :func:`make_config` -- (from ``ilcl_lite.configs``, every method's one preset mechanism) a
  method's config dataclass from ``None`` / a dict / an instance, its ``PRESETS[budget]`` first.
- :func:`finish` -- the :class:`~ilcl_lite.harness.MethodResult` of a method: train-split score of
  the policy, wall time, the learned cost function and ``train_fresh``.
- :func:`expert_data` -- the demonstrations of a task as float32 arrays.
- :func:`torch_threads` -- (from ``ilcl_lite.harness``) run a block with n torch threads.
"""

from __future__ import annotations

import time
from typing import Any, Callable, Sequence

import numpy as np
import torch.nn as nn

from ..configs import make_config
from ..harness import MethodResult, score, torch_threads
from ..task_specs import TaskSpec, get_task

__all__ = ["constraint_features", "reward_features", "select", "mlp", "make_config", "finish",
           "expert_data", "torch_threads"]

_REWARD_FEATURES = {
    "navigation-gt1": ("x_agt", "y_agt", "x_goal", "y_goal"),
    "navigation-gt2": ("x_agt", "y_agt", "x_goal", "y_goal"),
    "wiping": ("Bx", "f_c"),
    "peg": ("py",),
}


def constraint_features(task: str | TaskSpec) -> tuple[int, ...]:
    """Sorted state indices read by the atoms of the task's GT constraint."""
    return get_task(task).gt_features


def reward_features(task: str | TaskSpec) -> tuple[int, ...]:
    """State indices the task's env reward depends on (table in the module docstring)."""
    spec = get_task(task)
    return tuple(spec.feature_names.index(n) for n in _REWARD_FEATURES[spec.name])


def select(states, idx: Sequence[int]) -> np.ndarray:
    """``states[..., idx]``: states (..., k) -> (..., len(idx)), float32."""
    states = np.asarray(states)
    idx = list(idx)
    if states.ndim < 1 or not idx or max(idx) >= states.shape[-1] or min(idx) < 0:
        raise ValueError(f"cannot select features {idx} from states of shape {states.shape}")
    return np.ascontiguousarray(states[..., idx], dtype=np.float32)


def mlp(in_dim: int, out_dim: int, hidden: Sequence[int] = (64, 64),
        activation: type[nn.Module] = nn.Tanh, out: nn.Module | None = None) -> nn.Sequential:
    """``Linear -> activation`` per hidden width, then ``Linear(out_dim)`` (and ``out``)."""
    if in_dim < 1 or out_dim < 1:
        raise ValueError(f"mlp needs positive in/out sizes, got {in_dim}, {out_dim}")
    layers: list[nn.Module] = []
    d = in_dim
    for h in hidden:
        layers += [nn.Linear(d, int(h)), activation()]
        d = int(h)
    layers.append(nn.Linear(d, out_dim))
    if out is not None:
        layers.append(out)
    return nn.Sequential(*layers)


def expert_data(task: str | TaskSpec):
    """``(states (N, T+1, k), actions (N, T, m))`` of the shipped demonstrations, float32."""
    from ..data import load_demos

    d = load_demos(get_task(task).name)
    return d.states.astype(np.float32), d.actions.astype(np.float32)


def finish(method: str, spec: TaskSpec, seed: int, budget: str, policy, t_start: float, *,
           constraint: str, history: list[dict], train_fresh: Callable[[dict, int], Any],
           constraint_fn: Callable[[np.ndarray], np.ndarray] | None = None,
           extra: dict | None = None, n_eval: int, n_transfer: int) -> MethodResult:
    """The method's result: ``metrics["train"] = score(policy, spec, n=n_eval)``; its
    ``transfer()`` scores ``n_transfer`` episodes per test environment (the config's
    ``n_eval`` / ``n_transfer_eval``).

    ``wall_time`` is the time since ``t_start`` (``time.perf_counter()``) *before* scoring, i.e.
    the learning time.
    """
    wall = time.perf_counter() - t_start
    result = MethodResult(method=method, task=spec.name, seed=seed, budget=budget, policy=policy,
                          constraint=constraint, history=history, wall_time=wall,
                          extra=dict(extra or {}), train_fresh=train_fresh,
                          constraint_fn=constraint_fn, n_transfer=n_transfer)
    result.metrics["train"] = score(policy, spec, split="train", n=n_eval)
    return result
