"""benchmarks/diagnostics/remine.py: demonstrations at a commit and the run's learner sets."""

import numpy as np
import pytest

from ilcl_lite.data import load_demos

pytestmark = pytest.mark.diagnostics  # benchmarks/diagnostics/: make test-diagnostics


@pytest.fixture(scope="module")
def bench(load_benchmark):
    return load_benchmark("diagnostics/remine")


def test_demonstrations_at_a_commit_are_the_committed_ones(bench):
    then = bench.demos_at("049fab2", "wiping")            # before the expert varied its force
    today = np.asarray(load_demos("wiping").states)
    assert then.shape == today.shape == (100, 51, 9)
    assert np.ptp(then[:, -1, 8]) < 1e-3 < 0.1 < np.ptp(today[:, -1, 8])
    with pytest.raises(ValueError, match=r"--against: git has no data/wiping/demos.npz at 'nope'"):
        bench.demos_at("nope", "wiping")


def test_learner_sets_grow_by_a_round_and_skip_empty_samples(bench, tmp_path):
    sizes = (4, 0, 3)
    for j, n in enumerate(sizes):
        (tmp_path / f"round_{j}").mkdir()
        np.savez(tmp_path / f"round_{j}" / "samples.npz", states=np.full((n, 5, 2), float(j)))
    sets = bench.learner_sets(tmp_path, 3)
    assert [len(s) for s in sets] == [4, 4, 7]
    assert set(np.unique(sets[2])) == {0.0, 2.0}
