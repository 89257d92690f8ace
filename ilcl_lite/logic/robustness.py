"""Quantitative semantics of pTLTL: the robustness function, vectorised (paper III-B).

Semantics (docs/semantics.md), on a finite trace ``s_0 .. s_{T-1}`` (every position inclusive):

    rho(x < c, t) = c - x_t          rho(x > c, t) = x_t - c          rho(!mu, t) = -rho(mu, t)
    rho(f & g) = min                 rho(f | g) = max                 true = +inf, false = -inf
    rho(X f, t)   = rho(f, t+1), and -inf at t = T-1 (strong next)
    rho(F f, t)   = max_{t' in [t, T-1]} rho(f, t')
    rho(G f, t)   = min_{t' in [t, T-1]} rho(f, t')
    rho(f U g, t) = max_{t' >= t} min(rho(g, t'), min_{t <= t'' < t'} rho(f, t''))
    rho(f R g, t) = min_{t' >= t} max(rho(g, t'), max_{t <= t'' < t'} rho(f, t''))

A trace satisfies ``phi`` iff ``rho(phi, 0) > 0``.

Implementation: each node is evaluated once for the whole batch into a time-major array
``(T, M, N)`` (M parameter vectors, N trajectories; M = 1 without batched parameters), so the
cost is O(|phi| * M * N * T).  On raw (N, T, k) input only the features the formula reads are
copied, once each, into time-major (T, N) arrays (``prepare_states`` does this once per batch).
``F``/``G`` are backward running max/min and ``U``/``R`` use the backward recursions

    rho(f U g, t) = max(rho(g, t), min(rho(f, t), rho(f U g, t+1))),   rho(f U g, T) = -inf
    rho(f R g, t) = min(rho(g, t), max(rho(f, t), rho(f R g, t+1))),   rho(f R g, T) = +inf

which loop over T only (each step a contiguous row, written in place), never O(T^2).
``robustness`` needs t = 0 only, so a node is computed only at the positions its parent reads:
``F``/``G`` at t = 0 are one max/min over time, ``f U g`` at t = 0 is
``max_t' min(g(t'), min_{t'' < t'} f(t''))`` (a forward running min of f, then one max over
time), dually ``R``.  min/max are exact, so every order gives the same floats.  Intermediate
arrays come from a per-thread workspace kept between calls: touching fresh memory (a page
fault per 4 KiB page) costs more than the arithmetic at these sizes.
"""

from __future__ import annotations

import math
import threading

import numpy as np

from .syntax import (Always, And, Atom, Bottom, Eventually, Formula, Next, Not, Or, Release, Top,
                     Until)

__all__ = ["robustness", "robustness_trace", "satisfied", "subformula_traces", "prefix_robustness",
           "prepare_states", "PreparedStates"]


def _validated_array(states) -> np.ndarray:
    """``states`` as a real (T, k) or (N, T, k) array, T >= 1, any dtype and layout (a view).

    Integer and float32 input is converted feature by feature when the features are copied."""
    array = np.asarray(states)
    if array.dtype.kind not in "fiu":                   # float, signed or unsigned integer
        raise TypeError(f"states must be a real numeric array, got dtype {array.dtype}")
    if array.ndim not in (2, 3):
        raise ValueError(f"states must have shape (T, k) or (N, T, k), got shape {array.shape}")
    if array.shape[-2] < 1:
        raise ValueError(f"states must hold at least one time step, got shape {array.shape}")
    return array


def _check_finite(values: np.ndarray, what: str) -> None:
    # one fast reduction; the elementwise test only when the sum is not finite
    if not math.isfinite(np.add.reduce(values, axis=None)) and not np.isfinite(values).all():
        raise ValueError(f"states contain NaN or infinite values in {what}")


class PreparedStates:
    """States validated once and stored time-major, for many robustness calls on one batch.

    ``prepare_states(states)`` with states (T, k) or (N, T, k); ``robustness``,
    ``robustness_trace`` and ``satisfied`` accept the result wherever they accept states, and
    skip the per-call copy into time-major layout (what mining does thousands of times).
    ``data``: (k, T, N) contiguous float64.
    """

    __slots__ = ("data", "shape")

    def __init__(self, states):
        array = _validated_array(states)
        self.shape = array.shape
        batch = array[None] if array.ndim == 2 else array
        self.data = np.ascontiguousarray(batch.transpose(2, 1, 0), dtype=np.float64)
        _check_finite(self.data, "the batch")

    @property
    def single(self) -> bool:
        """True when prepared from one (T, k) trace."""
        return len(self.shape) == 2

    def subset(self, indices) -> "PreparedStates":
        """The trajectories ``indices`` of a batch, still prepared: (len(indices), T, k)."""
        if self.single:
            raise ValueError("subset needs a batch (N, T, k), not a single trace")
        indices = np.asarray(indices, dtype=int)
        if indices.ndim != 1 or indices.size == 0:
            raise ValueError(f"subset needs a non-empty 1-D index array, got {indices.shape}")
        chosen = object.__new__(PreparedStates)
        chosen.data = np.ascontiguousarray(self.data[:, :, indices])
        chosen.shape = (indices.size,) + self.shape[1:]
        return chosen


