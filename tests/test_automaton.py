"""TLTL -> DFA: acceptance equals robustness > 0 (ties, T = 1, every operator), minimal sizes,
shape caching, lazy tables for many atoms, input errors.

Oracles: ``satisfied`` (robustness > 0), flloat's ``truth`` (an independent LTLf
implementation), and a direct recursive boolean semantics over abstract letters written here.
"""

from __future__ import annotations

import itertools
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from formula_strategies import formulas, traces
from ilcl_lite.logic import (FALSE, TRUE, Always, And, Atom, Eventually, Next, Not, Or, Release,
                             Until, parse, satisfied, to_dfa)
from ilcl_lite.logic.automaton import EAGER_MAX_PROPS
from ilcl_lite.logic.progression import slotted, to_formula, to_ltlf
from ilcl_lite.task_specs import get_task

PROPERTY = settings(max_examples=300, deadline=None)


# -- reference semantics on abstract letters (words of bit masks over slots) --------------------
def holds(node, word, t: int) -> bool:
    """Pinned boolean semantics at position t of ``word`` (list of int bit masks), slot atoms."""
    n = len(word)
    if isinstance(node, Atom):
        return bool((word[t] >> node.index) & 1)
    if node is TRUE or type(node) is type(TRUE):
        return True
    if node is FALSE or type(node) is type(FALSE):
        return False
    if isinstance(node, And):
        return holds(node.left, word, t) and holds(node.right, word, t)
    if isinstance(node, Or):
        return holds(node.left, word, t) or holds(node.right, word, t)
    if isinstance(node, Next):
        return t + 1 < n and holds(node.child, word, t + 1)
    if isinstance(node, Eventually):
        return any(holds(node.child, word, u) for u in range(t, n))
    if isinstance(node, Always):
        return all(holds(node.child, word, u) for u in range(t, n))
    if isinstance(node, Until):
        return any(holds(node.right, word, u) and all(holds(node.left, word, v)
                                                       for v in range(t, u)) for u in range(t, n))
    if isinstance(node, Release):
        return all(holds(node.right, word, u) or any(holds(node.left, word, v)
                                                      for v in range(t, u)) for u in range(t, n))
    raise TypeError(type(node).__name__)


def dfa_accepts_word(dfa, word) -> bool:
    q = dfa.initial
    for letter in word:
        q = dfa.transition(q, letter)
    return q in dfa.accepting


# -- flloat as a second oracle ---------------------------------------------------------------
_FLLOAT = None


def flloat_formula(shape):
    global _FLLOAT
    if _FLLOAT is None:
        from flloat.parser.ltlf import LTLfParser
        _FLLOAT = LTLfParser()
    return _FLLOAT(to_ltlf(shape))


def letters_of(dfa, states) -> np.ndarray:
    return dfa.letters(states)


# -- acceptance == robustness > 0 --------------------------------------------------------------
@PROPERTY
@given(phi=formulas(), batch=traces())
def test_accepts_equals_satisfied(phi, batch):
    dfa = to_dfa(phi)
    expected = satisfied(phi, batch)
    np.testing.assert_array_equal(dfa.accepts(batch), expected)
    for trace, want in zip(batch, expected):
        assert dfa.accepts(trace) == bool(want)


@PROPERTY
@given(phi=formulas(), batch=traces(max_t=3, max_n=2))
def test_length_one_traces(phi, batch):
    one = batch[:, :1]
    np.testing.assert_array_equal(to_dfa(phi).accepts(one), satisfied(phi, one))


@settings(max_examples=60, deadline=None)
@given(phi=formulas(max_leaves=6), batch=traces(max_t=5, max_n=2))
def test_flloat_truth_agrees(phi, batch):
    dfa = to_dfa(phi)
    shape = to_formula(slotted(phi)[0])
    reference = flloat_formula(shape)
    letters = letters_of(dfa, batch)
    for trace, word in zip(batch, letters):
        flloat_trace = [{f"p{j}": bool((int(w) >> j) & 1) for j in range(dfa.n_props)}
                        for w in word]
        assert dfa.accepts(trace) == bool(reference.truth(flloat_trace, 0))


@settings(max_examples=150, deadline=None)
@given(phi=formulas(max_leaves=7), data=st.data())
def test_abstract_letters_agree_with_direct_semantics(phi, data):
    """Also letters the reals cannot produce (x < 0 and x > 1 both true): the automaton is
    correct over all of 2^AP, not only over realisable labels."""
    dfa = to_dfa(phi)
    shape = to_formula(slotted(phi)[0])
    n_letters = 1 << dfa.n_props
    word = data.draw(st.lists(st.integers(0, n_letters - 1), min_size=1, max_size=6))
    assert dfa_accepts_word(dfa, word) == holds(shape, word, 0)


