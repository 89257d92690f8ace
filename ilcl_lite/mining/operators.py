"""Logic trees for GA-TL-Mining (paper IV-B): basis trees, random trees and the three
genetic operators CROSSOVER, MUTATION-R and MUTATION-A, plus the validity rules.

Trees are ordinary ``ilcl_lite.logic`` formulas in positive normal form without ``Not`` nodes
(``!(x < c)`` is the atom ``x > c``; ``simplify`` rewrites it). A node is addressed by its
*path*, the tuple of child positions from the root. New atoms get the placeholder threshold 0:
thresholds are fitted afterwards (``thresholds.py``), so only a tree's shape matters here.

Choices the paper leaves open, pinned here:
- Temporal consistency ("every non-root node has an ancestor with a temporal operator"): we
  read ancestor-or-self -- a non-root node must be temporal or lie below a temporal node. The
  paper's own example forbids ``mu1 & G mu2`` because of ``mu1`` only, and this reading
  admits Table I's ``G a & (b U c)``.
- Depth: ``Formula.depth`` counts levels (a leaf has depth 1); random trees grow while their
  depth is at most ``d_R`` (so at most d_R + 1 levels).
- MUTATION-R removing a node removes its subtree and collapses the nearest binary ancestor
  to the other operand (a unary parent left without its child is removed too); the root is
  never removed (it is replaced instead).
- MUTATION-A inserting a binary operator gives the new node a fresh random atom as the other
  operand, on a random side.
- Every operator returns None when it cannot produce a valid tree; callers retry.
"""

from __future__ import annotations

from typing import Iterator, Sequence

import numpy as np

from ..logic import (Always, And, Atom, Eventually, Formula, Next, Or, Release, Until, canonical,
                     simplify)
from ..logic.syntax import TEMPORAL

__all__ = [
    "Path", "node_paths", "subtree", "replace_subtree", "temporally_consistent",
    "basis_trees", "random_atom", "random_tree", "crossover", "mutation_r", "mutation_a",
    "shape_key", "UNARY_OPERATORS", "BINARY_OPERATORS",
]

Path = tuple[int, ...]
UNARY_OPERATORS = (Next, Eventually, Always)
BINARY_OPERATORS = (And, Or, Until, Release)


def node_paths(phi: Formula) -> Iterator[tuple[Path, Formula]]:
    """Every (path, node) of ``phi`` in pre-order."""
    stack: list[tuple[Path, Formula]] = [((), phi)]
    while stack:
        path, node = stack.pop()
        yield path, node
        for i in reversed(range(len(node.children))):
            stack.append((path + (i,), node.children[i]))


def subtree(phi: Formula, path: Path) -> Formula:
    for i in path:
        phi = phi.children[i]
    return phi


def replace_subtree(phi: Formula, path: Path, new: Formula) -> Formula:
    """``phi`` with the node at ``path`` replaced by ``new``."""
    if not path:
        return new
    children = list(phi.children)
    children[path[0]] = replace_subtree(children[path[0]], path[1:], new)
    return phi.replace_children(children)


def temporally_consistent(phi: Formula) -> bool:
    """Every non-root node is temporal or has a temporal ancestor (see module docstring)."""
    def ok(node: Formula, covered: bool) -> bool:
        covered = covered or isinstance(node, TEMPORAL)
        return all((covered or isinstance(c, TEMPORAL)) and ok(c, covered)
                   for c in node.children) if node.children else True

    return ok(phi, False)


def shape_key(phi: Formula) -> Formula:
    """What duplicate avoidance hashes: the canonical form with thresholds ignored."""
    return canonical(phi.with_zero_params())


def random_atom(dims: Sequence[int], rng: np.random.Generator) -> Atom:
    """A pAP ``s[i] < theta`` or ``s[i] > theta`` on a random dimension of ``dims``."""
    return Atom(int(rng.choice(dims)), "<" if rng.random() < 0.5 else ">", 0.0)


