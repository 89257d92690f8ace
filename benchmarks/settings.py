"""The unpinned settings of ILCL (issue "Table I on all four tasks", decision 5), measured at a
reduced budget on all four tasks; the defaults they pick.

Besides decision 5's settings, two more are measured the same way: the learner filter of decision
2 (Eq. (3)'s premise) and Logic-CRL's network width (the paper gives none; 128 beat 64 under GT
on Navigation-GT1, ``crl_navigation_hidden-128.md``).

Every variant is one setting changed from the baseline (the defaults before this sweep chose new
ones: ``ILCLConfig()`` with :data:`PRE_SWEEP`), as a dict of ``ILCLConfig`` overrides
(:data:`VARIANTS`; a cell's recorded ``config`` is the budget's and the variant's overrides,
``learn`` gets them over :data:`PRE_SWEEP`).  A cell (variant, task) is
``ilcl.learn(task, seeds=[0, 1], config=<PRE_SWEEP + budget overrides + variant overrides>,
out_dir=<runs>/<variant>/<task>, resume=True)``: the two games in lockstep, one process per
cell (``--jobs 2``: two cells at a time), every finished round on disk.  Every cell uses one
torch thread whatever ``--jobs``, so its floating point does not depend on it: the game is
chaotic (in the smoke run, wiping seed 0's round-1 thresholds mined 1e-9 apart gave train VR
100% and 86%).
A cell already in the results file with the same config and seeds is skipped; a cell whose run
was killed resumes from its last finished round.  The results file is rewritten after every
cell (command, commit and wall time per cell).  A variant that changes nothing on a task (the
wiping mining-step cap on the other three) reuses the baseline's cell there.

Settings are chosen on the train split only (the issue forbids tuning on the test split): the
scores are each round's ``n_eval`` deterministic episodes under GT in the train environments,
nothing is transferred.  Per cell: the Eq. (13)-selected formula and its train VR / REW / TR
(mean over seeds and per seed), the oracle (Table I) formula over both seeds
(``ilcl.oracle_selection``, it reads GT) and the Eq. (6) fitness of every round.

Chosen defaults (:func:`chosen_defaults`, the issue's rule "the lowest Eq. (13)-selected VR at
REW >= 0.8 overall"): per setting, among its values (the baseline's and its variants'), the one
whose cells have the lowest VR averaged over the four tasks (each task's mean over seeds), among
the values whose every task has a mean REW >= 0.8; when no value qualifies, the one with the
highest REW averaged over the tasks.  A cell whose ``learn`` raises ValueError (the setting
cannot run on that task's data: the learner filter on peg, where no learner out-earns the
expert) is recorded as "cannot run" with the message, is not retried, and its value is never
chosen.  A setting is undecided until all its cells are finished.
Each setting is measured alone from the baseline: the chosen values are not measured together.

    python benchmarks/settings.py [--variants all] [--tasks all] [--jobs 1] [--budget reduced]
                                  [--runs runs/settings] [--dry-run]

``--budget tiny`` (the quick preset, cut further) is the smoke test: it writes
``settings_tiny.{md,json}`` under ``runs/settings_tiny/``, never settings.md.  ``--dry-run``
prints the plan and the estimated core-hours of the cells still to run, from the seconds per
trained env step measured in the results files (this budget's finished cells, else the tiny
smoke run's).
"""

from __future__ import annotations

import argparse
import functools
import json
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from datetime import datetime, timezone
from multiprocessing import get_context
from pathlib import Path
from typing import Callable, NamedTuple

import numpy as np
from _ilcl import cell as md_cell
from _ilcl import commit, load_results, results_files
from table1 import PAPER
from tqdm.auto import tqdm

from ilcl_lite.configs import flat_sets, make_config, merge
from ilcl_lite.data import load_demos
from ilcl_lite.harness import torch_threads
from ilcl_lite.ilcl import ORACLE_LABEL, PRESETS, ILCLConfig, learn, oracle_selection
from ilcl_lite.task_specs import TASKS, get_task

RESULTS = Path(__file__).resolve().parent / "results"
# Repository paths read that other benchmark scripts write, and paths written (benchmarks/ORDER).
NEEDS: list[str] = []
WRITES: list[str] = ["benchmarks/results/settings.md", "benchmarks/results/settings.json",
                     "benchmarks/results/settings_tiny.md",
                     "benchmarks/results/settings_tiny.json",
                     "runs/settings[_tiny]/<variant>/<task>/<seed>/"]

