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
simplified (same fitness, smaller tree). Mining stops when the tree ranked first by Eq. (9)
accepts every expert and rejects every learner trajectory, or after ``max_generations``
offspring generations (the paper's cap: 5, 4 for wiping).

Choices the paper leaves open, pinned here: population size N = N_B + N_R with N_R = 200;
N_p = 64 parents; tournaments of 3; the ``n_elite`` = 8 best trees survive unchanged into
the next generation (the other N - 8 are offspring); zeta = 0.01; trees of at most 15 nodes.
``benchmarks/diagnostics/size_penalty.py`` measures what this zeta costs on Navigation-GT1:
conjoining GT's ``G pR_dist > 0.2`` to the mined formula raises Eq. (6) in half of the rounds
2-5, but by so little that it would win Eq. (9) only at zeta < 0.0004; at zeta 0.003 or 0.001
round 3 returns other band and timing formulas, not GT.  The returned formula is the tree of highest
*regularised* fitness (Eq. 9) in the last generation (ties: higher Eq. 6 fitness, then the
smaller tree, then the earlier one), the same ranking that picks parents and elites.
Returning the highest Eq. (6) fitness instead undoes the paper's "penalizing large tree
sizes, encouraging the discovery of simpler constraints": on Navigation-GT1 round 2 it
returned the 6-node artefact
``(pG_dist > 0.0596 & X pR_dist > 0.258) U pB_dist > 0.749`` (fitness 1.0) over the 3-node
``pB_dist > 0.27 U pG_dist < 0.06`` (fitness 0.985, the GT constraint's own fitness there).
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
from .fitness import regularized_fitness
from .operators import (basis_trees, crossover, mutation_a, mutation_r, random_tree, shape_key,
                        temporally_consistent)
from .thresholds import FitResult, MiningData, fit_shape

__all__ = ["MiningConfig", "MiningResult", "Generation", "mine"]
logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class MiningConfig:
    """Hyper-parameters of GA-TL-Mining; defaults follow the paper where it gives values."""

    max_generations: int = 5
    """Offspring generations after the initial population (paper: 5; 4 for wiping)."""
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
    max_size: int = 15
    """Largest tree (node count) offspring may have."""
    expert_margin: float = 1e-6
    """Robustness every expert keeps at the fitted thresholds, as a fraction of each feature's
    data range (the paper's rho > 0 is the default, up to rounding)."""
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
    exact_size: int = 0
    """Opt-in exact search (``enumeration.py``): fit every shape of at most this many nodes
    (cheapest first, up to the first size with a perfect separator) and let the best of them,
    fitness > 0, replace up to ``n_random`` random trees of the initial population; its
    evaluations and seconds count in the history. 0: off (the paper's initial population)."""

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
        if not 0 < self.expert_margin < 0.5:
            raise ValueError(f"MiningConfig.expert_margin must be in (0, 0.5), got "
                             f"{self.expert_margin}")
        if not 0 <= self.random_stop <= 1:
            raise ValueError(f"MiningConfig.random_stop must be in [0, 1], got {self.random_stop}")
        if self.basis_dims is not None and self.basis_dims < 1:
            raise ValueError(f"MiningConfig.basis_dims must be >= 1 or None, got {self.basis_dims}")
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

    @property
    def text(self) -> str:
        """The formula as parseable text with the feature names."""
        return to_text(self.formula, self.names)

    @property
    def evaluations(self) -> int:
        return self.history[-1].evaluations

    def __str__(self) -> str:
        return f"{pretty(self.formula, self.names)}  (fitness {self.fitness:.3f})"


# ------------------------------------------------------------------------------------------
# fitting a batch of trees, in this process or in workers
# ------------------------------------------------------------------------------------------
_WORKER: dict = {}


def _worker_init(experts, learners, config: MiningConfig, seed: int) -> None:
    _WORKER.update(data=MiningData(experts, learners, config.expert_margin), config=config,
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
        self.data = MiningData(experts, learners, config.expert_margin)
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
        exact = exact_search(fitter.fit, dims, config.exact_size) if config.exact_size else []
        best = [shape for shape, result in exact if result.fitness > 0]
        population = _initial_population(dims, seed_formulas, config, rng, best)
        seen = {shape_key(phi) for phi in population} | {shape for shape, _ in exact}
        results = _unique(fitter.fit(population))
        history: list[Generation] = []
        bar = tqdm(total=config.max_generations + 1, desc="GA-TL-Mining",
                   disable=not config.progress, leave=False)
        for generation in range(config.max_generations + 1):
            fitnesses = np.array([r.fitness for r in results])
            sizes = np.array([r.formula.size for r in results])
            regularized = regularized_fitness(fitnesses, sizes, config.zeta)       # Eq. (9)
            order = sorted(range(len(results)),
                           key=lambda i: (-regularized[i], -fitnesses[i], sizes[i], i))
            selected = results[order[0]]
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
            if selected.fitness >= 1.0 or generation == config.max_generations:
                break
            parents = [results[i].formula for i in order[:config.n_parents]]
            parent_scores = regularized[order[:config.n_parents]]
            elite = [results[i] for i in order[:config.n_elite]]
            children = _offspring(parents, parent_scores, len(results) - len(elite), seen, dims,
                                  config, rng)
            results = _unique(elite + fitter.fit(children))
        bar.close()
    finally:
        fitter.close()
    population = [results[i] for i in order]
    return MiningResult(formula=selected.formula, fitness=float(selected.fitness), history=history,
                        names=names, population=population)
