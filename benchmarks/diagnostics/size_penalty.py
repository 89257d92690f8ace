"""Why the mined constraints leave out GT's red conjunct: Eq. (9)'s size penalty, per round.

Reads the finished runs of ``benchmarks/ilcl_navigation.py`` (``runs/<task>/<seed>/``, rounds
only; nothing is trained).  For every round k >= 1 on its mining set Xi_{1:k}:

- mines the round again with the run's own config and seeds (``ilcl_diagnosis.replay_mining``;
  the table says whether that reproduces the run's formula) for the last generation's mean
  Eq. (6) fitness ``F_bar``, the scale of Eq. (9)'s penalty ``zeta * F_bar * (|V(phi)| - 2)^2``;
- scores GT, the mined formula and the mined formula with each GT conjunct conjoined
  (``mined & c``) by Eq. (6) and by Eq. (9) (that ``F_bar``, the run's ``zeta``);
- says for which zeta a formula would outrank the mined one under Eq. (9): a larger tree with a
  higher Eq. (6) fitness wins only below ``zeta* = (F - F_mined) / (F_bar ((|V| - 2)^2 -
  (|V_mined| - 2)^2))``.

With ``--replay-round K --zetas Z ...`` it also mines round K again at each zeta: what does the
GA return when the penalty is lighter?

Prints the tables and writes ``benchmarks/diagnostics/results/size_penalty.md``.

    python benchmarks/diagnostics/size_penalty.py [--seeds 0 1 2] [--budget paper]
        [--replay-round 3 --zetas 0.005 0.003 0.001 0]
"""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path

import numpy as np

from ilcl_diagnosis import TASK, conjuncts, replay_mining, require_runs
from ilcl_lite.data import load_demos
from ilcl_lite.ilcl import load_result
from ilcl_lite.logic import robustness
from ilcl_lite.logic.syntax import And
from ilcl_lite.logic.text import pretty
from ilcl_lite.mining.fitness import fitness, regularized_fitness
from ilcl_lite.task_specs import get_task

RESULTS = Path(__file__).resolve().parent / "results" / "size_penalty.md"
# Repository paths read that other benchmark scripts write, and paths written (benchmarks/ORDER).
NEEDS: list[str] = ["runs/[quick/]navigation-gt1/<seed>/"]
WRITES: list[str] = ["benchmarks/diagnostics/results/size_penalty.md"]


def scores(phis, demos, xi, zeta: float, mean_fitness: float) -> tuple[np.ndarray, np.ndarray]:
    """Eq. (6) and Eq. (9) scores (P,) of the formulas ``phis`` on demos (N_E, T+1, k) and the
    learner set xi (N_L, T+1, k), Eq. (9) scaled by the population's ``mean_fitness``."""
    f5 = np.array([float(fitness(robustness(p, demos), robustness(p, xi))) for p in phis])
    sizes = np.array([p.size for p in phis])
    return f5, regularized_fitness(f5, sizes, zeta, mean=mean_fitness)


def outranks(f: float, size: int, f_mined: float, size_mined: int,
             mean_fitness: float) -> tuple[str, float]:
    """For which zeta Eq. (9) ranks (f, size) strictly above the mined (f_mined, size_mined):
    ``("below", zeta*)``, ``("above", zeta*)``, ``("always", nan)`` or ``("never", nan)``."""
    d_pen = mean_fitness * ((size - 2) ** 2 - (size_mined - 2) ** 2)
    d_fit = f - f_mined
    if d_pen == 0:
        return ("always" if d_fit > 0 else "never"), np.nan
    bound = d_fit / d_pen
    if d_pen > 0:                                 # a larger tree: only below zeta*
        return ("below", bound) if d_fit > 0 else ("never", np.nan)
    return ("always", np.nan) if d_fit >= 0 else ("above", bound)


