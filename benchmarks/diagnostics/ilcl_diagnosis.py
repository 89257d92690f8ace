"""Which part of GT the ILCL runs on Navigation-GT1 violate, round by round and after transfer.

Reads the finished runs of ``benchmarks/ilcl_navigation.py`` (``runs/<task>/<seed>/``; nothing is
trained) and splits GT1 into its top-level conjuncts (``G pR_dist > 0.2`` and the until):

- per round of the game: the share of the round's learner samples (the trajectories the next
  mining sees) that violate GT and each conjunct, and on the mining set Xi_{1:k} of the round the
  Eq. (6) fitness of GT next to that of the mined formula -- a mined fitness above GT's means the
  formula separates the learners by more than the constraint;
- per test environment: ``--n-eval`` fresh episodes of the saved transfer policy, with the share
  violating GT, each conjunct, and the policy's own learned formula.

With ``--replay-round K --margins M ...`` it also mines round K again on the run's saved Xi_{1:K}
(the run's seed formulas and mining seed) with each expert margin M (fraction of a feature's
range; the game ships ``ilcl.EXPERT_MARGIN``): does a tighter or looser margin change what
round K finds?  ``--populations N ...`` does the same with N random trees in the initial
population (``MiningConfig.n_random``) at the run's margin: is a formula the run missed, of
higher Eq. (6) fitness, within reach of a larger search?

Prints the tables and writes them to ``benchmarks/diagnostics/results/ilcl_diagnosis.md``.

    python benchmarks/diagnostics/ilcl_diagnosis.py [--seeds 0 1 2] [--budget paper] [--n-eval 200]
        [--replay-round 3 --margins 0.01 0.001 1e-6 --populations 800]
"""

from __future__ import annotations

import argparse
import json
from dataclasses import replace
from pathlib import Path

import numpy as np

from ilcl_lite.cli import default_out
from ilcl_lite.data import load_demos
from ilcl_lite.ilcl import EXPERT_MARGIN, ILCLConfig, load_result, mine_round
from ilcl_lite.logic import robustness
from ilcl_lite.logic.syntax import And
from ilcl_lite.logic.text import parse, pretty
from ilcl_lite.mining.fitness import fitness
from ilcl_lite.rl.sac_lagrangian import Policy
from ilcl_lite.task_specs import get_task

TASK = "navigation-gt1"
RESULTS = Path(__file__).resolve().parent / "results" / "ilcl_diagnosis.md"
# Repository paths read that other benchmark scripts write, and paths written (benchmarks/ORDER).
NEEDS: list[str] = ["runs/[quick/]navigation-gt1/<seed>/"]
WRITES: list[str] = ["benchmarks/diagnostics/results/ilcl_diagnosis.md"]


def conjuncts(phi):
    """The top-level conjuncts of ``phi`` (``[phi]`` if it is not a conjunction)."""
    return conjuncts(phi.left) + conjuncts(phi.right) if isinstance(phi, And) else [phi]


def violated(phi, states) -> np.ndarray:
    """(N,) bool: the trajectories (N, T+1, k) that violate ``phi`` (rho <= 0)."""
    return np.atleast_1d(robustness(phi, states)) <= 0


def game_rounds(run: Path, gt, parts, demos, names):
    """One dict per finished round of the run folder ``run``: ``k``, ``formula``, ``shares``
    (% of the round's learner samples violating GT, then each conjunct in ``parts``) and, for
    k >= 1, ``fitness`` = Eq. (6) of (GT, the mined formula) on the round's Xi_{1:k}; and the
    per-round learner samples (states (N_k, T+1, k))."""
    expert_rho = robustness(gt, demos)
    rows, learner = [], []                                        # learner: Xi_{1:k}
    for d in sorted(run.glob("round_*"), key=lambda p: int(p.name.split("_")[1])):
        info = json.loads((d / "round.json").read_text())
        phi = parse(info["formula"], names)
        fits = None
        if learner:                                               # round k >= 1 mined on Xi_{1:k}
            xi = np.concatenate(learner)
            fits = (float(fitness(expert_rho, robustness(gt, xi))),
                    float(fitness(robustness(phi, demos), robustness(phi, xi))))
        samples = np.load(d / "samples.npz")["states"]
        learner.append(samples)
        rows.append({"k": info["k"], "formula": phi, "fitness": fits,
                     "shares": [100 * violated(p, samples).mean() for p in [gt, *parts]]})
    return rows, learner


def require_runs(ap, seeds: list[int], budget: str, record: str) -> list[Path]:
    """The run folders ``runs/[quick/]<task>/<seed>`` of ``seeds``; if one lacks ``record``
    (``run.json``: rounds; ``result.json``: finished), exit 2 naming the ILCL run to make."""
    runs = [default_out(TASK, seed, budget) for seed in seeds]
    for seed, run in zip(seeds, runs):
        if not (run / record).exists():
            ap.exit(2, f"error: no {run / record}: make the ILCL run first with `python "
                       f"benchmarks/ilcl_navigation.py --budget {budget} --seeds {seed}`\n")
    return runs


