"""The evaluation harness: expert-normalised scoring, per-environment transfer with resume."""

import json

import numpy as np
import pytest

from ilcl_lite.envs import make_expert, make_task_env, rollout
from ilcl_lite.harness import (MethodResult, RunFolderError, claim_run_folder, expert_rewards,
                               mean_metrics, n_test_envs, read_transfer_record, score,
                               score_transfer, score_transfers)
from ilcl_lite.metrics import Metrics
from ilcl_lite.task_specs import TASKS, get_task

TASK = "navigation-gt1"


class ScriptedPolicy:
    """The scripted expert behind the harness's policy interface (sample -> states, rewards)."""

    def __init__(self):
        self.trainings = 0

    def sample(self, n, seed=0, **env_kwargs):
        env = make_task_env(TASK, **env_kwargs)
        expert = make_expert(TASK)
        trajs = [rollout(env, expert, seed=seed + i) for i in range(n)]

        class Episodes:
            states = np.stack([t.states for t in trajs])
            rewards = np.stack([t.rewards for t in trajs])
        return Episodes


def test_score_normalises_by_the_expert_of_the_same_environment():
    m = score(ScriptedPolicy(), TASK, split="test", variant=2, n=20)
    assert m.rew == pytest.approx(1.0)            # the reference is these very rollouts
    assert m.n == 20 and 0.0 <= m.vr <= 100.0
    ref = expert_rewards(TASK, "test", 2)
    assert ref.shape == (20,) and np.all(ref > 0)
    assert expert_rewards(TASK).shape == (20,)     # train split: the shipped demos


def test_transfer_trains_once_per_environment_and_resumes(tmp_path):
    policy = ScriptedPolicy()
    seeds = []

    def train_fresh(env_kwargs, seed):
        assert env_kwargs["split"] == "test"
        seeds.append(seed)
        return policy

    first = score_transfer(train_fresh, TASK, variants=[0, 3], n=5, seed=7, progress=False,
                           out_dir=tmp_path)
    assert sorted(first["per_env"]) == [0, 3] and seeds == [7 + 1000, 7 + 4000]
    again = score_transfer(train_fresh, TASK, variants=[0, 3], n=5, seed=7, progress=False,
                           out_dir=tmp_path)
    assert len(seeds) == 2                         # both environments were loaded, not retrained
    assert again["mean"] == first["mean"] == mean_metrics(list(first["per_env"].values()))


def test_bad_variants_and_results_without_transfer_are_rejected():
    n = n_test_envs(TASK)
    with pytest.raises(ValueError, match="variants"):
        score_transfer(lambda kw, s: None, TASK, variants=n + 1, progress=False)
    with pytest.raises(ValueError, match="test variants"):
        score_transfer(lambda kw, s: None, TASK, variants=[n], progress=False)
    result = MethodResult("x", TASK, 0, "quick", policy=None,
                          metrics={"train": Metrics(1.0, 0.5, 0.0, 3)})
    with pytest.raises(ValueError, match="cannot transfer"):
        result.transfer()
    assert result.to_json()["metrics"]["train"] == {"VR": 1.0, "REW": 0.5, "TR": 0.0, "n": 3}


def test_a_task_is_its_name_or_its_spec():
    spec = get_task(TASK)
    assert get_task(spec) is spec and spec is TASKS[TASK]
    with pytest.raises(ValueError, match="unknown task 'nowhere'"):
        get_task("nowhere")
    assert n_test_envs(spec) == n_test_envs(TASK)
    np.testing.assert_array_equal(expert_rewards(spec, "test", 1), expert_rewards(TASK, "test", 1))
    np.testing.assert_array_equal(expert_rewards(spec), expert_rewards(TASK))
    assert score(ScriptedPolicy(), spec, split="test", variant=1, n=5) == \
        score(ScriptedPolicy(), TASK, split="test", variant=1, n=5)


