"""Evaluation metrics of section V-B: VR, REW and TR.

- **VR**: violation rate in percent, the share of episodes whose GT robustness is ``<= 0`` (any
  violation of the finite-trace formula marks the whole episode as violated).
- **REW**: the mean episode reward (the sum of the step rewards) normalised so that the expert
  demonstrations score 1 and a lower reference scores 0 (Table I: "We normalize all REW values
  to the 'Expert' score, resulting in a range of [0,1]")::

      REW = (mean_i R_i - mean_j R_low_j) / (mean_j R_exp_j - mean_j R_low_j)

  ``R_exp``: the expert's episode rewards in the environment scored; ``R_low``: the episode
  rewards of uniformly random actions from the same initial states (``harness.lower_rewards``),
  the zero point of the D4RL and Atari normalised scores.  A plain ratio to the expert's mean
  has no fixed zero where returns can be negative or near zero (wiping's are both).
- **TR**: mean truncated negative robustness, ``mean(max(-rho(xi, phi_GT), 0))``.
- **VR_own**: the VR of a Logic-CRL policy under its *own* (learned) constraint, the one
  violation rate a task without GT has (``Metrics.vr_own``; None for policies without one).

A task of your own (``ilcl_lite.register_task``) has no scripted expert, and maybe no GT:

- without GT, VR and TR are None (printed "n/a"), never a made-up number;
- REW of the train split is the same formula with the *demonstrations* as the top reference::

      REW = (mean_i R_i - mean_j R_low_j) / (mean_j R_demo_j - mean_j R_low_j)

  ``R_demo``: the episode rewards of the demonstrations given to ``learn``; ``R_low``: uniformly
  random actions from the demonstrations' initial states when the env can be reset to them
  (the demos carry reset ``seeds`` and ``env.reset(seed)`` reproduces their first states), else
  from ``N_LOWER`` env resets seeded ``EVAL_SEED + i`` (the initial-state distribution the
  learners are scored on; ``harness.lower_rewards``).  Random actions keep the zero point of the
  paper's tasks; the plain ratio ``mean R / mean R_demo`` was not taken because it has no
  fixed zero where returns are negative or near zero.  A test environment has no
  demonstrations, so its REW is None there.

Pure functions on arrays: ``rho`` (N,) robustness values, ``rewards`` (N, T) step rewards or
(N,) episode rewards, ``states`` (N, T+1, k).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["violation_rate", "truncated_robustness", "normalized_reward", "episode_returns",
           "evaluate", "Metrics", "conjuncts", "gt_misses"]


def _rho(rho) -> np.ndarray:
    rho = np.asarray(rho, dtype=float)
    if rho.ndim != 1 or rho.size == 0:
        raise ValueError(f"robustness must be a non-empty (N,) array, got shape {rho.shape}")
    if np.isnan(rho).any():
        raise ValueError("robustness contains NaN")
    return rho


def violation_rate(rho) -> float:
    """VR [%]: ``100 * mean(rho <= 0)`` of robustness values (N,)."""
    return float(100.0 * np.mean(_rho(rho) <= 0))


def truncated_robustness(rho) -> float:
    """TR: ``mean(max(-rho, 0))`` of robustness values (N,)."""
    return float(np.mean(np.maximum(-_rho(rho), 0.0)))


def episode_returns(rewards) -> np.ndarray:
    """Episode rewards (N,) from step rewards (N, T) (or episode rewards (N,) as given)."""
    r = np.asarray(rewards, dtype=float)
    if r.ndim == 2:
        r = r.sum(axis=1)
    if r.ndim != 1 or r.size == 0:
        raise ValueError("rewards must be (N, T) step rewards or (N,) episode rewards, "
                         f"got shape {np.shape(rewards)}")
    if np.isnan(r).any():
        raise ValueError("rewards contain NaN")
    return r


def normalized_reward(rewards, expert_rewards, lower_rewards) -> float:
    """REW: ``(mean R - mean R_low) / (mean R_exp - mean R_low)``, expert 1, lower reference 0.

    rewards: (N, T) or (N,); expert_rewards: (M, T) or (M,); lower_rewards: (L, T) or (L,).
    """
    top = float(np.mean(episode_returns(expert_rewards)))
    low = float(np.mean(episode_returns(lower_rewards)))
    if not top > low:
        raise ValueError(f"the expert's mean episode reward ({top}) must exceed the lower "
                         f"reference's ({low}) to normalise by their difference")
    return float((np.mean(episode_returns(rewards)) - low) / (top - low))


@dataclass(frozen=True)
class Metrics:
    """VR [%], REW (expert = 1, lower reference = 0), TR, and the number of episodes; VR and
    TR are None without a GT, REW without a reference; ``vr_own``: VR [%] under the policy's
    own constraint (None: unknown)."""

    vr: float | None
    rew: float | None
    tr: float | None
    n: int
    vr_own: float | None = None


def evaluate(phi, states, rewards, expert_rewards, lower_rewards) -> Metrics:
    """VR, REW and TR of trajectories under the GT formula ``phi``.

    states: (N, T+1, k) float; rewards: (N, T) or (N,); expert_rewards: (M, T) or (M,) and
    lower_rewards: (L, T) or (L,), the references REW maps to 1 and 0.
    """
    from .logic import robustness

    states = np.asarray(states, dtype=float)
    if states.ndim != 3:
        raise ValueError(f"states must be (N, T+1, k), got shape {states.shape}")
    rho = np.atleast_1d(robustness(phi, states))
    ret = episode_returns(rewards)
    if len(ret) != len(rho):
        raise ValueError(f"{len(rho)} trajectories but {len(ret)} reward rows")
    return Metrics(vr=violation_rate(rho),
                   rew=normalized_reward(ret, expert_rewards, lower_rewards),
                   tr=truncated_robustness(rho), n=len(rho))


def conjuncts(phi) -> tuple:
    """The conjuncts of ``phi`` (nested ``And`` flattened, left to right); ``(phi,)`` if none."""
    from .logic import And

    if not isinstance(phi, And):
        return (phi,)
    return tuple(c for child in phi.children for c in conjuncts(child))


def gt_misses(formula, gt, states, names=None) -> dict:
    """What ``formula`` does not forbid of ``gt`` on trajectories ``states`` (N, T+1, k).

    Returns ``{"unread": the features (names, or indices without ``names``) that ``gt`` reads
    and ``formula`` never does, "accepted": the share of trajectories ``formula`` accepts
    (robustness > 0), "accepted_mask": which ones, (N,) bool, "conjuncts": {conjunct of gt
    (pretty): the share ``formula`` accepts and that conjunct rejects (robustness <= 0)}}``: a
    formula missing part of GT shows the behaviour it lets through, conjunct by conjunct."""
    from .logic import pretty, robustness

    states = np.asarray(states, dtype=float)
    if states.ndim != 3 or len(states) == 0:
        raise ValueError(f"states must be a non-empty (N, T+1, k) array, got shape "
                         f"{states.shape}")
    accepted = robustness(formula, states) > 0
    read = {a.index for a in formula.atoms}
    unread = sorted({a.index for a in gt.atoms} - read)
    return {"unread": [names[i] for i in unread] if names is not None else unread,
            "accepted": float(np.mean(accepted)), "accepted_mask": accepted,
            "conjuncts": {pretty(c, names): float(np.mean(accepted & (robustness(c, states) <= 0)))
                          for c in conjuncts(gt)}}

