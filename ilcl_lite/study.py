"""The study of Fig. 5 / Fig. 6: every method on every task, train and test, from one command.

    python -m ilcl_lite study --tasks all --methods all --seeds 0 1 2 --budget paper
                              [--backend local|ray] [--workers 2] [--address auto]
                              [--out runs/study] [--dry-run] [--set [METHOD:]KEY=VALUE ...]
    python -m ilcl_lite study collect [--out runs/study] [--results-dir benchmarks/results]

One idea: :func:`plan` the cells, :func:`run_jobs` them on a backend, :func:`collect` them.

- A **cell** (task, method, seed) is exactly the run folder ``python -m ilcl_lite learn``
  writes, at ``<out>/<task>/<method>/<seed>/`` (``run.json``, ``result.json`` with the train
  metrics and the transfer to the task's test environments, the test numbers of Fig. 5b).  A
  cell whose ``result.json`` holds the transfer is *done*: it is loaded, never recomputed, so a
  second identical call runs nothing.
- A **job** is one ``learn`` command (:attr:`Job.argv`, printed by ``--dry-run``).  ILCL and
  ILCL-Delay (``methods.LOCKSTEP``) run the seeds of a (task, method) not yet done as ONE job,
  ``learn --seeds ... --resume``: the games in lockstep, one Logic-CRL ensemble per round and
  one for every (seed, test environment) transfer pair; every finished round and transfer pair
  is on disk, so a killed job resumes where it stopped.  The baselines' ``learn`` takes one
  seed and keeps nothing before its end but the transfer records of the test environments,
  so each baseline cell is its own job (``learn --seed s``); an unfinished baseline cell starts
  again (its stale ``transfer/`` records, made by a policy that is gone, are deleted first).
- **Backends**: ``local``, a process pool of ``--workers`` (``spawn``, one process per job;
  ``--workers 1`` runs the jobs in this process); ``ray``, each job a Ray task with
  ``num_cpus`` the torch threads of its method's config (:func:`job_cpus`, 1 for every shipped
  method), results streamed back as they finish (``ray.wait``).  ``--address auto`` or a
  cluster address joins a running cluster (its nodes need ilcl_lite installed and ``--out`` on
  a shared file system); without ``--address`` a local Ray of ``--workers`` CPUs is started.
  A job's ``learn`` output goes to ``<out>/<task>/<method>/learn_<seeds>.log``; the study prints
  one line per finished cell under a progress bar over cells.
- ``--set KEY=VALUE`` sets a field of every planned method whose config has it,
  ``--set METHOD:KEY=VALUE`` one method's (``--set option-gail:total_steps=2000000``); each
  becomes that method's ``learn --set`` and is recorded in the run folders.
- ``--dry-run`` prints the cells (done / partial with its rounds / todo), the jobs with their
  commands and the estimated core-hours (:func:`estimate`).
- ``<out>/study.json`` records per finished cell the command, commit and seconds of the job
  that finished it, and every call's command, commit and wall time; :func:`collect` writes
  ``fig5.md`` (tables and the paper's claims checked one by one), ``fig5.json``, ``fig5.png``,
  ``fig6.png`` and ``fig5_curves.png`` (the option baselines' learning curves) from the run
  folders into ``--results-dir``; into ``benchmarks/results`` (paper-budget cells only) also
  each cell's ``run.json`` and ``result.json``, in ``study_cells/<task>/<method>/<seed>/``.
"""

from __future__ import annotations

import contextlib
import importlib.util
import json
import math
import shlex
import shutil
import time
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Callable, Iterable, Sequence

import numpy as np

from .harness import BUDGETS, git_commit, n_test_envs
from .methods import LOCKSTEP, METHODS, get_config
from .task_specs import TASKS

__all__ = ["StudyError", "Cell", "Job", "FIG5_METHODS", "RATES", "parse_names", "parse_sets",
           "default_study_out", "cell_folder", "plan", "job_cpus", "run_job", "run_jobs",
           "trained_steps", "estimate", "fitting_steps", "study", "collect", "CLAIM_VR"]

FIG5_METHODS = ("ilcl", "icrl", "tcl", "mticl", "option-gail", "hier-airl")
"""The methods of Fig. 5, in the paper's order (ILCL-Delay is Fig. 6's ablation)."""
BASELINES = FIG5_METHODS[1:]
OPTION_METHODS = ("option-gail", "hier-airl")
"""The baselines whose budget the issue sets by time (the paper's, or what fits 2 h a seed)."""
CURVE_POINTS = 200
"""Points per seed of a learning curve kept in fig5.json (and drawn)."""
CLAIM_VR = 85.9
"""The paper's floor of the baselines' test VR (%): every one exceeds it but Hier-AIRL on
wiping."""
RATES = {"ilcl": 5.5e-3, "ilcl-delay": 5.4e-3, "icrl": 3.9e-4, "mticl": 6.3e-4,
         "tcl": 7.1e-4, "option-gail": 5.5e-4, "hier-airl": 6.5e-4}
"""Core-seconds per trained env step (:func:`trained_steps`) of one cell, measured at the quick
budget on navigation-gt1, seed 0: the CPU seconds of the cell's job (``study.json``'s
``job_cpu_seconds``: imports, learning, scoring, transfer and figures) over its trained steps,
from ``study --budget quick --tasks navigation-gt1 --seeds 0 --workers 2`` at d39097d (2 shared
cores at a load of ~7; 20 min wall).  ILCL's quick cell spends most of its time scoring and
mining (38k steps, 209 CPU s); scaling a quick rate to the paper budget assumes those grow with
the steps, which over-counts where they weigh less."""
MAX_CELL_HOURS = 2.0
"""The issue's rule for Option-GAIL / Hier-AIRL: the paper budget if one seed fits this."""


class StudyError(ValueError):
    """Bad input to the study; ``flag`` names the command-line flag to change."""

    def __init__(self, flag: str, message: str):
        super().__init__(f"{flag}: {message}")
        self.flag = flag


# ---------------------------------------------------------------------------------------------
def parse_names(text: str, known: Sequence[str], flag: str) -> list[str]:
    """Comma-separated names (or ``all``) -> the names, in the order of ``known``."""
    got = [s.strip() for s in str(text).split(",") if s.strip()]
    if got == ["all"]:
        return list(known)
    bad = [g for g in got if g not in known]
    if bad or not got:
        raise StudyError(flag, f"unknown {', '.join(map(repr, bad)) or 'empty list'} (known: "
                               f"{', '.join(known)}; or all)")
    if len(set(got)) != len(got):
        raise StudyError(flag, f"a name is given twice in {text!r}")
    return [k for k in known if k in got]


