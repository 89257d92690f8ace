"""GA-TL-Mining (paper IV-B): a template-free genetic search over pTLTL trees.

``mine(expert_states, learner_states)`` runs the three steps of the paper:

1. initial population: the 6k + 8k^2 basis trees over the state dimensions (optionally a
   random subset of ``basis_dims`` of them), plus ``n_random`` random trees grown from basis
   trees (d_R, p_R); formulas found in earlier rounds (``seed_formulas``) replace random trees;
2. parent selection: the ``n_parents`` trees of highest regularised fitness (Eq. 9);
3. offspring: tournament selection of two parents, then one of CROSSOVER, MUTATION-R,
   MUTATION-A chosen uniformly; offspring are simplified, must be temporally consistent, and
   duplicates (by canonical shape, thresholds ignored) are never evaluated twice.

Every tree's thresholds are fitted to the data (``thresholds.py``) before it is scored by
Eq. (6); atoms that end up constant on the data are then replaced by true/false and the tree
simplified (same fitness, smaller tree).

Two configurations. ``MiningConfig.paper()`` is the paper's search: the steps above, stopping
when the tree ranked first by Eq. (9) accepts every expert and rejects every learner trajectory
or after ``max_generations`` offspring generations (the paper's cap: 5, 4 for wiping), and
returning that tree with its thresholds as fitted. ``MiningConfig()`` (the default) is anytime:

- before step 1, an exact search of every tree of up to ``exact_size`` nodes (by truth tables,
  ``signatures.py``, where the features take few values; else by fitting every shape,
  ``enumeration.py``) within a budget of work; its best trees join the initial population, and
  when it finds a perfect separator with every smaller tree searched, that is the answer and the
  GA does not run;
- the GA stops once a perfect separator is known and no smaller one has appeared for
  ``patience`` generations, or when ``max_generations`` or a time / evaluation budget is spent;
- it returns the smallest tree of highest Eq. (6) fitness ever evaluated (then the largest
  robustness margin on the data), with each threshold moved to the middle of the gap the data
  leave around it (``thresholds.readable_thresholds``). ``mine``'s ``report`` says what was
  searched and why it stopped.

Choices the paper leaves open, pinned here: population size N = N_B + N_R with N_R = 200;
N_p = 64 parents; tournaments of 3; the ``n_elite`` = 8 best trees survive unchanged into
the next generation (the other N - 8 are offspring); zeta = 0.01; trees of at most 15 nodes.
``benchmarks/diagnostics/size_penalty.py`` measures what this zeta costs on Navigation-GT1:
conjoining GT's ``G pR_dist > 0.2`` to the mined formula raises Eq. (6) in half of the rounds
2-5, but by so little that it would win Eq. (9) only at zeta < 0.0004; at zeta 0.003 or 0.001
round 3 returns other band and timing formulas, not GT. In the paper's configuration the
returned formula is the tree of highest *regularised* fitness (Eq. 9) in the last generation
(ties: higher Eq. 6 fitness, then the smaller tree, then the earlier one), the same ranking that
picks parents and elites. Returning the highest Eq. (6) fitness instead (the default) undoes the
paper's "penalizing large tree sizes, encouraging the discovery of simpler constraints" where
a larger tree separates through an artefact: on Navigation-GT1 round 2 it returned the 6-node
``(pG_dist > 0.0596 & X pR_dist > 0.258) U pB_dist > 0.749`` (fitness 1.0) over the 3-node
``pB_dist > 0.27 U pG_dist < 0.06`` (fitness 0.985, the GT constraint's own fitness there);
the ILCL game uses the paper's configuration until measurements on all four tasks decide.
A tree's thresholds are fitted with a generator seeded by (seed, its canonical shape), so
results do not depend on evaluation order or on the number of worker processes.
"""

from __future__ import annotations

import logging
import multiprocessing
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np
from tqdm.auto import tqdm

from ..logic import Formula, pretty, simplify, to_text
from .enumeration import exact_search
from .signatures import signature_search
from .fitness import regularized_fitness
from .operators import (basis_trees, crossover, mutation_a, mutation_r, random_tree, shape_key,
                        temporally_consistent)
from .thresholds import DELTA, FitResult, MiningData, fit_shape, readable_thresholds

