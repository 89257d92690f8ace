"""ILCL on Navigation-GT1: the acceptance run of the two-player game (paper budget, 3 seeds).

For each seed: ``ilcl.learn`` at the budget (rounds resume from ``runs/<task>/<seed>/``, so an
interrupted benchmark continues where it stopped), then the transfer of the selected constraint
to the test environments (fresh Logic-CRL policies, also resumable per environment), then
``result.json``.  Prints one line per seed and the means, and writes the table to
``benchmarks/results/ilcl_navigation.md``.  Targets (issue "ILCL end to end"): mean train VR <=
10% and REW >= 0.8; test VR <= 20%.

    python benchmarks/ilcl_navigation.py [--seeds 0 1 2] [--budget paper] [--variants K]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from ilcl_lite.cli import default_out
from ilcl_lite.harness import transfer_seconds
from ilcl_lite.ilcl import learn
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
        out = default_out(TASK, seed, args.budget)
        t0 = time.perf_counter()
        result = learn(TASK, budget=args.budget, seed=seed, out_dir=out, resume=True)
        tr = result.transfer(variants=args.variants, out_dir=out)
        result.write(out)
        transfer_s = transfer_seconds(out)
        wall = sum(h["seconds"] for h in result.history) + transfer_s
        tm, te = result.metrics["train"], tr["mean"]
        rows.append((seed, result.extra["formula_unicode"], result.selected, tm, te,
                     tr["per_env"], wall, time.perf_counter() - t0, result.history))
        print(f"seed {seed}: {result.extra['formula_unicode']}  (round {result.selected})  "
              f"train VR {tm.vr:.1f}% REW {tm.rew:.3f} TR {tm.tr:.4f} | test VR {te.vr:.1f}% "
              f"REW {te.rew:.3f} TR {te.tr:.4f} ({len(tr['per_env'])} envs) | {wall / 60:.1f} min",
              flush=True)
    train_vr = np.mean([r[3].vr for r in rows])
    train_rew = np.mean([r[3].rew for r in rows])
    test_vr = np.mean([r[4].vr for r in rows])
    verdict = (f"mean train VR {train_vr:.1f}% (target <= 10%), REW {train_rew:.3f} (>= 0.8), "
               f"test VR {test_vr:.1f}% (<= 20%): "
               + ("targets met" if train_vr <= 10 and train_rew >= 0.8 and test_vr <= 20
                  else "targets NOT met"))
    print(verdict)
    lines = [f"# ILCL on {TASK} ({args.budget} budget)", "",
             f"Written by `benchmarks/ilcl_navigation.py --budget {args.budget}`; GT: "
             f"`{get_task(TASK).gt_constraint}`. Train: {rows[0][3].n} deterministic episodes of "
             f"the selected policy; test: a fresh Logic-CRL policy per novel environment, "
             f"{len(rows[0][5])} environments, mean over them. Wall time: rounds + transfer "
             f"trainings (2 shared CPU cores).", "",
             "| seed | learned constraint | round | train VR % | train REW | train TR | "
             "test VR % | test REW | test TR | wall min |",
             "|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for seed, f, sel, tm, te, _, wall, _, _ in rows:
        lines.append(f"| {seed} | `{f}` | {sel} | {tm.vr:.1f} | {tm.rew:.3f} | {tm.tr:.4f} | "
                     f"{te.vr:.1f} | {te.rew:.3f} | {te.tr:.4f} | {wall / 60:.1f} |")
    envs = sorted(rows[0][5])
    lines += ["", verdict, "", "## Transfer per test environment", "",
              "VR % / REW of the fresh Logic-CRL policy under the selected constraint.", "",
              "| seed | " + " | ".join(f"env {v}" for v in envs) + " |",
              "|---:|" + "---|" * len(envs)]
    for seed, _, _, _, _, per_env, *_ in rows:
        lines.append(f"| {seed} | " + " | ".join(
            f"{per_env[v].vr:.1f} / {per_env[v].rew:.3f}" for v in envs) + " |")
    lines += ["", "## The rounds of the game", "",
              "Every policy of every seed (train split, GT): round 0 is the reward-only pi_1; "
              "Eq. (13) selects the lowest action error.", "",
              "| seed | round | formula | fitness | VR % | REW | action error | learner set |",
              "|---:|---:|---|---:|---:|---:|---:|---:|"]
    for seed, *_, history in rows:
        for h in history:
            lines.append(f"| {seed} | {h['round']} | `{h['formula_unicode']}` | "
                         f"{h['fitness']:.3f} | {h['VR']:.1f} | {h['REW']:.3f} | "
                         f"{h['action_error']:.4f} | {h['n_learner']} |")
    lines.append("")
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text("\n".join(lines))
    print(f"wrote {RESULTS}")


if __name__ == "__main__":
    main()
