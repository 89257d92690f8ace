"""Text syntax of pTLTL: the parser and the printers (ASCII, unicode, LaTeX).

Grammar (docs/semantics.md), loosest binding first::

    or      := and ('|' and)*
    and     := ur ('&' ur)*
    ur      := unary (('U' | 'R') unary)*          # left-associative
    unary   := ('!' | 'X' | 'F' | 'G') unary | primary
    primary := 'true' | 'false' | NAME ('<' | '>') NUMBER | '(' or ')'

Unicode ``□ ◇ ○ ∧ ∨ ¬ 𝒰 ℛ ⊤ ⊥`` are accepted for ``G F X & | ! U R true false``.  ``NAME`` is
a feature name (``names``) or ``s<i>`` by default; ``!`` applies to atoms only.
``&``, ``|``, ``U`` and ``R`` chains associate to the left: ``a & b & c`` is
``And(And(a, b), c)``.  The printers put parentheses where that reading needs them, and also
around every until/release operand of a binary node (``a & (b U c)``, ``(a U b) U c``) so a
reader never has to recall the precedence; ``parse(to_text(phi)) == phi`` for every formula.
Thresholds print with ``repr`` (the shortest string that reads back to the same float).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Mapping, Sequence

from .syntax import (FALSE, TRUE, Always, And, Atom, Bottom, Eventually, Formula, Next, Not, Or,
                     Release, Top, Until)

__all__ = ["ParseError", "parse", "to_text", "pretty", "to_latex", "to_stl", "feature_index"]

KEYWORDS = frozenset({"true", "false", "X", "F", "G", "U", "R"})
_UNICODE = {"□": "G", "◇": "F", "○": "X", "∧": "&", "∨": "|", "¬": "!", "𝒰": "U", "ℛ": "R",
            "⊤": "true", "⊥": "false"}
_TOKEN = re.compile(r"""
    (?P<space>\s+)
  | (?P<number>[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)
  | (?P<name>[A-Za-z_][A-Za-z0-9_]*)
  | (?P<symbol>[()&|!<>])
  | (?P<unicode>[□◇○∧∨¬⊤⊥]|𝒰|ℛ)
""", re.VERBOSE)
_DEFAULT_NAME = re.compile(r"s(\d+)\Z")

# binding strength of each node type in the printers (higher binds tighter)
_OR, _AND, _UR, _UNARY, _LEAF = 1, 2, 3, 4, 5


class ParseError(ValueError):
    """A formula string that does not parse; ``position`` is the 0-based character offset."""

    def __init__(self, text: str, position: int, message: str):
        self.text, self.position = text, position
        super().__init__(f"{message} at position {position}\n  {text}\n  {' ' * position}^")


@dataclass(frozen=True, slots=True)
class _Token:
    kind: str      # 'number', 'name', 'op' (a normalised symbol or keyword), 'end'
    value: str
    position: int


def _tokenize(text: str) -> list[_Token]:
    tokens, position = [], 0
    while position < len(text):
        match = _TOKEN.match(text, position)
        if match is None:
            raise ParseError(text, position, f"unexpected character {text[position]!r}")
        kind, value = match.lastgroup, match.group()
        if kind == "unicode":
            tokens.append(_Token("op", _UNICODE[value], position))
        elif kind == "symbol" or (kind == "name" and value in KEYWORDS):
            tokens.append(_Token("op", value, position))
        elif kind != "space":
            tokens.append(_Token(kind, value, position))
        position = match.end()
    tokens.append(_Token("end", "", len(text)))
    return tokens


def feature_index(names: Sequence[str] | Mapping[str, int] | None, name: str) -> int | None:
    """State index of feature ``name`` (None when unknown). Default names are ``s0, s1, ...``."""
    if names is not None:
        lookup = names if isinstance(names, Mapping) else {n: i for i, n in enumerate(names)}
        if name in lookup:
            return int(lookup[name])
    match = _DEFAULT_NAME.match(name)
    return int(match.group(1)) if match else None


def _check_names(names) -> None:
    if names is None:
        return
    if isinstance(names, str):
        raise TypeError("names must be a sequence or mapping of feature names, not a string")
    items = names.keys() if isinstance(names, Mapping) else names
    seen = set()
    for name in items:
        if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name):
            raise ValueError(f"feature name {name!r} is not an identifier")
        if name in KEYWORDS:
            raise ValueError(f"feature name {name!r} is a reserved word of the formula syntax")
        if name in seen:
            raise ValueError(f"feature name {name!r} appears twice")
        seen.add(name)


class _Parser:
    def __init__(self, text: str, names):
        self.text, self.names = text, names
        self.tokens = _tokenize(text)
        self.i = 0

    @property
    def tok(self) -> _Token:
        return self.tokens[self.i]

    def fail(self, expected: str):
        found = "end of input" if self.tok.kind == "end" else repr(self.tok.value)
        raise ParseError(self.text, self.tok.position, f"expected {expected}, found {found}")

    def accept(self, *ops: str) -> str | None:
        if self.tok.kind == "op" and self.tok.value in ops:
            self.i += 1
            return self.tokens[self.i - 1].value
        return None

    def parse(self) -> Formula:
        if self.tok.kind == "end":
            self.fail("a formula")
        phi = self.or_()
        if self.tok.kind != "end":
            self.fail("an operator ('&', '|', 'U', 'R') or the end of the formula")
        return phi

    def or_(self) -> Formula:
        phi = self.and_()
        while self.accept("|"):
            phi = Or(phi, self.and_())
        return phi

    def and_(self) -> Formula:
        phi = self.ur()
        while self.accept("&"):
            phi = And(phi, self.ur())
        return phi

    def ur(self) -> Formula:
        phi = self.unary()
        while (op := self.accept("U", "R")) is not None:
            phi = (Until if op == "U" else Release)(phi, self.unary())
        return phi

    def unary(self) -> Formula:
        start = self.tok.position
        op = self.accept("!", "X", "F", "G")
        if op is None:
            return self.primary()
        child = self.unary()
        if op == "!":
            if not isinstance(child, Atom):
                raise ParseError(self.text, start,
                                 "'!' applies to atoms only (positive normal form)")
            return Not(child)
        return {"X": Next, "F": Eventually, "G": Always}[op](child)

    def primary(self) -> Formula:
        if self.accept("true"):
            return TRUE
        if self.accept("false"):
            return FALSE
        if self.accept("("):
            phi = self.or_()
            if not self.accept(")"):
                self.fail("')'")
            return phi
        if self.tok.kind == "name":
            return self.atom()
        self.fail("an atom 'NAME < NUMBER', 'true', 'false', '(' or a unary operator")

    def atom(self) -> Atom:
        name_tok = self.tok
        index = feature_index(self.names, name_tok.value)
        if index is None:
            known = "" if self.names is None else f" (known: {', '.join(self.names)})"
            raise ParseError(self.text, name_tok.position,
                             f"unknown feature name {name_tok.value!r}{known}")
        self.i += 1
        op = self.accept("<", ">")
        if op is None:
            self.fail("'<' or '>' after a feature name")
        if self.tok.kind != "number":
            self.fail("a number")
        threshold = float(self.tok.value)
        if not math.isfinite(threshold):
            raise ParseError(self.text, self.tok.position, "threshold is not a finite number")
        self.i += 1
        return Atom(index, op, threshold)


def parse(text: str, names: Sequence[str] | Mapping[str, int] | None = None) -> Formula:
    """Parse a pTLTL formula.

    ``names`` maps feature names to state indices: a sequence (name at position i is s[i]) or
    a mapping name -> index; ``s0, s1, ...`` are always understood.  Raises ``ParseError``
    (a ``ValueError``) naming the position and what was expected.
    """
    if not isinstance(text, str):
        raise TypeError(f"parse expects a string, got {type(text).__name__}")
    _check_names(names)
    return _Parser(text, names).parse()


# ---------------------------------------------------------------------------------------------
# printers
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class _Style:
    true: str
    false: str
    not_: str
    and_: str
    or_: str
    next: str
    eventually: str
    always: str
    until: str
    release: str
    lparen: str = "("
    rparen: str = ")"


_ASCII = _Style("true", "false", "!", " & ", " | ", "X ", "F ", "G ", " U ", " R ")
_PRETTY = _Style("⊤", "⊥", "¬", " ∧ ", " ∨ ", "○", "◇", "□", " 𝒰 ", " ℛ ")
_LATEX = _Style(r"\top", r"\bot", r"\neg ", r" \land ", r" \lor ", r"\bigcirc ", r"\lozenge ",
                r"\square ", r" \,\mathcal{U}\, ", r" \,\mathcal{R}\, ", r"\left(", r"\right)")


def _precedence(phi: Formula) -> int:
    if isinstance(phi, Or):
        return _OR
    if isinstance(phi, And):
        return _AND
    if isinstance(phi, (Until, Release)):
        return _UR
    if isinstance(phi, (Not, Next, Eventually, Always)):
        return _UNARY
    return _LEAF


def _render(phi: Formula, style: _Style, atom_text) -> str:
    def wrap(child: Formula, minimum: int) -> str:
        text = go(child)
        return style.lparen + text + style.rparen if _precedence(child) < minimum else text

    def go(node: Formula) -> str:
        if isinstance(node, Top):
            return style.true
        if isinstance(node, Bottom):
            return style.false
        if isinstance(node, Atom):
            return atom_text(node)
        if isinstance(node, Not):
            return style.not_ + style.lparen + atom_text(node.child) + style.rparen
        unary = {Next: style.next, Eventually: style.eventually, Always: style.always}
        if type(node) in unary:
            return unary[type(node)] + wrap(node.child, _UNARY)
        binary = {And: style.and_, Or: style.or_, Until: style.until, Release: style.release}
        level = _precedence(node)
        # left-associative: the left operand may sit at the same level, the right may not;
        # an until/release operand of a binary node is always parenthesised, for the reader
        minimum_left = _UNARY if isinstance(node.left, (Until, Release)) else level
        return (wrap(node.left, minimum_left) + binary[type(node)]
                + wrap(node.right, max(level + 1, _UNARY)
                       if isinstance(node.right, (Until, Release)) else level + 1))

    return go(phi)


def _name_of(names, index: int) -> str:
    if names is None:
        return f"s{index}"
    if isinstance(names, Mapping):
        for name, i in names.items():
            if i == index:
                return name
        return f"s{index}"
    return names[index] if index < len(names) else f"s{index}"


def _number(value: float, digits: int | None) -> str:
    return repr(value) if digits is None else f"{value:.{digits}g}"


def to_text(phi: Formula, names: Sequence[str] | Mapping[str, int] | None = None,
            digits: int | None = None) -> str:
    """ASCII text that ``parse(..., names)`` reads back to ``phi`` (exactly when digits=None)."""
    _check_names(names)
    return _render(phi, _ASCII,
                   lambda a: f"{_name_of(names, a.index)} {a.op} {_number(a.threshold, digits)}")


def pretty(phi: Formula, names: Sequence[str] | Mapping[str, int] | None = None,
           digits: int | None = 4) -> str:
    """Unicode form (``□ ◇ ○ ∧ ∨ ¬ 𝒰 ℛ``) for notebooks; ``parse`` accepts it too."""
    _check_names(names)
    return _render(phi, _PRETTY,
                   lambda a: f"{_name_of(names, a.index)} {a.op} {_number(a.threshold, digits)}")


def _latex_name(name: str) -> str:
    return r"\mathit{" + name.replace("_", r"\_") + "}"


def to_latex(phi: Formula, names: Sequence[str] | Mapping[str, int] | None = None,
             digits: int | None = 4) -> str:
    """LaTeX math (without the surrounding ``$``)."""
    _check_names(names)
    return _render(phi, _LATEX, lambda a: (f"{_latex_name(_name_of(names, a.index))} {a.op} "
                                           f"{_number(a.threshold, digits)}"))


def to_stl(phi: Formula, names: Sequence[str] | Mapping[str, int] | None = None) -> str:
    """The formula in the STL syntax of rtamt's discrete-time monitors (``always``,
    ``eventually``, ``until``, ``and``, ``or``, ``not``), fully parenthesised.

    Release is written through its dual, ``not((not f) until (not g))``. ``next`` has no
    counterpart with our semantics (rtamt's next is not strong at the last sample), nor do
    ``true``/``false``: both raise ``ValueError``.
    """
    _check_names(names)

    def go(node: Formula) -> str:
        if isinstance(node, Atom):
            return f"({_name_of(names, node.index)} {node.op} {node.threshold!r})"
        if isinstance(node, Not):
            return f"(not {go(node.child)})"
        if isinstance(node, (And, Or, Until)):
            word = {And: "and", Or: "or", Until: "until"}[type(node)]
            return f"({go(node.left)} {word} {go(node.right)})"
        if isinstance(node, Eventually):
            return f"(eventually {go(node.child)})"
        if isinstance(node, Always):
            return f"(always {go(node.child)})"
        if isinstance(node, Release):
            return f"(not ((not {go(node.left)}) until (not {go(node.right)})))"
        raise ValueError(f"{type(node).__name__} has no rtamt STL counterpart with these semantics")

    return go(phi)
