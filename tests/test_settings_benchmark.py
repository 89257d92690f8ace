"""benchmarks/settings.py without its runs: the plan, the chosen-defaults rule on hand-made
cells, and the resume / skip of finished cells with ``learn`` replaced by a fake; the
``penalty_factor`` field of Eq. (9) it measures."""

import json
from types import SimpleNamespace

import numpy as np
import pytest

from ilcl_lite.data import load_demos
from ilcl_lite.metrics import Metrics
from ilcl_lite.mining import MiningConfig
from ilcl_lite.mining.ga import _regularized
from ilcl_lite.task_specs import TASKS, get_task


@pytest.fixture(scope="module")
def settings(load_benchmark):
    return load_benchmark("settings", "bench_settings")


def test_the_plan_merges_budget_and_variant_and_reuses_the_baseline(settings):
    cells = settings.plan(["baseline", "zeta0.003", "wipe_cap4"], ["navigation-gt1", "wiping"],
                          "reduced", {})
    by = {(c["variant"], c["task"]): c for c in cells}
    assert len(cells) == 6
    z = by["zeta0.003", "wiping"]["config"]
    assert z["mining"] == {"zeta": 0.003} and z["rounds"] == 3
    assert z["crl"] == {"total_steps": 30_000} and z["n_eval"] == 300
    assert by["baseline", "wiping"]["config"] == settings.BUDGETS["reduced"][1]
    assert by["wipe_cap4", "wiping"]["config"]["mining"] == {"max_generations": 4}
    alias = by["wipe_cap4", "navigation-gt1"]
    assert (alias["status"], alias["runs_as"]) == ("alias", "baseline/navigation-gt1")
    assert {c["status"] for k, c in by.items() if k != ("wipe_cap4", "navigation-gt1")} == \
        {"todo"}
    held = {"seeds": settings.SEEDS, "demos": load_demos("wiping").fingerprint()}
    done = {"baseline/wiping": {"config": by["baseline", "wiping"]["config"], **held},
            "zeta0.003/wiping": {"config": {"rounds": 9}, **held},
            "smallest/wiping": {"config": settings.cell_config("smallest", "wiping", "reduced"),
                                **held, "demos": "0" * 16}}               # other demos: stale
    names = ["baseline", "zeta0.003", "smallest"]
    again = {c["variant"]: c["status"]
             for c in settings.plan(names, ["wiping"], "reduced", done)}
    assert again == {"baseline": "done", "zeta0.003": "todo", "smallest": "todo"}
    # every variant builds a valid ILCLConfig on every task, and the steps follow the budget
    for v in settings.VARIANTS:
        for t in TASKS:
            steps = settings.trained_steps(settings.cell_config(v.name, t, "reduced"), "reduced")
            assert steps == 15_000 + 3 * 30_000


def test_upsilon_per_task_is_a_tenth_of_the_median_gt_feature_range(settings):
    for task in ("navigation-gt1", "peg"):
        spec = get_task(task)
        s = np.asarray(load_demos(task).states)[..., list(spec.gt_features)]
        want = 0.1 * np.median(s.max(axis=(0, 1)) - s.min(axis=(0, 1)))
        assert settings.task_upsilon(task) == pytest.approx(want, rel=2e-3)
    assert settings.task_upsilon("peg") < 0.01 < settings.task_upsilon("navigation-gt1") < 1.0
    config = settings.cell_config("upsilon_task", "peg", "reduced")
    assert config["crl"] == {"total_steps": 30_000, "upsilon": settings.task_upsilon("peg")}


def _cell(vr, rew, task="t"):
    return {"task": task, "selected_mean": {"vr": vr, "rew": rew, "tr": 0.0}}


