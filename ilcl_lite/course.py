"""The course in ``notebooks/``: exercise and solution cells, and the students' copies.

Every notebook (a jupytext py:percent file, ``notebooks/NAME.py``) opens with a *unit card* (a
markdown cell naming the goals, prerequisites, paper sections and run times), ends with a summary
and poses exercises: a markdown cell tagged ``exercise`` states the task and the code cell right
after it, tagged ``solution``, computes the answer and asserts on it (so running the notebook
tests the solution).

- ``exercise_pairs(nb)`` -- the (exercise, solution) cell indices; ValueError naming the cell when
  the structure is broken (a solution not right after an exercise, an exercise without one).
- ``student_copy(nb)`` -- a copy with every solution cell replaced by an empty code cell tagged
  ``answer`` (where the student works); exercise cells and everything else are kept.
- ``write_student(sources, out_dir)`` -- ``NAME.py`` (py:percent) and ``NAME.ipynb`` per source.

``python -m ilcl_lite.course student [--out DIR] [NOTEBOOK.py ...]`` is what ``make student`` runs.

Cached paper-budget runs: a paper-budget ILCL run takes hours, so the package ships finished ones
in ``ilcl_lite/data/cached/<task>/`` (``$ILCL_LITE_CACHED`` names another cache), one run per
task, its small files only: ``run.json``, every round's ``round.json``, ``policy.pt`` and
``samples.npz``, the transfer records ``transfer/test_<v>.json`` and policies, ``result.json``,
and ``pack.json`` saying where the run came from, the command, the commit and the wall time.

- ``cached_run(task)`` -- the shipped run as an ``ILCLResult`` (its ``transfer_result`` from the
  shipped transfer records, ``extra["cached"]`` the ``pack.json``), None when none is shipped.
- ``pack(run_dir, task)`` -- copy a finished paper-budget run into the cache; a ValueError naming
  the problem for a run that is unfinished, of another task or method, or not at the paper
  budget.  ``python -m ilcl_lite.course pack RUN_DIR --task T`` runs it.
- ``lesson_run(task, quick=, cached=)`` -- the run a notebook shows: the live quick run at quick
  parameters; else the cached run (``cached=True``) or, with none shipped, a live run at the
  ``class`` budget, saying so; ``cached=False`` trains live at ``budget`` (default ``paper``).
- ``live_runs(tasks, budget)`` -- live runs of several tasks at once, one process per core
  (unit 11 trains wiping and peg side by side), each resumed from its run folder.
- ``show_recording(path, states, phi)`` -- the static figure of a rerun recording (prefix
  robustness and automaton state over time), and the viewer inline when running in Jupyter with
  ``rerun-sdk[notebook]`` installed (never under ``ILCL_LITE_VIEWER=0``, which papermill runs set).
"""

from __future__ import annotations

import argparse
import copy
import datetime
import json
import os
import shutil
import sys
import tempfile
from pathlib import Path
from typing import NamedTuple

__all__ = ["CARD_FIELDS", "exercise_pairs", "student_copy", "write_student", "main",
           "CACHED_ROOT", "cached_dir", "cached_run", "pack", "LessonRun", "lesson_run",
           "live_runs",
           "viewer_inline", "show_recording", "output_lines"]

CARD_FIELDS = ("Goals", "Prerequisites", "Paper", "Run time")
EXERCISE, SOLUTION, ANSWER = "exercise", "solution", "answer"
CACHED_ROOT = Path(__file__).resolve().parent / "data" / "cached"
"""Where the shipped paper-budget runs live (``<task>/``), inside the package."""
MAX_PACK_BYTES = 8_000_000
"""A packed run larger than this is refused (the cache ships a few MB in all)."""
PACK_FILE = "pack.json"


def _tags(cell) -> list[str]:
    return list(cell.get("metadata", {}).get("tags", []))


