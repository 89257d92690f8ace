"""Exact search of small trees on discrete data, by truth tables (observational equivalence).

Where every mining feature takes few distinct values on the data (boolean-like features, as in
LTL pattern samples), any two thresholds between the same two consecutive values give an atom
the same truth at every position, so the trees over those features have finitely many meanings
on the data: their *signatures*, the truth of the tree at every position of every expert and
learner trace (bits per trace set and time). ``signature_search`` enumerates them
bottom-up by node count, as enumerative program synthesis does: size 1 is the atoms ``s[i] < c``
and ``s[i] > c`` with ``c`` midway between consecutive values, size n applies ``X F G`` to the
trees of n - 1 nodes and ``& | U R`` to pairs whose sizes add up to n - 1. Two trees with equal
signatures are interchangeable inside every larger tree, so only the first (smallest) of each
signature is kept: the search is exact (no smaller tree separates the data better) and far
cheaper than fitting every shape (``enumeration.py``).

Temporal consistency (``operators.temporally_consistent``) is kept exactly: a tree with a
temporal root may stand anywhere; a tree whose root is ``&``/``|`` may stand only below a
temporal operator, unless all its children have temporal roots (then it is a constraint of its
own). So the search keeps the first tree of each signature twice over: among all trees (building
blocks below temporal operators) and among temporal-rooted trees (operands of ``&``/``|`` at the
top). Candidate constraints are the temporal-rooted trees and ``&``/``|`` of two of them.

Truth follows docs/semantics.md: strong ``X`` (false at the last position), ``F``/``G`` over the
rest of the trace, ``f U g`` true where ``g`` holds at some later-or-equal position with ``f``
holding before it, ``f R g`` its dual; thresholds never equal a data value, so truth and
robustness > 0 agree.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..logic import Always, And, Atom, Eventually, Formula, Next, Or, Release, Until
from .enumeration import COMMUTATIVE
from .thresholds import FitResult, MiningData

__all__ = ["discrete_levels", "signature_search", "SignatureSearch"]

CHUNK = 16384
"""Candidate trees whose truth tables are computed in one batch."""


def discrete_levels(data: MiningData, dims, max_levels: int) -> dict[int, np.ndarray] | None:
    """The distinct values of every feature in ``dims`` on the data, or None when one of them
    takes more than ``max_levels`` values (then the features are not discrete)."""
    levels = {}
    for i in dims:
        values = np.unique(np.concatenate([data.experts.data[i].ravel(),
                                           data.learners.data[i].ravel()]))
        if len(values) > max_levels:
            return None
        levels[int(i)] = values
    return levels


# ------------------------------------------------------------------------------------------
# truth tables on batches: (M, T, W) uint64, bit b of word w at time t is the truth of trace
# 64 w + b at t (bits past the last trace stay 0 under every operator: none negates)
# ------------------------------------------------------------------------------------------
def _pack(truth: np.ndarray) -> np.ndarray:
    """(A, N, T) booleans -> (A, T, W) words, traces along the bits."""
    a, n, steps = truth.shape
    words = -(-n // 64)
    bits = np.zeros((a, steps, words * 64), bool)
    bits[:, :, :n] = truth.transpose(0, 2, 1)
    return np.packbits(bits, axis=-1, bitorder="little").view(np.uint64)


def _next(a: np.ndarray) -> np.ndarray:
    out = np.zeros_like(a)
    out[:, :-1] = a[:, 1:]
    return out


def _eventually(a: np.ndarray) -> np.ndarray:
    return np.bitwise_or.accumulate(a[:, ::-1], axis=1)[:, ::-1]


def _always(a: np.ndarray) -> np.ndarray:
    return np.bitwise_and.accumulate(a[:, ::-1], axis=1)[:, ::-1]


def _until(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    out = np.empty_like(b)
    out[:, -1] = b[:, -1]
    for t in range(b.shape[1] - 2, -1, -1):
        out[:, t] = b[:, t] | (a[:, t] & out[:, t + 1])
    return out


def _release(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    out = np.empty_like(b)
    out[:, -1] = b[:, -1]
    for t in range(b.shape[1] - 2, -1, -1):
        out[:, t] = b[:, t] & (a[:, t] | out[:, t + 1])
    return out


UNARY = ((Next, _next), (Eventually, _eventually), (Always, _always))
BINARY = ((And, np.bitwise_and), (Or, np.bitwise_or), (Until, _until), (Release, _release))


@dataclass
class _Level:
    """Kept trees: their ids in the search's tree table and their truth tables."""

    ids: np.ndarray              # (M,) int
    experts: np.ndarray          # (M, T_E, W_E) uint64 (module: truth tables on batches)
    learners: np.ndarray         # (M, T_L, W_L) uint64

    def __len__(self) -> int:
        return len(self.ids)

    def take(self, rows) -> "_Level":
        return _Level(self.ids[rows], self.experts[rows], self.learners[rows])


