"""Robustness: hand-computed cases, a brute-force oracle from the definitions, rtamt, batching,
monotonicity in the thresholds, input validation, and the raw-input path (any layout and dtype,
only the features read, scratch memory kept between calls)."""

import math
import tracemalloc
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
import rtamt
from formula_strategies import formulas, pnf_formulas, traces
from hypothesis import given, settings
from hypothesis import strategies as st

from ilcl_lite.logic import (FALSE, TRUE, Always, And, Atom, Bottom, Eventually, Next, Not, Or,
                             Release, Top, Until, parse, prepare_states, robustness,
                             robustness_trace, satisfied, subformula_traces, to_stl)
from ilcl_lite.task_specs import TASKS

INF = math.inf


# ---------------------------------------------------------------------------------------------
# brute force, written straight from docs/semantics.md (O(T^2), one trace at a time)
# ---------------------------------------------------------------------------------------------
def brute(phi, s, t=0):
    """rho(phi, s, t) for one trace s (T, k)."""
    T = len(s)
    if isinstance(phi, Top):
        return INF
    if isinstance(phi, Bottom):
        return -INF
    if isinstance(phi, Atom):
        x = s[t][phi.index]
        return phi.threshold - x if phi.op == "<" else x - phi.threshold
    if isinstance(phi, Not):
        return -brute(phi.child, s, t)
    if isinstance(phi, And):
        return min(brute(phi.left, s, t), brute(phi.right, s, t))
    if isinstance(phi, Or):
        return max(brute(phi.left, s, t), brute(phi.right, s, t))
    if isinstance(phi, Next):
        return brute(phi.child, s, t + 1) if t + 1 < T else -INF
    if isinstance(phi, Eventually):
        return max(brute(phi.child, s, u) for u in range(t, T))
    if isinstance(phi, Always):
        return min(brute(phi.child, s, u) for u in range(t, T))
    if isinstance(phi, Until):
        return max([min([brute(phi.right, s, u)] + [brute(phi.left, s, v) for v in range(t, u)])
                    for u in range(t, T)], default=-INF)
    if isinstance(phi, Release):
        return min([max([brute(phi.right, s, u)] + [brute(phi.left, s, v) for v in range(t, u)])
                    for u in range(t, T)], default=INF)
    raise TypeError(phi)


@settings(max_examples=400, deadline=None)
@given(formulas(), traces())
def test_matches_brute_force(phi, states):
    expected = np.array([[brute(phi, s, t) for t in range(states.shape[1])] for s in states])
    np.testing.assert_array_equal(robustness_trace(phi, states), expected)
    np.testing.assert_array_equal(robustness(phi, states), expected[:, 0])
    np.testing.assert_array_equal(satisfied(phi, states), expected[:, 0] > 0)


# ---------------------------------------------------------------------------------------------
# hand-computed cases, one per operator, with the last-position edge cases
# ---------------------------------------------------------------------------------------------
x = np.array([[0.0], [2.0], [-1.0], [3.0]])    # one feature, T = 4
lt1, gt1 = Atom(0, "<", 1.0), Atom(0, ">", 1.0)


@pytest.mark.parametrize("phi, expected", [
    (lt1, [1, -1, 2, -2]),
    (gt1, [-1, 1, -2, 2]),
    (Not(lt1), [-1, 1, -2, 2]),
    (TRUE, [INF] * 4),
    (FALSE, [-INF] * 4),
    (Next(lt1), [-1, 2, -2, -INF]),                  # strong next: -inf at the last position
    (Next(TRUE), [INF, INF, INF, -INF]),
    (Eventually(lt1), [2, 2, 2, -2]),                 # window [t, T-1] inclusive
    (Always(lt1), [-2, -2, -2, -2]),
    (Always(gt1), [-2, -2, -2, 2]),
    (And(lt1, Next(gt1)), [1, -2, 2, -INF]),
    (Or(lt1, Next(gt1)), [1, -1, 2, -2]),
    # f U g = max_t' min(g(t'), min_{t<=t''<t'} f(t''))
    (Until(lt1, gt1), [1, 1, 2, 2]),
    (Until(gt1, lt1), [1, 1, 2, -2]),                 # non-strict: g at t itself counts
    (Until(FALSE, gt1), [-1, 1, -2, 2]),              # false U g = g
    (Until(TRUE, lt1), [2, 2, 2, -2]),                # true U g = F g
    # f R g = min_t' max(g(t'), max_{t<=t''<t'} f(t''))
    (Release(gt1, lt1), [-1, -1, -2, -2]),
    (Release(lt1, gt1), [-1, -1, -2, 2]),
    (Release(TRUE, lt1), [1, -1, 2, -2]),             # true R g = g
    (Release(FALSE, lt1), [-2, -2, -2, -2]),          # false R g = G g
])
def test_hand_computed(phi, expected):
    np.testing.assert_array_equal(robustness_trace(phi, x), np.array(expected, dtype=float))