SEEDS = [0, 1]
REW_MIN = 0.8
"""The issue's REW floor of the chosen defaults."""
PER_TASK_REW_SLACK = 0.1
""":func:`chosen_per_task`'s REW bound: the paper's Table I REW of the task minus this."""
BUDGETS = {
    "reduced": ("paper", {"rounds": 3, "crl": {"total_steps": 30_000},
                          "reward_only_steps": 15_000, "n_eval": 300}),
    "tiny": ("quick", {"rounds": 1, "crl": {"total_steps": 3_000}, "reward_only_steps": 2_000,
                       "n_eval": 50, "n_learner": 20}),
}
"""budget -> (the ILCL preset, the overrides over it).  ``reduced``: the paper preset with 3
rounds, 30k Logic-CRL steps per round, 15k reward-only steps and 300 evaluation episodes (the
paper's: 5, 60k, 30k, 1000); ``tiny``: the quick preset cut to one round of 3k steps (smoke)."""
UPSILON_SHARE = 0.1
"""Per-task Upsilon of Eq. (10): this share of the median, over the GT constraint's features,
of each feature's range over the demonstrations (:func:`task_upsilon`)."""
ANYTIME = {"max_generations": 50, "patience": 3, "exact_size": 8, "returns": "smallest",
           "thresholds": "midway"}
"""``MiningConfig()``'s anytime search, as overrides of the game's ``MiningConfig.paper``
(``expert_margin`` stays the game's 1%)."""


@functools.lru_cache(maxsize=None)
def task_upsilon(task: str) -> float:
    """Upsilon of Eq. (10) scaled to ``task``'s constrained features: UPSILON_SHARE x the median
    over the GT features (those mining may use) of max - min over the demonstrations' states,
    so a violation of a tenth of a typical constrained feature's spread costs the full dense
    share (1 - alpha) of Eq. (10)."""
    spec = get_task(task)
    states = np.asarray(load_demos(spec.name).states)[..., list(spec.gt_features)]
    ranges = states.max(axis=(0, 1)) - states.min(axis=(0, 1))        # (n_gt,)
    return float(f"{UPSILON_SHARE * float(np.median(ranges)):.3g}")


class Variant(NamedTuple):
    """One setting changed from the baseline: ``overrides(task)`` the ILCLConfig overrides."""

    name: str
    setting: str
    value: str
    overrides: Callable[[str], dict]


def _same(over: dict) -> Callable[[str], dict]:
    return lambda task: over


_PRE_SWEEP_CRL = {"hidden": 64, "actor_lr": 4e-3, "critic_lr": 4e-3}
PRE_SWEEP = {"mining": {"expert_margin": 0.01}, "task_mining_cap": False,
             "crl": _PRE_SWEEP_CRL, "transfer_crl": _PRE_SWEEP_CRL}
"""The defaults before the sweep, the baseline every cell starts from (``ILCLConfig()`` now holds
the values the sweep picked: margin 0, wiping's cap, width 128; and wiping's learning rates,
``ilcl.TASK_DEFAULTS``)."""
BASELINE = "baseline"
VARIANTS = [
    Variant(BASELINE, "(all)", "the defaults before the sweep", _same({})),
    Variant("margin0", "expert margin", "0 (the paper's rho > 0)",
            _same({"mining": {"expert_margin": 0.0}})),
    Variant("maxmargin", "expert margin", "max-margin (margin 0, thresholds midway)",
            _same({"mining": {"expert_margin": 0.0, "thresholds": "midway"}})),
    Variant("anytime", "mining budget", "anytime search (MiningConfig(), margin 1%)",
            _same({"mining": ANYTIME})),
    Variant("zeta0.003", "zeta of Eq. (9)", "0.003", _same({"mining": {"zeta": 0.003}})),
    Variant("factor_one", "penalty factor of Eq. (9)", "1 (no population mean)",
            _same({"mining": {"penalty_factor": "one"}})),
    Variant("smallest", "mining returns", "the Eq. (6) maximiser (smallest tree)",
            _same({"mining": {"returns": "smallest"}})),
    Variant("wipe_cap4", "wiping mining-step cap", "4 generations on wiping",
            lambda task: {"mining": {"max_generations": 4}} if task == "wiping" else {}),
    Variant("upsilon_task", "Upsilon of Eq. (10)", f"per task ({UPSILON_SHARE:g} x median GT "
            f"feature range)", lambda task: {"crl": {"upsilon": task_upsilon(task)}}),
    Variant("reward_cap0", "IV-C accepting-state reward", "reward_cap 0 outside accepting",
            _same({"crl": {"reward_cap": 0.0}, "transfer_crl": {"reward_cap": 0.0}})),
    Variant("learner_filter", "learner set of Eq. (6)", "only learners out-earning the expert",
            _same({"learner_filter": True})),
    Variant("hidden128", "Logic-CRL network width", "128 (both hidden layers)",
            _same({"crl": {"hidden": 128}, "transfer_crl": {"hidden": 128}})),
]
"""The variants, each one setting changed from the baseline."""
BASELINE_VALUE = {"expert margin": "1% of the range", "mining budget": "the paper's 5 steps",
                  "zeta of Eq. (9)": "0.01", "penalty factor of Eq. (9)": "population mean",
                  "mining returns": "the Eq. (9) winner", "wiping mining-step cap":
                  "5 generations", "Upsilon of Eq. (10)": "1.0",
                  "IV-C accepting-state reward": "no cap",
                  "learner set of Eq. (6)": "every learner trajectory",
                  "Logic-CRL network width": "64"}