def parse_sets(items: Iterable[str], methods: Sequence[str], budget: str) -> dict[str, dict]:
    """``--set [METHOD:]KEY=VALUE`` items -> ``{method: nested overrides}`` for the planned
    ``methods``: a plain key goes to every method whose config has its field, ``METHOD:KEY`` to
    that method.  A :class:`StudyError` (flag ``--set``) naming the item that fits no planned
    method or whose value the method's config refuses."""
    from .cli import _bad_sets
    from .configs import SetError
    from .configs import parse_sets as parse_one

    per: dict[str, list[str]] = {m: [] for m in methods}
    for item in items:
        head, colon, rest = str(item).partition(":")
        scoped = colon and "=" not in head
        if scoped:
            if head not in METHODS:
                raise StudyError("--set", f"{item}: unknown method {head!r} (known: "
                                          f"{', '.join(METHODS)})")
            if head not in per:
                raise StudyError("--set", f"{item}: method {head!r} is not in --methods")
            per[head].append(rest)
            continue
        takers = []
        for m in methods:
            try:
                parse_one(get_config(m)[0], [item])
                takers.append(m)
            except SetError as e:
                if "has no field" not in str(e):      # the field is there, the value is not
                    raise StudyError("--set", f"{item}: {m}: {e}") from None
        if not takers:
            try:                       # the first method's message names the unknown field
                parse_one(get_config(methods[0])[0], [item])
            except SetError as e:
                raise StudyError("--set", f"{item}: no planned method's config takes it "
                                          f"({', '.join(methods)}; {methods[0]}: {e})") from None
        for m in takers:
            per[m].append(item)
    out = {}
    for m, sets in per.items():
        cls, presets = get_config(m)
        try:
            over = parse_one(cls, sets)
        except SetError as e:
            raise StudyError("--set", f"{m}: {e}") from None
        problem = _bad_sets(m, cls, presets, budget, over)
        if problem:
            raise StudyError("--set", f"{m}: {problem.removeprefix('--set ')}")
        out[m] = over
    return out


def default_study_out(budget: str) -> Path:
    """``runs/study`` (paper), else ``runs/<budget>/study``, as ``learn``'s defaults."""
    return Path("runs") / ("" if budget == "paper" else budget) / "study"


def cell_folder(out, task: str, method: str, seed: int) -> Path:
    """The run folder of a cell: ``<out>/<task>/<method>/<seed>``."""
    return Path(out) / task / method / str(seed)


@dataclass(frozen=True)
class Cell:
    """One (task, method, seed) of the study and what its run folder holds."""

    task: str
    method: str
    seed: int
    folder: Path
    status: str
    """``done`` (result.json with its transfer), ``partial`` (ILCL rounds on disk) or ``todo``."""
    rounds: tuple[int, int] | None = None
    """ILCL: (finished rounds, rounds of the game incl. pi_1); None for the baselines."""


@dataclass(frozen=True)
class Job:
    """One ``learn`` command: the cells of ``seeds`` of one (task, method)."""

    task: str
    method: str
    seeds: tuple[int, ...]
    budget: str
    argv: tuple[str, ...]
    """``python -m ilcl_lite`` arguments (``learn ...``)."""
    root: Path
    """``<out>/<task>/<method>``: the seeds' run folders are ``root/<seed>``."""
    cpus: int

    @property
    def log(self) -> Path:
        return self.root / f"learn_{'-'.join(map(str, self.seeds))}.log"

    @property
    def command(self) -> str:
        return "python -m ilcl_lite " + shlex.join(self.argv)


def _read(path: Path) -> dict | None:
    try:
        d = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    return d if isinstance(d, dict) else None


def _game_rounds(method: str, budget: str, overrides: dict) -> int:
    return _config(method, budget, overrides).rounds + 1


def cell_status(folder: Path, task: str, method: str, seed: int, budget: str,
                overrides: dict) -> Cell:
    """The :class:`Cell` of a run folder; a :class:`StudyError` (flag ``--out``) if the folder
    holds a run of other settings (method, task, budget, seed, ``--set``)."""
    meta = _read(folder / "run.json")
    want = {"method": method, "task": task, "budget": budget, "seed": seed}
    if meta is not None:
        held = {k: meta.get(k) for k in want}
        held_over = meta.get("overrides") or {}
        now_over = json.loads(json.dumps(overrides or {}))          # tuples as run.json's lists
        if held != want or held_over != now_over:
            diff = sorted(k for k in want if held[k] != want[k]) + (
                ["--set overrides"] if held_over != now_over else [])
            raise StudyError("--out", f"{folder} holds a run of other settings "
                                      f"({', '.join(diff)}); use another --out or the "
                                      f"settings it was started with")
    rounds = None
    if method in LOCKSTEP:
        n = _game_rounds(method, budget, overrides)
        rounds = (sum((folder / f"round_{k}" / "round.json").exists() for k in range(n)), n)
    res = _read(folder / "result.json") if meta is not None else None
    if res is not None and res.get("seed") == seed and \
            ("transfer" in res or n_test_envs(task) == 0):
        return Cell(task, method, seed, folder, "done", rounds)
    status = "partial" if rounds and rounds[0] else "todo"
    return Cell(task, method, seed, folder, status, rounds)


def job_cpus(method: str, budget: str, overrides: dict) -> int:
    """The cores a job of ``method`` uses: the torch threads of its config (ILCL: Logic-CRL's
    ``crl.torch_threads``; baselines: ``ppo.torch_threads``); what Ray reserves.  Every
    shipped config sets 1; None (torch's default: every core) counts as 1 too."""
    from .configs import make_config

    cls, presets = get_config(method)
    if method in LOCKSTEP:
        from .ilcl import _config

        threads = _config(overrides or None, budget, method).crl.torch_threads
    else:
        threads = getattr(make_config(cls, overrides or None, budget, presets).ppo,
                          "torch_threads", 1)
    return max(1, int(threads or 1))