SMALL = [
    "F a", "G a", "X a", "a U b", "a R b", "X X a", "G F a", "F G a", "a U (b U a)",
    "(a R b) | X a", "G (a | X b)", "F (a & X b)", "!a U (b & !a)", "X G a", "G (a U b)",
    "(F a) & (F b)", "a & X !a", "true", "false", "X true", "a R false", "(a U b) R a",
]


def small_formula(text: str):
    """``a`` is ``s0 < 0.5``, ``b`` is ``s1 > 0.5`` (so ``!a`` is the literal ``s0 > 0.5``)."""
    return parse(re.sub(r"\bb\b", "(s1 > 0.5)", re.sub(r"\ba\b", "(s0 < 0.5)", text)))


@pytest.mark.parametrize("text", SMALL)
def test_exhaustive_small_formulas(text):
    """All traces up to length 5 over all letters (abstract words and real-valued traces with
    every tie pattern) against the direct semantics and the robustness."""
    phi = small_formula(text)
    dfa = to_dfa(phi)
    shape = to_formula(slotted(phi)[0])
    n_letters = 1 << dfa.n_props
    for length in range(1, 6):
        for word in itertools.product(range(n_letters), repeat=length):
            assert dfa_accepts_word(dfa, word) == holds(shape, word, 0), (text, word)
    # real-valued: each feature below / at / above its threshold -> every tie pattern
    values = np.array([0.0, 0.5, 1.0])
    points = np.array(list(itertools.product(values, values)))        # (9, 2)
    for length in range(1, 6):
        idx = np.array(list(itertools.product(range(len(points)), repeat=length)))
        batch = points[idx]                                             # (9^T, T, 2)
        np.testing.assert_array_equal(dfa.accepts(batch), satisfied(phi, batch), err_msg=text)


def test_ties_use_strict_comparisons():
    x_lt = parse("s0 < 1")
    x_not_lt = Not(Atom(0, "<", 1.0))                                   # robustness x - 1
    tie = np.array([[1.0]])
    assert not to_dfa(x_lt).accepts(tie) and not satisfied(x_lt, tie)
    assert not to_dfa(x_not_lt).accepts(tie) and not satisfied(x_not_lt, tie)
    assert to_dfa(x_not_lt).accepts(np.array([[1.5]]))
    d = to_dfa(And(Atom(0, "<", 1.0), Eventually(x_not_lt)))
    assert d.n_props == 2                                               # two propositions
    np.testing.assert_array_equal(d.label(np.array([1.0])), [False, False])
    np.testing.assert_array_equal(d.label(np.array([0.5])), [True, False])
    np.testing.assert_array_equal(d.label(np.array([1.5])), [False, True])
    # !(x > c) and x < c are the same literal: one proposition
    assert to_dfa(Or(Atom(0, "<", 1.0), Not(Atom(0, ">", 1.0)))).n_props == 1


# -- known minimal sizes -----------------------------------------------------------------------
@pytest.mark.parametrize("text, n, has_sink", [
    ("F s0 < 1", 2, False), ("G s0 < 1", 2, True), ("s0 < 1 U s1 < 1", 3, True),
    ("s0 < 1 R s1 < 1", 3, True), ("X s0 < 1", 4, True), ("true", 1, False), ("false", 1, True),
    ("G F s0 < 1", 2, False), ("F s0 < 1 & G s0 < 1", 2, True),
])
def test_known_minimal_sizes(text, n, has_sink):
    dfa = to_dfa(parse(text))
    assert dfa.n_states == n
    assert (dfa.sink is not None) == has_sink
    if dfa.sink is not None:
        assert dfa.sink not in dfa.accepting
        assert all(dfa.transition(dfa.sink, a) == dfa.sink for a in range(1 << dfa.n_props))


# Derived by hand (r, b, g, ... name the atoms of Table I):
# - GT1 = G r & (b U g): {G r & (b U g) pending (initial, rejecting), G r (accepting), sink}.
# - GT2 = F(r & F(g & F b)): {waiting for r, for g, for b, done (accepting sink)}; no sink.
# - wiping = f U ((G h) R a), a = (Ax > -0.1 & Ax < 0.1): residuals over U (strong), R, G h
#   (weak): {U (initial), sink, R, G h | R, R | U, G h | U (= G h | R | U), G h}; the literals
#   f_c < 0.05 and f_c > 1.6 are independent propositions, so G h | U is reachable.
# - peg = F(p & (q R d) & G h): {waiting (initial), (q R d) & G h | F..., G h | F...}; no sink.
GT_STATES = {"navigation-gt1": 3, "navigation-gt2": 4, "wiping": 7, "peg": 3}