def prepare_states(states) -> PreparedStates:
    """Validate ``states`` (T, k) or (N, T, k) once and store them time-major."""
    return states if isinstance(states, PreparedStates) else PreparedStates(states)


#: a thread keeps its scratch memory for the next call up to this many float64 elements
WORKSPACE_ELEMENTS = 1 << 22


class _Workspace(threading.local):
    """Scratch arrays for one evaluation, carved from memory kept between calls (per thread).

    ``reset(mark)`` invalidates every array handed out after ``used`` was ``mark`` (0: all);
    ``take(shape)`` is an uninitialised float64 array. The buffer grows to what an evaluation
    needs, up to WORKSPACE_ELEMENTS; beyond, arrays are fresh.
    """

    def __init__(self):
        self.buffer = np.empty(0)
        self.used = 0

    def reset(self, mark: int = 0) -> None:
        self.used = mark

    def take(self, shape: tuple[int, ...]) -> np.ndarray:
        size = math.prod(shape)
        start = self.used
        self.used += -(-size // 8) * 8                      # 64-byte aligned slices
        if self.used > self.buffer.size:
            if self.used > WORKSPACE_ELEMENTS:
                return np.empty(shape)
            # arrays handed out earlier keep the old buffer alive
            self.buffer = np.empty(min(max(self.used, 2 * self.buffer.size), WORKSPACE_ELEMENTS))
        return self.buffer[start:start + size].reshape(shape)


_WORKSPACE = _Workspace()


def _features(phi: Formula, states, workspace: _Workspace
              ) -> tuple[dict[int, np.ndarray], tuple[int, int], bool, dict[int, int] | None]:
    """Time-major (T, N) arrays of the features ``phi`` reads; (T, N); single; readers.

    For raw arrays only the features the formula reads are copied (into ``workspace``, as
    float64, whatever the input's dtype and layout) and checked for NaN/inf (the others cannot
    change its robustness); ``readers`` counts the atoms reading each such scratch copy (None
    for a PreparedStates, whose data must not be written)."""
    if not isinstance(phi, Formula):
        raise TypeError(f"expected a Formula, got {type(phi).__name__}")
    prepared = isinstance(states, PreparedStates)
    array = states.data if prepared else _validated_array(states)
    shape = states.shape if prepared else array.shape
    readers: dict[int, int] = {}
    for atom in phi.atoms:
        readers[atom.index] = readers.get(atom.index, 0) + 1
    if readers and shape[-1] <= max(readers):
        raise ValueError(f"formula reads state index {max(readers)} but states have only "
                         f"k={shape[-1]} features (shape {shape})")
    single = len(shape) == 2
    T, N = shape[-2], 1 if single else shape[0]
    features = {}
    for index in sorted(readers):
        if prepared:
            features[index] = array[index]
        else:
            column = array[..., index]                    # (T,) or (N, T), strided
            features[index] = workspace.take((T, N))
            np.copyto(features[index], column[:, None] if single else column.T)
            _check_finite(features[index], f"feature {index}")
    return features, (T, N), single, None if prepared else readers


def _check_params(phi: Formula, params) -> np.ndarray:
    array = np.asarray(params, dtype=np.float64)
    n = phi.n_params
    if array.ndim != 2 or array.shape[1] != n:
        raise ValueError(f"params must have shape (M, {n}) for a formula with {n} parameters, "
                         f"got shape {array.shape}")
    if array.shape[0] < 1:
        raise ValueError("params must hold at least one parameter vector (M >= 1)")
    if np.isnan(array).any():
        raise ValueError("params contain NaN")
    return array


class _Evaluator:
    """Evaluates every node of one formula on time-major features ``{index: (T, N)}``.

    ``eval(node, first)`` is the robustness of ``node`` at every t, (T, M or 1, N), or with
    ``first`` at t = 0 only, (1, M or 1, N). Every array a node returns is a scratch buffer of
    this evaluation (from the workspace; atoms and constants take one, every other node
    computes in place into a child's buffer). Given ``readers`` (atoms per feature, for scratch
    copies of features), the last atom reading a feature computes in place into its array.
    When recording sub-formula traces, a copy is kept of each result before a parent
    overwrites it.
    """

    def __init__(self, features: dict[int, np.ndarray], shape: tuple[int, int],
                 thresholds: np.ndarray | None, workspace: _Workspace, record: bool = False,
                 readers: dict[int, int] | None = None):
        self.features = features
        self.T, self.N = shape
        # thresholds: (M, n_params) or None (use the formula's own, M = 1)
        self.thresholds = thresholds
        self.M = 1 if thresholds is None else thresholds.shape[0]
        self.next_param = 0
        self.recorded: list[tuple[Formula, np.ndarray]] | None = [] if record else None
        # atoms still to read each scratch feature (the last one may overwrite it)
        self.readers = {} if readers is None or thresholds is not None else dict(readers)
        self.take = workspace.take
        if not record:
            self.eval = self._eval                  # no per-node wrapper when not recording

    def eval(self, node: Formula, first: bool = False) -> np.ndarray:
        """Robustness of ``node``: (T or 1 with ``first``, M or 1, N), a scratch buffer."""
        if self.recorded is not None:
            slot = len(self.recorded)
            self.recorded.append((node, None))
        out = self._eval(node, first)
        if self.recorded is not None:
            self.recorded[slot] = (node, out.copy())
        return out

    @staticmethod
    def _broadcast(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """The operand of the broadcast shape: both are (rows, 1 or M, N), same rows and N."""
        return a if a.shape[1] >= b.shape[1] else b

    def _atom(self, node: Atom, first: bool) -> np.ndarray:
        column = self.next_param
        self.next_param += 1
        feature = self.features[node.index]                       # (T, N)
        rows = 1 if first else self.T
        if self.thresholds is None:
            c = node.threshold
            left = self.readers.get(node.index, 0) - 1
            self.readers[node.index] = left
            out = feature[:rows, None] if left == 0 else self.take((rows, 1, self.N))
        else:
            c = self.thresholds[None, :, column, None]               # (1, M, 1)
            out = self.take((rows, self.M, self.N))
        feature = feature[:rows, None]                                 # (rows, 1, N)
        return np.subtract(c, feature, out=out) if node.op == "<" else \
            np.subtract(feature, c, out=out)

    def _eval(self, node: Formula, first: bool = False) -> np.ndarray:
        if isinstance(node, Atom):
            return self._atom(node, first)
        if isinstance(node, Not):
            child = self.eval(node.child, first)
            return np.negative(child, out=child)
        if isinstance(node, (Top, Bottom)):
            out = self.take((1 if first else self.T, 1, self.N))
            out.fill(np.inf if isinstance(node, Top) else -np.inf)
            return out
        if isinstance(node, (And, Or)):
            a, b = self.eval(node.left, first), self.eval(node.right, first)
            combine = np.minimum if isinstance(node, And) else np.maximum
            return combine(a, b, out=self._broadcast(a, b))
        if isinstance(node, Next):
            child = self.eval(node.child)
            if first:
                if self.T == 1:
                    child.fill(-np.inf)
                    return child
                return child[1:2]
            child[:-1] = child[1:]
            child[-1] = -np.inf
            return child
        if isinstance(node, (Eventually, Always)):
            child = self.eval(node.child)
            combine = np.maximum if isinstance(node, Eventually) else np.minimum
            if first:
                out = self.take((1,) + child.shape[1:])
                combine.reduce(child, axis=0, out=out[0])
                return out
            # backward running max/min, row by row in place (faster than ufunc.accumulate)
            rows = list(child)
            for row, later in zip(rows[-2::-1], rows[:0:-1]):
                combine(row, later, out=row)
            return child
        if isinstance(node, (Until, Release)):
            f, g = self.eval(node.left), self.eval(node.right)
            inner, outer = (np.minimum, np.maximum) if isinstance(node, Until) else \
                (np.maximum, np.minimum)
            if first:
                return self._until_first(f, g, inner, outer)
            # out[t] = outer(g[t], inner(f[t], out[t + 1])), out[T-1] = g[T-1]: in g's buffer
            shape = self._broadcast(f, g).shape
            if g.shape == shape:
                out = g
            else:
                out = self.take(shape)
                np.copyto(out, g)
            rows = list(out)
            step = self.take(shape[1:])
            for row, f_row, later in zip(rows[-2::-1], f[-2::-1], rows[:0:-1]):
                inner(f_row, later, out=step)
                outer(row, step, out=row)
            return out
        raise TypeError(f"unknown formula node {type(node).__name__}")

    def _until_first(self, f, g, inner, outer) -> np.ndarray:
        """``f U g`` (or ``f R g``) at t = 0: outer over t' of inner(g(t'), inner_{t''<t'} f)."""
        out = self.take((1,) + self._broadcast(f, g).shape[1:])
        np.copyto(out[0], g[0])
        if self.T > 1:
            rows = list(f[:-1])                          # forward running min/max of f
            for row, earlier in zip(rows[1:], rows):
                inner(row, earlier, out=row)
            pairs = self._broadcast(f[:-1], g[1:])
            inner(f[:-1], g[1:], out=pairs)
            best = self.take(pairs.shape[1:])
            outer.reduce(pairs, axis=0, out=best)
            outer(out[0], best, out=out[0])
        return out


#: batched parameters are evaluated in chunks of about this many (M * N * T) elements per
#: node array, so the working set stays in cache instead of streaming (T, M, N) through memory
CHUNK_ELEMENTS = 1 << 17


def _evaluate(phi: Formula, states, params, first_step_only: bool):
    """Robustness of ``phi``, time-major: fresh (T or 1, M, N), M = 1 without params; single.

    With params, rows of thresholds are evaluated in chunks of CHUNK_ELEMENTS."""
    workspace = _WORKSPACE
    workspace.reset()
    features, (T, N), single, readers = _features(phi, states, workspace)
    thresholds = None if params is None else _check_params(phi, params)
    rows = 1 if thresholds is None else thresholds.shape[0]
    out = np.empty((1 if first_step_only else T, rows, N))
    if thresholds is None:
        evaluator = _Evaluator(features, (T, N), None, workspace, readers=readers)
        np.copyto(out, evaluator.eval(phi, first_step_only))
        return out, single
    chunk = max(1, CHUNK_ELEMENTS // (T * N))
    mark = workspace.used
    for start in range(0, rows, chunk):
        workspace.reset(mark)                   # the features stay, the chunk's scratch goes
        block = thresholds[start:start + chunk]
        evaluator = _Evaluator(features, (T, N), block, workspace)
        np.copyto(out[:, start:start + len(block)], evaluator.eval(phi, first_step_only))
    return out, single


def _shape_out(values: np.ndarray, single: bool, batched: bool) -> np.ndarray:
    """values (M, N, ...) -> drop the N axis for a single trace, the M axis without params."""
    if single:
        values = values[:, 0]
    if not batched:
        values = values[0]
    return values


def robustness(phi: Formula, states, params=None):
    """Robustness of ``phi`` at t = 0.

    states: (T, k) -> float, or (N, T, k) -> (N,) (or ``prepare_states`` of either).
    params: optional (M, n_params) thresholds in ``phi.params`` order, evaluated for every row
    without a Python loop over rows (in cache-sized chunks) -> (M,) for (T, k) states,
    (M, N) for (N, T, k) states.
    """
    trace, single = _evaluate(phi, states, params, first_step_only=True)
    out = _shape_out(trace[0], single, params is not None)
    return float(out) if np.ndim(out) == 0 else out


def robustness_trace(phi: Formula, states, params=None) -> np.ndarray:
    """Robustness of ``phi`` at every t.

    states (T, k) -> (T,); (N, T, k) -> (N, T); with params (M, n_params): (M, T) or (M, N, T).
    """
    trace, single = _evaluate(phi, states, params, first_step_only=False)
    return _shape_out(np.ascontiguousarray(trace.transpose(1, 2, 0)), single, params is not None)


def satisfied(phi: Formula, states, params=None):
    """``robustness > 0``: bool for (T, k) states, (N,) for (N, T, k), (M, N) with params."""
    rho = robustness(phi, states, params)
    return bool(rho > 0) if isinstance(rho, float) else rho > 0


def subformula_traces(phi: Formula, states) -> list[tuple[Formula, np.ndarray]]:
    """Every node of ``phi`` in pre-order with its robustness trace: (T,) or (N, T) each.

    A repeated subformula appears once per occurrence (same order as ``phi.preorder()``).
    """
    _WORKSPACE.reset()
    features, shape, single, readers = _features(phi, states, _WORKSPACE)
    evaluator = _Evaluator(features, shape, None, _WORKSPACE, record=True, readers=readers)
    evaluator.eval(phi)
    result = []
    for node, trace in evaluator.recorded:
        full = np.broadcast_to(trace, (evaluator.T, 1, evaluator.N))[:, 0].T   # (N, T)
        result.append((node, np.array(full[0] if single else full)))
    return result


def prefix_robustness(phi: Formula, states) -> np.ndarray:
    """``rho(s_0..s_t, phi)`` for t = 0..T-1: the verdict if the episode ended at t.

    states (T, k) -> (T,); (N, T, k) -> (N, T).  The last entry is ``robustness(phi, states)``.
    """
    array = _validated_array(states)
    T = array.shape[-2]
    out = np.stack([np.atleast_1d(robustness(phi, array[..., : t + 1, :])) for t in range(T)],
                   axis=-1)                                                    # (N, T)
    return out[0] if array.ndim == 2 else out