def basis_trees(dims: Sequence[int]) -> list[Formula]:
    """The 6k + 8k^2 basis trees over the state dimensions ``dims`` (k = len(dims)):
    X mu, F mu, G mu for the 2k pAPs, and mu1 U mu2, mu1 R mu2 for the 4k^2 ordered pairs."""
    atoms = [Atom(int(i), op, 0.0) for i in dims for op in ("<", ">")]
    unary = [op(mu) for op in UNARY_OPERATORS for mu in atoms]
    binary = [op(a, b) for op in (Until, Release) for a in atoms for b in atoms]
    return unary + binary


def _inject(phi: Formula, dims, rng) -> Formula:
    """Insert a random operator as the parent of a random node (MUTATION-A's move)."""
    paths = list(node_paths(phi))
    path, node = paths[rng.integers(len(paths))]
    operators = UNARY_OPERATORS + BINARY_OPERATORS
    op = operators[rng.integers(len(operators))]
    if op in UNARY_OPERATORS:
        new = op(node)
    else:
        other = random_atom(dims, rng)
        new = op(node, other) if rng.random() < 0.5 else op(other, node)
    return replace_subtree(phi, path, new)


def _valid(phi: Formula | None, max_size: int) -> Formula | None:
    if phi is None:
        return None
    phi = simplify(phi)
    if phi.n_params == 0 or phi.size > max_size or not temporally_consistent(phi):
        return None
    return phi


def random_tree(basis: Sequence[Formula], dims, rng: np.random.Generator, *, depth: int = 3,
                p_stop: float = 0.1, max_size: int = 15, attempts: int = 20) -> Formula:
    """A random tree grown from a random basis tree (d_R = depth, p_R = p_stop)."""
    phi = basis[rng.integers(len(basis))]
    while phi.depth <= depth and rng.random() >= p_stop:
        for _ in range(attempts):
            grown = _valid(_inject(phi, dims, rng), max_size)
            if grown is not None:
                phi = grown
                break
        else:
            break
    return phi


def crossover(a: Formula, b: Formula, rng: np.random.Generator, *,
              max_size: int = 15) -> list[Formula]:
    """CROSSOVER: swap a random subtree of ``a`` with a random subtree of ``b``; the valid
    children among the two."""
    pa, sa = list(node_paths(a))[rng.integers(a.size)]
    pb, sb = list(node_paths(b))[rng.integers(b.size)]
    children = (_valid(replace_subtree(a, pa, sb), max_size),
                _valid(replace_subtree(b, pb, sa), max_size))
    return [c for c in children if c is not None]


def _replacement(node: Formula, dims, rng) -> Formula:
    """A random node of the same type (pAP, unary or binary operator) in place of ``node``;
    a true/false leaf (left by pruning, e.g. in ``X true``) counts as a pAP slot."""
    if not node.children:
        return random_atom(dims, rng)
    family = UNARY_OPERATORS if len(node.children) == 1 else BINARY_OPERATORS
    others = [op for op in family if op is not type(node)]
    return others[rng.integers(len(others))](*node.children)


def mutation_r(phi: Formula, dims, rng: np.random.Generator, *,
               max_size: int = 15) -> Formula | None:
    """MUTATION-R: replace a random node by one of the same type, or remove it with its
    descendants (see the module docstring for how the tree closes up)."""
    path, node = list(node_paths(phi))[rng.integers(phi.size)]
    if rng.random() < 0.5:
        return _valid(replace_subtree(phi, path, _replacement(node, dims, rng)), max_size)
    while path and len(subtree(phi, path[:-1]).children) == 1:
        path = path[:-1]                       # a unary parent cannot keep an empty slot
    if not path:
        return _valid(replace_subtree(phi, (), _replacement(phi, dims, rng)), max_size)
    parent = path[:-1]
    sibling = subtree(phi, parent).children[1 - path[-1]]
    return _valid(replace_subtree(phi, parent, sibling), max_size)


def mutation_a(phi: Formula, dims, rng: np.random.Generator, *,
               max_size: int = 15) -> Formula | None:
    """MUTATION-A: insert a random operator as the parent of a random node (None when the
    insertion simplifies away, e.g. G above G)."""
    grown = _valid(_inject(phi, dims, rng), max_size)
    return grown if grown is not None and grown.size > phi.size else None

