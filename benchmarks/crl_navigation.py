"""Logic-CRL under the true constraint (Navigation-GT1, or any task with ``--task``): VR / REW
against env steps, per seed.

The ceiling of ILCL's policy player: a round of the game can do no better than Logic-CRL trained
under the ground truth itself.  The seeds are trained as one ensemble (``train(...,
seed=[0, 1, 2])``, one member per seed in one process) with ``CRLConfig()`` defaults (the
paper-budget settings of a round, except ``total_steps``) and the demonstrations in the replay;
every member is scored under GT every ``--every`` env steps on ``--n-eval`` deterministic
train-split episodes (the checkpoint is the live policy, not a best-so-far).  Prints a line per
checkpoint (with the members' mean training return and multiplier), the mean over seeds per
checkpoint, and writes the table to ``benchmarks/results/crl_navigation.md`` (another task:
``crl_<task>.md``; on Navigation-GT1 with the failure breakdown of :func:`failures`).  ``--set
key=value`` (repeatable) overrides ``CRLConfig`` fields, e.g. ``--set hidden=256 --set
reward_cap=0``; the table then goes to ``crl_navigation_<key>-<value>_....md`` beside it.

    python benchmarks/crl_navigation.py [--task navigation-gt1] [--steps 120000] [--every 20000]
        [--seeds 0 1 2] [--n-eval 200] [--set key=value ...]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from ilcl_lite.configs import SetError, flat_sets, parse_sets
from ilcl_lite.data import load_demos
from ilcl_lite.harness import git_commit, lower_rewards
from ilcl_lite.metrics import evaluate
from ilcl_lite.rl import CRLConfig, train
from ilcl_lite.task_specs import TASKS, get_task

TASK = "navigation-gt1"
RESULTS = Path(__file__).resolve().parent / "results" / "crl_navigation.md"
# Repository paths read that other benchmark scripts write, and paths written (benchmarks/ORDER).
NEEDS: list[str] = []
WRITES: list[str] = ["benchmarks/results/crl_navigation.md",
                     "benchmarks/results/crl_navigation_<settings>.md",
                     "benchmarks/results/crl_<task>.md",
                     "benchmarks/results/crl_<task>_<settings>.md"]


def failures(states: np.ndarray) -> dict[str, float]:
    """Why GT1 episodes fail, from states (N, T+1, 10) in the navigation feature order: shares
    of the episodes that touch red (``pR_dist <= 0.2`` at any step), touch blue at or before
    their first green step (``pB_dist <= 0.25``; every step if green is never reached), never
    reach green (``pG_dist < 0.087``), and the median final distance to the goal."""
    names = get_task(TASK).feature_names
    red, green, blue = (states[:, :, names.index(f)] for f in ("pR_dist", "pG_dist", "pB_dist"))
    reached = (green < 0.087).any(1)
    first = np.where(reached, (green < 0.087).argmax(1), states.shape[1])
    before = np.arange(states.shape[1])[None] <= first[:, None]
    agent, goal = states[:, -1, 0:2], states[:, -1, 2:4]
    return {"red": float((red <= 0.2).any(1).mean()),
            "blue": float(((blue <= 0.25) & before).any(1).mean()),
            "no_green": float((~reached).mean()),
            "goal_dist": float(np.median(np.linalg.norm(agent - goal, axis=1)))}


def curves(seeds: list[int], steps: int, every: int, n_eval: int,
           overrides: dict | None = None, task: str = TASK) -> tuple[list, float]:
    """Checkpoints [{step, vr, rew, tr, return, lambda, seconds}] (on Navigation-GT1 with
    :func:`failures`' shares) per seed of one Logic-CRL ensemble under GT on ``task``
    (``overrides``: CRLConfig fields), and the wall time of the training."""
    spec = get_task(task)
    phi, demos = spec.gt_formula(), load_demos(task)
    why = failures if task == TASK else (lambda states: {})
    marks, out, t0 = list(range(every, steps + 1, every)), [[] for _ in seeds], time.perf_counter()

    def checkpoint(members):
        if marks and members[0]["step"] >= marks[0]:
            marks.pop(0)
            for seed, stats, curve in zip(seeds, members, out):
                ro = stats["policy"].sample(n_eval, seed=10_000)
                m = evaluate(phi, ro.states, ro.rewards, demos.rewards, lower_rewards(task))
                curve.append({"step": int(stats["step"]), "vr": m.vr, "rew": m.rew, "tr": m.tr,
                              "return": float(ro.rewards.sum(1).mean()),
                              "lambda": float(stats["lambda"]),
                              "seconds": time.perf_counter() - t0, **why(ro.states)})
                c = curve[-1]
                print(f"seed {seed} step {stats['step']:7d}: VR {m.vr:5.1f}%  REW {m.rew:.3f}  "
                      f"TR {m.tr:.4f}  return {c['return']:.2f}  lambda {c['lambda']:.2f}  "
                      + (f"red {c['red']:.2f} blue {c['blue']:.2f} no green "
                         f"{c['no_green']:.2f} goal dist {c['goal_dist']:.3f}  "
                         if "red" in c else "") + f"({c['seconds']:.0f}s)", flush=True)
        return False

    cfg = CRLConfig(**{**(overrides or {}), "total_steps": steps, "progress": False})
    train(spec.env_id, phi, cfg, demos=demos, seed=list(seeds), callback=checkpoint)
    return out, time.perf_counter() - t0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--task", default=TASK, help=f"a task ({', '.join(TASKS)}; default {TASK})")
    ap.add_argument("--steps", type=int, default=120_000, help="env steps per training")
    ap.add_argument("--every", type=int, default=20_000, help="env steps between checkpoints")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--n-eval", type=int, default=200, help="episodes per checkpoint")
    ap.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                    help="a CRLConfig field, e.g. hidden=256 (repeatable)")
    args = ap.parse_args(argv)
    if args.task not in TASKS:
        ap.error(f"--task: unknown task {args.task!r} (known: {', '.join(TASKS)})")
    if not 0 < args.every <= args.steps:
        ap.error(f"--every must be in (0, --steps], got {args.every}")
    try:
        overrides = parse_sets(CRLConfig, args.sets)
    except SetError as e:
        ap.error(f"--set {e}")
    for key in ("total_steps", "progress"):
        if key in overrides:
            ap.error(f"--set {key}: use --steps (total_steps) / the script's own bar")
    try:
        CRLConfig(**overrides)
    except (TypeError, ValueError) as e:
        ap.error(f"--set: {e}")
    sets = flat_sets(overrides)
    out = results_path(args.task, sets)
    per_seed, wall = curves(args.seeds, args.steps, args.every, args.n_eval, overrides, args.task)
    breakdown = "red" in per_seed[0][0]
    steps = [c["step"] for c in per_seed[0]]
    default = CRLConfig().total_steps
    lines = [f"# Logic-CRL under GT on {args.task}", "",
             "Written by `python benchmarks/crl_navigation.py"
             + ("" if args.task == TASK else f" --task {args.task}")
             + f" --steps {args.steps} --every {args.every} --seeds "
             f"{' '.join(map(str, args.seeds))} --n-eval {args.n_eval}"
             + "".join(f" --set {x}" for x in sets) + "`. "
             f"GT: `{get_task(args.task).gt_constraint}`. `CRLConfig()` defaults"
             + (f" except {', '.join(sets)}" if sets else "") + f" (a round of the "
             f"paper-budget game trains {default} steps); {args.n_eval} deterministic "
             f"train-split episodes per checkpoint, VR % / REW per seed and the mean, and the "
             f"mean return of those episodes / the multiplier lambda"
             + ("; why they fail (shares of the episodes, mean over seeds: red touched / blue "
                "touched before green / green never reached) and their median final distance "
                "to the goal." if breakdown else "."), "",
             "| env steps | " + " | ".join(f"seed {s}" for s in args.seeds)
             + " | mean | return / lambda |"
             + (" red / blue / no green | goal dist |" if breakdown else ""),
             "|---:|" + "---|" * (len(args.seeds) + (4 if breakdown else 2))]
    print("mean over seeds:")
    for i, step in enumerate(steps):
        vr = np.mean([c[i]["vr"] for c in per_seed])
        rew = np.mean([c[i]["rew"] for c in per_seed])
        cells = [f"{c[i]['vr']:.1f} / {c[i]['rew']:.3f}" for c in per_seed]
        ret = np.mean([c[i]["return"] for c in per_seed])
        lam = np.mean([c[i]["lambda"] for c in per_seed])
        row = (f"| {step} | " + " | ".join(cells)
               + f" | **{vr:.1f} / {rew:.3f}** | {ret:.2f} / {lam:.2f} |")
        if breakdown:
            why = [np.mean([c[i][key] for c in per_seed]) for key in ("red", "blue", "no_green")]
            dist = np.mean([c[i]["goal_dist"] for c in per_seed])
            row += " " + " / ".join(f"{w:.2f}" for w in why) + f" | {dist:.3f} |"
        lines.append(row)
        print(f"  step {step:7d}: VR {vr:5.1f}%  REW {rew:.3f}")
    lines += ["", f"Wall time {wall:.0f} s (the {len(args.seeds)} seeds as one ensemble in one "
              f"process, checkpoints included; commit {git_commit()}; a shared 2-core "
              f"machine).", ""]
    out.write_text("\n".join(lines))
    print(f"wrote {out}")


def results_path(task: str, sets: list[str]) -> Path:
    """``crl_navigation[_<sets>].md`` for Navigation-GT1, else ``crl_<task>[_<sets>].md``."""
    stem = "crl_navigation" if task == TASK else f"crl_{task}"
    return RESULTS.with_name(stem + "".join("_" + x.replace("=", "-") for x in sets) + ".md")


if __name__ == "__main__":
    main()
