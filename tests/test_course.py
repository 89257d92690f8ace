"""The course structure of notebooks/ (no execution): unit cards, summaries, exercise/solution
pairs, the students' copies of ``make student`` (``ilcl_lite.course``), COURSE.md; and the
course's run helpers: the ``class`` budget, packing and loading cached paper-budget runs (on a
game of seconds), the static figure and inline viewer of a recording, output length."""

from __future__ import annotations

import re
from pathlib import Path

import jupytext
import nbformat
import pytest

from ilcl_lite.course import (CARD_FIELDS, exercise_pairs, main, output_lines, student_copy,
                               write_student)

ROOT = Path(__file__).resolve().parent.parent
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.py"))


def _tags(cell):
    return cell.get("metadata", {}).get("tags", [])


@pytest.mark.parametrize("source", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_unit_card_summary_and_exercises(source):
    nb = jupytext.read(source)
    card = nb.cells[0]
    assert card.cell_type == "markdown" and card.source.startswith("# ")
    for field in CARD_FIELDS:
        assert f"**{field}" in card.source, f"{source.name}: unit card lacks {field}"
    times = re.search(r"\*\*Run time.*?(?=\n- |\Z)", card.source, re.DOTALL).group(0)
    assert re.search(r"quick[^;]*\d", times) and re.search(r"full[^.]*\d", times), times
    pairs = exercise_pairs(nb)
    assert 2 <= len(pairs) <= 4, f"{source.name}: {len(pairs)} exercises"
    summary = [i for i, c in enumerate(nb.cells)
               if c.cell_type == "markdown" and "## Summary" in c.source]
    assert summary and summary[-1] < pairs[0][0], f"{source.name}: no summary before exercises"
    for ex, sol in pairs:
        assert nb.cells[ex].source.strip() and "assert" in nb.cells[sol].source, (source.name, sol)
    # the exercises end the notebook: nothing but exercise/solution cells after the first one
    assert all(_tags(c) for c in nb.cells[pairs[0][0]:]), source.name


def test_student_copies_hold_no_solution_and_every_exercise(tmp_path):
    written = write_student(NOTEBOOKS, tmp_path)
    assert sorted(p.name for p in written) == sorted(
        [p.name for p in NOTEBOOKS] + [f"{p.stem}.ipynb" for p in NOTEBOOKS])
    for source in NOTEBOOKS:
        nb = jupytext.read(source)
        solutions = [c.source for c in nb.cells if "solution" in _tags(c)]
        exercises = [c.source for c in nb.cells if "exercise" in _tags(c)]
        rest = "\n".join(c.source for c in nb.cells if "solution" not in _tags(c))
        for copy in (jupytext.read(tmp_path / source.name),
                     nbformat.read(tmp_path / f"{source.stem}.ipynb", as_version=4)):
            assert not [c for c in copy.cells if "solution" in _tags(c)]
            assert [c.source for c in copy.cells if "exercise" in _tags(c)] == exercises
            assert len([c for c in copy.cells if "answer" in _tags(c)]) == len(solutions)
            text = "\n".join(c.source for c in copy.cells)
            for sol in solutions:                     # no line of a solution survives
                body = [ln for ln in sol.splitlines() if len(ln.strip()) > 25 and ln not in rest]
                assert body, (source.name, "a solution with no line of its own")
                assert not any(ln in text for ln in body), (source.name, body[:1])
            assert len(copy.cells) == len(nb.cells)


def _nb(*cells):
    nb = nbformat.v4.new_notebook()
    nb.cells = list(cells)
    return nb


def test_broken_structures_are_refused():
    md = nbformat.v4.new_markdown_cell
    code = nbformat.v4.new_code_cell
    ex, sol = {"tags": ["exercise"]}, {"tags": ["solution"]}
    assert exercise_pairs(_nb(md("x"), md("e", metadata=ex), code("assert 1", metadata=sol))) \
        == [(1, 2)]
    with pytest.raises(ValueError, match="cell 0 is not followed by a solution"):
        exercise_pairs(_nb(md("e", metadata=ex), code("x = 1")))
    with pytest.raises(ValueError, match="solution cell 1 does not follow an exercise"):
        exercise_pairs(_nb(md("x"), code("assert 1", metadata=sol)))
    with pytest.raises(ValueError, match="exercise cell 0 must be markdown"):
        exercise_pairs(_nb(code("e", metadata=ex), code("assert 1", metadata=sol)))
    with pytest.raises(ValueError, match="not followed"):
        student_copy(_nb(md("e", metadata=ex)))


def test_cli_writes_copies_and_reports_a_bad_source(tmp_path, capsys):
    assert main(["student", "--out", str(tmp_path / "s"), str(NOTEBOOKS[1])]) == 0
    assert (tmp_path / "s" / NOTEBOOKS[1].name).exists()
    bad = tmp_path / "bad.py"
    bad.write_text("# %% [markdown] tags=[\"exercise\"]\n# task\n\n# %%\nx = 1\n")
    assert main(["student", "--out", str(tmp_path / "s"), str(bad)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["error: bad.py: exercise cell 0 is not followed by a solution cell"]


def test_course_md_lists_the_units_in_order_and_the_readme_links_it():
    course = (ROOT / "COURSE.md").read_text(encoding="utf-8")
    positions = [course.find(f"notebooks/{p.name}") for p in NOTEBOOKS]
    assert all(i >= 0 for i in positions), "COURSE.md misses a notebook"
    assert positions == sorted(positions), "COURSE.md lists the units out of order"
    assert "(COURSE.md)" in (ROOT / "README.md").read_text(encoding="utf-8")


# ---------------------------------------------------------------------------------------------
# The class budget, the cached paper-budget runs, recordings and output length

TASK = "navigation-gt1"
TINY = {"rounds": 1, "n_learner": 10, "n_eval": 10, "select_samples": 2,
        "reward_only_steps": 200, "mining": {"n_random": 10, "max_generations": 1},
        "crl": {"total_steps": 200, "learning_starts": 100, "num_envs": 4, "batch_size": 32},
        "transfer_crl": {"total_steps": 200, "learning_starts": 100, "num_envs": 4,
                         "batch_size": 32},
        "transfer_variants": 1, "n_transfer_eval": 5}
"""A game of seconds (one round of 200 env steps, one transfer of 200)."""


def test_class_budget_lies_between_quick_and_paper_and_other_methods_name_theirs(capsys,
                                                                                monkeypatch):
    from operator import attrgetter

    from ilcl_lite import cli
    from ilcl_lite.baselines import icrl
    from ilcl_lite.configs import make_config
    from ilcl_lite.harness import BUDGETS
    from ilcl_lite.ilcl import DELAY_PRESETS, PRESETS, ILCLConfig
    from ilcl_lite.methods import get_config

    assert BUDGETS == ("quick", "class", "paper")
    q, c, p = (make_config(ILCLConfig, None, b, PRESETS) for b in BUDGETS)
    for get in (lambda x: x.rounds, lambda x: x.n_learner, lambda x: x.n_eval,
                lambda x: x.reward_only_steps, lambda x: x.crl.total_steps,
                lambda x: x.transfer_crl.total_steps, lambda x: x.n_transfer_eval,
                lambda x: x.mining.max_generations, lambda x: x.mining.n_random):
        assert get(q) < get(c) < get(p)
    assert q.transfer_variants < c.transfer_variants and p.transfer_variants is None
    assert make_config(ILCLConfig, None, "class", DELAY_PRESETS).crl.delay
    assert cli.default_out(TASK, 0, "class").as_posix() == f"runs/class/{TASK}/0"
    assert cli.default_out(TASK, 0, "paper").as_posix() == f"runs/{TASK}/0"
    # every baseline has a class budget (unit 9's lesson run): steps and rounds between
    between = {
        "icrl": ("n_iters", "forward_steps", "transfer_steps", "n_eval"),
        "mticl": ("rounds", "iters_per_round", "constraint_steps", "constraint_batch",
                  "bc_steps", "transfer_steps", "n_eval"),
        "tcl": ("total_steps", "ppo.update_epochs", "transfer_steps", "n_eval"),
        "option-gail": ("total_steps", "fresh_steps", "disc_epochs", "n_eval"),
        "hier-airl": ("total_steps", "fresh_steps", "disc_epochs", "n_eval"),
    }
    for method, keys in between.items():
        cls, presets = get_config(method)
        q, c, p = (make_config(cls, None, b, presets) for b in BUDGETS)
        for key in keys:
            qv, cv, pv = map(attrgetter(key), (q, c, p))
            assert qv < cv < pv, (method, key, qv, cv, pv)
    # a method without one (here ICRL's presets, their class budget taken away) names its own
    monkeypatch.delitem(icrl.PRESETS, "class")
    with pytest.raises(ValueError, match=r"budget 'class' is not a budget of ICRLConfig "
                                         r"\(it has: quick, paper\)"):
        make_config(icrl.ICRLConfig, None, "class", icrl.PRESETS)
    assert cli.main(["learn", "--method", "icrl", "--task", TASK, "--budget", "class"]) == 2
    assert capsys.readouterr().err.strip().splitlines() == [
        "error: --budget class: method 'icrl' has the budgets quick, paper"]


@pytest.fixture(scope="module")
def tiny_paper_run(tmp_path_factory):
    """A finished one-round game at the paper budget with :data:`TINY` overrides, transferred
    to one test environment: ``(run folder, result)``."""
    from ilcl_lite.ilcl import learn

    run = tmp_path_factory.mktemp("tiny") / "run"
    result = learn(TASK, budget="paper", seed=0, config=TINY, out_dir=run, progress=False)
    result.transfer(out_dir=run, progress=False)
    return run, result


def _as_paper(run, tmp_path):
    """A copy of ``run`` whose run.json records no overrides (as a run at the bare preset)."""
    import json
    import shutil

    copy_ = tmp_path / "as_paper"
    shutil.copytree(run, copy_)
    meta = json.loads((copy_ / "run.json").read_text())
    meta.pop("overrides")
    (copy_ / "run.json").write_text(json.dumps(meta))
    return copy_, meta


def test_pack_refuses_runs_that_are_not_finished_paper_budget_runs(tiny_paper_run, tmp_path,
                                                                   monkeypatch):
    import json
    import shutil

    from ilcl_lite import course

    run, _ = tiny_paper_run
    root = tmp_path / "cached"
    with pytest.raises(ValueError, match=r"overrides the paper budget \(--set rounds=1 "):
        course.pack(run, TASK, root)
    bare, meta = _as_paper(run, tmp_path)
    with pytest.raises(ValueError, match=r"config differs from the paper budget in "
                                         r"crl\.batch_size, .*n_eval"):
        course.pack(bare, TASK, root)
    monkeypatch.setattr(course, "_paper_config_json", lambda task: meta["config"])
    with pytest.raises(ValueError, match=r"a run of task 'navigation-gt1', not 'wiping'"):
        course.pack(bare, "wiping", root)
    quick = tmp_path / "quick"
    shutil.copytree(bare, quick)
    (quick / "run.json").write_text(json.dumps({**meta, "budget": "quick"}))
    with pytest.raises(ValueError, match=r"at the 'quick' budget, not 'paper'"):
        course.pack(quick, TASK, root)
    shutil.rmtree(quick / "transfer")
    (quick / "run.json").write_text(json.dumps(meta))
    with pytest.raises(ValueError, match=r"not finished: no transfer record"):
        course.pack(quick, TASK, root)
    (quick / "run.json").write_text(json.dumps({**meta, "demos": "0" * 16}))
    with pytest.raises(ValueError, match=r"learned on other demonstrations \(fingerprint 0+\)"):
        course.pack(quick, TASK, root)
    (quick / "run.json").write_text(json.dumps(meta))
    (quick / "round_1" / "round.json").unlink()
    with pytest.raises(ValueError, match=r"not finished: .* has only 1 of 2 rounds"):
        course.pack(quick, TASK, root)
    with pytest.raises(ValueError, match="no run.json"):
        course.pack(tmp_path, TASK, root)
    assert not root.exists() or not any(root.iterdir())          # nothing half-written


def test_a_pack_checks_the_paper_budget_of_its_own_task():
    from ilcl_lite import course

    gt1 = course._paper_config_json("navigation-gt1")
    wiping = course._paper_config_json("wiping")
    assert sorted(course._differences(wiping, gt1)) == [
        "crl.actor_lr", "crl.critic_lr", "mining.max_generations", "mining.returns",
        "transfer_crl.actor_lr", "transfer_crl.critic_lr"]
    assert wiping["mining"]["max_generations"] == 4 and wiping["crl"]["actor_lr"] == 1e-3


def test_pack_ships_the_small_files_and_cached_run_loads_them(tiny_paper_run, tmp_path,
                                                              monkeypatch, capsys):
    import json

    from ilcl_lite import course

    run, result = tiny_paper_run
    bare, meta = _as_paper(run, tmp_path)
    (bare / "big.rrd").write_bytes(b"x" * 1000)                 # not one of the small files
    monkeypatch.setattr(course, "_paper_config_json", lambda task: meta["config"])
    root = tmp_path / "cached"
    assert course.cached_run(TASK, root) is None
    assert course.cached_dir(TASK) == course.CACHED_ROOT / TASK
    monkeypatch.setenv("ILCL_LITE_CACHED", str(root))
    assert course.cached_dir(TASK) == root / TASK
    assert course.main(["pack", str(bare), "--task", TASK, "--root", str(root)]) == 0
    assert capsys.readouterr().out.startswith(f"packed {bare} into {root / TASK}: 9 files")
    folder = root / TASK
    shipped = sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file())
    assert shipped == ["pack.json", "round_0/policy.pt", "round_0/round.json",
                       "round_0/samples.npz", "round_1/policy.pt", "round_1/round.json",
                       "round_1/samples.npz", "run.json", "transfer/test_0.json",
                       "transfer/test_0.pt"]
    info = json.loads((folder / "pack.json").read_text())
    assert info["command"] == f"python -m ilcl_lite learn --task {TASK} --budget paper --seed 0"
    assert not Path(info["source"]).is_absolute() and info["source"].endswith(bare.name)
    assert not Path(info["packed_by"].split()[4]).is_absolute()
    assert info["commit"] and info["transfer_envs"] == 1 and info["test_envs"] == 10
    assert info["wall_s"] > 0 and info["formula"] == result.constraint

    loaded = course.cached_run(TASK, root)
    assert [h["formula"] for h in loaded.history] == [h["formula"] for h in result.history]
    assert loaded.selected == result.selected and loaded.extra["cached"]["folder"] == str(folder)
    assert loaded.extra["cached"]["stale"] is False
    record = json.loads((run / "transfer" / "test_0.json").read_text())
    assert list(loaded.transfer_result["per_env"]) == [0]
    assert loaded.transfer_result["mean"].vr == record["VR"]

    shown = course.lesson_run(TASK, quick=False, cached=True, root=root)
    assert shown.source == "cached" and shown.budget == "paper" and shown.folder == folder
    assert "showing the cached paper-budget run (seed 0" in capsys.readouterr().out

    # a run of a lockstep learn (seeds 0 1 2): the manifest names the command that played it
    r1 = bare / "round_1" / "round.json"
    r1.write_text(json.dumps({**json.loads(r1.read_text()), "lockstep_seeds": [0, 1, 2]}))
    course.pack(bare, TASK, root)
    info = json.loads((folder / "pack.json").read_text())
    assert info["command"].endswith("--budget paper --seeds 0 1 2") and info["seed"] == 0

    (folder / "transfer" / "test_0.pt").unlink()                # a damaged cache is loud
    with pytest.raises(ValueError, match="has no policy test_0.pt"):
        course.cached_run(TASK, root)


def test_lesson_run_without_a_cached_run_trains_the_class_budget(tmp_path, monkeypatch, capsys):
    from ilcl_lite import course, ilcl

    calls = []
    monkeypatch.setattr(ilcl, "learn", lambda task, **kw: calls.append(kw) or "a result")
    shown = course.lesson_run(TASK, quick=False, cached=True, root=tmp_path)
    assert (shown.source, shown.budget, calls[0]["budget"]) == ("live", "class", "class")
    assert shown.folder.as_posix() == f"runs/class/{TASK}/0"
    out = capsys.readouterr().out
    assert f"no cached paper-budget run of {TASK} is shipped" in out
    assert "training live at the 'class' budget instead" in out
    assert course.lesson_run(TASK, quick=True, cached=True, root=tmp_path).budget == "quick"
    assert course.lesson_run(TASK, quick=False, cached=False, root=tmp_path).budget == "paper"
    assert [c["budget"] for c in calls] == ["class", "quick", "paper"]


def test_live_runs_train_tasks_side_by_side_as_they_would_one_after_the_other(
        tmp_path, monkeypatch, capsys):
    from ilcl_lite import course

    tasks = ["navigation-gt1", "navigation-gt2"]
    got = {}
    for workers in (2, 1):
        (tmp_path / f"workers{workers}").mkdir()
        monkeypatch.chdir(tmp_path / f"workers{workers}")
        runs = course.live_runs(tasks, "quick", config=TINY, workers=workers, progress=False)
        assert list(runs) == tasks
        for t, run in runs.items():
            assert (run.source, run.budget) == ("live", "quick")
            assert run.folder.as_posix() == f"runs/quick/{t}/0"
            assert (run.folder / "round_1").is_dir() and run.result.task == t
        got[workers] = {t: [(h["formula"], h["action_error"], h["VR"])
                            for h in run.result.history] for t, run in runs.items()}
    assert got[2] == got[1]                      # the same seed, whatever the processes
    out = capsys.readouterr().out
    assert all(f"{t}: quick-budget run done in" in out for t in tasks)
    for bad, match in (({"tasks": tasks * 2}, "distinct"), ({"budget": "huge"}, "budget must"),
                       ({"workers": -1}, "workers must")):
        kw = {"tasks": tasks, "budget": "quick", **bad}
        with pytest.raises(ValueError, match=match):
            course.live_runs(kw.pop("tasks"), kw.pop("budget"), **kw)


def test_show_recording_draws_the_tracks_and_embeds_the_viewer_only_when_asked(
        tmp_path, monkeypatch, capsys):
    import matplotlib

    matplotlib.use("Agg")
    import numpy as np
    import rerun.notebook

    from ilcl_lite import course
    from ilcl_lite.logic import parse
    from ilcl_lite.viz import log_trajectories

    phi = parse("F s0 > 0.5")
    states = np.zeros((3, 6, 2))
    states[0, 4:, 0] = 1.0                                       # only trajectory 0 satisfies
    path = log_trajectories(tmp_path / "r.rrd", states, phi)
    monkeypatch.setenv("ILCL_LITE_VIEWER", "0")
    assert not course.viewer_inline()
    fig = course.show_recording(path, states, phi, inline=None)
    rho_ax, q_ax = fig.axes
    colours = [line.get_color() for line in rho_ax.get_lines()[:3]]
    assert colours == ["tab:green", "tab:red", "tab:red"] and len(q_ax.get_lines()) == 3
    assert f"open it with `rerun {path}`" in capsys.readouterr().out

    shown = []

    class FakeViewer:
        def __init__(self, recording, width, height):
            shown.append(("init", type(recording).__name__))

        def display(self):
            shown.append(("display",))
    with monkeypatch.context() as m:
        m.setattr(rerun.notebook, "Viewer", FakeViewer)
        course.show_recording(path, states, phi, inline=True)
    assert shown == [("init", "RecordingStream"), ("display",)]
    assert "open it with" not in capsys.readouterr().out
    if rerun.notebook.HAS_NOTEBOOK:                  # rerun-sdk[notebook]: the real widget
        import rerun_notebook

        sent = []
        monkeypatch.setattr(rerun_notebook.Viewer, "send_rrd",
                            lambda self, data: sent.append(len(data)))
        course.show_recording(path, states, phi, inline=True)
        assert sum(sent) > 0                         # the recording reached the viewer


def test_output_lines_counts_every_progress_refresh():
    md, code = nbformat.v4.new_markdown_cell, nbformat.v4.new_code_cell
    cell = code("x")
    cell.outputs = [nbformat.v4.new_output("stream", name="stderr", text="a\rb\rc\n"),
                    nbformat.v4.new_output("execute_result", data={"text/plain": "1\n2"})]
    assert output_lines(_nb(md("# t\nmore"), cell)) == 5


SHIPPED = sorted(p.parent.name for p in (ROOT / "ilcl_lite" / "data" / "cached").glob("*/run.json"))


@pytest.mark.parametrize("task", SHIPPED)
def test_every_shipped_cached_run_is_whole_and_on_the_shipped_demonstrations(task):
    """What the wheel ships under ``data/cached/<task>/`` is the manifest's files at their sizes,
    and it loads as a finished run of today's demonstrations with every test environment."""
    import json

    from ilcl_lite import course

    folder = course.CACHED_ROOT / task
    info = json.loads((folder / "pack.json").read_text())
    on_disk = {p.relative_to(folder).as_posix(): p.stat().st_size for p in folder.rglob("*")
               if p.is_file() and p.name != "pack.json"}
    assert on_disk == info["files"]
    run = course.cached_run(task)
    assert run.extra["cached"]["stale"] is False
    assert run.constraint == info["formula"] and run.selected == info["selected"]
    assert len(run.transfer_result["per_env"]) == info["transfer_envs"] == info["test_envs"]
    assert len(run.history) == info["rounds"] + 1
