"""Can GT win GA-TL-Mining's Eq. (9) on a run's learner sets?  Fitness against tree size.

Eq. (9) ranks a tree by ``F - zeta * Fbar * (|V| - 2)^2`` (``mining.fitness``), ``Fbar`` the
population's mean Eq. (6) fitness.  For every seed of an ILCL run (the run folders Table I
writes, ``<runs>/<task>/ilcl/<seed>/``) and every round k >= 2, this diagnostic scores on that
round's learner set Xi_{1:k} (the ``samples.npz`` of rounds 0..k-1) and the shipped
demonstrations: the formula the round mined, GT and the paper's Table I formula
(``table1.PAPER``).  Per formula: its node count ``|V|``, its Eq. (6) fitness, and against the
mined one the *break-even Fbar*: the population mean below which the larger formula would rank
first in Eq. (9), ``(F_big - F_mined) / (zeta ((|V_big| - 2)^2 - (|V_mined| - 2)^2))`` (none
when the larger formula's fitness is not higher).  ``size_penalty.py`` asks the same of the
older ``ilcl_navigation.py`` runs by re-mining each round for its Fbar; this one re-mines
nothing and reads Table I's run folders of any task.  Writes
``benchmarks/diagnostics/results/size_tradeoff_<task>.md``.

    python benchmarks/diagnostics/size_tradeoff.py --task navigation-gt2 [--runs runs/study]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from table1 import PAPER  # noqa: E402

from ilcl_lite.data import load_demos  # noqa: E402
from ilcl_lite.harness import git_commit  # noqa: E402
from ilcl_lite.ilcl import ILCLConfig  # noqa: E402
from ilcl_lite.logic import parse, pretty, robustness  # noqa: E402
from ilcl_lite.mining.fitness import fitness  # noqa: E402
from ilcl_lite.task_specs import TASKS, get_task  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results"
# Repository paths read that other benchmark scripts write, and paths written (benchmarks/ORDER).
NEEDS: list[str] = ["runs/[quick/]study/<task>/ilcl/<seed>/"]
WRITES: list[str] = ["benchmarks/diagnostics/results/size_tradeoff_<task>.md"]


def break_even(f_big: float, size_big: int, f_small: float, size_small: int,
               zeta: float) -> float | None:
    """The population mean Fbar below which the bigger tree ranks first in Eq. (9), or None
    if it never does (its fitness is not higher, or it is not bigger)."""
    grow = (size_big - 2) ** 2 - (size_small - 2) ** 2
    if f_big <= f_small or grow <= 0:
        return None
    return (f_big - f_small) / (zeta * grow)


def rows_of(task: str, folder: Path, zeta: float) -> list[dict]:
    """Per round k >= 2 of one seed's run folder: the mined formula, GT and the paper's."""
    spec = get_task(task)
    names = spec.feature_names
    experts = np.asarray(load_demos(spec.name).states)
    out = []
    samples = [np.load(folder / f"round_{j}" / "samples.npz")["states"] for j in range(2)]
    k = 2
    while (folder / f"round_{k}" / "round.json").exists():
        learners = np.concatenate(samples)                            # Xi_{1:k}
        mined = json.loads((folder / f"round_{k}" / "round.json").read_text())["formula"]
        scored = {}
        for name, text in (("mined", mined), ("GT", spec.gt_constraint),
                           ("paper", PAPER[task]["formula"])):
            phi = parse(text, names=names)
            f = float(fitness(robustness(phi, experts), robustness(phi, learners)))
            scored[name] = {"formula": pretty(phi, names), "size": phi.size, "F": f}
        m = scored["mined"]
        for name in ("GT", "paper"):
            s = scored[name]
            s["break_even"] = break_even(s["F"], s["size"], m["F"], m["size"], zeta)
        out.append({"round": k, "learners": len(learners), **scored})
        k += 1
        if (folder / f"round_{k}" / "round.json").exists():       # Xi_{1:k+1} adds round k's
            samples.append(np.load(folder / f"round_{k - 1}" / "samples.npz")["states"])
    return out


def _be(x: float | None) -> str:
    return "none" if x is None else f"{x:.3f}"


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--task", default="navigation-gt2", help=f"a task ({', '.join(TASKS)})")
    ap.add_argument("--runs", default="runs/study", help="the study's / Table I's --runs")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    args = ap.parse_args(argv)
    if args.task not in TASKS:
        ap.error(f"--task: unknown task {args.task!r} (known: {', '.join(TASKS)})")
    folders = [Path(args.runs) / args.task / "ilcl" / str(s) for s in args.seeds]
    for f in folders:
        if not (f / "round_2" / "round.json").exists():
            ap.error(f"--runs: {f} holds no finished round 2")
    t0 = time.perf_counter()
    zeta = ILCLConfig().mining.zeta
    spec = get_task(args.task)
    command = "python benchmarks/diagnostics/size_tradeoff.py " + " ".join(
        sys.argv[1:] if argv is None else argv)
    lines = [f"# Fitness against tree size on {args.task}'s learner sets", "",
             f"Written by `{command.strip()}` at commit {git_commit()}; zeta = {zeta:g} "
             "(`ILCLConfig().mining.zeta`). Per seed and round k: Eq. (6) fitness F on Xi_{1:k} "
             "and the shipped demonstrations, node count |V|, and the break-even population "
             "mean Fbar below which GT (or the paper's Table I formula) would outrank the "
             "mined formula in Eq. (9), whose penalty is zeta Fbar (|V| - 2)^2.", "",
             f"GT: `{spec.gt_constraint}`; paper: `{PAPER[args.task]['formula']}`.", "",
             "| seed | round | learners | mined | size | F | GT size | GT F | GT break-even Fbar "
             "| paper size | paper F | paper break-even Fbar |",
             "|---:|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for seed, folder in zip(args.seeds, folders):
        for r in rows_of(args.task, folder, zeta):
            m, g, p = r["mined"], r["GT"], r["paper"]
            print(f"seed {seed} round {r['round']}: mined F {m['F']:.3f} (|V| {m['size']}) "
                  f"GT F {g['F']:.3f} (|V| {g['size']}, break-even {_be(g['break_even'])}) "
                  f"paper F {p['F']:.3f} (|V| {p['size']}, {_be(p['break_even'])})", flush=True)
            lines.append(f"| {seed} | {r['round']} | {r['learners']} | `{m['formula']}` | "
                         f"{m['size']} | {m['F']:.3f} | {g['size']} | {g['F']:.3f} | "
                         f"{_be(g['break_even'])} | {p['size']} | {p['F']:.3f} | "
                         f"{_be(p['break_even'])} |")
    lines += ["", f"{time.perf_counter() - t0:.0f} s."]
    path = RESULTS / f"size_tradeoff_{args.task}.md"
    path.write_text("\n".join(lines) + "\n")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
