"""A task of your own (issue 28): ``register_task``, ``Demos.from_arrays``, ``learn(name,
demos=)`` with and without GT, the CLI's ``--env-id / --demos / --features``, and the refusals
(bad specs, bad demonstrations, learner_filter without a scripted expert), on a toy env written
here, not in the package (seconds)."""

import json

import gymnasium as gym
import numpy as np
import pytest

import ilcl_lite
from ilcl_lite import TaskSpec, cli, harness, register_task, unregister_task
from ilcl_lite.data import Demos
from ilcl_lite.ilcl import learn
from ilcl_lite.logic import parse, robustness

T = 16
GOAL = 0.8


class Line(gym.Env):
    """A point on [-1, 1]: x += 0.15 a; reward 1 - |x - GOAL| per step; x_0 ~ U(-0.05, 0.05).
    Observation (1,) [x]; the features are (x, d_goal = |x - GOAL|)."""

    def __init__(self, start: float = 0.0):
        self.observation_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float64)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float64)
        self.start = float(start)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.x = self.start + self.np_random.uniform(-0.05, 0.05)
        return np.array([self.x]), {}

    def step(self, a):
        self.x = float(np.clip(self.x + 0.15 * np.clip(a[0], -1, 1), -1.0, 1.0))
        return np.array([self.x]), 1.0 - abs(self.x - GOAL), False, False, {}


gym.register(id="test_own/Line-v0", entry_point=Line, max_episode_steps=T,
             disable_env_checker=True)
gym.register(id="test_own/Line5-v0", entry_point=Line, max_episode_steps=5,
             disable_env_checker=True)


def features(obs):
    return np.array([obs[0], abs(obs[0] - GOAL)])


RULE = "x < 0.6 U x < -0.5"
"""The demonstrator's rule: touch the left (x < -0.5) before coming near the goal."""


def demonstrate(n: int = 8, seed: int = 0):
    """Scripted demonstrations (states as features): left to x < -0.55, then to the goal."""
    env = gym.make("test_own/Line-v0")
    rng = np.random.default_rng(seed)
    S, A, R = [], [], []
    for i in range(n):
        obs, _ = env.reset(seed=seed + i)
        s, a_, r_, left = [features(obs)], [], [], False
        for _ in range(T):
            left = left or obs[0] < -0.55
            target = -0.7 if not left else GOAL
            a = np.clip([(target - obs[0]) / 0.15 + rng.normal(0, 0.05)], -1, 1)
            obs, r, *_ = env.step(a)
            s.append(features(obs)), a_.append(a), r_.append(r)
        S.append(s), A.append(a_), R.append(r_)
    env.close()
    return np.array(S), np.array(A), np.array(R), seed + np.arange(n)


TINY = {"rounds": 1, "n_learner": 10, "n_eval": 10, "select_samples": 2,
        "reward_only_steps": 200, "mining": {"n_random": 10, "max_generations": 1},
        "crl": {"total_steps": 200, "learning_starts": 100, "num_envs": 4, "batch_size": 32},
        "transfer_crl": {"total_steps": 200, "learning_starts": 100, "num_envs": 4,
                         "batch_size": 32}}


@pytest.fixture
def line_task():
    """The registered toy task with GT and one test env (start at 0.2); unregistered after."""
    spec = register_task(TaskSpec(
        name="line", env_id="test_own/Line-v0", feature_names=("x", "d_goal"),
        features=features, horizon_train=T, gt_constraint=RULE,
        test_envs=[("test_own/Line-v0", {"start": 0.2})]))
    yield spec
    unregister_task("line")


@pytest.fixture
def line_nogt():
    spec = register_task(TaskSpec(name="line-nogt", env_id="test_own/Line-v0",
                                  feature_names=("x", "d_goal"), features=features,
                                  horizon_train=T))
    yield spec
    unregister_task("line-nogt")


