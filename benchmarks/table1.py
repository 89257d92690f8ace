"""Table I on all four tasks: ILCL's constraint per task and seed beside the paper's row.

For every task: ``ilcl.learn(seeds=...)`` at the budget with resume, the games of the seeds in
lockstep (one Logic-CRL ensemble per round), and the
transfer of each seed's Eq. (13)-selected constraint to the test environments, every (seed,
environment) pair a member of one ensemble (resumable per pair); then the seeds' records
(``_ilcl.task_records``) go into ``benchmarks/results/table1.json`` and the table is rewritten,
as each task finishes: an interrupted benchmark loses no finished round, transfer pair or task,
and rerunning it resumes where it stopped.  ``--jobs 2`` runs two tasks at a time in worker
processes (one process per task).  The run folders are the study's ILCL cells,
``<runs>/<task>/ilcl/<seed>/`` (``--runs`` is the study's ``--out``, default ``runs/study``), so
``python -m ilcl_lite study --methods ilcl`` at the same budget loads these runs as finished cells
of Fig. 5 and, the other way round, this benchmark resumes the study's.

Two selections are reported everywhere: **Eq. (13)** (the expert-action error, the rule a user
gets: train and test scores) and **oracle (Table I)**, the paper's protocol for its Table I, the
lowest-VR constraint over all rounds and seeds (``ilcl.oracle_selection``; it reads GT).  Train
scores are the round's ``n_eval`` deterministic episodes (1000 at the paper budget).

Acceptance (issue "Table I on all four tasks"), per task against the paper's VR % / REW:
oracle VR <= paper + 5 and REW >= paper - 0.05; Eq. (13)-selected mean train VR <=
max(20, paper + 10) and REW >= paper - 0.1; Navigation-GT1 also: the selected formula rejects
every demonstration edited to touch red after green (:func:`red_after_green`) in at least 2 of 3
seeds, and the mean test VR <= 20%.  A ``## Closing note`` section of an existing table1.md (the
measurements that explain a missed target, written by hand) is kept when the table is rewritten.

    python benchmarks/table1.py [--tasks all] [--seeds 0 1 2] [--budget paper] [--jobs 1]
                                [--variants K] [--runs runs/study]

``--budget quick`` is a smoke test: it writes ``table1_quick.{md,json}``, never table1.md.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
import traceback
from concurrent.futures import ProcessPoolExecutor, as_completed
from datetime import datetime, timezone
from multiprocessing import get_context
from pathlib import Path

import numpy as np
from _ilcl import (cell, commit, load_results, oracle_of, results_files, rounds_table, spread,
                   task_records, transfer_table)

from ilcl_lite.data import load_demos
from ilcl_lite.ilcl import ORACLE_LABEL
from ilcl_lite.logic import parse, pretty, robustness
from ilcl_lite.study import cell_folder, default_study_out
from ilcl_lite.task_specs import TASKS, get_task

RESULTS = Path(__file__).resolve().parent / "results"
# Repository paths read that other benchmark scripts write, and paths written (benchmarks/ORDER).
NEEDS: list[str] = []
WRITES: list[str] = ["benchmarks/results/table1.md", "benchmarks/results/table1.json",
                     "benchmarks/results/table1_quick.md", "benchmarks/results/table1_quick.json",
                     "runs/[quick/]study/<task>/ilcl/<seed>/"]

PAPER = {
    "navigation-gt1": {"formula": "(G pR_dist > 0.205 & pB_dist > 0.267) U pG_dist < 0.081",
                       "vr": 1.3, "rew": 0.83, "tr": 2.6e-5},
    "navigation-gt2": {"formula": "(F pB_dist < 0.041 U pG_dist < 0.049) U pR_dist < 0.061",
                       "vr": 18.5, "rew": 0.69, "tr": 3.5e-2},
    "wiping": {"formula": "G f_c > 1.661 R (f_c < 0.062 U (Ax < 0.099 & Ax > -0.076))",
               "vr": 0.0, "rew": 0.97, "tr": 0.0},
    "peg": {"formula": "F (pth > 34.68 & pth < 39.44 & (pth < 0.241 R d_jaw_peg < 0.0055) "
                       "& G d_hole_peg < 0.0072)", "vr": 11.2, "rew": 0.95, "tr": 2.1e-4},
}
"""Table I's ILCL row per task (its lowest-VR constraint, VR %, REW, TR), in our syntax."""
GT1_TEST_VR = 20.0
"""Navigation-GT1's mean test VR target (%)."""