def replay_mining(result, k: int, demos, learner, mining):
    """Round ``k`` of the run ``result`` mined again (``ilcl.mine_round``) with the
    ``MiningConfig`` ``mining``; ``learner``: the run's per-round learner samples."""
    if not 1 <= k < len(learner):
        raise SystemExit(f"no round {k} to replay (rounds 1..{len(learner) - 1})")
    cfg = replace(result.config, mining=mining)
    return mine_round(cfg, TASK, demos, np.concatenate(learner[:k]), result.seed, k,
                      [r.formula for r in result.rounds[1:k]])


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--budget", default="paper", choices=("quick", "paper"))
    ap.add_argument("--n-eval", type=int, default=200, help="episodes per test environment")
    ap.add_argument("--replay-round", type=int,
                    help="mine this round again (see --margins, --populations)")
    ap.add_argument("--margins", type=float, nargs="+", default=[],
                    help="expert margins of the replayed mining")
    ap.add_argument("--populations", type=int, nargs="+", default=[],
                    help="random trees (n_random) of the replayed mining, at the run's margin")
    args = ap.parse_args()
    replaying = bool(args.margins or args.populations)
    if (args.replay_round is None) == replaying or (args.replay_round or 1) < 1:
        ap.error("--replay-round K (K >= 1) goes with --margins and/or --populations")
    runs = require_runs(ap, args.seeds, args.budget, "result.json")
    spec = get_task(TASK)
    names, gt = spec.feature_names, spec.gt_formula()
    parts = conjuncts(gt)
    heads = [f"`{pretty(p, names)}`" for p in parts]
    demos = load_demos(TASK).states
    rounds = ["| seed | round | formula | violate GT | " + " | ".join(f"violate {h}" for h in heads)
              + " | Eq. 6 fitness of GT / mined, on Xi_1:k |",
              "|---:|---:|---|---:|" + "---:|" * len(parts) + "---|"]
    tests = ["| seed | env | VR (GT) | " + " | ".join(heads) + " | own formula |",
             "|---:|---:|---:|" + "---:|" * len(parts) + "---:|"]
    replays = ["| seed | margin | random trees | formula | Eq. 6 fitness |",
               "|---:|---:|---:|---|---:|"]
    totals = []
    for seed, run in zip(args.seeds, runs):
        game, learner = game_rounds(run, gt, parts, demos, names)
        for r in game:
            fits = "--" if r["fitness"] is None else "{:.3f} / {:.3f}".format(*r["fitness"])
            rounds.append(f"| {seed} | {r['k']} | `{pretty(r['formula'], names)}` | "
                          + " | ".join(f"{s:.1f}" for s in r["shares"]) + f" | {fits} |")
        result = load_result(run) if replaying else None
        changes = ([{"expert_margin": m} for m in args.margins]
                   + [{"n_random": n} for n in args.populations])
        for change in changes:
            mining = replace(result.config.mining, **change)
            res = replay_mining(result, args.replay_round, demos, learner, mining)
            replays.append(f"| {seed} | {mining.expert_margin:g} | {mining.n_random} | "
                           f"`{pretty(res.formula, names)}` | {res.fitness:.3f} |")
        for rec in sorted((run / "transfer").glob("test_*.pt"),
                          key=lambda p: int(p.stem.split("_")[1])):
            policy = Policy.load(rec)
            states = policy.sample(args.n_eval, seed=7).states
            shares = [100 * violated(p, states).mean() for p in [gt, *parts, policy.phi]]
            totals.append(shares)
            tests.append(f"| {seed} | {rec.stem.split('_')[1]} | "
                         + " | ".join(f"{s:.1f}" for s in shares) + " |")
    mean = np.mean(totals, axis=0)
    tests.append("| mean | | " + " | ".join(f"**{s:.1f}**" for s in mean) + " |")
    lines = [f"# Which part of GT the ILCL runs on {TASK} violate", "",
             f"Written by `python benchmarks/diagnostics/ilcl_diagnosis.py --seeds "
             f"{' '.join(map(str, args.seeds))} --budget {args.budget} --n-eval {args.n_eval}"
             + (f" --replay-round {args.replay_round}" if replaying else "")
             + "".join(f" --{flag} " + " ".join(f"{v:g}" for v in values)
                       for flag, values in (("margins", args.margins),
                                            ("populations", args.populations)) if values)
             + "` from the runs of `benchmarks/ilcl_navigation.py`. Shares in % of trajectories.",
             "",
             "## The rounds of the game", "",
             "Each round's learner samples (what the next round's mining sees).", "", *rounds, "",
             "## After transfer", "",
             f"{args.n_eval} episodes of each saved transfer policy in its test environment.", "",
             *tests, ""]
    if replaying:
        lines += [f"## Round {args.replay_round} mined again with other expert margins or "
                  f"population sizes", "",
                  f"The shipped margin is {EXPERT_MARGIN:g} and the shipped population "
                  f"{ILCLConfig().mining.n_random} random trees; the same seed formulas and "
                  f"mining seed as the run.", "", *replays, ""]
    text = "\n".join(lines)
    print(text)
    RESULTS.write_text(text)
    print(f"wrote {RESULTS}")


if __name__ == "__main__":
    main()