"""What the baseline holds for each setting."""
BY_NAME = {v.name: v for v in VARIANTS}


def cell_config(variant: str, task: str, budget: str) -> dict:
    """The overrides ``learn`` gets for a cell: the budget's, then the variant's."""
    return merge(BUDGETS[budget][1], BY_NAME[variant].overrides(task))


def runs_of(variant: str, task: str) -> tuple[str, str]:
    """The (variant, task) cell whose run serves this one: the baseline's where the variant
    changes nothing on ``task``."""
    if variant != BASELINE and not BY_NAME[variant].overrides(task):
        return BASELINE, task
    return variant, task


def trained_steps(config: dict, budget: str) -> int:
    """SAC env steps one seed of a cell trains: reward-only plus every round's."""
    cfg = make_config(ILCLConfig, config, BUDGETS[budget][0], PRESETS)
    return int(cfg.reward_only_steps + cfg.rounds * cfg.crl.total_steps)


@functools.lru_cache(maxsize=None)
def demos_of(task: str) -> str:
    """The fingerprint of ``task``'s demonstrations (a cell learned on others is stale)."""
    return load_demos(get_task(task).name).fingerprint()


def plan(variants: list[str], tasks: list[str], budget: str, done: dict) -> list[dict]:
    """The cells to report, in order: ``{"variant", "task", "runs_as", "config", "status"}``
    (status: "done" when the results hold it with this config, seeds and demonstrations,
    "alias" when it reuses the baseline's cell, else "todo")."""
    out = []
    for v in variants:
        for t in tasks:
            src = runs_of(v, t)
            config = cell_config(*src, budget)
            key = f"{src[0]}/{src[1]}"
            held = done.get(key)
            fresh = held is not None and held["config"] == config and held["seeds"] == SEEDS \
                and held.get("demos") == demos_of(t)
            status = "alias" if src != (v, t) else "done" if fresh else "todo"
            out.append({"variant": v, "task": t, "runs_as": key, "config": config,
                        "status": status})
    return out


def _metrics(vr, rew, tr, n) -> dict:
    return {"vr": float(vr), "rew": float(rew), "tr": float(tr), "n": int(n)}


def cell_record(results, variant: str, task: str, config: dict, wall: float,
                steps: int) -> dict:
    """The JSON record of a finished cell from its ILCLResults (one per seed)."""
    seeds = []
    for r in results:
        m = r.metrics["train"]
        seeds.append({
            "seed": int(r.seed),
            "selected": {"formula": r.constraint, "formula_unicode": r.extra["formula_unicode"],
                         "round": int(r.selected), "train": _metrics(m.vr, m.rew, m.tr, m.n)},
            "fitness": [h["fitness"] for h in r.history],
            "rounds": r.history})
    histories = {s["seed"]: s["rounds"] for s in seeds}
    o = oracle_selection(histories)
    h = histories[o.seed][o.round]
    mean = {k: float(np.mean([s["selected"]["train"][k] for s in seeds]))
            for k in ("vr", "rew", "tr")}
    compute = float(sum(x.get("seconds", 0.0) for s in seeds for x in s["rounds"]))
    return {"variant": variant, "task": task, "config": config, "seeds": [s["seed"] for s in
                                                                             seeds],
            "per_seed": seeds, "selected_mean": mean,
            "oracle": {"seed": o.seed, "round": o.round, "formula": o.formula,
                       "formula_unicode": h.get("formula_unicode", o.formula),
                       "train": _metrics(o.metrics.vr, o.metrics.rew, o.metrics.tr,
                                         o.metrics.n)},
            "wall_s": float(wall), "compute_s": compute, "trained_steps": steps * len(seeds)}


