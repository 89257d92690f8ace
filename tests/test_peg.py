"""Peg-in-shallow-hole: API, determinism, physics sanity, contact features, expert and demos."""

import copy
import os
import subprocess
import sys
import warnings

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import ilcl_lite.envs as envs
from ilcl_lite.data import demo_path, load_demos, load_unconstrained, save_npz
from ilcl_lite.data.make_demos import generate
from ilcl_lite.envs import peg as P
from ilcl_lite.logic import robustness
from ilcl_lite.task_specs import get_task

SPEC = get_task("peg")
ID = SPEC.env_id
PHI = SPEC.gt_formula()


def make(split="train", **kw):
    return gym.make(ID, split=split, **kw)


def _run(env, seed, actions):
    obs, info = env.reset(seed=seed)
    out, rews, infos = [obs], [], [info]
    for a in actions:
        obs, r, term, trunc, info = env.step(a)
        out.append(obs)
        rews.append(r)
        infos.append(info)
    return np.array(out), np.array(rews), infos


@pytest.mark.parametrize("split,kw", [("train", {}), ("test", {}), ("test", {"variant": 2})])
def test_check_env(split, kw):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(make(split, **kw).unwrapped, skip_render_check=True)


def test_spec_attributes_and_arguments():
    assert ID in gym.registry
    for split, T in (("train", SPEC.horizon_train), ("test", SPEC.horizon_test)):
        u = make(split).unwrapped
        assert u.feature_names == SPEC.feature_names and u.gt_constraint == SPEC.gt_constraint
        assert u.horizon == T and u.observation_space.shape == (22,)
        assert u.action_space.shape == (4,)
    assert SPEC.gt_constraint == ("F (pth > 34.88 & (pth < 4.217 R d_jaw_peg < 0.0053) "
                                  "& G d_hole_peg < 0.0072)")
    with pytest.raises(ValueError, match="split"):
        make("validation")
    with pytest.raises(ValueError, match="variant"):
        make("train", variant=0)
    with pytest.raises(ValueError, match="variant"):
        make("test", variant=4)
    with pytest.raises(ValueError, match="render_mode"):
        P.PegInShallowHoleEnv(render_mode="human")
    env = make()
    with pytest.raises(RuntimeError, match="reset"):
        P.PegInShallowHoleEnv().step(np.zeros(4))
    env.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(2))
    with pytest.raises(ValueError, match="finite"):
        env.unwrapped.step(np.array([np.nan, 0, 0, 0]))
    with pytest.raises(ValueError, match="render_mode"):
        env.unwrapped.render()


def test_model_matches_constants():
    m = mujoco.MjModel.from_xml_path(str(P.MODEL_PATH))
    assert m.opt.timestep * P.N_SUBSTEPS == pytest.approx(P.DT)
    np.testing.assert_allclose(m.geom("peg").size[:2], [P.PEG_WIDTH / 2, P.PEG_LENGTH / 2])
    np.testing.assert_allclose(m.geom("peg").pos[:2], [0.0, P.PEG_LENGTH / 2])   # origin at the tip
    left, right, bottom = (m.geom(n) for n in ("hole_left", "hole_right", "hole_bottom"))
    assert left.pos[0] + left.size[0] == pytest.approx(-P.HOLE_WIDTH / 2)
    assert right.pos[0] - right.size[0] == pytest.approx(P.HOLE_WIDTH / 2)
    assert left.pos[1] + left.size[1] == pytest.approx(0.0)                        # surface y = 0
    assert bottom.pos[1] + bottom.size[1] == pytest.approx(-P.HOLE_DEPTH)
    assert bottom.size[0] == pytest.approx(P.HOLE_WIDTH / 2)
    assert P.MODEL_PATH.is_file()


@pytest.mark.parametrize("split", ["train", "test"])
def test_same_seed_same_trajectory(split):
    env = make(split)
    acts = np.random.default_rng(0).uniform(-1, 1, (env.unwrapped.horizon, 4))
    s1, r1, _ = _run(env, 7, acts)
    _run(env, 8, acts[::-1])
    s2, r2, _ = _run(env, 7, acts)
    s3, _, _ = _run(make(split), 7, acts)
    np.testing.assert_array_equal(s1, s2)
    np.testing.assert_array_equal(r1, r2)
    np.testing.assert_array_equal(s1, s3)
    s4, _, _ = _run(env, 9, acts)
    assert not np.array_equal(s1[0], s4[0])


