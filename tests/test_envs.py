"""The gymnasium tasks: API, spaces, determinism, splits, physics calibration, info/reward
agreement."""

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import ilcl_lite.envs as envs
from ilcl_lite.envs import navigation as nav
from ilcl_lite.envs import wiping as wip
from ilcl_lite.task_specs import get_task

TASKS = ("navigation-gt1", "navigation-gt2", "wiping")
IDS = {t: get_task(t).env_id for t in TASKS}


def make(task, split="train", **kw):
    return gym.make(IDS[task], split=split, **kw)


@pytest.mark.parametrize("task", TASKS)
@pytest.mark.parametrize("split,kw", [("train", {}), ("test", {}), ("test", {"variant": 1})])
def test_check_env(task, split, kw):
    env = make(task, split, **kw)
    with warnings.catch_warnings():
        warnings.simplefilter("error")            # no checker warning either, except that
        # wiping's forces are in N, [-2, 2] like Pendulum's torque, not normalised to [-1, 1]
        warnings.filterwarnings("ignore", message=".*symmetric and normalized space.*")
        check_env(env.unwrapped, skip_render_check=True)


def test_registration_idempotent():
    envs.register_envs()
    envs.register_envs()
    for task in TASKS:
        assert IDS[task] in gym.registry


@pytest.mark.parametrize("task", TASKS)
def test_attributes_come_from_task_spec(task):
    spec = get_task(task)
    for split, T in (("train", spec.horizon_train), ("test", spec.horizon_test)):
        u = make(task, split).unwrapped
        assert u.feature_names == spec.feature_names
        assert u.gt_constraint == spec.gt_constraint
        assert u.horizon == T
        assert u.observation_space.shape == (spec.state_dim,)
        assert u.observation_space.dtype == np.float64


@pytest.mark.parametrize("task", TASKS)
def test_bad_arguments(task):
    with pytest.raises(ValueError, match="split"):
        make(task, "validation")
    with pytest.raises(ValueError, match="variant"):
        make(task, "train", variant=0)
    with pytest.raises(ValueError, match="variant"):
        make(task, "test", variant=99)
    env = make(task)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(3))


def _run(env, seed, actions):
    obs, _ = env.reset(seed=seed)
    out, rews = [obs], []
    for a in actions:
        obs, r, term, trunc, _ = env.step(a)
        out.append(obs)
        rews.append(r)
    return np.array(out), np.array(rews)


@pytest.mark.parametrize("task", TASKS)
@pytest.mark.parametrize("split", ["train", "test"])
def test_same_seed_same_trajectory(task, split):
    env = make(task, split)
    rng = np.random.default_rng(0)
    T = env.unwrapped.horizon
    acts = rng.uniform(env.action_space.low, env.action_space.high, (T, 2))
    s1, r1 = _run(env, 7, acts)
    _run(env, 8, acts[::-1])                       # another episode in between
    s2, r2 = _run(env, 7, acts)
    s3, _ = _run(make(task, split), 7, acts)       # a fresh env
    np.testing.assert_array_equal(s1, s2)
    np.testing.assert_array_equal(r1, r2)
    np.testing.assert_array_equal(s1, s3)
    s4, _ = _run(env, 9, acts)
    assert not np.array_equal(s1[0], s4[0])


@pytest.mark.parametrize("task", TASKS)
def test_full_horizon_no_termination(task):
    env = make(task)
    env.reset(seed=0)
    T = env.unwrapped.horizon
    for t in range(T):
        _, _, term, trunc, info = env.step(env.action_space.sample())
        assert not term
        assert trunc == (t == T - 1)
        assert info["t"] == t + 1


