"""benchmarks/diagnostics/ilcl_diagnosis.py on the quick ILCL run: its per-round table
recomputes the game."""

from pathlib import Path

import numpy as np
import pytest

from ilcl_lite.cli import default_out
from ilcl_lite.data import load_demos
from ilcl_lite.logic import robustness
from ilcl_lite.task_specs import get_task

pytestmark = pytest.mark.diagnostics  # benchmarks/diagnostics/: make test-diagnostics

REPO = Path(__file__).resolve().parents[1]
TASK = "navigation-gt1"
RUN = REPO / default_out(TASK, 0, "quick")            # the quick_ilcl fixture's run


@pytest.fixture(scope="module")
def bench(load_benchmark):
    return load_benchmark("diagnostics/ilcl_diagnosis")


def test_game_rounds_recompute_the_runs_fitness_and_violations(bench, quick_ilcl):
    result = quick_ilcl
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
        assert f_mined == pytest.approx(r.fitness)         # the GA's own Eq. (6) on Xi_{1:k}
        assert f_gt == pytest.approx(np.mean(robustness(gt, xi) <= 0))   # GT accepts the demos


def test_without_the_run_it_names_the_run_to_make_and_exits_2(bench, tmp_path, monkeypatch,
                                                              capsys):
    monkeypatch.chdir(tmp_path)                                   # no runs/ here
    monkeypatch.setattr("sys.argv", ["ilcl_diagnosis.py", "--seeds", "7", "--budget", "quick"])
    with pytest.raises(SystemExit) as exit_:
        bench.main()
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "runs/quick/navigation-gt1/7/result.json" in err
    assert "python benchmarks/ilcl_navigation.py --budget quick --seeds 7" in err
