"""pTLTL syntax trees (paper Eq. 1, section III-B).

A formula is an immutable, hashable tree in positive normal form::

    phi ::= true | false | mu | !mu | phi & phi | phi | phi
          | X phi | F phi | G phi | phi U phi | phi R phi

with parametric atomic predicates (pAPs) ``mu = (s[i] < theta)`` or ``(s[i] > theta)``; the
paper writes both as ``a * s[i] < theta'`` with ``a in {-1, +1}``.  We store the comparison and
the threshold as written in the text (``s[i] > c`` keeps ``c``, not ``-c``), so the parameter
of an atom is exactly the number a person reads.

Parameters: every atom threshold is one parameter; ``phi.params`` lists them in a fixed
pre-order (node, then children left to right) and ``phi.with_params(theta)`` rebuilds the tree
with new thresholds in that order.  Feature names are a printing concern: atoms store the
state index only, and ``to_text(phi, names)`` (module ``text``) renders names.

Choices the paper leaves open, pinned here:
- ``&`` and ``|`` are binary nodes (the GA operates on binary trees; the parser builds
  left-associated chains), so ``size`` counts ``a & b & c`` as 5 nodes.
- ``!`` applies to atoms only (positive normal form); ``Not(Atom)`` is a node of its own with
  the atom as its single child, so ``size(!mu) == 2``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterator, Sequence

import numpy as np

__all__ = [
    "Formula", "Top", "Bottom", "TRUE", "FALSE", "Atom", "Not", "And", "Or",
    "Next", "Eventually", "Always", "Until", "Release",
    "UNARY_TEMPORAL", "BINARY_TEMPORAL", "TEMPORAL", "BOOLEAN_BINARY",
]


class Formula:
    """Base class of every pTLTL node. Subclasses are frozen dataclasses."""

    __slots__ = ()

    #: child nodes, left to right (empty for leaves)
    @property
    def children(self) -> tuple["Formula", ...]:
        return ()

    def replace_children(self, children: Sequence["Formula"]) -> "Formula":
        """The same operator over new children (leaves return themselves)."""
        if children:
            raise ValueError(f"{type(self).__name__} has no children")
        return self

    # -- traversal ---------------------------------------------------------------------------
    def preorder(self) -> Iterator["Formula"]:
        """Every node, parent before children, left to right."""
        stack: list[Formula] = [self]
        while stack:
            node = stack.pop()
            yield node
            stack.extend(reversed(node.children))

    @property
    def size(self) -> int:
        """Number of nodes |V(phi)| (the GA's tree-size penalty, Eq. 9)."""
        return sum(1 for _ in self.preorder())

    @property
    def depth(self) -> int:
        """Height of the tree: 1 for a leaf."""
        return 1 + max((c.depth for c in self.children), default=0)

    @property
    def atoms(self) -> tuple["Atom", ...]:
        """The atoms in pre-order (one per parameter; repeats kept)."""
        return tuple(n for n in self.preorder() if isinstance(n, Atom))

    @property
    def n_params(self) -> int:
        return len(self.atoms)

    @property
    def params(self) -> np.ndarray:
        """Thresholds of the atoms in pre-order, shape (n_params,) float64."""
        return np.array([a.threshold for a in self.atoms], dtype=np.float64)

    @property
    def max_index(self) -> int:
        """Largest state index any atom reads (-1 when there are no atoms)."""
        return max((a.index for a in self.atoms), default=-1)

    def with_params(self, theta) -> "Formula":
        """A new formula whose atom thresholds are ``theta`` (pre-order), shape (n_params,)."""
        theta = np.asarray(theta, dtype=np.float64)
        if theta.shape != (self.n_params,):
            raise ValueError(f"with_params: expected {self.n_params} thresholds for {self}, "
                             f"got shape {theta.shape}")
        values = iter(theta.tolist())

        def rebuild(node: Formula) -> Formula:
            if isinstance(node, Atom):
                return Atom(node.index, node.op, next(values))
            if not node.children:
                return node
            return node.replace_children([rebuild(c) for c in node.children])

        return rebuild(self)

    def with_zero_params(self) -> "Formula":
        """The shape of the formula: every threshold set to 0 (a cache key that ignores theta)."""
        return self.with_params(np.zeros(self.n_params))

    # -- operator sugar for notebooks --------------------------------------------------------
    def __and__(self, other: "Formula") -> "Formula":
        return And(self, _check_formula(other, "&"))

    def __or__(self, other: "Formula") -> "Formula":
        return Or(self, _check_formula(other, "|"))

    def __invert__(self) -> "Formula":
        return Not(self)

    # -- printing (implemented in .text to keep one idea per module) -------------------------
    def __str__(self) -> str:
        from .text import to_text
        return to_text(self)

    def _repr_latex_(self) -> str:
        from .text import to_latex
        return "$" + to_latex(self) + "$"


def _check_formula(value, where: str) -> Formula:
    if not isinstance(value, Formula):
        raise TypeError(f"operand of {where!r} must be a Formula, got {type(value).__name__}")
    return value


@dataclass(frozen=True, slots=True, repr=False)
class Top(Formula):
    """``true``: robustness +inf everywhere."""

    def __repr__(self) -> str:
        return "TRUE"


@dataclass(frozen=True, slots=True, repr=False)
class Bottom(Formula):
    """``false``: robustness -inf everywhere."""

    def __repr__(self) -> str:
        return "FALSE"


TRUE = Top()
FALSE = Bottom()


@dataclass(frozen=True, slots=True)
class Atom(Formula):
    """Parametric atom ``s[index] < threshold`` (op ``'<'``) or ``s[index] > threshold``.

    Robustness: ``threshold - s[index]`` for ``<`` and ``s[index] - threshold`` for ``>``.
    """

    index: int
    op: str
    threshold: float

    def __post_init__(self):
        if isinstance(self.index, bool) or not isinstance(self.index, (int, np.integer)):
            raise TypeError(f"Atom index must be an int, got {self.index!r}")
        if self.index < 0:
            raise ValueError(f"Atom index must be >= 0, got {self.index}")
        if self.op not in ("<", ">"):
            raise ValueError(f"Atom op must be '<' or '>', got {self.op!r}")
        try:
            threshold = float(self.threshold)
        except (TypeError, ValueError):
            raise TypeError(
                f"Atom threshold must be a real number, got {self.threshold!r}") from None
        if not math.isfinite(threshold):
            raise ValueError(f"Atom threshold must be finite, got {self.threshold!r}")
        object.__setattr__(self, "index", int(self.index))
        object.__setattr__(self, "threshold", threshold + 0.0)  # -0.0 -> 0.0

    @property
    def sign(self) -> int:
        """The paper's ``a``: +1 for ``s[i] < theta``, -1 for ``s[i] > theta``."""
        return 1 if self.op == "<" else -1


@dataclass(frozen=True, slots=True)
class Not(Formula):
    """``!mu``: negation of an atom (positive normal form allows no other negation)."""

    child: Atom

    def __post_init__(self):
        if not isinstance(self.child, Atom):
            raise TypeError("Not applies to atoms only (positive normal form), "
                            f"got {type(self.child).__name__}")

    @property
    def children(self):
        return (self.child,)

    def replace_children(self, children):
        (child,) = children
        return Not(child)


@dataclass(frozen=True, slots=True)
class _Unary(Formula):
    child: Formula

    def __post_init__(self):
        _check_formula(self.child, type(self).__name__)

    @property
    def children(self):
        return (self.child,)

    def replace_children(self, children):
        (child,) = children
        return type(self)(child)


@dataclass(frozen=True, slots=True)
class _Binary(Formula):
    left: Formula
    right: Formula

    def __post_init__(self):
        _check_formula(self.left, type(self).__name__)
        _check_formula(self.right, type(self).__name__)

    @property
    def children(self):
        return (self.left, self.right)

    def replace_children(self, children):
        left, right = children
        return type(self)(left, right)


@dataclass(frozen=True, slots=True)
class And(_Binary):
    """``left & right``: robustness min."""


@dataclass(frozen=True, slots=True)
class Or(_Binary):
    """``left | right``: robustness max."""


@dataclass(frozen=True, slots=True)
class Next(_Unary):
    """``X child``: strong next, ``rho(child, t+1)`` and -inf at the last position."""


@dataclass(frozen=True, slots=True)
class Eventually(_Unary):
    """``F child``: max of ``rho(child)`` over ``[t, T-1]``."""


@dataclass(frozen=True, slots=True)
class Always(_Unary):
    """``G child``: min of ``rho(child)`` over ``[t, T-1]``."""


@dataclass(frozen=True, slots=True)
class Until(_Binary):
    """``left U right``: max over t' >= t of min(rho(right, t'), min_{t<=t''<t'} rho(left, t''))."""


@dataclass(frozen=True, slots=True)
class Release(_Binary):
    """``left R right``: min over t' >= t of max(rho(right, t'), max_{t<=t''<t'} rho(left, t''))."""


UNARY_TEMPORAL = (Next, Eventually, Always)
BINARY_TEMPORAL = (Until, Release)
TEMPORAL = UNARY_TEMPORAL + BINARY_TEMPORAL
BOOLEAN_BINARY = (And, Or)
