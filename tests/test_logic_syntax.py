"""Syntax, parser, printers and simplification of pTLTL."""

import numpy as np
import pytest
from formula_strategies import formulas, traces
from hypothesis import given, settings

from ilcl_lite.logic import (FALSE, TRUE, Always, And, Atom, Eventually, Next, Not, Or,
                             ParseError, Release, Until, canonical, parse, pretty, robustness,
                             simplify, to_latex, to_text)
from ilcl_lite.task_specs import TASKS, get_task

a, b, c = Atom(0, "<", 1.0), Atom(1, ">", 2.0), Atom(2, "<", -0.5)


def test_nodes_are_immutable_and_hashable():
    phi = Until(a, Always(b))
    assert phi == Until(Atom(0, "<", 1), Always(Atom(1, ">", 2.0)))
    assert hash(phi) == hash(Until(Atom(0, "<", 1), Always(Atom(1, ">", 2.0))))
    assert len({phi, Until(a, Always(b)), Release(a, Always(b))}) == 2
    with pytest.raises(AttributeError):
        phi.left = b


def test_node_validation():
    with pytest.raises(ValueError, match="op"):
        Atom(0, "<=", 1.0)
    with pytest.raises(ValueError, match=">= 0"):
        Atom(-1, "<", 1.0)
    with pytest.raises(ValueError, match="finite"):
        Atom(0, "<", float("nan"))
    with pytest.raises(TypeError, match="atoms only"):
        Not(Always(a))
    with pytest.raises(TypeError, match="Formula"):
        And(a, "s0 < 1")


def test_params_preorder_and_with_params():
    phi = And(Always(a), Until(b, Not(c)))
    np.testing.assert_array_equal(phi.params, [1.0, 2.0, -0.5])
    assert phi.n_params == 3 and phi.size == 7 and phi.depth == 4
    new = phi.with_params([10, 20, 30])
    assert new == And(Always(Atom(0, "<", 10)), Until(Atom(1, ">", 20), Not(Atom(2, "<", 30))))
    assert new.with_zero_params() == phi.with_zero_params()
    assert phi.atoms == (a, b, c)
    with pytest.raises(ValueError, match="expected 3 thresholds"):
        phi.with_params([1.0, 2.0])


def test_parse_precedence():
    # unary > U, R (left-assoc) > & > |
    assert parse("G s0 < 1 & s1 > 2 U s2 < -0.5") == And(Always(a), Until(b, c))
    assert parse("s0 < 1 | s1 > 2 & s2 < -0.5") == Or(a, And(b, c))
    assert parse("s0 < 1 U s1 > 2 R s2 < -0.5") == Release(Until(a, b), c)
    assert parse("s0 < 1 U (s1 > 2 R s2 < -0.5)") == Until(a, Release(b, c))
    assert parse("s0 < 1 & s1 > 2 & s2 < -0.5") == And(And(a, b), c)
    assert parse("X F G !(s0 < 1)") == Next(Eventually(Always(Not(a))))
    assert parse("!s0 < 1") == Not(a)
    assert parse("true & false | s0 < 1") == Or(And(TRUE, FALSE), a)


def test_parse_unicode_and_names():
    names = ["x", "y", "z"]
    assert parse("□ x < 1 ∧ (y > 2 𝒰 ¬ z < -0.5)", names) == And(Always(a), Until(b, Not(c)))
    assert parse("◇ ○ x < 1 ∨ ⊥ ℛ ⊤", names) == Or(Eventually(Next(a)), Release(FALSE, TRUE))
    assert parse("y > 2", {"y": 1}) == b
    assert parse("s1 > 2", names) == b  # default names always work
    assert parse("s0 < 1e-3") == Atom(0, "<", 0.001)
    assert parse("s0 > -.5") == Atom(0, ">", -0.5)