def exercise_pairs(nb) -> list[tuple[int, int]]:
    """Cell indices (exercise, solution) of ``nb`` (an nbformat notebook), in order.

    An ``exercise`` cell is markdown and is followed by exactly one ``solution`` code cell.
    """
    cells = nb.cells
    pairs = []
    for i, cell in enumerate(cells):
        tags = _tags(cell)
        if EXERCISE in tags and SOLUTION in tags:
            raise ValueError(f"cell {i} is tagged both exercise and solution")
        if EXERCISE in tags:
            if cell.cell_type != "markdown":
                raise ValueError(f"exercise cell {i} must be markdown, is {cell.cell_type}")
            nxt = cells[i + 1] if i + 1 < len(cells) else None
            if nxt is None or SOLUTION not in _tags(nxt):
                raise ValueError(f"exercise cell {i} is not followed by a solution cell")
            pairs.append((i, i + 1))
        elif SOLUTION in tags:
            if cell.cell_type != "code":
                raise ValueError(f"solution cell {i} must be code, is {cell.cell_type}")
            if i == 0 or EXERCISE not in _tags(cells[i - 1]):
                raise ValueError(f"solution cell {i} does not follow an exercise cell")
    return pairs


def student_copy(nb):
    """A deep copy of ``nb`` whose solution cells are empty ``answer`` code cells."""
    import nbformat

    exercise_pairs(nb)                                   # refuse a broken structure
    out = copy.deepcopy(nb)
    for i, cell in enumerate(out.cells):
        if SOLUTION in _tags(cell):
            out.cells[i] = nbformat.v4.new_code_cell(
                "# your answer: compute it, then assert what you expect",
                metadata={"tags": [ANSWER]})
    for cell in out.cells:                               # no outputs of the sources
        if cell.cell_type == "code":
            cell["outputs"], cell["execution_count"] = [], None
    return out


def write_student(sources, out_dir) -> list[Path]:
    """Write the student copy of each jupytext source as ``out_dir/NAME.py`` and ``NAME.ipynb``."""
    import jupytext
    import nbformat

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for source in map(Path, sources):
        if source.suffix != ".py" or not source.is_file():
            raise ValueError(f"not a jupytext .py notebook: {source}")
        try:
            nb = student_copy(jupytext.read(source))
        except ValueError as e:
            raise ValueError(f"{source.name}: {e}") from None
        py, ipynb = out_dir / source.name, out_dir / f"{source.stem}.ipynb"
        jupytext.write(nb, py, fmt="py:percent")
        nbformat.validate(nb)
        nbformat.write(nb, ipynb)
        written += [py, ipynb]
    return written


# ---------------------------------------------------------------------------------------------
# Cached paper-budget runs


def cached_dir(task: str, root=None) -> Path:
    """``<root>/<task>``, whether or not a run is there; default root ``$ILCL_LITE_CACHED`` if
    set (another cache, e.g. to try a run before shipping it), else :data:`CACHED_ROOT`."""
    from .task_specs import get_task

    if root is None:
        root = os.environ.get("ILCL_LITE_CACHED") or CACHED_ROOT
    return Path(root) / get_task(task).name


def _transfer_records(folder: Path, seed: int, n: int) -> dict[int, Path]:
    """``{v: transfer/test_<v>.json}`` of the records of ``seed`` with ``n`` episodes, v = 0..k-1
    contiguous; a ValueError naming the first gap, a record without its policy or of other
    settings."""
    from .harness import read_json

    found = {}
    for path in (folder / "transfer").glob("test_*.json"):
        try:
            found[int(path.stem.split("_", 1)[1])] = path
        except ValueError:
            continue
    out = {}
    for v in sorted(found):
        if v != len(out):
            raise ValueError(f"{folder}: transfer records are not the first test environments "
                             f"(test_{len(out)}.json is missing, test_{v}.json is there)")
        d = read_json(found[v], "delete it and rerun the transfer")
        if d.get("n") != n or d.get("seed") != seed:
            raise ValueError(f"{found[v]} was scored with n={d.get('n')}, seed={d.get('seed')}; "
                             f"the run's config asks n={n}, seed={seed}")
        if not found[v].with_suffix(".pt").is_file():
            raise ValueError(f"{found[v]} has no policy {found[v].with_suffix('.pt').name}")
        out[v] = found[v]
    return out


