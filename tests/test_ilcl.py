"""ILCL end to end at the quick budget on Navigation-GT1 (the two-player game, Eq. 13, resume).

The run is the ``quick_ilcl`` fixture's (tests/conftest.py), in ``runs/quick/navigation-gt1/0/``
(what ``python -m ilcl_lite learn --budget quick`` and notebooks 00/06/07 use): the first of them
to run computes it, the others resume from its finished rounds.  Delete ``runs/`` after changing
the pipeline's code.
"""

import json
import shutil
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch

from ilcl_lite.cli import default_out
from ilcl_lite.data import load_demos
from ilcl_lite import ilcl
from ilcl_lite.configs import make_config
from ilcl_lite.ilcl import (DELAY_PRESETS, PRESETS, ILCLConfig, actions_on_demos,
                            expert_action_error, learn, load_result, round_seed)
from ilcl_lite.logic import TRUE, parse, robustness
from ilcl_lite.task_specs import get_task

TASK = "navigation-gt1"
RUN = Path(__file__).resolve().parent.parent / default_out(TASK, 0, "quick")
QUICK = make_config(ILCLConfig, None, "quick", PRESETS)


def test_the_game_runs_its_rounds(quick_ilcl):
    cfg = QUICK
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
    sampled, at_mean = actions_on_demos(policy, Demo, samples=3)
    assert sampled.shape == (3, *mean_actions.shape)
    np.testing.assert_allclose(at_mean, mean_actions, atol=1e-6)
    Demo.actions = mean_actions + np.array([0.03, 0.04])
    assert expert_action_error(policy, Demo, samples=3) == pytest.approx(0.05, abs=0.005)


def test_resume_loads_the_finished_rounds(quick_ilcl):
    t0 = time.perf_counter()
    again = learn(TASK, budget="quick", seed=0, out_dir=RUN, resume=True, progress=False)
    assert time.perf_counter() - t0 < 30.0                    # nothing retrained
    assert [r.formula for r in again.rounds] == [r.formula for r in quick_ilcl.rounds]
    assert again.selected == quick_ilcl.selected


def test_a_shorter_run_continues_into_the_longer_game(tmp_path):
    """Rounds 0..1 of a 2-round game (:data:`TINY` at the quick preset's N) saved as a 1-round
    run, resumed with rounds=2: round 2 is the game's round 2 (round k depends only on the
    rounds before it)."""
    config = {k: v for k, v in TINY.items() if k != "rounds"}
    n = QUICK.rounds
    game = learn(TASK, config=config, seed=0, out_dir=tmp_path / "game", progress=False)
    assert len(game.rounds) == n + 1
    short = tmp_path / "short"
    short.mkdir()
    meta = json.loads((tmp_path / "game" / "run.json").read_text())
    meta["config"]["rounds"] = n - 1
    (short / "run.json").write_text(json.dumps(meta))
    for k in range(n):
        shutil.copytree(tmp_path / "game" / f"round_{k}", short / f"round_{k}")
    assert load_result(short).selected <= n - 1
    longer = learn(TASK, config=config, seed=0, out_dir=short, resume=True, progress=False,
                   rounds=n)
    assert [r.formula for r in longer.rounds] == [r.formula for r in game.rounds]
    assert longer.rounds[n].action_error == pytest.approx(game.rounds[n].action_error)
    assert json.loads((short / "run.json").read_text())["config"]["rounds"] == n
    assert load_result(short).selected == game.selected
    with pytest.raises(ValueError, match=f"pass rounds >= {n}"):     # nothing on disk dropped
        learn(TASK, config=config, seed=0, out_dir=short, resume=True, progress=False,
              rounds=n - 1)
    with pytest.raises(ValueError, match="rounds"):
        learn(TASK, config=config, seed=0, out_dir=short, progress=False, rounds=0)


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
    cfg = make_config(ILCLConfig, None, "quick", DELAY_PRESETS)
    assert cfg.crl.delay and cfg.transfer_crl.delay
    assert not QUICK.crl.delay and cfg == replace(
        QUICK, crl=replace(QUICK.crl, delay=True),
        transfer_crl=replace(QUICK.transfer_crl, delay=True))
    with pytest.raises(ValueError, match="crl.delay and transfer_crl.delay stay True"):
        ilcl.learn_delay(TASK, config={"crl": {"delay": False}}, progress=False)


def test_task_defaults_and_the_papers_mining_cap_on_wiping():
    paper = ilcl._config(None, "paper", "ilcl")
    assert paper.mining.max_generations == 5 and paper.mining.expert_margin == 0.0
    assert paper.crl.hidden == paper.transfer_crl.hidden == 128
    wiping = ilcl._config(None, "paper", "ilcl", "wiping")
    assert wiping.mining.max_generations == 4                       # the paper's cap
    assert wiping.crl.actor_lr == wiping.transfer_crl.critic_lr == 1e-3
    assert paper.mining.returns == "regularized" and wiping.mining.returns == "smallest"
    assert wiping == replace(paper, mining=replace(paper.mining, max_generations=4,
                                                   returns="smallest"),
                             crl=replace(paper.crl, actor_lr=1e-3, critic_lr=1e-3),
                             transfer_crl=replace(paper.transfer_crl, actor_lr=1e-3,
                                                  critic_lr=1e-3))
    assert ilcl._config(None, "paper", "ilcl", "peg") == paper       # no task defaults
    assert ilcl._config(None, "paper", "ilcl", "navigation-gt2") == replace(
        paper, mining=replace(paper.mining, returns="smallest"))
    # the caller's overrides win over the task's; the cap is one field away
    mine = ilcl._config({"crl": {"actor_lr": 4e-3}, "task_mining_cap": False}, "paper",
                        "ilcl", "wiping")
    assert mine.crl.actor_lr == 4e-3 and mine.crl.critic_lr == 1e-3
    assert mine.mining.max_generations == 5
    assert ilcl._config(None, "quick", "ilcl", "wiping").mining.max_generations == 2  # under it
    assert ilcl._config(paper, "paper", "ilcl", "wiping") == replace(
        paper, mining=replace(paper.mining, max_generations=4))      # an instance: as is + cap
    with pytest.raises(ValueError, match="task_mining_cap must be True or False"):
        ILCLConfig(task_mining_cap=1)