def test_register_task_makes_the_wrapper_env(line_task):
    assert ilcl_lite.register_task is register_task
    env = gym.make(line_task.make_id)
    obs, _ = env.reset(seed=3)
    assert obs.shape == (2,) and obs[1] == pytest.approx(abs(obs[0] - GOAL))
    for t in range(T):
        obs, r, term, trunc, _ = env.step(np.array([1.0]))
        assert not term and trunc == (t == T - 1)
    test = gym.make(line_task.make_id, split="test", variant=0)
    assert abs(test.reset(seed=0)[0][0] - 0.2) <= 0.05
    assert harness.n_test_envs("line") == 1


def test_register_task_refusals_name_the_field(line_task):
    with pytest.raises(ValueError, match="already registered.*replace=True"):
        register_task(line_task)
    assert register_task(line_task, replace=True) == line_task
    base = dict(name="other", env_id="test_own/Line-v0", feature_names=("x", "d_goal"),
                features=features, horizon_train=T)
    bad = [({"name": "navigation-gt1"}, "TaskSpec.name"),
           ({"name": "a b"}, "TaskSpec.name"),
           ({"feature_names": ("x",)}, "feature_names names 1 features"),
           ({"feature_names": ("x", "x")}, "TaskSpec.feature_names has duplicates"),
           ({"horizon_train": 0}, "TaskSpec.horizon_train"),
           ({"horizon_train": T + 4}, "horizon"),
           ({"gt_constraint": "F y < 1"}, "TaskSpec.gt_constraint"),
           ({"env_id": "test_own/Nowhere-v0"}, "TaskSpec.env_id"),
           ({"test_envs": [3]}, r"TaskSpec.test_envs\[0\]"),
           ({"features": 7}, "TaskSpec.features")]
    for change, message in bad:
        with pytest.raises(ValueError, match=message):
            register_task(TaskSpec(**{**base, **change}))
        assert "other" not in ilcl_lite.task_specs.REGISTERED
    with pytest.raises(ValueError, match="ended at step 5 of horizon 16"):
        register_task(TaskSpec(**{**base, "env_id": "test_own/Line5-v0"}))


def test_demos_from_arrays_refuses_bad_demonstrations(line_task):
    S, A, R, seeds = demonstrate(4)
    d = Demos.from_arrays(S, A, R, task="line", seeds=seeds)
    assert (d.task, len(d), d.horizon) == ("line", 4, T)
    assert np.allclose(d.robustness, robustness(parse(RULE, names=("x", "d_goal")), S))
    assert (d.robustness > 0).all()                     # the demonstrator follows the rule
    nan = S.copy()
    nan[2, 5, 1] = np.nan
    cases = [((S[0], A, R), r"states must be \(N, T\+1, k\)"),
             ((S, A[:3], R), "4 state sequences but 3 action"),
             ((S, A, R[:, :-1]), "T\\+1 steps"),
             ((nan, A, R), r"states has 1 NaN/inf value\(s\), the first at index \(2, 5, 1\)"),
             ((S, A, np.where(R > 0.5, np.inf, R)), "rewards has .* NaN/inf"),
             ((S[:, :-4], A[:, :-4], R[:, :-4]), "horizon T = 12 .* horizon_train = 16"),
             ((S[..., :1], A, R), "states have 1 features but task 'line' names 2"),
             ((S, np.concatenate([A, A], axis=2), R), "actions have dimension 2 .* takes 1")]
    for args, message in cases:
        with pytest.raises(ValueError, match=message):
            Demos.from_arrays(*args, task="line")
    with pytest.raises(ValueError, match="seeds must be"):
        Demos.from_arrays(S, A, R, task="line", seeds=[1, 2])


