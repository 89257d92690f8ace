"""benchmarks/diagnostics/size_penalty.py: its Eq. (9) scores and its zeta bounds agree with
the ranking."""

import numpy as np
import pytest

from ilcl_lite.data import load_demos, load_unconstrained
from ilcl_lite.mining.fitness import regularized_fitness
from ilcl_lite.task_specs import get_task

pytestmark = pytest.mark.diagnostics  # benchmarks/diagnostics/: make test-diagnostics


@pytest.fixture(scope="module")
def bench(load_benchmark):
    return load_benchmark("diagnostics/size_penalty")  # it imports ilcl_diagnosis


def eq7_prefers(f, size, f_mined, size_mined, zeta, mean):
    a, b = regularized_fitness(np.array([f, f_mined]), np.array([size, size_mined]), zeta,
                               mean=mean)
    return a > b


@pytest.mark.parametrize("f, size, f_mined, size_mined", [
    (0.889, 8, 0.862, 5),          # a conjunct added: higher fitness, larger tree
    (0.795, 3, 0.862, 6),          # a smaller tree of lower fitness
])
def test_zeta_bound_is_where_the_ranking_flips(bench, f, size, f_mined, size_mined):
    mean = 0.57
    relation, bound = bench.outranks(f, size, f_mined, size_mined, mean)
    assert relation in ("below", "above") and bound > 0
    below, above = bound * (1 - 1e-6), bound * (1 + 1e-6)
    assert eq7_prefers(f, size, f_mined, size_mined, below, mean) == (relation == "below")
    assert eq7_prefers(f, size, f_mined, size_mined, above, mean) == (relation == "above")
    assert bench.describe(relation, bound).startswith("zeta " + "<>"[relation == "above"])


def test_zeta_bound_edge_cases(bench):
    assert bench.outranks(0.9, 6, 0.8, 6, 0.5)[0] == "always"        # same size, fitter
    assert bench.outranks(0.8, 6, 0.9, 6, 0.5)[0] == "never"
    assert bench.outranks(0.8, 8, 0.9, 5, 0.5)[0] == "never"         # larger and less fit
    assert bench.outranks(0.9, 3, 0.8, 5, 0.5)[0] == "always"        # smaller and fitter


def test_scores_are_eq5_and_eq7_of_gt(bench):
    gt = get_task("navigation-gt1").gt_formula()
    demos = load_demos("navigation-gt1").states
    greedy = load_unconstrained("navigation-gt1").states              # every one violates GT
    xi = np.concatenate([demos, greedy])
    f5, f7 = bench.scores([gt], demos, xi, zeta=0.01, mean_fitness=0.4)
    assert f5[0] == pytest.approx(len(greedy) / len(xi))
    assert f7[0] == pytest.approx(f5[0] - 0.01 * 0.4 * (gt.size - 2) ** 2)


def test_without_the_run_it_names_the_run_to_make_and_exits_2(bench, tmp_path, monkeypatch,
                                                              capsys):
    monkeypatch.chdir(tmp_path)                                   # no runs/ here
    monkeypatch.setattr("sys.argv", ["size_penalty.py", "--seeds", "0", "5"])
    with pytest.raises(SystemExit) as exit_:
        bench.main()
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "runs/navigation-gt1/0/run.json" in err
    assert "python benchmarks/ilcl_navigation.py --budget paper --seeds 0" in err
