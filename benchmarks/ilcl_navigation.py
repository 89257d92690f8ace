"""ILCL on Navigation-GT1: the acceptance run of the two-player game (paper budget, 3 seeds).

For each seed: ``ilcl.learn`` at the budget (rounds resume from ``runs/<task>/<seed>/``, so an
interrupted benchmark continues where it stopped), then the transfer of the selected constraint
to the test environments (fresh Logic-CRL policies, also resumable per environment), then
``result.json`` (``_ilcl.seed_record``).  Prints one line per seed and the means, and writes the
table to ``benchmarks/results/ilcl_navigation.md``.  Targets (issue "ILCL end to end"): mean
train VR <= 10% and REW >= 0.8; test VR <= 20%.  ``table1.py`` runs all four tasks.

    python benchmarks/ilcl_navigation.py [--seeds 0 1 2] [--budget paper] [--variants K]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from _ilcl import cell, commit, rounds_table, seed_record, transfer_table

from ilcl_lite.ilcl import ORACLE_LABEL
from ilcl_lite.task_specs import get_task

TASK = "navigation-gt1"
RESULTS = Path(__file__).resolve().parent / "results" / "ilcl_navigation.md"
# Repository paths read that other benchmark scripts write, and paths written (benchmarks/ORDER).
NEEDS: list[str] = []
WRITES: list[str] = ["benchmarks/results/ilcl_navigation.md", "runs/[quick/]navigation-gt1/<seed>/"]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--budget", default="paper", choices=("quick", "paper"))
    ap.add_argument("--variants", type=int, help="test environments (default: the budget's)")
    args = ap.parse_args()
    rows = []
    for seed in args.seeds:
        r = seed_record(TASK, seed, args.budget, args.variants)
        rows.append(r)
        s, o = r["selected"], r["oracle"]
        print(f"seed {seed}: {s['formula_unicode']}  (round {s['round']})  train VR "
              f"{s['train']['vr']:.1f}% REW {s['train']['rew']:.3f} TR {s['train']['tr']:.4f} | "
              f"test VR {s['test']['vr']:.1f}% REW {s['test']['rew']:.3f} TR "
              f"{s['test']['tr']:.4f} ({len(r['test_per_env'])} envs) | {r['wall_s'] / 60:.1f} "
              f"min | {ORACLE_LABEL}: {o['formula_unicode']} (round {o['round']}) VR "
              f"{o['train']['vr']:.1f}% REW {o['train']['rew']:.3f}", flush=True)
    train_vr = np.mean([r["selected"]["train"]["vr"] for r in rows])
    train_rew = np.mean([r["selected"]["train"]["rew"] for r in rows])
    test_vr = np.mean([r["selected"]["test"]["vr"] for r in rows])
    verdict = (f"mean train VR {train_vr:.1f}% (target <= 10%), REW {train_rew:.3f} (>= 0.8), "
               f"test VR {test_vr:.1f}% (<= 20%): "
               + ("targets met" if train_vr <= 10 and train_rew >= 0.8 and test_vr <= 20
                  else "targets NOT met"))
    print(verdict)
    first = rows[0]
    lines = [f"# ILCL on {TASK} ({args.budget} budget)", "",
             f"Written by `python benchmarks/ilcl_navigation.py {' '.join(sys.argv[1:])}` at "
             f"commit {commit()}; GT: `{get_task(TASK).gt_constraint}`. Train: "
             f"{first['selected']['train']['n']} deterministic episodes of the selected policy; "
             f"test: a fresh Logic-CRL policy per novel environment, "
             f"{len(first['test_per_env'])} environments, mean over them. Wall time: rounds + "
             f"transfer trainings (2 shared CPU cores).", "",
             "| seed | learned constraint (Eq. 13) | round | train VR % | train REW | train TR | "
             f"test VR % | test REW | test TR | {ORACLE_LABEL} | round | VR % | REW | wall min |",
             "|---:|---|---:|---:|---:|---:|---:|---:|---:|---|---:|---:|---:|---:|"]
    for r in rows:
        s, o = r["selected"], r["oracle"]
        tm, te = s["train"], s["test"]
        lines.append(f"| {r['seed']} | {cell(s['formula_unicode'])} | {s['round']} | "
                     f"{tm['vr']:.1f} | {tm['rew']:.3f} | {tm['tr']:.4f} | {te['vr']:.1f} | "
                     f"{te['rew']:.3f} | {te['tr']:.4f} | {cell(o['formula_unicode'])} | "
                     f"{o['round']} | {o['train']['vr']:.1f} | {o['train']['rew']:.3f} | "
                     f"{r['wall_s'] / 60:.1f} |")
    lines += ["", verdict, "", "## Transfer per test environment", "", *transfer_table(rows),
              "", "## The rounds of the game", "", *rounds_table(rows), ""]
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text("\n".join(lines))
    print(f"wrote {RESULTS}")


if __name__ == "__main__":
    main()