__all__ = ["MiningConfig", "MiningResult", "SearchReport", "Generation", "mine"]
logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class MiningConfig:
    """Hyper-parameters of GA-TL-Mining; defaults follow the paper where it gives values."""

    max_generations: int = 50
    """Offspring generations after the initial population at most (paper: 5; 4 for wiping)."""
    patience: int | None = 3
    """Anytime stopping: once a perfect separator (fitness 1) is known, stop when no smaller
    one has appeared for this many generations, or at once when the exact search proves it
    smallest; without one, run to ``max_generations`` or a budget. None: the paper's rule
    (stop when the tree ranked first by Eq. (9) separates, or after ``max_generations``)."""
    seconds: float | None = None
    """Wall-time budget of the GA (None: none), checked after each generation; results then
    depend on the machine's speed (``evaluations`` does not)."""
    evaluations: int | None = None
    """Budget of robustness evaluations (None: none); checked after each generation."""
    returns: str = "smallest"
    """'smallest': the smallest tree among those of highest Eq. (6) fitness ever evaluated
    (then the largest robustness margin on the data); 'regularized': the tree ranked first by
    Eq. (9) in the last generation (the paper's)."""
    thresholds: str = "midway"
    """'midway': each threshold of the returned tree moved to the middle of the interval over
    which it classifies every trace the same, at the fewest significant digits
    (``thresholds.readable_thresholds``); 'tight': as fitted (the paper's)."""
    n_random: int = 200
    """N_R: random trees in the initial population."""
    basis_dims: int | None = None
    """Build basis trees over a random subset of this many state dimensions (None: all)."""
    random_depth: int = 3
    """d_R: random trees grow while their depth (levels) is at most this."""
    random_stop: float = 0.1
    """p_R: probability of stopping the growth of a random tree early at each step."""
    n_parents: int = 64
    """N_p: parents kept for offspring generation."""
    tournament_size: int = 3
    """Trees drawn per tournament when picking a parent."""
    n_elite: int = 8
    """Best trees copied unchanged into the next generation."""
    zeta: float = 0.01
    """Tree-size penalty weight of Eq. (9)."""
    penalty_factor: str = "mean"
    """The factor of Eq. (9)'s size penalty: 'mean', the population's mean Eq. (6) fitness
    (the paper's, ``zeta * mean(F) * (|V| - 2)^2``); 'one', 1 (``zeta * (|V| - 2)^2``: the
    penalty in units of fitness, whatever the population scores)."""
    max_size: int = 15
    """Largest tree (node count) offspring may have."""
    expert_margin: float = 1e-6
    """Robustness every expert keeps at the fitted thresholds, as a fraction of each feature's
    data range (the paper's rho > 0 is the default, up to rounding). 0 is the paper's rho > 0
    exactly as the fit can keep it: Eq. (6) rejects an expert at rho = 0, so the fit keeps its
    smallest margin, ``thresholds.DELTA`` (1e-6 of the range; :meth:`fit_margin`)."""
    fit_method: str = "monotone"
    """Threshold fitting: 'monotone' (exact boundary search) or 'dual_annealing' (paper)."""
    fit_restarts: int = 32
    """Boundary points the monotone fit searches at once (trees with 2+ thresholds)."""
    annealing_maxiter: int = 1000
    """scipy dual_annealing maxiter (its default) for fit_method='dual_annealing'."""
    n_workers: int = 1
    """Processes that fit thresholds in parallel (1: in this process)."""
    progress: bool = True
    """Show a tqdm bar over generations."""
    exact_size: int = 8
    """Exact search of small trees before the GA, up to this many nodes (0: off, the paper's
    initial population): by truth tables (``signatures.py``) where every mining feature takes
    at most ``exact_levels`` values on the data, else by fitting every shape
    (``enumeration.py``); sizes grow until one holds a perfect separator or the budget
    (``exact_tables`` / ``exact_shapes``) is spent. Its best trees of fitness > 0 replace random
    trees of the initial population. Budgets count work, not seconds, so results do not depend
    on the machine's speed."""
    exact_method: str = "auto"
    """'auto' (truth tables where the features are discrete, else fitted shapes),
    'signatures' (truth tables; an error on continuous features) or 'shapes' (fitted shapes)."""
    exact_tables: int = 4_000_000
    """Truth tables the search by truth tables may compute (a few seconds on one core)."""
    exact_shapes: int = 200
    """Shapes the search by fitted shapes may fit (every tree of up to 3 nodes over 3
    features is 138, of up to 4 nodes 978)."""
    exact_levels: int = 4
    """Features with at most this many distinct values on the data count as discrete."""

    @property
    def fit_margin(self) -> float:
        """The expert margin the threshold fit keeps: ``expert_margin``, DELTA for 0."""
        return self.expert_margin or DELTA

    @classmethod
    def paper(cls, **changes) -> "MiningConfig":
        """The paper's GA-TL-Mining: 5 generations, no exact search, the Eq. (9) winner, thresholds
        as fitted; ``changes`` override fields."""
        literal = dict(max_generations=5, patience=None, exact_size=0, returns="regularized",
                       thresholds="tight")
        return cls(**{**literal, **changes})

    def __post_init__(self):
        positive = ("max_generations", "n_parents", "tournament_size", "max_size", "n_workers",
                    "fit_restarts", "annealing_maxiter", "random_depth")
        for name in positive:
            if getattr(self, name) < (0 if name == "max_generations" else 1):
                raise ValueError(f"MiningConfig.{name} must be positive, got {getattr(self, name)}")
        if isinstance(self.exact_size, bool) or not isinstance(self.exact_size, int) \
                or not 0 <= self.exact_size <= self.max_size:
            raise ValueError(f"MiningConfig.exact_size must be an int in [0, max_size="
                             f"{self.max_size}] (0: off), got {self.exact_size!r}")
        if self.n_random < 0 or self.n_elite < 0 or self.zeta < 0:
            raise ValueError("MiningConfig.n_random, n_elite and zeta must be >= 0")
        if not 0 <= self.expert_margin < 0.5:
            raise ValueError(f"MiningConfig.expert_margin must be in [0, 0.5), got "
                             f"{self.expert_margin}")
        if not 0 <= self.random_stop <= 1:
            raise ValueError(f"MiningConfig.random_stop must be in [0, 1], got {self.random_stop}")
        if self.basis_dims is not None and self.basis_dims < 1:
            raise ValueError(f"MiningConfig.basis_dims must be >= 1 or None, got {self.basis_dims}")
        for name, allowed in (("returns", ("smallest", "regularized")),
                              ("penalty_factor", ("mean", "one")),
                              ("exact_method", ("auto", "signatures", "shapes")),
                              ("thresholds", ("midway", "tight"))):
            if getattr(self, name) not in allowed:
                raise ValueError(f"MiningConfig.{name} must be one of {allowed}, got "
                                 f"{getattr(self, name)!r}")
        for name in ("patience", "evaluations"):
            value = getattr(self, name)
            if value is not None and (isinstance(value, bool) or not isinstance(value, int)
                                      or value < 1):
                raise ValueError(f"MiningConfig.{name} must be a positive int or None, got "
                                 f"{value!r}")
        if self.seconds is not None and not self.seconds > 0:
            raise ValueError(f"MiningConfig.seconds must be > 0 or None, got {self.seconds}")
        if self.exact_tables < 1 or self.exact_shapes < 1 or self.exact_levels < 2:
            raise ValueError(f"MiningConfig.exact_tables and exact_shapes must be >= 1 and "
                             f"exact_levels >= 2, got {self.exact_tables}, {self.exact_shapes} "
                             f"and {self.exact_levels}")
        if self.fit_method not in ("monotone", "dual_annealing"):
            raise ValueError(f"MiningConfig.fit_method must be 'monotone' or 'dual_annealing', "
                             f"got {self.fit_method!r}")


