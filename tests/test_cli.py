"""``python -m ilcl_lite learn / evaluate`` on the quick ILCL run (shared with tests/test_ilcl.py
and notebooks 00/06/07: whichever runs first computes ``runs/quick/navigation-gt1/0``), and the
errors a user can cause, each one line naming the flag or file, exit code 2 (in this process, on
fake run folders or copies of the quick run: seconds)."""

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from ilcl_lite import cli, ilcl
from ilcl_lite.cli import default_out
from ilcl_lite.data import load_demos
from ilcl_lite.configs import make_config
from ilcl_lite.ilcl import PRESETS, ILCLConfig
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


# -- errors a user can cause: one line naming the flag, exit code 2, no traceback ---------------
def _error_line(capsys, *argv) -> str:
    """The stderr line of ``python -m ilcl_lite *argv`` run in this process, which must fail
    with exit code 2 and exactly one line."""
    code = cli.main([*argv])
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and lines[0].startswith("error: "), err
    assert "Traceback" not in err
    return lines[0]


@pytest.fixture
def no_training(monkeypatch):
    """Every error below is found before training: training fails the test."""
    def train(*args, **kwargs):
        raise AssertionError("the CLI trained instead of refusing")
    monkeypatch.setattr(ilcl, "train", train)


def _fake_run(folder: Path, finished: int, overrides: dict | None = None) -> Path:
    """A quick ILCL run folder of TASK, seed 0, as learn's checks see it: its run.json (with the
    ``overrides`` a --set gave) and the round.json markers of rounds 0..finished-1 (no
    policies)."""
    meta = {"method": "ilcl", "task": TASK, "budget": "quick", "seed": 0,
            "config": make_config(ILCLConfig, overrides, "quick", PRESETS).to_json(),
            "demos": load_demos(TASK).fingerprint(), **({"overrides": overrides} if overrides
                                                         else {})}
    folder.mkdir(parents=True)
    (folder / "run.json").write_text(json.dumps(meta))
    for k in range(finished):
        (folder / f"round_{k}").mkdir()
        (folder / f"round_{k}" / "round.json").write_text("{}")
    return folder


def test_learn_again_names_resume_and_out(capsys, monkeypatch, tmp_path, no_training):
    monkeypatch.chdir(tmp_path)
    _fake_run(tmp_path / default_out(TASK, 0, "quick"), finished=3)
    line = _error_line(capsys, "learn", "--task", TASK, "--quiet")
    assert line == (f"error: {default_out(TASK, 0, 'quick')} already holds finished rounds; "
                    f"add --resume to continue them, or --out DIR for a new run")


def test_resume_with_other_settings_names_out(capsys, tmp_path, no_training):
    run = _fake_run(tmp_path / "run", finished=3)
    line = _error_line(capsys, "learn", "--task", TASK, "--seed", "1", "--resume", "--quiet",
                       "--out", str(run))
    assert "different settings (seed)" in line and line.endswith("use --out DIR for this run")
    empty = _fake_run(tmp_path / "empty", finished=0)
    line = _error_line(capsys, "learn", "--task", TASK, "--budget", "paper", "--resume",
                       "--out", str(empty))
    assert "different settings (budget, config)" in line
    assert line.endswith("drop --resume to start it again, or use --out DIR")


def test_fewer_rounds_than_finished_names_rounds(capsys, tmp_path, no_training):
    run = _fake_run(tmp_path / "run", finished=3)
    line = _error_line(capsys, "learn", "--task", TASK, "--resume", "--rounds", "1",
                       "--out", str(run))
    assert "3 finished rounds" in line and line.endswith("pass --rounds >= 2")
    assert "rounds=" not in line.replace("--rounds=", "")


def test_evaluate_an_unfinished_run_names_the_resume_command(capsys, tmp_path):
    run = _fake_run(tmp_path / "run", finished=0)
    line = _error_line(capsys, "evaluate", str(run))
    assert line == (f"error: {run} has only 0 of 3 rounds; continue the run with `python -m "
                    f"ilcl_lite learn --task {TASK} --budget quick --seed 0 --rounds 2 --out {run} "
                    f"--resume` first")
    assert "not an ILCL run folder" in _error_line(capsys, "evaluate", str(tmp_path))
    assert "--n must be >= 1" in _error_line(capsys, "evaluate", str(run), "--n", "0")
    assert "--split test" in _error_line(capsys, "evaluate", str(run), "--variant", "1")


def test_an_out_that_cannot_be_a_folder_names_out(capsys, tmp_path, no_training):
    (tmp_path / "file").write_text("")
    line = _error_line(capsys, "learn", "--task", TASK, "--out", str(tmp_path / "file" / "run"))
    assert line.startswith(f"error: --out {tmp_path / 'file' / 'run'}: cannot create")


