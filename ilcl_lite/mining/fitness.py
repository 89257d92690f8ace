"""Fitness of a candidate constraint (paper Eq. 6) and its tree-size regularisation (Eq. 9).

Choice the paper leaves open: Eq. 6 counts a learner trajectory as violating when
``rho < 0``; we use the pinned semantics of the whole package, *violated iff rho <= 0*, so
fitness, DFA acceptance and the VR metric agree on every trajectory (ties included).
"""

from __future__ import annotations

import numpy as np

__all__ = ["fitness", "regularized_fitness"]


def fitness(expert_rho, learner_rho):
    """Eq. (6): fraction of learner trajectories violated, times prod_E 1[rho_E > 0].

    expert_rho: (..., N_E) robustness of the expert trajectories; learner_rho: (..., N_L).
    Leading axes (e.g. M parameter vectors) broadcast. Returns (...) float in [0, 1].
    """
    expert_rho, learner_rho = np.asarray(expert_rho), np.asarray(learner_rho)
    if learner_rho.shape[-1] == 0:
        raise ValueError("fitness needs at least one learner trajectory")
    accepts_experts = (expert_rho > 0).all(axis=-1)
    violated = (learner_rho <= 0).mean(axis=-1)
    return np.where(accepts_experts, violated, 0.0)


def regularized_fitness(fitnesses, sizes, zeta: float, mean: float | None = None):
    """Eq. (9): F - zeta * mean(F over the population) * (|V(phi)| - 2)^2.

    fitnesses: (P,) F_k of every tree of the population; sizes: (P,) node counts; ``mean``:
    the factor of the penalty, the population's mean F_k when ``fitnesses`` are only some of
    its trees (default: theirs); 1.0 is ``MiningConfig.penalty_factor='one'``.
    """
    fitnesses = np.asarray(fitnesses, dtype=float)
    sizes = np.asarray(sizes, dtype=float)
    if fitnesses.shape != sizes.shape or fitnesses.ndim != 1 or fitnesses.size == 0:
        raise ValueError(f"fitnesses and sizes must be equal-length 1-D arrays, got "
                         f"{fitnesses.shape} and {sizes.shape}")
    mean = fitnesses.mean() if mean is None else float(mean)
    return fitnesses - zeta * mean * (sizes - 2.0) ** 2