@dataclass(frozen=True)
class Generation:
    """Statistics of one generation of the population."""

    index: int
    best_fitness: float
    """Highest Eq. (6) fitness in the generation."""
    mean_fitness: float
    selected_fitness: float
    """Eq. (6) fitness of the tree ranked first by Eq. (9) (what ``mine`` would return)."""
    selected_size: int
    mean_size: float
    unique_formulas: int
    evaluations: int
    """Robustness evaluations (threshold vector x trajectory) spent so far, cumulative."""
    seconds: float
    """Wall time so far, cumulative."""
    selected_formula: Formula


@dataclass(frozen=True)
class SearchReport:
    """What one ``mine`` call searched, and why it stopped."""

    exact_method: str
    """'signatures', 'shapes' or 'off' (``MiningConfig.exact_method``)."""
    exact_trees: int
    """Trees the exact search evaluated (truth tables or fitted shapes)."""
    exact_complete_size: int
    """Every tree of at most this many nodes was searched exactly (0: none)."""
    exact_seconds: float
    """Wall time of the exact search."""
    generations: int
    """Offspring generations of the GA run after the initial population."""
    trees_fitted: int
    """Distinct tree shapes whose thresholds were fitted (GA and shape search)."""
    evaluations: int
    seconds: float
    stopped: str
    """Why the search stopped, in words."""