def run_cell(variant: str, task: str, budget: str, runs: str, threads: int | None = 1) -> dict:
    """Learn (resume) one cell: both seeds in lockstep into ``<runs>/<variant>/<task>/<seed>``
    with ``threads`` torch threads (None: torch's default)."""
    config = cell_config(variant, task, budget)
    t0 = time.perf_counter()
    try:
        with torch_threads(threads):
            results = learn(task, budget=BUDGETS[budget][0], seeds=SEEDS,
                            config=merge(PRE_SWEEP, config),
                            out_dir=Path(runs) / variant / task, resume=True, progress=False)
    except ValueError as e:                    # the setting cannot run on this task's data
        record = {"variant": variant, "task": task, "config": config, "seeds": SEEDS,
                  "cannot_run": str(e), "wall_s": time.perf_counter() - t0, "compute_s": 0.0,
                  "trained_steps": 0}
    else:
        record = cell_record(results, variant, task, config, time.perf_counter() - t0,
                             trained_steps(config, budget))
    record["demos"] = demos_of(task)
    return record


# ---------------------------------------------------------------------------------------------
def _score(cells: dict, variant: str, tasks: list[str], rew_min: float = REW_MIN) -> dict | None:
    """A variant's ``{"vr", "rew"}`` (means over the tasks it ran on), ``"ok"`` (it ran on every
    task, each with REW >= ``rew_min``) and ``"cannot_run"`` ("task: reason; ..." or None), or None
    when one of its cells is missing."""
    got = {t: cells.get("/".join(runs_of(variant, t))) for t in tasks}
    if any(c is None for c in got.values()):
        return None
    ran = [c for c in got.values() if "cannot_run" not in c]
    cannot = "; ".join(f"{t}: {c['cannot_run']}" for t, c in got.items() if "cannot_run" in c)
    vr = [c["selected_mean"]["vr"] for c in ran]
    rew = [c["selected_mean"]["rew"] for c in ran]
    return {"vr": float(np.mean(vr)) if ran else None,
            "rew": float(np.mean(rew)) if ran else None,
            "ok": not cannot and min(rew) >= rew_min, "cannot_run": cannot or None}


def chosen_defaults(cells: dict, tasks: list[str], rew_min: float = REW_MIN) -> list[dict]:
    """Per setting, the issue's rule over its values (the baseline and its variants), REW
    bound ``rew_min``:
    ``{"setting", "values": [{"variant", "value", "vr", "rew", "ok", "cannot_run"}], "chosen",
    "rule"}``; ``chosen`` is None (``rule`` says why) while a cell is missing.  A value that
    cannot run on some task (its cell records why) is never chosen.  ``cells``: "variant/task"
    -> cell record (its ``selected_mean``, or ``cannot_run``)."""
    out = []
    for setting in dict.fromkeys(v.setting for v in VARIANTS if v.name != BASELINE):
        names = [BASELINE] + [v.name for v in VARIANTS if v.setting == setting]
        values, missing = [], False
        for n in names:
            s = _score(cells, n, tasks, rew_min)
            missing |= s is None
            value = BASELINE_VALUE[setting] if n == BASELINE else BY_NAME[n].value
            values.append({"variant": n, "value": value,
                           **(s or {"vr": None, "rew": None, "ok": None, "cannot_run": None})})
        runnable = [v for v in values if v["cannot_run"] is None]
        if missing:
            chosen, rule = None, "undecided: cells missing"
        elif any(v["ok"] for v in values):
            ok = [v for v in values if v["ok"]]
            chosen = min(ok, key=lambda v: (v["vr"], -v["rew"],
                                            v["variant"] != BASELINE))["variant"]
            rule = f"lowest mean VR among REW >= {rew_min:g} on every task"
        elif runnable:
            best = max(runnable, key=lambda v: (v["rew"], -v["vr"], v["variant"] == BASELINE))
            chosen, rule = best["variant"], f"no value has REW >= {rew_min:g} on every task: " \
                                            f"highest mean REW"
        else:
            chosen, rule = None, "no value runs on every task"
        out.append({"setting": setting, "values": values, "chosen": chosen, "rule": rule})
    return out