@pytest.mark.parametrize("task", sorted(GT_STATES))
def test_table1_state_counts(task):
    dfa = to_dfa(get_task(task).gt_formula())
    assert dfa.n_states == GT_STATES[task]
    assert dfa.initial == 0 and dfa.initial not in dfa.accepting


def test_navigation_sinks():
    gt1 = to_dfa(get_task("navigation-gt1").gt_formula())
    gt2 = to_dfa(get_task("navigation-gt2").gt_formula())
    assert gt1.sink is not None and gt1.accepting_sink is None
    assert gt2.sink is None and gt2.accepting_sink is not None


@pytest.mark.parametrize("text", SMALL)
def test_minimal_against_flloat(text):
    """flloat's minimised DFA has the same states up to our merged initial state (flloat keeps
    the empty trace, whose acceptance can make q0 special, e.g. for ``true``).  Random formulas
    are not used here: flloat's construction takes seconds on some of them."""
    phi = small_formula(text)
    dfa = to_dfa(phi)
    theirs = flloat_formula(to_formula(slotted(phi)[0])).to_automaton().minimize()
    assert len(theirs.states) - 1 <= dfa.n_states <= len(theirs.states)


# -- run / step conventions --------------------------------------------------------------------
def test_run_convention_and_step():
    phi = get_task("navigation-gt1").gt_formula()
    dfa = to_dfa(phi)
    rng = np.random.default_rng(0)
    batch = rng.uniform(0, 0.5, size=(7, 9, 10))
    q = dfa.run(batch)
    assert q.shape == (7, 10) and q.dtype == np.int64 and (q[:, 0] == dfa.initial).all()
    np.testing.assert_array_equal(dfa.run(batch[3]), q[3])
    for t in range(9):
        np.testing.assert_array_equal(dfa.step(q[:, t], batch[:, t]), q[:, t + 1])
        assert dfa.step(int(q[2, t]), batch[2, t]) == q[2, t + 1]
    np.testing.assert_array_equal(dfa.accepting_mask[q[:, -1]], dfa.accepts(batch))
    np.testing.assert_array_equal(dfa.accepts(batch), satisfied(phi, batch))
    assert dfa.label(batch).shape == (7, 9, dfa.n_props)
    assert dfa.label(batch[0]).shape == (9, dfa.n_props)
    assert dfa.letters(batch).shape == (7, 9)


def test_sink_is_absorbing_in_runs():
    phi = get_task("navigation-gt1").gt_formula()
    dfa = to_dfa(phi)
    states = np.full((6, 10), 1.0)
    states[2, 4] = 0.1                                                  # touch red at t = 2
    q = dfa.run(states)
    assert (q[3:] == dfa.sink).all() and not dfa.accepts(states)


# -- parameters live in the labelling ----------------------------------------------------------
def test_with_params_shares_structure():
    phi = get_task("wiping").gt_formula()
    dfa = to_dfa(phi)
    theta = phi.params + 0.01
    other = dfa.with_params(theta)
    assert other._s is dfa._s                                           # no rebuild
    assert to_dfa(phi.with_params(theta))._s is dfa._s
    np.testing.assert_allclose(other.formula.params, theta)
    rng = np.random.default_rng(1)
    batch = rng.uniform(-0.3, 2.0, size=(200, 12, 9))
    np.testing.assert_array_equal(other.accepts(batch), satisfied(other.formula, batch))


def test_equal_thresholds_share_a_proposition():
    phi = parse("F s0 < 1 & G s0 < 2")
    assert to_dfa(phi).n_props == 2
    same = phi.with_params([1.0, 1.0])                                  # now one literal
    d = to_dfa(same)
    assert d.n_props == 1 and d._s is not to_dfa(phi)._s
    batch = np.random.default_rng(2).uniform(0, 3, size=(100, 5, 1))
    np.testing.assert_array_equal(d.accepts(batch), satisfied(same, batch))