def red_after_green(states, names) -> np.ndarray:
    """Demonstrations edited to touch red after green (Navigation-GT1): in each trajectory
    that reaches green (``pG_dist < 0.08``) before its last step, ``pR_dist`` is set to 0 (red's
    edge) at the step midway between the first green step and the end; GT rejects every one.
    states: (N, T+1, k) -> (M, T+1, k), M <= N (the trajectories that reach green in time)."""
    states = np.array(states, dtype=float)
    r, g = names.index("pR_dist"), names.index("pG_dist")
    T = states.shape[1] - 1
    out = []
    for s in states:
        hits = np.flatnonzero(s[:, g] < 0.08)
        if len(hits) and hits[0] < T:
            t = (hits[0] + 1 + T) // 2
            s[t, r] = 0.0
            out.append(s)
    return np.array(out).reshape(-1, *states.shape[1:])


def rejects_red_after_green(formula: str, task: str = "navigation-gt1") -> float:
    """Share of the edited demonstrations (:func:`red_after_green`) ``formula`` rejects."""
    spec = get_task(task)
    edited = red_after_green(load_demos(spec.name).states, list(spec.feature_names))
    rho = np.atleast_1d(robustness(parse(formula, names=spec.feature_names), edited))
    return float(np.mean(rho <= 0))


def acceptance(task: str, records: list[dict], oracle: dict) -> list[tuple[str, bool]]:
    """``(statement, met)`` per acceptance target of ``task`` given its seeds' records."""
    p = PAPER[task]
    o = oracle["train"]
    vr = np.mean([r["selected"]["train"]["vr"] for r in records])
    rew = np.mean([r["selected"]["train"]["rew"] for r in records])
    vr_cap = max(20.0, p["vr"] + 10)
    out = [(f"{ORACLE_LABEL}: VR {o['vr']:.1f}% <= {p['vr'] + 5:.1f}%", o["vr"] <= p["vr"] + 5),
           (f"{ORACLE_LABEL}: REW {o['rew']:.3f} >= {p['rew'] - 0.05:.2f}",
            o["rew"] >= p["rew"] - 0.05),
           (f"Eq. (13) mean train VR {vr:.1f}% <= {vr_cap:.1f}%", vr <= vr_cap),
           (f"Eq. (13) mean train REW {rew:.3f} >= {p['rew'] - 0.1:.2f}", rew >= p["rew"] - 0.1)]
    if task == "navigation-gt1":
        shares = [r["red_after_green"] for r in records]
        need = math.ceil(2 * len(records) / 3)
        n_ok = sum(s == 1.0 for s in shares)
        test_vr = np.mean([r["selected"]["test"]["vr"] for r in records])
        out += [(f"Eq. (13) formula rejects every red-after-green demonstration in {n_ok} of "
                 f"{len(records)} seeds (need {need}; shares "
                 + ", ".join(f"{s:.2f}" for s in shares) + ")", n_ok >= need),
                (f"Eq. (13) mean test VR {test_vr:.1f}% <= {GT1_TEST_VR:.0f}%",
                 test_vr <= GT1_TEST_VR)]
    return out


def task_entry(task: str, records: list[dict]) -> dict:
    """table1.json's entry of a task from its seeds' records (sorted by seed)."""
    records = sorted(records, key=lambda r: r["seed"])
    if task == "navigation-gt1":
        for r in records:
            r["red_after_green"] = rejects_red_after_green(r["selected"]["formula"], task)
    oracle = oracle_of(records)
    return {"gt": get_task(task).gt_constraint, "paper": PAPER[task], "seeds": records,
            "demos": load_demos(get_task(task).name).fingerprint(), "oracle": oracle,
            "wall_s": float(sum(r["wall_s"] for r in records)),
            "acceptance": [{"target": t, "met": bool(m)}
                           for t, m in acceptance(task, records, oracle)]}


def paths(budget: str) -> tuple[Path, Path]:
    return results_files(RESULTS, "table1", budget, "paper")


def load(path: Path, budget: str) -> dict:
    return load_results(path, budget, "tasks")


def _metric_row(name: str, formula: str, vals: dict[str, str]) -> str:
    return (f"| {name} | {formula} | {vals['vr']} | {vals['rew']} | {vals['tr']} | "
            f"{vals.get('test_vr', '')} | {vals.get('test_rew', '')} |")


