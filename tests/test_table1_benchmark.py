"""benchmarks/table1.py without its runs: the GT1 red-after-green edit, the acceptance targets
and the table from hand-made seed records (the long runs are the benchmark's)."""

import json

import numpy as np
import pytest

from ilcl_lite.data import load_demos
from ilcl_lite.logic import parse, robustness
from ilcl_lite.task_specs import get_task

GT1 = get_task("navigation-gt1")


@pytest.fixture(scope="module")
def table1(load_benchmark):
    return load_benchmark("table1")


def test_red_after_green_breaks_only_the_always_red_conjunct(table1):
    demos = load_demos(GT1.name).states
    edited = table1.red_after_green(demos, list(GT1.feature_names))
    assert len(edited) == len(demos)                       # every demo reaches green in time
    assert np.all(robustness(GT1.gt_formula(), edited) <= 0)
    until = parse("pB_dist > 0.25 U pG_dist < 0.08", names=GT1.feature_names)
    assert np.all(robustness(until, edited) > 0)           # the edit leaves the until intact
    changed = np.argwhere(edited != demos)
    assert set(changed[:, 2]) == {GT1.feature_names.index("pR_dist")}
    assert np.bincount(changed[:, 0]).max() == 1           # one step per trajectory
    assert table1.rejects_red_after_green("pB_dist > 0.2426 U pG_dist < 0.08715") == 0.0
    assert table1.rejects_red_after_green(table1.PAPER["navigation-gt1"]["formula"]) == 1.0


def record(seed, vr, rew, formula, test_vr=10.0, oracle_vr=None):
    """A seed record whose round 1 is Eq. (13)'s and round 2 the lowest-VR one."""
    h = [{"round": 0, "formula": "true", "formula_unicode": "⊤", "fitness": float("nan"),
          "VR": 100.0, "REW": 1.2, "TR": 0.2, "n": 1000, "action_error": 0.05,
          "n_learner": 100, "n_mined": None, "n_above_expert": 80},
         {"round": 1, "formula": formula, "formula_unicode": formula, "fitness": 0.9,
          "VR": vr, "REW": rew, "TR": 0.01, "n": 1000, "action_error": 0.03,
          "n_learner": 190, "n_mined": 100, "n_above_expert": 10},
         {"round": 2, "formula": "G pR_dist > 0.2", "formula_unicode": "□pR_dist > 0.2",
          "fitness": 0.8, "VR": vr / 2 if oracle_vr is None else oracle_vr, "REW": rew,
          "TR": 0.0, "n": 1000, "action_error": 0.04, "n_learner": 280, "n_mined": 190,
          "n_above_expert": 5}]
    m = {"vr": vr, "rew": rew, "tr": 0.01, "n": 1000}
    return {"seed": seed, "task": GT1.name, "run": f"runs/{GT1.name}/{seed}",
            "selected": {"formula": formula, "formula_unicode": formula, "round": 1,
                         "train": m, "test": {**m, "vr": test_vr}},
            "oracle": {"formula": h[2]["formula"], "formula_unicode": h[2]["formula_unicode"],
                       "round": 2, "train": {"vr": h[2]["VR"], "rew": rew, "tr": 0.0,
                                             "n": 1000}},
            "test_per_env": {"0": {**m, "vr": test_vr}}, "rounds": h, "wall_s": 3600.0}


def test_acceptance_reads_the_targets_of_the_issue(table1):
    good = "G pR_dist > 0.2 & (pB_dist > 0.25 U pG_dist < 0.08)"
    recs = [record(0, 4.0, 0.9, good), record(1, 6.0, 0.8, good),
            record(2, 30.0, 0.7, "pB_dist > 0.25 U pG_dist < 0.08", test_vr=50.0)]
    entry = table1.task_entry(GT1.name, recs)
    assert (entry["oracle"]["seed"], entry["oracle"]["round"]) == (0, 2)    # VR 2.0
    assert [r["red_after_green"] for r in entry["seeds"]] == [1.0, 1.0, 0.0]
    met = {a["target"].split(" ")[0] + str(i): a["met"] for i, a in
           enumerate(entry["acceptance"])}
    # oracle VR 2.0 <= 6.3 (met), REW 0.9 >= 0.78 (met); mean VR 13.3 <= 20 (met); mean REW
    # 0.8 >= 0.73 (met); red-after-green in 2 of 3 (met); mean test VR 23.3 > 20 (NOT met)
    assert list(met.values()) == [True, True, True, True, True, False]
    worse = table1.task_entry(GT1.name, [record(0, 30.0, 0.6, good, oracle_vr=7.0)])
    assert [a["met"] for a in worse["acceptance"]][:4] == [False, False, False, False]