@dataclass
class MiningResult:
    """The outcome of ``mine``: the formula ranked first by Eq. (9), its Eq. (6) fitness, and the
    per-generation history."""

    formula: Formula
    fitness: float
    history: list[Generation]
    names: Sequence[str] | None = None
    population: list[FitResult] = field(default_factory=list)
    """The last generation, ranked by Eq. (9) (the returned formula first)."""
    report: SearchReport | None = None
    """What was searched and why it stopped."""

    @property
    def text(self) -> str:
        """The formula as parseable text with the feature names."""
        return to_text(self.formula, self.names)

    @property
    def evaluations(self) -> int:
        """Robustness evaluations spent (threshold vector x trajectory)."""
        return self.report.evaluations if self.report else self.history[-1].evaluations

    def __str__(self) -> str:
        return f"{pretty(self.formula, self.names)}  (fitness {self.fitness:.3f})"


# ------------------------------------------------------------------------------------------
# fitting a batch of trees, in this process or in workers
# ------------------------------------------------------------------------------------------
_WORKER: dict = {}


def _worker_init(experts, learners, config: MiningConfig, seed: int) -> None:
    _WORKER.update(data=MiningData(experts, learners, config.fit_margin), config=config,
                   seed=seed)


def _fit_one(phi: Formula, data: MiningData, config: MiningConfig, seed: int) -> FitResult:
    """Fit the thresholds of ``phi`` as ``config`` says, then drop atoms constant on the data."""
    if config.fit_method == "monotone":
        return fit_shape(phi, data, seed, "monotone", restarts=config.fit_restarts)
    return fit_shape(phi, data, seed, "dual_annealing", maxiter=config.annealing_maxiter)


def _fit_batch(formulas: list[Formula]) -> list[FitResult]:
    return [_fit_one(phi, _WORKER["data"], _WORKER["config"], _WORKER["seed"]) for phi in formulas]


class _Fitter:
    """Fits thresholds of many trees; caches by canonical shape."""

    def __init__(self, experts, learners, config: MiningConfig, seed: int):
        self.data = MiningData(experts, learners, config.fit_margin)
        self.config, self.seed = config, seed
        self.cache: dict[Formula, FitResult] = {}
        self.pool = None
        if config.n_workers > 1:
            context = multiprocessing.get_context("spawn")   # safe beside torch threads
            self.pool = ProcessPoolExecutor(config.n_workers, mp_context=context,
                                            initializer=_worker_init,
                                            initargs=(experts, learners, config, seed))

    @property
    def evaluations(self) -> int:
        return sum(r.evaluations for r in self.cache.values())

    def fit(self, formulas: list[Formula]) -> list[FitResult]:
        keys = [shape_key(phi) for phi in formulas]
        todo = {}
        for key, phi in zip(keys, formulas):
            if key not in self.cache and key not in todo:
                todo[key] = phi
        if todo:
            items = list(todo.items())
            if self.pool is None:
                results = [_fit_one(phi, self.data, self.config, self.seed) for _, phi in items]
            else:
                chunks = np.array_split(np.arange(len(items)), self.config.n_workers * 4)
                batches = [[items[i][1] for i in chunk] for chunk in chunks if len(chunk)]
                results = [r for batch in self.pool.map(_fit_batch, batches) for r in batch]
            self.cache.update((key, result) for (key, _), result in zip(items, results))
        return [self.cache[key] for key in keys]

    def close(self) -> None:
        if self.pool is not None:
            self.pool.shutdown()


