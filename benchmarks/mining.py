"""GA-TL-Mining: the monotone threshold fit against scipy's dual annealing (the paper's).

On the shipped navigation and wiping data (expert demonstrations vs the unconstrained
rollouts), in one run:

1. threshold fitting side by side on the same trees (a seeded sample of the initial
   population: basis and random trees): mean Eq. (6) fitness, the number of trees where the
   monotone fit is at least as fit, robustness evaluations (threshold vector x trajectory) and
   wall time of each method, and their ratios (target: equal or better fitness with at least
   10x fewer evaluations);
2. a full ``mine`` run with each method (a reduced population, so dual annealing finishes in
   minutes): the mined formula next to the ground truth, fitness, evaluations, wall time;
3. the first generation of a full-size population (wiping, all 9 dimensions: 702 basis
   trees + 200 random) fitted in 1 and in 2 worker processes: where parallel fitting pays.

Run: ``.venv/bin/python benchmarks/mining.py`` (``make bench`` runs it, benchmarks/ORDER).
"""

from __future__ import annotations

import time

import numpy as np

from ilcl_lite.data import load_demos, load_unconstrained
from ilcl_lite.logic import pretty
from ilcl_lite.mining import MiningConfig, MiningData, fit_dual_annealing, fit_monotone, mine
from ilcl_lite.mining.ga import _initial_population
from ilcl_lite.task_specs import get_task

TASKS = {  # task -> state dimensions the trees may use (the constraint-related features)
    "navigation-gt1": [4, 5, 6, 7, 8, 9],
    "navigation-gt2": [4, 5, 6, 7, 8, 9],
    "wiping": list(range(9)),
}
N_TREES = 40
FULL = MiningConfig.paper(n_random=40, basis_dims=3, max_generations=3, progress=False)
# Repository paths read that other benchmark scripts write, and paths written (benchmarks/ORDER).
NEEDS: list[str] = []
WRITES: list[str] = []


def side_by_side(task: str, dims: list[int]) -> None:
    experts, learners = load_demos(task).states, load_unconstrained(task).states
    data = MiningData(experts, learners)
    rng = np.random.default_rng(0)
    population = _initial_population(np.array(dims), (), MiningConfig.paper(n_random=50), rng)
    trees = [population[i] for i in rng.choice(len(population), N_TREES, replace=False)]
    rows = {}
    for name, fit in (("monotone", fit_monotone), ("dual_annealing", fit_dual_annealing)):
        start = time.perf_counter()
        results = [fit(phi, data, np.random.default_rng(i)) for i, phi in enumerate(trees)]
        rows[name] = (np.array([r.fitness for r in results]),
                      sum(r.evaluations for r in results), time.perf_counter() - start)
    (f_m, e_m, t_m), (f_d, e_d, t_d) = rows["monotone"], rows["dual_annealing"]
    print(f"{task:15s} {N_TREES} trees | fitness mono {f_m.mean():.3f} DA {f_d.mean():.3f} | "
          f"mono >= DA on {(f_m >= f_d - 1e-12).sum()}/{N_TREES} | evaluations mono {e_m:.3g} "
          f"DA {e_d:.3g} ({e_d / e_m:.0f}x fewer) | time mono {t_m:.1f}s DA {t_d:.1f}s "
          f"({t_d / t_m:.0f}x)")


def full_runs(task: str, dims: list[int]) -> None:
    spec = get_task(task)
    experts, learners = load_demos(task).states, load_unconstrained(task).states
    print(f"{task}: GT {pretty(spec.gt_formula(), spec.feature_names)}")
    for method in ("monotone", "dual_annealing"):
        config = MiningConfig(**{**FULL.__dict__, "fit_method": method})
        start = time.perf_counter()
        result = mine(experts, learners, names=spec.feature_names, dims=dims, config=config,
                      seed=0)
        print(f"  {method:15s} {pretty(result.formula, spec.feature_names):55s} fitness "
              f"{result.fitness:.3f}  evaluations {result.evaluations:.3g}  "
              f"generations {len(result.history) - 1}  {time.perf_counter() - start:.1f}s")


def workers() -> None:
    experts, learners = load_demos("wiping").states, load_unconstrained("wiping").states
    times = {}
    for n in (1, 2):
        config = MiningConfig.paper(max_generations=0, n_workers=n, progress=False)
        start = time.perf_counter()
        result = mine(experts, learners, config=config, seed=0)
        times[n] = time.perf_counter() - start
        print(f"  n_workers={n}: {result.history[0].unique_formulas} trees in {times[n]:.1f}s, "
              f"best {pretty(result.formula, get_task('wiping').feature_names)}")
    print(f"  speed-up with 2 workers: {times[1] / times[2]:.2f}x")


def main() -> None:
    print("1. threshold fitting on the same trees (sample of the initial population)")
    for task, dims in TASKS.items():
        side_by_side(task, dims)
    print(f"\n2. full mining runs (n_random={FULL.n_random}, basis_dims={FULL.basis_dims}, "
          f"max_generations={FULL.max_generations})")
    for task, dims in TASKS.items():
        full_runs(task, dims)
    print("\n3. parallel threshold fitting, one generation on wiping")
    workers()


if __name__ == "__main__":
    main()