def test_learn_own_task_with_gt_end_to_end(line_task, tmp_path):
    S, A, R, seeds = demonstrate(8)
    demos = Demos.from_arrays(S, A, R, task="line", seeds=seeds)
    res = learn("line", config=TINY, demos=demos, out_dir=tmp_path, progress=False)
    assert len(res.history) == 2 and res.extra["gt_formula"] == RULE
    for h in res.history:
        assert 0.0 <= h["VR"] <= 100.0 and h["TR"] >= 0.0 and h["REW"] is not None
        assert 0.0 <= h["VR_own"] <= 100.0
    phi1 = parse(res.history[1]["formula"], names=("x", "d_goal"))
    assert (np.atleast_1d(robustness(phi1, S)) > 0).all()     # mined phi keeps the demos
    assert res.extra["oracle"]["label"] == "oracle (Table I)"
    # REW: the demonstrations score 1, random actions from their initial states 0
    low, which = harness.lower_reference("line", demos)
    assert which == "the demonstrations' initial states" and len(low) == len(demos)
    m = res.rounds[1].metrics
    ro = res.rounds[1].policy.sample(10, seed=harness.EVAL_SEED)
    expect = (ro.rewards.sum(1).mean() - low.mean()) / (R.sum(1).mean() - low.mean())
    assert m.rew == pytest.approx(expect)
    tr = res.transfer(progress=False)
    assert set(tr["per_env"]) == {0} and tr["mean"].rew is None and tr["mean"].vr is not None
    run = json.loads((tmp_path / "round_1" / "round.json").read_text())
    assert run["VR_own"] == m.vr_own


def test_learn_own_task_without_gt(line_nogt):
    S, A, R, _ = demonstrate(8)
    demos = Demos.from_arrays(S, A, R)                 # no task, no seeds: checked by learn
    res = learn("line-nogt", config=TINY, demos=demos, progress=False)
    assert res.extra["gt_formula"] is None and res.extra["oracle"] is None
    assert res.constraint == res.history[res.selected]["formula"]
    for h in res.history:
        assert h["VR"] is None and h["TR"] is None
        assert isinstance(h["REW"], float) and 0.0 <= h["VR_own"] <= 100.0
    assert res.history[0]["formula"] == "true" and np.isnan(res.history[0]["fitness"])
    assert 0.0 <= res.history[1]["fitness"] <= 1.0
    assert res.metrics["train"].vr is None
    low, which = harness.lower_reference("line-nogt", demos)     # no seeds: env resets
    assert which == f"env resets seeded {harness.EVAL_SEED}..{harness.EVAL_SEED + 19}"
    with pytest.raises(ValueError, match="no test environments"):
        res.transfer(progress=False)
    with pytest.raises(ValueError, match="learner_filter=True .* no scripted expert"):
        learn("line-nogt", config={**TINY, "learner_filter": True}, demos=demos)
    with pytest.raises(ValueError, match="no shipped demonstrations"):
        learn("line-nogt", config=TINY)
    with pytest.raises(ValueError, match="horizon T = 12"):
        learn("line-nogt", config=TINY, demos=Demos.from_arrays(S[:, :-4], A[:, :-4],
                                                                R[:, :-4]))


