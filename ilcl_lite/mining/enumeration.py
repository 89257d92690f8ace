"""Exact search of small trees for GA-TL-Mining: every formula shape up to a node count, fitted.

``enumerate_shapes(dims, max_size)`` builds the shapes bottom-up by node count, cheapest first:
size 1 is the 2k atoms ``s[i] < 0`` and ``s[i] > 0`` over the k dimensions ``dims`` (both
directions, so ``!`` is never needed), size n applies ``X F G`` to every shape of size n - 1 and
``& | U R`` to every pair of shapes whose sizes add up to n - 1. A candidate is kept only when
``simplify`` leaves it at n nodes (``G G f`` is ``G f``, already enumerated) and its ``shape_key``
(canonical form, thresholds ignored; ``&``/``|`` commute) is new, so each shape comes once.
Every shape is a building block of larger ones; only the temporally consistent ones (the GA's
rule, ``operators.temporally_consistent``) are candidates for a constraint.

``exact_search(fit, dims, max_size)`` fits the thresholds of the candidates one size at a time
(``fit``: a batch fitter such as the GA's, or ``fit_shapes(data)``: the monotone fit of
``thresholds.py``, seeded per shape as in the GA) and returns them ranked by fitness, then size.
It stops after the first size that holds a perfect separator (fitness 1): every larger tree is
worse by size; or when its budget of shapes is spent. This is the exact search of
``MiningConfig.exact_size`` on data with continuous features; on discrete features the
truth-table search of ``signatures.py`` reaches larger trees in the same time.

Choice pinned here: placeholder thresholds are all 0, so ``A & A`` collapses to ``A`` even where
the two copies of ``A`` would get different thresholds; such trees are left to the GA.
"""

from __future__ import annotations

import logging
from typing import Callable, Iterator, Sequence

from ..logic import Atom, Formula, simplify
from .operators import BINARY_OPERATORS, UNARY_OPERATORS, shape_key, temporally_consistent
from .thresholds import FitResult, MiningData, fit_shape

__all__ = ["enumerate_shapes", "exact_search", "fit_shapes", "COMMUTATIVE"]

COMMUTATIVE = BINARY_OPERATORS[:2]
"""``&`` and ``|``: one operand order is enough."""

logger = logging.getLogger(__name__)
Fitter = Callable[[list[Formula]], list[FitResult]]


def enumerate_shapes(dims: Sequence[int], max_size: int) -> Iterator[list[Formula]]:
    """The shapes of 1, 2, ..., ``max_size`` nodes over ``dims``, one list per size (module
    docstring); each shape is its canonical form with thresholds 0, and comes once."""
    dims = [int(i) for i in dims]
    if not dims or min(dims) < 0:
        raise ValueError(f"dims must be a non-empty list of state indices >= 0, got {dims}")
    if max_size < 1:
        raise ValueError(f"max_size must be >= 1, got {max_size}")
    seen: set[Formula] = set()
    levels: list[list[Formula]] = [[]]                 # levels[n]: the shapes of n nodes

    def keep(candidates, size: int) -> list[Formula]:
        kept = []
        for phi in candidates:
            phi = simplify(phi)
            if phi.size != size:
                continue
            key = shape_key(phi)
            if key not in seen:
                seen.add(key)
                kept.append(key)
        return kept

    for size in range(1, max_size + 1):
        if size == 1:
            level = keep((Atom(i, op, 0.0) for i in dims for op in ("<", ">")), 1)
        else:
            level = keep((op(child) for op in UNARY_OPERATORS for child in levels[size - 1]),
                         size)
            for left in range(1, size - 1):
                right = size - 1 - left
                for op in BINARY_OPERATORS:
                    if op in COMMUTATIVE and left > right:
                        continue
                    level += keep(_pairs(op, levels[left], levels[right], left == right), size)
        levels.append(level)
        yield level


def _pairs(op, lefts: list[Formula], rights: list[Formula], same: bool) -> Iterator[Formula]:
    """``op(a, b)`` over lefts x rights (one order of each pair for ``&``/``|`` on one level)."""
    for i, a in enumerate(lefts):
        start = i + 1 if same and op in COMMUTATIVE else 0
        for b in rights[start:]:
            yield op(a, b)


def fit_shapes(data: MiningData, seed: int = 0, restarts: int = 32) -> Fitter:
    """A batch fitter for ``exact_search``: the monotone fit of each shape with a generator
    seeded by (seed, shape) as in the GA, then constant atoms pruned (when that stays
    temporally consistent)."""
    def fit(shapes: list[Formula]) -> list[FitResult]:
        return [fit_shape(phi, data, seed, "monotone", restarts=restarts) for phi in shapes]

    return fit


def exact_search(fit: Fitter, dims: Sequence[int], max_size: int, *,
                 stop_at_perfect: bool = True, budget: int | None = None,
                 chunk: int = 64) -> tuple[list[tuple[Formula, FitResult]], int]:
    """Fit every temporally consistent shape of at most ``max_size`` nodes over ``dims``, one
    size at a time (after the first size with a perfect separator, none larger when
    ``stop_at_perfect``), ``chunk`` shapes per call of ``fit``, at most ``budget`` shapes
    (None: no limit). Returns the (shape, fitted tree) pairs
    ranked by fitness (highest first), then the fitted tree's size, then enumeration order; and
    the largest size whose shapes were all fitted."""
    found: list[tuple[Formula, FitResult]] = []
    complete = 0
    for level in enumerate_shapes(dims, max_size):
        shapes = [phi for phi in level if phi.n_params and temporally_consistent(phi)]
        for start in range(0, len(shapes), chunk):
            part = shapes[start:start + chunk]
            if budget is not None and len(found) + len(part) > budget:
                return _ranked(found), complete
            found += zip(part, fit(part))
        complete = level[0].size
        logger.info("exact search: %d trees of %d nodes fitted", len(shapes), complete)
        if stop_at_perfect and any(r.fitness >= 1.0 for _, r in found):
            break
    return _ranked(found), complete


def _ranked(found: list[tuple[Formula, FitResult]]) -> list[tuple[Formula, FitResult]]:
    order = sorted(range(len(found)),
                   key=lambda i: (-found[i][1].fitness, found[i][1].formula.size, i))
    return [found[i] for i in order]