def test_single_position_trace():
    one = np.array([[0.5]])
    assert robustness(Next(lt1), one) == -INF
    assert robustness(Eventually(lt1), one) == robustness(Always(lt1), one) == 0.5
    assert robustness(Until(gt1, lt1), one) == 0.5
    assert robustness(Release(lt1, gt1), one) == -0.5


def test_ties_are_violations():
    at_threshold = np.array([[1.0]])
    assert robustness(lt1, at_threshold) == 0.0
    assert not satisfied(lt1, at_threshold) and not satisfied(gt1, at_threshold)
    assert not satisfied(Not(lt1), at_threshold)


def test_navigation_gt1_by_hand():
    spec = TASKS["navigation-gt1"]
    phi = spec.gt_formula()
    s = np.zeros((3, 10))
    s[:, 4] = [0.5, 0.3, 0.25]     # pR_dist: always > 0.2, min margin 0.05
    s[:, 8] = [0.4, 0.3, 0.1]      # pB_dist: > 0.25 before green is reached
    s[:, 6] = [0.5, 0.07, 0.5]     # pG_dist < 0.08 at t = 1
    # until: max over t' of min(g(t'), f before) -> t'=1: min(0.01, 0.15) = 0.01
    assert robustness(phi, s) == pytest.approx(min(0.05, 0.01))
    s[1, 8] = 0.2                  # blue is still fine at t = 1 (g holds there)
    assert robustness(phi, s) == pytest.approx(0.01)
    s[0, 8] = 0.2                  # blue too close before green -> violated
    assert robustness(phi, s) == pytest.approx(-0.05)


# ---------------------------------------------------------------------------------------------
# rtamt's discrete-time offline monitor as an independent oracle
# ---------------------------------------------------------------------------------------------
def rtamt_robustness(phi, trace: np.ndarray) -> float:
    spec = rtamt.StlDiscreteTimeOfflineSpecification()
    for i in range(trace.shape[1]):
        spec.declare_var(f"s{i}", "float")
    spec.spec = to_stl(phi)
    spec.parse()
    data = {"time": list(range(len(trace)))}
    data.update({f"s{i}": trace[:, i].tolist() for i in range(trace.shape[1])})
    return spec.evaluate(data)[0][1]


def rtamt_formulas():
    leaves = st.one_of(st.builds(Atom, st.integers(0, 2), st.sampled_from("<>"),
                                 st.sampled_from((-0.5, 0.0, 0.5))),
                       st.builds(Atom, st.integers(0, 2), st.sampled_from("<>"),
                                 st.sampled_from((-0.5, 0.5))).map(Not))

    def extend(children):
        return st.one_of(
            st.builds(lambda op, c: op(c), st.sampled_from([Eventually, Always]), children),
            st.builds(lambda op, a, b: op(a, b), st.sampled_from([And, Or, Until, Release]),
                      children, children))

    return st.recursive(leaves, extend, max_leaves=6)


@settings(max_examples=150, deadline=None)
@given(rtamt_formulas(), traces(max_n=1, max_t=7, min_t=2))
def test_matches_rtamt(phi, states):
    # (rtamt 0.4 fails on one-sample traces; those are covered by the brute-force oracle)
    trace = states[0]
    assert robustness(phi, trace) == pytest.approx(rtamt_robustness(phi, trace), abs=1e-12)