def chosen_per_task(cells: dict, tasks: list[str]) -> dict[str, list[dict]]:
    """The rule of :func:`chosen_defaults` on each task alone, with that task's REW bound of
    the issue's acceptance for Eq. (13) (the paper's Table I REW minus 0.1, ``table1.PAPER``)
    instead of 0.8 on every task: task -> ``chosen_defaults(cells, [task], rew_min)``."""
    return {t: chosen_defaults(cells, [t], PAPER[t]["rew"] - PER_TASK_REW_SLACK) for t in tasks}


# ---------------------------------------------------------------------------------------------
def paths(budget: str) -> tuple[Path, Path]:
    return results_files(RESULTS, "settings", budget, "reduced")


def load(path: Path, budget: str) -> dict:
    return load_results(path, budget, "cells")


def rates(budget: str) -> dict[str, float]:
    """Measured seconds per trained env step per task (rounds' seconds, mining and evaluation
    included, over the SAC env steps of every seed), the least disturbed (smallest) over the
    task's cells, since the machine is shared: this budget's finished cells, else the tiny
    smoke run's; ``"*"`` the mean over the measured tasks."""
    for b in dict.fromkeys([budget, "tiny"]):
        path = paths(b)[0]
        if not path.exists():
            continue
        per: dict[str, list] = {}
        for c in json.loads(path.read_text()).get("cells", {}).values():
            if "cannot_run" in c:
                continue
            per.setdefault(c["task"], []).append((c["compute_s"], c["trained_steps"]))
        out = {t: min(s / n for s, n in v) for t, v in per.items()}
        if out:
            out["*"] = float(np.mean(list(out.values())))
            out["source"] = b
            return out
    return {}


def estimate(cells: list[dict], budget: str) -> tuple[float, str]:
    """Core-hours of the ``todo`` cells (one core per cell) from :func:`rates`, and a note."""
    r = rates(budget)
    if not r:
        return float("nan"), "no measured rate yet (run --budget tiny first)"
    todo = [c for c in cells if c["status"] == "todo"]
    total = sum(r.get(c["task"], r["*"]) * trained_steps(c["config"], budget) * len(SEEDS)
                for c in todo)
    missing = sorted({c["task"] for c in todo} - set(r))
    note = (f"from the {r['source']} cells' measured s per trained env step ("
            + ", ".join(f"{t} {v * 1e3:.2f} ms" for t, v in r.items()
                        if t not in ("*", "source"))
            + (f"; {', '.join(missing)} at their mean" if missing else "") + ")")
    return total / 3600, note


# ---------------------------------------------------------------------------------------------
def _f(x, digits=1) -> str:
    return "–" if x is None else f"{x:.{digits}f}"


def _runs_by(cells: dict) -> dict[str, set]:
    """The commands that ran the cells -> the commits they ran at."""
    out: dict[str, set] = {}
    for c in cells.values():
        out.setdefault(c.get("command", "?"), set()).add(c.get("commit", "?"))
    return out