def test_transfer_to_a_spec_keeps_the_records_of_its_name(tmp_path):
    policy = ScriptedPolicy()
    by_spec = score_transfer(lambda kw, s: policy, get_task(TASK), variants=[1], n=5,
                             progress=False, out_dir=tmp_path)
    by_name = score_transfer(lambda kw, s: pytest.fail("retrained"), TASK, variants=[1], n=5,
                             progress=False, out_dir=tmp_path)
    assert by_spec["mean"] == by_name["mean"]


def test_a_damaged_transfer_record_is_named(tmp_path):
    score_transfer(lambda kw, s: ScriptedPolicy(), TASK, variants=[0], n=5, progress=False,
                   out_dir=tmp_path)
    record = tmp_path / "transfer" / "test_0.json"
    record.write_text(record.read_text()[:20])                     # truncated
    with pytest.raises(RunFolderError, match=r"test_0\.json is damaged .*delete it"):
        score_transfer(lambda kw, s: pytest.fail("retrained"), TASK, variants=[0], n=5,
                       progress=False, out_dir=tmp_path)


def test_a_run_folder_adopts_settings_added_later_at_their_defaults(tmp_path):
    from ilcl_lite.harness import adopt_new_defaults
    now = {"task": "t", "config": {"rounds": 5, "mining": {"zeta": 0.01, "exact_size": 0}}}
    defaults = {"config": {"rounds": 5, "mining": {"zeta": 0.01, "exact_size": 0}}}
    older = {"task": "t", "config": {"rounds": 5, "mining": {"zeta": 0.01}}}
    (tmp_path / "run.json").write_text(json.dumps(older))
    adopt_new_defaults(tmp_path, now, defaults, "use another out_dir")
    claim_run_folder(tmp_path, now, "use another out_dir")          # no longer refused
    assert json.loads((tmp_path / "run.json").read_text()) == now
    # a new setting away from its default, or a changed old one, is still a difference
    for changed in ({"exact_size": 3, "zeta": 0.01}, {"exact_size": 0, "zeta": 0.02}):
        (tmp_path / "run.json").write_text(json.dumps(older))
        other = {**now, "config": {"rounds": 5, "mining": changed}}
        adopt_new_defaults(tmp_path, other, defaults, "use another out_dir")
        with pytest.raises(RunFolderError, match=r"different settings \(config\)"):
            claim_run_folder(tmp_path, other, "use another out_dir")


def test_transfers_of_several_runs_train_every_pair_in_one_call_and_resume(tmp_path):
    policy = ScriptedPolicy()
    calls = []

    def train_members(members):
        calls.append([(i, kw["variant"], s) for i, kw, s in members])
        return [policy] * len(members)

    runs = [(7, tmp_path / "7"), (8, tmp_path / "8")]
    first = score_transfers(train_members, TASK, runs, variants=[0, 3], n=5)
    assert calls == [[(0, 0, 1007), (0, 3, 4007), (1, 0, 1008), (1, 3, 4008)]]
    record = json.loads((tmp_path / "8" / "transfer" / "test_3.json").read_text())
    assert (record["seed"], record["ensemble"]) == (8, 4)
    assert read_transfer_record(tmp_path / "8", 3, 5, 8)[0] == first[1]["per_env"][3]
    (tmp_path / "7" / "transfer" / "test_3.json").unlink()
    again = score_transfers(train_members, TASK, runs, variants=[0, 3], n=5)
    assert calls[1:] == [[(0, 3, 4007)]] and again == first
    single = score_transfer(lambda kw, s: pytest.fail("retrained"), TASK, variants=[0, 3], n=5,
                            seed=8, progress=False, out_dir=tmp_path / "8")
    assert single == first[1]                       # the records of one path serve the other


