"""GA-TL-Mining: fitness, threshold fitting, genetic operators, and mining planted formulas."""

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ilcl_lite.data import load_demos, load_unconstrained
from ilcl_lite.logic import (Always, And, Atom, Eventually, Next, Until, parse, robustness,
                             simplify)
from ilcl_lite.mining import (MiningConfig, MiningData, basis_trees, crossover,
                              fit_dual_annealing, fit_monotone, fitness, mine, mutation_a,
                              mutation_r, random_tree, regularized_fitness, shape_key,
                              temporally_consistent)
from ilcl_lite.mining.operators import node_paths
from ilcl_lite.mining.thresholds import prune_constant_atoms
from ilcl_lite.task_specs import get_task
from test_enumeration import boolean_sample

SMALL = MiningConfig.paper(n_random=50, max_generations=5, progress=False)   # the paper's GA


def walks(rng, n, T=15, k=3):
    """Random walks on the grid {0, 0.1, ..., 1}: thresholds planted between grid values
    have a gap around them, so a separating formula generalises exactly."""
    steps = rng.integers(-1, 2, size=(n, T, k))
    start = rng.integers(0, 11, size=(n, 1, k))
    return np.clip(start + np.cumsum(steps, axis=1), 0, 10) / 10.0


@pytest.fixture(scope="module")
def grid_traces():
    return walks(np.random.default_rng(0), 8000)


# ------------------------------------------------------------------------------------------
# fitness (Eqs. 6 and 9)
# ------------------------------------------------------------------------------------------
def test_fitness_eq5():
    experts = np.array([[0.1, 0.2], [0.1, 0.0]])            # second row rejects an expert (rho = 0)
    learners = np.array([[-1.0, 0.0, 0.5, 2.0], [-1.0, -1.0, -1.0, -1.0]])
    np.testing.assert_array_equal(fitness(experts, learners), [0.5, 0.0])
    with pytest.raises(ValueError, match="learner"):
        fitness(experts, np.zeros((2, 0)))


def test_regularized_fitness_eq7():
    f = np.array([1.0, 0.5, 0.0])
    sizes = np.array([2, 4, 6])
    zeta = 0.1
    expected = f - zeta * f.mean() * (sizes - 2.0) ** 2
    np.testing.assert_allclose(regularized_fitness(f, sizes, zeta), expected)
    assert regularized_fitness(f, sizes, zeta)[0] == 1.0       # a two-node tree is not penalised
    np.testing.assert_allclose(regularized_fitness(f[1:], sizes[1:], zeta, mean=f.mean()),
                               expected[1:])                  # some trees, the population's mean
    with pytest.raises(ValueError):
        regularized_fitness(f, sizes[:2], zeta)


# ------------------------------------------------------------------------------------------
# threshold fitting
# ------------------------------------------------------------------------------------------
def tightest_by_brute_force(phi, data, experts, learners):
    """Best single threshold among every data value (shifted to the feasible side)."""
    values = np.unique(np.concatenate([experts, learners])[:, :, phi.atoms[0].index])
    candidates = np.concatenate([values - 1e-7, values + 1e-7])
    rho_e = robustness(phi, experts, params=candidates[:, None])
    rho_l = robustness(phi, learners, params=candidates[:, None])
    return fitness(rho_e, rho_l).max()


@pytest.mark.parametrize("shape", ["G s0 < 0", "F s1 > 0", "X s2 < 0", "F G s1 > 0",
                                   "G F s0 < 0"])
def test_monotone_fit_is_exact_for_one_parameter(shape, grid_traces):
    phi = parse(shape)
    truth = parse("G s0 < 0.75 & F s1 > 0.55")
    ok = robustness(truth, grid_traces) > 0
    experts, learners = grid_traces[ok][:40], grid_traces[~ok][:200]
    fit = fit_monotone(phi, MiningData(experts, learners), np.random.default_rng(0))
    assert fit.fitness == pytest.approx(tightest_by_brute_force(phi, None, experts, learners))
    assert (robustness(fit.formula, experts) > 0).all()