def test_to_stl_text():
    phi = parse("G s0 < 1 & (s1 > 2 R !(s2 < 0.5))")
    assert to_stl(phi) == ("((always (s0 < 1.0)) and (not ((not (s1 > 2.0)) until "
                           "(not (not (s2 < 0.5))))))")
    assert to_stl(parse("F x < 1", ["x"]), ["x"]) == "(eventually (x < 1.0))"
    with pytest.raises(ValueError, match="Next"):
        to_stl(parse("X s0 < 1"))


def test_rtamt_on_table_one_formulas():
    rng = np.random.default_rng(3)
    for spec in TASKS.values():
        phi = spec.gt_formula()
        for _ in range(5):
            trace = rng.normal(size=(12, spec.state_dim)) * 0.3
            trace[:, 8] *= 100  # peg angle in degrees, wiping force
            assert robustness(phi, trace) == pytest.approx(rtamt_robustness(phi, trace), abs=1e-9)


# ---------------------------------------------------------------------------------------------
# batched parameters and monotonicity
# ---------------------------------------------------------------------------------------------
@settings(max_examples=150, deadline=None)
@given(formulas(constants=False), traces(), st.integers(0, 2**31 - 1))
def test_batched_params_match_with_params(phi, states, seed):
    rng = np.random.default_rng(seed)
    params = rng.choice([-1.0, -0.5, 0.0, 0.25, 0.5, 1.0], size=(5, phi.n_params))
    batched = robustness(phi, states, params=params)
    looped = np.stack([robustness(phi.with_params(p), states) for p in params])
    np.testing.assert_array_equal(batched, looped)
    np.testing.assert_array_equal(robustness(phi, states[0], params=params), looped[:, 0])
    np.testing.assert_array_equal(
        robustness_trace(phi, states, params=params),
        np.stack([robustness_trace(phi.with_params(p), states) for p in params]))
    np.testing.assert_array_equal(satisfied(phi, states, params=params), looped > 0)


@settings(max_examples=200, deadline=None)
@given(pnf_formulas(), traces(), st.integers(0, 2**31 - 1), st.data())
def test_monotone_in_every_threshold(phi, states, seed, data):
    """In PNF, robustness is non-decreasing in '<' thresholds and non-increasing in '>' ones."""
    rng = np.random.default_rng(seed)
    j = data.draw(st.integers(0, phi.n_params - 1))
    base = rng.uniform(-1, 1, size=phi.n_params)
    steps = np.sort(rng.uniform(-2, 2, size=6))
    params = np.repeat(base[None], len(steps), axis=0)
    params[:, j] = base[j] + steps
    rho = robustness(phi, states, params=params)           # (6, N)
    if phi.atoms[j].op == "<":
        assert (rho[1:] >= rho[:-1]).all()
    else:
        assert (rho[1:] <= rho[:-1]).all()


def test_subformula_traces_in_preorder():
    phi = And(Always(lt1), Until(gt1, Next(lt1)))
    traces_ = subformula_traces(phi, x)
    assert [node for node, _ in traces_] == list(phi.preorder())
    for node, trace in traces_:
        np.testing.assert_array_equal(trace, robustness_trace(node, x))
    batch = subformula_traces(phi, np.stack([x, -x]))
    assert batch[0][1].shape == (2, 4)


# ---------------------------------------------------------------------------------------------
# input validation
# ---------------------------------------------------------------------------------------------
def test_shapes():
    phi = parse("F s0 < 1")
    assert isinstance(robustness(phi, x), float)
    assert robustness(phi, np.stack([x, x, x])).shape == (3,)
    assert robustness_trace(phi, x).shape == (4,)
    assert isinstance(satisfied(phi, x), bool)
    assert robustness(phi, x.astype(np.float32)) == robustness(phi, x)
    assert robustness(phi, np.array([[0], [3]])) == 1.0   # integer states are accepted


@pytest.mark.parametrize("states, error, message", [
    (np.zeros((4, 1)), ValueError, "index 2"),
    (np.zeros(4), ValueError, r"\(T, k\) or \(N, T, k\)"),
    (np.zeros((2, 2, 4, 3)), ValueError, r"\(T, k\) or \(N, T, k\)"),
    (np.zeros((0, 3)), ValueError, "at least one time step"),
    (np.full((4, 3), np.nan), ValueError, "NaN"),
    (np.array([["a", "b", "c"]]), TypeError, "numeric"),
    (np.zeros((4, 3), dtype=complex), TypeError, "numeric"),
])
def test_bad_states_raise(states, error, message):
    with pytest.raises(error, match=message):
        robustness(parse("G s2 < 1"), states)