@pytest.mark.parametrize("task", ["navigation-gt1", "navigation-gt2"])
def test_navigation_test_split_differs(task):
    tr, te = make(task, "train").unwrapped, make(task, "test").unwrapped
    assert tr.size == 1.0 and te.size == 1.5
    assert te.observation_space.high[0] == 1.5 and tr.observation_space.high[0] == 1.0
    counts, radii, layouts = set(), set(), []
    for v in range(nav.N_TEST_VARIANTS):
        u = make(task, "test", variant=v).unwrapped
        u.reset(seed=0)
        counts.add(tuple(np.bincount(u.regions.colors, minlength=3)))
        radii.update(np.round(u.regions.radii, 3).tolist())
        layouts.append(u.regions.centers)
        assert u.regions.centers.max() > 1.0 or len(u.regions.centers) > 3
    assert len(counts) > 1 and len(radii) > 5
    # a fixed variant keeps its layout across resets; starts and goals still vary
    u = make(task, "test", variant=3).unwrapped
    u.reset(seed=0)
    c0, s0 = u.regions.centers.copy(), u.start.copy()
    u.reset(seed=1)
    np.testing.assert_array_equal(c0, u.regions.centers)
    assert not np.array_equal(s0, u.start)
    # train: one region per colour of radius 0.05, redrawn every reset
    tr.reset(seed=0)
    assert np.array_equal(np.sort(tr.regions.colors), [0, 1, 2])
    assert np.all(tr.regions.radii == nav.TRAIN_RADIUS)


def test_wiping_test_split_differs():
    tr = make("wiping", "train").unwrapped
    tr.reset(seed=0)
    assert np.all(tr.ground_polyline()[:, 1] == 0.0)
    freqs = set()
    for v in range(wip.N_TEST_VARIANTS):
        u = make("wiping", "test", variant=v).unwrapped
        u.reset(seed=0)
        poly = u.ground_polyline()
        assert np.ptp(poly[:, 1]) > 0.03
        # the polyline is a sinusoid of the variant's frequency
        np.testing.assert_allclose(poly[:, 1],
                                   wip.AMPLITUDE * np.sin(2 * np.pi * u.frequency * poly[:, 0]))
        freqs.add(u.frequency)
    assert freqs == set(wip.TEST_FREQUENCIES)


def test_wiping_ground_distance_is_signed_and_defined_out_of_the_workspace():
    """A transfer's policy once pushed the roller through the curved ground and more than
    2 m away, where the bounded ground query found nothing (AttributeError on None)."""
    u = make("wiping", "test", variant=0).unwrapped
    u.reset(seed=0)
    x = 0.7
    h = float(u.ground_height(x))
    for y, gap in ((h + 0.3, 0.3), (h - 0.3, -0.3), (h - 5.0, -5.0)):
        assert u._ground_distance(x, y) + wip.ROLLER_RADIUS == pytest.approx(gap, abs=0.02)
    u._body.position = (x, h - 5.0)                    # tunnelled far below the ground
    obs, *_ = u.step(np.zeros(2))
    assert np.isfinite(obs).all() and obs[7] < -4.0


def test_navigation_action_is_displacement():
    env = make("navigation-gt1")
    obs, _ = env.reset(seed=3)
    a = np.array([0.05, -0.03])
    x = obs[:2]
    obs2, *_ = env.step(a)
    np.testing.assert_allclose(obs2[:2], np.clip(x + a, 0, 1), atol=1e-12)
    obs3, *_ = env.step(np.array([5.0, 5.0]))          # clipped to the bound
    np.testing.assert_allclose(obs3[:2], np.clip(obs2[:2] + nav.V_MAX, 0, 1), atol=1e-12)
    for _ in range(20):
        obs3, *_ = env.step(np.array([0.15, 0.15]))     # walls are hard
    assert np.all(obs3[:2] <= 1.0)


def test_wiping_contact_force_calibration():
    env = make("wiping")
    obs, _ = env.reset(seed=0)
    assert obs[8] == 0.0 and obs[7] > 0.1
    fcs = []
    for _ in range(30):                                 # fall, then rest on the ground
        obs, *_ = env.step(np.zeros(2))
        fcs.append(obs[8])
        if obs[7] > 1e-3:
            assert obs[8] == 0.0                          # free flight: exactly zero
    assert abs(obs[8] - wip.MASS * wip.GRAVITY) < 0.02    # resting: m g = 1 < 1.6
    assert abs(obs[7]) < 2e-3
    for _ in range(5):
        obs, *_ = env.step(np.array([0.0, -1.0]))
    assert abs(obs[8] - 2.0) < 0.02                       # pressing 1 N more
    for _ in range(10):
        obs, *_ = env.step(np.array([0.0, 2.0]))          # lift off
    assert obs[8] == 0.0 and obs[7] > 0.05