# -- many atoms: lazy columns ------------------------------------------------------------------
def test_many_atoms_lazy_table():
    n = 14
    atoms = [Atom(i, "<", 0.5) for i in range(n)]
    conj = atoms[0]
    for a in atoms[1:7]:
        conj = And(conj, a)
    disj = atoms[7]
    for a in atoms[8:]:
        disj = Or(disj, a)
    phi = And(Always(conj), Until(atoms[3], Eventually(disj)))
    dfa = to_dfa(phi)
    assert dfa.n_props == n > EAGER_MAX_PROPS
    assert dfa.n_states <= 6
    with pytest.raises(ValueError, match="lazily"):
        _ = dfa.table
    rng = np.random.default_rng(3)
    batch = rng.uniform(0, 0.6, size=(300, 8, n))
    np.testing.assert_array_equal(dfa.accepts(batch), satisfied(phi, batch))
    q = dfa.run(batch)
    np.testing.assert_array_equal(dfa.step(q[:, 2], batch[:, 2]), q[:, 3])


def test_twenty_atoms_small_automaton():
    """20 literals, 3 states: states are found from the decision diagrams, not 2^20 letters."""
    conj = Atom(0, "<", 1.0)
    for i in range(1, 10):
        conj = And(conj, Atom(i, "<", 1.0))
    disj = Atom(10, ">", 0.0)
    for i in range(11, 20):
        disj = Or(disj, Atom(i, ">", 0.0))
    phi = And(Always(conj), Eventually(disj))
    dfa = to_dfa(phi)
    assert dfa.n_props == 20 and dfa.n_states == 3
    batch = np.random.default_rng(4).uniform(-0.05, 1.01, size=(50, 30, 20))
    batch[:, :, 10:] -= 0.95
    np.testing.assert_array_equal(dfa.accepts(batch), satisfied(phi, batch))


def _conjunction_of_eventually(n):
    phi = Eventually(Atom(0, ">", 0.0))
    for i in range(1, n):
        phi = And(phi, Eventually(Atom(i, ">", 0.0)))                  # needs 2^n states
    return phi


def test_state_explosion_is_an_error():
    from ilcl_lite.logic.progression import explore
    with pytest.raises(ValueError, match="more than 50 states"):
        explore(slotted(_conjunction_of_eventually(8))[0], max_states=50)
    assert explore(slotted(_conjunction_of_eventually(4))[0]).n_states == 1 + 2 ** 4
    with pytest.raises(ValueError, match="too large"):
        to_dfa(_conjunction_of_eventually(14))


# -- errors ------------------------------------------------------------------------------------
def test_errors():
    dfa = to_dfa(parse("G s2 < 1"))
    with pytest.raises(TypeError):
        to_dfa("G s0 < 1")
    with pytest.raises(ValueError, match="index 2"):
        dfa.accepts(np.zeros((4, 2)))
    with pytest.raises(ValueError, match="NaN"):
        dfa.accepts(np.array([[0.0, 0.0, np.nan]]))
    with pytest.raises(ValueError, match="shape"):
        dfa.run(np.zeros(3))
    with pytest.raises(ValueError, match="T >= 1"):
        dfa.accepts(np.zeros((0, 3)))
    with pytest.raises(TypeError, match="numeric"):
        dfa.accepts(np.array([["a", "b", "c"]]))
    with pytest.raises(ValueError, match="out of range"):
        dfa.step(5, np.zeros(3))
    with pytest.raises(ValueError, match="shape"):
        dfa.step(np.zeros(2, dtype=int), np.zeros((3, 3)))
    # NaN in a feature the formula does not read is not an error (as in the robustness)
    assert dfa.accepts(np.array([[np.nan, 0.0, 0.0]]))


def test_shape_roundtrip_and_cache_key():
    phi = get_task("wiping").gt_formula()
    shape, lits = slotted(phi)
    assert to_formula(shape, lits) == phi                               # (no negated atoms here)
    assert slotted(phi.with_params(phi.params * 1.5))[0] == shape      # thresholds: same key
    assert hash(shape) == hash(slotted(phi)[0])


def test_describe_and_edges():
    dfa = to_dfa(get_task("navigation-gt1").gt_formula())
    names = get_task("navigation-gt1").feature_names
    assert dfa.describe(dfa.sink) == "false"
    assert "pR_dist" in dfa.describe(0, names)
    edges = dfa.edges(names, ascii=True)
    assert {(q, r) for q, r, _ in edges} >= {(0, 0), (0, dfa.sink), (dfa.sink, dfa.sink)}
    assert all(isinstance(g, str) and g for _, _, g in edges)
    assert "n_states=3" in repr(dfa)