# ------------------------------------------------------------------------------------------
# the genetic algorithm
# ------------------------------------------------------------------------------------------
def _initial_population(dims: np.ndarray, seed_formulas: Sequence[Formula], config: MiningConfig,
                        rng: np.random.Generator, exact: Sequence[Formula] = ()) -> list[Formula]:
    """Basis trees, seed formulas, the ``exact`` search's best shapes, then random trees up to
    ``n_random`` trees besides the basis."""
    basis_over = dims
    if config.basis_dims is not None and config.basis_dims < len(dims):
        basis_over = np.sort(rng.choice(dims, size=config.basis_dims, replace=False))
    basis = basis_trees(basis_over)
    seeds = []
    for phi in seed_formulas:
        phi = simplify(phi)
        if phi.n_params and temporally_consistent(phi):
            seeds.append(phi)
        else:
            logger.warning("seed formula %s is not a valid mining tree; skipped", phi)
    known = {shape_key(phi) for phi in basis + seeds}
    room = max(config.n_random - len(seeds), 0)
    exact = [phi for phi in exact if shape_key(phi) not in known][:room]
    n_random = room - len(exact)
    randoms = [random_tree(basis, dims, rng, depth=config.random_depth, p_stop=config.random_stop,
                           max_size=config.max_size) for _ in range(n_random)]
    unique: dict[Formula, Formula] = {}
    for phi in basis + seeds + exact + randoms:
        unique.setdefault(shape_key(phi), phi)
    return list(unique.values())


def _unique(results: list[FitResult]) -> list[FitResult]:
    """Drop trees that pruning made equal to an earlier one (same canonical shape)."""
    kept: dict[Formula, FitResult] = {}
    for result in results:
        kept.setdefault(shape_key(result.formula), result)
    return list(kept.values())


def _tournament(scores: np.ndarray, rng: np.random.Generator, size: int) -> int:
    entrants = rng.integers(len(scores), size=size)
    return int(entrants[np.argmax(scores[entrants])])


def _offspring(parents: list[Formula], scores: np.ndarray, count: int, seen: set, dims,
               config: MiningConfig, rng: np.random.Generator) -> list[Formula]:
    children: list[Formula] = []
    for _ in range(50 * count):
        if len(children) >= count:
            break
        a = parents[_tournament(scores, rng, config.tournament_size)]
        b = parents[_tournament(scores, rng, config.tournament_size)]
        operator = rng.integers(3)
        if operator == 0:
            candidates = crossover(a, b, rng, max_size=config.max_size)
        elif operator == 1:
            candidates = [mutation_r(a, dims, rng, max_size=config.max_size)]
        else:
            candidates = [mutation_a(a, dims, rng, max_size=config.max_size)]
        for child in candidates:
            if child is None:
                continue
            key = shape_key(child)
            if key not in seen:
                seen.add(key)
                children.append(child)
    if len(children) < count:
        logger.info("offspring: only %d new trees found of %d wanted", len(children), count)
    return children[:count]


def _check_states(name: str, states) -> np.ndarray:
    array = np.asarray(states)
    if array.ndim != 3:
        raise ValueError(f"{name} must have shape (N, T, k), got {array.shape}")
    if not np.issubdtype(array.dtype, np.number) or np.iscomplexobj(array):
        raise TypeError(f"{name} must be a real numeric array, got dtype {array.dtype}")
    if not np.isfinite(array).all():
        raise ValueError(f"{name} contain NaN or infinite values")
    return array.astype(float, copy=False)


def _exact_stage(fitter: _Fitter, dims: np.ndarray, config: MiningConfig):
    """The exact search of small trees: (its trees ranked best first, method, trees evaluated,
    largest size searched completely)."""
    if not config.exact_size:
        return [], "off", 0, 0
    if config.exact_method != "shapes":
        found = signature_search(fitter.data, dims, config.exact_size, config.exact_tables,
                                 config.exact_levels, keep=max(config.n_random, 1))
        if found is not None:
            results, complete, trees = found
            for result in results:
                fitter.cache.setdefault(shape_key(result.formula), result)
            return results, "signatures", trees, complete
        if config.exact_method == "signatures":
            raise ValueError(f"MiningConfig.exact_method='signatures' needs every mining feature "
                             f"to take at most exact_levels={config.exact_levels} values on the "
                             f"data; use exact_method='auto' or 'shapes'")
    ranked, complete = exact_search(fitter.fit, dims, config.exact_size,
                                    budget=config.exact_shapes)
    return [result for _, result in ranked], "shapes", len(ranked), complete