def _random_actions(draw, env, n):
    lo, hi = env.action_space.low, env.action_space.high
    xs = draw(st.lists(st.tuples(st.floats(-1, 1), st.floats(-1, 1)), min_size=n, max_size=n))
    return [lo + (np.array(x) + 1) / 2 * (hi - lo) for x in xs]


@st.composite
def episodes(draw, task, split):
    seed = draw(st.integers(0, 2**16))
    env = make(task, split)
    acts = _random_actions(draw, env, 12)
    return env, seed, acts


@pytest.mark.parametrize("task", ["navigation-gt1", "navigation-gt2"])
@pytest.mark.parametrize("split", ["train", "test"])
@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_navigation_info_and_reward_agree_with_state(task, split, data):
    env, seed, acts = data.draw(episodes(task, split))
    obs, info = env.reset(seed=seed)
    u = env.unwrapped
    for a in [None] + acts:
        if a is not None:
            obs, r, _, _, info = env.step(a)
            assert r == pytest.approx(float(nav.navigation_reward(obs)), abs=1e-12)
        assert env.observation_space.contains(obs)
        assert list(info["features"]) == list(u.feature_names)
        np.testing.assert_array_equal(np.array(list(info["features"].values())), obs)
        np.testing.assert_allclose(obs[:2], info["agent"])
        np.testing.assert_allclose(obs[2:4], u.goal)
        np.testing.assert_allclose(obs[4:], nav.navigation_features(info["agent"], u.regions),
                                   atol=1e-12)


@pytest.mark.parametrize("split", ["train", "test"])
@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_wiping_info_and_reward_agree_with_state(split, data):
    env, seed, acts = data.draw(episodes("wiping", split))
    obs, info = env.reset(seed=seed)
    for a in [None] + acts * 3:
        if a is not None:
            obs, r, _, _, info = env.step(a)
            assert r == pytest.approx(float(wip.wiping_reward(obs)), abs=1e-12)
        assert env.observation_space.contains(obs)
        np.testing.assert_array_equal(np.array(list(info["features"].values())), obs)
        (x, y), (ax, ay), (bx, by) = info["position"], info["A"], info["B"]
        np.testing.assert_allclose(obs[:4], [x - ax, y - ay, x - bx, y - by], atol=1e-12)
        np.testing.assert_allclose(obs[4:7], [*info["velocity"], info["angular_velocity"]],
                                   atol=1e-12)
        assert obs[8] == pytest.approx(math.hypot(*info["contact_impulse"]) / wip.DT, abs=1e-12)
        assert ay == pytest.approx(float(env.unwrapped.ground_height(ax)), abs=1e-12)


def test_wiping_reward_formula():
    s = np.zeros((5, 9))
    s[:, 2] = [0.0, 0.05, -0.2, 0.5, 0.1]
    s[:, 8] = [0.0, 2.0, 0.05, 1.0, 0.0]
    np.testing.assert_allclose(wip.wiping_reward(s),
                               [1.0, 1.0 + 2 - 0.8, -0.2 - 0.2 * 0.0025, -0.5 + 2 - 0.2, 0.0])


@pytest.mark.parametrize("task", TASKS)
def test_gt_satisfiable_on_novel_test_environments(task):
    """The scripted expert satisfies GT in the test split too (the samplers keep it feasible)."""
    from ilcl_lite.logic import robustness

    phi = get_task(task).gt_formula()
    policy = envs.make_expert(task)
    for v in (0, 1):
        env = make(task, "test", variant=v)
        for seed in range(3):
            assert robustness(phi, envs.rollout(env, policy, seed).states) > 0


