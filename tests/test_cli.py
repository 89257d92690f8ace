"""``python -m ilcl_lite learn / evaluate`` on the quick ILCL run (shared with tests/test_ilcl.py
and notebooks 00/06/07: whichever runs first computes ``runs/quick/navigation-gt1/0``)."""

import json
import subprocess
import sys
from pathlib import Path

from ilcl_lite.cli import default_out
from ilcl_lite.logic import parse
from ilcl_lite.task_specs import get_task

REPO = Path(__file__).resolve().parent.parent
TASK = "navigation-gt1"
RUN = REPO / default_out(TASK, 0, "quick")


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "ilcl_lite", *args], cwd=REPO,
                          capture_output=True, text=True, timeout=1200)


def test_learn_writes_result_json_figures_and_recording():
    p = _cli("learn", "--task", TASK, "--budget", "quick", "--seed", "0", "--resume", "--quiet")
    assert p.returncode == 0, p.stderr
    assert "learned constraint:" in p.stdout and "test split (mean)" in p.stdout
    d = json.loads((RUN / "result.json").read_text())
    names = get_task(TASK).feature_names
    phi = parse(d["formula"], names=names)                   # parseable with the feature names
    assert d["constraint"] == d["formula"] and d["formula_unicode"]
    assert len(phi.atoms) >= 1
    for h in d["history"]:
        assert {"VR", "REW", "TR", "formula"} <= set(h)
    assert {"VR", "REW", "TR"} <= set(d["metrics"]["train"])
    assert {"VR", "REW", "TR"} <= set(d["transfer"]["mean"]) and d["transfer"]["per_env"]
    for name in ("rounds.png", "trajectories.png", "trajectories.rrd"):
        assert (RUN / name).stat().st_size > 0, name


def test_evaluate_rescores_the_run():
    p = _cli("evaluate", str(RUN), "--n", "20")
    assert p.returncode == 0, p.stderr
    ev = json.loads((RUN / "evaluation.json").read_text())
    assert ev["n"] == 20 and 0.0 <= ev["VR"] <= 100.0


def test_cli_errors_name_the_problem(tmp_path):
    p = _cli("evaluate", str(tmp_path))
    assert p.returncode == 2 and "not an ILCL run folder" in p.stderr
    p = _cli("learn", "--task", "nowhere")
    assert p.returncode == 2 and "invalid choice" in p.stderr
    p = _cli("learn", "--task", TASK, "--rounds", "0", "--out", str(tmp_path))
    assert p.returncode == 2 and "--rounds must be >= 1" in p.stderr


def test_learn_runs_a_baseline_through_the_same_harness(tmp_path):
    p = _cli("learn", "--method", "icrl", "--task", TASK, "--budget", "quick", "--no-transfer",
             "--quiet", "--out", str(tmp_path))
    assert p.returncode == 0, p.stderr
    d = json.loads((tmp_path / "result.json").read_text())
    assert d["method"] == "icrl" and 0.0 <= d["metrics"]["train"]["VR"] <= 100.0
    assert (tmp_path / "trajectories.png").stat().st_size > 0
    p = _cli("learn", "--method", "icrl", "--task", TASK, "--resume", "--out", str(tmp_path))
    assert p.returncode == 2 and "does not write rounds" in p.stderr
    p = _cli("learn", "--method", "icrl", "--task", TASK, "--rounds", "3", "--out", str(tmp_path))
    assert p.returncode == 2 and "plays no rounds" in p.stderr