def test_transfers_train_in_ensembles_of_at_most_the_given_size_each_kept_before_the_next(
        tmp_path):
    policy, calls, kill_at = ScriptedPolicy(), [], [2]      # killed in the second ensemble

    def train_members(members):
        calls.append([(i, kw["variant"]) for i, kw, _ in members])
        if len(calls) == kill_at[0]:
            raise KeyboardInterrupt
        return [policy] * len(members)

    runs = [(7, tmp_path / "7"), (8, tmp_path / "8")]
    with pytest.raises(KeyboardInterrupt):
        score_transfers(train_members, TASK, runs, variants=[0, 1, 3], n=5, ensemble=4)
    assert calls == [[(0, 0), (0, 1), (0, 3), (1, 0)], [(1, 1), (1, 3)]]
    kept = sorted(p.relative_to(tmp_path).as_posix() for p in tmp_path.glob("*/transfer/*.json"))
    assert kept == ["7/transfer/test_0.json", "7/transfer/test_1.json", "7/transfer/test_3.json",
                    "8/transfer/test_0.json"]               # the first ensemble survived
    assert json.loads((tmp_path / "8" / "transfer" / "test_0.json").read_text())["ensemble"] == 4
    calls.clear()
    kill_at[0] = 0                                          # resumed, not killed
    score_transfers(train_members, TASK, runs, variants=[0, 1, 3], n=5, ensemble=4)
    assert calls == [[(1, 1), (1, 3)]]                      # only the lost pairs again
    with pytest.raises(ValueError, match="ensemble must be >= 1 pair, got 0"):
        score_transfers(train_members, TASK, runs, variants=[0], n=5, ensemble=0)


def test_the_paper_budget_scores_1000_episodes_per_policy_for_every_method():
    """Section V-B: 10^3 trajectories from every policy, train and each test environment; the
    quick presets keep their small counts (CI)."""
    from ilcl_lite.configs import make_config
    from ilcl_lite.methods import METHODS, get_config

    for method in METHODS:
        cls, presets = get_config(method)
        paper = make_config(cls, None, "paper", presets)
        assert (paper.n_eval, paper.n_transfer_eval) == (1000, 1000), method
        quick = make_config(cls, None, "quick", presets)
        assert quick.n_transfer_eval <= 100 and quick.n_eval <= 100, method


def test_a_baseline_result_transfers_on_its_configs_episode_count():
    from ilcl_lite.baselines.common import finish

    policy = ScriptedPolicy()
    result = finish("x", get_task(TASK), 0, "paper", policy, 0.0, constraint="c", history=[],
                    train_fresh=lambda kw, s: policy, n_eval=4, n_transfer=6)
    assert result.metrics["train"].n == 4 and result.n_transfer == 6
    assert result.transfer(variants=[0], progress=False)["per_env"][0].n == 6
    assert result.transfer(variants=[0], n=3, progress=False)["mean"].n == 3


def test_git_commit_is_dirty_for_code_but_not_for_the_benchmarks_results(tmp_path):
    import subprocess

    from ilcl_lite.harness import git_commit

    def git(*args):
        subprocess.run(["git", "-C", str(tmp_path), *args], check=True, capture_output=True)

    (tmp_path / "benchmarks" / "results").mkdir(parents=True)
    (tmp_path / "benchmarks" / "diagnostics" / "results").mkdir(parents=True)
    (tmp_path / "code.py").write_text("x = 1\n")
    (tmp_path / "benchmarks" / "results" / "table.md").write_text("| a |\n")
    (tmp_path / "benchmarks" / "diagnostics" / "results" / "diag.png").write_bytes(b"a")
    git("init", "-q")
    git("add", ".")
    git("-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "c")
    head = subprocess.run(["git", "-C", str(tmp_path), "rev-parse", "--short", "HEAD"],
                          capture_output=True, text=True, check=True).stdout.strip()
    assert git_commit(tmp_path) == head
    (tmp_path / "benchmarks" / "results" / "table.md").write_text("| b |\n")
    assert git_commit(tmp_path) == head                    # a benchmark rewrote its results
    (tmp_path / "benchmarks" / "diagnostics" / "results" / "diag.png").write_bytes(b"b")
    assert git_commit(tmp_path) == head                    # and a diagnostic its figure
    (tmp_path / "code.py").write_text("x = 2\n")
    assert git_commit(tmp_path) == head + "+dirty"
    assert git_commit(tmp_path / "nowhere") == "unknown"