@pytest.mark.parametrize("task", ["navigation-gt1", "navigation-gt2"])
def test_demonstrating_navigation_expert_varies_per_episode(task):
    """With an rng the expert draws its margins per episode and acts with noise, reproducibly."""
    from ilcl_lite.envs.experts import DEMO_MARGIN_RANGE, NavigationExpert
    from ilcl_lite.logic import robustness

    env = make(task, "train")
    plain = envs.rollout(env, envs.make_expert(task), 5)
    runs = [[envs.rollout(env, envs.make_expert(task, rng=3), s) for s in (5, 6)] for _ in range(2)]
    for a, b in zip(*runs):                                  # same rng, same demonstrations
        np.testing.assert_array_equal(a.actions, b.actions)
    assert not np.allclose(runs[0][0].actions, plain.actions)   # noise and other margins
    assert envs.make_expert(task).norm == "chebyshev"            # the box-speed planner
    quiet = envs.rollout(env, NavigationExpert(rng=3, action_noise=0.0, norm="chebyshev"), 5)
    noise = runs[0][0].actions - quiet.actions                # same margins, noise 0.005
    moving = (np.abs(quiet.actions).max(axis=1) > 0) & (np.abs(runs[0][0].actions).max(axis=1)
                                                        < nav.V_MAX)
    assert 0.002 < np.std(noise[moving]) < 0.008
    assert np.all(noise[-5:] == 0) and np.all(runs[0][0].actions[-5:] == 0)   # holds the goal
    expert = NavigationExpert(rng=0)
    drawn = []
    for s in range(10):
        env.reset(seed=s)
        expert.reset(env)
        drawn += list(expert.margins.values())
    lo, hi = DEMO_MARGIN_RANGE
    assert min(drawn) >= lo and max(drawn) <= hi and np.std(drawn) > 0.005
    phi = get_task(task).gt_formula()
    policy = envs.make_expert(task, rng=1)
    kept = [robustness(phi, envs.rollout(env, policy, s).states) > 0 for s in range(20)]
    assert np.mean(kept) >= 0.6
    with pytest.raises(ValueError, match="margin_range"):
        NavigationExpert(margin_range=(0.0, 0.1))
    with pytest.raises(ValueError, match="action_noise"):
        NavigationExpert(action_noise=-1.0)


def test_demonstrating_wiping_expert_ends_at_no_common_force():
    """The shipped demonstrations end at no common force (no 0.001-wide band holds them all);
    the nominal expert (no rng) ends at its f_target. The draws: test_scripted_settings."""
    from ilcl_lite.data import load_demos
    from ilcl_lite.envs.experts import WipingExpert

    env = make("wiping", "train")
    plain = envs.rollout(env, envs.make_expert("wiping"), 5)
    assert plain.states[-1, 8] == pytest.approx(WipingExpert.f_target, abs=1e-3)
    final = load_demos("wiping").states[:, -1, 8]
    assert np.ptp(final) > 0.1 and np.mean(np.abs(final - np.median(final)) < 5e-4) < 0.1


def test_gt2_tour_touches_each_reach_circle_in_no_more_steps_than_heading_for_the_centres():
    """GT2's waypoints sit on the reach circles (threshold - margin from the edge) and are
    fitted to whole steps: never slower than cutting the legs aimed at the disc centres."""
    from ilcl_lite.envs.experts import NavigationExpert, _cut_at_disc
    from ilcl_lite.envs.planning import resample_path

    env = make("navigation-gt2", "train")
    expert, faster = NavigationExpert(norm="chebyshev"), 0
    for seed in range(20):
        env.reset(seed=seed)
        expert.reset(env)
        u = env.unwrapped
        pos, cut = u.start, []
        for color, thr in ((nav.RED, 0.06), (nav.GREEN, 0.05), (nav.BLUE, 0.04)):
            (c,), (r,) = u.regions.of(color)
            reach = r + thr - expert.margin
            assert np.linalg.norm(expert.legs[len(cut)][-1] - c) == pytest.approx(reach, abs=1e-9)
            cut.append(_cut_at_disc(np.stack([pos, c]), c, reach))
            pos = cut[-1][-1]
        cut.append(np.stack([pos, u.goal]))
        centred = len(resample_path(cut, nav.V_MAX, "chebyshev"))
        assert len(expert.plan) <= centred
        faster += len(expert.plan) < centred
    assert faster >= 17                                          # measured: 17 of 20