def _transfer_result(folder: Path, records: dict[int, Path], n: int,
                     seed: int) -> dict | None:
    """``{"per_env": {v: Metrics}, "mean": Metrics}`` of the records :func:`_transfer_records`
    found in ``folder`` (None without any)."""
    from .harness import mean_metrics, read_transfer_record

    if not records:
        return None
    per_env = {v: read_transfer_record(folder, v, n, seed)[0] for v in records}
    return {"per_env": per_env, "mean": mean_metrics(list(per_env.values()))}


def cached_run(task: str, root=None):
    """The shipped paper-budget ILCL run of ``task`` (an ``ILCLResult``: rounds, policies,
    ``transfer_result`` from the shipped records, ``extra["cached"]`` its ``pack.json`` plus
    ``folder`` and ``stale``: the run's demonstrations are not the shipped ones), or None when
    no run of the task is shipped.  A damaged cached folder raises (``harness.RunFolderError``)
    rather than passing for a missing one."""
    from .ilcl import load_result

    folder = cached_dir(task, root)
    if not (folder / "run.json").is_file():
        return None
    result = load_result(folder)
    manifest = json.loads((folder / PACK_FILE).read_text())
    n = result.config.n_transfer_eval
    records = _transfer_records(folder, result.seed, n)
    result.transfer_result = _transfer_result(folder, records, n, result.seed)
    from .data import load_demos

    held = json.loads((folder / "run.json").read_text()).get("demos")
    result.extra["cached"] = {**manifest, "folder": str(folder),
                              "stale": held != load_demos(result.task).fingerprint()}
    return result


def _paper_config_json(task: str) -> dict:
    """The ILCL config of ``task`` at the ``paper`` budget (its per-task defaults and mining cap
    included, as ``learn`` builds it), as ``run.json`` records it."""
    from .ilcl import _config

    return _config(None, "paper", "ilcl", task).to_json()


def _differences(held, now, prefix: str = "") -> list[str]:
    """Dotted keys whose values differ between two config dicts (keys only one of them has, and
    the ``progress`` switches, are not compared: a run predating a field ran at its default)."""
    out = []
    for key in sorted(set(held) & set(now)):
        a, b = held[key], now[key]
        if key == "progress":
            continue
        if isinstance(a, dict) and isinstance(b, dict):
            out += _differences(a, b, f"{prefix}{key}.")
        elif (list(a) if isinstance(a, tuple) else a) != (list(b) if isinstance(b, tuple) else b):
            out.append(f"{prefix}{key}")
    return out


