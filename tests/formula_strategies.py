"""Hypothesis strategies shared by the logic tests: random pTLTL formulas and traces.

Thresholds are drawn from a small grid and trace values from the same grid, so ties
(``x == c``) are common and the strict ``<`` of the semantics is exercised.
"""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st

from ilcl_lite.logic import (FALSE, TRUE, Always, And, Atom, Eventually, Next, Not, Or, Release,
                             Until)

GRID = (-1.0, -0.5, 0.0, 0.5, 1.0)
K = 3  # state dimension of random traces


def atoms(k: int = K):
    return st.builds(Atom, st.integers(0, k - 1), st.sampled_from("<>"), st.sampled_from(GRID))


def literals(k: int = K):
    return st.one_of(atoms(k), atoms(k).map(Not))


def formulas(k: int = K, max_leaves: int = 8, constants: bool = True):
    """Random formulas over every operator of Eq. (1)."""
    leaves = st.one_of(literals(k), st.sampled_from([TRUE, FALSE])) if constants else literals(k)

    def extend(children):
        unary = st.sampled_from([Next, Eventually, Always])
        binary = st.sampled_from([And, Or, Until, Release])
        return st.one_of(st.builds(lambda op, c: op(c), unary, children),
                         st.builds(lambda op, a, b: op(a, b), binary, children, children))

    return st.recursive(leaves, extend, max_leaves=max_leaves)


def pnf_formulas(k: int = K, max_leaves: int = 8):
    """Formulas without negation or constants (positive normal form over plain atoms)."""
    def extend(children):
        unary = st.sampled_from([Next, Eventually, Always])
        binary = st.sampled_from([And, Or, Until, Release])
        return st.one_of(st.builds(lambda op, c: op(c), unary, children),
                         st.builds(lambda op, a, b: op(a, b), binary, children, children))

    return st.recursive(atoms(k), extend, max_leaves=max_leaves)


@st.composite
def traces(draw, k: int = K, max_t: int = 6, max_n: int = 4, min_t: int = 1):
    """A batch of traces (N, T, k) with values on the threshold grid."""
    n = draw(st.integers(1, max_n))
    t = draw(st.integers(min_t, max_t))
    values = draw(st.lists(st.sampled_from(GRID + (0.25, -0.25)), min_size=n * t * k,
                           max_size=n * t * k))
    return np.array(values, dtype=float).reshape(n, t, k)