def plan(tasks: Sequence[str], methods: Sequence[str], seeds: Sequence[int], budget: str,
         out, sets: dict[str, dict] | None = None) -> tuple[list[Cell], list[Job]]:
    """The cells (task-major, then method, then seed) and the jobs of the cells not done.

    ``sets``: ``{method: overrides}`` (:func:`parse_sets`).  A lockstep method's seeds that are
    not done form one job (``learn --seeds ... --resume``); a baseline's each its own."""
    from .configs import flat_sets

    if budget not in BUDGETS:
        raise StudyError("--budget", f"must be one of {', '.join(BUDGETS)}, got {budget!r}")
    seeds = [int(s) for s in seeds]
    if not seeds or len(set(seeds)) != len(seeds):
        raise StudyError("--seeds", f"must be distinct and at least one, got "
                                    f"{' '.join(map(str, seeds))}")
    sets = sets or {}
    cells, jobs = [], []
    for task in tasks:
        for method in methods:
            over = sets.get(method) or {}
            mine = [cell_status(cell_folder(out, task, method, s), task, method, s, budget,
                                over) for s in seeds]
            cells += mine
            todo = tuple(c.seed for c in mine if c.status != "done")
            if not todo:
                continue
            root = Path(out) / task / method
            base = ["learn", "--task", task, "--method", method, "--budget", budget]
            extra = [x for item in flat_sets(over) for x in ("--set", item)] + ["--quiet"]
            groups = [todo] if method in LOCKSTEP else [(s,) for s in todo]
            for group in groups:
                if method in LOCKSTEP:
                    argv = base + ["--seeds", *map(str, group), "--out", str(root), "--resume"]
                else:
                    argv = base + ["--seed", str(group[0]), "--out", str(root / str(group[0]))]
                jobs.append(Job(task, method, group, budget, tuple(argv + extra), root,
                                job_cpus(method, budget, over)))
    return cells, jobs


# ---------------------------------------------------------------------------------------------
def run_job(job: Job) -> dict:
    """Run a job's ``learn`` command (in this process), its output appended to ``job.log``.

    Returns ``{"rc", "seconds", "cpu_seconds", "error"}``: ``rc`` the CLI's exit code,
    ``cpu_seconds`` this process's CPU time over the job (all threads: the core-seconds it
    used, whatever else loads the machine), ``error`` the last ``error:`` / traceback line
    when it failed.  A baseline cell that did not finish starts
    again: its stale ``transfer/`` records are deleted first."""
    from .cli import main

    if job.method not in LOCKSTEP:
        folder = job.root / str(job.seeds[0])
        if not (folder / "result.json").exists() and (folder / "transfer").exists():
            shutil.rmtree(folder / "transfer")
    job.root.mkdir(parents=True, exist_ok=True)
    t0, c0 = time.perf_counter(), time.process_time()
    rc, error = 1, ""
    with open(job.log, "a") as log, contextlib.redirect_stdout(log), \
            contextlib.redirect_stderr(log):
        print(f"# {datetime.now(timezone.utc):%Y-%m-%d %H:%M:%S} UTC: {job.command}",
              flush=True)
        try:
            rc = main(list(job.argv))
        except SystemExit as e:                     # argparse: a bad flag
            rc = e.code if isinstance(e.code, int) else 2
        except Exception as e:                      # a crash: the job fails, the study goes on
            import traceback

            traceback.print_exc()
            error = f"{type(e).__name__}: {e}"
        log.flush()
    if rc and not error:
        lines = [s for s in job.log.read_text().splitlines() if s.strip()]
        error = next((s for s in reversed(lines) if s.startswith("error:")),
                     lines[-1] if lines else f"exit code {rc}")
    return {"rc": int(rc) if rc is not None else 0, "seconds": time.perf_counter() - t0,
            "cpu_seconds": time.process_time() - c0,
            "error": error.splitlines()[0] if error else ""}


def _local(jobs: list[Job], workers: int):
    """Yield ``(job, outcome)`` as the jobs finish, ``workers`` at a time."""
    if workers == 1:
        for job in jobs:
            yield job, run_job(job)
        return
    from concurrent.futures import ProcessPoolExecutor, as_completed
    from multiprocessing import get_context

    with ProcessPoolExecutor(workers, mp_context=get_context("spawn"),
                             max_tasks_per_child=1) as pool:
        futures = {pool.submit(run_job, job): job for job in jobs}
        for f in as_completed(futures):
            try:
                outcome = f.result()
            except Exception as e:              # the worker died (killed, out of memory)
                outcome = _crashed(e)
            yield futures[f], outcome


def _crashed(e: BaseException) -> dict:
    """The outcome of a job whose process or Ray task died."""
    why = (str(e).strip().splitlines() or [""])[0]
    return {"rc": 1, "seconds": math.nan, "cpu_seconds": None,
            "error": f"{type(e).__name__}: {why}"}


def _ray(jobs: list[Job], workers: int, address: str | None):
    """Yield ``(job, outcome)`` as the Ray tasks finish (``ray.wait``), one task per job with
    ``num_cpus=job.cpus``."""
    import ray

    started = not ray.is_initialized()
    if started:
        if address:
            try:
                ray.init(address=address, log_to_driver=False)
            except (ConnectionError, RuntimeError, ValueError) as e:
                why = (str(e).strip().splitlines() or [type(e).__name__])[0]
                raise StudyError("--address", f"cannot join the Ray cluster at {address!r} "
                                              f"({why})") from None
        else:
            ray.init(num_cpus=workers, log_to_driver=False, include_dashboard=False)
    try:
        remote = ray.remote(run_job)
        pending = {remote.options(num_cpus=job.cpus).remote(job): job for job in jobs}
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            for ref in ready:
                try:
                    outcome = ray.get(ref)
                except Exception as e:          # ray.exceptions.RayError: the task died
                    outcome = _crashed(e)
                yield pending.pop(ref), outcome
    finally:
        if started:
            ray.shutdown()


def run_jobs(jobs: list[Job], backend: str = "local", workers: int = 1,
             address: str | None = None):
    """Yield ``(job, outcome)`` (:func:`run_job`'s dict) as the jobs finish on ``backend``."""
    if backend == "local":
        yield from _local(jobs, workers)
    elif backend == "ray":
        yield from _ray(jobs, workers, address)
    else:
        raise StudyError("--backend", f"must be local or ray, got {backend!r}")


def check_backend(backend: str, address: str | None) -> None:
    """A :class:`StudyError` if ``backend`` cannot run: Ray not installed, ``--address``
    without ray."""
    if backend not in ("local", "ray"):
        raise StudyError("--backend", f"must be local or ray, got {backend!r}")
    if address is not None and backend != "ray":
        raise StudyError("--address", "joins a Ray cluster: add --backend ray")
    if backend == "ray" and importlib.util.find_spec("ray") is None:
        raise StudyError("--backend ray", "Ray is not installed; pip install .[cluster] (the "
                                          "cluster extra, Ray 2.x)")