def render(data: dict, tasks_rule: list[str]) -> str:
    """settings.md from settings.json's ``data``."""
    budget = data["budget"]
    preset, over = BUDGETS[budget]
    cells = data["cells"]
    lines = [f"# The unpinned settings of ILCL ({budget} budget)", "",
             f"Written by `{data['command']}` at commit {data['commit']}, {data['written']}; "
             f"{sum(c['compute_s'] for c in cells.values()) / 3600:.2f} h of ILCL in all "
             f"(the rounds' recorded seconds summed over seeds and cells, resumed rounds "
             f"included; 2 shared CPU cores). Each cell: `ilcl.learn(task, seeds={SEEDS}, "
             f"config=...)`, the seeds in lockstep, one process. The cells were run by "
             + "; ".join(f"`{cmd}` at {', '.join(sorted(commits))}" for cmd, commits in
                         _runs_by(cells).items()) + ".", "",
             f"**Budget** (`{budget}`): the `{preset}` preset with "
             + ", ".join(f"`{s}`" for s in flat_sets(over))
             + ". No transfer: settings are chosen on the train split only (each round's "
               "`n_eval` deterministic episodes under GT); the issue forbids tuning on the "
               "test split."
             + (" A smoke test of the script, not evidence: the quick preset mines 2 "
                "generations, so `wipe_cap4` (4) is no cap here." if budget == "tiny" else ""),
             "",
             "**Variants**, each one setting changed from the baseline (the defaults before "
             "this sweep: `ILCLConfig()` with " + ", ".join(f"`{s}`" for s in
                                                            flat_sets(PRE_SWEEP))
             + "; zeta 0.01, Upsilon 1, no reward cap):", "",
             "| variant | setting | value | overrides |", "|---|---|---|---|"]
    for v in VARIANTS:
        over_t = {t: v.overrides(t) for t in TASKS}
        if len({json.dumps(o, sort_keys=True) for o in over_t.values()}) == 1:
            text = ", ".join(f"`{s}`" for s in flat_sets(next(iter(over_t.values())))) or "–"
        else:
            text = "; ".join(f"{t}: " + (", ".join(f"`{s}`" for s in flat_sets(o)) or
                                         "as baseline") for t, o in over_t.items())
        lines.append(f"| {v.name} | {v.setting} | {v.value} | {text} |")
    lines += ["", "Notes on the variants:", "",
              "- *max-margin*: `mining.thresholds=\"midway\"` "
              "(`thresholds.readable_thresholds`) moves each threshold of the returned tree to "
              "the middle of the interval over which the tree classifies every expert and "
              "learner trace as it does now. For an atom that cuts learners this is the issue's "
              "rule, midway between the expert's tightest value and the nearest learner value "
              "the atom must cut, with one difference: the interval also stops at an accepted "
              "learner whose verdict would flip, so where such a learner lies closer than the "
              "experts the threshold is midway to it instead (the rule never changes what the "
              "tree accepts). It is paired with margin 0, so the margin comes from the "
              "midpoint alone.",
              "- *margin 0*: `mining.expert_margin=0` is the paper's rho > 0. Eq. (6) rejects "
              "an expert at rho = 0, so a threshold cannot sit on the expert's value: the fit "
              "keeps its smallest margin, 1e-6 of the range (`MiningConfig.fit_margin`, the "
              "same fit as `MiningConfig()`'s default margin).",
              f"- *Upsilon per task*: {UPSILON_SHARE:g} x the median, over the GT constraint's "
              "features (the ones mining may use), of each feature's range over the "
              "demonstrations, so a violation of a tenth of a typical constrained feature's "
              "spread costs the full dense share of Eq. (10): "
              + ", ".join(f"{t} {task_upsilon(t):g}" for t in TASKS) + ".",
              "- *penalty factor*: `mining.penalty_factor=\"one\"` replaces the population's "
              "mean Eq. (6) fitness in Eq. (9) by 1.",
              "- *learner filter*: `learner_filter=True` (issue decision 2, Eq. (3)'s premise): "
              "Eq. (6) counts only the learner trajectories whose return is at least the "
              "scripted expert's from the same initial state (`ilcl.expert_returns` rebuilds "
              "it from the episode's reset seed); Logic-CRL's replay is not filtered.", ""]
    for task in TASKS:
        rows = [(v.name, cells.get("/".join(runs_of(v.name, task)))) for v in VARIANTS]
        if not any(c for _, c in rows):
            continue
        lines += [f"## {task}", "", f"GT: `{get_task(task).gt_constraint}`. Eq. (13): the "
                  f"selected formula per seed, train VR % / REW / TR as mean (per seed); "
                  f"{ORACLE_LABEL}: the lowest-VR round over both seeds (reads GT); Eq. (6) "
                  f"fitness of rounds 1.. per seed; ILCL min: the rounds' recorded seconds summed "
                  f"over seeds; wall min: the call that finished the cell (short when it resumed "
                  f"finished rounds).", ""]
        stale = sorted({c["demos"] for _, c in rows if c and c.get("demos") != demos_of(task)})
        if stale:
            lines += [f"*These cells were learned on earlier demonstrations of {task} (fingerprint "
                      f"{', '.join(stale)}; today's are {demos_of(task)}): their numbers stand for "
                      f"those, and `--tasks {task}` would run them again (Upsilon per task as "
                      f"each cell's `config` records it).*", ""]
        lines += ["| variant | Eq. (13) formula per seed | VR % | REW | TR | "
                  f"{ORACLE_LABEL} | VR % | REW | fitness per round | ILCL min | wall min |",
                  "|---|---|---:|---:|---:|---|---:|---:|---|---:|---:|"]
        for name, c in rows:
            if c is None:
                lines.append(f"| {name} | not run | | | | | | | | | |")
                continue
            if "cannot_run" in c:
                lines.append(f"| {name} | cannot run: {md_cell(c['cannot_run'])} | | | | | | | "
                             f"| | {c['wall_s'] / 60:.1f} |")
                continue
            ps = c["per_seed"]
            sel = "; ".join(f"{md_cell(s['selected']['formula_unicode'])} "
                            f"(r{s['selected']['round']})" for s in ps)

            def per(k, d):
                return (f"{c['selected_mean'][k]:.{d}f} ("
                        + ", ".join(f"{s['selected']['train'][k]:.{d}f}" for s in ps) + ")")
            fit = "; ".join(" ".join(f"{x:.3f}" for x in s["fitness"][1:]) for s in ps)
            o = c["oracle"]
            alias = "" if runs_of(name, task) == (name, task) else " (= baseline)"
            lines.append(f"| {name}{alias} | {sel} | {per('vr', 1)} | {per('rew', 3)} | "
                         f"{per('tr', 3)} | {md_cell(o['formula_unicode'])} (seed {o['seed']} "
                         f"r{o['round']}) | {o['train']['vr']:.1f} | {o['train']['rew']:.3f} | "
                         f"{fit} | {c['compute_s'] / 60:.1f} | {c['wall_s'] / 60:.1f} |")
        lines.append("")
    lines += ["## Chosen defaults", "",
              f"Computed by `chosen_defaults` over {', '.join(tasks_rule)}: per setting, among "
              f"its values (the baseline's and its variants'), the lowest Eq. (13)-selected "
              f"train VR averaged over the tasks (each task's mean over seeds), among the values "
              f"whose every task has a mean REW >= {REW_MIN}; if none has, the highest REW "
              f"averaged over the tasks. Each setting is measured alone from the baseline; the "
              f"chosen values are not measured together.", "",
              "| setting | value | mean VR % | mean REW | REW >= 0.8 on every task | chosen |",
              "|---|---|---:|---:|---|---|"]
    for d in chosen_defaults(cells, tasks_rule):
        for v in d["values"]:
            mark = "**yes**" if v["variant"] == d["chosen"] else ""
            ok = "–" if v["ok"] is None else f"cannot run ({v['cannot_run']})" \
                if v["cannot_run"] else v["ok"]
            lines.append(f"| {d['setting']} | {v['value']} ({v['variant']}) | {_f(v['vr'])} | "
                         f"{_f(v['rew'], 3)} | {ok} | {mark} |")
        lines.append(f"| | *{d['rule']}* | | | | |")
    lines += ["", "## Chosen per task", "",
              f"Computed by `chosen_per_task`: the same rule on each task alone, with the REW "
              f"bound of the issue's Eq. (13) acceptance on that task (the paper's Table I REW "
              f"minus {PER_TASK_REW_SLACK}) instead of {REW_MIN} on every task. Two seeds per cell "
              f"at the reduced budget: read a choice as a candidate to measure at the paper "
              f"budget, not as settled. Only the settings whose choice differs from the baseline "
              f"are listed.",
              "", "| task | REW bound | setting | chosen | VR % | REW | baseline VR % | "
              "baseline REW | rule |", "|---|---:|---|---|---:|---:|---:|---:|---|"]
    for task, decided in chosen_per_task(cells, tasks_rule).items():
        for d in decided:
            if d["chosen"] in (None, BASELINE):
                continue
            got = {v["variant"]: v for v in d["values"]}
            c, b = got[d["chosen"]], got[BASELINE]
            lines.append(f"| {task} | {PAPER[task]['rew'] - PER_TASK_REW_SLACK:.2f} | "
                         f"{d['setting']} | {c['value']} ({d['chosen']}) | {_f(c['vr'])} | "
                         f"{_f(c['rew'], 3)} | {_f(b['vr'])} | {_f(b['rew'], 3)} | {d['rule']} |")
    return "\n".join(lines) + "\n"


