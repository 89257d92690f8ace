"""TLTL -> DFA (paper IV-C, "PCMDP"): minimal automaton, labelling and vectorised runs.

``to_dfa(phi)`` returns the minimal deterministic automaton ``(Q, 2^AP, delta, q0, F)`` that
accepts a finite trace ``s_0 .. s_{T-1}`` (T >= 1) iff ``robustness(phi, s) > 0``.  Built by
formula progression (module ``progression``: residual states, end-of-trace rules, decision
diagrams), then minimised here with Moore's partition refinement on the diagrams.

Choices the paper leaves open, pinned here:

- **Propositions.**  One proposition per distinct literal; ``!(x < c)`` is the literal
  ``x > c`` (strict), so at a tie ``x == c`` neither ``x < c`` nor ``!(x < c)`` holds, exactly
  as their robustness ``c - x`` and ``x - c`` are both 0 (not > 0).  ``label`` uses strict
  ``<``/``>`` like the robustness.  Distinct literals are independent propositions even when
  they are logically related (``x < 1`` and ``x < 2``): the DFA is minimal over 2^AP as LTLf
  tools build it, not over the letters the reals can produce.
- **Run convention** (paper: ``q_t = delta(q_{t-1}, L(s_t))``, starting from ``q_0``):
  ``run(states)`` returns ``q_0`` followed by the state after each of the T states, shape
  (T+1,).  A trace is accepted iff its last DFA state is accepting.  In the tasks the trace is
  ``s_0 .. s_T`` (reset state plus one per step), so the product MDP's state after reset is
  ``delta(q_0, L(s_0))``.
- **Empty trace.**  The pinned semantics has no empty trace, so the initial state's acceptance
  is a don't-care: minimisation merges ``q_0`` with a state of the same transitions when one
  exists (``G a`` has 2 states, not 3).  When it stays separate it is marked rejecting.
  ``accepts`` of a trace with T = 0 raises ValueError.
- **Sink.**  ``dfa.sink`` is the rejecting sink (every letter loops, not accepting), or None;
  ``dfa.accepting_sink`` its accepting counterpart (phi already satisfied whatever follows).
  Minimal state counts include the sink (``a U b`` has 3 states).
- **State numbering.**  ``initial == 0``; other states in breadth-first order from it, trying
  each state's successors in increasing letter order.  Deterministic.
- **Parameters and caching.**  The automaton depends only on the formula's *shape*: the formula
  with each literal replaced by its slot number (``progression.slotted``).  Structures are
  cached by shape (LRU, ``CACHE_SIZE``), so ``to_dfa(phi.with_params(theta))`` -- or
  ``dfa.with_params(theta)`` -- reuses the automaton and only rebinds the labelling's
  thresholds.  It is rebuilt only when ``theta`` changes which atom occurrences are the same
  literal (two thresholds becoming equal or unequal), which changes the shape.
- **Letter tables.**  A letter is the int64 bit mask of the literal truths (bit j = slot j).
  With at most ``EAGER_MAX_PROPS`` literals the full table ``(n_states, 2^n_props)`` is built at
  once; above, table columns are built lazily for the letters actually seen (a letter -> column
  map shared by every DFA of the shape; not thread-safe).  The set of states is always complete
  and minimal: it is found from the decision diagrams, never by enumerating letters.  Stepping
  is a table lookup; ``run`` on a batch is vectorised over N: letters are computed time-major
  (T, N), then one add and one fancy-index per time step into a table of next-state row
  offsets.
- **Input checks.**  As the robustness: a real numeric array with more than
  ``formula.max_index`` features and no NaN/inf in the features the formula reads (other
  features cannot change a label) -- else ValueError/TypeError naming the problem.
  ``accepts`` needs T >= 1; ``run`` of T = 0 states is just ``[q_0]``.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from .progression import (RawAutomaton, clause_items, diagram_leaves, diagram_paths,
                          evaluate_diagram, explore, slotted, to_formula)
from .syntax import Atom, Formula

__all__ = ["DFA", "to_dfa", "minimise", "EAGER_MAX_PROPS", "CACHE_SIZE"]

EAGER_MAX_PROPS = 10
"""Up to this many literals the full letter table (n_states, 2^n) is precomputed."""
CACHE_SIZE = 4096
"""Number of automaton structures kept in the shape cache."""


# -- minimisation -----------------------------------------------------------------------
def _canon(diagram, block, memo):
    """``diagram`` with its leaves mapped through ``block``, reduced (equal branches merged)."""
    if type(diagram) is not tuple:
        return block[diagram]
    key = id(diagram)
    out = memo.get(key)
    if out is None:
        slot, lo, hi = diagram
        lo, hi = _canon(lo, block, memo), _canon(hi, block, memo)
        out = lo if lo == hi else (slot, lo, hi)
        memo[key] = out
    return out


def minimise(raw: RawAutomaton):
    """Moore partition refinement of a raw automaton.

    Returns ``(diagrams, accepting, members)`` of the minimal automaton with state 0 initial and
    states numbered breadth-first; ``members[q]`` lists the raw states merged into q.
    """
    n = raw.n_states
    diagrams = raw.diagrams
    # state 0 (fresh initial, no incoming transition, acceptance don't-care) is left out of the
    # refinement and merged at the end.
    block = [0] + [1 if raw.accepting[q] else 0 for q in range(1, n)]
    if len(set(block[1:])) == 1:
        block = [0] * n
    n_blocks = len(set(block[1:]))
    while True:
        memo: dict = {}
        signatures: dict = {}
        new_block = [0] * n
        trees: list = [None] * n
        for q in range(1, n):
            trees[q] = _canon(diagrams[q], block, memo)
            new_block[q] = signatures.setdefault((block[q], trees[q]), len(signatures))
        if len(signatures) == n_blocks:
            break                 # stable: ``block`` is the final partition, ``trees`` use it
        block = new_block
        n_blocks = len(signatures)
        if n_blocks == n - 1:     # every state alone: nothing left to split
            memo = {}
            trees = [None] + [_canon(diagrams[q], block, memo) for q in range(1, n)]
            break
    # the tree and acceptance of every block
    block_tree: dict[int, object] = {}
    block_acc: dict[int, bool] = {}
    for q in range(1, n):
        if block[q] not in block_tree:
            block_tree[block[q]] = trees[q]
            block_acc[block[q]] = raw.accepting[q]
    init_tree = _canon(diagrams[0], block, memo)
    matches = [b for b in sorted(block_tree) if block_tree[b] == init_tree]
    if matches:
        # prefer a rejecting block: the empty trace is then (conventionally) rejected
        matches.sort(key=lambda b: block_acc[b])
        block[0] = matches[0]
    else:
        block[0] = n_blocks
        block_tree[n_blocks] = init_tree
        block_acc[n_blocks] = False
    # breadth-first renumbering from the initial block
    order = {block[0]: 0}
    queue = [block[0]]
    for b in queue:
        for leaf in diagram_leaves(block_tree[b]):
            if leaf not in order:
                order[leaf] = len(order)
                queue.append(leaf)
    memo = {}
    final = [order[b] for b in block]
    members: list[list[int]] = [[] for _ in order]
    for q in range(n):
        members[final[q]].append(q)
    # block trees relabelled with the final numbering (a bijection keeps them reduced)
    new_diagrams = tuple(_canon(block_tree[b], order, memo) for b in queue)
    accepting = tuple(bool(block_acc[b]) for b in queue)
    return new_diagrams, accepting, tuple(tuple(m) for m in members)


# -- the shape-level structure (cached) --------------------------------------------------
class _Structure:
    """Minimal automaton of one shape: diagrams, acceptance and the letter table."""

    def __init__(self, shape: tuple, n_props: int):
        """``shape``, ``n_props``: a shape and its number of slots (``progression.slotted``)."""
        self.shape = shape
        self.raw = explore(shape, n_slots=n_props)
        self.n_props = n_props
        self.diagrams, accepting, self.members = minimise(self.raw)
        self.n_states = len(self.diagrams)
        self.accepting_mask = np.array(accepting, dtype=bool)
        self.accepting_mask.setflags(write=False)
        self.accepting = frozenset(q for q, a in enumerate(accepting) if a)
        self.sink = self._sink(False)
        self.accepting_sink = self._sink(True)
        self.eager = self.n_props <= EAGER_MAX_PROPS
        if self.eager:
            width = 1 << self.n_props
            if width <= 64:                            # tiny: plain Python beats numpy calls
                self.rows = [_row(d, width) for d in self.diagrams]
                self.table = np.array(self.rows, dtype=np.int64)
            else:
                letters = np.arange(width, dtype=np.int64)
                self.table = np.stack([_evaluate_all(d, letters) for d in self.diagrams])
                self.rows = self.table.tolist()
            self.table.setflags(write=False)
            self._offsets = (self.table * width).ravel()
        else:
            self.rows = None                           # no single-state fast path
            self._column_of: dict[int, int] = {}
            self._columns = np.empty((self.n_states, 16), dtype=np.int64)

    def _sink(self, accepting: bool):
        for q, d in enumerate(self.diagrams):
            if d == q and bool(self.accepting_mask[q]) == accepting:
                return q
        return None

    def offset_table(self) -> np.ndarray:
        """Flat ``table * width`` (eager tables): entry ``q*width + letter`` is ``q' * width``."""
        return self._offsets

    # lazy letter -> column map (formulas with more than EAGER_MAX_PROPS literals)
    def columns(self, letters: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(table, columns)`` with ``table[q, columns[...]] = delta(q, letters[...])``."""
        if self.eager:
            return self.table, letters
        unique, inverse = np.unique(letters, return_inverse=True)
        cols = np.empty(unique.shape[0], dtype=np.int64)
        for i, letter in enumerate(unique.tolist()):
            c = self._column_of.get(letter)
            if c is None:
                c = self._add_column(letter)
            cols[i] = c
        width = len(self._column_of)
        return self._columns[:, :width], cols[inverse].reshape(letters.shape)

    def _add_column(self, letter: int) -> int:
        c = len(self._column_of)
        if c == self._columns.shape[1]:
            grown = np.empty((self.n_states, 2 * c), dtype=np.int64)
            grown[:, :c] = self._columns
            self._columns = grown
        self._columns[:, c] = [evaluate_diagram(d, letter) for d in self.diagrams]
        self._column_of[letter] = c
        return c


def check_states(max_index: int, states, ndims=(2, 3)) -> np.ndarray:
    """``states`` as an array after the dtype/shape checks of the module docstring (``ndims``
    allowed); finiteness is checked by the labelling, on the features the formula reads."""
    array = np.asarray(states)
    if array.dtype == object or not (np.issubdtype(array.dtype, np.floating)
                                     or np.issubdtype(array.dtype, np.integer)):
        raise TypeError(f"states must be a real numeric array, got dtype {array.dtype}")
    if array.ndim not in ndims:
        shapes = {1: "(k,)", 2: "(T, k)", 3: "(N, T, k)"}
        raise ValueError(f"states must have shape {' or '.join(shapes[d] for d in ndims)}, "
                         f"got shape {array.shape}")
    if array.shape[-1] <= max_index:
        raise ValueError(f"formula reads state index {max_index} but states have only "
                         f"k={array.shape[-1]} features (shape {array.shape})")
    return array


@functools.lru_cache(maxsize=None)
def _bit_pattern(slot: int, width: int) -> tuple[bool, ...]:
    return tuple(bool((a >> slot) & 1) for a in range(width))


def _row(diagram, width: int) -> list[int]:
    """Leaf of ``diagram`` for every letter ``0 .. width-1`` (plain Python, small widths)."""
    if type(diagram) is not tuple:
        return [diagram] * width
    slot, lo, hi = diagram
    return [hi_leaf if bit else lo_leaf
            for lo_leaf, hi_leaf, bit in zip(_row(lo, width), _row(hi, width),
                                             _bit_pattern(slot, width))]


def _evaluate_all(diagram, letters: np.ndarray) -> np.ndarray:
    """Leaf of ``diagram`` for every letter: (L,) int64."""
    if type(diagram) is not tuple:
        return np.full(letters.shape, diagram, dtype=np.int64)
    slot, lo, hi = diagram
    return np.where((letters >> slot) & 1, _evaluate_all(hi, letters), _evaluate_all(lo, letters))


@functools.lru_cache(maxsize=CACHE_SIZE)
def _structure(shape: tuple, n_props: int) -> _Structure:
    return _Structure(shape, n_props)


# -- the public DFA ----------------------------------------------------------------------
class DFA:
    """Minimal DFA of a pTLTL formula, bound to the formula's thresholds.

    Attributes: ``n_states``, ``initial`` (always 0), ``accepting`` (frozenset of states),
    ``sink`` (rejecting sink or None), ``accepting_sink``, ``n_props`` (distinct literals),
    ``literals`` (tuple of ``Atom``; proposition j is "literal j has robustness > 0", a negated
    atom appears as its strict complement, ``!(x < c)`` -> ``x > c``), ``formula``.

    Shapes: a state is (k,); a trace (T, k); a batch (N, T, k), k > every index the formula
    reads.  Build with :func:`to_dfa`.
    """

    def __init__(self, structure: _Structure, literal_list, formula: Formula):
        self._s = structure
        self.formula = formula
        self.literals = tuple(Atom(i, op, c) for i, op, c in literal_list)
        self._index = np.array([a.index for a in self.literals], dtype=np.intp)
        # x > c  <=>  -x < -c exactly (negation is exact), so one vectorised strict "<"
        self._sign = np.array([1.0 if a.op == "<" else -1.0 for a in self.literals])
        self._signed_thresholds = self._sign * np.array([a.threshold for a in self.literals])
        self._max_index = max((a.index for a in self.literals), default=-1)  # = max_index
        # the single-state fast path (ProductEnv steps one state at a time)
        self._scalar_literals = tuple((a.index, a.op == "<", a.threshold) for a in self.literals)
        self._rows = self._s.rows
        self.accepting = structure.accepting

    # -- structure ---------------------------------------------------------------------
    @property
    def n_states(self) -> int:
        return self._s.n_states

    @property
    def n_props(self) -> int:
        return self._s.n_props

    @property
    def initial(self) -> int:
        return 0

    @property
    def sink(self) -> int | None:
        return self._s.sink

    @property
    def accepting_sink(self) -> int | None:
        return self._s.accepting_sink

    @property
    def accepting_mask(self) -> np.ndarray:
        """(n_states,) bool, read-only: ``accepting_mask[q]`` iff q is accepting."""
        return self._s.accepting_mask

    @property
    def table(self) -> np.ndarray:
        """(n_states, 2**n_props) int64 transition table ``table[q, letter]`` (read-only).

        Only for formulas with at most ``EAGER_MAX_PROPS`` literals; larger ones build their
        columns lazily (use ``transition``/``step``/``run``)."""
        if not self._s.eager:
            raise ValueError(f"this DFA has {self.n_props} literals (> EAGER_MAX_PROPS="
                             f"{EAGER_MAX_PROPS}); its table is built lazily, use step/run")
        return self._s.table

    def with_params(self, theta) -> "DFA":
        """The DFA of ``formula.with_params(theta)`` (the automaton is shared if the shape is)."""
        return to_dfa(self.formula.with_params(theta))

    def __repr__(self) -> str:
        return (f"DFA(n_states={self.n_states}, n_props={self.n_props}, "
                f"accepting={sorted(self.accepting)}, sink={self.sink}, formula='{self.formula}')")

    # -- labelling ---------------------------------------------------------------------
    def _bits(self, states, ndims) -> np.ndarray:
        """Literal truths of checked states: (..., k) -> (..., n_props) bool."""
        array = check_states(self._max_index, states, ndims)
        values = array[..., self._index]                              # gather: (..., P)
        if values.size and not np.isfinite(values).all():
            raise ValueError("states contain NaN or infinite values in the features the "
                             f"formula reads (indices {sorted(set(self._index.tolist()))})")
        return np.less(values * self._sign, self._signed_thresholds)

    def _letter_dtype(self):
        p = self.n_props
        return np.uint8 if p <= 8 else np.uint16 if p <= 16 else np.uint32 if p <= 32 \
            else np.int64

    def _pack(self, bits: np.ndarray) -> np.ndarray:
        """(..., P) bool -> (...,) int64 letter bit masks (bit j = literal j)."""
        letters = np.zeros(bits.shape[:-1], dtype=np.int64)
        for j in range(bits.shape[-1]):
            letters |= bits[..., j].astype(np.int64) << j
        return letters

    def _letters_time_major(self, states) -> np.ndarray:
        """Letters of (N, T, k) or (T, k) states as a time-major (T, N) array (hot path).

        One gather of the features read (a single pass over the states), one strict
        comparison per literal on it, the letters transposed once at the end.  (numpy is slow
        on a short last axis, so there is no vectorised (N, T, P) comparison.)
        """
        array = check_states(self._max_index, states, (2, 3))
        batch = array[None] if array.ndim == 2 else array
        features = sorted(set(self._index.tolist()))
        where = {f: i for i, f in enumerate(features)}
        gathered = np.take(batch, features, axis=2).astype(np.float64, copy=False)  # (N, T, F)
        if gathered.size and not np.isfinite(np.add.reduce(gathered, axis=None)) and \
                not np.isfinite(gathered).all():
            raise ValueError("states contain NaN or infinite values in the features the "
                             f"formula reads (indices {features})")
        dtype = self._letter_dtype()
        letters = np.zeros(batch.shape[:2], dtype=dtype)
        for j, (index, sign, signed_c) in enumerate(zip(self._index.tolist(), self._sign.tolist(),
                                                        self._signed_thresholds.tolist())):
            column = gathered[:, :, where[index]]
            bit = np.less(column, signed_c) if sign > 0 else np.greater(column, -signed_c)
            letters |= bit.view(np.uint8).astype(dtype, copy=False) << dtype(j)
        return np.ascontiguousarray(letters.T)

    def label(self, states) -> np.ndarray:
        """Truth of every literal (strict ``<``/``>``, as robustness > 0).

        states (k,) -> (n_props,) bool; (T, k) -> (T, n_props); (N, T, k) -> (N, T, n_props).
        """
        return self._bits(states, (1, 2, 3))

    def letters(self, states) -> np.ndarray:
        """Letter bit masks (bit j = literal j).

        states (k,) -> int; (T, k) -> (T,) int64; (N, T, k) -> (N, T) int64.
        """
        out = self._pack(self._bits(states, (1, 2, 3)))
        return int(out) if out.ndim == 0 else out

    # -- stepping ----------------------------------------------------------------------
    def transition(self, q: int, letter: int) -> int:
        """``delta(q, letter)`` for a letter bit mask."""
        if not 0 <= q < self.n_states:
            raise ValueError(f"state {q} out of range [0, {self.n_states})")
        if not 0 <= letter < (1 << self.n_props):
            raise ValueError(f"letter {letter} out of range [0, 2**{self.n_props})")
        return evaluate_diagram(self._s.diagrams[q], int(letter))

    def step(self, q, state):
        """``delta(q, L(state))``.

        q: int with state (k,) -> int; or q (N,) int with states (N, k) -> (N,) int64.
        """
        if self._rows is not None and type(state) is np.ndarray and state.ndim == 1 \
                and state.dtype.kind == "f" and state.shape[0] > self._max_index \
                and type(q) in (int, np.int64) and 0 <= q < self.n_states:
            return self._rows[q][self._scalar_letter(state)]            # fast path
        letters = self._pack(self._bits(state, (1, 2)))
        if letters.ndim == 0:
            q = int(q)
            if not 0 <= q < self.n_states:
                raise ValueError(f"state {q} out of range [0, {self.n_states})")
            table, cols = self._s.columns(letters[None])
            return int(table[q, cols[0]])
        q = np.asarray(q, dtype=np.int64)
        if q.shape != letters.shape:
            raise ValueError(f"step: q must have shape ({letters.shape[0]},) for states of "
                             f"{letters.shape[0]} envs, got {q.shape}")
        if q.size and (q.min() < 0 or q.max() >= self.n_states):
            raise ValueError(f"step: DFA states out of range [0, {self.n_states})")
        table, cols = self._s.columns(letters)
        return table[q, cols]

    def _scalar_letter(self, state: np.ndarray) -> int:
        """Letter of one float state (k,) in plain Python (a few literals: no numpy calls)."""
        values = state.tolist()
        letter = 0
        for j, (index, is_lt, c) in enumerate(self._scalar_literals):
            x = values[index]
            if not math.isfinite(x):
                raise ValueError(f"states contain NaN or infinite values in the features the "
                                 f"formula reads (feature {index} = {x})")
            if (x < c) if is_lt else (x > c):
                letter |= 1 << j
        return letter

    def run(self, states) -> np.ndarray:
        """DFA states along a trace: ``q_0`` then the state after each input state.

        states (T, k) -> (T+1,) int64; (N, T, k) -> (N, T+1) int64.
        """
        single = np.ndim(states) == 2
        letters = self._letters_time_major(states)                    # (T, N): contiguous rows
        t, n = letters.shape
        table, cols = self._s.columns(letters)
        width = table.shape[1]
        # a table of row offsets (next state * width): one add and one take per time step
        flat = self._s.offset_table() if self._s.eager else (table * width).ravel()
        cols = cols.astype(np.int64, copy=False)
        out = np.empty((t + 1, n), dtype=np.int64)
        out[0] = 0                                                       # q0 * width
        for i in range(t):
            out[i + 1] = flat[out[i] + cols[i]]
        out //= width
        out = np.ascontiguousarray(out.T)
        return out[0] if single else out

    def accepts(self, states):
        """Whether the trace is accepted (== ``robustness(phi, states) > 0``).

        states (T, k) -> bool; (N, T, k) -> (N,) bool.
        """
        q = self.run(states)
        if q.shape[-1] < 2:
            raise ValueError("accepts: a trace needs at least one time step (T >= 1), got T = 0")
        last = self._s.accepting_mask[q[..., -1]]
        return bool(last) if np.ndim(last) == 0 else last

    # -- inspection --------------------------------------------------------------------
    def describe(self, q: int, names=None, digits: int | None = 4) -> str:
        """What state q still requires of the rest of the trace, as text.

        An obligation written ``psi`` holds on the remaining trace (``G``/``R`` also when it
        is empty); ``+[psi]`` additionally needs at least one more step (a pending strong
        next whose formula would otherwise accept the empty rest).
        """
        from .text import pretty

        members = [m for m in self._s.members[q] if m != 0]
        if not members:
            return "start"
        raw = self._s.raw
        residual = min((raw.residuals[m] for m in members), key=lambda r: (
            sum(c.bit_count() for c in r), len(r), sorted(r)))
        if residual == frozenset():
            return "false"
        if 0 in residual:
            return "true"
        lits = [(a.index, a.op, a.threshold) for a in self.literals]
        bind = functools.partial(to_formula, literals=lits)

        clauses = []
        for clause in sorted(residual):
            parts = []
            items = clause_items(clause)
            for item in items:
                node, weak = raw.obligation(item)
                text = pretty(bind(node), names, digits=digits)
                if not weak and _accepts_empty(node):
                    text = f"+[{text}]"
                elif node[0] in ("&", "|", "U", "R") and len(items) > 1:
                    text = f"({text})"
                parts.append(text)
            clauses.append(" ∧ ".join(parts))
        return " ∨ ".join(f"({c})" if len(residual) > 1 and len(c.split(" ∧ ")) > 1 else c
                          for c in clauses)

    def edges(self, names=None, digits: int | None = 4, ascii: bool = False):
        """Transitions grouped by (source, target) with a readable guard.

        Returns a list of ``(q, q_next, guard)``; the guard is a disjunction of conjunctions of
        literal truths, a false literal written with the non-strict complement (``x ≥ c``).
        """
        from .text import to_text

        ge, le, conj, disj = ((">=", "<=", " & ", " | ") if ascii
                              else ("≥", "≤", " ∧ ", " ∨ "))

        def literal_text(slot: int, bit: bool) -> str:
            atom = self.literals[slot]
            text = to_text(atom, names, digits=digits)
            if bit:
                return text
            return text.replace(f" {atom.op} ", f" {ge if atom.op == '<' else le} ", 1)

        out = []
        for q, diagram in enumerate(self._s.diagrams):
            targets = sorted({leaf for _, leaf in diagram_paths(diagram)})
            for target in targets:
                # the reduced diagram of "delta(q, .) == target": its paths to True
                indicator = _canon(diagram, _Indicator(target), {})
                terms = [conj.join(literal_text(s, b) for s, b in path) if path else "true"
                         for path, leaf in diagram_paths(indicator) if leaf]
                guard = terms[0] if len(terms) == 1 else disj.join(
                    f"({t})" if conj in t else t for t in terms)
                out.append((q, target, guard))
        return out


class _Indicator:
    """Leaf map ``leaf -> leaf == target`` for ``_canon``."""

    def __init__(self, target: int):
        self.target = target

    def __getitem__(self, leaf: int) -> bool:
        return leaf == self.target


def _accepts_empty(node: tuple) -> bool:
    """Whether a shape node pending as a weak obligation accepts the empty rest of a trace."""
    tag = node[0]
    if tag in ("true", "G", "R"):
        return True
    if tag == "&":
        return _accepts_empty(node[1]) and _accepts_empty(node[2])
    if tag == "|":
        return _accepts_empty(node[1]) or _accepts_empty(node[2])
    return False  # false, atoms, X, F, U


def to_dfa(phi: Formula) -> DFA:
    """The minimal DFA of ``phi`` (accepts a trace iff robustness > 0), bound to its thresholds.

    The automaton is cached by the formula's shape (see the module docstring): formulas that
    differ only in thresholds share it.
    """
    if not isinstance(phi, Formula):
        raise TypeError(f"to_dfa expects a Formula, got {type(phi).__name__}")
    shape, literal_list = slotted(phi)
    return DFA(_structure(shape, len(literal_list)), literal_list, phi)

