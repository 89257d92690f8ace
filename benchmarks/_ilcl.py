"""Shared by the ILCL benchmarks (``table1.py``, ``ilcl_navigation.py``): the seeds of a task
learned in lockstep and transferred as one ensemble, each seed's run as a JSON record (learned
and transferred with resume, so an interrupted benchmark continues where it stopped), and the
markdown tables of the records.

A record: ``{"seed", "task", "run", "selected": {"formula", "formula_unicode", "round", "train",
"test"}, "oracle": {...the same without "test"}, "test_per_env": {variant: metrics}, "rounds":
[ILCLResult.history], "wall_s"}`` with metrics ``{"vr", "rew", "tr", "n"}``; ``selected`` is
Eq. (13)'s choice, ``oracle`` the seed's lowest-VR round (``ilcl.oracle_selection``, printed as
"oracle (Table I)").
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from ilcl_lite.cli import default_out
from ilcl_lite.harness import git_commit as commit  # noqa: F401  (the scripts' import)
from ilcl_lite.harness import transfer_seconds
from ilcl_lite.ilcl import ORACLE_LABEL, learn, oracle_selection, transfer
from ilcl_lite.metrics import Metrics

def results_files(folder: Path, stem: str, budget: str, main_budget: str) -> tuple[Path, Path]:
    """``(<stem>.json, <stem>.md)`` in ``folder`` for ``main_budget``, else
    ``<stem>_<budget>.*`` (a smoke run never overwrites the main results)."""
    name = stem if budget == main_budget else f"{stem}_{budget}"
    return folder / f"{name}.json", folder / f"{name}.md"


def load_results(path: Path, budget: str, key: str) -> dict:
    """The results json at ``path`` (``{"budget": budget, key: {}}`` if absent); exits with an
    error line if it holds another budget's results."""
    if not path.exists():
        return {"budget": budget, key: {}}
    data = json.loads(path.read_text())
    if data.get("budget") != budget:
        raise SystemExit(f"error: {path} holds the {data.get('budget')!r} budget, not {budget!r}")
    return data


def metrics(m: Metrics) -> dict:
    """``{"vr", "rew", "tr", "n"}`` of a Metrics."""
    return {"vr": float(m.vr), "rew": float(m.rew), "tr": float(m.tr), "n": int(m.n)}


def run_folder(task: str, seed: int, budget: str, runs: str | Path = "runs") -> Path:
    """``<runs>/[quick/]<task>/<seed>``: the CLI's default run folder under ``runs``."""
    return Path(runs) / default_out(task, seed, budget).relative_to("runs")


def task_records(task: str, seeds, budget: str, variants: int | None = None,
                 runs: str | Path = "runs", progress: bool = False,
                 folders: list[Path] | None = None) -> list[dict]:
    """Learn (resume) the seeds of a task in lockstep (``learn(seeds=...)``: one Logic-CRL
    ensemble per round) and transfer every (seed, test environment) pair as one ensemble
    (resume per pair); one record per seed, in the order of ``seeds``, each written to its run
    folder's ``result.json``.  The run folders: ``folders`` (one per seed, siblings named by
    the seed), else :func:`run_folder` under ``runs``."""
    seeds = [int(s) for s in seeds]
    outs = [Path(f) for f in folders] if folders is not None else \
        [run_folder(task, s, budget, runs) for s in seeds]
    if [o.name for o in outs] != [str(s) for s in seeds] or len({o.parent for o in outs}) != 1:
        raise ValueError(f"folders must be siblings named by the seeds {seeds}, got "
                         f"{[str(o) for o in outs]}")
    results = learn(task, budget=budget, seeds=seeds, out_dir=outs[0].parent, resume=True,
                    progress=progress)
    transfers = transfer(results, variants=variants, out_dir=outs, progress=progress)
    records = []
    for result, tr, out in zip(results, transfers, outs):
        result.write(out)
        oracle = oracle_selection(result)
        wall = sum(h["seconds"] for h in result.history) + transfer_seconds(out)
        records.append({
            "seed": result.seed, "task": task, "run": str(out),
            "selected": {"formula": result.constraint,
                         "formula_unicode": result.extra["formula_unicode"],
                         "round": result.selected, "train": metrics(result.metrics["train"]),
                         "test": metrics(tr["mean"])},
            "oracle": {"formula": oracle.formula,
                       "formula_unicode": result.history[oracle.round]["formula_unicode"],
                       "round": oracle.round, "train": metrics(oracle.metrics)},
            "test_per_env": {str(v): metrics(m) for v, m in tr["per_env"].items()},
            "rounds": result.history, "wall_s": float(wall)})
    return records