def test_damaged_demos_are_one_line_naming_the_file(capsys, monkeypatch, tmp_path, no_training):
    data = tmp_path / "data"
    shutil.copytree(REPO / "data" / TASK, data / TASK)
    demos = data / TASK / "demos.npz"
    demos.write_bytes(demos.read_bytes()[:1000])                    # truncated
    monkeypatch.setenv("ILCL_LITE_DATA", str(data))
    line = _error_line(capsys, "learn", "--task", TASK, "--out", str(tmp_path / "run"))
    assert str(demos) in line


def test_a_bug_still_shows_its_traceback(monkeypatch, tmp_path):
    def learn(*args, **kwargs):
        raise RuntimeError("a bug")
    monkeypatch.setattr(ilcl, "learn", learn)
    with pytest.raises(RuntimeError, match="a bug"):
        cli.main(["learn", "--task", TASK, "--out", str(tmp_path)])


@pytest.fixture
def run_copy(quick_ilcl, tmp_path):
    """A copy of the finished quick run (its rounds; no transfer records)."""
    copy = tmp_path / "run"
    shutil.copytree(RUN, copy, ignore=shutil.ignore_patterns("transfer", "*.png", "*.rrd"))
    return copy


@pytest.mark.parametrize("name", ["round.json", "samples.npz", "policy.pt"])
def test_a_damaged_round_file_is_named_with_the_way_back(capsys, run_copy, no_training, name):
    path = run_copy / "round_1" / name
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])  # truncated
    line = _error_line(capsys, "learn", "--task", TASK, "--resume", "--quiet", "--no-transfer",
                       "--out", str(run_copy))
    assert line.startswith(f"error: {path} is damaged (")
    assert line.endswith("delete round_1 and rerun with --resume to recompute that round and "
                         "the ones after it")
    line = _error_line(capsys, "evaluate", str(run_copy))
    assert line.startswith(f"error: {path} is damaged (") and f"--out {run_copy} --resume`" in line


def test_a_deleted_round_is_recomputed_with_the_rounds_after_it(run_copy, monkeypatch):
    """The way back the damaged-round error gives: resuming after deleting round_1 trains round
    1 again, and round 2 (computed from the old round 1) is no longer taken as finished."""
    class Trained(Exception):
        pass

    def train(*args, **kwargs):
        raise Trained
    monkeypatch.setattr(ilcl, "train", train)
    shutil.rmtree(run_copy / "round_1")
    with pytest.raises(Trained):
        ilcl.learn(TASK, out_dir=run_copy, resume=True, progress=False)
    assert (run_copy / "round_0" / "round.json").exists()
    assert not (run_copy / "round_2" / "round.json").exists()


def test_a_damaged_transfer_record_is_named(capsys, run_copy, no_training):
    record = run_copy / "transfer" / "test_0.json"
    record.parent.mkdir()
    record.write_text('{"VR": 1.0, "RE')
    line = _error_line(capsys, "learn", "--task", TASK, "--resume", "--quiet",
                       "--out", str(run_copy))
    assert line.startswith(f"error: {record} is damaged (JSONDecodeError")
    assert line.endswith("delete it to train and score that environment again")


def test_learn_takes_a_spec_and_records_its_name(run_copy, no_training):
    spec = get_task(TASK)
    result = ilcl.learn(spec, out_dir=run_copy, resume=True, progress=False)
    assert result.task == TASK and result.to_json()["task"] == TASK
    assert json.loads((run_copy / "run.json").read_text())["task"] == TASK
    assert cli.main(["evaluate", str(run_copy), "--n", "2"]) == 0


def test_a_run_from_before_a_new_setting_resumes(run_copy, no_training):
    """A run folder written before a config field existed (here: mining's exact_size, at its
    default) is resumed, not refused for different settings."""
    meta = json.loads((run_copy / "run.json").read_text())
    del meta["config"]["mining"]["exact_size"]
    (run_copy / "run.json").write_text(json.dumps(meta))
    result = ilcl.learn(TASK, out_dir=run_copy, resume=True, progress=False)
    assert len(result.rounds) == result.config.rounds + 1


