"""GA-TL-Mining: template-free genetic search for pTLTL constraints (paper IV-B)."""

from .enumeration import enumerate_shapes, exact_search, fit_shapes
from .fitness import fitness, regularized_fitness
from .ga import Generation, MiningConfig, MiningResult, SearchReport, mine
from .operators import (basis_trees, crossover, mutation_a, mutation_r, random_tree, shape_key,
                        temporally_consistent)
from .signatures import signature_search
from .thresholds import (FitResult, MiningData, fit_dual_annealing, fit_monotone, fit_thresholds,
                         readable_thresholds)

__all__ = [
    "mine", "MiningConfig", "MiningResult", "SearchReport", "Generation",
    "fitness", "regularized_fitness",
    "MiningData", "FitResult", "fit_thresholds", "fit_monotone", "fit_dual_annealing",
    "basis_trees", "random_tree", "crossover", "mutation_r", "mutation_a", "shape_key",
    "temporally_consistent", "enumerate_shapes", "exact_search", "fit_shapes",
    "signature_search", "readable_thresholds",
]