def test_bad_params_raise():
    phi = parse("s0 < 1 U s1 > 0")
    with pytest.raises(ValueError, match=r"\(M, 2\)"):
        robustness(phi, np.zeros((3, 2)), params=np.zeros((4, 3)))
    with pytest.raises(ValueError, match=r"\(M, 2\)"):
        robustness(phi, np.zeros((3, 2)), params=np.zeros(2))
    with pytest.raises(ValueError, match="NaN"):
        robustness(phi, np.zeros((3, 2)), params=np.full((1, 2), np.nan))
    with pytest.raises(TypeError, match="Formula"):
        robustness("s0 < 1", np.zeros((3, 2)))


@settings(max_examples=100, deadline=None)
@given(formulas(), traces())
def test_prepared_states_give_the_same_results(phi, states):
    prepared = prepare_states(states)
    np.testing.assert_array_equal(robustness(phi, prepared), robustness(phi, states))
    np.testing.assert_array_equal(robustness_trace(phi, prepared), robustness_trace(phi, states))
    single = prepare_states(states[0])
    assert single.single and robustness(phi, single) == robustness(phi, states[0])
    assert prepare_states(prepared) is prepared


def test_prepared_states_validate_once():
    bad = np.zeros((2, 3, 4))
    bad[1, 2, 3] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        prepare_states(bad)
    # a raw array is checked on the features the formula reads
    assert robustness(parse("G s0 < 1"), bad).shape == (2,)
    with pytest.raises(ValueError, match="feature 3"):
        robustness(parse("G s3 < 1"), bad)
    with pytest.raises(ValueError, match="index 5"):
        robustness(parse("F s5 > 0"), prepare_states(np.zeros((3, 4))))


# ---------------------------------------------------------------------------------------------
# the raw-input path: layouts, dtypes, scratch memory
# ---------------------------------------------------------------------------------------------
def gt_states(spec, rng, n: int, t: int) -> np.ndarray:
    """Random (n, t, k) states of a task, with many values exactly at the GT thresholds."""
    states = rng.uniform(0.0, 1.0, size=(n, t, spec.state_dim))
    states[..., 8] *= 60.0 if spec.name == "peg" else 3.0   # peg angle (deg), wiping force
    for atom in spec.gt_formula().atoms:
        states[rng.random((n, t)) < 0.1, atom.index] = atom.threshold
    return states


@pytest.mark.parametrize("task", sorted(TASKS))
def test_raw_and_prepared_states_agree_on_every_gt_formula(task):
    spec = TASKS[task]
    phi = spec.gt_formula()
    rng = np.random.default_rng(5)
    states = gt_states(spec, rng, 40, 17)
    prepared = prepare_states(states)
    rho = robustness(phi, states)
    np.testing.assert_array_equal(robustness(phi, prepared), rho)
    np.testing.assert_array_equal(rho, [brute(phi, s) for s in states])
    trace = robustness_trace(phi, states)
    np.testing.assert_array_equal(robustness_trace(phi, prepared), trace)
    np.testing.assert_array_equal(trace[:, 0], rho)
    params = phi.params + rng.normal(scale=0.05, size=(7, phi.n_params))
    batched = robustness(phi, states, params=params)
    np.testing.assert_array_equal(robustness(phi, prepared, params=params), batched)
    np.testing.assert_array_equal(batched[2], robustness(phi.with_params(params[2]), states))
    np.testing.assert_array_equal(robustness(phi, states[3]), rho[3])
    np.testing.assert_array_equal(robustness(phi, prepare_states(states[3])), rho[3])