# ---------------------------------------------------------------------------------------------
def _config(method: str, budget: str, overrides: dict):
    if method in LOCKSTEP:
        from .ilcl import _config as ilcl_config

        return ilcl_config(overrides or None, budget, method)
    from .configs import make_config

    cls, presets = get_config(method)
    return make_config(cls, overrides or None, budget, presets)


def trained_steps(method: str, task: str, budget: str, overrides: dict | None = None,
                  done_rounds: int = 0, done_transfers: int = 0) -> int:
    """Env steps one cell trains (its RL, learning and transfer): ILCL the reward-only policy,
    every round's Logic-CRL and one Logic-CRL per test environment; the baselines their
    learning steps (``MTICL``: ``(1 + rounds * iters_per_round) * num_envs * T``) and one
    fresh policy per test environment.  ``done_*``: finished rounds / transfer pairs, left
    out (what a partial cell still trains)."""
    cfg = _config(method, budget, overrides or {})
    n_test = n_test_envs(task)
    if method in LOCKSTEP:
        n_test = n_test if cfg.transfer_variants is None else int(cfg.transfer_variants)
        learn = (0 if done_rounds else cfg.reward_only_steps) + \
            max(0, cfg.rounds - max(0, done_rounds - 1)) * cfg.crl.total_steps
        fresh = cfg.transfer_crl.total_steps
    elif method == "icrl":
        learn, fresh = cfg.n_iters * cfg.forward_steps, cfg.transfer_steps
    elif method == "mticl":
        learn = (1 + cfg.rounds * cfg.iters_per_round) * cfg.ppo.num_envs * \
            TASKS[task].horizon_train
        fresh = cfg.transfer_steps
    elif method == "tcl":
        learn, fresh = cfg.total_steps, cfg.transfer_steps
    else:                                             # option-gail, hier-airl
        learn, fresh = cfg.total_steps, cfg.fresh_steps
    return int(learn + max(0, n_test - done_transfers) * fresh)


def cell_seconds(folder: Path) -> float | None:
    """Recorded compute seconds of a done cell: ILCL its rounds' seconds, a baseline its
    ``wall_time``; plus the transfer records' seconds.  None if unreadable."""
    from .harness import transfer_seconds

    res = _read(folder / "result.json")
    if res is None:
        return None
    if res.get("method") in LOCKSTEP:
        learn = sum(float(h.get("seconds") or 0.0) for h in res.get("history", []))
    else:
        learn = float(res.get("wall_time") or 0.0)
    try:
        return learn + transfer_seconds(folder)
    except (OSError, ValueError):
        return None


def measured_rates(cells: list[Cell], budget: str, sets: dict,
                   log: dict | None = None) -> dict[tuple[str, str], float]:
    """``{(method, task): core-seconds per trained step}`` of the done cells, the smallest
    over a (method, task)'s cells (the least disturbed).  A cell the study finished in one job
    counts the job's CPU seconds (``study.json``, split evenly over its seeds); other cells
    their recorded seconds (:func:`cell_seconds`, wall time: high on a loaded machine)."""
    records = (log or {}).get("cells") or {}
    out: dict[tuple[str, str], float] = {}
    for c in cells:
        if c.status != "done":
            continue
        rec = records.get(f"{c.task}/{c.method}/{c.seed}") or {}
        cpu = rec.get("job_cpu_seconds")
        fresh = cpu is not None and rec.get("whole", False)
        s = cpu / len(rec.get("job_seeds") or [1]) if fresh else cell_seconds(c.folder)
        steps = trained_steps(c.method, c.task, budget, sets.get(c.method))
        if s and steps:
            key = (c.method, c.task)
            out[key] = min(out.get(key, math.inf), s / steps)
    return out


def estimate(cells: list[Cell], budget: str, sets: dict | None = None):
    """Core-hours of the cells not done: ``(total, {(task, method, seed): (hours, source)})``.

    Rate (core-seconds per :func:`trained_steps` step): the done cells of the same (method,
    task) in the study, else of the same method on another task, else :data:`RATES` (measured at
    the quick budget); a partial ILCL cell counts the rounds and transfer pairs it lacks."""
    sets = sets or {}
    out = cells[0].folder.parents[2] if cells else None
    rates = measured_rates(cells, budget, sets, _read(_log_path(out)) if out else None)
    per = {}
    for c in cells:
        if c.status == "done":
            continue
        if (c.method, c.task) in rates:
            rate, src = rates[(c.method, c.task)], "measured here"
        elif any(m == c.method for m, _ in rates):
            rate = min(r for (m, _), r in rates.items() if m == c.method)
            src = "measured here on another task"
        else:
            rate, src = RATES[c.method], "RATES (quick, navigation-gt1)"
        done_tr = len(list((c.folder / "transfer").glob("test_*.json"))) \
            if c.method in LOCKSTEP else 0
        steps = trained_steps(c.method, c.task, budget, sets.get(c.method),
                              c.rounds[0] if c.rounds else 0, done_tr)
        per[(c.task, c.method, c.seed)] = (rate * steps / 3600, src)
    return sum(h for h, _ in per.values()), per


def fitting_steps(per: dict, method: str, budget: str, overrides: dict):
    """``(worst core-hours per seed, N)`` when a cell of the option baseline ``method`` in
    ``per`` (:func:`estimate`'s) exceeds :data:`MAX_CELL_HOURS`: N the ``total_steps`` =
    ``fresh_steps`` (learning and each test environment's fresh policy) at which its slowest
    planned task fits, rounded down to 1000 steps; None if every cell fits."""
    worst, best = 0.0, None
    for (task, m, _), (hours, _) in per.items():
        if m != method:
            continue
        steps = trained_steps(method, task, budget, overrides) * MAX_CELL_HOURS / hours
        n = int((steps / (1 + n_test_envs(task)) + 1e-6) // 1000 * 1000)
        worst, best = max(worst, hours), n if best is None else min(best, n)
    return (worst, best) if worst > MAX_CELL_HOURS else None


# ---------------------------------------------------------------------------------------------
def _now() -> str:
    return f"{datetime.now(timezone.utc):%Y-%m-%d %H:%M} UTC"


def _log_path(out) -> Path:
    return Path(out) / "study.json"


def _record(out, update: Callable[[dict], None]) -> None:
    """Read ``<out>/study.json``, apply ``update``, write it back."""
    path = _log_path(out)
    data = _read(path) or {}
    data.setdefault("cells", {})
    data.setdefault("calls", [])
    update(data)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(data, indent=2) + "\n")
    tmp.replace(path)


