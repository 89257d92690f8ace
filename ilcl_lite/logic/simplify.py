"""Simplification rules for pTLTL formulas, all in one place (paper IV-B: "we simplify logic
trees using rules such as GG = G").

Every rule is an identity of the robustness function (not only of satisfaction), so a
simplified formula has exactly the robustness of the original on every trace; the property
tests check this.  Rules, applied bottom-up until nothing changes:

- negated atoms:  !(x < c) = x > c,   !(x > c) = x < c
- idempotence:    G G f = G f,   F F f = F f,   f & f = f,   f | f = f
- constants:      true & f = f,  false & f = false,  true | f = true,  false | f = f
                  F true = G true = true,  F false = G false = X false = false
                  f U true = true,   f U false = false,  true U g = F g,  false U g = g
                  f R false = false, f R true = true,   false R g = G g,  true R g = g
  (``X true`` is *not* true: strong next is false at the last position.)

``canonical(phi)`` additionally flattens ``&``/``|`` chains, removes repeated operands and sorts
them (by their text), rebuilding a left-associated chain; two formulas equal up to
associativity, commutativity and idempotence of ``&``/``|`` get the same canonical form, which
is what duplicate avoidance in mining and residual normalisation in the DFA construction hash.
"""

from __future__ import annotations

from .syntax import (FALSE, TRUE, Always, And, Atom, Bottom, Eventually, Formula, Next, Not, Or,
                     Release, Top, Until)

__all__ = ["simplify", "canonical", "flatten"]

_FLIP = {"<": ">", ">": "<"}


def _rewrite(node: Formula) -> Formula:
    """One rewrite at the root of ``node`` (its children are already simplified)."""
    if isinstance(node, Not):
        return Atom(node.child.index, _FLIP[node.child.op], node.child.threshold)
    if isinstance(node, (Eventually, Always)):
        child = node.child
        if isinstance(child, (Top, Bottom)):
            return child
        if type(child) is type(node):
            return child
        return node
    if isinstance(node, Next):
        return FALSE if isinstance(node.child, Bottom) else node
    if isinstance(node, (And, Or)):
        unit, zero = (TRUE, FALSE) if isinstance(node, And) else (FALSE, TRUE)
        left, right = node.left, node.right
        if left == zero or right == zero:
            return zero
        if left == unit:
            return right
        if right == unit or left == right:
            return left
        return node
    if isinstance(node, Until):
        left, right = node.left, node.right
        if isinstance(right, (Top, Bottom)):
            return right
        if isinstance(left, Top):
            return _rewrite(Eventually(right))
        if isinstance(left, Bottom):
            return right
        return node
    if isinstance(node, Release):
        left, right = node.left, node.right
        if isinstance(right, (Top, Bottom)):
            return right
        if isinstance(left, Bottom):
            return _rewrite(Always(right))
        if isinstance(left, Top):
            return right
        return node
    return node


def simplify(phi: Formula) -> Formula:
    """Apply the rules of this module bottom-up; the result has the same robustness."""
    if not isinstance(phi, Formula):
        raise TypeError(f"simplify expects a Formula, got {type(phi).__name__}")
    if not phi.children:
        return phi
    rebuilt = phi.replace_children([simplify(c) for c in phi.children])
    result = _rewrite(rebuilt)
    return result if result == rebuilt else simplify(result)


def flatten(phi: Formula, kind: type) -> list[Formula]:
    """Operands of a chain of ``kind`` (``And`` or ``Or``) nodes, left to right."""
    if isinstance(phi, kind):
        return flatten(phi.left, kind) + flatten(phi.right, kind)
    return [phi]


def _chain(kind: type, operands: list[Formula]) -> Formula:
    result = operands[0]
    for operand in operands[1:]:
        result = kind(result, operand)
    return result


def canonical(phi: Formula) -> Formula:
    """``simplify`` plus flatten / dedupe / sort of ``&`` and ``|`` chains (same robustness)."""
    from .text import to_text

    def go(node: Formula) -> Formula:
        if not node.children:
            return node
        if isinstance(node, (And, Or)):
            kind = type(node)
            unique = {to_text(c): c for c in map(go, flatten(node, kind))}
            return simplify(_chain(kind, [unique[k] for k in sorted(unique)]))
        return simplify(node.replace_children([go(c) for c in node.children]))

    return go(simplify(phi))