def _best_key(result: FitResult) -> tuple[float, int]:
    """Highest Eq. (6) fitness, then fewest nodes (``returns='smallest'``)."""
    return (-result.fitness, result.formula.size)


def _margin(phi: Formula, data: MiningData) -> float:
    """The smallest robustness of an accepted expert or a rejected learner's negated one."""
    _, rho_e, rho_l = data.evaluate(phi, phi.params[None])
    return float(min(rho_e.min(), (-rho_l[rho_l <= 0]).min(initial=np.inf)))


def _smallest_best(results, data: MiningData, config: MiningConfig, ties: int = 16) -> Formula:
    """The smallest tree of highest fitness among ``results`` (then the largest margin on the
    data, among the first ``ties`` such trees), simplified, thresholds as ``config`` says."""
    results = sorted(results, key=_best_key)
    tied = [simplify(r.formula) for r in results[:ties] if _best_key(r) == _best_key(results[0])]
    if config.thresholds == "midway":
        tied = [readable_thresholds(phi, data) for phi in tied]
    return max(tied, key=lambda phi: _margin(phi, data)) if len(tied) > 1 else tied[0]


def _regularized(fitnesses: np.ndarray, sizes: np.ndarray, config: MiningConfig) -> np.ndarray:
    """Eq. (9) of a population, fitnesses (P,) and sizes (P,), with ``config.penalty_factor``."""
    factor = None if config.penalty_factor == "mean" else 1.0
    return regularized_fitness(fitnesses, sizes, config.zeta, mean=factor)


def _stop(config: MiningConfig, generation: int, selected: FitResult, stale: int,
          best: FitResult, complete: int, elapsed: float, evaluations: int) -> str | None:
    """Why the search stops after ``generation`` (None: it goes on)."""
    if config.patience is None and selected.fitness >= 1.0:
        return "the tree ranked first by Eq. (9) separates the data"
    if config.patience is not None and _proven(best, complete):
        return _PROVEN.format(size=best.formula.size, complete=complete)
    if config.patience is not None and best.fitness >= 1.0 and stale >= config.patience:
        return f"no smaller perfect separator for {config.patience} generations"
    if config.seconds is not None and elapsed >= config.seconds:
        return f"the time budget of {config.seconds} s is spent"
    if config.evaluations is not None and evaluations >= config.evaluations:
        return f"the budget of {config.evaluations} evaluations is spent"
    if generation == config.max_generations:
        return f"max_generations = {config.max_generations} reached"
    return None


_PROVEN = ("a perfect separator of {size} nodes, and the exact search covered every tree of "
           "up to {complete} nodes")


def _proven(best: FitResult, complete: int) -> bool:
    """No smaller tree can separate: ``best`` is perfect and one node above what the exact
    search covered completely."""
    return best.fitness >= 1.0 and best.formula.size <= complete + 1