def _fmt(x, spec: str) -> str:
    return "n/a" if x is None else format(x, spec)


def _metrics(m: dict | None) -> str:
    if not m:
        return "n/a"
    return (f"VR {_fmt(m.get('VR'), '5.1f')}% REW {_fmt(m.get('REW'), '.3f')} "
            f"TR {_fmt(m.get('TR'), '.4f')}")


def cell_line(folder: Path, task: str, method: str, seed: int) -> str:
    """The printed line of a finished cell: train and test metrics, compute minutes."""
    res = _read(folder / "result.json") or {}
    test = (res.get("transfer") or {}).get("mean")
    s = cell_seconds(folder)
    train = res.get("metrics", {}).get("train")
    return (f"{task} / {method} / seed {seed}: train {_metrics(train)}"
            f" | test {_metrics(test)} | {_fmt(None if s is None else s / 60, '.1f')} min")


def study(tasks: Sequence[str], methods: Sequence[str], seeds: Sequence[int], budget: str,
          out=None, backend: str = "local", workers: int = 1, address: str | None = None,
          sets: Sequence[str] = (), dry_run: bool = False, command: str | None = None,
          progress: bool = True, print_fn=print) -> int:
    """Plan, print the plan and estimate, run the jobs not done (unless ``dry_run``); returns
    the number of failed jobs.  ``tasks`` / ``methods``: names; bad input raises
    :class:`StudyError` naming the flag."""
    from tqdm.auto import tqdm

    check_backend(backend, address)
    if int(workers) < 1:
        raise StudyError("--workers", f"must be >= 1, got {workers}")
    if budget not in BUDGETS:
        raise StudyError("--budget", f"must be one of {', '.join(BUDGETS)}, got {budget!r}")
    for m in methods:                      # a budget some method has no preset of (class)
        try:
            _config(m, budget, {})
        except ValueError as e:
            raise StudyError("--budget", f"{m}: {e}; leave {m} out of --methods") from None
    out = Path(out) if out is not None else default_study_out(budget)
    if backend == "ray":                  # Ray workers need not share this process's cwd
        out = out.resolve()
    per_method = parse_sets(sets, methods, budget)
    cells, jobs = plan(tasks, methods, seeds, budget, out, per_method)
    hours, per = estimate(cells, budget, per_method)
    n_done = sum(c.status == "done" for c in cells)
    status = {(c.task, c.method, c.seed): c.status for c in cells}
    print_fn(f"study: {len(tasks)} task(s) x {len(methods)} method(s) x {len(seeds)} seed(s) = "
             f"{len(cells)} cells under {out}/ ({budget} budget): {n_done} done, "
             f"{len(cells) - n_done} to run in {len(jobs)} job(s)")
    for c in cells:
        rounds = f" ({c.rounds[0]}/{c.rounds[1]} rounds)" if c.status == "partial" else ""
        est = per.get((c.task, c.method, c.seed))
        print_fn(f"  {c.task:<15} {c.method:<12} seed {c.seed:<3} {c.status}{rounds}"
                 + (f"  ~{est[0]:.2f} core-h ({est[1]})" if est else ""))
    for j in jobs:
        print_fn(f"  job ({j.cpus} cpu): {j.command}")
    print_fn(f"estimated {hours:.3g} core-hours for the {len(cells) - n_done} cells to run "
             f"(core-seconds per trained env step x the cells' trained steps); wall ~ "
             f"core-hours / {workers} worker(s) when the jobs are balanced")
    for m in OPTION_METHODS:
        fits = fitting_steps(per, m, budget, per_method.get(m) or {})
        if fits:
            print_fn(f"note: {m} needs up to {fits[0]:.1f} core-h per seed at this budget, "
                     f"over the issue's {MAX_CELL_HOURS:g} h; at these rates "
                     f"--set {m}:total_steps={fits[1]} --set {m}:fresh_steps={fits[1]} fits "
                     f"every planned task")
    if dry_run or not jobs:
        return 0
    command = command or "python -m ilcl_lite study"
    t0, started = time.perf_counter(), _now()
    failed = finished = 0
    bar = tqdm(total=len(cells) - n_done, desc="study cells", unit="cell", disable=not progress)
    try:
        for job, outcome in run_jobs(jobs, backend, workers, address):
            if outcome["rc"] == 130:              # learn was interrupted (Ctrl-C)
                raise KeyboardInterrupt
            if outcome["rc"]:
                failed += 1
                bar.write(f"{job.task} / {job.method} / seeds {' '.join(map(str, job.seeds))}:"
                          f" FAILED ({outcome['error']}); log {job.log}")
                bar.update(len(job.seeds))
                continue

            cpu = outcome.get("cpu_seconds")
            cpu = None if cpu is None else round(cpu, 1)

            def update(data, job=job, outcome=outcome, cpu=cpu):
                for s in job.seeds:
                    data["cells"][f"{job.task}/{job.method}/{s}"] = {
                        "command": job.command, "study": command, "commit": git_commit(),
                        "finished": _now(), "job_seconds": round(outcome["seconds"], 1),
                        "job_cpu_seconds": cpu, "job_seeds": list(job.seeds),
                        "whole": all(status[(job.task, job.method, x)] == "todo"
                                     for x in job.seeds)}

            _record(out, update)
            finished += 1
            for s in job.seeds:
                bar.write(cell_line(job.root / str(s), job.task, job.method, s))
                bar.update(1)
    finally:
        bar.close()
        wall = time.perf_counter() - t0
        _record(out, lambda d: d["calls"].append(
            {"command": command, "commit": git_commit(), "started": started,
             "wall_s": round(wall, 1), "jobs": len(jobs), "finished": finished,
             "failed": failed}))
    print_fn(f"study: {len(jobs) - failed} of {len(jobs)} job(s) finished in {wall / 60:.1f} min"
             + (f"; {failed} failed (see their logs)" if failed else "")
             + f"; python -m ilcl_lite study collect --out {out} writes the figures")
    return failed


# ---------------------------------------------------------------------------------------------
def _budget_label(meta: dict) -> str:
    from .configs import flat_sets

    over = flat_sets(meta.get("overrides") or {})
    return str(meta.get("budget")) + (f" ({', '.join(over)})" if over else "")


