"""Trajectory constraint costs of Logic-CRL (paper IV-C, Eqs. 10-11, and the threshold d).

Pure functions on arrays:

- ``dense_cost(rho, alpha, upsilon)`` -- Eq. (10): ``C'(xi) = alpha C(xi) + (1 - alpha)/Upsilon
  CLIP(-rho, 0, Upsilon)`` with ``C(xi) = 1[rho <= 0]`` (violated iff robustness <= 0, the pinned
  semantics; the paper writes ``< 0``).  ``C'`` lies in ``[0, 1]``; it is ``0`` exactly on
  satisfying trajectories and at least ``alpha`` on violating ones.
- ``step_costs(traj_cost, horizon, delay)`` -- Eq. (11): uniform redistribution, every one of the T
  transitions of a trajectory carries the trajectory's ``C'`` as its step cost (the cost critic
  then learns the expectation of Eq. 11 over the replay buffer).  ``delay=True`` is the ablation
  ILCL-Delay: the whole ``C'`` is charged at the last step only.
- ``cost_threshold(eps, alpha, n_xi)`` -- the threshold of IV-C: ``d = eps * alpha / N_xi``.

What the threshold constrains (our reading of Eq. 12, pinned): the Lagrangian term of Eq. (12) is
``sum_t lambda (C'_t - d)`` over the T steps; with uniform redistribution ``C'_t = C'(xi)`` for
every t, so the constraint is ``E[C'(xi)] <= d`` (the per-step mean of the redistributed cost,
which equals the trajectory cost).  As ``C'(xi) >= alpha`` on a violating trajectory, this bounds
the violation probability by ``d / alpha = eps / N_xi``: fewer than one violation (eps < 1) is
expected among N_xi trajectories of the policy.  The multiplier update compares the measured
``mean C'(xi)`` of the policy's latest trajectories with ``d`` (see ``lagrange``).
"""

from __future__ import annotations

import numpy as np

__all__ = ["violation", "dense_cost", "step_costs", "cost_threshold"]


def _rho(rho) -> np.ndarray:
    rho = np.asarray(rho, dtype=np.float64)
    if np.isnan(rho).any():
        raise ValueError("robustness contains NaN")
    return rho


def violation(rho) -> np.ndarray:
    """``C(xi) = 1[rho <= 0]`` as float64, same shape as ``rho`` (N,)."""
    return (_rho(rho) <= 0.0).astype(np.float64)


def dense_cost(rho, alpha: float = 0.5, upsilon: float = 1.0) -> np.ndarray:
    """Eq. (10): dense trajectory cost ``C'(xi)`` in [0, 1] of robustness values ``rho`` (N,).

    ``alpha`` in [0, 1] mixes the binary violation with the truncated negative robustness;
    ``upsilon > 0`` caps the impact of large violations.  ``rho = -inf`` gives 1, ``+inf`` gives 0.
    """
    if not 0.0 <= alpha <= 1.0:
        raise ValueError(f"alpha must be in [0, 1], got {alpha}")
    if not upsilon > 0.0:
        raise ValueError(f"upsilon must be positive, got {upsilon}")
    rho = _rho(rho)
    # Eq. (10): dense cost
    return alpha * (rho <= 0.0) + (1.0 - alpha) / upsilon * np.clip(-rho, 0.0, upsilon)


def step_costs(traj_cost, horizon: int, delay: bool = False, out: np.ndarray | None = None):
    """Eq. (11): per-step costs (N, T) of trajectory costs (N,).

    Uniform (default): ``c[i, t] = traj_cost[i]`` for every t.  ``delay=True`` (ILCL-Delay):
    ``c[i, T-1] = traj_cost[i]`` and 0 elsewhere.  ``out`` (N, T) is written in place if given.
    """
    c = np.asarray(traj_cost, dtype=np.float64)
    if c.ndim != 1:
        raise ValueError(f"trajectory costs must be (N,), got shape {c.shape}")
    if int(horizon) != horizon or horizon < 1:
        raise ValueError(f"horizon must be a positive int, got {horizon}")
    if out is None:
        out = np.empty((c.shape[0], int(horizon)), dtype=np.float64)
    elif out.shape != (c.shape[0], horizon):
        raise ValueError(f"out must have shape {(c.shape[0], horizon)}, got {out.shape}")
    if delay:
        out[:] = 0.0
        out[:, -1] = c
    else:
        # Eq. (11): uniform redistribution, every transition carries C'(xi)
        out[:] = c[:, None]
    return out


def cost_threshold(eps: float = 0.5, alpha: float = 0.5, n_xi: int = 10) -> float:
    """The threshold of IV-C: ``d = eps * alpha / N_xi``."""
    if not 0.0 < eps:
        raise ValueError(f"eps must be positive, got {eps}")
    if not 0.0 <= alpha <= 1.0:
        raise ValueError(f"alpha must be in [0, 1], got {alpha}")
    if int(n_xi) != n_xi or n_xi < 1:
        raise ValueError(f"n_xi must be a positive int, got {n_xi}")
    return float(eps) * float(alpha) / int(n_xi)