def test_chosen_defaults_lowest_mean_vr_among_the_values_with_rew_on_every_task(settings):
    tasks = ["navigation-gt1", "peg"]
    cells = {"baseline/navigation-gt1": _cell(20.0, 0.9), "baseline/peg": _cell(10.0, 0.85),
             "margin0/navigation-gt1": _cell(12.0, 0.9), "margin0/peg": _cell(12.0, 0.81),
             "maxmargin/navigation-gt1": _cell(1.0, 0.95), "maxmargin/peg": _cell(2.0, 0.79),
             "zeta0.003/navigation-gt1": _cell(30.0, 0.5), "zeta0.003/peg": _cell(5.0, 0.99),
             "factor_one/navigation-gt1": _cell(0.0, 1.0)}              # factor_one/peg missing
    got = {d["setting"]: d for d in settings.chosen_defaults(cells, tasks)}
    margin = got["expert margin"]
    assert margin["chosen"] == "margin0"       # mean VR 12; maxmargin's is lower, REW 0.79
    assert [v["variant"] for v in margin["values"]] == ["baseline", "margin0", "maxmargin"]
    assert margin["values"][2]["ok"] is False and margin["values"][1]["vr"] == 12.0
    assert got["zeta of Eq. (9)"]["chosen"] == "baseline"  # zeta fails REW on task a
    assert got["penalty factor of Eq. (9)"]["chosen"] is None
    assert "missing" in got["penalty factor of Eq. (9)"]["rule"]
    # no value reaches REW 0.8 on every task: the highest mean REW
    low = {"baseline/navigation-gt1": _cell(1.0, 0.5), "baseline/peg": _cell(1.0, 0.5),
           "smallest/navigation-gt1": _cell(50.0, 0.7), "smallest/peg": _cell(50.0, 0.75)}
    returns = {d["setting"]: d for d in settings.chosen_defaults(low, tasks)}["mining returns"]
    assert returns["chosen"] == "smallest" and "highest mean REW" in returns["rule"]
    # the wiping cap reads the baseline's cells on the other tasks
    cap = {"baseline/navigation-gt1": _cell(10.0, 0.9), "baseline/wiping": _cell(40.0, 0.9),
           "wipe_cap4/wiping": _cell(20.0, 0.9)}
    d = {d["setting"]: d for d in settings.chosen_defaults(cap, ["navigation-gt1", "wiping"])}
    assert d["wiping mining-step cap"]["chosen"] == "wipe_cap4"
    assert d["wiping mining-step cap"]["values"][1]["vr"] == 15.0


def test_chosen_per_task_uses_each_tasks_own_rew_bound(settings):
    bound = settings.PAPER["navigation-gt2"]["rew"] - settings.PER_TASK_REW_SLACK   # 0.59
    cells = {"baseline/navigation-gt1": _cell(20.0, 0.9),
             "baseline/navigation-gt2": _cell(90.0, 0.9),
             "smallest/navigation-gt1": _cell(25.0, 0.9),
             "smallest/navigation-gt2": _cell(50.0, bound + 0.01),
             "zeta0.003/navigation-gt1": _cell(10.0, 0.9),
             "zeta0.003/navigation-gt2": _cell(40.0, bound - 0.01)}
    tasks = ["navigation-gt1", "navigation-gt2"]
    got = {t: {d["setting"]: d for d in ds}
           for t, ds in settings.chosen_per_task(cells, tasks).items()}
    assert got["navigation-gt2"]["mining returns"]["chosen"] == "smallest"   # REW 0.6 < 0.8
    assert got["navigation-gt1"]["mining returns"]["chosen"] == "baseline"
    assert got["navigation-gt2"]["zeta of Eq. (9)"]["chosen"] == "baseline"  # below 0.59
    assert got["navigation-gt1"]["zeta of Eq. (9)"]["chosen"] == "zeta0.003"
    assert "REW >= 0.59" in got["navigation-gt2"]["zeta of Eq. (9)"]["rule"]
    # over both tasks at 0.8 smallest fails the REW floor on GT2
    both = {d["setting"]: d for d in settings.chosen_defaults(cells, tasks)}
    assert both["mining returns"]["chosen"] == "baseline"


def _fake_result(seed, formula="pB_dist > 0.25 U pG_dist < 0.08", vr=10.0):
    h = [{"round": k, "formula": f, "formula_unicode": f, "fitness": fit, "VR": v, "REW": 0.9,
          "TR": 0.01, "n": 50, "action_error": 0.1, "seconds": 2.0}
         for k, (f, fit, v) in enumerate([("true", float("nan"), 90.0), (formula, 0.8, vr)])]
    return SimpleNamespace(seed=seed, constraint=formula, extra={"formula_unicode": formula},
                           selected=1, metrics={"train": Metrics(vr, 0.9, 0.01, 50)}, history=h)