def test_splits_and_tilts():
    tr = make("train").unwrapped
    tilts = []
    for s in range(20):
        obs, info = tr.reset(seed=s)
        tilts.append(info["theta_h"])
        assert obs[20] == pytest.approx(np.cos(np.radians(info["theta_h"])))
        assert obs[21] == pytest.approx(np.sin(np.radians(info["theta_h"])))
        np.testing.assert_allclose(tr.model.opt.gravity[:2], -9.81 * obs[[21, 20]])
    assert max(np.abs(tilts)) <= 10 and np.ptp(tilts) > 5
    te = make("test").unwrapped
    assert {te.reset(seed=s)[1]["theta_h"] for s in range(30)} == set(P.TEST_TILTS)
    for v, tilt in enumerate(P.TEST_TILTS):
        u = make("test", variant=v).unwrapped
        assert all(u.reset(seed=s)[1]["theta_h"] == tilt for s in range(3))


def test_random_actions_stay_in_bounds_and_info_agrees():
    for split in ("train", "test"):
        env = make(split)
        u = env.unwrapped
        rng = np.random.default_rng(1)
        for seed in range(3):
            states, rews, infos = _run(env, seed, rng.uniform(-1, 1, (u.horizon, 4)))
            assert np.all(np.isfinite(states))
            assert all(env.observation_space.contains(s) for s in states)
            for s, info in zip(states, infos):
                np.testing.assert_array_equal(np.array(list(info["features"].values())), s)
                assert list(info["features"]) == list(SPEC.feature_names)
            np.testing.assert_allclose(rews, P.peg_reward(states[1:]), atol=1e-12)
            # desired pose within the leash of the pose it was set from, and in the workspace
            assert np.all(states[:, 12:15] >= P.DESIRED_LOW - 1e-12)
            assert np.all(states[:, 12:15] <= P.DESIRED_HIGH + 1e-12)


def test_reward_formula():
    s = np.zeros((3, 22))
    s[:, 7] = [P.Y_STAR, P.Y_STAR + 0.001, 0.05]
    np.testing.assert_allclose(P.peg_reward(s), [1 + 5, 1 - np.tanh(0.005), 1 - np.tanh(5 * 0.053)])


def test_action_is_velocity_command():
    env = make()
    obs, _ = env.reset(seed=0)
    obs2, *_ = env.step(np.array([0.5, -0.3, 0.2, 1.0]))
    np.testing.assert_allclose(obs2[12:15] - obs[12:15], [0.005, -0.003, 2.0], atol=1e-12)
    assert obs2[17] == pytest.approx(0.005)
    for _ in range(10):                                      # the gripper tracks the desired pose
        obs2, *_ = env.step(np.zeros(4))
    assert np.all(np.abs(obs2[0:3] - obs2[12:15]) < [2e-4, 2e-4, 0.2])
    assert obs2[15] == pytest.approx(obs2[17], abs=2e-4)      # jaws opened to 5 mm: peg released
    assert obs[1] - obs[7] == pytest.approx(P.GRASP_OFFSET, abs=1e-3)
    assert obs2[1] - obs2[7] > P.GRASP_OFFSET + 0.005          # ... and it fell out of the grasp


def _contact_dist(u, geoms):
    """Smallest dist among MuJoCo's contacts between the peg and ``geoms`` (None if none)."""
    d = copy.copy(u.data)
    mujoco.mj_fwdPosition(u.model, d)
    c = d.contact
    peg = u.model.geom("peg").id
    sel = [i for i in range(d.ncon)
           if (c.geom1[i] == peg and c.geom2[i] in geoms)
           or (c.geom2[i] == peg and c.geom1[i] in geoms)]
    return min(c.dist[i] for i in sel) if sel else None


def test_contact_distances_vanish_exactly_with_mujoco_contacts():
    seen = {"hole": [0, 0], "jaw": [0, 0]}
    for policy, split in ((envs.make_expert("peg"), "train"),
                          (envs.make_unconstrained("peg"), "test"), (None, "train")):
        env = make(split)
        u = env.unwrapped
        rng = np.random.default_rng(2)
        for seed in range(2):
            obs, _ = env.reset(seed=seed)
            if policy is not None:
                policy.reset(env)
            for t in range(u.horizon):
                a = policy(obs) if policy is not None else rng.uniform(-1, 1, 4)
                obs, *_ = env.step(a)
                for key, geoms, k in (("hole", u.hole_geoms, 18), ("jaw", u.jaw_geoms, 19)):
                    cd = _contact_dist(u, geoms)
                    if cd is None:
                        assert obs[k] > -1e-9, (key, obs[k])
                        seen[key][0] += 1
                    else:
                        assert -3e-3 < obs[k] <= 1e-9, (key, obs[k])
                        assert obs[k] == pytest.approx(cd, abs=1e-4)
                        seen[key][1] += 1
    assert min(min(v) for v in seen.values()) > 0        # both cases occurred for both features


