"""Fig. 5 / Fig. 6 (issue 26): every method on every task, train and test, and the paper's
claims checked; what ``make bench`` runs of ``python -m ilcl_lite study`` (``ilcl_lite.study``).

    python benchmarks/study.py [--budget paper] [--workers 2] [--tasks all] [--methods all]
                               [--seeds 0 1 2] [--set [METHOD:]KEY=VALUE ...] [--dry-run]

runs ``python -m ilcl_lite study`` with these flags (cells under ``runs/study/``, resumable:
finished cells are loaded) and then ``python -m ilcl_lite study collect``, which writes
``benchmarks/results/fig5.md`` / ``.json`` / ``.png`` and ``fig6.png`` (and each cell's
``run.json`` / ``result.json`` in ``benchmarks/results/study_cells/``).  The paper budget takes
hundreds of core-hours (``--dry-run`` estimates them); the quick budget's cells go to
``runs/quick/study/`` and are never collected into ``benchmarks/results`` (a quick collect
writes where ``python -m ilcl_lite study collect --results-dir`` says).
"""

from __future__ import annotations

import argparse
import sys

from ilcl_lite.cli import main as cli

# Repository paths read that other benchmark scripts write, and paths written (benchmarks/ORDER).
NEEDS: list[str] = []
WRITES: list[str] = ["benchmarks/results/fig5.md", "benchmarks/results/fig5.json",
                     "benchmarks/results/fig5.png", "benchmarks/results/fig6.png",
                     "benchmarks/results/fig5_curves.png", "benchmarks/results/study_cells",
                     "runs/study/<task>/<method>/<seed>/"]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--budget", default="paper", choices=("quick", "paper"))
    ap.add_argument("--workers", default="2")
    ap.add_argument("--tasks", default="all")
    ap.add_argument("--methods", default="all")
    ap.add_argument("--seeds", nargs="+", default=["0", "1", "2"])
    ap.add_argument("--set", action="append", default=[], metavar="[METHOD:]KEY=VALUE")
    ap.add_argument("--dry-run", action="store_true")
    args = ap.parse_args(argv)
    run = ["study", "--budget", args.budget, "--workers", args.workers, "--tasks", args.tasks,
           "--methods", args.methods, "--seeds", *args.seeds,
           *[x for item in args.set for x in ("--set", item)],
           *(["--dry-run"] if args.dry_run else [])]
    code = cli(run)
    if code == 2 or args.dry_run or args.budget != "paper":   # bad flags, nothing to collect
        return code
    return cli(["study", "collect", "--out", "runs/study"]) or code   # failed jobs: code 1


if __name__ == "__main__":
    sys.exit(main())
