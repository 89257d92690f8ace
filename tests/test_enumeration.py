"""Exact search of small trees (ilcl_lite.mining.enumeration), MiningConfig.exact_size."""

import numpy as np
import pytest

from ilcl_lite.logic import parse, robustness
from ilcl_lite.mining import MiningConfig, MiningData, mine, shape_key, temporally_consistent
from ilcl_lite.mining.enumeration import enumerate_shapes, exact_search, fit_shapes


def boolean_sample(text: str, k: int, seed: int, n: int = 30, length: int = 7):
    """n positive and n negative random 0/1 traces (n, length, k) of the formula ``text``."""
    phi, rng = parse(text), np.random.default_rng(seed)
    positives, negatives = [], []
    while len(positives) < n or len(negatives) < n:
        traces = rng.integers(0, 2, size=(256, length, k)).astype(float)
        rho = robustness(phi, traces)
        positives += list(traces[rho > 0])
        negatives += list(traces[rho <= 0])
    return np.array(positives[:n]), np.array(negatives[:n])


def test_each_shape_comes_once_at_its_size():
    levels = list(enumerate_shapes([0, 1], 4))
    keys = [shape_key(phi) for level in levels for phi in level]
    assert len(keys) == len(set(keys)) == sum(map(len, levels))
    for size, level in enumerate(levels, start=1):
        assert level and all(phi.size == size and not phi.params.any() for phi in level)


def test_counts_on_one_dimension_match_a_hand_count():
    # 1: s0 < c, s0 > c.  2: X F G of each (6).  3: X F G over the 6 minus F F a, G G a
    # (3 * 6 - 4 = 14), a & b and a | b over the one pair {<, >} (a & a is a: 2), U and R over
    # the 4 ordered pairs (8): 24
    assert [len(level) for level in enumerate_shapes([0], 3)] == [2, 6, 24]
    assert len(list(enumerate_shapes([0, 3], 1))[0]) == 4          # dims are state indices


def test_enumerate_shapes_rejects_bad_bounds():
    with pytest.raises(ValueError, match="max_size"):
        next(enumerate_shapes([0], 0))
    with pytest.raises(ValueError, match="dims"):
        next(enumerate_shapes([], 2))


def test_exact_search_finds_a_planted_until_and_stops_at_its_size():
    planted = parse("s0 > 0.5 U s1 > 0.5")
    experts, learners = boolean_sample(str(planted), 2, seed=0)
    found, complete = exact_search(fit_shapes(MiningData(experts, learners)), [0, 1], 4)
    shape, best = found[0]
    assert best.fitness == 1.0 and shape_key(best.formula) == shape_key(planted)
    assert 0.5 < best.formula.params[1] <= 1.0                 # s1 > c separates 0 from 1
    assert max(s.size for s, _ in found) == 3 == complete     # size 4 was never fitted
    fitness = [r.fitness for _, r in found]
    assert fitness == sorted(fitness, reverse=True)
    assert all(temporally_consistent(s) and s.n_params for s, _ in found)


def test_exact_search_without_stopping_goes_to_the_bound():
    experts, learners = boolean_sample("s0 > 0.5 U s1 > 0.5", 2, seed=0)
    found, complete = exact_search(fit_shapes(MiningData(experts, learners)), [0], 3,
                                     stop_at_perfect=False)
    assert max(s.size for s, _ in found) == 3 == complete
    assert all(s.max_index == 0 for s, _ in found)


def test_exact_size_is_validated():
    with pytest.raises(ValueError, match="exact_size"):
        MiningConfig(exact_size=-1)
    with pytest.raises(ValueError, match="exact_size"):
        MiningConfig(exact_size=16)                     # larger than max_size
    assert MiningConfig.paper().exact_size == 0


def test_mine_with_exact_size_separates_what_the_default_misses():
    """``p U X q`` (4 nodes) on seed 0: the paper's GA ends below fitness 1 with a 9-node tree;
    the exact search by fitted shapes finds the 4-node separator before any generation."""
    text = "s0 > 0.5 U X s1 > 0.5"
    experts, learners = boolean_sample(text, 2, seed=0)
    missed = mine(experts, learners, config=MiningConfig.paper(progress=False), seed=0)
    found = mine(experts, learners, seed=0,
                 config=MiningConfig.paper(progress=False, exact_size=4, exact_method="shapes",
                                           exact_shapes=500))
    assert missed.fitness < 1.0
    assert found.fitness == 1.0 and found.formula.size == 4 and len(found.history) == 1
    assert shape_key(found.formula) == shape_key(parse(text))
    exact, _ = exact_search(fit_shapes(MiningData(experts, learners)), [0, 1], 4)
    assert found.history[0].evaluations >= sum(r.evaluations for _, r in exact)   # counted