def test_monotone_fit_matches_dual_annealing_with_fewer_evaluations(grid_traces):
    truth = parse("s0 < 0.55 U s1 > 0.75")
    ok = robustness(truth, grid_traces) > 0
    data = MiningData(grid_traces[ok][:40], grid_traces[~ok][:200])
    shape = parse("s0 < 0 U s1 > 0")
    fast = fit_monotone(shape, data, np.random.default_rng(0))
    slow = fit_dual_annealing(shape, data, np.random.default_rng(0))  # scipy default maxiter
    assert fast.fitness >= slow.fitness
    assert fast.fitness == 1.0
    assert fast.evaluations * 10 <= slow.evaluations


@pytest.mark.parametrize("method", [fit_monotone, fit_dual_annealing])
def test_expert_margin_is_kept_at_the_fitted_thresholds(method):
    # one feature: experts peak at exactly 0.60, learners at 0.50 +- noise; "F s0 > theta"
    rng = np.random.default_rng(0)
    experts = np.zeros((10, 5, 1))
    experts[:, 2, 0] = 0.6
    learners = np.zeros((40, 5, 1))
    learners[:, 2, 0] = 0.5 + rng.uniform(0, 0.09, 40)
    phi = parse("F s0 > 0")
    tight = method(phi, MiningData(experts, learners), np.random.default_rng(0))
    wide = method(phi, MiningData(experts, learners, margin=0.05), np.random.default_rng(0))
    span = 0.6                                                     # the feature's data range
    assert 0 < robustness(tight.formula, experts).min() < 0.05 * span
    assert robustness(wide.formula, experts).min() >= 0.05 * span - 1e-9
    assert tight.fitness == 1.0                          # 0.59 < theta < 0.6 rejects them all
    assert wide.fitness == pytest.approx(np.mean(learners[:, 2, 0] < 0.6 - 0.05 * span), abs=0.03)
    with pytest.raises(ValueError, match="margin"):
        MiningData(experts, learners, margin=0.0)
    with pytest.raises(ValueError, match="expert_margin"):
        MiningConfig(expert_margin=0.7)


def test_fit_keeps_every_expert_and_reports_infeasible_shapes(grid_traces):
    data = MiningData(grid_traces[:30], grid_traces[30:100])
    fit = fit_monotone(parse("G s0 < 0 & F s2 > 0"), data, np.random.default_rng(1))
    assert (robustness(fit.formula, grid_traces[:30]) > 0).all()
    never = fit_monotone(parse("G X s0 < 0"), data, np.random.default_rng(1))  # strong next
    assert never.fitness == 0.0


def test_prune_constant_atoms_keeps_satisfaction(grid_traces):
    data = MiningData(grid_traces[:30], grid_traces[30:100])
    phi = parse("(s1 < -5 U (s0 < 0.5 U s2 > 0.1)) & G s1 < 7")
    pruned = prune_constant_atoms(phi, data)
    assert pruned == parse("s0 < 0.5 U s2 > 0.1")
    np.testing.assert_array_equal(robustness(pruned, grid_traces[:100]) > 0,
                                  robustness(phi, grid_traces[:100]) > 0)


def test_mining_data_validation():
    with pytest.raises(ValueError, match="feature counts"):
        MiningData(np.zeros((2, 3, 4)), np.zeros((2, 3, 5)))
    with pytest.raises(ValueError, match=r"\(N, T, k\)"):
        MiningData(np.zeros((3, 4)), np.zeros((2, 3, 4)))
    data = MiningData(np.zeros((2, 3, 2)), np.ones((2, 3, 2)))
    with pytest.raises(ValueError, match="feature 4"):
        fit_monotone(parse("G s4 < 1"), data, np.random.default_rng(0))


# ------------------------------------------------------------------------------------------
# trees and genetic operators
# ------------------------------------------------------------------------------------------
def test_basis_trees_count():
    for k in (1, 3, 5):
        trees = basis_trees(range(k))
        assert len(trees) == 6 * k + 8 * k * k
        assert len({shape_key(t) for t in trees}) == len(trees)
        assert all(temporally_consistent(t) for t in trees)


