"""ILCLConfig.learner_filter (Eq. 3's premise): Eq. (6) counts only the learner trajectories whose
return is at least the scripted expert's from the same initial state.

Known answers: a policy that never moves earns less than the navigation expert in every layout
(the filter keeps none: a clear error); the expert replayed as a learner earns exactly its own
return (the filter keeps all); rewards shifted above / below the reference are kept / dropped.
"""

import json

import numpy as np
import pytest
import torch

from ilcl_lite.envs import make_expert, make_task_env, rollout
from ilcl_lite.configs import make_config
from ilcl_lite.ilcl import PRESETS, ILCLConfig, expert_returns, learn, learner_mask, mining_set
from ilcl_lite.logic import TRUE
from ilcl_lite.mining import MiningConfig
from ilcl_lite.rl import CRLConfig, Policy
from ilcl_lite.rl.sac_lagrangian import Actor
from ilcl_lite.task_specs import get_task

TASK = "navigation-gt1"


def still_policy(task: str) -> Policy:
    """A Logic-CRL policy under ``true`` whose mean action is 0 (the agent stays put)."""
    spec = get_task(task)
    env = make_task_env(task)
    box = env.action_space
    policy = Policy(Actor(spec.state_dim + 1 + 1, box.shape[0], 8, box.low, box.high), TRUE,
                    spec.state_dim, True, spec.env_id, {"split": "train"})
    with torch.no_grad():
        last = policy.actor.net[-1]
        last.weight.zero_()
        last.bias.zero_()
    env.close()
    return policy


def expert_as_learner(task: str, n: int, seed: int, num_envs: int):
    """The expert's episodes from the initial states ``Policy.sample(n, seed, num_envs)`` uses
    (env i reset with seed + i once, then continuing): (states (n, T+1, k), returns (n,))."""
    e = min(num_envs, n)
    envs = [make_task_env(task) for _ in range(e)]
    trs = [rollout(envs[j % e], make_expert(task, rng=np.random.default_rng([seed, j])),
                   seed=seed + j if j < e else None) for j in range(n)]
    return np.stack([t.states for t in trs]), np.array([t.rewards.sum() for t in trs])


def test_a_still_policy_never_out_earns_the_expert():
    ro = still_policy(TASK).sample(12, seed=5, num_envs=4)
    assert np.ptp(ro.states[:, :, :2], axis=1).max() == 0          # it never moves
    ref = expert_returns(TASK, ro.states[:, 0], seed=5, num_envs=4)
    assert ref.shape == (12,)
    assert not learner_mask(ro.rewards.sum(axis=1), ref).any()


def test_the_expert_replayed_as_a_learner_is_kept_and_shifted_returns_decide():
    states, returns = expert_as_learner(TASK, 7, seed=11, num_envs=3)
    ref = expert_returns(TASK, states[:, 0], seed=11, num_envs=3)
    np.testing.assert_array_equal(ref, returns)
    assert learner_mask(returns, ref).all()                         # ties are kept (>=)
    shift = np.array([1.0, -1.0, 0.0, -1e-9, 1e-9, -5.0, 0.5])
    np.testing.assert_array_equal(learner_mask(returns + shift, ref), shift >= 0)


@pytest.mark.parametrize("task", ["wiping", "peg"])
def test_wiping_and_peg_rebuild_the_sampled_initial_states(task):
    ro = still_policy(task).sample(5, seed=3, num_envs=2)
    ref = expert_returns(task, ro.states[:, 0], seed=3, num_envs=2)
    _, returns = expert_as_learner(task, 5, seed=3, num_envs=2)
    np.testing.assert_array_equal(ref, returns)


def test_initial_states_that_are_not_the_seeds_are_refused():
    ro = still_policy(TASK).sample(6, seed=5, num_envs=3)
    with pytest.raises(ValueError, match="cannot be rebuilt"):
        expert_returns(TASK, ro.states[:, 0], seed=6, num_envs=3)           # another seed
    with pytest.raises(ValueError, match="cannot be rebuilt"):
        expert_returns(TASK, ro.states[::-1, 0], seed=5, num_envs=3)        # reordered
    with pytest.raises(ValueError, match=r"\(N, 10\)"):
        expert_returns(TASK, ro.states[:, 0, :4], seed=5)
    with pytest.raises(ValueError, match="NaN"):
        learner_mask(np.zeros(2), np.array([0.0, np.nan]))