def _evolve(fitter: _Fitter, dims: np.ndarray, config: MiningConfig, rng: np.random.Generator,
            seed_formulas: Sequence[Formula], exact: list[FitResult], complete: int,
            history: list[Generation], started: float):
    """The GA (module docstring) from an initial population holding the exact search's best
    trees; appends to ``history``. Returns (last generation ranked by Eq. (9), the tree
    selected by ``config.returns``, why it stopped)."""
    population = _initial_population(dims, seed_formulas, config, rng,
                                     [r.formula for r in exact if r.fitness > 0])
    seen = {shape_key(phi) for phi in population} | {shape_key(r.formula) for r in exact}
    results = _unique(fitter.fit(population))
    best_so_far, stale = None, 0
    bar = tqdm(total=config.max_generations + 1, desc="GA-TL-Mining",
               disable=not config.progress, leave=False)
    for generation in range(config.max_generations + 1):
        fitnesses = np.array([r.fitness for r in results])
        sizes = np.array([r.formula.size for r in results])
        regularized = _regularized(fitnesses, sizes, config)                       # Eq. (9)
        order = sorted(range(len(results)),
                       key=lambda i: (-regularized[i], -fitnesses[i], sizes[i], i))
        best = min(fitter.cache.values(), key=_best_key)
        improved = best_so_far is None or _best_key(best) < _best_key(best_so_far)
        best_so_far, stale = (best, 0) if improved else (best_so_far, stale + 1)
        selected = results[order[0]] if config.returns == "regularized" else best
        history.append(Generation(
            index=generation, best_fitness=float(fitnesses.max()),
            mean_fitness=float(fitnesses.mean()), selected_fitness=float(selected.fitness),
            selected_size=selected.formula.size, mean_size=float(sizes.mean()),
            unique_formulas=len(results), evaluations=fitter.evaluations,
            seconds=time.perf_counter() - started, selected_formula=selected.formula))
        bar.update()
        bar.set_postfix(fitness=f"{selected.fitness:.3f}", size=selected.formula.size)
        logger.info("generation %d: selected %.3f %s (best %.3f)", generation,
                    selected.fitness, selected.formula, fitnesses.max())
        stopped = _stop(config, generation, results[order[0]], stale, best, complete,
                        time.perf_counter() - started, fitter.evaluations)
        if stopped:
            break
        parents = [results[i].formula for i in order[:config.n_parents]]
        parent_scores = regularized[order[:config.n_parents]]
        elite = [results[i] for i in order[:config.n_elite]]
        children = _offspring(parents, parent_scores, len(results) - len(elite), seen, dims,
                              config, rng)
        results = _unique(elite + fitter.fit(children))
    bar.close()
    return [results[i] for i in order], selected, stopped


def mine(expert_states, learner_states, *, names: Sequence[str] | None = None,
         config: MiningConfig | None = None, seed: int = 0,
         seed_formulas: Sequence[Formula] = (), dims: Sequence[int] | None = None) -> MiningResult:
    """Mine a pTLTL constraint accepting every expert and rejecting the learner trajectories.

    expert_states: (N_E, T, k); learner_states: (N_L, T', k) float arrays. ``names``: the
    feature names (printing only). ``dims``: the state dimensions trees may use (default all).
    ``seed_formulas``: constraints found before (warm start, paper IV-B step 1).
    """
    config = config or MiningConfig()
    experts = _check_states("expert_states", expert_states)
    learners = _check_states("learner_states", learner_states)
    k = experts.shape[2]
    if names is not None and len(names) != k:
        raise ValueError(f"names has {len(names)} entries but the states have {k} features")
    dims = np.arange(k) if dims is None else np.asarray(dims, dtype=int)
    if dims.size == 0 or dims.min() < 0 or dims.max() >= k:
        raise ValueError(f"dims must be indices in [0, {k}), got {dims.tolist()}")
    rng = np.random.default_rng(seed)
    started = time.perf_counter()

    fitter = _Fitter(experts, learners, config, seed)
    try:
        exact, method, exact_trees, complete = _exact_stage(fitter, dims, config)
        exact_seconds = time.perf_counter() - started
        history: list[Generation] = []
        if config.patience is not None and exact and _proven(exact[0], complete):
            stopped = _PROVEN.format(size=exact[0].formula.size, complete=complete)
            population, selected = list(exact), exact[0]
        else:
            population, selected, stopped = _evolve(fitter, dims, config, rng, seed_formulas,
                                                    exact, complete, history, started)
        if config.returns == "smallest":
            formula = _smallest_best(fitter.cache.values(), fitter.data, config)
        else:
            formula = selected.formula
            if config.thresholds == "midway":
                formula = readable_thresholds(formula, fitter.data)
        fitness = float(fitter.data.evaluate(formula, formula.params[None])[0][0])
        population = [FitResult(formula, fitness, selected.evaluations)] + [
            r for r in population if shape_key(r.formula) != shape_key(formula)]
        report = SearchReport(
            exact_method=method, exact_trees=exact_trees, exact_complete_size=complete,
            exact_seconds=exact_seconds,
            generations=max(len(history) - 1, 0), trees_fitted=len(fitter.cache),
            evaluations=fitter.evaluations, seconds=time.perf_counter() - started,
            stopped=stopped)
    finally:
        fitter.close()
    logger.info("mining stopped: %s", stopped)
    return MiningResult(formula=formula, fitness=fitness, history=history, names=names,
                        population=population, report=report)