def test_the_table_puts_the_paper_beside_ours_and_keeps_the_closing_note(table1, tmp_path,
                                                                          monkeypatch):
    monkeypatch.setattr(table1, "RESULTS", tmp_path)
    good = "G pR_dist > 0.2 & (pB_dist > 0.25 U pG_dist < 0.08)"
    data = {"budget": "paper",
            "tasks": {GT1.name: table1.task_entry(GT1.name, [record(0, 4.0, 0.9, good),
                                                             record(1, 8.0, 0.7, good)])}}
    table1.write(data, "paper", "python benchmarks/table1.py --tasks navigation-gt1")
    md = (tmp_path / "table1.md").read_text()
    assert "| paper (Table I) |" in md and "| 1.3 | 0.83 | 2.6e-05 |" in md
    assert "| ours, oracle (Table I) |" in md and "| ours, Eq. (13) |" in md
    assert "6.000 ± 2.000 (max 8.000)" in md                   # train VR over the two seeds
    assert "--tasks navigation-gt1` at commit " in md
    saved = json.loads((tmp_path / "table1.json").read_text())
    s = saved["tasks"][GT1.name]
    assert set(s) >= {"gt", "paper", "seeds", "wall_s"} and s["wall_s"] == 7200.0
    assert set(s["seeds"][0]) >= {"seed", "selected", "oracle"}
    assert set(s["seeds"][0]["selected"]) >= {"formula", "round", "train", "test"}
    parse(s["seeds"][0]["oracle"]["formula"], names=GT1.feature_names)
    (tmp_path / "table1.md").write_text(md + "\n## Closing note\n\nGT1 misses test VR: ...\n")
    table1.write(data, "paper", "python benchmarks/table1.py")
    assert (tmp_path / "table1.md").read_text().endswith("GT1 misses test VR: ...\n")
    assert s["demos"] == load_demos(GT1.name).fingerprint() and "earlier demonstr" not in md
    data["tasks"][GT1.name]["demos"] = "0" * 16                 # learned on other demos
    table1.write(data, "paper", "python benchmarks/table1.py")
    assert ("*These runs were learned on earlier demonstrations of navigation-gt1 (fingerprint "
            + "0" * 16) in (tmp_path / "table1.md").read_text()


def test_render_rewrites_the_table_from_the_json_and_fills_in_the_demos(table1, tmp_path,
                                                                        monkeypatch, capsys):
    from ilcl_lite.study import cell_folder

    monkeypatch.setattr(table1, "RESULTS", tmp_path)
    with pytest.raises(SystemExit) as e:
        table1.main(["--render", "--runs", str(tmp_path / "runs")])
    assert e.value.code == 2 and "--render: no table1.json to render" in capsys.readouterr().err
    entry = table1.task_entry(GT1.name, [record(3, 4.0, 0.9, "G pR_dist > 0.2")])
    del entry["demos"]                                          # written before the field
    data = {"budget": "paper", "tasks": {GT1.name: entry}}
    table1.write(data, "paper", "python benchmarks/table1.py --tasks navigation-gt1")
    folder = cell_folder(tmp_path / "runs", GT1.name, "ilcl", 3)
    folder.mkdir(parents=True)
    (folder / "run.json").write_text(json.dumps({"demos": "f" * 16}))
    table1.main(["--render", "--runs", str(tmp_path / "runs")])
    md = (tmp_path / "table1.md").read_text()
    assert "Written by `python benchmarks/table1.py --tasks navigation-gt1` at" in md
    assert "earlier demonstrations of navigation-gt1 (fingerprint " + "f" * 16 in md
    assert json.loads((tmp_path / "table1.json").read_text())["tasks"][GT1.name]["demos"] \
        == "f" * 16


def test_run_folders_are_the_study_cells_and_must_be_seed_siblings(load_benchmark, tmp_path):
    from ilcl_lite.study import cell_folder

    table1 = load_benchmark("table1")
    ilcl = load_benchmark("_ilcl")
    assert table1.WRITES[-1] == "runs/[quick/]study/<task>/ilcl/<seed>/"
    good = [cell_folder(tmp_path, GT1.name, "ilcl", s) for s in (0, 1)]
    assert good[0] == tmp_path / GT1.name / "ilcl" / "0"
    for bad in ([good[1], good[0]], [good[0], tmp_path / "other" / "1"]):
        with pytest.raises(ValueError, match="siblings named by the seeds"):
            ilcl.task_records(GT1.name, [0, 1], "quick", folders=bad)
    assert not (tmp_path / GT1.name).exists()              # refused before anything is written


def test_a_failing_task_is_reported_and_the_others_still_written(table1, tmp_path, monkeypatch,
                                                                capsys):
    """A transfer crashed in one task of a --jobs 2 run: the other task's finished records
    must still be written, the failure named at once, and the command exit non-zero."""
    monkeypatch.setattr(table1, "RESULTS", tmp_path)
    good = "G pR_dist > 0.2 & (pB_dist > 0.25 U pG_dist < 0.08)"

    def task_records(task, seeds, folders, **kw):
        if task == "wiping":
            raise AttributeError("'NoneType' object has no attribute 'distance'")
        return [record(s, 4.0, 0.9, good) for s in seeds]

    monkeypatch.setattr(table1, "task_records", task_records)
    with pytest.raises(SystemExit) as e:
        table1.main(["--tasks", "wiping", "navigation-gt1", "--seeds", "0", "1",
                     "--runs", str(tmp_path / "runs")])
    assert "error: wiping failed" in str(e.value.code)
    err = capsys.readouterr().err
    assert "wiping: FAILED" in err and "no attribute 'distance'" in err
    saved = json.loads((tmp_path / "table1.json").read_text())["tasks"]
    assert set(saved) == {GT1.name} and len(saved[GT1.name]["seeds"]) == 2