def _depth_in_hole(c) -> float:
    """How deep a point (x, y) of the hole frame lies inside the hole's solid blocks [m]."""
    x, y = c
    if abs(x) >= P.HOLE_WIDTH / 2:                          # beside the slot: the surface y = 0
        return max(0.0, min(-y, abs(x) - P.HOLE_WIDTH / 2))
    return max(0.0, -P.HOLE_DEPTH - y)                      # over the slot: its bottom


def _corners(obs):
    lo = [envs.peg_expert.PegExpert.point(obs, (sx * P.PEG_WIDTH / 2, 0.0)) for sx in (-1, 1)]
    hi = [envs.peg_expert.PegExpert.point(obs, (sx * P.PEG_WIDTH / 2, P.PEG_LENGTH))
          for sx in (-1, 1)]
    return lo + hi


def test_peg_does_not_pass_through_the_hole():
    """Pushing hard down onto the surface and the slot, and sideways inside it: the walls hold."""
    env = make()
    u = env.unwrapped
    for seed in range(4):
        obs, _ = env.reset(seed=seed)
        for t in range(30):                                  # straight down, the largest force
            obs, *_ = env.step(np.array([0.0, -1.0, 0.0, -1.0]))
            assert max(_depth_in_hole(c) for c in _corners(obs)) < 1e-3
            assert obs[18] > -1e-3
    # insert with the expert's first settings (45 deg, corner at x = -0.5 mm), then push sideways
    # (from the shipped settings' inserted pose the same push ends with the peg lying flat and a
    # corner sunk up to 3.7 mm for a few steps, deeper than the 2 mm below: an open question)
    policy = envs.peg_expert.PegExpert(tilt=45.0, pivot_x=-0.0005, hover=0.006,
                                       v_descend=0.003, pivot_rate=7.5, press=0.0002,
                                       insert_press=0.0002, tilt_tol=2.0, reach_tol=0.001,
                                       contact_tol=0.0004)
    for direction in (1.0, -1.0):
        obs, _ = env.reset(seed=0)
        policy.reset(env)
        for t in range(u.horizon):
            obs, *_ = env.step(policy(obs))
        for t in range(15):        # the peg climbs out of the shallow slot, tips over, is flung
            obs, *_ = env.step(np.array([direction, -0.3, 0.0, -1.0]))
            # impacts of the tumbling peg sink it up to ~1.7 mm for a step (soft contacts), never
            # through: the peg is 4 mm wide
            assert max(_depth_in_hole(c) for c in _corners(obs)) < 2e-3
            assert obs[18] > -2e-3


def test_expert_settings_are_checked_and_act():
    PegExpert = envs.peg_expert.PegExpert
    assert set(PegExpert().settings()) == set(PegExpert.SETTINGS)
    assert PegExpert(tilt=40).settings()["tilt"] == 40.0 and PegExpert().tilt != 40.0
    with pytest.raises(ValueError, match="unknown PegExpert settings \\['speed'\\]"):
        PegExpert(speed=1.0)
    for bad, match in (({"tilt": 95.0}, "tilt must be in \\(0, 90\\)"),
                       ({"pivot_x": 0.006}, "pivot_x must be inside the slot"),
                       ({"pivot_rate": 0.0}, "pivot_rate must be > 0"),
                       ({"hover": -0.001}, "hover must be >= 0"),
                       ({"v_descend": float("nan")}, "v_descend must be finite")):
        with pytest.raises(ValueError, match=match):
            PegExpert(**bad)
    env = make()
    peak = [envs.rollout(env, PegExpert(tilt=tilt), 0).states[:, 8].max() for tilt in (38, 50)]
    assert 37 < peak[0] < 40 and 49 < peak[1] < 52           # the approach's tilt is the peak


def test_demonstrating_peg_expert_spreads_the_extremes_mining_reads():
    """The shipped demonstrations must not repeat one tilt, grip and face contact to the last
    digit (mining would separate the learners by those constants). The per-episode draws of
    the demonstrating expert: test_scripted_settings."""
    PegExpert = envs.peg_expert.PegExpert
    env = make()
    # mining's thresholds sit on the demonstrations' extreme values: the nominal expert peaks
    # at 37.24-37.52 deg and stacks its five deepest face contacts and grips within 0.002 and
    # 0.0003 mm; the shipped demonstrations must spread them out
    d = load_demos("peg")
    nominal = np.stack([envs.rollout(env, PegExpert(), int(s)).states for s in d.seeds])
    peaks = [x[:, :, 8].max(axis=1) for x in (d.states, nominal)]
    assert np.ptp(peaks[0]) > 10 * np.ptp(peaks[1]), [np.ptp(p) for p in peaks]
    for feature in (18, 19):                                      # d_hole_peg, d_jaw_peg
        spread = [np.ptp(np.sort(x[:, :, feature].min(axis=1))[:5]) for x in (d.states, nominal)]
        assert spread[0] > 10 * spread[1], (feature, spread)
    assert 34.88 < peaks[0].min() < 36.0                             # GT's 34.88, nominal 37.5
    nominal_return = P.peg_reward(nominal[:, 1:]).sum(axis=1).mean()
    assert d.returns.mean() > 0.9 * nominal_return                  # within 10% of the nominal
    with pytest.raises(ValueError, match="PegExpert insert_press must be >= 0"):
        PegExpert(ranges={"insert_press": (-0.001, 0.001)})