def test_cells_are_written_one_by_one_and_finished_ones_skipped(settings, monkeypatch, tmp_path,
                                                                 capsys):
    calls = []

    def fake_learn(task, budget, seeds, config, out_dir, resume, progress):
        calls.append((task, budget, tuple(seeds), str(out_dir), resume))
        if len(calls) == 2 and fail["second"]:
            raise RuntimeError("killed")
        return [_fake_result(s, vr=5.0 * (s + 1)) for s in seeds]

    fail = {"second": True}
    monkeypatch.setattr(settings, "learn", fake_learn)
    monkeypatch.setattr(settings, "RESULTS", tmp_path)
    argv = ["--budget", "tiny", "--tasks", "navigation-gt1", "--variants",
            "baseline,zeta0.003", "--runs", str(tmp_path / "runs")]
    with pytest.raises(RuntimeError):
        settings.main(argv)
    data = json.loads((tmp_path / "settings_tiny.json").read_text())
    assert list(data["cells"]) == ["baseline/navigation-gt1"]      # written before the crash
    c = data["cells"]["baseline/navigation-gt1"]
    assert c["command"].startswith("python benchmarks/settings.py --budget tiny")
    assert c["commit"] and c["wall_s"] >= 0 and c["compute_s"] == 8.0
    assert c["demos"] == load_demos("navigation-gt1").fingerprint()
    assert c["selected_mean"]["vr"] == 7.5 and [s["seed"] for s in c["per_seed"]] == [0, 1]
    assert c["oracle"]["seed"] == 0 and c["oracle"]["train"]["vr"] == 5.0
    assert c["per_seed"][0]["fitness"][1] == 0.8
    assert calls[0] == ("navigation-gt1", "quick", (0, 1),
                        str(tmp_path / "runs" / "baseline" / "navigation-gt1"), True)
    fail["second"] = False
    calls.clear()
    settings.main(argv)
    assert [c[3].split("/")[-2] for c in calls] == ["zeta0.003"]   # baseline skipped
    calls.clear()
    settings.main(argv)
    assert calls == []
    md = (tmp_path / "settings_tiny.md").read_text()
    assert "benchmarks/settings.py" in md and "| zeta0.003 |" in md
    assert "## Chosen defaults" in md
    capsys.readouterr()
    settings.main(argv + ["--dry-run"])
    out = capsys.readouterr().out
    assert "0 to run" in out and "done" in out and calls == []


def test_a_cell_that_cannot_run_is_recorded_not_retried_and_never_chosen(settings, monkeypatch,
                                                                          tmp_path, capsys):
    calls = []

    def fake_learn(task, budget, seeds, config, out_dir, resume, progress):
        calls.append(str(out_dir))
        if config.get("learner_filter"):
            raise ValueError("round 1: learner_filter left no learner trajectory")
        return [_fake_result(s, vr=40.0) for s in seeds]

    monkeypatch.setattr(settings, "learn", fake_learn)
    monkeypatch.setattr(settings, "RESULTS", tmp_path)
    argv = ["--budget", "tiny", "--tasks", "peg", "--variants", "baseline,learner_filter",
            "--runs", str(tmp_path / "runs")]
    settings.main(argv)
    assert "learner_filter/peg: cannot run: round 1: learner_filter left" in capsys.readouterr().out
    data = json.loads((tmp_path / "settings_tiny.json").read_text())
    c = data["cells"]["learner_filter/peg"]
    assert c["cannot_run"] == "round 1: learner_filter left no learner trajectory"
    assert c["config"]["learner_filter"] is True and c["commit"] and c["demos"]
    md = (tmp_path / "settings_tiny.md").read_text()
    assert "| learner_filter | cannot run: `round 1: learner_filter left no learner" in md
    calls.clear()
    settings.main(argv)
    assert calls == []                                              # not retried
    # never chosen, even where its other tasks would win; the rate ignores it
    cells = {"baseline/navigation-gt1": _cell(50.0, 0.9), "baseline/peg": _cell(30.0, 0.9),
             "learner_filter/navigation-gt1": _cell(1.0, 1.0),
             "learner_filter/peg": {"task": "peg", "cannot_run": "no learner"}}
    d = {d["setting"]: d for d in settings.chosen_defaults(cells, ["navigation-gt1", "peg"])}
    f = d["learner set of Eq. (6)"]
    assert f["chosen"] == "baseline"
    value = settings.BY_NAME["learner_filter"].value
    assert f["values"][1] == {"variant": "learner_filter", "value": value, "vr": 1.0,
                              "rew": 1.0, "ok": False, "cannot_run": "peg: no learner"}
    low = dict(cells, **{"baseline/peg": _cell(30.0, 0.1)})      # the fallback skips it too
    d = {d["setting"]: d for d in settings.chosen_defaults(low, ["navigation-gt1", "peg"])}
    assert d["learner set of Eq. (6)"]["chosen"] == "baseline"
    assert set(settings.rates("tiny")) == {"peg", "*", "source"}


