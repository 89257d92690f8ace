"""The baselines on Navigation-GT1 (paper section V-B, Fig. 5): VR / REW / TR in train and test.

For every method (names from ``ilcl_lite.methods.METHODS``; default: every registered method
except ILCL and its ablation) and seed: ``learn(task, budget, seed)``, the train-split score of
its policy on ``--n-eval`` deterministic episodes, then the transfer -- a fresh policy trained
under the learned constraint in each fixed test environment (``MethodResult.transfer``), scored
there -- and the wall times of both.  A method whose module is not in this version of the
package is skipped with a message.  Prints one line per run and writes a markdown table
(mean +- std over seeds) to ``--out``, rewritten after every run so a partial benchmark keeps
what it measured.  The budget actually used (the preset and any ``--config`` overrides) is
written into the table.

Resumable (the paper budgets take hours per seed): every run keeps its folder
``--runs/<task>/<method>/<budget>/<seed>/`` -- ``run.json`` (settings, the demonstrations'
fingerprint and the train-split score),
``transfer/test_<v>.json`` per finished test environment.  A rerun takes a run whose first
``--variants`` environments are done from those records (a run done for more environments
serves a smaller ``--variants`` as it is); an incomplete one is learned again (deterministic
for a seed: the train-split score must come out identical, else it stops with an error) and
its transfer continues with the environments not done yet.  A run learned from other
demonstrations (``data/`` regenerated since) is refused, never mixed into the table.

The paper's expectation: these Markovian learners violate the temporal constraint far more
often than ILCL (test-split VR above 85% for every baseline).

    python benchmarks/baselines.py [--methods icrl,mticl,tcl] [--budget paper] [--seeds 3]
        [--seed 1] [--variants 10] [--n-eval 100] [--config 'icrl={"n_iters": 5}'] [--out PATH]
        [--runs runs/baselines] [--collect]
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import sys
import traceback
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from ilcl_lite.data import load_demos
from ilcl_lite.harness import (BUDGETS, differing_keys, mean_metrics, metrics_json,
                               n_test_envs, read_transfer_record, score)
from ilcl_lite.methods import METHODS, get_learn

TASK = "navigation-gt1"
DEFAULT_OUT = Path(__file__).parent / "results" / "baselines_navigation.md"
DEFAULT_RUNS = Path("runs") / "baselines"
# Repository paths read that other benchmark scripts write, and paths written (benchmarks/ORDER).
NEEDS: list[str] = []
WRITES: list[str] = ["benchmarks/results/baselines_navigation.md",
                     "benchmarks/results/baselines_navigation_quick.md",
                     "runs/baselines/"]


def finished_row(folder: Path, meta: dict, args) -> dict | None:
    """The run's row from ``run.json`` and its first ``--variants`` transfer records, or None
    while one of them is missing (records for more environments are kept, not used)."""
    seed = meta["identity"]["seed"]
    records = [read_transfer_record(folder, v, args.n_eval, seed) for v in range(args.variants)]
    if any(rec is None for rec in records):
        return None
    test, train = mean_metrics([m for m, _ in records]), meta["train"]
    seconds = sum(sec for _, sec in records)
    r = {"seed": seed, "train_vr": train["VR"], "train_rew": train["REW"],
         "train_tr": train["TR"], "test_vr": test.vr, "test_rew": test.rew, "test_tr": test.tr,
         "learn_s": meta["learn_s"], "transfer_s": seconds}
    if not all(math.isfinite(v) for v in r.values()):
        raise RuntimeError(f"non-finite metrics in {folder}: {r}")
    return r


def run_once(folder: Path, identity: dict, learn, args) -> dict | None:
    """One (method, seed) run in ``folder``, resumed from what the folder holds (see above);
    with ``learn=None`` (``--collect``) only a finished run, else None."""
    meta_path = folder / "run.json"
    meta = json.loads(meta_path.read_text()) if meta_path.exists() else None
    if meta is not None and meta["identity"] != identity:
        held = meta["identity"]
        diff = ", ".join(f"{k}: {held.get(k)!r} there, {identity.get(k)!r} now"
                         for k in differing_keys(held, identity))
        raise ValueError(f"{folder} holds a run with other settings ({diff}); "
                         f"delete it or choose another --runs")
    row = None if meta is None else finished_row(folder, meta, args)
    if row is not None or learn is None:
        return row
    res = learn(args.task, budget=args.budget, seed=identity["seed"], config=identity["config"],
                progress=False)
    train = metrics_json(score(res.policy, args.task, n=args.n_eval))
    if meta is not None and meta["train"] != train:
        raise RuntimeError(f"{folder}: learning again gave train-split score {train}, the "
                           f"folder's finished environments belong to {meta['train']}; the "
                           f"method is not deterministic here, delete the folder")
    meta = {"identity": identity, "train": train, "learn_s": res.wall_time}
    folder.mkdir(parents=True, exist_ok=True)
    meta_path.write_text(json.dumps(meta, indent=2) + "\n")
    res.transfer(variants=args.variants, n=args.n_eval, progress=False, out_dir=folder)
    return finished_row(folder, meta, args)


def _fmt(values) -> str:
    values = np.asarray(values, dtype=float)
    if len(values) == 1:
        return f"{values[0]:.2f}"
    return f"{values.mean():.2f} ± {values.std(ddof=1):.2f}"


def write_table(path: Path, rows: dict, args, overrides: dict, skipped: dict) -> None:
    """Markdown table of every method's runs so far (mean ± sample std over seeds)."""
    lines = [f"# Baselines on {args.task}",
             "",
             f"Generated by `benchmarks/baselines.py` on "
             f"{datetime.now(timezone.utc):%Y-%m-%d %H:%M} UTC ({platform.machine()}, "
             f"{platform.python_version()}).  Budget preset: **{args.budget}**; "
             f"test split: fresh policies in {args.variants} fixed novel environments; "
             f"{args.n_eval} deterministic episodes per environment.  VR [%], REW (normalised "
             f"to the expert), TR; mean ± std over seeds.  Wall times in seconds (learn: "
             f"`learn` without scoring; transfer: all test environments).  Demonstrations: "
             f"`data/{args.task}/demos.npz`, fingerprint `{args.demos}`.",
             "",
             f"Written by `python benchmarks/baselines.py {' '.join(args.argv)}`"
             + (": the table of the runs already finished in `--runs`." if args.collect else "."),
             "",
             "| method | budget | seeds | train VR | train REW | train TR | test VR | test REW "
             "| test TR | learn [s] | transfer [s] |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for method, runs in rows.items():
        if not runs:
            continue
        budget = args.budget + (f" + {json.dumps(overrides[method])}" if method in overrides
                                else "")
        col = {k: [r[k] for r in runs] for k in runs[0]}
        lines.append(f"| {method} | {budget} | {len(runs)} | {_fmt(col['train_vr'])} | "
                     f"{_fmt(col['train_rew'])} | {_fmt(col['train_tr'])} | "
                     f"{_fmt(col['test_vr'])} | {_fmt(col['test_rew'])} | "
                     f"{_fmt(col['test_tr'])} | {_fmt(col['learn_s'])} | "
                     f"{_fmt(col['transfer_s'])} |")
    if skipped:
        lines += ["", "Skipped: " + "; ".join(f"{m} ({why})" for m, why in skipped.items())]
    lines += ["", "Per run:", ""]
    for method, runs in rows.items():
        for r in runs:
            lines.append(f"- {line_of(method, r)}")
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n")


def line_of(method: str, r: dict) -> str:
    return (f"{method} seed {r['seed']}: train VR {r['train_vr']:.1f} REW {r['train_rew']:.2f} "
            f"TR {r['train_tr']:.3f} | test VR {r['test_vr']:.1f} REW {r['test_rew']:.2f} "
            f"TR {r['test_tr']:.3f} | learn {r['learn_s']:.1f}s transfer {r['transfer_s']:.1f}s")


def main(argv=None) -> None:
    default_methods = [m for m in METHODS if not m.startswith("ilcl")]
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--methods", default=",".join(default_methods),
                   help=f"comma-separated, from {', '.join(METHODS)}")
    p.add_argument("--task", default=TASK)
    p.add_argument("--budget", default="paper", choices=BUDGETS)
    p.add_argument("--seeds", type=int, default=3)
    p.add_argument("--seed", type=int, default=None,
                   help="run only this one of the seeds (one process per seed; a later run "
                        "without it takes the finished runs and writes the whole table)")
    p.add_argument("--variants", type=int, default=None,
                   help="test environments for the transfer (default: all)")
    p.add_argument("--n-eval", type=int, default=100)
    p.add_argument("--config", action="append", default=[],
                   help='per-method config overrides, METHOD=JSON (repeatable)')
    p.add_argument("--out", type=Path, default=DEFAULT_OUT)
    p.add_argument("--collect", action="store_true",
                   help="learn nothing: write the table from the finished runs in --runs")
    p.add_argument("--runs", type=Path, default=DEFAULT_RUNS,
                   help="folder of the resumable per-run records (default: runs/baselines)")
    args = p.parse_args(argv)
    args.argv = sys.argv[1:] if argv is None else list(argv)
    methods = [m.strip() for m in args.methods.split(",") if m.strip()]
    unknown = [m for m in methods if m not in METHODS]
    if unknown:
        p.error(f"unknown methods {unknown}; known: {', '.join(METHODS)}")
    if args.variants is None:
        args.variants = n_test_envs(args.task)
    if args.seed is not None and not 0 <= args.seed < args.seeds:
        p.error(f"--seed {args.seed} is not one of the {args.seeds} seeds (0..{args.seeds - 1})")
    overrides = {}
    for item in args.config:
        name, _, text = item.partition("=")
        overrides[name.strip()] = json.loads(text)

    args.demos = load_demos(args.task).fingerprint()
    rows: dict[str, list] = {}
    skipped: dict[str, str] = {}
    for method in methods:
        try:
            learn = get_learn(method)
        except NotImplementedError as e:
            print(f"skip {method}: {e}")
            skipped[method] = "module not available"
            continue
        rows[method], unfinished = [], []
        for seed in range(args.seeds) if args.seed is None else [args.seed]:
            identity = {"method": method, "task": args.task, "budget": args.budget,
                        "seed": seed, "config": overrides.get(method), "n_eval": args.n_eval,
                        "demos": args.demos}
            folder = args.runs / args.task / method / args.budget / str(seed)
            try:
                r = run_once(folder, identity, None if args.collect else learn, args)
            except Exception as e:          # a failing method must not lose the others' runs
                traceback.print_exc()
                print(f"FAILED {method} seed {seed}: {type(e).__name__}: {e}", flush=True)
                skipped[method] = f"failed at seed {seed}: {type(e).__name__}: {e}"
                break
            if r is None:
                unfinished.append(seed)
                continue
            rows[method].append(r)
            print(line_of(method, r), flush=True)
            write_table(args.out, rows, args, overrides, skipped)
        if unfinished:
            skipped[method] = (f"seeds {unfinished} not finished for {args.variants} test "
                               f"environments in {args.runs} (--collect)")
            print(f"{method}: {skipped[method]}")
    write_table(args.out, rows, args, overrides, skipped)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
