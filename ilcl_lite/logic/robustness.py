"""Quantitative semantics of pTLTL: the robustness function, vectorised (paper III-B).

Semantics pinned in docs/semantics.md, on a finite trace ``s_0 .. s_{T-1}`` (every position inclusive):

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
cost is O(|phi| * M * N * T).  Only the features the formula reads are copied, once each, into
time-major (T, N) arrays.  ``F``/``G`` are backward running max/min and ``U``/``R`` use the
backward recursions

    rho(f U g, t) = max(rho(g, t), min(rho(f, t), rho(f U g, t+1))),   rho(f U g, T) = -inf
    rho(f R g, t) = min(rho(g, t), max(rho(f, t), rho(f R g, t+1))),   rho(f R g, T) = +inf

which loop over T only (each step a contiguous row, written in place), never O(T^2).
"""

from __future__ import annotations

import numpy as np

from .syntax import (Always, And, Atom, Bottom, Eventually, Formula, Next, Not, Or, Release, Top,
                     Until)

__all__ = ["robustness", "robustness_trace", "satisfied", "subformula_traces", "prepare_states",
           "PreparedStates"]


def _validated_array(states) -> np.ndarray:
    """``states`` as float64 (T, k) or (N, T, k), T >= 1 (a view when possible)."""
    array = np.asarray(states)
    if array.dtype == object or not (np.issubdtype(array.dtype, np.floating)
                                     or np.issubdtype(array.dtype, np.integer)):
        raise TypeError(f"states must be a real numeric array, got dtype {array.dtype}")
    if array.ndim not in (2, 3):
        raise ValueError(f"states must have shape (T, k) or (N, T, k), got shape {array.shape}")
    if array.shape[-2] < 1:
        raise ValueError(f"states must hold at least one time step, got shape {array.shape}")
    return array.astype(np.float64, copy=False)


def _check_finite(values: np.ndarray, what: str) -> None:
    # one fast reduction; the elementwise test only when the sum is not finite
    if not np.isfinite(np.add.reduce(values, axis=None)) and not np.isfinite(values).all():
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
        _check_finite(array, "the batch")
        self.shape = array.shape
        batch = array[None] if array.ndim == 2 else array
        self.data = np.ascontiguousarray(batch.transpose(2, 1, 0))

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