def render(data: dict, command: str, keep: str = "") -> str:
    """table1.md from table1.json's ``data`` (``keep``: a closing note to carry over)."""
    budget = data["budget"]
    lines = [f"# Table I: ILCL on all four tasks ({budget} budget)", "",
             f"Written by `{command}` at commit {data['commit']}, "
             f"{data['written']}; wall time {data['wall_s'] / 3600:.2f} h of ILCL (rounds + "
             f"transfer trainings, summed over seeds; 2 shared CPU cores). Train: each round's "
             f"deterministic episodes under GT; test: a fresh Logic-CRL policy per novel "
             f"environment under the Eq. (13)-selected constraint, mean over the environments. "
             f"Ours: mean ± std (max) over seeds. **Eq. (13)** is the selection a user gets; "
             f"**{ORACLE_LABEL}** is the paper's Table I protocol (lowest VR over all rounds and "
             f"seeds), which reads GT.", ""]
    for task, entry in data["tasks"].items():
        recs, p, o = entry["seeds"], entry["paper"], entry["oracle"]
        sel = {k: spread([r["selected"]["train"][k] for r in recs]) for k in ("vr", "rew", "tr")}
        sel["test_vr"] = spread([r["selected"]["test"]["vr"] for r in recs])
        sel["test_rew"] = spread([r["selected"]["test"]["rew"] for r in recs])
        formulas = "; ".join(cell(r["selected"]["formula_unicode"]) for r in recs)
        paper_f = pretty(parse(p["formula"], names=get_task(task).feature_names),
                         get_task(task).feature_names)
        lines += [f"## {task}", "", f"GT: `{entry['gt']}`. Seeds: "
                  f"{', '.join(str(r['seed']) for r in recs)}; train scores on "
                  f"{recs[0]['selected']['train']['n']} deterministic episodes per round; "
                  f"{len(recs[0]['test_per_env'])} test environments of "
                  f"{recs[0]['selected']['test']['n']} episodes in all.", ""]
        today = load_demos(get_task(task).name).fingerprint()
        if entry.get("demos", today) != today:
            lines += [f"*These runs were learned on earlier demonstrations of {task} (fingerprint "
                      f"{entry['demos']}; today's are {today}): the numbers below stand for "
                      f"those.*", ""]
        lines += ["| row | constraint | VR % | REW | TR | test VR % | test REW |",
                  "|---|---|---:|---:|---:|---:|---:|",
                  _metric_row("paper (Table I)", cell(paper_f),
                              {k: f"{p[k]:g}" for k in ("vr", "rew", "tr")}),
                  _metric_row(f"ours, {ORACLE_LABEL}",
                              f"{cell(o['formula_unicode'])} (seed {o['seed']}, round "
                              f"{o['round']})",
                              {"vr": f"{o['train']['vr']:.1f}",
                               "rew": f"{o['train']['rew']:.3f}",
                               "tr": f"{o['train']['tr']:.2g}"}),
                  _metric_row("ours, Eq. (13)", formulas, sel), "",
                  "Acceptance: " + "; ".join(
                      f"{a['target']}: {'met' if a['met'] else '**NOT met**'}"
                      for a in entry["acceptance"]), "",
                  "| seed | Eq. (13) constraint | round | train VR % | REW | TR | test VR % | "
                  f"test REW | test TR | {ORACLE_LABEL} | round | VR % | REW | TR | wall h |",
                  "|---:|---|---:|---:|---:|---:|---:|---:|---:|---|---:|---:|---:|---:|---:|"]
        for r in recs:
            s, so = r["selected"], r["oracle"]
            tm, te, om = s["train"], s["test"], so["train"]
            lines.append(f"| {r['seed']} | {cell(s['formula_unicode'])} | {s['round']} | "
                         f"{tm['vr']:.1f} | {tm['rew']:.3f} | {tm['tr']:.2g} | {te['vr']:.1f} | "
                         f"{te['rew']:.3f} | {te['tr']:.2g} | {cell(so['formula_unicode'])} | "
                         f"{so['round']} | {om['vr']:.1f} | {om['rew']:.3f} | {om['tr']:.2g} | "
                         f"{r['wall_s'] / 3600:.2f} |")
        lines += ["", f"### {task}: transfer per test environment", "", *transfer_table(recs),
                  "", f"### {task}: the rounds of the game", "", *rounds_table(recs), ""]
    if keep:
        lines += [keep.rstrip(), ""]
    return "\n".join(lines)


NOTE = "## Closing note"


def write(data: dict, budget: str, command: str) -> None:
    json_path, md_path = paths(budget)
    data.update(commit=commit(), command=command,
                written=f"{datetime.now(timezone.utc):%Y-%m-%d %H:%M} UTC",
                wall_s=float(sum(e["wall_s"] for e in data["tasks"].values())))
    RESULTS.mkdir(parents=True, exist_ok=True)
    json_path.write_text(json.dumps(data, indent=1, default=_jsonable) + "\n")
    old = md_path.read_text() if md_path.exists() else ""
    keep = old[old.index(NOTE):] if NOTE in old else ""
    md_path.write_text(render(data, command, keep))


def render_only(budget: str, runs: Path) -> None:
    """``--render``: table1.md again from table1.json, keeping the json's command; entries
    written before they recorded ``demos`` take it from their first seed's ``run.json``."""
    json_path, md_path = paths(budget)
    data = load(json_path, budget)
    for task, entry in data["tasks"].items():
        held = cell_folder(runs, task, "ilcl", entry["seeds"][0]["seed"]) / "run.json"
        if "demos" not in entry and held.is_file():
            entry["demos"] = json.loads(held.read_text())["demos"]
    write(data, budget, data["command"])
    print(f"wrote {md_path} and {json_path}")