_MIX = np.random.default_rng(20250711).integers(1, 2**63, size=4096, dtype=np.uint64) | 1


def _mixed(h: np.ndarray) -> np.ndarray:
    """A 64-bit finaliser (splitmix64's) on words, wrapping arithmetic."""
    h = h ^ (h >> np.uint64(30))
    h = h * np.uint64(0xBF58476D1CE4E5B9)
    h = h ^ (h >> np.uint64(27))
    h = h * np.uint64(0x94D049BB133111EB)
    return h ^ (h >> np.uint64(31))


def _signatures(level: _Level) -> tuple[np.ndarray, np.ndarray]:
    """The rows of ``level`` that are the first of their signature within it, and the
    signatures: 64-bit hashes of the truth tables (two different tables share one with
    probability 2^-64; below 1e-7 over a million trees)."""
    m = len(level)
    words = np.concatenate([level.experts.reshape(m, -1), level.learners.reshape(m, -1)],
                           axis=1)
    weights = np.resize(_MIX, words.shape[1])
    hashes = _mixed((_mixed(words + np.arange(words.shape[1], dtype=np.uint64)) * weights)
                    .sum(axis=1, dtype=np.uint64))
    unique, rows = np.unique(hashes, return_index=True)
    return rows, unique


class _Seen:
    """A set of 64-bit signatures: sorted arrays, merged as they accumulate."""

    def __init__(self):
        self.parts: list[np.ndarray] = []

    def add_new(self, hashes: np.ndarray) -> np.ndarray:
        """Mask of ``hashes`` (distinct) not yet in the set; adds them."""
        new = np.ones(len(hashes), bool)
        for part in self.parts:
            at = np.searchsorted(part, hashes).clip(max=len(part) - 1)
            new &= part[at] != hashes
        if new.any():
            self.parts.append(np.sort(hashes[new]))
        if len(self.parts) > 8:
            self.parts = [np.sort(np.concatenate(self.parts))]
        return new