def pack(run_dir, task: str, root=None) -> Path:
    """Copy the small files of the finished paper-budget ILCL run ``run_dir`` of ``task`` into
    ``<root>/<task>/`` (default :data:`CACHED_ROOT`; a run already there is replaced) with a
    ``pack.json``; the folder.  A ValueError naming the problem if ``run_dir`` is not an ILCL run
    of ``task``, is not at the paper budget (another budget, ``--set`` overrides, a config that
    differs from the paper preset), is unfinished (a round or the transfer records missing) or
    holds more than :data:`MAX_PACK_BYTES` of them, or was learned on other demonstrations than
    the shipped ones."""
    from .harness import RunFolderError, git_commit, n_test_envs, read_json, transfer_seconds
    from .ilcl import load_result
    from .task_specs import get_task

    run = Path(run_dir)
    spec = get_task(task)
    if not (run / "run.json").is_file():
        raise ValueError(f"{run} is not an ILCL run folder (no run.json)")
    meta = read_json(run / "run.json", "learn the run again")
    if meta.get("method") != "ilcl":
        raise ValueError(f"{run} is a run of method {meta.get('method')!r}; the cache holds "
                         f"ILCL runs")
    if meta.get("task") != spec.name:
        raise ValueError(f"{run} is a run of task {meta.get('task')!r}, not {spec.name!r} "
                         f"(--task)")
    if meta.get("budget") != "paper":
        raise ValueError(f"{run} is at the {meta.get('budget')!r} budget, not 'paper': the cache "
                         f"holds paper-budget runs only")
    if meta.get("overrides"):
        from .configs import flat_sets

        sets = " ".join(f"--set {x}" for x in flat_sets(meta["overrides"]))
        raise ValueError(f"{run} overrides the paper budget ({sets}): not a paper-budget run")
    differ = _differences(meta.get("config") or {}, _paper_config_json(spec.name))
    if differ:
        raise ValueError(f"{run}'s config differs from the paper budget in {', '.join(differ)}")
    from .data import load_demos

    shipped = load_demos(spec.name).fingerprint()
    if meta.get("demos") != shipped:
        raise ValueError(f"{run} was learned on other demonstrations (fingerprint "
                         f"{meta.get('demos')}) than the shipped ones ({shipped}): learn it again")
    try:
        result = load_result(run)
    except RunFolderError as e:
        raise ValueError(f"{run} is not finished: {e.problem}") from None
    cfg = result.config
    records = _transfer_records(run, result.seed, cfg.n_transfer_eval)
    if n_test_envs(spec) and not records:
        raise ValueError(f"{run} is not finished: no transfer record (transfer/test_0.json); "
                         f"transfer it first (python -m ilcl_lite learn --task {spec.name} "
                         f"--budget paper --seed {result.seed} --out {run} --resume)")
    files = [Path("run.json")]
    for k in range(cfg.rounds + 1):
        files += [Path(f"round_{k}") / f for f in ("round.json", "policy.pt", "samples.npz")]
    for v in records:
        files += [Path("transfer") / f"test_{v}.json", Path("transfer") / f"test_{v}.pt"]
    files += [Path(f) for f in ("result.json", "evaluation.json") if (run / f).is_file()]
    sizes = {f.as_posix(): (run / f).stat().st_size for f in files}
    if sum(sizes.values()) > MAX_PACK_BYTES:
        big = sorted(sizes, key=sizes.get, reverse=True)[:3]
        raise ValueError(f"{run}: its small files hold {sum(sizes.values()) / 1e6:.1f} MB, more "
                         f"than the cache's {MAX_PACK_BYTES / 1e6:.0f} MB (largest: "
                         f"{', '.join(f'{b} {sizes[b] / 1e6:.2f} MB' for b in big)})")
    wall = float(sum(h["seconds"] for h in result.history) + transfer_seconds(run))
    seeds = sorted({int(s) for k in range(1, cfg.rounds + 1) for s in read_json(
        run / f"round_{k}" / "round.json", "learn the run again").get("lockstep_seeds", [])}
        | {int(result.seed)})
    source = _portable(run)
    manifest = {
        "task": spec.name, "seed": result.seed, "budget": "paper", "source": source,
        "command": f"python -m ilcl_lite learn --task {spec.name} --budget paper "
                   + (f"--seeds {' '.join(map(str, seeds))}" if len(seeds) > 1
                      else f"--seed {result.seed}"),
        "packed_by": f"python -m ilcl_lite.course pack {source} --task {spec.name}",
        "commit": git_commit(), "packed_at": datetime.datetime.now(datetime.timezone.utc)
        .strftime("%Y-%m-%dT%H:%M:%SZ"),
        "wall_s": wall, "rounds": cfg.rounds, "selected": result.selected,
        "formula": result.constraint, "transfer_envs": len(records),
        "test_envs": n_test_envs(spec), "files": sizes}
    target = cached_dir(spec.name, root)
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{spec.name}-", dir=target.parent))
    try:
        for f in files:
            (tmp / f).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(run / f, tmp / f)
        (tmp / PACK_FILE).write_text(json.dumps(manifest, indent=2) + "\n")
        if target.exists():
            shutil.rmtree(target)
        tmp.rename(target)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp)
    return target


