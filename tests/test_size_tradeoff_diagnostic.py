"""benchmarks/diagnostics/size_tradeoff.py: the break-even population mean of Eq. (9)."""

import numpy as np
import pytest

from ilcl_lite.mining.fitness import regularized_fitness

pytestmark = pytest.mark.diagnostics  # benchmarks/diagnostics/: make test-diagnostics


@pytest.fixture(scope="module")
def bench(load_benchmark):
    return load_benchmark("diagnostics/size_tradeoff")


@pytest.mark.parametrize("f_big, size_big, f_small, size_small", [
    (0.994, 8, 0.972, 4),          # GT2's GT against a two-visit formula
    (0.990, 6, 0.970, 3),
])
def test_the_bigger_tree_ranks_first_exactly_below_the_break_even_mean(
        bench, f_big, size_big, f_small, size_small):
    zeta = 0.01
    fbar = bench.break_even(f_big, size_big, f_small, size_small, zeta)
    for mean, big_first in ((0.99 * fbar, True), (1.01 * fbar, False)):
        a, b = regularized_fitness(np.array([f_big, f_small]), np.array([size_big, size_small]),
                                   zeta, mean=mean)
        assert (a > b) == big_first


def test_no_break_even_without_a_fitness_gain(bench):
    assert bench.break_even(0.95, 8, 0.97, 4, 0.01) is None
    assert bench.break_even(0.99, 4, 0.97, 4, 0.01) is None        # not bigger