@settings(max_examples=100, deadline=None)
@given(formulas(), traces())
def test_any_layout_and_dtype_of_states_gives_the_same_results(phi, states):
    """The raw path copies each feature it reads as float64 from any strided, Fortran-ordered,
    byte-swapped, float32 or integer array (the grid values are exact in all of them)."""
    rho, trace = robustness(phi, states), robustness_trace(phi, states)
    for variant in (np.asfortranarray(states), np.repeat(states, 3, axis=2)[..., 1::3],
                    np.stack([states, -states], axis=1)[:, 0], states.astype(">f8"),
                    states.astype(np.float32)):
        np.testing.assert_array_equal(robustness(phi, variant), rho)
        np.testing.assert_array_equal(robustness_trace(phi, variant), trace)
        np.testing.assert_array_equal(robustness(phi, variant[0]), rho[0])
        np.testing.assert_array_equal(robustness(phi, prepare_states(variant)), rho)
    quarters = states * 4                                     # integers on the grid
    for dtype in (np.int8, np.int64, np.uint64 if (quarters >= 0).all() else np.int32):
        np.testing.assert_array_equal(robustness(phi, quarters.astype(dtype)),
                                      robustness(phi, quarters))


def traced_peak(call) -> int:
    """Peak bytes traced by tracemalloc (numpy reports its data buffers) during ``call()``."""
    tracemalloc.start()
    try:
        call()
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def test_repeated_calls_reuse_their_scratch_memory():
    """Intermediate arrays come from memory kept between calls (touching fresh pages costs a
    page fault each): a second call allocates its result, not one (T, N) array per node (nor
    one (T, M, N) array with M parameter vectors; numpy's own small loop buffers aside)."""
    phi = parse("F (s0 < 0.5 & F (s1 < 0.5 & (s2 > 0.5 U s0 > 0.2))) & G s1 > -1 & X s4 < 0")
    states = np.random.default_rng(0).uniform(size=(400, 40, 6))
    one_array = 400 * 40 * 8                                  # bytes of one (T, N) array
    params = phi.params + np.linspace(-0.1, 0.1, 8)[:, None]  # M = 8
    for batch in (states, prepare_states(states)):
        for call, limit in ((lambda: robustness(phi, batch), one_array // 2),
                            (lambda: satisfied(phi, batch), one_array // 2),
                            (lambda: robustness(phi, batch, params=params), 8 * one_array // 4)):
            call()
            assert traced_peak(call) < limit


def test_raw_states_are_converted_only_where_the_formula_reads():
    """Integer states with many features: the call converts the one feature it reads to
    float64, never the whole array (nor checks the others for NaN)."""
    states = np.random.default_rng(1).integers(-3, 4, size=(50, 20, 400)).astype(np.int32)
    phi = parse("G s7 < 2 | F s7 > 2")
    expected = robustness(phi, states.astype(float))
    robustness(phi, states)
    assert traced_peak(lambda: robustness(phi, states)) < states.size * 8 // 20
    np.testing.assert_array_equal(robustness(phi, states), expected)


def test_results_are_not_overwritten_by_later_calls():
    phi = parse("(s0 > 0 U G s1 < 0.5) & X s0 < 1")
    rng = np.random.default_rng(2)
    for shape in ((3, 5, 2), (1, 5, 2), (3, 1, 2), (5, 2)):
        a, b = rng.normal(size=shape), rng.normal(size=shape)
        params = rng.normal(size=(4, phi.n_params))
        calls = (lambda s: robustness(phi, s), lambda s: robustness_trace(phi, s),
                 lambda s: robustness(phi, s, params=params),
                 lambda s: robustness_trace(phi, s, params=params),
                 lambda s: [trace for _, trace in subformula_traces(phi, s)])
        for call in calls:
            first = call(a)
            kept = np.array(first, copy=True)
            call(b)
            call(prepare_states(b))
            np.testing.assert_array_equal(first, kept)


def test_threads_evaluate_independently():
    spec = TASKS["wiping"]
    phi = spec.gt_formula()
    rng = np.random.default_rng(4)
    batches = [gt_states(spec, rng, 30 + i, 25) for i in range(4)]
    expected = [robustness(phi, batch) for batch in batches]
    with ThreadPoolExecutor(4) as pool:
        results = list(pool.map(lambda batch: robustness(phi, batch), batches * 10))
    for result, wanted in zip(results, expected * 10):
        np.testing.assert_array_equal(result, wanted)