def _portable(path: Path) -> str:
    """``path`` as a manifest records it: relative to the working directory when inside it,
    else from its nearest ``runs`` folder on (never a machine's absolute path)."""
    path = path.resolve()
    try:
        return path.relative_to(Path.cwd().resolve()).as_posix()
    except ValueError:
        parts = path.parts
        i = max((k for k, x in enumerate(parts) if x == "runs"), default=len(parts) - 1)
        return Path(*parts[i:]).as_posix()


class LessonRun(NamedTuple):
    """The ILCL run a notebook shows: ``source`` "cached" or "live", its ``budget``, the
    ``folder`` it lives in and a ``label`` saying what it is."""

    result: object
    folder: Path
    source: str
    budget: str
    label: str


def _cached_label(result) -> str:
    info = result.extra["cached"]
    stale = "; learned on older demonstrations than the shipped ones" if info["stale"] else ""
    return (f"cached paper-budget run (seed {result.seed}, {info['wall_s'] / 60:.0f} min of "
            f"training, packed at commit {info['commit']}{stale})")


def lesson_run(task: str, *, quick: bool, cached: bool = True, budget: str | None = None,
               seed: int = 0, progress: bool = False, root=None) -> LessonRun:
    """The run a notebook shows, printing one line on which it is.

    ``quick``: a live run at the quick budget (resumed from its run folder).  Otherwise with
    ``cached`` the shipped paper-budget run (:func:`cached_run`) or, when none is shipped, a live
    run at ``budget`` (default ``class``, <= 20 min); without ``cached`` a live run at
    ``budget`` (default ``paper``: hours).  Live runs write to the CLI's run folder
    (``cli.default_out``) and resume from it.
    """
    if not quick and cached:
        result = cached_run(task, root)
        if result is not None:
            label = _cached_label(result)
            print(f"showing the {label}")
            return LessonRun(result, Path(result.extra["cached"]["folder"]), "cached", "paper",
                             label)
        budget = budget or "class"
        print(f"no cached paper-budget run of {task} is shipped with this version "
              f"({cached_dir(task, root)} is missing): training live at the {budget!r} budget "
              f"instead (cached=False, budget='paper' trains the paper budget, hours)")
    run = _live_run(task, "quick" if quick else (budget or "paper"), seed, None, progress)
    print(f"showing the {run.label}")
    return run


def _live_run(task: str, budget: str, seed: int, config, progress: bool) -> LessonRun:
    """ILCL's live run of ``task`` in the CLI's run folder (``cli.default_out``), resumed from
    it (a finished run only loads)."""
    from .cli import default_out
    from .ilcl import learn

    folder = default_out(task, seed, budget)
    result = learn(task, budget=budget, seed=seed, config=config, out_dir=folder, resume=True,
                   progress=progress)
    return LessonRun(result, folder, "live", budget,
                     f"live {budget}-budget run (seed {seed}, {folder})")


def _train_live(task: str, budget: str, seed: int, config) -> float:
    """Play (or finish) ILCL's game on ``task`` in its run folder, without progress bars (a
    worker process has no notebook to draw them in); the wall seconds it took."""
    import time

    t0 = time.perf_counter()
    _live_run(task, budget, seed, config, progress=False)
    return time.perf_counter() - t0


