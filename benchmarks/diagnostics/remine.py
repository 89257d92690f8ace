"""What would GA-TL-Mining return on a finished run's learner sets with other demonstrations?

For every seed of an ILCL run (the run folders Table I writes, ``<runs>/<task>/ilcl/<seed>/``)
and every round k = 1..K, this diagnostic mines (``ilcl.mine_round``, today's paper-budget
config of the task, warm-started with the formulas it mined for rounds 1..k-1 of the same
demonstrations, as the game does) against that round's learner set Xi_{1:k} (the
``samples.npz`` of rounds 0..k-1) twice: with the shipped demonstrations and with the task's
demonstrations as they were at an earlier commit (``git show <commit>:data/<task>/demos.npz``).
The learner sets are the run's, so only the demonstrations differ; beside them, the formula
the run itself mined in round k.  Writes
``benchmarks/diagnostics/results/remine_<task>.md``.

    python benchmarks/diagnostics/remine.py --task wiping --against 049fab2 [--runs runs/study]
                                            [--seeds 0 1 2] [--rounds 3]
"""

from __future__ import annotations

import argparse
import io
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from ilcl_lite.data import load_demos
from ilcl_lite.harness import git_commit
from ilcl_lite.ilcl import _config, mine_round
from ilcl_lite.logic import parse, pretty
from ilcl_lite.task_specs import TASKS, get_task

REPO = Path(__file__).resolve().parents[2]
RESULTS = Path(__file__).resolve().parent / "results"
# Repository paths read that other benchmark scripts write, and paths written (benchmarks/ORDER).
NEEDS: list[str] = ["runs/[quick/]study/<task>/ilcl/<seed>/"]
WRITES: list[str] = ["benchmarks/diagnostics/results/remine_<task>.md"]


def demos_at(commit: str, task: str) -> np.ndarray:
    """The demonstrations' states (N, T+1, k) of ``task`` as committed at ``commit``; a
    ValueError naming the commit if git has no such file there."""
    path = f"data/{get_task(task).name}/demos.npz"
    got = subprocess.run(["git", "show", f"{commit}:{path}"], cwd=REPO, capture_output=True)
    if got.returncode != 0:
        raise ValueError(f"--against: git has no {path} at {commit!r} "
                         f"({got.stderr.decode().strip()})")
    return np.load(io.BytesIO(got.stdout))["states"]


def learner_sets(folder: Path, rounds: int) -> list[np.ndarray]:
    """Xi_{1:k} for k = 1..rounds: the samples of rounds 0..k-1 of one seed's run folder."""
    samples = [np.load(folder / f"round_{j}" / "samples.npz")["states"] for j in range(rounds)]
    return [np.concatenate([s for s in samples[:k] if len(s)]) for k in range(1, rounds + 1)]


def remine(task: str, experts: np.ndarray, sets: list[np.ndarray], seed: int) -> list[tuple]:
    """``(formula text, Eq. (6) fitness)`` per round, warm-started like the game."""
    cfg, names = _config(None, "paper", "ilcl", task), get_task(task).feature_names
    out, earlier = [], []
    for k, learners in enumerate(sets, start=1):
        r = mine_round(cfg, task, experts, learners, seed, k, earlier=earlier)
        earlier.append(r.formula)
        out.append((pretty(r.formula, names), float(r.fitness)))
    return out


def pretty_text(text: str, task: str) -> str:
    """A formula's text in the task's feature names, printed as the tables print formulas."""
    names = get_task(task).feature_names
    return pretty(parse(text, names=names), names)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--task", default="wiping", help=f"a task ({', '.join(TASKS)})")
    ap.add_argument("--against", required=True,
                    help="the commit whose demonstrations to mine with beside today's")
    ap.add_argument("--runs", default="runs/study", help="the study's / Table I's --runs")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--rounds", type=int, default=3, help="rounds 1..K to mine again")
    args = ap.parse_args(argv)
    if args.task not in TASKS:
        ap.error(f"--task: unknown task {args.task!r} (known: {', '.join(TASKS)})")
    if args.rounds < 1:
        ap.error(f"--rounds must be >= 1, got {args.rounds}")
    folders = [Path(args.runs) / args.task / "ilcl" / str(s) for s in args.seeds]
    for f in folders:
        if not (f / f"round_{args.rounds}" / "round.json").exists():
            ap.error(f"--runs: {f} holds no finished round {args.rounds}")
    try:
        earlier = demos_at(args.against, args.task)
    except ValueError as e:
        ap.error(str(e))
    today = np.asarray(load_demos(get_task(args.task).name).states)
    t0 = time.perf_counter()
    command = "python benchmarks/diagnostics/remine.py " + " ".join(
        sys.argv[1:] if argv is None else argv)
    lines = [f"# {args.task}'s learner sets mined again with other demonstrations", "",
             f"Written by `{command.strip()}` at commit {git_commit()}. Per seed and round k: "
             f"the formula the run mined, and GA-TL-Mining (today's paper-budget config of "
             f"{args.task}, warm-started with its own rounds 1..k-1) on the run's Xi_{{1:k}} "
             f"with the demonstrations of commit {args.against} and with today's "
             f"(fingerprint {load_demos(get_task(args.task).name).fingerprint()}); "
             f"Eq. (6) fitness in brackets.", "",
             f"| seed | round | learners | the run mined | demonstrations of {args.against} | "
             f"today's demonstrations |", "|---:|---:|---:|---|---|---|"]
    for seed, folder in zip(args.seeds, folders):
        sets = learner_sets(folder, args.rounds)
        then, now = remine(args.task, earlier, sets, seed), remine(args.task, today, sets, seed)
        for k, (a, b) in enumerate(zip(then, now), start=1):
            run = json.loads((folder / f"round_{k}" / "round.json").read_text())
            ran = pretty_text(run["formula"], args.task)
            print(f"seed {seed} round {k}: {args.against} {a[0]} ({a[1]:.3f}) | today {b[0]} "
                  f"({b[1]:.3f})", flush=True)
            lines.append(f"| {seed} | {k} | {len(sets[k - 1])} | `{ran}` | `{a[0]}` "
                         f"({a[1]:.3f}) | `{b[0]}` ({b[1]:.3f}) |")
    lines += ["", f"{time.perf_counter() - t0:.0f} s."]
    RESULTS.mkdir(parents=True, exist_ok=True)
    path = RESULTS / f"remine_{args.task}.md"
    path.write_text("\n".join(lines) + "\n")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