def _pairs(n_left: int, n_right: int, same: bool):
    """Index pairs (i, j) of left x right in chunks of at most CHUNK (j > i when ``same``)."""
    rows = max(1, CHUNK // max(n_right, 1))
    for start in range(0, n_left, rows):
        i = np.repeat(np.arange(start, min(start + rows, n_left)), n_right)
        j = np.tile(np.arange(n_right), min(rows, n_left - start))
        if same:
            i, j = i[j > i], j[j > i]
        for s in range(0, len(i), CHUNK):
            yield i[s:s + CHUNK], j[s:s + CHUNK]


class SignatureSearch:
    """State of one bottom-up search (module docstring); ``run`` does the work.

    ``levels``: the distinct values (sorted) of each feature index that atoms may read. Trees
    are rows of a table (operator, left id, right id; atoms are the first rows), built as
    formulas only when asked (``formula``)."""

    def __init__(self, data: MiningData, levels: dict[int, np.ndarray]):
        self.data = data
        self.atoms = [Atom(i, op, float((a + b) / 2)) for i, values in levels.items()
                      for a, b in zip(values[:-1], values[1:]) for op in ("<", ">")]
        n = len(self.atoms)
        self.operator, self.left, self.right = [None] * n, [-1] * n, [-1] * n
        self.seen_any, self.seen_temporal, self.seen_constraint = _Seen(), _Seen(), _Seen()
        atoms = _Level(np.arange(n), self._truth(data.experts), self._truth(data.learners))
        empty = atoms.take(slice(0, 0))
        self.any: list[_Level] = [empty, atoms.take(self._new(_signatures(atoms), self.seen_any))]
        self.temporal: list[_Level] = [empty, empty]
        self.found_ids: list[np.ndarray] = []
        self.found_fitness: list[np.ndarray] = []
        self._best = 0.0
        self.trees = 0
        """Candidate trees whose truth tables were computed."""
        self._built: dict[int, Formula] = {}

    def _truth(self, states) -> np.ndarray:
        """Packed truth tables (A, T, W) of the atoms on prepared states (``.data``: (k, T,
        N))."""
        _, steps, n = states.data.shape
        table = np.zeros((len(self.atoms), n, steps), bool)
        for m, a in enumerate(self.atoms):
            values = states.data[a.index].T                               # (N, T)
            table[m] = values < a.threshold if a.op == "<" else values > a.threshold
        return _pack(table)

    @staticmethod
    def _new(signatures: tuple[np.ndarray, np.ndarray], seen: _Seen) -> np.ndarray:
        """The rows (of ``_signatures``' level) whose signature is not in ``seen`` (now
        added), in order."""
        rows, hashes = signatures
        return np.sort(rows[seen.add_new(hashes)])

    def _score(self, level: _Level) -> None:
        """Record candidate constraints with their Eq. (6) fitness."""
        accepted_experts = np.bitwise_count(level.experts[:, 0]).sum(axis=1)
        accepted_learners = np.bitwise_count(level.learners[:, 0]).sum(axis=1)
        accepts = accepted_experts == self.data.n_experts
        rejected = 1.0 - accepted_learners / self.data.n_learners
        scores = np.where(accepts, rejected, 0.0)
        self.found_ids.append(level.ids)
        self.found_fitness.append(scores)
        self._best = max(self._best, float(scores.max(initial=0.0)))

    def _candidates(self, size: int):
        """Batches of trees of ``size`` nodes: (operator, truth function, left level, right
        level or None, commutative on one level, role); role True: temporal-rooted, False: an
        ``&``/``|`` block for below a temporal operator, None: ``&``/``|`` of temporal-rooted
        trees (a constraint, not kept as a block: the False batch holds its signature)."""
        for op, fn in UNARY:
            yield op, fn, self.any[size - 1], None, False, True
        for left in range(1, size - 1):
            right = size - 1 - left
            for op, fn in BINARY:
                if op not in COMMUTATIVE:
                    yield op, fn, self.any[left], self.any[right], False, True
                elif left <= right:
                    yield op, fn, self.any[left], self.any[right], left == right, False
                    yield op, fn, self.temporal[left], self.temporal[right], left == right, None

    def _batches(self, op, fn, a: _Level, b: _Level | None, same: bool):
        """Chunks of candidate trees ``op(a[i])`` or ``op(a[i], b[j])`` with their truth
        tables, as levels of not yet numbered trees (ids: -1) and their children's ids."""
        if b is None:
            for s in range(0, len(a), CHUNK):
                part = a.take(slice(s, s + CHUNK))
                yield (_Level(np.full(len(part), -1), fn(part.experts), fn(part.learners)),
                       part.ids, np.full(len(part), -1))
            return
        for i, j in _pairs(len(a), len(b), same):
            yield (_Level(np.full(len(i), -1), fn(a.experts[i], b.experts[j]),
                          fn(a.learners[i], b.learners[j])), a.ids[i], b.ids[j])

    def _number(self, batch: _Level, op, left, right, rows: np.ndarray) -> None:
        """Give the trees ``rows`` of ``batch`` ids in the tree table."""
        start = len(self.operator)
        self.operator += [op] * len(rows)
        self.left += left[rows].tolist()
        self.right += right[rows].tolist()
        batch.ids[rows] = np.arange(start, start + len(rows))

    def run(self, max_size: int, budget: int) -> int:
        """Grow sizes 2..max_size until a perfect separator appears (it is then a smallest one)
        or the next batch would take the truth tables computed past ``budget``; returns the
        largest size searched completely (size 1, the atoms, on the first call)."""
        self._score(self.any[1])
        for size in range(2, max_size + 1):
            if self.best_fitness() >= 1.0:
                return size - 1
            grown_any: list[_Level] = []
            grown_temporal: list[_Level] = []
            for op, fn, a, b, same, role in self._candidates(size):
                for batch, left, right in self._batches(op, fn, a, b, same):
                    if self.trees + len(batch) > budget:
                        return size - 1
                    self.trees += len(batch)
                    signatures = _signatures(batch)
                    parts = []
                    if role is not False:
                        parts.append(("constraint", self.seen_constraint))
                    if role is not None:
                        parts.append(("any", self.seen_any))
                    if role:
                        parts.append(("temporal", self.seen_temporal))
                    kept = {name: self._new(signatures, seen) for name, seen in parts}
                    rows = np.unique(np.concatenate(list(kept.values())))
                    self._number(batch, op, left, right, rows)
                    if "constraint" in kept:
                        self._score(batch.take(kept["constraint"]))
                    if "any" in kept:
                        grown_any.append(batch.take(kept["any"]))
                    if "temporal" in kept:
                        grown_temporal.append(batch.take(kept["temporal"]))
                    if "constraint" in kept and self.best_fitness() >= 1.0:
                        return size - 1                   # smallest: no need to go on
            self.any.append(self._join(grown_any))
            self.temporal.append(self._join(grown_temporal))
        return max_size

    def _join(self, parts: list[_Level]) -> _Level:
        if not parts:
            return self.any[0]
        return _Level(np.concatenate([p.ids for p in parts]),
                      np.concatenate([p.experts for p in parts]),
                      np.concatenate([p.learners for p in parts]))

    def best_fitness(self) -> float:
        return self._best

    def formula(self, tree: int) -> Formula:
        """The formula of table row ``tree``."""
        if tree < len(self.atoms):
            return self.atoms[tree]
        if tree not in self._built:
            op, left, right = self.operator[tree], self.left[tree], self.right[tree]
            self._built[tree] = (op(self.formula(left)) if right < 0 else
                                 op(self.formula(left), self.formula(right)))
        return self._built[tree]

    def best(self, keep: int) -> list[tuple[Formula, float]]:
        """The ``keep`` candidate constraints of highest fitness (then fewest nodes; the
        search order already puts smaller trees first), as (formula, fitness)."""
        if not self.found_ids:
            return []
        ids, scores = np.concatenate(self.found_ids), np.concatenate(self.found_fitness)
        order = np.argsort(-scores, kind="stable")[:keep]
        return [(self.formula(int(ids[j])), float(scores[j])) for j in order]


def signature_search(data: MiningData, dims, max_size: int, budget: int,
                     max_levels: int = 4, keep: int = 200
                     ) -> tuple[list[FitResult], int, int] | None:
    """Exact search (module docstring) of the trees of at most ``max_size`` nodes over ``dims``,
    computing at most ``budget`` truth tables; None when a feature of ``dims`` takes more than
    ``max_levels`` values on the data. Returns the ``keep`` best candidate constraints as
    ``FitResult`` (fitness by robustness, highest first, then smaller), the largest size
    searched completely and the number of candidate trees whose truth tables were computed."""
    levels = discrete_levels(data, dims, max_levels)
    if levels is None:
        return None
    search = SignatureSearch(data, {i: v for i, v in levels.items() if len(v) > 1})
    complete = search.run(max_size, budget)
    results = []
    for phi, _ in search.best(keep):
        score = float(data.evaluate(phi, phi.params[None])[0][0])
        results.append(FitResult(phi, score, data.n_experts + data.n_learners))
    results.sort(key=lambda r: (-r.fitness, r.formula.size))
    return results, complete, search.trees
