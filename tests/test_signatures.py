"""Exact search by truth tables (ilcl_lite.mining.signatures) and readable thresholds."""

import numpy as np
import pytest

from ilcl_lite.logic import parse, robustness, robustness_trace
from ilcl_lite.mining import MiningData, temporally_consistent
from ilcl_lite.mining.enumeration import exact_search, fit_shapes
from ilcl_lite.mining.signatures import SignatureSearch, discrete_levels, signature_search
from ilcl_lite.mining.thresholds import readable_thresholds
from test_enumeration import boolean_sample

PATTERNS = ["F (s0 > 0.5 & F s1 > 0.5)", "s1 < 0.5 U s0 > 0.5", "G (s0 < 0.5 | X s1 > 0.5)",
            "s0 > 0.5 U X s1 > 0.5"]


def search(text: str, seed: int = 0, budget: int = 10**6, max_size: int = 6):
    experts, learners = boolean_sample(text, 2, seed=seed)
    data = MiningData(experts, learners)
    found = SignatureSearch(data, discrete_levels(data, [0, 1], 4))
    return data, found, found.run(max_size, budget)


@pytest.mark.parametrize("text", PATTERNS)
def test_truth_tables_agree_with_robustness_at_every_position(text):
    """Every kept tree's table (X strong at the end, U and R over the rest of the trace) is
    robustness > 0 of the formula at every position of every trace."""
    data, found, _ = search(text, max_size=4)
    experts, learners = boolean_sample(text, 2, seed=0)
    for level in found.any[1:] + found.temporal[2:]:
        for row in range(0, len(level), max(1, len(level) // 40)):
            phi = found.formula(int(level.ids[row]))
            for states, table in ((experts, level.experts[row]), (learners, level.learners[row])):
                truth = robustness_trace(phi, states) > 0                        # (N, T)
                bits = np.unpackbits(table.view(np.uint8), axis=-1, bitorder="little")
                np.testing.assert_array_equal(bits[:, :len(states)].T, truth, str(phi))


@pytest.mark.parametrize("text", PATTERNS[1::2])            # fitting every shape of 5 takes long
def test_smallest_separator_size_matches_fitting_every_shape(text):
    """Two independent searches agree on the smallest separating size: truth tables with
    deduplication by meaning, and the monotone fit of every shape (enumeration.py)."""
    data, found, complete = search(text)
    best = found.best(50)
    assert best[0][1] == 1.0
    size = best[0][0].size
    assert complete == size - 1                       # stopped at the first perfect tree
    shapes, _ = exact_search(fit_shapes(data), [0, 1], size)
    perfect = [r.formula.size for _, r in shapes if r.fitness == 1.0]
    assert min(perfect) == size
    phi = best[0][0]
    assert temporally_consistent(phi)
    assert data.evaluate(phi, phi.params[None])[0][0] == 1.0


def test_candidates_are_temporally_consistent_and_scored_by_robustness():
    data, found, _ = search("G (s0 < 0.5 | X s1 > 0.5)", max_size=5)
    for phi, score in found.best(300):
        assert temporally_consistent(phi), str(phi)
        assert data.evaluate(phi, phi.params[None])[0][0] == pytest.approx(score), str(phi)


def test_budget_bounds_the_work_and_results_are_deterministic():
    text = "G (s0 < 0.5 | X s1 > 0.5)"
    _, small, complete = search(text, budget=2000)
    assert small.trees <= 2000 and complete < 5
    _, again, complete_again = search(text, budget=2000)
    assert complete_again == complete and again.trees == small.trees
    assert [str(phi) for phi, _ in again.best(20)] == [str(phi) for phi, _ in small.best(20)]


def test_signature_search_declines_continuous_features():
    rng = np.random.default_rng(0)
    data = MiningData(rng.random((6, 5, 2)), rng.random((6, 5, 2)))
    assert signature_search(data, [0, 1], 4, 1000) is None
    assert discrete_levels(data, [0], 60) is not None and discrete_levels(data, [0], 59) is None


def test_readable_thresholds_move_to_the_middle_of_the_gap():
    experts = np.array([[[0.0, 0.8], [0.0, 0.9]], [[0.0, 0.7], [0.0, 0.95]]])     # (2, 2, 2)
    learners = np.array([[[0.0, 0.1], [0.0, 0.3]], [[0.0, 0.2], [0.0, 0.25]]])
    data = MiningData(experts, learners)
    tight = parse("F s1 > 0.8999")                   # accepts the experts by a hair
    readable = readable_thresholds(tight, data)
    # midway between the learners' largest s1 (0.3) and the experts' smallest maximum (0.9)
    assert readable.params[0] == pytest.approx(0.6)
    for phi in (tight, readable):
        assert (robustness(phi, experts) > 0).all() and (robustness(phi, learners) <= 0).all()
    boolean = MiningData(*boolean_sample("F s0 > 0.5", 1, seed=0))
    assert readable_thresholds(parse("F s0 > 0.999999"), boolean).params[0] == 0.5