def describe(relation: str, bound: float) -> str:
    """``outranks``' answer as table text."""
    return {"below": f"zeta < {bound:.2g}", "above": f"zeta > {bound:.2g}",
            "always": "every zeta", "never": "no zeta"}[relation]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--budget", default="paper", choices=("quick", "paper"))
    ap.add_argument("--replay-round", type=int, help="mine this round again at each --zetas")
    ap.add_argument("--zetas", type=float, nargs="+", default=[],
                    help="Eq. (9) penalty weights of the replayed mining")
    args = ap.parse_args()
    if (args.replay_round is None) != (not args.zetas) or (args.replay_round or 1) < 1:
        ap.error("--replay-round K (K >= 1) goes with --zetas")
    runs = require_runs(ap, args.seeds, args.budget, "run.json")
    spec = get_task(TASK)
    names, gt = spec.feature_names, spec.gt_formula()
    demos = load_demos(TASK).states
    rows = ["| seed | round | formula | nodes | Eq. 6 | Eq. 9 | outranks the mined one at |",
            "|---:|---:|---|---:|---:|---:|---|"]
    notes = ["| seed | round | F_bar | zeta | the replay reproduces the run's formula |",
             "|---:|---:|---:|---:|---|"]
    replays = ["| seed | zeta | formula | nodes | Eq. 6 |", "|---:|---:|---|---:|---:|"]
    for seed, run in zip(args.seeds, runs):
        result = load_result(run)
        mining = result.config.mining
        learner = [np.load(run / f"round_{r.k}" / "samples.npz")["states"]
                   for r in result.rounds]
        for r in result.rounds[1:]:
            k, mined = r.k, r.formula
            res = replay_mining(result, k, demos, learner, mining)
            f_bar = res.history[-1].mean_fitness
            same = pretty(res.formula, names) == pretty(mined, names)
            notes.append(f"| {seed} | {k} | {f_bar:.3f} | {mining.zeta:g} | "
                         f"{'yes' if same else 'no: ' + pretty(res.formula, names)} |")
            phis = [mined, gt, *(And(mined, c) for c in conjuncts(gt))]
            labels = ["mined", "GT", *(f"mined ∧ GT's conjunct {i + 1}"
                                       for i in range(len(phis) - 2))]
            f5, f7 = scores(phis, demos, np.concatenate(learner[:k]), mining.zeta, f_bar)
            for i, (label, phi) in enumerate(zip(labels, phis)):
                when = describe(*outranks(f5[i], phi.size, f5[0], mined.size, f_bar)) \
                    if i else "--"
                rows.append(f"| {seed} | {k} | {label}: `{pretty(phi, names)}` | {phi.size} | "
                            f"{f5[i]:.3f} | {f7[i]:.3f} | {when} |")
        for z in args.zetas:
            res = replay_mining(result, args.replay_round, demos, learner, replace(mining, zeta=z))
            replays.append(f"| {seed} | {z:g} | `{pretty(res.formula, names)}` | "
                           f"{res.formula.size} | {res.fitness:.3f} |")
    lines = [f"# Eq. (9)'s size penalty on the ILCL rounds of {TASK}", "",
             f"Written by `python benchmarks/diagnostics/size_penalty.py --seeds "
             f"{' '.join(map(str, args.seeds))} --budget {args.budget}"
             + (f" --replay-round {args.replay_round} --zetas "
                + " ".join(f"{z:g}" for z in args.zetas) if args.zetas else "")
             + "` from the runs of `benchmarks/ilcl_navigation.py`. Eq. 6 and Eq. 9 on the "
             "round's mining set Xi_1:k; Eq. 9 with the replayed last generation's mean "
             "fitness F_bar.", "", *rows, "", "## The replays", "", *notes, ""]
    if args.zetas:
        lines += [f"## Round {args.replay_round} mined again at other zeta", "",
                  f"The run's own seeds and seed formulas; the shipped zeta is {mining.zeta:g}.",
                  "", *replays, ""]
    text = "\n".join(lines)
    print(text)
    RESULTS.write_text(text)
    print(f"wrote {RESULTS}")


if __name__ == "__main__":
    main()
