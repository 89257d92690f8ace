"""Fitting the thresholds of a pTLTL tree to the data (paper IV-B, step 2).

Given the tree's shape, choose its thresholds theta to maximise the fitness of Eq. (6): reject
as many learner trajectories as possible while accepting every expert one. Two methods:

``dual_annealing`` -- as in the paper: scipy's dual annealing over the box of data ranges, on
    the objective ``-F(theta)`` when every expert is accepted and the fraction of rejected
    experts otherwise (so infeasible points are worse than any feasible one and still point
    towards feasibility).

``monotone`` (default) -- exact where it can be. In positive normal form robustness is
    non-decreasing in every ``<`` threshold and non-increasing in every ``>`` threshold
    (docs/semantics.md); call moving a threshold so that its atom gets harder to satisfy
    *tightening*. The thresholds that accept every expert are closed under loosening, and the
    number of rejected learners only grows with tightening, so the optimum lies on the boundary
    of the feasible set. Robustness is also 1-Lipschitz in the thresholds (every atom moves by the
    threshold's change, and min / max / time shifts do not amplify), so the smallest expert
    robustness ``g`` drops by at most ``t`` when thresholds tighten by ``t``: tightening by
    ``g - delta`` keeps every expert accepted with margin >= delta. Iterating that step is a
    Newton iteration that never overshoots and stops within ``delta`` of the boundary, so a
    one-parameter tree is solved exactly (up to ``delta``) in a few batched evaluations.
    Several parameters: ``restarts`` boundary points are found at once with batched
    robustness -- each restart first tightens along a random ray from the loosest corner,
    then one threshold at a time (random order, two passes) -- and the learners pick the best
    (ties: the tightest).

Pinned choices: thresholds range over the data range of their feature (experts and learners)
padded by 1% on each side; ``delta`` = ``margin`` (default 1e-6) of that range is the expert
margin kept at the boundary -- every expert keeps robustness >= delta at the fitted
thresholds, and the fitness of Eq. (6) is that of those thresholds; searches stop when the
bracket is narrower than delta (one parameter) or 1e-3 of the smallest range (several), or
after ``MAX_PROBES`` probes (the point kept is always feasible, so a capped search is still
valid, only possibly looser). A tree that rejects some expert even at its loosest thresholds
has fitness 0 (it is returned at its loosest).

Work is counted in *robustness evaluations*: one (threshold vector, trajectory) pair.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass, replace

import numpy as np
from scipy.optimize import dual_annealing

from ..logic import FALSE, TRUE, Atom, Formula, prepare_states, robustness, simplify, to_text
from .fitness import fitness
from .operators import shape_key, temporally_consistent

__all__ = ["MiningData", "FitResult", "fit_shape", "fit_thresholds", "fit_monotone",
           "fit_dual_annealing",
           "prune_constant_atoms"]

PAD, DELTA = 0.01, 1e-6


class MiningData:
    """Expert and learner trajectories prepared once for many threshold fits.

    experts: (N_E, T, k), learners: (N_L, T', k) float arrays (T' may differ from T).
    ``margin``: the expert robustness kept at fitted thresholds, as a fraction of each
    feature's data range (module docstring).
    """

    def __init__(self, experts, learners, margin: float = DELTA):
        if not 0 < margin < 0.5:
            raise ValueError(f"margin must be in (0, 0.5) of the feature range, got {margin}")
        experts, learners = np.asarray(experts, dtype=float), np.asarray(learners, dtype=float)
        for label, array in (("expert", experts), ("learner", learners)):
            if array.ndim != 3 or array.shape[0] == 0 or array.shape[1] == 0:
                raise ValueError(f"{label} states must have shape (N, T, k) with N, T >= 1, "
                                 f"got {array.shape}")
        if experts.shape[2] != learners.shape[2]:
            raise ValueError(f"expert and learner states have different feature counts: "
                             f"{experts.shape[2]} vs {learners.shape[2]}")
        self.experts, self.learners = prepare_states(experts), prepare_states(learners)
        self.n_experts, self.n_learners = experts.shape[0], learners.shape[0]
        self.n_features = experts.shape[2]
        lo = np.minimum(experts.min(axis=(0, 1)), learners.min(axis=(0, 1)))
        hi = np.maximum(experts.max(axis=(0, 1)), learners.max(axis=(0, 1)))
        self.feature_min, self.feature_max = lo, hi                   # (k,)
        span = np.where(hi > lo, hi - lo, np.maximum(1.0, np.abs(hi)))
        self.lower, self.upper = lo - PAD * span, hi + PAD * span     # (k,) threshold box
        self.delta = margin * span                                    # (k,) expert margin

    def evaluate(self, phi: Formula, params: np.ndarray):
        """Fitness (M,), expert robustness (M, N_E), learner robustness (M, N_L)."""
        rho_e = robustness(phi, self.experts, params=params)
        rho_l = robustness(phi, self.learners, params=params)
        return fitness(rho_e, rho_l), rho_e, rho_l


@dataclass(frozen=True)
class FitResult:
    """A tree with fitted thresholds, its Eq. (6) fitness and the work it took."""

    formula: Formula
    fitness: float
    evaluations: int


def _check(phi: Formula, data: MiningData) -> None:
    if not isinstance(data, MiningData):
        raise TypeError(f"data must be a MiningData, got {type(data).__name__}")
    if phi.max_index >= data.n_features:
        raise ValueError(f"formula reads feature {phi.max_index} but the data has only "
                         f"{data.n_features} features")


def _no_parameters(phi: Formula, data: MiningData) -> FitResult:
    score = data.evaluate(phi, np.zeros((1, 0)))[0][0]
    return FitResult(phi, float(score), data.n_experts + data.n_learners)


MAX_PROBES = 60


ACTIVE_EXPERTS = 4
"""Experts the boundary searches start from; more are added only when the check on all fails."""


def fit_monotone(phi: Formula, data: MiningData, rng: np.random.Generator,
                 restarts: int = 32) -> FitResult:
    """Tightest expert-accepting thresholds on the feasible boundary (module docstring)."""
    _check(phi, data)
    n = phi.n_params
    if n == 0:
        return _no_parameters(phi, data)
    index = np.array([a.index for a in phi.atoms])
    sign = np.array([-1.0 if a.op == "<" else 1.0 for a in phi.atoms])  # tightening direction
    loose = np.where(sign < 0, data.upper[index], data.lower[index])
    room = data.upper[index] - data.lower[index]          # how far each threshold can tighten
    delta = data.delta[index].min()
    tol = delta if n == 1 else 1e-3 * room.min()
    evaluations = 0

    def expert_robustness(u: np.ndarray, experts) -> np.ndarray:
        """Expert robustness at tightening u (K, n) -> (K, N_experts)."""
        nonlocal evaluations
        rho = robustness(phi, experts, params=loose + sign * u)
        evaluations += rho.size
        return rho

    def to_boundary(u: np.ndarray, direction: np.ndarray, experts) -> np.ndarray:
        """Move the feasible points ``u`` (K, n) along ``direction`` (K, n; max-norm 1, in
        threshold units) as far as every expert stays accepted with margin >= delta.

        Bracket search on the step length t for the last t with h(t) = margin - delta >= 0;
        h is 1-Lipschitz and non-increasing, so a probe at t moves lo up to t + h(t) when
        h(t) >= 0 and hi down to t + h(t) otherwise (exact in one probe where h has slope 1)."""
        with np.errstate(divide="ignore", invalid="ignore"):
            edge = np.where(direction > 0, (room - u) / direction, np.inf).min(axis=1)
        lo, hi = np.zeros(len(u)), edge
        for _ in range(MAX_PROBES):
            active = hi - lo > tol
            if not active.any():
                break
            t = ((lo + hi) / 2)[active]
            probe = u[active] + t[:, None] * direction[active]
            h = expert_robustness(probe, experts).min(axis=1) - delta
            ok = h >= 0
            lo[active] = np.where(ok, np.minimum(t + h, hi[active]), lo[active])
            hi[active] = np.where(ok, hi[active], np.maximum(t + h, lo[active]))
        return np.minimum(u + lo[:, None] * direction, room)

    if not expert_robustness(np.zeros((1, n)), data.experts).min() >= delta:
        return FitResult(phi.with_params(loose), 0.0, evaluations)

    # rays in units of each threshold's range and coordinate orders, one per restart; the
    # rays are stratified (evenly spread in angle for two thresholds, Dirichlet draws
    # otherwise) so they cover the boundary evenly
    k = 1 if n == 1 else restarts
    if n == 2:
        angle = (np.arange(k) + rng.random(k)) / k * (np.pi / 2)
        rays = np.stack([np.cos(angle), np.sin(angle)], axis=1) * room
    else:
        rays = rng.dirichlet(np.ones(n), size=k) * room
    orders = np.stack([rng.permutation(n) for _ in range(k)])

    def boundary_points(experts) -> np.ndarray:
        """Tighten along each ray from the loosest corner (those points are candidates too),
        then one threshold at a time: (2k, n) candidate points ((1, n) for one threshold)."""
        u = np.zeros((k, n))
        if n == 1:
            return to_boundary(u, np.ones((1, 1)), experts)
        u = to_boundary(u, rays / rays.max(axis=1, keepdims=True), experts)
        on_rays = u
        for step in range(n):
            u = to_boundary(u, np.eye(n)[orders[:, step]], experts)
        return np.concatenate([on_rays, u])

    # active set: search against a few experts, check on all, add the ones that broke
    # (the searches keep a margin of delta; half of it is allowed for rounding)
    active = np.arange(min(ACTIVE_EXPERTS, data.n_experts))
    while True:
        subset = data.experts if len(active) == data.n_experts else data.experts.subset(active)
        u = boundary_points(subset)
        rho = expert_robustness(u, data.experts)                       # (2k, N_E)
        broken = rho.min(axis=1) < delta / 2
        grown = np.union1d(active, np.argmin(rho[broken], axis=1))
        if not broken.any() or len(active) == data.n_experts:
            break
        active = grown if len(grown) > len(active) else np.arange(data.n_experts)
    params = loose + sign * u
    rho_l = robustness(phi, data.learners, params=params)
    evaluations += rho_l.size
    scores = fitness(rho, rho_l)
    tightness = (u / room).sum(axis=1)
    best = np.lexsort((-tightness, -scores))[0]
    return FitResult(phi.with_params(params[best]), float(scores[best]), evaluations)


def fit_dual_annealing(phi: Formula, data: MiningData, rng: np.random.Generator,
                       maxiter: int = 1000) -> FitResult:
    """The paper's path: scipy's dual annealing over the data-range box (module docstring)."""
    _check(phi, data)
    if phi.n_params == 0:
        return _no_parameters(phi, data)
    indices = [a.index for a in phi.atoms]
    bounds = list(zip(data.lower[indices], data.upper[indices]))
    margin = data.delta[indices].min()
    evaluations = 0

    def objective(theta: np.ndarray) -> float:
        nonlocal evaluations
        params = theta[None]
        rho_e = robustness(phi, data.experts, params=params)[0]
        evaluations += data.n_experts
        rejected = float((rho_e < margin).mean())          # below the expert margin
        if rejected > 0:
            return rejected
        evaluations += data.n_learners
        return -float((robustness(phi, data.learners, params=params)[0] <= 0).mean())

    loosest = np.array([data.upper[a.index] if a.op == "<" else data.lower[a.index]
                        for a in phi.atoms])
    result = dual_annealing(objective, bounds, maxiter=maxiter, x0=loosest,
                            seed=int(rng.integers(2**32)))
    theta = np.clip(result.x, data.lower[indices], data.upper[indices])
    score = data.evaluate(phi, theta[None])[0][0]
    evaluations += data.n_experts + data.n_learners
    return FitResult(phi.with_params(theta), float(score), evaluations)


def prune_constant_atoms(phi: Formula, data: MiningData) -> Formula:
    """Replace every atom whose truth is the same on all the data by ``true``/``false``, then
    simplify. Satisfaction of every expert and learner trajectory is unchanged (a positive
    robustness stays positive under min/max/shifts when raised to +inf, a non-positive one
    stays non-positive when lowered to -inf), so the fitness is too; the tree only gets
    smaller. Returns ``phi`` itself when pruning would leave no threshold.
    """
    def constant(atom: Atom) -> Formula | None:
        low, high = data.feature_min[atom.index], data.feature_max[atom.index]
        c = atom.threshold
        if (atom.op == "<" and c > high) or (atom.op == ">" and c < low):
            return TRUE
        if (atom.op == "<" and c <= low) or (atom.op == ">" and c >= high):
            return FALSE
        return None

    def go(node: Formula) -> Formula:
        if isinstance(node, Atom):
            return constant(node) or node
        return node.replace_children([go(c) for c in node.children]) if node.children else node

    pruned = simplify(go(phi))
    return pruned if pruned.n_params else phi


def fit_thresholds(phi: Formula, data: MiningData, rng: np.random.Generator,
                   method: str = "monotone", **options) -> FitResult:
    """Fit the thresholds of ``phi`` with ``method`` ``'monotone'`` or ``'dual_annealing'``."""
    if method == "monotone":
        return fit_monotone(phi, data, rng, **options)
    if method == "dual_annealing":
        return fit_dual_annealing(phi, data, rng, **options)
    raise ValueError(f"unknown threshold fitting method {method!r}; "
                     "use 'monotone' or 'dual_annealing'")


def fit_shape(phi: Formula, data: MiningData, seed: int, method: str = "monotone",
              **options) -> FitResult:
    """The thresholds of ``phi`` fitted with a generator seeded by (seed, its canonical shape),
    so the result depends on neither evaluation order nor process; then the atoms constant on
    the data pruned (when the pruned tree stays temporally consistent). What the GA and the
    exact search fit every tree with."""
    rng = np.random.default_rng([seed, zlib.crc32(to_text(shape_key(phi)).encode())])
    fit = fit_thresholds(phi, data, rng, method, **options)
    pruned = prune_constant_atoms(fit.formula, data)
    if pruned is not fit.formula and temporally_consistent(pruned):
        fit = replace(fit, formula=pruned)
    return fit


def _classification(phi: Formula, data: MiningData, params: np.ndarray):
    """Which experts and learners ``phi`` accepts at each threshold vector (K, n):
    (K, N_E) and (K, N_L) booleans."""
    return (robustness(phi, data.experts, params=params) > 0,
            robustness(phi, data.learners, params=params) > 0)


def _short_number(lo: float, hi: float) -> float:
    """The number of fewest significant digits in the middle half of [lo, hi] (its middle when
    no shorter one is)."""
    middle, quarter = (lo + hi) / 2, (hi - lo) / 4
    for digits in range(1, 17):
        value = float(f"{middle:.{digits}g}")
        if abs(value - middle) <= quarter:
            return value
    return middle


def readable_thresholds(phi: Formula, data: MiningData, probes: int = 48) -> Formula:
    """``phi`` with each threshold, one at a time in pre-order, moved to the middle of the
    interval over which ``phi`` accepts and rejects every expert and learner trace as it does
    now, at the fewest significant digits that stay in the middle half of that interval.

    Acceptance is monotone in each threshold, so the interval is found by bisection on both
    sides (``probes`` steps each; an interval reaching past the data ends at the data's extreme
    value). On a boolean-like feature this is the midpoint between its two values; on a
    continuous one it is midway between the tightest expert value and the nearest learner value
    the atom must cut (the max-margin rule). Classification of every trace is unchanged."""
    _check(phi, data)
    params = np.array(phi.params, dtype=float)
    if params.size == 0:
        return phi
    accepted = _classification(phi, data, params[None])

    def unchanged(points: np.ndarray, j: int) -> np.ndarray:
        grid = np.repeat(params[None], len(points), axis=0)
        grid[:, j] = points
        experts, learners = _classification(phi, data, grid)
        return (experts == accepted[0]).all(axis=1) & (learners == accepted[1]).all(axis=1)

    for j, atom in enumerate(phi.atoms):
        i = atom.index
        inner = np.array([params[j], params[j]])                     # classification as now
        outer = np.array([data.feature_min[i], data.feature_max[i]])
        if not unchanged(inner, j).all():
            continue                                                  # on a flip point
        keeps = unchanged(outer, j)
        for _ in range(probes):
            middle = (inner + outer) / 2
            same = unchanged(middle, j)
            inner = np.where(same, middle, inner)
            outer = np.where(same, outer, middle)
        lo = outer[0] if not keeps[0] else data.feature_min[i]
        hi = outer[1] if not keeps[1] else data.feature_max[i]
        if hi > lo:
            candidate = _short_number(lo, hi)
            if unchanged(np.array([candidate]), j)[0]:
                params[j] = candidate
    return phi.with_params(params)