def write(data: dict, tasks_rule: list[str]) -> None:
    json_path, md_path = paths(data["budget"])
    data.update(commit=commit(), written=f"{datetime.now(timezone.utc):%Y-%m-%d %H:%M} UTC",
                chosen=chosen_defaults(data["cells"], tasks_rule),
                chosen_per_task={t: {d["setting"]: d["chosen"] for d in ds} for t, ds in
                                 chosen_per_task(data["cells"], tasks_rule).items()})
    RESULTS.mkdir(parents=True, exist_ok=True)
    json_path.write_text(json.dumps(data, indent=1, default=_jsonable) + "\n")
    md_path.write_text(render(data, tasks_rule))


def _jsonable(x):
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    raise TypeError(f"not JSON-serialisable: {type(x).__name__}")


def _names(ap, flag: str, text: str, known: list[str]) -> list[str]:
    got = known if text == "all" else [s.strip() for s in text.split(",") if s.strip()]
    for g in got:
        if g not in known:
            ap.error(f"{flag}: unknown {g!r} (known: {', '.join(known)}, all)")
    return got


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--variants", default="all", help="comma-separated variant names or all")
    ap.add_argument("--tasks", default="all", help="comma-separated task names or all")
    ap.add_argument("--budget", default="reduced", choices=tuple(BUDGETS))
    ap.add_argument("--jobs", type=int, default=1, help="cells run at a time (one process each)")
    ap.add_argument("--runs", help="root of the run folders (default runs/settings[_tiny])")
    ap.add_argument("--dry-run", action="store_true", help="print the plan and the estimate")
    args = ap.parse_args(argv)
    variants = _names(ap, "--variants", args.variants, [v.name for v in VARIANTS])
    tasks = _names(ap, "--tasks", args.tasks, list(TASKS))
    if args.jobs < 1:
        ap.error(f"--jobs must be >= 1, got {args.jobs}")
    runs = args.runs or ("runs/settings" if args.budget == "reduced"
                         else f"runs/settings_{args.budget}")
    command = "python benchmarks/settings.py " + " ".join(sys.argv[1:] if argv is None else argv)
    json_path, md_path = paths(args.budget)
    data = load(json_path, args.budget)
    tasks_rule = list(TASKS) if args.budget == "reduced" else sorted(
        {c["task"] for c in data["cells"].values()} | set(tasks), key=list(TASKS).index)
    cells = plan(variants, tasks, args.budget, data["cells"])
    todo = list(dict.fromkeys(c["runs_as"] for c in cells if c["status"] == "todo"))
    hours, note = estimate([c for c in cells if c["runs_as"] in todo
                            and c["status"] == "todo"], args.budget)
    print(f"{args.budget} budget, seeds {SEEDS}, runs under {runs}/: {len(cells)} cells, "
          f"{len(todo)} to run")
    for c in cells:
        print(f"  {c['variant']:>12} / {c['task']:<15} {c['status']:<5} "
              + (f"(runs as {c['runs_as']}) " if c["status"] == "alias" else "")
              + (" ".join(flat_sets(BY_NAME[c['variant']].overrides(c['task']))) or "–"))
    print(f"estimated {hours:.1f} core-hours for the {len(todo)} cells to run, {note}; "
          f"wall ~ core-hours / --jobs")
    if args.dry_run:
        return
    data["command"] = command

    def done(record: dict) -> None:
        record.update(commit=commit(), command=command,
                      finished=f"{datetime.now(timezone.utc):%Y-%m-%d %H:%M} UTC")
        data["cells"][f"{record['variant']}/{record['task']}"] = record
        write(data, tasks_rule)
        bar.update()
        if "cannot_run" in record:
            bar.write(f"{record['variant']}/{record['task']}: cannot run: {record['cannot_run']}")
            return
        m = record["selected_mean"]
        bar.write(f"{record['variant']}/{record['task']}: Eq. (13) "
                  + "; ".join(s["selected"]["formula_unicode"] for s in record["per_seed"])
                  + f" train VR {m['vr']:.1f}% REW {m['rew']:.3f} | {ORACLE_LABEL} "
                  f"{record['oracle']['formula_unicode']} VR {record['oracle']['train']['vr']:.1f}%"
                  f" REW {record['oracle']['train']['rew']:.3f} | {record['wall_s'] / 60:.1f} min")

    bar = tqdm(total=len(todo), desc="settings cells", unit="cell", disable=not todo)
    jobs = [k.split("/") for k in todo]
    if args.jobs == 1:
        for v, t in jobs:
            done(run_cell(v, t, args.budget, runs))
    else:
        with ProcessPoolExecutor(args.jobs, mp_context=get_context("spawn"),
                                 max_tasks_per_child=1) as pool:
            futures = [pool.submit(run_cell, v, t, args.budget, runs) for v, t in jobs]
            for f in as_completed(futures):
                done(f.result())
    bar.close()
    if not todo and data["cells"]:
        write(data, tasks_rule)                   # nothing to run: the table from the results
    for d in chosen_defaults(data["cells"], tasks_rule):
        print(f"{d['setting']}: {d['chosen'] or '–'} ({d['rule']})")
    print(f"wrote {md_path} and {json_path}")


if __name__ == "__main__":
    main()