def live_runs(tasks, budget: str, seed: int = 0, *, config=None, workers: int | None = None,
              progress: bool = True) -> dict[str, LessonRun]:
    """Live ILCL runs at ``budget`` (and ``config``, as ``learn`` takes it) of every task in
    ``tasks``, trained ``workers`` at a time (default: one per task, up to the machine's cores),
    one process each, printing one line per finished task.  Each run lives in the CLI's run
    folder (``cli.default_out``, relative to the working directory) and resumes from it; the
    results are then loaded from those folders.  ``{task: LessonRun}``, in the order of
    ``tasks``; with one worker the runs play here, one after the other, with their progress
    bars.  The same seed gives the same runs whatever ``workers``."""
    from concurrent.futures import ProcessPoolExecutor, as_completed
    from multiprocessing import get_context

    from tqdm.auto import tqdm

    from .cli import default_out
    from .harness import check_budget

    tasks = list(tasks)
    check_budget(budget)
    if not tasks or len(set(tasks)) != len(tasks):
        raise ValueError(f"tasks must be distinct task names, got {tasks}")
    workers = workers or min(len(tasks), os.cpu_count() or 1)
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    workers = min(workers, len(tasks))
    if workers > 1:
        with ProcessPoolExecutor(workers, mp_context=get_context("spawn"),
                                 max_tasks_per_child=1) as pool:
            futures = {pool.submit(_train_live, t, budget, seed, config): t for t in tasks}
            for f in tqdm(as_completed(futures), total=len(tasks), desc="live runs",
                          unit="task", disable=not progress):
                print(f"{futures[f]}: {budget}-budget run done in {f.result():.0f} s "
                      f"({default_out(futures[f], seed, budget)})")
    return {t: _live_run(t, budget, seed, config, progress and workers == 1) for t in tasks}


# ---------------------------------------------------------------------------------------------
# Rerun recordings and notebook outputs


_SHOWN: list = []
"""The (recording, viewer) pairs :func:`show_recording` embedded in this kernel."""


def viewer_inline() -> bool:
    """Whether :func:`show_recording` embeds the rerun viewer: inside a Jupyter kernel, with
    ``rerun-sdk[notebook]`` installed, and ``$ILCL_LITE_VIEWER`` not ``0`` (papermill runs of
    the Makefile and the tests set it: an executed notebook has no one to look at a viewer)."""
    if os.environ.get("ILCL_LITE_VIEWER", "1") == "0":
        return False
    try:
        from IPython import get_ipython
    except ImportError:
        return False
    shell = get_ipython()
    if shell is None or type(shell).__name__ != "ZMQInteractiveShell":
        return False
    from importlib.util import find_spec

    return find_spec("rerun_notebook") is not None and find_spec("ipywidgets") is not None