def test_bad_config_is_rejected():
    with pytest.raises(ValueError, match="rounds"):
        ILCLConfig(rounds=0)
    with pytest.raises(ValueError, match="dims"):
        ILCLConfig(dims="some")
    with pytest.raises(ValueError, match="budget"):
        make_config(ILCLConfig, None, "huge", PRESETS)
    with pytest.raises(ValueError, match=r"unknown MiningConfig fields in ILCLConfig.mining: x"):
        learn(TASK, config={"mining": {"x": 1}}, progress=False)
    with pytest.raises(ValueError, match="seeds must be distinct"):
        learn(TASK, seeds=[1, 1], progress=False)


TINY = {"rounds": 1, "n_learner": 10, "n_eval": 10, "select_samples": 2,
        "reward_only_steps": 200, "mining": {"n_random": 10, "max_generations": 1},
        "crl": {"total_steps": 200, "learning_starts": 100, "num_envs": 4, "batch_size": 32},
        "transfer_crl": {"total_steps": 200, "learning_starts": 100, "num_envs": 4,
                         "batch_size": 32}}
"""Overrides of the quick preset for a game of seconds (one round of 200 env steps)."""


def _rounds(history) -> list[tuple]:
    return [(h["round"], h["formula"], h["VR"], h["action_error"]) for h in history]


def test_lockstep_seeds_write_the_per_seed_folders_resume_and_transfer(tmp_path, monkeypatch):
    """Two seeds in lockstep: one ensemble per round, the per-seed folders ``learn(seed=s)``
    writes; seed 1 behind on resume trains alone; every (seed, env) pair of the transfer is one
    member of one ensemble, resumed per pair."""
    seeds = []
    real = ilcl.train

    def spy(*args, **kwargs):
        seeds.append(kwargs["seed"])
        return real(*args, **kwargs)
    monkeypatch.setattr(ilcl, "train", spy)
    results = learn(TASK, config=TINY, seeds=[0, 1], out_dir=tmp_path, progress=False)
    assert seeds == [[round_seed(0, 0), round_seed(1, 0)], [round_seed(0, 1), round_seed(1, 1)]]
    assert [r.seed for r in results] == [0, 1]
    for r in results:
        run = tmp_path / str(r.seed)
        meta = json.loads((run / "run.json").read_text())
        assert (meta["seed"], meta["overrides"]) == (r.seed, TINY)
        for k in (0, 1):
            assert sorted(p.name for p in (run / f"round_{k}").iterdir()) == \
                ["policy.pt", "round.json", "samples.npz"]
            assert json.loads((run / f"round_{k}" / "round.json").read_text())[
                "lockstep_seeds"] == [0, 1]
        assert _rounds(load_result(run).history) == _rounds(r.history)
    shutil.rmtree(tmp_path / "1" / "round_1")                     # seed 1 one round behind
    seeds.clear()
    again = learn(TASK, config=TINY, seeds=[0, 1], out_dir=tmp_path, progress=False, resume=True)
    assert seeds == [[round_seed(1, 1)]]
    assert _rounds(again[0].history) == _rounds(results[0].history)
    assert json.loads((tmp_path / "1" / "round_1" / "round.json").read_text())[
        "lockstep_seeds"] == [1]
    outs = [tmp_path / "0", tmp_path / "1"]
    seeds.clear()
    first = ilcl.transfer(again, variants=2, n=5, out_dir=outs, progress=False)
    assert seeds == [[1000, 2000, 1001, 2001]]                    # seed + 1000 (v + 1)
    assert json.loads((outs[1] / "transfer" / "test_1.json").read_text())["ensemble"] == 4
    (outs[1] / "transfer" / "test_1.json").unlink()
    seeds.clear()
    resumed = ilcl.transfer(again, variants=2, n=5, out_dir=outs, progress=False)
    assert seeds == [[2001]] and resumed[0] == first[0]
    assert again[1].transfer_result is resumed[1] and sorted(resumed[1]["per_env"]) == [0, 1]


def test_an_ensemble_of_one_trains_what_an_int_seed_does():
    """learn(seed=s) is the lockstep game of one seed: its rounds call rl.train with a list of
    one seed, which must train the policy an int seed trains (weights and curves)."""
    from ilcl_lite.rl import CRLConfig

    crl = CRLConfig(progress=False, total_steps=300, learning_starts=100, num_envs=4,
                    batch_size=32)
    phi = parse("G pR_dist > 0.2", names=get_task(TASK).feature_names)
    demos = load_demos(TASK)
    one = ilcl.train(get_task(TASK).env_id, phi, crl, demos=demos, seed=7)
    [member] = ilcl.train(get_task(TASK).env_id, [phi], crl, demos=demos, seed=[7])
    for (name, a), b in zip(one.actor.state_dict().items(), member.actor.state_dict().values()):
        assert torch.equal(a, b), name
    np.testing.assert_array_equal(one.history["lambda"], member.history["lambda"])