def _main(capsys, *argv):
    code = cli.main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_cli_env_id_demos_features(tmp_path, capsys):
    S, A, R, seeds = demonstrate(8)
    np.savez(tmp_path / "demos.npz", states=S[..., :1], actions=A, rewards=R, seeds=seeds)
    set_args = [x for k, v in (("rounds", 1), ("n_learner", 10), ("n_eval", 10),
                               ("select_samples", 2), ("reward_only_steps", 200),
                               ("mining.n_random", 10), ("mining.max_generations", 1),
                               ("crl.total_steps", 200), ("crl.learning_starts", 100),
                               ("crl.num_envs", 4), ("crl.batch_size", 32))
                for x in ("--set", f"{k}={v}")]
    out = tmp_path / "run"
    try:
        code, stdout, err = _main(capsys, "learn", "--env-id", "test_own/Line-v0", "--demos",
                                  str(tmp_path / "demos.npz"), "--features", "x",
                                  "--task", "line-cli", "--out", str(out), "--quiet",
                                  "--gt", "F x < -0.5", *set_args)
        assert code == 0, err
        assert "ground truth:       F x < -0.5" in stdout
        assert "test split: n/a" in stdout and "VR own" in stdout
        d = json.loads((out / "result.json").read_text())
        assert d["task"] == "line-cli" and d["gt_formula"] == "F x < -0.5"
        assert d["metrics"]["train"]["VR"] is not None
        code, stdout, err = _main(capsys, "learn", "--env-id", "test_own/Line-v0", "--demos",
                                  str(tmp_path / "demos.npz"), "--features", "x",
                                  "--task", "line-cli2", "--out", str(tmp_path / "r2"),
                                  "--quiet", *set_args)
        assert code == 0, err
        assert "ground truth:       n/a" in stdout and "VR   n/a" in stdout
    finally:
        for name in ("line-cli", "line-cli2"):
            if name in ilcl_lite.task_specs.REGISTERED:
                unregister_task(name)
    np.savez(tmp_path / "nan.npz", states=np.where(S[..., :1] > 0.5, np.nan, S[..., :1]),
             actions=A, rewards=R)
    errors = [(["--demos", str(tmp_path / "demos.npz"), "--features", "x"],
               "--env-id"),
              (["--env-id", "test_own/Line-v0", "--features", "x"], "--demos"),
              (["--env-id", "test_own/Line-v0", "--demos", str(tmp_path / "demos.npz")],
               "--features"),
              (["--env-id", "test_own/Line-v0", "--demos", str(tmp_path / "nowhere.npz"),
                "--features", "x"], "--demos"),
              (["--env-id", "test_own/Line-v0", "--demos", str(tmp_path / "nan.npz"),
                "--features", "x"], "NaN"),
              (["--env-id", "test_own/Line-v0", "--demos", str(tmp_path / "demos.npz"),
                "--features", "x", "y"], "--features"),
              (["--env-id", "test_own/Line-v0", "--demos", str(tmp_path / "demos.npz"),
                "--features", "x", "--gt", "F z < 1"], "--gt"),
              (["--env-id", "test_own/Line-v0", "--demos", str(tmp_path / "demos.npz"),
                "--features", "x", "--method", "icrl"], "--method")]
    for args, flag in errors:
        code, _, err = _main(capsys, "learn", "--quiet", "--out", str(tmp_path / "e"), *args)
        assert code == 2, (args, err)
        lines = err.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("error: ") and flag in lines[0], err
        assert not {"line-cli", "line-cli2"} & set(ilcl_lite.task_specs.REGISTERED)


def test_shipped_loaders_and_baselines_name_the_way_in(line_task, line_nogt):
    from ilcl_lite.data import load_demos
    from ilcl_lite.methods import get_learn

    with pytest.raises(ValueError, match="task of your own.*Demos.from_arrays"):
        load_demos("line-nogt")
    with pytest.raises(ValueError, match="task of your own.*ilcl, ilcl-delay"):
        get_learn("icrl")("line", budget="quick", progress=False)
    with pytest.raises(ValueError, match="no ground-truth constraint"):
        get_learn("icrl")("line-nogt", budget="quick", progress=False)
    with pytest.raises(ValueError, match="no scripted expert"):
        harness.expert_rewards("line-nogt")


def test_ilcl_delay_runs_on_an_own_task(line_nogt, tmp_path):
    from ilcl_lite.ilcl import learn_delay

    S, A, R, _ = demonstrate(6)
    res = learn_delay("line-nogt", config=TINY, demos=Demos.from_arrays(S, A, R),
                      out_dir=tmp_path, progress=False)
    assert res.method == "ilcl-delay" and len(res.history) == 2
    meta = json.loads((tmp_path / "run.json").read_text())
    assert meta["task"] == "line-nogt" and meta["config"]["crl"]["delay"] is True