# -- --set and --seeds -----------------------------------------------------------------------
def test_a_bad_set_is_one_line_naming_set_and_the_key(capsys, tmp_path, no_training):
    out = ["--task", TASK, "--out", str(tmp_path / "run")]
    for given, line in [
            ("crl.total_stepz=5", "error: --set crl.total_stepz: ILCLConfig.crl has no field "
                                  "'total_stepz' (fields: total_steps,"),
            ("crl.total_steps=2.5", "error: --set crl.total_steps: bad value '2.5': expected an "
                                    "integer"),
            ("rounds=0", "error: --set rounds=0: ILCLConfig.rounds must be >= 1, got 0"),
            ("crl=5", "error: --set crl: is a group of settings; set its fields"),
            ("learner_filter=yes", "error: --set learner_filter: bad value 'yes': expected true "
                                   "or false"),
            ("rounds", "error: --set rounds: expected key=value")]:
        assert _error_line(capsys, "learn", *out, "--set", given).startswith(line), given
    line = _error_line(capsys, "learn", *out, "--method", "icrl", "--set", "ppo.lr=fast")
    assert line.startswith("error: --set ppo.lr: bad value 'fast': expected a number")
    line = _error_line(capsys, "learn", *out, "--method", "ilcl-delay", "--set", "crl.delay=0")
    assert line.startswith("error: --set crl.delay: bad value '0'")
    line = _error_line(capsys, "learn", *out, "--method", "ilcl-delay", "--set",
                       "crl.delay=false")
    assert line.startswith("error: --set crl.delay=false: ilcl-delay charges")
    assert not (tmp_path / "run" / "run.json").exists()


class _Stop(Exception):
    pass


def test_set_builds_the_config_dict_and_seeds_the_lockstep_call(monkeypatch, tmp_path):
    calls = []

    def learn(task, budget="quick", seed=0, config=None, progress=True, out_dir=None,
              resume=False, rounds=None, seeds=None):
        calls.append(dict(config=config, seeds=seeds, seed=seed, out_dir=out_dir))
        raise _Stop
    monkeypatch.setattr(ilcl, "learn", learn)
    with pytest.raises(_Stop):
        cli.main(["learn", "--task", TASK, "--out", str(tmp_path), "--set",
                  "crl.total_steps=2000", "--set", "mining.patience=5", "--set", "dims=[0, 2]",
                  "--set", "mining.seconds=None", "--seeds", "0", "1"])
    assert calls == [dict(config={"crl": {"total_steps": 2000},
                                  "mining": {"patience": 5, "seconds": None}, "dims": (0, 2)},
                          seeds=[0, 1], seed=0, out_dir=tmp_path)]


def test_a_baseline_records_its_set_in_run_json(monkeypatch, tmp_path):
    from ilcl_lite.baselines import icrl

    def learn(task, budget="quick", seed=0, config=None, progress=True):
        raise _Stop
    monkeypatch.setattr(icrl, "learn", learn)
    with pytest.raises(_Stop):
        cli.main(["learn", "--method", "icrl", "--task", TASK, "--seed", "3", "--out",
                  str(tmp_path), "--set", "ppo.lr=1e-3", "--set", "ppo.hidden=[32,32]"])
    assert json.loads((tmp_path / "run.json").read_text()) == {
        "method": "icrl", "task": TASK, "budget": "quick", "seed": 3,
        "overrides": {"ppo": {"lr": 1e-3, "hidden": [32, 32]}}}
    run = _fake_run(tmp_path / "ilcl", finished=1)                # an ILCL run is not overwritten
    held = (run / "run.json").read_text()
    assert cli.main(["learn", "--method", "icrl", "--task", TASK, "--out", str(run)]) == 2
    assert (run / "run.json").read_text() == held


def test_a_run_resumes_with_its_set_and_refuses_other_values(capsys, tmp_path, no_training):
    run = _fake_run(tmp_path / "run", finished=1, overrides={"crl": {"total_steps": 2000}})
    resume = ["learn", "--task", TASK, "--resume", "--quiet", "--out", str(run)]
    line = _error_line(capsys, *resume)              # its --set: settings match, round 0 read
    assert line.startswith(f"error: {run / 'round_0' / 'round.json'} is damaged")
    line = _error_line(capsys, *resume, "--set", "crl.total_steps=2000")
    assert line.startswith(f"error: {run / 'round_0' / 'round.json'} is damaged")
    line = _error_line(capsys, *resume, "--set", "crl.total_steps=3000")
    assert "different settings (config, overrides)" in line
    plain = _fake_run(tmp_path / "plain", finished=1)
    line = _error_line(capsys, "learn", "--task", TASK, "--resume", "--out", str(plain),
                       "--set", "crl.total_steps=2000")
    assert "different settings (config, overrides)" in line
    line = _error_line(capsys, "evaluate", str(run))
    assert "--rounds 2 --set crl.total_steps=2000 --out" in line


def test_seeds_are_for_the_lockstep_methods(capsys, tmp_path, no_training):
    line = _error_line(capsys, "learn", "--task", TASK, "--method", "icrl", "--seeds", "0", "1")
    assert line == "error: --seeds: method 'icrl' learns one seed per run; use --seed"
    line = _error_line(capsys, "learn", "--task", TASK, "--seeds", "1", "1")
    assert line == "error: --seeds must be distinct, got 1 1"
    assert default_out(TASK, 0, "quick").parent == Path("runs/quick") / TASK