def _features(phi: Formula, states) -> tuple[dict[int, np.ndarray], tuple[int, int], bool]:
    """Time-major contiguous (T, N) arrays of the features ``phi`` reads, (T, N), single.

    For raw arrays only the features the formula reads are copied and checked for NaN/inf
    (the others cannot change its robustness)."""
    if not isinstance(phi, Formula):
        raise TypeError(f"expected a Formula, got {type(phi).__name__}")
    prepared = isinstance(states, PreparedStates)
    array = states.data if prepared else _validated_array(states)
    shape = states.shape if prepared else array.shape
    if shape[-1] <= phi.max_index:
        raise ValueError(f"formula reads state index {phi.max_index} but states have only "
                         f"k={shape[-1]} features (shape {shape})")
    single = len(shape) == 2
    if not prepared and single:
        array = array[None]
    features = {}
    for index in sorted({atom.index for atom in phi.atoms}):
        if prepared:
            features[index] = array[index]
        else:
            features[index] = np.ascontiguousarray(array[:, :, index].T)
            _check_finite(features[index], f"feature {index}")
    return features, (shape[-2], 1 if single else shape[0]), single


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

    Every array a node returns is a fresh scratch buffer owned by this evaluation (atoms and
    constants allocate; every other node computes in place into a child's buffer), so a call
    allocates about one array per atom: fresh memory is expensive to touch (page faults) at
    the sizes mining uses. When recording sub-formula traces, a copy is kept of each result
    before a parent overwrites it.
    """

    def __init__(self, features: dict[int, np.ndarray], shape: tuple[int, int],
                 thresholds: np.ndarray | None, record: bool):
        self.features = features
        self.T, self.N = shape
        # thresholds: (M, n_params) or None (use the formula's own, M = 1)
        self.thresholds = thresholds
        self.M = 1 if thresholds is None else thresholds.shape[0]
        self.next_param = 0
        self.recorded: list[tuple[Formula, np.ndarray]] | None = [] if record else None

    def constant(self, value: float) -> np.ndarray:
        return np.full((self.T, 1, self.N), value)

    def eval(self, node: Formula) -> np.ndarray:
        """Robustness of ``node`` at every t: (T, M or 1, N), a scratch buffer."""
        if self.recorded is not None:
            slot = len(self.recorded)
            self.recorded.append((node, None))
        out = self._eval(node)
        if self.recorded is not None:
            self.recorded[slot] = (node, out.copy())
        return out

    @staticmethod
    def _into_either(a: np.ndarray, b: np.ndarray) -> np.ndarray | None:
        """The operand whose buffer can hold the broadcast result (None: allocate)."""
        shape = np.broadcast_shapes(a.shape, b.shape)
        return a if a.shape == shape else b if b.shape == shape else None

    def _eval(self, node: Formula) -> np.ndarray:
        if isinstance(node, Atom):
            column = self.next_param
            self.next_param += 1
            feature = self.features[node.index][:, None, :]              # (T, 1, N)
            if self.thresholds is None:
                c = node.threshold
            else:
                c = self.thresholds[None, :, column, None]               # (1, M, 1)
            return c - feature if node.op == "<" else feature - c
        if isinstance(node, Not):
            child = self.eval(node.child)
            return np.negative(child, out=child)
        if isinstance(node, Top):
            return self.constant(np.inf)
        if isinstance(node, Bottom):
            return self.constant(-np.inf)
        if isinstance(node, (And, Or)):
            a, b = self.eval(node.left), self.eval(node.right)
            combine = np.minimum if isinstance(node, And) else np.maximum
            return combine(a, b, out=self._into_either(a, b))
        if isinstance(node, Next):
            child = self.eval(node.child)
            child[:-1] = child[1:]
            child[-1] = -np.inf
            return child
        if isinstance(node, (Eventually, Always)):
            # backward running max/min, row by row in place (faster than ufunc.accumulate)
            child = self.eval(node.child)
            combine = np.maximum if isinstance(node, Eventually) else np.minimum
            rows = list(child)
            for t in range(self.T - 2, -1, -1):
                combine(rows[t], rows[t + 1], out=rows[t])
            return child
        if isinstance(node, (Until, Release)):
            # out[t] = outer(g[t], inner(f[t], out[t + 1])), out[T-1] = g[T-1]: in g's buffer
            f, g = self.eval(node.left), self.eval(node.right)
            inner, outer = (np.minimum, np.maximum) if isinstance(node, Until) else \
                (np.maximum, np.minimum)
            shape = np.broadcast_shapes(f.shape, g.shape)
            out = g if g.shape == shape else np.broadcast_to(g, shape).copy()
            rows, f_rows = list(out), list(f)
            step = np.empty(shape[1:])
            for t in range(self.T - 2, -1, -1):
                inner(f_rows[t], rows[t + 1], out=step)
                outer(rows[t], step, out=rows[t])
            return out
        raise TypeError(f"unknown formula node {type(node).__name__}")


#: batched parameters are evaluated in chunks of about this many (M * N * T) elements per
#: node array, so the working set stays in cache instead of streaming (T, M, N) through memory
CHUNK_ELEMENTS = 1 << 17


def _evaluate(phi: Formula, states, params, first_step_only: bool):
    """Robustness of ``phi``, time-major: (T or 1, M, N), M = 1 without params; and ``single``.

    With params, rows of thresholds are evaluated in chunks of CHUNK_ELEMENTS."""
    features, (T, N), single = _features(phi, states)
    thresholds = None if params is None else _check_params(phi, params)
    rows = 1 if thresholds is None else thresholds.shape[0]
    chunk = max(1, CHUNK_ELEMENTS // (T * N))
    pieces = []
    for start in range(0, rows, chunk):
        block = None if thresholds is None else thresholds[start:start + chunk]
        evaluator = _Evaluator(features, (T, N), block, record=False)
        trace = evaluator.eval(phi)
        trace = trace[:1] if first_step_only else trace
        if trace.shape[1] != evaluator.M:               # a subtree without atoms
            trace = np.broadcast_to(trace, (trace.shape[0], evaluator.M, N))
        pieces.append(trace)
    return (pieces[0] if len(pieces) == 1 else np.concatenate(pieces, axis=1)), single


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
    out = _shape_out(np.array(trace[0]), single, params is not None)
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
    features, shape, single = _features(phi, states)
    evaluator = _Evaluator(features, shape, None, record=True)
    evaluator.eval(phi)
    result = []
    for node, trace in evaluator.recorded:
        full = np.broadcast_to(trace, (evaluator.T, 1, evaluator.N))[:, 0].T   # (N, T)
        result.append((node, np.array(full[0] if single else full)))
    return result