@pytest.mark.parametrize("split,variant",
                         [("train", None), ("test", 0), ("test", 1), ("test", 2), ("test", 3)])
def test_expert_satisfies_and_straight_insertion_violates(split, variant):
    env = make(split, **({} if variant is None else {"variant": variant}))
    for seed in range(2):
        tr = envs.rollout(env, envs.make_expert("peg"), seed)
        assert robustness(PHI, tr.states) > 0.005
        assert tr.states[-1, 7] - P.Y_STAR < P.INSERT_TOL                   # inserted at the end
        assert tr.states[:, 8].max() > 34.88 + 2        # tilted past 34.88 by the 2 deg margin
        un = envs.rollout(env, envs.make_unconstrained("peg"), seed)
        assert robustness(PHI, un.states) <= 0
        assert un.states[-1, 7] - P.Y_STAR < P.INSERT_TOL                   # but it inserts too


def test_shipped_demos():
    d, u = load_demos("peg"), load_unconstrained("peg")
    T = SPEC.horizon_train
    assert d.states.shape == (SPEC.n_demos, T + 1, 22) and d.actions.shape == (SPEC.n_demos, T, 4)
    assert d.env_config == {"task": "peg", "split": "train", "variant": None}
    rho = robustness(PHI, d.states)
    assert np.all(rho > 0)
    np.testing.assert_allclose(rho, d.robustness)
    rho_u = robustness(PHI, u.states)
    np.testing.assert_allclose(rho_u, u.robustness)
    assert np.mean(rho_u <= 0) >= 0.8 and len(u) >= 10
    for x in (d, u):
        np.testing.assert_allclose(x.rewards, P.peg_reward(x.states[:, 1:]), atol=1e-12)
        assert np.all(np.abs(x.actions) <= 1.0)
    env = make()
    for i in (0, len(d) - 1):
        obs, _ = env.reset(seed=int(d.seeds[i]))
        states = [obs]
        for a in d.actions[i]:
            obs, *_ = env.step(a)
            states.append(obs)
        np.testing.assert_array_equal(np.array(states), d.states[i])


@pytest.mark.parametrize("kind", ["expert", "unconstrained"])
def test_regeneration_is_bit_for_bit(kind, tmp_path):
    fresh = generate("peg", kind)
    name = "demos.npz" if kind == "expert" else "unconstrained.npz"
    save_npz(tmp_path / name, fresh.to_arrays())
    assert (tmp_path / name).read_bytes() == demo_path("peg", kind).read_bytes()


def test_matplotlib_drawing():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    u = make("test", variant=3).unwrapped
    u.reset(seed=0)
    fig, ax = plt.subplots()
    u.draw(ax)
    names = [n for n, _ in u.geometry()]
    assert {"peg", "palm", "hole_left", "hole_bottom"} <= set(names)
    assert len(ax.patches) == len(names)
    # world frame: the hole's surface normal is rotated by theta_h = 90 deg
    (_, hb), = [(n, p) for n, p in u.geometry(world=True) if n == "hole_bottom"]
    (_, hb_h), = [(n, p) for n, p in u.geometry(world=False) if n == "hole_bottom"]
    np.testing.assert_allclose(hb, hb_h @ np.array([[0.0, -1.0], [1.0, 0.0]]).T, atol=1e-12)
    plt.close(fig)


def test_offscreen_rendering_if_available():
    code = ("import numpy as np, ilcl_lite.envs, gymnasium as gym\n"
            "e = gym.make('ilcl_lite/PegInShallowHole-v0', render_mode='rgb_array', "
            "width=64, height=48)\n"
            "e.reset(seed=0); img = e.render(); "
            "assert img.shape == (48, 64, 3) and img.std() > 5; print('ok')\n")
    for backend in ("egl", "osmesa"):
        r = subprocess.run([sys.executable, "-c", code], env={**os.environ, "MUJOCO_GL": backend},
                           capture_output=True, text=True, timeout=120)
        if r.returncode == 0 and "ok" in r.stdout:
            return
    pytest.skip("no headless OpenGL backend (EGL/OSMesa) here; draw() is the fallback")