def toy_round(returns, k=10, T=3):
    """(states, actions, rewards) of len(returns) trajectories; state[i] = index i everywhere
    so a kept row is recognisable, the reward of step 0 is the return."""
    n = len(returns)
    states = np.broadcast_to(np.arange(n, dtype=float)[:, None, None], (n, T + 1, k)).copy()
    rewards = np.zeros((n, T))
    rewards[:, 0] = returns
    return states, np.zeros((n, T, 2)), rewards


def test_mining_set_counts_only_the_learners_at_least_as_rewarding_as_the_expert():
    a, b = toy_round([3.0, 1.0, 2.0]), toy_round([0.0, 5.0])
    refs = [np.array([2.0, 2.0, 2.0]), np.array([1.0, 4.0])]
    assert len(mining_set([a, b], refs, False, 2)) == 5                 # off: all of Xi_1:2
    kept = mining_set([a, b], refs, True, 2)
    assert kept[:, 0, 0].tolist() == [0.0, 2.0, 1.0]                   # a: rows 0, 2; b: row 1
    with pytest.raises(ValueError, match="learner_filter left no learner trajectory"):
        mining_set([a, b], [np.full(3, 9.0), np.full(2, 9.0)], True, 2)
    with pytest.raises(ValueError, match="learner_filter needs"):
        mining_set([a, b], [refs[0], None], True, 2)


def tiny(filter_on: bool) -> ILCLConfig:
    crl = CRLConfig(progress=False, total_steps=200, learning_starts=100, num_envs=4,
                    batch_size=32)
    return ILCLConfig(rounds=1, n_learner=10, n_eval=10, select_samples=2,
                      reward_only_steps=200, crl=crl, transfer_crl=crl,
                      mining=MiningConfig(expert_margin=0.01, progress=False, n_random=10,
                                          max_generations=1),
                      learner_filter=filter_on)


def test_the_game_records_the_counts_and_stops_where_the_filter_keeps_nothing(tmp_path):
    """pi_1 after 200 steps is far below the expert: with the filter its round 1 has nothing to
    mine against (clear error, round 0 kept on disk); without it mining sees all 10."""
    with pytest.raises(ValueError, match="round 1: learner_filter left no learner"):
        learn(TASK, config=tiny(True), seed=0, out_dir=tmp_path / "on", progress=False)
    r0 = json.loads((tmp_path / "on" / "round_0" / "round.json").read_text())
    assert r0["n_above_expert"] == 0 and r0["n_mined"] is None
    with np.load(tmp_path / "on" / "round_0" / "samples.npz") as z:
        assert z["expert_returns"].shape == (len(z["states"]),)
    off = learn(TASK, config=tiny(False), seed=0, out_dir=tmp_path / "off", progress=False)
    assert [h["n_mined"] for h in off.history] == [None, 10]
    assert off.history[0]["n_above_expert"] == 0


def test_a_run_folder_from_before_the_filter_resumes(tmp_path):
    """run.json without learner_filter, round.json without the counts, samples.npz without the
    expert's returns: resuming at the defaults loads the rounds (counts unknown)."""
    out = tmp_path / "old"
    first = learn(TASK, config=tiny(False), seed=0, out_dir=out, progress=False)
    meta = json.loads((out / "run.json").read_text())
    del meta["config"]["learner_filter"]
    (out / "run.json").write_text(json.dumps(meta))
    for k in (0, 1):
        d = out / f"round_{k}"
        info = json.loads((d / "round.json").read_text())
        del info["n_mined"], info["n_above_expert"]
        with np.load(d / "samples.npz") as z:
            arrays = {key: z[key] for key in ("states", "actions", "rewards")}
        np.savez_compressed(d / "samples.npz", **arrays)
        (d / "round.json").write_text(json.dumps(info))
    again = learn(TASK, config=tiny(False), seed=0, out_dir=out, resume=True, progress=False)
    assert again.constraint == first.constraint
    assert [h["n_mined"] for h in again.history] == [None, None]
    assert "learner_filter" in json.loads((out / "run.json").read_text())["config"]
    with pytest.raises(ValueError, match="different settings"):     # the filter on: refused
        learn(TASK, config=tiny(True), seed=0, out_dir=out, resume=True, progress=False)


def test_the_option_is_off_by_default_and_checked():
    assert ILCLConfig().learner_filter is False
    assert make_config(ILCLConfig, None, "paper", PRESETS).to_json()["learner_filter"] is False
    with pytest.raises(ValueError, match="learner_filter must be True or False"):
        ILCLConfig(learner_filter="yes")
