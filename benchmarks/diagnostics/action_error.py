"""Why Eq. (13) picks the round it picks: its expert-action error, taken apart per round.

For every seed of an ILCL run (the run folders Table I writes, ``<runs>/<task>/ilcl/<seed>/``)
and every round policy, this diagnostic recomputes Eq. (13)'s error on the shipped
demonstrations (``ilcl.actions_on_demos``: 10 draws ``a ~ pi(.|s_E)`` per expert step) and splits
it into

- the error of the policy's *mean* action (what the policy intends) and its *spread* (the
  sampled error minus the mean-action error: what its exploration noise adds);
- the mean absolute error of the mean action per action dimension;
- the mean-action error per quarter of the horizon (the phases of the task: navigation's legs,
  wiping's approach and wipe, peg's tilt, press and insert).

Beside each run: a policy-free *floor*, the error of the time-indexed mean of the demonstrations'
actions (a policy that knew only t; ``||a_E - mean_i a_E[i, t]||``), which measures how much the
demonstrations themselves vary.  The round Eq. (13) picks (the lowest recorded error) and the
lowest-GT-VR round of each seed are marked.  Writes
``benchmarks/diagnostics/results/action_error_<task>.md``.

    python benchmarks/diagnostics/action_error.py --task peg [--runs runs/study] [--seeds 0 1 2]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from ilcl_lite.data import load_demos
from ilcl_lite.harness import git_commit
from ilcl_lite.ilcl import actions_on_demos
from ilcl_lite.logic import parse, pretty
from ilcl_lite.rl import Policy
from ilcl_lite.task_specs import TASKS, get_task

RESULTS = Path(__file__).resolve().parent / "results"
PHASES = 4
"""Quarters of the horizon the mean-action error is split into."""
# Repository paths read that other benchmark scripts write, and paths written (benchmarks/ORDER).
NEEDS: list[str] = ["runs/[quick/]study/<task>/ilcl/<seed>/"]
WRITES: list[str] = ["benchmarks/diagnostics/results/action_error_<task>.md"]


def decompose(sampled: np.ndarray, at_mean: np.ndarray, expert: np.ndarray) -> dict:
    """Eq. (13)'s error taken apart.  sampled (S, N, T, m) and at_mean (N, T, m): a policy's
    actions in the expert's states (``ilcl.actions_on_demos``); expert (N, T, m).  Returns
    ``error`` (Eq. 13), ``mean_error`` (of the mean action), ``spread`` (their difference),
    ``per_dim`` (m,) mean |error| of the mean action and ``phases`` (PHASES,) its error per
    quarter of T."""
    if sampled.shape[1:] != at_mean.shape or at_mean.shape != expert.shape:
        raise ValueError(f"shapes differ: sampled {sampled.shape}, mean {at_mean.shape}, "
                         f"expert {expert.shape}")
    error = float(np.linalg.norm(sampled - expert[None], axis=-1).mean())
    per_step = np.linalg.norm(at_mean - expert, axis=-1)                  # (N, T)
    quarters = np.array_split(np.arange(per_step.shape[1]), PHASES)      # as unit 11 splits
    return {"error": error, "mean_error": float(per_step.mean()),
            "spread": error - float(per_step.mean()),
            "per_dim": np.abs(at_mean - expert).mean((0, 1)),
            "phases": np.array([per_step[:, q].mean() for q in quarters])}


def time_mean_floor(expert: np.ndarray) -> dict:
    """The policy-free floor: :func:`decompose` of the time-indexed mean of the expert's actions
    (N, T, m), i.e. every episode's step t answered by ``mean_i expert[i, t]``."""
    mean = np.broadcast_to(expert.mean(0, keepdims=True), expert.shape)
    return decompose(mean[None], mean, expert)


def _fmt(v) -> str:
    return " ".join(f"{x:.2f}" for x in v)


