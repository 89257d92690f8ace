"""ILCL end to end at the quick budget on Navigation-GT1 (the two-player game, Eq. 13, resume).

The run is the ``quick_ilcl`` fixture's (tests/conftest.py), in ``runs/quick/navigation-gt1/0/``
(what ``python -m ilcl_lite learn --budget quick`` and notebooks 00/06/07 use): the first of them
to run computes it, the others resume from its finished rounds.  Delete ``runs/`` after changing
the pipeline's code.
"""

import json
import shutil
import time
from pathlib import Path

import numpy as np
import pytest
import torch

from ilcl_lite.cli import default_out
from ilcl_lite.data import load_demos
from ilcl_lite.ilcl import ILCLConfig, expert_action_error, learn, load_result
from ilcl_lite.logic import TRUE, parse, robustness

TASK = "navigation-gt1"
RUN = Path(__file__).resolve().parent.parent / default_out(TASK, 0, "quick")


def test_the_game_runs_its_rounds(quick_ilcl):
    cfg = ILCLConfig.preset("quick")
    assert [h["round"] for h in quick_ilcl.history] == list(range(cfg.rounds + 1))
    assert quick_ilcl.rounds[0].formula == TRUE                  # pi_1: reward only
    for r in quick_ilcl.rounds[1:]:
        assert r.fitness > 0                                  # rejects some learner trajectory
    sizes = [r.n_learner_total for r in quick_ilcl.rounds]
    assert sizes == sorted(sizes) and sizes[0] > 0            # Xi_{1:k} only grows
    for r in quick_ilcl.rounds:
        assert np.isfinite([r.metrics.vr, r.metrics.rew, r.metrics.tr, r.action_error]).all()


def test_every_round_formula_accepts_every_demonstration(quick_ilcl):
    demos = load_demos(TASK)
    for r in quick_ilcl.rounds:
        assert np.all(robustness(r.formula, demos.states) > 0), str(r.formula)


def test_selected_policy_violates_gt_less_often_than_reward_only_policy(quick_ilcl):
    assert quick_ilcl.metrics["train"].vr < quick_ilcl.rounds[0].metrics.vr


def test_selection_is_the_eq11_argmin_and_json_has_the_formula(quick_ilcl):
    errors = [r.action_error for r in quick_ilcl.rounds]
    assert quick_ilcl.selected == int(np.argmin(errors))
    d = json.loads(json.dumps(quick_ilcl.to_json(), default=float))
    assert parse(d["formula"], names=quick_ilcl.names) == quick_ilcl.formula
    assert d["formula_unicode"] and len(d["history"]) == len(quick_ilcl.rounds)
    assert {"VR", "REW", "TR"} <= set(d["history"][0])


def test_expert_action_error_measures_the_distance_to_the_expert_actions(quick_ilcl):
    """A policy with (near-)zero noise: its error on demos whose actions are its own mean
    actions is ~0; shifting the demo actions by (0.03, 0.04) makes the error 0.05."""
    policy = load_result(RUN).rounds[1].policy
    last = policy.actor.net[-1]
    with torch.no_grad():
        m = policy.actor.act_dim
        last.weight[m:] = 0.0
        last.bias[m:] = -50.0                                 # log_std -> LOG_STD_MIN
    demos = load_demos(TASK)
    n, t1, k = demos.states.shape
    q = policy.dfa.run(demos.states)[:, 1:]
    obs = policy.inputs(demos.states[:, :-1].reshape(-1, k), q[:, :-1].ravel(),
                        np.tile(np.arange(t1 - 1) / (t1 - 1), n))
    mean_actions = policy.act(obs).reshape(n, t1 - 1, -1)

    class Demo:
        states = demos.states
        actions = mean_actions

    assert expert_action_error(policy, Demo, samples=3) < 0.005
    Demo.actions = mean_actions + np.array([0.03, 0.04])
    assert expert_action_error(policy, Demo, samples=3) == pytest.approx(0.05, abs=0.005)


def test_resume_loads_the_finished_rounds(quick_ilcl):
    t0 = time.perf_counter()
    again = learn(TASK, budget="quick", seed=0, out_dir=RUN, resume=True, progress=False)
    assert time.perf_counter() - t0 < 30.0                    # nothing retrained
    assert [r.formula for r in again.rounds] == [r.formula for r in quick_ilcl.rounds]
    assert again.selected == quick_ilcl.selected


def test_a_shorter_run_continues_into_the_longer_game(quick_ilcl, tmp_path):
    """Rounds 0..1 of the quick game saved as a 1-round run, resumed with rounds=2: round 2 is
    the quick game's round 2 (round k depends only on the rounds before it)."""
    n = ILCLConfig.preset("quick").rounds
    meta = json.loads((RUN / "run.json").read_text())
    meta["config"]["rounds"] = n - 1
    (tmp_path / "run.json").write_text(json.dumps(meta))
    for k in range(n):
        shutil.copytree(RUN / f"round_{k}", tmp_path / f"round_{k}")
    assert load_result(tmp_path).selected <= n - 1
    longer = learn(TASK, budget="quick", seed=0, out_dir=tmp_path, resume=True, progress=False,
                   rounds=n)
    assert [r.formula for r in longer.rounds] == [r.formula for r in quick_ilcl.rounds]
    assert longer.rounds[n].action_error == pytest.approx(quick_ilcl.rounds[n].action_error)
    assert json.loads((tmp_path / "run.json").read_text())["config"]["rounds"] == n
    assert load_result(tmp_path).selected == quick_ilcl.selected
    with pytest.raises(ValueError, match=f"pass rounds >= {n}"):     # nothing on disk dropped
        learn(TASK, budget="quick", seed=0, out_dir=tmp_path, resume=True, progress=False,
              rounds=n - 1)
    with pytest.raises(ValueError, match="rounds"):
        learn(TASK, budget="quick", seed=0, out_dir=tmp_path, progress=False, rounds=0)


def test_run_folders_are_protected(quick_ilcl, tmp_path):
    shutil.copy(RUN / "run.json", tmp_path / "run.json")
    with pytest.raises(ValueError, match="different settings"):
        learn(TASK, budget="quick", seed=1, out_dir=tmp_path, resume=True, progress=False)
    meta = json.loads((RUN / "run.json").read_text())            # rounds of other demos
    (tmp_path / "run.json").write_text(json.dumps({**meta, "demos": "0" * 16}))
    with pytest.raises(ValueError, match=r"different settings \(demos\)"):
        learn(TASK, budget="quick", seed=0, out_dir=tmp_path, resume=True, progress=False)
    shutil.copy(RUN / "run.json", tmp_path / "run.json")
    shutil.copytree(RUN / "round_0", tmp_path / "round_0")
    with pytest.raises(ValueError, match="resume=True"):
        learn(TASK, budget="quick", seed=0, out_dir=tmp_path, progress=False)


def test_delay_preset_charges_the_cost_at_the_last_step_only():
    cfg = ILCLConfig.preset("quick", delay=True)
    assert cfg.crl.delay and cfg.transfer_crl.delay
    assert not ILCLConfig.preset("quick").crl.delay


def test_bad_config_is_rejected():
    with pytest.raises(ValueError, match="rounds"):
        ILCLConfig(rounds=0)
    with pytest.raises(ValueError, match="dims"):
        ILCLConfig(dims="some")
    with pytest.raises(ValueError, match="budget"):
        ILCLConfig.preset("huge")