def test_temporal_consistency_rule():
    mu1, mu2, mu3 = Atom(0, "<", 1), Atom(1, ">", 0), Atom(2, "<", 0)
    assert not temporally_consistent(And(mu1, Always(mu2)))     # the paper's example
    assert temporally_consistent(And(Always(mu1), Until(mu2, mu3)))  # Table I's GT1 shape
    assert temporally_consistent(Eventually(And(mu1, Next(mu2))))
    assert temporally_consistent(mu1)
    assert temporally_consistent(Until(And(mu1, mu2), mu3))
    assert temporally_consistent(And(Always(mu1), Until(mu2, And(mu1, mu3))))


@settings(max_examples=150, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_genetic_operators_yield_valid_trees(seed):
    rng = np.random.default_rng(seed)
    dims = [0, 1, 2]
    basis = basis_trees(dims)
    a = random_tree(basis, dims, rng)
    b = random_tree(basis, dims, rng)
    children = crossover(a, b, rng) + [mutation_r(a, dims, rng), mutation_a(b, dims, rng)]
    for child in [a, b] + [c for c in children if c is not None]:
        assert temporally_consistent(child)
        assert child == simplify(child)
        assert 1 <= child.n_params and child.size <= 15
        assert all(atom.index in dims for atom in child.atoms)
        assert all(not isinstance(node, type(None)) for _, node in node_paths(child))


def test_mutation_a_inserts_a_parent():
    rng = np.random.default_rng(3)
    phi = parse("s0 < 0 U s1 > 0")
    grown = [mutation_a(phi, [0, 1], rng) for _ in range(30)]
    grown = [g for g in grown if g is not None]
    assert grown and all(g.size > phi.size for g in grown)


def test_shape_key_ignores_thresholds_and_order():
    assert shape_key(parse("G s0 < 1 & F s1 > 2")) == shape_key(parse("F s1 > 5 & G s0 < -3"))
    assert shape_key(parse("G s0 < 1")) != shape_key(parse("G s0 > 1"))


# ------------------------------------------------------------------------------------------
# mining
# ------------------------------------------------------------------------------------------
PLANTED = [
    "X s0 > 0.45",
    "F s1 > 0.75",
    "G s2 < 0.65",
    "s0 < 0.55 U s1 > 0.75",
    "s0 > 0.25 R s2 < 0.85",
]


@pytest.mark.parametrize("text", PLANTED)
def test_mining_recovers_planted_formulas(text, grid_traces):
    truth = parse(text)
    ok = robustness(truth, grid_traces) > 0
    experts, learners = grid_traces[ok][:300], grid_traces[~ok][:300]
    result = mine(experts, learners, config=SMALL, seed=0)
    assert result.fitness == 1.0, str(result)
    held_out_experts, held_out_learners = grid_traces[ok][300:], grid_traces[~ok][300:]
    assert (robustness(result.formula, held_out_experts) > 0).all(), str(result)
    assert (robustness(result.formula, held_out_learners) <= 0).all(), str(result)


def test_mining_navigation_gt1_demos():
    spec = get_task("navigation-gt1")
    demos, unconstrained = load_demos(spec.name).states, load_unconstrained(spec.name).states
    result = mine(demos, unconstrained, names=spec.feature_names, dims=[4, 6, 8],
                  config=SMALL, seed=0)
    assert (robustness(result.formula, demos) > 0).all()
    assert (robustness(result.formula, unconstrained) <= 0).mean() >= 0.95
    assert result.text.count("_dist") >= 1           # printed with the feature names
    assert parse(result.text, spec.feature_names) == result.formula


def test_mining_is_deterministic_and_reports_history(grid_traces):
    truth = parse("G s0 < 0.85 & F s1 < 0.15")
    ok = robustness(truth, grid_traces) > 0
    experts, learners = grid_traces[ok][:100], grid_traces[~ok][:200]
    config = MiningConfig.paper(n_random=30, max_generations=2, progress=False)
    first = mine(experts, learners, config=config, seed=7)
    second = mine(experts, learners, config=config, seed=7)
    assert first.formula == second.formula and first.fitness == second.fitness
    assert [g.best_fitness for g in first.history] == [g.best_fitness for g in second.history]
    assert all(g.unique_formulas > 0 and g.evaluations > 0 for g in first.history)
    # the returned tree is the Eq. (9) argmax of the last generation, which is ranked by it
    population = first.population
    assert population[0].formula == first.formula == first.history[-1].selected_formula
    regularized = regularized_fitness(np.array([r.fitness for r in population]),
                                      np.array([r.formula.size for r in population]), config.zeta)
    assert regularized[0] == regularized.max()
    assert np.all(np.diff(regularized) <= 0)


@pytest.fixture(scope="module")
def artefact_data(grid_traces):
    """Four learner trajectories satisfy ``s0 < 0.55 U s1 > 0.75``; only a larger tree that
    also reads the artefact s2 at t = 1 rejects them: (experts, learners, that tree's shape)."""
    truth = parse("s0 < 0.55 U s1 > 0.75")
    ok = robustness(truth, grid_traces) > 0
    high = grid_traces[:, 1, 2] > 0.95
    plain, odd = grid_traces[ok & ~high], grid_traces[ok & high]
    experts, learners = plain[:200], np.concatenate([grid_traces[~ok][:196], odd[:4]])
    return experts, learners, parse("(s0 < 0 U s1 > 0) & X s2 < 0")


def test_mining_returns_the_eq7_argmax_not_the_largest_fitness(artefact_data):
    # Eq. (9) trades the artefact tree's size for the four learners only it rejects
    experts, learners, artefact = artefact_data
    results = {zeta: mine(experts, learners, seed=0, seed_formulas=[artefact],
                          config=MiningConfig.paper(n_random=10, max_generations=0, zeta=zeta,
                                                    progress=False))
               for zeta in (0.0, 0.5)}
    assert results[0.0].fitness == 1.0 and results[0.0].formula.size == 6
    assert results[0.5].fitness == pytest.approx(0.98) and results[0.5].formula.size == 3
    assert (robustness(results[0.5].formula, experts) > 0).all()


def test_mining_in_two_processes_gives_the_same_result(grid_traces):
    truth = parse("s0 < 0.55 U s1 > 0.75")
    ok = robustness(truth, grid_traces) > 0
    experts, learners = grid_traces[ok][:60], grid_traces[~ok][:100]
    config = MiningConfig.paper(n_random=20, max_generations=1, exact_size=3, progress=False)
    serial = mine(experts, learners, config=config, seed=3)
    parallel = mine(experts, learners, config=replace(config, n_workers=2), seed=3)
    assert serial.formula == parallel.formula
    assert [g.best_fitness for g in serial.history] == [g.best_fitness for g in parallel.history]


def test_seed_formulas_join_the_population(grid_traces):
    truth = parse("F (s0 > 0.75 & X s1 < 0.25)")
    ok = robustness(truth, grid_traces) > 0
    experts, learners = grid_traces[ok][:100], grid_traces[~ok][:200]
    config = MiningConfig.paper(n_random=10, max_generations=0, progress=False)
    plain = mine(experts, learners, config=config, seed=0)
    seeded = mine(experts, learners, config=config, seed=0,
                  seed_formulas=[parse("F (s0 > 0 & X s1 < 0)")])
    assert seeded.fitness == 1.0 and seeded.fitness >= plain.fitness


def test_mine_rejects_bad_input():
    good = np.zeros((3, 4, 2))
    with pytest.raises(ValueError, match=r"\(N, T, k\)"):
        mine(np.zeros((4, 2)), good)
    with pytest.raises(ValueError, match="NaN"):
        mine(np.full((3, 4, 2), np.nan), good)
    with pytest.raises(ValueError, match="names"):
        mine(good, good, names=["a"])
    with pytest.raises(ValueError, match="dims"):
        mine(good, good, dims=[5])
    with pytest.raises(ValueError, match="fit_method"):
        MiningConfig(fit_method="grid")


# ------------------------------------------------------------------------------------------
# the default search: exact small trees, anytime stopping, smallest best tree, readable numbers
# ------------------------------------------------------------------------------------------
NESTED = "s0 < 0.55 U (s1 > 0.35 R s2 < 0.75)"


@pytest.mark.parametrize("seed", range(3))
def test_default_mining_recovers_the_nested_planted_formula(seed, grid_traces):
    """The paper's GA found this 5-node tree on 2 of 6 seeds (an xfail until the anytime
    search): the default recovers it, or one equal on held-out traces (seeds 0-5 in
    benchmarks/mining_patterns.py; three here for time)."""
    truth = parse(NESTED)
    ok = robustness(truth, grid_traces) > 0
    experts, learners = grid_traces[ok][:100], grid_traces[~ok][:100]
    result = mine(experts, learners, config=MiningConfig(progress=False), seed=seed)
    assert result.fitness == 1.0, str(result)
    assert (robustness(result.formula, grid_traces[ok][100:]) > 0).all(), str(result)
    assert (robustness(result.formula, grid_traces[~ok][100:]) <= 0).all(), str(result)
    assert result.report.stopped and result.report.evaluations == result.evaluations > 0


def test_default_returns_the_smallest_of_highest_fitness(artefact_data):
    """Where the paper's Eq. (9) argmax trades fitness for size (the test above: the 3-node
    tree at 0.98 over the 6-node artefact at 1.0), the default returns the perfect tree."""
    experts, learners, artefact = artefact_data
    config = MiningConfig(n_random=10, max_generations=0, zeta=0.5, exact_size=0,
                          progress=False)
    result = mine(experts, learners, seed=0, seed_formulas=[artefact], config=config)
    assert result.fitness == 1.0 and result.formula.size == 6
    sizes = [r.formula.size for r in result.population if r.fitness == 1.0]
    assert result.formula.size == min(sizes) and result.population[0].formula == result.formula


def test_anytime_stopping_rules(grid_traces):
    ok = robustness(parse("s0 < 0.55 U s1 > 0.75"), grid_traces) > 0
    experts, learners = grid_traces[ok][:60], grid_traces[~ok][:60]
    config = MiningConfig(n_random=20, exact_size=0, patience=2, progress=False)
    found = mine(experts, learners, config=config, seed=0)
    assert found.fitness == 1.0 and "for 2 generations" in found.report.stopped
    perfect = [g.index for g in found.history if g.selected_fitness == 1.0]
    smallest = min(g.selected_size for g in found.history if g.selected_fitness == 1.0)
    improved = min(g.index for g in found.history
                   if g.selected_fitness == 1.0 and g.selected_size == smallest)
    assert perfect and found.report.generations == improved + 2 == len(found.history) - 1
    contradictory = np.concatenate([learners, experts[:5]])     # no tree separates these
    capped = replace(config, max_generations=3)
    unseparable = mine(experts, contradictory, config=capped, seed=0)
    assert unseparable.fitness < 1.0 and "max_generations = 3" in unseparable.report.stopped
    assert len(unseparable.history) == 4                   # patience waits for a separator
    budget = mine(experts, contradictory, config=replace(capped, evaluations=1), seed=0)
    assert "evaluations" in budget.report.stopped and len(budget.history) == 1
    paper = mine(experts, contradictory, config=replace(capped, patience=None), seed=0)
    assert "max_generations = 3" in paper.report.stopped and len(paper.history) == 4


def test_exact_search_proves_a_smallest_separator_without_the_ga():
    experts, learners = boolean_sample("G (s0 < 0.5 | F s1 > 0.5)", 2, seed=0)
    result = mine(experts, learners, config=MiningConfig(progress=False), seed=0)
    assert result.fitness == 1.0 and result.formula.size == 5
    assert result.report.exact_method == "signatures" and result.report.generations == 0
    assert result.report.exact_complete_size == 4 and result.history == []
    assert sorted(result.formula.params) == [0.5, 0.5]          # midway between 0 and 1
    with pytest.raises(ValueError, match="exact_method"):
        rng = np.random.default_rng(0)
        mine(rng.random((5, 4, 2)), rng.random((5, 4, 2)),
             config=MiningConfig(exact_method="signatures", progress=False))


def test_mining_config_validates_the_anytime_fields():
    for bad in (dict(patience=0), dict(evaluations=0), dict(seconds=0.0), dict(returns="best"),
                dict(thresholds="round"), dict(exact_method="sat"), dict(exact_tables=0),
                dict(exact_levels=1)):
        with pytest.raises(ValueError, match=next(iter(bad))):
            MiningConfig(**bad)
    paper = MiningConfig.paper(n_random=7)
    assert (paper.max_generations, paper.patience, paper.exact_size, paper.returns,
            paper.thresholds, paper.n_random) == (5, None, 0, "regularized", "tight", 7)