def show_recording(path, states, phi=None, *, names=None, inline: bool | None = None,
                   title: str | None = None, width: int = 900, height: int = 480):
    """Show the rerun recording ``path`` of ``states`` (N, T, k) under ``phi``: a static
    matplotlib figure of what it holds (the prefix robustness rho(s_0..s_t, phi) and the DFA
    state over the ``step`` timeline, a line per trajectory; without ``phi`` the first two
    features), and, when ``inline`` (default :func:`viewer_inline`), the viewer embedded in the
    cell.  Returns the figure (already shown)."""
    import matplotlib.pyplot as plt
    import numpy as np

    from .logic import prefix_robustness, to_dfa, to_text

    batch = np.asarray(states, dtype=float)
    batch = batch[None] if batch.ndim == 2 else batch
    if batch.ndim != 3:
        raise ValueError(f"states must have shape (T, k) or (N, T, k), got {np.shape(states)}")
    n, t, _ = batch.shape
    steps = np.arange(t)
    fig, axes = plt.subplots(1, 2, figsize=(10, 2.8))
    if phi is not None:
        rho = np.atleast_2d(prefix_robustness(phi, batch))                 # (N, T)
        q = to_dfa(phi).run(batch)[:, 1:]                                  # after reading s_t
        for i in range(n):
            colour = "tab:green" if rho[i, -1] > 0 else "tab:red"
            axes[0].plot(steps, rho[i], color=colour, lw=1)
            axes[1].step(steps, q[i] + 0.04 * (i - n / 2) / max(n, 1), where="post",
                         color=colour, lw=1)
        axes[0].axhline(0, color="k", lw=0.6)
        axes[0].set(xlabel="step t", ylabel="rho(s_0..s_t)", title="prefix robustness")
        axes[1].set(xlabel="step t", ylabel="DFA state", title="automaton state")
        axes[1].set_yticks(range(to_dfa(phi).n_states))
    else:
        for j, ax in enumerate(axes):
            ax.plot(steps, batch[:, :, j].T, lw=1)
            ax.set(xlabel="step t", ylabel=(names[j] if names else f"feature {j}"))
    label = title or (to_text(phi, names) if phi is not None else str(path))
    fig.suptitle(f"{Path(path).name}: {label} (green: satisfied, red: violated)"
                 if phi is not None else f"{Path(path).name}", fontsize=9)
    fig.tight_layout()
    plt.show()
    if viewer_inline() if inline is None else inline:
        import rerun as rr
        from rerun.notebook import Viewer

        rec = rr.RecordingStream("ilcl_lite_notebook", recording_id=str(path))
        viewer = Viewer(recording=rec, width=width, height=height)
        viewer.display()
        rec.log_file_from_path(Path(path))
        rec.flush(timeout_sec=30.0)
        _SHOWN.append((rec, viewer))          # the viewer streams from rec: keep both alive
    else:
        print(f"recording {path}: open it with `rerun {path}` (inline in JupyterLab with "
              f"rerun-sdk[notebook] installed)")
    return fig


def output_lines(nb) -> int:
    """Lines of text an executed notebook's outputs hold (streams, text/plain, tracebacks; a
    carriage return counts as a line break, as each text progress-bar refresh adds one)."""
    total = 0
    for cell in nb.cells:
        for out in cell.get("outputs", []) if cell.cell_type == "code" else []:
            if out.get("output_type") == "stream":
                text = out.get("text", "")
            elif out.get("output_type") == "error":
                text = "\n".join(out.get("traceback", []))
            else:
                text = out.get("data", {}).get("text/plain", "")
            text = "".join(text) if isinstance(text, list) else text
            total += len(text.splitlines())
    return total


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m ilcl_lite.course")
    sub = parser.add_subparsers(dest="command", required=True)
    st = sub.add_parser("student", help="copies of the notebooks without the solution cells")
    st.add_argument("--out", default="runs/student", help="output folder (default runs/student)")
    st.add_argument("notebooks", nargs="*", help="sources (default: notebooks/*.py)")
    pk = sub.add_parser("pack", help="ship a finished paper-budget ILCL run in the package "
                                     "(ilcl_lite/data/cached/<task>/)")
    pk.add_argument("run", help="the run folder (what `python -m ilcl_lite learn` wrote)")
    pk.add_argument("--task", required=True, help="the task of the run")
    pk.add_argument("--root", default=None, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.command == "pack":
        from .task_specs import TASKS

        if args.task not in TASKS:
            print(f"error: --task {args.task!r}: not a task ({', '.join(sorted(TASKS))})",
                  file=sys.stderr)
            return 2
        try:
            folder = pack(args.run, args.task, args.root)
        except ValueError as e:
            print(f"error: {' '.join(str(e).split())}", file=sys.stderr)
            return 2
        info = json.loads((folder / PACK_FILE).read_text())
        print(f"packed {args.run} into {folder}: {len(info['files'])} files, "
              f"{sum(info['files'].values()) / 1e6:.2f} MB; formula {info['formula']}, "
              f"{info['transfer_envs']} of {info['test_envs']} test environments")
        return 0
    sources = args.notebooks or sorted(Path("notebooks").glob("*.py"))
    if not sources:
        parser.error("no notebooks given and none in notebooks/")
    try:
        written = write_student(sources, args.out)
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(f"wrote {len(written)} files ({len(written) // 2} notebooks) to {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