def seed_table(task: str, folder: Path, demos) -> tuple[list[str], str]:
    """The rows of one seed's rounds and a sentence on its Eq. (13) pick."""
    expert = np.asarray(demos.actions)
    rounds = sorted((p for p in folder.glob("round_*") if (p / "round.json").is_file()),
                    key=lambda p: int(p.name.split("_")[1]))
    if not rounds:
        raise ValueError(f"{folder} holds no finished round (round_<k>/round.json)")
    info = [json.loads((p / "round.json").read_text()) for p in rounds]
    picked = int(np.argmin([i["action_error"] for i in info]))             # Eq. (13)
    oracle = int(np.argmin([i["VR"] for i in info]))
    names = get_task(task).feature_names
    rows, parts = [], []
    for j, (p, i) in enumerate(zip(rounds, info)):
        d = decompose(*actions_on_demos(Policy.load(p / "policy.pt"), demos), expert)
        parts.append(d)
        mark = " ".join(m for m, k in (("**Eq. (13)**", picked), ("lowest VR", oracle)) if k == j)
        formula = pretty(parse(i["formula"], names), names)
        rows.append(f"| {folder.name} | {i['k']} {mark} | `{formula}` "
                    f"| {i['VR']:.1f} | {i['action_error']:.3f} | {d['error']:.3f} "
                    f"| {d['mean_error']:.3f} | {d['spread']:+.3f} | {_fmt(d['per_dim'])} "
                    f"| {_fmt(d['phases'])} |")
    a, b = parts[picked], parts[oracle]
    if picked == oracle:
        note = (f"seed {folder.name}: Eq. (13) picks round {info[picked]['k']}, the lowest-VR "
                f"round ({info[picked]['VR']:.1f}%).")
    else:
        dim = int(np.argmax(b["per_dim"] - a["per_dim"]))
        phase = int(np.argmax(b["phases"] - a["phases"]))
        note = (f"seed {folder.name}: Eq. (13) picks round {info[picked]['k']} "
                f"(VR {info[picked]['VR']:.1f}%, error {a['error']:.3f}) over the lowest-VR round "
                f"{info[oracle]['k']} (VR {info[oracle]['VR']:.1f}%, error {b['error']:.3f}): "
                f"the mean action accounts for {b['mean_error'] - a['mean_error']:+.3f} of the "
                f"gap, the spread for {b['spread'] - a['spread']:+.3f}; the gap is largest in "
                f"action dimension {dim} ({b['per_dim'][dim] - a['per_dim'][dim]:+.2f}) and in "
                f"quarter {phase + 1} of the horizon "
                f"({b['phases'][phase] - a['phases'][phase]:+.2f}).")
    return rows, note


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--task", required=True, choices=sorted(TASKS))
    ap.add_argument("--runs", default="runs/study", help="folder holding <task>/ilcl/<seed>/")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    args = ap.parse_args(argv)
    folders = [Path(args.runs) / args.task / "ilcl" / str(s) for s in args.seeds]
    missing = [str(f) for f in folders if not f.is_dir()]
    if missing:
        print(f"error: no run folder {', '.join(missing)} (--runs, --seeds)", file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    demos = load_demos(args.task)
    floor = time_mean_floor(np.asarray(demos.actions))
    rows, notes = [], []
    for f in folders:
        r, n = seed_table(args.task, f, demos)
        rows += r
        notes.append(n)
        print(n, flush=True)
    command = " ".join(["python benchmarks/diagnostics/action_error.py",
                        *(sys.argv[1:] if argv is None else argv)])
    out = RESULTS / f"action_error_{args.task}.md"
    out.write_text("\n".join([
        f"# Eq. (13)'s expert-action error per round, {args.task}", "",
        f"Written by `{command}` at commit {git_commit()} in {time.perf_counter() - t0:.0f} s, "
        f"from the run folders {', '.join(f'`{f}`' for f in folders)} and the shipped "
        f"demonstrations ({len(demos.actions)} episodes). *Eq. (13)*: the error the run recorded "
        "and the one recomputed here (10 draws per expert step; they differ by float rounding "
        "where a round was trained as an ensemble member); *mean*: the error of the policy's mean "
        "action; *spread*: the sampled error minus the mean one; *per dim*: mean |error| of the "
        "mean action per action dimension; *quarters*: the mean-action error per quarter of the "
        f"horizon. Floor (the time-indexed mean of the demonstrations' actions): error "
        f"{floor['error']:.3f}, per dim {_fmt(floor['per_dim'])}, quarters "
        f"{_fmt(floor['phases'])}.", "",
        "| seed | round | formula | GT VR % | Eq. (13) recorded | recomputed | mean | spread "
        "| per dim | quarters |",
        "|---:|---|---|---:|---:|---:|---:|---:|---|---|", *rows, "", *notes, ""]))
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
