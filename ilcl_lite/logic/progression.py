"""Formula progression of pTLTL over letters of 2^AP: the raw (unminimised) automaton.

The DFA of section IV-C (PCMDP) is built here by *progression*: a state is the obligation the
rest of the trace still has to meet, and reading a letter rewrites it.  ``automaton.py``
minimises the result and wraps it in the :class:`~ilcl_lite.logic.automaton.DFA` API.

Propositions (the letters' bits)
    Each distinct *literal* is one proposition ("slot").  The literal of ``x < c`` is
    ``(i, '<', c)``; the literal of ``!(x < c)`` is ``(i, '>', c)`` (and vice versa), because the
    robustness of ``!(x < c)`` is ``x - c``, which is > 0 iff ``x > c`` -- *not* the boolean
    complement of ``x < c`` (at ``x == c`` both are false).  With this folding a letter bit is
    true iff the literal's robustness is > 0, so boolean progression agrees with "robustness > 0"
    on every trace, ties included.  The folding is the same identity as the first rule of
    ``simplify.py``; it is applied to the labelling only, the formula is not rewritten.
    Two occurrences of the same literal (same index, op and threshold after folding) share a
    slot; slots are numbered in pre-order of first occurrence.

Shape
    :func:`slotted` turns the formula into a *shape*: a hash-consed nested tuple in which every
    literal is replaced by its slot, ``("p", slot)``.  The automaton depends only on the shape,
    so it is the cache key: changing thresholds with ``with_params`` keeps the key (and the
    automaton) unless it changes which occurrences are equal literals.  Literal
    ``(i, op, c)`` -> slot is the labelling's business.  (Plain tuples rather than ``Formula``
    nodes: building and hashing them is several times cheaper, and ``to_formula`` converts
    back for printing.)

Residuals (states)
    Progression of a formula ``psi`` at the current position by letter ``sigma`` yields a
    positive boolean combination of *obligations* on the next position: ``strong(psi')`` (the
    next position must exist and satisfy ``psi'``) or ``weak(psi')`` (if a next position exists
    it satisfies ``psi'``).  With ``s``/``w`` for strong/weak (pinned in docs/semantics.md):

        prog(p)     = [p in sigma]           prog(true) = true, prog(false) = false
        prog(f & g) = prog f & prog g        prog(f | g) = prog f | prog g
        prog(X f)   = s(f)                                   (strong next)
        prog(F f)   = prog f | s(F f)        prog(G f)   = prog f & w(G f)
        prog(f U g) = prog g | (prog f & s(f U g))           (non-strict until)
        prog(f R g) = prog g & (prog f | w(f R g))

    The residual after the last letter is accepted iff it is true with every strong obligation
    false and every weak one true -- the end-of-trace rules "X strong / F, U pending -> rejected,
    G, R pending -> accepted".  Tagging the obligation (rather than reading the residual's top
    operator) is needed for ``X G f``: ``G f`` pending *from an X* must still reject at the end.
    This is why residuals are not ``Formula`` trees: the syntax has no weak next.

    A residual is stored as its minimal DNF: a frozenset of clauses, each clause an int bit mask
    of obligation items (bit j < |AP| is slot j; item ``|AP| + 2 i + w`` is the strong (w = 0)
    or weak (w = 1) obligation on subformula i), with no clause a superset of another.  That is
    the unique canonical form of a monotone boolean function (its prime implicants), so the
    flatten / sort / dedupe of ``&`` and ``|``, absorption and the ``true``/``false`` units are
    all implied by the representation (``true`` = one empty clause, ``false`` = no clause), and
    two residuals equal as boolean functions of their obligations are the same state.  These
    are lattice laws of the residual's own boolean structure, not formula rewrites, so no rule
    of ``simplify.py`` is duplicated.  Language-equivalent residuals that differ as functions
    are merged later by minimisation.

Transitions
    For each state the "now" DNF (each obligation replaced by ``prog`` of its formula, symbolic
    in the letter) is Shannon-expanded over the slots in increasing order, dropping a slot the
    function does not depend on.  The result is a reduced ordered decision diagram per state:
    a leaf is a successor state id (``int``), an inner node is a tuple ``(slot, lo, hi)``.  Only
    the slots that matter now are ever branched on, so the number of states is found without
    enumerating 2^|AP| letters (formulas with many atoms are fine); letter tables are
    materialised from the diagrams by ``automaton.py``, lazily when |AP| is large.

Initial state
    State 0 is a fresh initial state whose "now" DNF is ``prog(phi)``.  No transition enters it.
    Its acceptance is irrelevant (the pinned semantics has no empty trace; every trace has
    T >= 1), which lets minimisation merge it with any state of the same transitions.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

from .syntax import (FALSE, TRUE, Always, And, Atom, Bottom, Eventually, Formula, Next, Not, Or,
                     Release, Top, Until)

__all__ = ["literal_of", "literals", "slotted", "to_formula", "to_ltlf", "n_slots_of",
           "RawAutomaton",
           "explore", "evaluate_diagram", "diagram_paths", "diagram_leaves", "clause_items",
           "MAX_SLOTS", "MAX_CLAUSES"]

MAX_SLOTS = 62
"""Letters are int64 bit masks: at most 62 distinct literals per formula."""

_FLIP = {"<": ">", ">": "<"}

Dnf = frozenset
"""A minimal DNF: frozenset of clauses, a clause an int bit mask of items (module docstring)."""
TRUE_DNF: Dnf = frozenset([0])
FALSE_DNF: Dnf = frozenset()
MAX_CLAUSES = 4096
"""Largest DNF (clauses) built while progressing; beyond, the formula is rejected as too large."""


def literal_of(node: Formula) -> tuple[int, str, float]:
    """The literal ``(index, op, threshold)`` whose letter bit decides ``node`` (Atom or Not)."""
    if isinstance(node, Atom):
        return node.index, node.op, node.threshold
    if isinstance(node, Not):
        a = node.child
        return a.index, _FLIP[a.op], a.threshold
    raise TypeError(f"literal_of expects an Atom or Not(Atom), got {type(node).__name__}")


def literals(phi: Formula) -> tuple[tuple[int, str, float], ...]:
    """The distinct literals of ``phi`` in slot order (pre-order of first occurrence)."""
    return slotted(phi)[1]


_TAG = {And: "&", Or: "|", Next: "X", Eventually: "F", Always: "G", Until: "U", Release: "R"}
_CLASS = {tag: cls for cls, tag in _TAG.items()}
TRUE_NODE = ("true",)
FALSE_NODE = ("false",)


def slotted(phi: Formula) -> tuple[tuple, tuple[tuple[int, str, float], ...]]:
    """``(shape, literals)``: the automaton's view of ``phi`` and the literal of each slot.

    ``shape`` is a nested tuple, the automaton cache key: ``("p", slot)`` for a literal,
    ``("true",)``, ``("false",)``, and ``(tag, *children)`` with tags ``& | X F G U R``.  Equal
    subtrees are one object (hash-consed), so memos may key by ``id``.  ``to_formula`` turns a
    shape back into a ``Formula``.
    """
    if not isinstance(phi, Formula):
        raise TypeError(f"expected a Formula, got {type(phi).__name__}")
    slots: dict[tuple[int, str, float], int] = {}
    table: dict[tuple, tuple] = {}

    def go(node: Formula) -> tuple:
        cls = type(node)
        if cls is Atom or cls is Not:
            lit = literal_of(node)
            key = ("p", slots.setdefault(lit, len(slots)))
        elif cls is Top:
            return TRUE_NODE
        elif cls is Bottom:
            return FALSE_NODE
        else:
            key = (_TAG[cls],) + tuple(go(c) for c in node.children)
        return table.setdefault(key, key)

    shape = go(phi)
    if len(slots) > MAX_SLOTS:
        raise ValueError(f"formula has {len(slots)} distinct atoms; the DFA supports at most "
                         f"{MAX_SLOTS}")
    return shape, tuple(slots)


def to_formula(shape: tuple, literals=None) -> Formula:
    """The ``Formula`` of a shape: slot j becomes ``literals[j]`` (an ``(index, op, c)``
    triple), or ``Atom(j, '<', 0.0)`` without literals."""
    tag = shape[0]
    if tag == "p":
        if literals is None:
            return Atom(shape[1], "<", 0.0)
        return Atom(*literals[shape[1]])
    if tag == "true":
        return TRUE
    if tag == "false":
        return FALSE
    return _CLASS[tag](*(to_formula(c, literals) for c in shape[1:]))


def n_slots_of(shape: tuple) -> int:
    """Number of slots a shape uses (1 + its largest slot)."""
    if shape[0] == "p":
        return shape[1] + 1
    return max((n_slots_of(c) for c in shape[1:]), default=0)


# -- DNF algebra: clauses are int bit masks of items ----------------------------------------
def _absorb(clauses) -> Dnf:
    """Minimal DNF: drop every clause that is a superset of another."""
    unique = set(clauses)
    if len(unique) <= 1:
        return frozenset(unique)
    if 0 in unique:
        return TRUE_DNF
    if len(unique) == 2:
        a, b = unique
        if a & ~b == 0:
            return frozenset([a])
        if b & ~a == 0:
            return frozenset([b])
        return frozenset(unique)
    # a clause can only be absorbed by a strictly smaller one (distinct clauses of one size
    # never contain each other), so compare against the kept clauses of smaller sizes only
    kept: list[int] = []
    smaller = 0                       # kept[:smaller] are the kept clauses of smaller sizes
    size = -1
    for c in sorted(unique, key=int.bit_count):
        n = c.bit_count()
        if n != size:
            size, smaller = n, len(kept)
        for k in kept[:smaller]:
            if k & ~c == 0:
                break
        else:
            kept.append(c)
    return frozenset(kept)


def _too_large(n: int) -> ValueError:
    return ValueError(f"the formula is too large for the DFA construction (a residual with {n} "
                      f"clauses > MAX_CLAUSES={MAX_CLAUSES}); its automaton is exponential -- "
                      "simplify the formula")


def _support(a: Dnf) -> int:
    out = 0
    for c in a:
        out |= c
    return out


def _or(a: Dnf, b: Dnf) -> Dnf:
    if not a:
        return b
    if not b:
        return a
    if a == TRUE_DNF or b == TRUE_DNF:
        return TRUE_DNF
    if _support(a) & _support(b) == 0:
        return a | b          # no clause can contain one over disjoint items: already minimal
    return _absorb(a | b)


def _and(a: Dnf, b: Dnf) -> Dnf:
    if not a or not b:
        return FALSE_DNF
    if a == TRUE_DNF:
        return b
    if b == TRUE_DNF:
        return a
    if len(a) * len(b) > MAX_CLAUSES:
        raise _too_large(len(a) * len(b))
    product = frozenset(x | y for x in a for y in b)
    if _support(a) & _support(b) == 0:
        return product        # x1|y1 <= x2|y2 iff x1 <= x2 and y1 <= y2: minimal as a and b are
    return _absorb(product)


def _cofactor_true(dnf: Dnf, bit: int) -> Dnf:
    """Minimal DNF of ``dnf`` (minimal) with the item ``bit`` true.

    Only a shortened clause ``c - bit`` can absorb, and only clauses without the item (two
    shortened clauses, or two untouched ones, cannot contain one another by minimality).
    """
    short = []
    rest = []
    for c in dnf:
        if c & bit:
            c ^= bit
            if not c:
                return TRUE_DNF
            short.append(c)
        else:
            rest.append(c)
    if not short:
        return dnf
    kept = list(short)
    for d in rest:
        for c in short:
            if c & ~d == 0:
                break
        else:
            kept.append(d)
    return frozenset(kept)


def _item(bit: int) -> Dnf:
    return frozenset([1 << bit])


# -- the raw automaton -------------------------------------------------------------------
@dataclass(frozen=True)
class RawAutomaton:
    """Unminimised progression automaton of a slotted formula.

    ``diagrams[q]`` is the transition decision diagram of state q (leaves: state ids);
    ``residuals[q]`` the residual DNF over obligation items (None for the fresh initial state 0),
    a frozenset of clauses, each an int bit mask of items;
    ``accepting[q]`` the end-of-trace acceptance (state 0: False, a don't-care);
    ``nodes`` the subformulas that obligations refer to: item ``n_slots + 2*i + w`` is the
    obligation on ``nodes[i]``, weak iff ``w == 1``.
    """

    n_slots: int
    nodes: tuple[tuple, ...]
    residuals: tuple
    diagrams: tuple
    accepting: tuple[bool, ...]

    @property
    def n_states(self) -> int:
        return len(self.diagrams)

    def obligation(self, item: int) -> tuple[tuple, bool]:
        """``(subformula shape, weak)`` of an obligation item."""
        i, weak = divmod(item - self.n_slots, 2)
        return self.nodes[i], bool(weak)


def explore(shape: tuple, max_states: int = 100_000, n_slots: int | None = None) -> RawAutomaton:
    """All states reachable from ``shape`` (a ``slotted`` shape) by progression.

    Raises ValueError when more than ``max_states`` residuals are reachable.
    """
    if n_slots is None:
        n_slots = n_slots_of(shape)
    prop_mask = (1 << n_slots) - 1
    node_id: dict[tuple, int] = {}
    nodes: list[tuple] = []
    prog_memo: dict[int, Dnf] = {}

    def obligation(node: tuple, weak: bool) -> int:
        i = node_id.get(node)
        if i is None:
            i = node_id[node] = len(nodes)
            nodes.append(node)
        return n_slots + 2 * i + int(weak)

    def prog(node: tuple) -> Dnf:
        """prog(node) symbolic in the letter: DNF over slot items and next-obligation items."""
        cached = prog_memo.get(id(node))
        if cached is not None:
            return cached
        tag = node[0]
        if tag == "p":
            out = _item(node[1])
        elif tag == "&":
            out = _and(prog(node[1]), prog(node[2]))
        elif tag == "|":
            out = _or(prog(node[1]), prog(node[2]))
        elif tag == "X":
            out = _item(obligation(node[1], weak=False))
        elif tag == "F":
            out = _or(prog(node[1]), _item(obligation(node, weak=False)))
        elif tag == "G":
            out = _and(prog(node[1]), _item(obligation(node, weak=True)))
        elif tag == "U":
            out = _or(prog(node[2]), _and(prog(node[1]), _item(obligation(node, weak=False))))
        elif tag == "R":
            out = _and(prog(node[2]), _or(prog(node[1]), _item(obligation(node, weak=True))))
        elif tag == "true":
            out = TRUE_DNF
        elif tag == "false":
            out = FALSE_DNF
        else:
            raise TypeError(f"progression: unexpected shape node {node!r}")
        prog_memo[id(node)] = out
        return out

    def now(residual: Dnf) -> Dnf:
        """The residual's obligations replaced by prog of their formulas."""
        out = FALSE_DNF
        for clause in residual:
            term = TRUE_DNF
            for item in _bits(clause):
                term = _and(term, prog(nodes[(item - n_slots) // 2]))
                if not term:
                    break
            out = _or(out, term)
            if out == TRUE_DNF:
                break
        return out

    state_id: dict[Dnf, int] = {}
    residuals: list = [None]
    queue: deque[int] = deque()

    def state_of(residual: Dnf) -> int:
        q = state_id.get(residual)
        if q is None:
            q = state_id[residual] = len(residuals)
            if q > max_states:
                raise ValueError(f"the automaton of this formula has more than {max_states} "
                                 "states; simplify the formula")
            residuals.append(residual)
            queue.append(q)
        return q

    expand_memo: dict[Dnf, object] = {}

    def expand(dnf: Dnf):
        """Reduced ordered decision diagram of ``dnf`` over the slots -> successor states."""
        cached = expand_memo.get(dnf)
        if cached is not None:
            return cached
        props = 0
        for c in dnf:
            props |= c & prop_mask
        if not props:
            out = state_of(dnf)
        else:
            var = (props & -props).bit_length() - 1               # lowest slot still used
            bit = 1 << var
            hi = expand(_cofactor_true(dnf, bit))
            lo = expand(frozenset(c for c in dnf if not c & bit))
            out = lo if lo == hi else (var, lo, hi)
        expand_memo[dnf] = out
        return out

    diagrams: dict[int, object] = {0: expand(prog(shape))}
    while queue:
        q = queue.popleft()
        diagrams[q] = expand(now(residuals[q]))

    strong = sum(1 << (n_slots + 2 * i) for i in range(len(nodes)))
    accepting = [False] + [any(c & strong == 0 for c in r) for r in residuals[1:]]
    return RawAutomaton(
        n_slots=n_slots, nodes=tuple(nodes), residuals=tuple(residuals),
        diagrams=tuple(diagrams[q] for q in range(len(residuals))),
        accepting=tuple(accepting))


def _bits(mask: int):
    """Positions of the set bits of ``mask``, increasing."""
    while mask:
        low = mask & -mask
        yield low.bit_length() - 1
        mask ^= low


def clause_items(clause: int) -> list[int]:
    """The items of a clause bit mask."""
    return list(_bits(clause))


# -- decision diagrams ------------------------------------------------------------------
def evaluate_diagram(diagram, letter: int) -> int:
    """The leaf of ``diagram`` for the letter bit mask ``letter``."""
    while type(diagram) is tuple:
        slot, lo, hi = diagram
        diagram = hi if (letter >> slot) & 1 else lo
    return diagram


def diagram_leaves(diagram) -> list[int]:
    """The leaves of ``diagram`` in lo-first order (with repeats)."""
    out: list[int] = []
    stack = [diagram]
    while stack:
        d = stack.pop()
        if type(d) is tuple:
            stack.append(d[2])
            stack.append(d[1])
        else:
            out.append(d)
    return out


def diagram_paths(diagram, prefix=()):
    """Every root-to-leaf path: yields ``(((slot, bit), ...), leaf)``."""
    if type(diagram) is not tuple:
        yield prefix, diagram
        return
    slot, lo, hi = diagram
    yield from diagram_paths(lo, prefix + ((slot, False),))
    yield from diagram_paths(hi, prefix + ((slot, True),))


def to_ltlf(node: Formula) -> str:
    """A slotted formula (``to_formula(slotted(phi))``: atom index = proposition slot) in the
    LTLf syntax that flloat and ltlf2dfa share, with propositions ``p0, p1, ...``."""
    if isinstance(node, Atom):
        return f"p{node.index}"
    if isinstance(node, Top):
        return "true"
    if isinstance(node, Bottom):
        return "false"
    if isinstance(node, (And, Or, Until, Release)):
        op = {And: "&", Or: "|", Until: "U", Release: "R"}[type(node)]
        return f"({to_ltlf(node.left)} {op} {to_ltlf(node.right)})"
    if isinstance(node, (Next, Eventually, Always)):
        op = {Next: "X", Eventually: "F", Always: "G"}[type(node)]
        return f"{op}({to_ltlf(node.child)})"
    raise ValueError(f"{type(node).__name__} has no place in a slotted formula")