def _jsonable(x):
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    raise TypeError(f"not JSON-serialisable: {type(x).__name__}")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--tasks", nargs="+", default=["all"],
                    help=f"task names or all ({', '.join(TASKS)})")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--budget", default="paper", choices=("quick", "paper"))
    ap.add_argument("--variants", type=int,
                    help="test environments, the first K (default: the budget's; paper: all)")
    ap.add_argument("--jobs", type=int, default=1,
                    help="tasks run at a time (each one process, its seeds in lockstep)")
    ap.add_argument("--runs", help="the study's --out: run folders <runs>/<task>/ilcl/<seed> "
                    "(default: the study's, runs/study or runs/quick/study)")
    ap.add_argument("--render", action="store_true",
                    help="run nothing: rewrite table1.md from table1.json (an entry without its "
                    "demonstrations' fingerprint gets it from its run folders' run.json)")
    args = ap.parse_args(argv)
    if args.render:
        if not paths(args.budget)[0].exists():
            ap.error(f"--render: no {paths(args.budget)[0].name} to render; run the tasks "
                     f"first (--tasks)")
        return render_only(args.budget, Path(args.runs) if args.runs
                           else default_study_out(args.budget))
    tasks = list(TASKS) if args.tasks == ["all"] else args.tasks
    for t in tasks:
        if t not in TASKS:
            ap.error(f"--tasks: unknown task {t!r} (known: {', '.join(TASKS)}, all)")
    if args.jobs < 1:
        ap.error(f"--jobs must be >= 1, got {args.jobs}")
    command = "python benchmarks/table1.py " + " ".join(sys.argv[1:] if argv is None else argv)
    json_path, md_path = paths(args.budget)
    data = load(json_path, args.budget)
    t0 = time.perf_counter()

    def done(task: str, record: dict) -> None:
        record.update(commit=commit(), command=command)
        recs = [r for r in data["tasks"].get(task, {}).get("seeds", [])
                if r["seed"] != record["seed"]] + [record]
        data["tasks"][task] = task_entry(task, recs)
        data["tasks"] = {t: data["tasks"][t] for t in TASKS if t in data["tasks"]}
        write(data, args.budget, command)
        s, o = record["selected"], record["oracle"]
        print(f"{task} seed {record['seed']}: Eq. (13) {s['formula_unicode']} (round "
              f"{s['round']}) train VR {s['train']['vr']:.1f}% REW {s['train']['rew']:.3f} | "
              f"test VR {s['test']['vr']:.1f}% REW {s['test']['rew']:.3f} | {ORACLE_LABEL} "
              f"{o['formula_unicode']} (round {o['round']}) VR {o['train']['vr']:.1f}% REW "
              f"{o['train']['rew']:.3f} | {record['wall_s'] / 60:.1f} min "
              f"({(time.perf_counter() - t0) / 60:.1f} min so far)", flush=True)

    if len(set(args.seeds)) != len(args.seeds):
        ap.error(f"--seeds must be distinct, got {' '.join(map(str, args.seeds))}")
    runs = Path(args.runs) if args.runs else default_study_out(args.budget)
    kw = dict(budget=args.budget, variants=args.variants)

    def folders(task: str) -> list[Path]:
        return [cell_folder(runs, task, "ilcl", s) for s in args.seeds]

    failed: list[str] = []

    def finished(task: str, records) -> None:
        """Write a task's records, or report its failure at once and go on with the others
        (with --jobs 2 an exception would otherwise wait for the other task and lose it)."""
        try:
            records = records()
        except Exception as e:
            failed.append(task)
            print(f"{task}: FAILED, its run folders keep what finished (rerun to resume): "
                  f"{type(e).__name__}: {e}", file=sys.stderr, flush=True)
            traceback.print_exception(e)
            return
        for record in records:
            done(task, record)

    if args.jobs == 1:
        for task in tasks:
            finished(task, lambda: task_records(task, args.seeds, folders=folders(task), **kw))
    else:
        with ProcessPoolExecutor(args.jobs, mp_context=get_context("spawn")) as pool:
            futures = {pool.submit(task_records, task, args.seeds, folders=folders(task), **kw):
                       task for task in tasks}
            for f in as_completed(futures):
                finished(futures[f], f.result)
    for task in tasks:
        if task not in failed:
            for a in data["tasks"][task]["acceptance"]:
                print(f"{task}: {a['target']}: {'met' if a['met'] else 'NOT met'}")
    if failed:
        raise SystemExit(f"error: {', '.join(failed)} failed (see above); the other tasks' "
                         f"results are in {md_path} and {json_path}")
    print(f"wrote {md_path} and {json_path}")


if __name__ == "__main__":
    main()