@pytest.mark.parametrize("text, position, message", [
    ("", 0, "expected a formula"),
    ("s0 <", 4, "expected a number"),
    ("s0 1", 3, "'<' or '>'"),
    ("G (s0 < 1", 9, r"expected '\)'"),
    ("s0 < 1 s1 < 2", 7, "expected an operator"),
    ("foo < 1", 0, "unknown feature name 'foo'"),
    ("s0 <= 1", 4, "unexpected character '='"),
    ("!(s0 < 1 & s1 < 2)", 0, "atoms only"),
    ("s0 < 1 &", 8, "expected an atom"),
    ("U s0 < 1", 0, "expected an atom"),
])
def test_parse_errors_name_position(text, position, message):
    with pytest.raises(ParseError, match=message) as info:
        parse(text)
    assert info.value.position == position
    assert isinstance(info.value, ValueError)


def test_bad_names_rejected():
    with pytest.raises(ValueError, match="reserved"):
        parse("G < 1", names=["G"])
    with pytest.raises(ValueError, match="twice"):
        parse("x < 1", names=["x", "x"])
    with pytest.raises(TypeError):
        parse("x < 1", names="x")
    with pytest.raises(TypeError):
        parse(3)


def test_printers_on_table_one():
    gt1 = get_task("navigation-gt1")
    phi = gt1.gt_formula()
    assert to_text(phi, gt1.feature_names) == "G pR_dist > 0.2 & (pB_dist > 0.25 U pG_dist < 0.08)"
    assert to_text(phi) == "G s4 > 0.2 & (s8 > 0.25 U s6 < 0.08)"
    assert pretty(phi, gt1.feature_names) == "□pR_dist > 0.2 ∧ (pB_dist > 0.25 𝒰 pG_dist < 0.08)"
    assert r"\square" in to_latex(phi, gt1.feature_names) and r"\mathcal{U}" in to_latex(phi)
    assert phi._repr_latex_().startswith("$")
    for spec in TASKS.values():
        phi = spec.gt_formula()
        assert parse(to_text(phi, spec.feature_names), spec.feature_names) == phi
        assert parse(pretty(phi, spec.feature_names, digits=None), spec.feature_names) == phi


@settings(max_examples=300, deadline=None)
@given(formulas())
def test_text_round_trip(phi):
    assert parse(str(phi)) == phi
    assert parse(pretty(phi, digits=None)) == phi


@settings(max_examples=300, deadline=None)
@given(formulas(), traces())
def test_simplification_preserves_robustness(phi, states):
    for simpler in (simplify(phi), canonical(phi)):
        assert simpler.size <= phi.size
        np.testing.assert_array_equal(robustness(simpler, states), robustness(phi, states))


@settings(max_examples=200, deadline=None)
@given(formulas())
def test_simplify_is_idempotent(phi):
    assert simplify(simplify(phi)) == simplify(phi)
    assert canonical(canonical(phi)) == canonical(phi)


def test_simplification_rules():
    assert simplify(Always(Always(a))) == Always(a)
    assert simplify(Eventually(Eventually(Eventually(a)))) == Eventually(a)
    assert simplify(And(TRUE, a)) == a and simplify(Or(a, FALSE)) == a
    assert simplify(And(a, FALSE)) == FALSE and simplify(Or(TRUE, a)) == TRUE
    assert simplify(And(a, a)) == a
    assert simplify(Not(Atom(0, "<", 1.0))) == Atom(0, ">", 1.0)
    assert simplify(Until(TRUE, a)) == Eventually(a) and simplify(Release(FALSE, a)) == Always(a)
    assert simplify(Until(FALSE, a)) == a and simplify(Release(TRUE, a)) == a
    assert simplify(Next(TRUE)) == Next(TRUE)  # strong next: false at the last position
    assert simplify(Next(FALSE)) == FALSE


def test_canonical_identifies_ac_variants():
    assert canonical(And(a, And(b, a))) == canonical(And(b, a)) == canonical(And(And(a, b), b))
    assert canonical(Or(Always(a), b)) == canonical(Or(b, Always(a)))
    assert canonical(And(a, b)) != canonical(Or(a, b))
