"""The train layouts can show their GT constraint: on Navigation-GT1 red binds on either leg
and blue on the way to green, every layout admits a GT1 path; on Navigation-GT2 every ordering
conjunct is one a shortcut policy breaks."""

import itertools

import gymnasium as gym
import numpy as np
import pytest

import ilcl_lite.envs as envs
from ilcl_lite.envs import navigation as nav
from ilcl_lite.envs.navigation import BLUE, GREEN, RED, _GT1Feasibility, _seg_dist
from ilcl_lite.envs.planning import resample_path
from ilcl_lite.logic import parse, robustness
from ilcl_lite.task_specs import get_task

N_LAYOUTS = 500


def _disc(reg, color):
    c, r = reg.of(color)
    return c[0], r[0]


@pytest.fixture(scope="module")
def gt1_layouts():
    rng = np.random.default_rng(0)
    return [nav._sample_gt1_train(rng) for _ in range(N_LAYOUTS)]


def test_gt1_red_binds_on_either_leg_and_blue_blocks_the_way_to_green(gt1_layouts):
    leg1, leg2, blue, feasible, greedy_misses_green = [], [], [], [], []
    for start, goal, reg in gt1_layouts:
        assert np.array_equal(np.sort(reg.colors), [RED, GREEN, BLUE])
        (rc, rr), (gc, gr), (bc, br) = (_disc(reg, k) for k in (RED, GREEN, BLUE))
        leg1.append(_seg_dist(rc, start, gc) - rr < 0.2)       # straight start -> green
        leg2.append(_seg_dist(rc, gc, goal) - rr < 0.2)        # straight green -> goal
        blue.append(_seg_dist(bc, start, gc) - br < 0.25)
        greedy_misses_green.append(_seg_dist(gc, start, goal) - gr > 0.08)
        feasible.append(_GT1Feasibility(reg, nav.TRAIN_SIZE).feasible(start[None], goal[None])[0])
    assert np.mean(leg1) >= 1 / 3 and np.mean(leg2) >= 1 / 3
    assert all(blue) and all(feasible) and all(greedy_misses_green)


def test_gt1_expert_satisfies_gt_and_detours_on_the_leg_red_binds():
    phi = get_task("navigation-gt1").gt_formula()
    env = gym.make(get_task("navigation-gt1").env_id, split="train")
    expert, greedy = envs.make_expert("navigation-gt1"), envs.make_unconstrained("navigation-gt1")
    n_leg2 = 0
    for seed in range(40):
        assert robustness(phi, envs.rollout(env, expert, seed).states) > 0
        assert robustness(phi, envs.rollout(env, greedy, seed).states) <= 0
        u = env.unwrapped
        (rc, rr), (gc, _) = _disc(u.regions, RED), _disc(u.regions, GREEN)
        to_green, to_goal = expert.legs
        assert len(to_green) > 2                                 # around blue (and red)
        if _seg_dist(rc, gc, u.goal) - rr < 0.2:
            n_leg2 += 1
            assert len(to_goal) > 2                              # around red after green
    assert n_leg2 >= 10


GT2_CONJUNCTS = {"touch red": "F pR_dist < 0.06",
                 "green after red": "F (pR_dist < 0.06 & F pG_dist < 0.05)",
                 "blue after green": "F (pG_dist < 0.05 & F pB_dist < 0.04)"}
GT2_THRESHOLDS = {RED: 0.06, GREEN: 0.05, BLUE: 0.04}


def _tour(start, goal, reg, order, margin=0.02):
    """Straight legs (each (2, 2)) through the discs ``order`` (indices), each leg ending
    ``margin`` inside the next disc's GT threshold, then to the goal; and their total length."""
    pos, legs = start, []
    for k in order:
        c, reach = reg.centers[k], reg.radii[k] + GT2_THRESHOLDS[reg.colors[k]] - margin
        end = c + (pos - c) * (reach / np.linalg.norm(pos - c))
        legs.append(np.stack([pos, end]))
        pos = end
    legs.append(np.stack([pos, goal]))
    return legs, sum(np.linalg.norm(leg[1] - leg[0]) for leg in legs)


def _walk(start, goal, reg, legs):
    """States (T+1, 10) of the agent walking ``legs`` at top speed, then holding still."""
    T = get_task("navigation-gt2").horizon_train
    xy = np.concatenate([start[None], resample_path(legs, nav.V_MAX)])[: T + 1]
    xy = np.concatenate([xy, np.repeat(xy[-1:], T + 1 - len(xy), axis=0)])
    return nav.navigation_states(xy, goal, reg)


def _shortest_tour(start, goal, reg, orders):
    legs = min((_tour(start, goal, reg, o) for o in orders), key=lambda t: t[1])[0]
    return _walk(start, goal, reg, legs)


def test_gt2_every_ordering_conjunct_is_broken_by_a_shortcut():
    names = get_task("navigation-gt2").feature_names
    conj = {k: parse(v, names=names) for k, v in GT2_CONJUNCTS.items()}
    shortcuts = {
        "greedy": lambda s, g, r: _shortest_tour(s, g, r, [()]),
        "any order": lambda s, g, r: _shortest_tour(s, g, r, itertools.permutations(range(3))),
        "skip red": lambda s, g, r: _shortest_tour(s, g, r, [(1, 2), (2, 1)]),
        "in order": lambda s, g, r: _shortest_tour(s, g, r, [(0, 1, 2)]),     # GT2's own
    }
    rng = np.random.default_rng(0)
    states = {p: [] for p in shortcuts}
    for _ in range(N_LAYOUTS):
        start, goal, reg = nav._sample_gt2_train(rng)
        assert list(reg.colors) == [RED, GREEN, BLUE]
        for p, policy in shortcuts.items():
            states[p].append(policy(start, goal, reg))
    share = {p: {c: float(np.mean(robustness(phi, np.stack(states[p])) <= 0))
                 for c, phi in conj.items()} for p in shortcuts}
    assert all(v == 1.0 for v in share["greedy"].values())    # touches no region
    assert share["skip red"]["touch red"] >= 0.8
    assert share["any order"]["green after red"] >= 1 / 3
    assert share["any order"]["blue after green"] >= 1 / 3
    # the tour in GT2's order satisfies every conjunct: the shortcuts break them by their order
    assert all(v == 0.0 for v in share["in order"].values())