def _mean_std(rows: list[dict | None], key: str):
    xs = [r.get(key) for r in rows if r is not None]
    if not xs or any(x is None for x in xs) or len(xs) != len(rows):
        return None, None
    return float(np.mean(xs)), float(np.std(xs))


def gather(out) -> dict:
    """The done cells under ``out``: ``{task: {method: {"seeds": [...], "budget", "train":
    [metrics per seed], "test": [...], "seconds": [...]}}}`` in task / method order."""
    found: dict = {}
    out = Path(out)
    for task in TASKS:
        for method in METHODS:
            root = out / task / method
            if not root.is_dir():
                continue
            seeds = sorted((p for p in root.iterdir() if p.name.lstrip("-").isdigit()),
                           key=lambda p: int(p.name))
            for folder in seeds:
                meta, res = _read(folder / "run.json"), _read(folder / "result.json")
                if meta is None or res is None or (n_test_envs(task) and "transfer" not in res):
                    continue
                d = found.setdefault(task, {}).setdefault(
                    method, {"seeds": [], "budgets": [], "train": [], "test": [],
                             "seconds": [], "curves": []})
                d["seeds"].append(int(folder.name))
                d["budgets"].append(_budget_label(meta))
                d["train"].append(res.get("metrics", {}).get("train"))
                d["test"].append((res.get("transfer") or {}).get("mean"))
                d["seconds"].append(cell_seconds(folder) or 0.0)
                d["curves"].append([(float(h["step"]), float(h["env_return"]))
                                    for h in res.get("history", [])
                                    if isinstance(h, dict) and h.get("step") is not None
                                    and h.get("env_return") is not None])
    return found


def summarise(found: dict) -> dict:
    """fig5.json's ``tasks``: means (and std) over seeds, per task and method."""
    tasks = {}
    for task, by_method in found.items():
        for method, d in by_method.items():
            entry = {"seeds": len(d["seeds"]), "seed_list": d["seeds"],
                     "budget": " / ".join(dict.fromkeys(d["budgets"]))}
            for split in ("train", "test"):
                stats = {k.lower(): _mean_std(d[split], k) for k in ("VR", "REW", "TR")}
                entry[split] = {k: v[0] for k, v in stats.items()}
                entry[f"{split}_std"] = {k: v[1] for k, v in stats.items()}
            entry["core_hours"] = sum(d["seconds"]) / 3600
            if method in OPTION_METHODS:
                entry["curves"] = {str(s): _thin(c) for s, c in zip(d["seeds"], d["curves"])}
                entry["late_gain"] = late_gain(d["curves"])
            tasks.setdefault(task, {})[method] = entry
    return tasks


