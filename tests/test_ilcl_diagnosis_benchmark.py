"""benchmarks/ilcl_diagnosis.py on the quick ILCL run: its per-round table recomputes the game."""

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from ilcl_lite.cli import default_out
from ilcl_lite.data import load_demos
from ilcl_lite.ilcl import learn
from ilcl_lite.logic import robustness
from ilcl_lite.task_specs import get_task

REPO = Path(__file__).resolve().parents[1]
TASK = "navigation-gt1"
RUN = REPO / default_out(TASK, 0, "quick")            # shared with tests/test_ilcl.py


@pytest.fixture(scope="module")
def bench():
    path = REPO / "benchmarks" / "ilcl_diagnosis.py"
    spec = importlib.util.spec_from_file_location("ilcl_diagnosis", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def result():
    return learn(TASK, budget="quick", seed=0, out_dir=RUN, resume=True, progress=False)


def test_game_rounds_recompute_the_runs_fitness_and_violations(bench, result):
    spec = get_task(TASK)
    gt, names = spec.gt_formula(), spec.feature_names
    parts = bench.conjuncts(gt)
    assert len(parts) == 2                                 # G pR_dist > 0.2, the until
    demos = load_demos(TASK).states
    rows, learner = bench.game_rounds(RUN, gt, parts, demos, names)
    assert [r["k"] for r in rows] == [r.k for r in result.rounds]
    assert rows[0]["fitness"] is None
    for k, (row, r) in enumerate(zip(rows, result.rounds)):
        assert row["formula"] == r.formula
        gt_share, *part_shares = row["shares"]
        # a trajectory violates GT iff it violates one of its conjuncts
        assert max(part_shares) <= gt_share <= sum(part_shares) + 1e-9
        if k == 0:
            continue
        xi = np.concatenate(learner[:k])
        f_gt, f_mined = row["fitness"]
        assert f_mined == pytest.approx(r.fitness)         # the GA's own Eq. (5) on Xi_{1:k}
        assert f_gt == pytest.approx(np.mean(robustness(gt, xi) <= 0))   # GT accepts the demos