def seed_record(task: str, seed: int, budget: str, variants: int | None = None,
                runs: str | Path = "runs", progress: bool = False) -> dict:
    """:func:`task_records` of one seed: learn (resume) and transfer (resume per test
    environment) it; its record."""
    return task_records(task, [seed], budget, variants, runs, progress)[0]


def oracle_of(records: list[dict]) -> dict:
    """Table I's choice over every round of every record: ``{"seed", "round", "formula",
    "formula_unicode", "train"}``."""
    c = oracle_selection({r["seed"]: r["rounds"] for r in records})
    h = next(r for r in records if r["seed"] == c.seed)["rounds"][c.round]
    return {"seed": c.seed, "round": c.round, "formula": c.formula,
            "formula_unicode": h["formula_unicode"], "train": metrics(c.metrics)}


def spread(values) -> str:
    """``mean ± std (max m)`` of per-seed values (population std; one seed: the value)."""
    v = np.asarray(values, dtype=float)
    if len(v) == 1:
        return _num(v[0])
    return f"{_num(v.mean())} ± {_num(v.std())} (max {_num(v.max())})"


def _num(x: float) -> str:
    if not math.isfinite(x):
        return str(x)
    if x != 0 and abs(x) < 0.01:
        return f"{x:.1e}"
    return f"{x:.3f}" if abs(x) < 10 else f"{x:.1f}"


def cell(text: str) -> str:
    """A formula in a markdown table cell (``|`` escaped)."""
    return "`" + text.replace("|", "\\|") + "`"


def rounds_table(records: list[dict]) -> list[str]:
    """Markdown: every round of every record (GT scores of the round's policy, train split)."""
    lines = [f"Every policy of every seed (train split, GT): round 0 is the reward-only pi_1. "
             f"**E13** marks Eq. (13)'s choice (lowest action error, the rule a user gets), "
             f"**O** the seed's {ORACLE_LABEL} choice (lowest VR). *mined*: learner "
             f"trajectories Eq. (6) counted; *above expert*: of the round's own, those earning "
             f"at least the expert's return from the same initial state.", "",
             "| seed | round | formula | Eq. (6) fitness | VR % | REW | TR | action error | "
             "learner set | mined | above expert | |",
             "|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---|"]
    for r in records:
        for h in r["rounds"]:
            mark = " ".join(m for m, k in (("E13", r["selected"]["round"]),
                                           ("O", r["oracle"]["round"])) if k == h["round"])
            lines.append(
                f"| {r['seed']} | {h['round']} | {cell(h['formula_unicode'])} | "
                f"{h['fitness']:.3f} | {h['VR']:.1f} | {h['REW']:.3f} | {h['TR']:.4f} | "
                f"{h['action_error']:.4f} | {h['n_learner']} | {_opt(h.get('n_mined'))} | "
                f"{_opt(h.get('n_above_expert'))} | {mark} |")
    return lines


def _opt(x) -> str:
    return "–" if x is None else str(x)


def transfer_table(records: list[dict]) -> list[str]:
    """Markdown: VR % / REW of the selected constraint's fresh policy per test environment."""
    envs = sorted({v for r in records for v in r["test_per_env"]}, key=int)
    lines = ["VR % / REW of the fresh Logic-CRL policy under the Eq. (13)-selected constraint.",
             "", "| seed | " + " | ".join(f"env {v}" for v in envs) + " |",
             "|---:|" + "---|" * len(envs)]
    for r in records:
        per = r["test_per_env"]
        lines.append(f"| {r['seed']} | " + " | ".join(
            f"{per[v]['vr']:.1f} / {per[v]['rew']:.3f}" if v in per else "–" for v in envs)
            + " |")
    return lines