def _thin(curve: list, most: int = CURVE_POINTS) -> list:
    """Every k-th point of a curve (and its last), at most ``most`` + 1 points."""
    k = max(1, -(-len(curve) // most))
    return curve[::k] + ([curve[-1]] if curve and (len(curve) - 1) % k else [])


def late_gain(curves: list[list[tuple[float, float]]]) -> float | None:
    """How far a learning curve still climbs at its end: the mean over seeds of (mean return
    of the curve's last fifth of iterations - that of the fifth before) / |the latter|; near 0
    is a plateau.  None without curves of at least 10 points."""
    gains = []
    for c in curves:
        if len(c) < 10:
            continue
        r = np.array([y for _, y in c])
        k = len(r) // 5
        last, before = r[-k:].mean(), r[-2 * k:-k].mean()
        gains.append((last - before) / max(abs(before), 1e-9))
    return float(np.mean(gains)) if gains else None


def check_claims(tasks: dict) -> list[dict]:
    """The paper's claims, one record per (claim, task, split): ``status`` PASS / MISS /
    NOT RUN and ``detail`` with the numbers (mean VR % over seeds)."""
    claims = []

    def vr(task, method, split):
        return ((tasks.get(task) or {}).get(method) or {}).get(split, {}).get("vr")

    def add(claim, task, split, status, detail):
        claims.append({"claim": claim, "task": task, "split": split, "status": status,
                       "detail": detail})

    for task in TASKS:
        for split in ("train", "test"):
            claim = "ILCL has the lowest VR of the Fig. 5 methods"
            ours = vr(task, "ilcl", split)
            others = {m: vr(task, m, split) for m in BASELINES if vr(task, m, split) is not None}
            if ours is None or not others:
                add(claim, task, split, "NOT RUN", "ILCL or every baseline missing")
                continue
            best = min(others, key=others.get)
            ok = ours <= others[best]
            add(claim, task, split, "PASS" if ok else "MISS",
                f"ILCL {ours:.1f}% vs the lowest baseline {best} {others[best]:.1f}%"
                + ("" if ok else f" ({ours - others[best]:+.1f} points)"))
    for task in TASKS:
        for m in BASELINES:
            v = vr(task, m, "test")
            exempt = m == "hier-airl" and task == "wiping"
            claim = (f"Hier-AIRL's test VR on wiping is at most {CLAIM_VR}% (the paper's "
                     f"exception)" if exempt else f"a baseline's test VR exceeds {CLAIM_VR}%")
            if v is None:
                add(claim, task, "test", "NOT RUN", f"{m} missing")
                continue
            ok = v <= CLAIM_VR if exempt else v > CLAIM_VR
            add(claim, task, "test", "PASS" if ok else "MISS",
                f"{m} {v:.1f}% ({v - CLAIM_VR:+.1f} points from {CLAIM_VR}%)")
    for task in ("wiping", "peg"):
        for split in ("train", "test"):
            claim = "ILCL-Delay's VR is higher than ILCL's"
            a, b = vr(task, "ilcl-delay", split), vr(task, "ilcl", split)
            if a is None or b is None:
                add(claim, task, split, "NOT RUN", "ILCL or ILCL-Delay missing")
                continue
            add(claim, task, split, "PASS" if a > b else "MISS",
                f"ILCL-Delay {a:.1f}% vs ILCL {b:.1f}% ({a - b:+.1f} points)")
    a = vr("navigation-gt2", "ilcl-delay", "test")
    claim = "ILCL-Delay's VR reaches 100% on the GT2 transfer"
    if a is None:
        add(claim, "navigation-gt2", "test", "NOT RUN", "ILCL-Delay missing")
    else:
        add(claim, "navigation-gt2", "test", "PASS" if a >= 99.95 else "MISS",
            f"ILCL-Delay {a:.1f}%" + ("" if a >= 99.95 else f" ({a - 100:+.1f} points)"))
    return claims


def _cellfmt(mean, std, spec):
    if mean is None:
        return "–"
    return format(mean, spec) + ("" if not std else f" ± {format(std, spec)}")


def render(tasks: dict, claims: list[dict], meta: dict) -> str:
    """fig5.md: provenance, a table per task (mean ± std over seeds), the claims."""
    lines = ["# Fig. 5 / Fig. 6: every method on every task, train and test", "",
             f"Written by `{meta['command']}` at commit {meta['commit']}, {meta['written']}, "
             f"from the run folders under `{meta['out']}` ({meta['n_cells']} cells, "
             f"{meta['core_hours']:.2f} core-hours recorded by the cells: rounds / wall time "
             f"and transfers).", ""]
    if meta["runs"]:
        lines += ["The cells were run by " + "; ".join(
            f"`{c}` at {', '.join(sorted(v['commits']))} (wall {v['wall_s'] / 3600:.2f} h)"
            for c, v in meta["runs"].items()) + ".", ""]
    lines += ["`make bench` runs the study and this collect at the paper budget as "
              "`benchmarks/study.py`.", ""]
    if meta.get("cells_dir"):
        lines += [f"Each cell's `{'` and `'.join(CELL_FILES)}` (its settings, train metrics, "
                  f"history and transfer): `{meta['cells_dir']}/<task>/<method>/<seed>/`.", ""]
    lines += ["VR % / REW / TR: mean ± std over the seeds (population std). Train: the "
              "policy of the run on the train split (ILCL: the Eq. (13) selection); test: the "
              "mean over the test environments of a fresh policy trained under the learned "
              "constraint there (`learn`'s transfer). Budget: the preset and its `--set` "
              "overrides.", ""]
    for task, by_method in tasks.items():
        lines += [f"## {task}", "",
                  "| method | budget | seeds | train VR % | train REW | train TR | test VR % | "
                  "test REW | test TR | core-h |",
                  "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
        for method, e in by_method.items():
            row = [method, e["budget"], str(e["seeds"])]
            for split in ("train", "test"):
                for k, spec in (("vr", ".1f"), ("rew", ".3f"), ("tr", ".4f")):
                    row.append(_cellfmt(e[split][k], e[f"{split}_std"][k], spec))
            row.append(f"{e['core_hours']:.2f}")
            lines.append("| " + " | ".join(row) + " |")
        lines.append("")
    n_pass = sum(c["status"] == "PASS" for c in claims)
    n_miss = sum(c["status"] == "MISS" for c in claims)
    lines += ["## The paper's claims", "",
              f"{n_pass} PASS, {n_miss} MISS, {len(claims) - n_pass - n_miss} NOT RUN "
              f"(mean VR over seeds; \"lowest\" compares ILCL with the Fig. 5 baselines, a tie "
              f"passes).", ""]
    lines += [f"- **{c['status']}** {c['claim']} — {c['task']}, {c['split']}: {c['detail']}"
              for c in claims]
    gains = [(t, m, e["late_gain"]) for t, by in tasks.items() for m, e in by.items()
             if m in OPTION_METHODS]
    if gains:
        lines += ["", "## Option-GAIL and Hier-AIRL: did the budget reach the plateau?", "",
                  "Learning curves in `fig5_curves.png` (the env return of the training "
                  "episodes over env steps, per seed). Late gain: the mean return of the last "
                  "fifth of iterations against the fifth before it (mean over seeds; near 0: a "
                  "plateau).", ""]
        lines += [f"- {t}, {m} ({tasks[t][m]['budget']}): late gain "
                  + ("n/a (under 10 iterations)" if g is None else f"{g:+.1%}")
                  for t, m, g in gains]
    lines += ["", "![Fig. 5](fig5.png)", "", "![Fig. 6](fig6.png)", "",
              "![learning curves](fig5_curves.png)", ""]
    return "\n".join(lines)


def _bars(ax, groups, series, values, errors, colors=None, hatches=None):
    """Grouped bars: ``values[i][j]`` of series j in group i (None: no bar)."""
    width = 0.8 / max(1, len(series))
    for j, name in enumerate(series):
        xs = np.arange(len(groups)) + (j - (len(series) - 1) / 2) * width
        v = [np.nan if values[i][j] is None else values[i][j] for i in range(len(groups))]
        e = [0.0 if errors[i][j] is None else errors[i][j] for i in range(len(groups))]
        ax.bar(xs, v, width, yerr=e, capsize=2, label=name,
               color=None if colors is None else colors[j],
               hatch=None if hatches is None else hatches[j], edgecolor="black", linewidth=0.4)
    ax.set_xticks(np.arange(len(groups)), groups, rotation=30, ha="right", fontsize=7)


PNG_METADATA = {"Software": "python -m ilcl_lite study collect (benchmarks/study.py)"}
"""Written into fig5.png / fig6.png: the command (and benchmark script) that made them."""


def figures(tasks: dict, results_dir: Path) -> tuple[Path, Path]:
    """fig5.png (a row per task; VR / REW / TR; methods side by side, train solid and test
    hatched, error bars the std over seeds) and fig6.png (ILCL vs ILCL-Delay mean VR per
    task, train and test)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(tasks) or ["(no cells)"]
    fig, axes = plt.subplots(len(names), 3, figsize=(12, 2.6 * len(names)), squeeze=False,
                             layout="constrained")
    for r, task in enumerate(names):
        by = tasks.get(task, {})
        methods = [m for m in FIG5_METHODS if m in by]
        for c, (k, label) in enumerate((("vr", "VR %"), ("rew", "REW"), ("tr", "TR"))):
            ax = axes[r, c]
            vals = [[by[m]["train"][k], by[m]["test"][k]] for m in methods]
            errs = [[by[m]["train_std"][k], by[m]["test_std"][k]] for m in methods]
            _bars(ax, methods, ["train", "test"], vals, errs, colors=["tab:blue", "tab:orange"],
                  hatches=["", "//"])
            ax.set_title(f"{task}: {label}", fontsize=9)
            if k == "vr":
                ax.axhline(CLAIM_VR, color="gray", ls=":", lw=0.8)
            if r == 0 and c == 0:
                ax.legend(fontsize=7)
    p5 = results_dir / "fig5.png"
    fig.savefig(p5, dpi=120, metadata=PNG_METADATA)
    plt.close(fig)
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.2), layout="constrained")
    for ax, split in zip(axes, ("train", "test")):
        vals = [[(tasks.get(t, {}).get(m) or {}).get(split, {}).get("vr")
                 for m in ("ilcl", "ilcl-delay")] for t in names]
        errs = [[(tasks.get(t, {}).get(m) or {}).get(f"{split}_std", {}).get("vr")
                 for m in ("ilcl", "ilcl-delay")] for t in names]
        _bars(ax, names, ["ILCL", "ILCL-Delay"], vals, errs, colors=["tab:green", "tab:red"])
        ax.set(title=f"{split}: mean VR %", ylim=(0, 105))
        ax.legend(fontsize=7)
    p6 = results_dir / "fig6.png"
    fig.savefig(p6, dpi=120, metadata=PNG_METADATA)
    plt.close(fig)
    fig, axes = plt.subplots(1, len(names), figsize=(3.6 * len(names), 2.8), squeeze=False,
                             layout="constrained")
    for ax, task in zip(axes[0], names):
        for m, color in zip(OPTION_METHODS, ("tab:purple", "tab:brown")):
            for i, c in enumerate(((tasks.get(task, {}).get(m) or {}).get("curves") or {})
                                  .values()):
                if c:
                    x, y = zip(*c)
                    ax.plot(x, y, color=color, lw=1, alpha=0.8, label=m if i == 0 else None)
        ax.set(title=task, xlabel="env steps", ylabel="env return (training)")
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)
        else:
            ax.text(0.5, 0.5, "no Option-GAIL / Hier-AIRL cell", ha="center",
                    transform=ax.transAxes, fontsize=8)
    pc = results_dir / "fig5_curves.png"
    fig.savefig(pc, dpi=120, metadata=PNG_METADATA)
    plt.close(fig)
    return p5, p6


CELL_FILES = ("run.json", "result.json")
"""The small files of a done cell that :func:`collect` keeps in ``benchmarks/results``."""
CELLS_DIR = "study_cells"
"""Where in ``benchmarks/results`` :func:`collect` keeps them: ``<task>/<method>/<seed>/``."""


def keep_cells(found: dict, out: Path, dest: Path) -> int:
    """Copy :data:`CELL_FILES` of every cell in ``found`` (:func:`gather`) from ``out`` to
    ``dest/<task>/<method>/<seed>/``; ``dest`` is replaced, so it holds exactly the cells the
    figures summarise.  Returns the bytes copied."""
    if dest.exists():
        shutil.rmtree(dest)
    copied = 0
    for task, by_method in found.items():
        for method, d in by_method.items():
            for seed in d["seeds"]:
                src = cell_folder(out, task, method, seed)
                to = cell_folder(dest, task, method, seed)
                to.mkdir(parents=True)
                for name in CELL_FILES:
                    shutil.copyfile(src / name, to / name)
                    copied += (to / name).stat().st_size
    return copied


def collect(out=None, results_dir="benchmarks/results", command: str | None = None,
            print_fn=print) -> dict:
    """Write ``fig5.md``, ``fig5.json``, ``fig5.png`` and ``fig6.png`` into ``results_dir``
    from the done cells under ``out``; returns the fig5.json dict.  Into ``benchmarks/results``
    (paper-budget cells only) it also keeps every cell's ``run.json`` and ``result.json`` in
    ``study_cells/<task>/<method>/<seed>/`` (:func:`keep_cells`), so they can be committed.
    A :class:`StudyError` (flag ``--out``) if ``out`` holds no done cell."""
    t0 = time.perf_counter()
    out = Path(out) if out is not None else default_study_out("paper")
    if not out.is_dir():
        raise StudyError("--out", f"{out} is not a folder of study cells")
    found = gather(out)
    if not found:
        raise StudyError("--out", f"{out} holds no finished cell (<task>/<method>/<seed>/ with "
                                  f"result.json); run the study first")
    small = sorted({f"{t}/{m}" for t, by in found.items() for m, d in by.items()
                    if any(not b.startswith("paper") for b in d["budgets"])})
    into_repo = Path(results_dir).resolve() == Path("benchmarks/results").resolve()
    if small and into_repo:
        raise StudyError("--results-dir", f"{out} holds cells below the paper budget "
                                          f"({', '.join(small)}); benchmarks/results is for "
                                          f"the paper study's results: give another "
                                          f"--results-dir")
    tasks = summarise(found)
    claims = check_claims(tasks)
    log = _read(_log_path(out)) or {}
    runs: dict = {}
    for key, rec in (log.get("cells") or {}).items():
        r = runs.setdefault(rec.get("study", "?"), {"commits": set(), "wall_s": 0.0})
        r["commits"].add(rec.get("commit", "?"))
    for call in log.get("calls") or []:
        if call.get("command") in runs:
            runs[call["command"]]["wall_s"] += float(call.get("wall_s") or 0.0)
    results_dir = Path(results_dir)
    results_dir.mkdir(parents=True, exist_ok=True)
    meta = {"command": command or f"python -m ilcl_lite study collect --out {out}",
            "commit": git_commit(), "written": _now(), "out": str(out),
            "n_cells": sum(len(d["seeds"]) for by in found.values() for d in by.values()),
            "core_hours": sum(e["core_hours"] for by in tasks.values() for e in by.values()),
            "runs": runs, "cells_dir": CELLS_DIR if into_repo else None}
    p5, p6 = figures(tasks, results_dir)
    kept = keep_cells(found, out, results_dir / CELLS_DIR) if into_repo else None
    data = {**{k: v for k, v in meta.items() if k != "runs"},
            "bench_script": "benchmarks/study.py",     # what `make bench` runs of the study
            "runs": {c: {"commits": sorted(v["commits"]), "wall_s": v["wall_s"]}
                     for c, v in runs.items()},
            "tasks": tasks, "claims": claims}
    (results_dir / "fig5.md").write_text(render(tasks, claims, meta))
    (results_dir / "fig5.json").write_text(json.dumps(data, indent=2) + "\n")
    for c in claims:
        print_fn(f"{c['status']:<7} {c['claim']} — {c['task']}, {c['split']}: {c['detail']}")
    print_fn(f"wrote {results_dir / 'fig5.md'}, fig5.json, {p5.name}, {p6.name}, "
             f"fig5_curves.png from "
             f"{meta['n_cells']} cells in {time.perf_counter() - t0:.1f}s"
             + ("" if kept is None else f"; each cell's {' and '.join(CELL_FILES)} in "
                                        f"{results_dir / CELLS_DIR}/ ({kept / 1e3:.1f} kB)"))
    return data