def test_dry_run_estimates_from_the_measured_rate(settings, monkeypatch, tmp_path, capsys):
    monkeypatch.setattr(settings, "RESULTS", tmp_path)
    monkeypatch.setattr(settings, "learn", lambda *a, **k: pytest.fail("dry run learned"))
    tiny = {"budget": "tiny", "cells": {
        "baseline/peg": {"task": "peg", "compute_s": 100.0, "trained_steps": 10_000},
        "smallest/peg": {"task": "peg", "compute_s": 500.0, "trained_steps": 10_000}}}
    (tmp_path / "settings_tiny.json").write_text(json.dumps(tiny))
    settings.main(["--tasks", "peg", "--variants", "baseline,zeta0.003", "--dry-run"])
    out = capsys.readouterr().out
    hours = 2 * 2 * 105_000 * 0.01 / 3600   # 2 cells x 2 seeds x steps x the smallest s/step
    assert f"estimated {hours:.1f} core-hours for the 2 cells" in out
    assert "peg 10.00 ms" in out


def test_bad_selection_is_one_error_naming_the_flag(settings, capsys):
    with pytest.raises(SystemExit) as e:
        settings.main(["--variants", "baseline,nope", "--dry-run"])
    assert e.value.code == 2
    assert "error: --variants: unknown 'nope'" in capsys.readouterr().err


def test_penalty_factor_of_eq9_mean_or_one():
    f, s = np.array([1.0, 0.5, 0.0]), np.array([6, 3, 2])
    paper = _regularized(f, s, MiningConfig.paper())
    np.testing.assert_allclose(paper, f - 0.01 * 0.5 * (s - 2.0) ** 2)
    one = _regularized(f, s, MiningConfig.paper(penalty_factor="one"))
    np.testing.assert_allclose(one, f - 0.01 * (s - 2.0) ** 2)
    assert MiningConfig().penalty_factor == "mean"
    with pytest.raises(ValueError, match="penalty_factor"):
        MiningConfig(penalty_factor="max")


def test_expert_margin_zero_is_the_papers_rho_above_zero():
    from ilcl_lite.mining import mine

    rng = np.random.default_rng(3)
    experts = rng.uniform(0.3, 1.0, (6, 5, 1))             # x > 0.3 separates
    learners = rng.uniform(0.0, 0.29, (8, 5, 1))
    kw = dict(n_random=8, max_generations=1, progress=False)
    zero = mine(experts, learners, config=MiningConfig.paper(expert_margin=0.0, **kw), seed=1)
    tiny = mine(experts, learners, config=MiningConfig.paper(expert_margin=1e-6, **kw), seed=1)
    assert MiningConfig(expert_margin=0.0).fit_margin == 1e-6
    assert zero.fitness == 1.0 and zero.text == tiny.text
    with pytest.raises(ValueError, match="expert_margin"):
        MiningConfig(expert_margin=-0.01)
