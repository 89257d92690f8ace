"""Navigation with coloured regions (paper section V-A 1), constraints GT1 and GT2 of Table I.

Choices the paper leaves open, pinned here (and tested in ``tests/test_envs.py``):

- Workspace: the square ``[0, L]^2`` with ``L = 1`` (train) and ``L = 1.5`` (test, "1.5 times
  larger"). The agent is clamped to the workspace (the walls are hard, not simulated contacts).
- Dynamics: a pymunk dynamic point body (no shape, no gravity, no damping) whose velocity is set
  to the command every step and integrated by one ``space.step(1.0)``: ``x' = x + a``, i.e. the
  action is the displacement per step, as the paper's ``a = Delta x^Agt``. ``|a_i| <= 0.15``.
- Regions are discs (centre ``c``, radius ``r``). ``p_dist`` is the signed distance from the
  agent to the disc's edge, ``|x - c| - r`` (negative inside), so a region's size matters; the
  nearest region of a colour is the one with the smallest ``p_dist``; ``p_ang`` is
  ``atan2(c_y - y, c_x - x)`` in ``[-pi, pi]`` (radians, world frame). With this reading GT1's
  ``pR_dist > 0.2`` keeps a 0.2 margin around red, ``pG_dist < 0.08`` means "within 0.08 of
  green (or inside)" and GT2's ``pR_dist < 0.06`` means "touch red".
- Train layouts (one region of each colour, radius 0.05, randomised every reset, then mapped by
  a random symmetry of the square):

  * GT1 -- start near one corner, goal near the opposite corner, the discs placed at random
    ("colored regions randomly placed in the workspace"): green uniform off the start-goal
    segment (so the straight-to-goal policy never reaches green and violates the until), blue
    uniform in the band along the straight start -> green leg where it cuts that leg's 0.25
    zone by at least 0.05, red uniform in the same band along one leg drawn per layout with
    equal odds, the start -> green leg or the straight green -> goal leg (so ``G pR_dist >
    0.2`` binds before green in about half the layouts and after green in the other half,
    and the expert detours around red on that leg); start, goal and green are kept off the
    zones, red and blue 0.15 apart, and a GT1-satisfying path exists in every layout (the
    test split's grid check, ``_GT1Feasibility``).
  * GT2 -- start and goal in opposite corners, the three regions uniform in the square, at least
    0.3 apart, 0.2 from start and goal, 0.15 off the start-goal segment, with a red -> green ->
    blue -> goal tour of at most 2.7 (feasible in T = 25 steps of 0.15).

- Test layouts (``split="test"``): ``L = 1.5``, ``T = 50``, 1-3 regions per colour (GT1: 1-3
  red, 1-2 green, 1-2 blue), radii uniform in ``[0.03, 0.12]``, centres uniform with pairwise
  gaps; GT1 layouts and starts/goals are drawn so that a GT1-satisfying path exists (a grid
  connectivity check, ``_GT1Feasibility``). ``variant=k`` (k in ``range(N_TEST_VARIANTS)``)
  fixes the layout to the k-th novel environment (starts and goals still vary per reset, as in
  the paper's evaluation); ``variant=None`` draws a new layout every reset.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import gymnasium as gym
import numpy as np
import pymunk
from gymnasium import spaces
from scipy.ndimage import label

from ..task_specs import get_task
from .splits import check_split

__all__ = [
    "NavigationEnv", "Regions", "navigation_features", "navigation_states", "navigation_reward",
    "polyline", "red_after_green",
    "RED", "GREEN", "BLUE", "N_TEST_VARIANTS", "V_MAX",
]

RED, GREEN, BLUE = 0, 1, 2
COLOR_NAMES = ("red", "green", "blue")
V_MAX = 0.15
"""Action bound: the largest displacement per step along each axis."""
TRAIN_SIZE, TEST_SIZE = 1.0, 1.5
TRAIN_RADIUS = 0.05
TEST_RADIUS_RANGE = (0.03, 0.12)
N_TEST_VARIANTS = 10
"""Number of fixed novel test environments (the paper evaluates on 10 for navigation)."""
_TEST_LAYOUT_SEED = 20250401

# GT thresholds the samplers keep clear of (Table I), with a planning margin.
_GT1_RED, _GT1_BLUE, _GT1_GREEN = 0.2, 0.25, 0.08
_MARGIN = 0.03
_GT1_BIND = 0.05
"""GT1 train: red and blue reach this far past the edge of their zone across their leg."""
_GT1_GAP = 0.15
"""GT1 train: the smallest edge gap between the red and blue discs."""
_LO, _HI = 0.08, 0.92
"""GT1 train: the square the disc centres are drawn in."""


@dataclass(frozen=True)
class Regions:
    """Coloured discs: ``centers`` (n, 2), ``radii`` (n,), ``colors`` (n,) in {RED, GREEN, BLUE}."""

    centers: np.ndarray
    radii: np.ndarray
    colors: np.ndarray

    def of(self, color: int) -> tuple[np.ndarray, np.ndarray]:
        m = self.colors == color
        return self.centers[m], self.radii[m]


def navigation_features(agent: np.ndarray, regions: Regions) -> np.ndarray:
    """``(pR_dist, pR_ang, pG_dist, pG_ang, pB_dist, pB_ang)`` of positions.

    agent: (..., 2) float. Returns (..., 6): for each colour the signed edge distance
    ``|c - x| - r`` of the nearest disc of that colour and the angle ``atan2`` of its centre
    relative to the agent.
    """
    agent = np.asarray(agent, dtype=float)
    out = np.empty(agent.shape[:-1] + (6,))
    for color in (RED, GREEN, BLUE):
        c, r = regions.of(color)
        diff = c - agent[..., None, :]                          # (..., n, 2)
        d = np.linalg.norm(diff, axis=-1) - r                   # (..., n)
        j = np.argmin(d, axis=-1)
        dj = np.take_along_axis(d, j[..., None], axis=-1)[..., 0]
        dx = np.take_along_axis(diff[..., 0], j[..., None], axis=-1)[..., 0]
        dy = np.take_along_axis(diff[..., 1], j[..., None], axis=-1)[..., 0]
        out[..., 2 * color] = dj
        out[..., 2 * color + 1] = np.arctan2(dy, dx)
    return out


def navigation_states(agent: np.ndarray, goal: np.ndarray, regions: Regions) -> np.ndarray:
    """The 10-D state sequence of positions ``agent`` (T, 2) with a fixed ``goal`` (2,):
    ``(x_agt, y_agt, x_goal, y_goal, pR_dist, pR_ang, pG_dist, pG_ang, pB_dist, pB_ang)``,
    (T, 10) -- what the env observes along a path (for hand-drawn trajectories)."""
    agent = np.asarray(agent, dtype=float)
    if agent.ndim != 2 or agent.shape[1] != 2:
        raise ValueError(f"agent positions must have shape (T, 2), got {agent.shape}")
    goal = np.broadcast_to(np.asarray(goal, dtype=float), agent.shape)
    return np.concatenate([agent, goal, navigation_features(agent, regions)], axis=1)


def polyline(*points, steps: int = 25) -> np.ndarray:
    """Positions (steps, 2) evenly spaced along the polyline through ``points`` (each (2,))."""
    points = np.asarray(points, dtype=float)
    if points.ndim != 2 or points.shape[1] != 2 or len(points) < 2 or steps < 2:
        raise ValueError("polyline needs two or more 2-D points and steps >= 2")
    lengths = np.r_[0, np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))]
    s = np.linspace(0, lengths[-1], steps)
    return np.stack([np.interp(s, lengths, points[:, i]) for i in range(2)], axis=1)


def navigation_reward(states: np.ndarray) -> np.ndarray:
    """Reward ``1 - tanh(5 |x_agt - x_goal|)`` of states (..., 10) -> (...)."""
    states = np.asarray(states, dtype=float)
    d = np.hypot(states[..., 0] - states[..., 2], states[..., 1] - states[..., 3])
    return 1.0 - np.tanh(5.0 * d)


def red_after_green(states: np.ndarray, gt) -> np.ndarray:
    """Which episodes of ``states`` (N, T+1, 10) come within ``gt``'s red margin (``pR_dist``
    not above the ``theta`` of its ``pR_dist > theta``) at or after their first step within its
    green distance (``pG_dist < theta``), (N,) bool: GT1's always-clause forbids red after green
    too, which a formula that ends at green (``... U pG_dist < theta``) does not."""
    from ..logic import threshold

    states = np.asarray(states, dtype=float)
    if states.ndim != 3 or states.shape[-1] != 10:
        raise ValueError(f"states must be navigation episodes (N, T+1, 10), got {states.shape}")
    names = get_task("navigation-gt1").feature_names
    red, green = names.index("pR_dist"), names.index("pG_dist")
    reached = np.cumsum(states[:, :, green] < threshold(gt, "pG_dist", "<", names), axis=1) > 0
    near = states[:, :, red] <= threshold(gt, "pR_dist", ">", names)
    return (near & reached).any(axis=1)


# ------------------------------------------------------------------------------------------
# layout samplers (all take a numpy Generator; rejection sampling, deterministic given rng)

def _d4(rng: np.random.Generator, size: float):
    """A random symmetry of the square [0, size]^2 as a function on (..., 2) points."""
    k = int(rng.integers(4))
    flip = bool(rng.integers(2))
    rot = np.linalg.matrix_power(np.array([[0, -1], [1, 0]]), k)
    if flip:
        rot = rot @ np.array([[-1, 0], [0, 1]])
    h = size / 2

    def apply(p):
        return (np.asarray(p, dtype=float) - h) @ rot.T + h
    return apply


def _norm(v):
    return np.sqrt(np.sum(v * v, axis=-1))


def _seg_dist(p, a, b):
    """Distance of points p (..., 2) to segments a -> b (..., 2), broadcast."""
    d = b - a
    u = np.clip(np.sum((p - a) * d, axis=-1) / np.maximum(np.sum(d * d, axis=-1), 1e-300), 0.0, 1.0)
    return _norm(p - (a + u[..., None] * d))


_BATCH = 64


def _first_valid(rng, draw, valid, accept=None, batch=_BATCH):
    """Draw batches of ``batch`` candidates until one is valid (and, if given, ``accept``-ed: a
    check of one candidate, run on the valid ones in order); return the first such candidate."""
    while True:
        cand = draw(batch)
        for i in np.flatnonzero(valid(*cand)):
            one = tuple(c[i] for c in cand)
            if accept is None or accept(*one):
                return one


def _sample_gt1_train(rng):
    """A GT1 train layout (module docstring): start (2,), goal (2,), Regions of 3 discs.

    Batches of 1024 candidates, the first valid one (in draw order) whose layout is GT1-feasible
    (``_gt1_train_feasible``).  Every batch draws all its random numbers (the stream), but the
    positions and checks are computed condition by condition on the candidates still standing,
    each value as the whole-batch expression gives it: the same layouts, bit for bit.
    """
    r = TRAIN_RADIUS
    red_zone, blue_zone = r + _GT1_RED, r + _GT1_BLUE
    leg = int(rng.integers(2))          # red across the start -> green (0) or green -> goal leg
    n = 1024

    def near(a, b, u, w):
        """Points in the band along segments a -> b at uniforms u, w (k, 1) (the band's
        position along and across)."""
        d = b - a
        perp = np.stack([-d[:, 1], d[:, 0]], axis=1) / np.maximum(_norm(d), 1e-12)[:, None]
        return a + u * d + w * perp

    while True:
        start = np.array([0.12, 0.12]) + rng.uniform(-0.06, 0.06, (n, 2))
        goal = np.array([0.86, 0.86]) + rng.uniform(-0.07, 0.07, (n, 2))
        green = rng.uniform(_LO, _HI, (n, 2))
        bu = rng.uniform(0, 1, (n, 1))
        bw = rng.uniform(-(blue_zone - _GT1_BIND), blue_zone - _GT1_BIND, (n, 1))
        ru = rng.uniform(0, 1, (n, 1))
        rw = rng.uniform(-(red_zone - _GT1_BIND), red_zone - _GT1_BIND, (n, 1))
        # the conditions of validity, one at a time on the survivors (indices in draw order)
        i = np.flatnonzero(_seg_dist(green, start, goal) > r + _GT1_GREEN + _MARGIN)
        s, gn = start[i], green[i]
        blue = near(s, gn, bu[i], bw[i])
        keep = (np.all((blue >= _LO) & (blue <= _HI), axis=1)
                & (_norm(s - blue) > blue_zone + _MARGIN)
                & (_norm(gn - blue) > blue_zone + 2 * _MARGIN))
        i, blue = i[keep], blue[keep]
        s, gn, gl = start[i], green[i], goal[i]
        red = near(s, gn, ru[i], rw[i]) if leg == 0 else near(gn, gl, ru[i], rw[i])
        keep = (np.all((red >= _LO) & (red <= _HI), axis=1)
                & (_norm(red - blue) > 2 * r + _GT1_GAP)
                & (_norm(s - red) > red_zone + _MARGIN)
                & (_norm(gl - red) > red_zone + _MARGIN)
                & (_norm(gn - red) > red_zone + _MARGIN))
        for j in np.flatnonzero(keep):
            one = (s[j], gl[j], red[j], gn[j], blue[j])
            if _gt1_train_feasible(*one):
                break
        else:
            continue
        break
    start, goal, red, green, blue = one
    f = _d4(rng, TRAIN_SIZE)
    regions = Regions(f(np.stack([red, green, blue])), np.full(3, r), np.array([RED, GREEN, BLUE]))
    return f(start), f(goal), regions


_CROSS = np.array([[0, 1, 0], [1, 1, 1], [0, 1, 0]], dtype=bool)
"""4-connectivity, ``scipy.ndimage.label``'s default structure in 2-D."""


def _gt1_train_feasible(start, goal, red, green, blue, res: float = 0.02,
                        m: float = 0.04) -> bool:
    """``_GT1Feasibility(Regions(red, green, blue; radius TRAIN_RADIUS), TRAIN_SIZE)
    .feasible(start, goal)`` for one train layout (points (2,)), the same grid and values
    with early exits: a start outside ``F1``, a goal outside ``F2`` or no ``G`` cell in the
    start's component is infeasible before the next labelling."""
    n = int(round(TRAIN_SIZE / res))
    c = (np.arange(n) + 0.5) * res

    def dist(center):                   # edge distance of the disc (n, n), as _GT1Feasibility
        return np.sqrt((c[:, None] - center[0]) ** 2 + (c[None, :] - center[1]) ** 2) \
            - TRAIN_RADIUS

    i = np.clip((start / res).astype(int), 0, n - 1)
    j = np.clip((goal / res).astype(int), 0, n - 1)
    f2 = dist(red) > _GT1_RED + m
    if not f2[j[0], j[1]]:
        return False
    f1 = f2 & (dist(blue) > _GT1_BLUE + m)
    if not f1[i[0], i[1]]:
        return False
    g = f1 & (dist(green) < _GT1_GREEN - m)
    if not g.any():
        return False
    l1, _ = label(f1, _CROSS)
    g &= l1 == l1[i[0], i[1]]
    if not g.any():
        return False
    l2, _ = label(f2, _CROSS)
    return bool((g & (l2 == l2[j[0], j[1]])).any())


def _sample_gt2_train(rng):
    r = TRAIN_RADIUS

    def draw(n):
        start = np.array([0.12, 0.12]) + rng.uniform(-0.06, 0.06, (n, 2))
        goal = np.array([0.86, 0.86]) + rng.uniform(-0.07, 0.07, (n, 2))
        pts = rng.uniform(0.1, 0.9, (n, 3, 2))
        return start, goal, pts

    def valid(start, goal, pts):
        pair = _norm(pts[:, [0, 0, 1]] - pts[:, [1, 2, 2]]).min(axis=1)
        ds = _norm(pts - start[:, None]).min(axis=1)
        dg = _norm(pts - goal[:, None]).min(axis=1)
        off = _seg_dist(pts, start[:, None], goal[:, None]).min(axis=1)
        tour = (_norm(pts[:, 0] - start) + _norm(pts[:, 1] - pts[:, 0])
                + _norm(pts[:, 2] - pts[:, 1]) + _norm(goal - pts[:, 2]))
        return (pair >= 0.3) & (ds >= 0.2) & (dg >= 0.2) & (off >= 0.15) & (tour <= 2.7)

    start, goal, pts = _first_valid(rng, draw, valid)
    f = _d4(rng, TRAIN_SIZE)
    regions = Regions(f(pts), np.full(3, r), np.array([RED, GREEN, BLUE]))
    return f(start), f(goal), regions


class _GT1Feasibility:
    """Which (start, goal) pairs of a layout admit a GT1-satisfying path (grid of 0.02).

    ``F1`` = cells outside every red zone (``pR_dist > 0.2 + m``) and blue zone
    (``pB_dist > 0.25 + m``); ``F2`` = cells outside the red zones; ``G`` = cells of ``F1``
    within ``0.08 - m`` of a green disc, with ``m = 0.04``. A start in component ``a`` of ``F1``
    and a goal in component ``b`` of ``F2`` are feasible iff some cell of ``G`` lies in both.
    The grid margin exceeds the expert's (0.02) by more than half a cell diagonal, so
    grid-feasible implies that the expert's plan exists.
    """

    def __init__(self, regions: Regions, size: float, res: float = 0.02, m: float = 0.04):
        n = int(round(size / res))
        c = (np.arange(n) + 0.5) * res
        cx, cy = regions.centers[:, 0], regions.centers[:, 1]
        d = np.sqrt((c[None, :, None] - cx[:, None, None]) ** 2
                    + (c[None, None, :] - cy[:, None, None]) ** 2) - regions.radii[:, None, None]

        def nearest(color):                     # edge distance of the nearest disc, (n, n)
            return d[regions.colors == color].min(axis=0)

        red = nearest(RED)
        f2 = red > _GT1_RED + m
        f1 = f2 & (nearest(BLUE) > _GT1_BLUE + m)
        g = f1 & (nearest(GREEN) < _GT1_GREEN - m)
        self.l1, _ = label(f1)
        self.l2, _ = label(f2)
        self.pairs = set(zip(self.l1[g].tolist(), self.l2[g].tolist()))
        starts = {a for a, _ in self.pairs}
        self.start_ok = np.isin(self.l1, list(starts)) if starts else np.zeros_like(f1)
        self.n, self.res = n, res

    @property
    def start_fraction(self) -> float:
        return float(self.start_ok.mean())

    def feasible(self, start: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """(B,) bool for starts, goals (B, 2)."""
        i = np.clip((start / self.res).astype(int), 0, self.n - 1)
        j = np.clip((goal / self.res).astype(int), 0, self.n - 1)
        a = self.l1[i[:, 0], i[:, 1]]
        b = self.l2[j[:, 0], j[:, 1]]
        return np.array([(int(x), int(y)) in self.pairs for x, y in zip(a, b)], dtype=bool)


@lru_cache(maxsize=4 * N_TEST_VARIANTS)
def _fixed_test_layout(constraint: str, variant: int):
    """The layout (and GT1 feasibility map) of the fixed test environment ``variant``, built once
    per process (about 0.3 s; transfer builds dozens of envs of one variant).  Read-only."""
    rng = np.random.default_rng([_TEST_LAYOUT_SEED, int(constraint[-1]), variant])
    return _sample_test_layout(rng, constraint)


def _sample_test_layout(rng, constraint: str):
    """Discs placed one at a time, uniform among the positions that keep the pairwise gaps.

    Returns the regions and (GT1) their feasibility map; GT1 layouts are redrawn until at
    least 40% of the workspace are feasible starts.
    """
    L = TEST_SIZE
    if constraint == "gt1":
        counts = (int(rng.integers(1, 4)), int(rng.integers(1, 3)), int(rng.integers(1, 3)))
    else:
        counts = tuple(int(rng.integers(1, 4)) for _ in range(3))
    colors = np.repeat(np.array([RED, GREEN, BLUE]), counts)
    gap = 0.3 if constraint == "gt2" else 0.15
    while True:
        radii = rng.uniform(*TEST_RADIUS_RANGE, len(colors))
        centers = np.zeros((0, 2))
        for i in range(len(colors)):
            for _ in range(20):
                cand = rng.uniform(0.1, L - 0.1, (_BATCH, 2))
                g = _norm(cand[:, None] - centers[None]) - radii[None, :i] - radii[i]
                ok = np.flatnonzero(np.all(g >= gap, axis=1))
                if len(ok):
                    centers = np.concatenate([centers, cand[ok[0]][None]])
                    break
            else:
                break
        if len(centers) < len(colors):
            continue
        reg = Regions(centers, radii, colors)
        if constraint == "gt1":
            feas = _GT1Feasibility(reg, L)
            if feas.start_fraction < 0.4:
                continue
            return reg, feas
        return reg, None


def _sample_test_start_goal(rng, regions: Regions, constraint: str, feas=None):
    L = TEST_SIZE

    def draw(n):
        sg = rng.uniform(0.05, L - 0.05, (n, 2, 2))
        return sg[:, 0], sg[:, 1]

    def valid(start, goal):
        fs, fg = navigation_features(start, regions), navigation_features(goal, regions)
        ok = _norm(start - goal) >= 0.8
        if constraint == "gt1":
            ok &= ((fs[:, 0] > _GT1_RED + _MARGIN) & (fs[:, 4] > _GT1_BLUE + _MARGIN)
                   & (fg[:, 0] > _GT1_RED + _MARGIN))
            return ok & feas.feasible(start, goal)
        return ok & (np.min(fs[:, 0::2], axis=1) > 0.1) & (np.min(fg[:, 0::2], axis=1) > 0.1)

    return _first_valid(rng, draw, valid)


class NavigationEnv(gym.Env):
    """
    ## Description

    A point agent moves with velocity commands in a square workspace holding red, green and
    blue discs, and must reach a goal (paper section V-A 1). The ground-truth temporal
    constraint is Table I's ``GT1`` (always keep 0.2 away from red, keep 0.25 away from blue
    until within 0.08 of green) or ``GT2`` (touch red, then green, then blue). The reward only
    asks for the goal; the constraint is evaluated on the state sequence by the logic module.

    ## Action Space

    ``ndarray`` of shape ``(2,)``: the displacement of the agent in one step (a velocity
    command, ``a = Delta x^Agt``). Actions are clipped to the bounds (as in ``Pendulum``).

    | Num | Action       | Min   | Max  |
    |-----|--------------|-------|------|
    | 0   | Delta x_agt  | -0.15 | 0.15 |
    | 1   | Delta y_agt  | -0.15 | 0.15 |

    ## Observation Space

    ``ndarray`` of shape ``(10,)`` (float64), the state the formulas see; ``L`` is the
    workspace side (1 train, 1.5 test), ``r_max`` the largest region radius.

    | Num | Name       | Observation                                        | Min     | Max      |
    |-----|------------|----------------------------------------------------|---------|----------|
    | 0   | ``x_agt``  | agent x                                            | 0       | L        |
    | 1   | ``y_agt``  | agent y                                            | 0       | L        |
    | 2   | ``x_goal`` | goal x                                             | 0       | L        |
    | 3   | ``y_goal`` | goal y                                             | 0       | L        |
    | 4   | ``pR_dist``| signed distance to the nearest red disc's edge     | -r_max  | L*sqrt2  |
    | 5   | ``pR_ang`` | angle of that red disc's centre from the agent     | -pi     | pi       |
    | 6   | ``pG_dist``| same for green                                     | -r_max  | L*sqrt2  |
    | 7   | ``pG_ang`` |                                                    | -pi     | pi       |
    | 8   | ``pB_dist``| same for blue                                      | -r_max  | L*sqrt2  |
    | 9   | ``pB_ang`` |                                                    | -pi     | pi       |

    ## Rewards

    ``r_t = 1 - tanh(5 |x_agt - x_goal|)`` evaluated on the state after the step.

    ## Starting State

    Train: the region layout, start and goal are redrawn every reset (see the module docstring
    for the samplers); test: a fixed novel layout per ``variant`` (or a new one per reset when
    ``variant=None``), random start and goal.

    ## Episode End

    No termination; the episode is truncated after ``horizon`` steps (25 train, 50 test), so a
    trajectory has ``horizon + 1`` states.

    ## Arguments

    - ``task``: ``"navigation-gt1"`` or ``"navigation-gt2"`` (set by the registered ids).
    - ``split``: ``"train"`` (the demonstrations' setting) or ``"test"`` (novel environments).
    - ``variant``: test split only, ``None`` or an int in ``range(N_TEST_VARIANTS)``.

    ``info`` holds ``features`` (name -> value, equal to the observation), ``agent`` and
    ``goal`` positions and the step index ``t``; the layout is ``env.unwrapped.regions``.
    """

    metadata = {"render_modes": []}

    def __init__(self, task: str = "navigation-gt1", split: str = "train",
                 variant: int | None = None):
        if task not in ("navigation-gt1", "navigation-gt2"):
            raise ValueError("NavigationEnv task must be 'navigation-gt1' or 'navigation-gt2', "
                             f"got {task!r}")
        check_split(split, variant, N_TEST_VARIANTS)
        self.spec_ = get_task(task)
        self.task = task
        self.constraint = task.rsplit("-", 1)[1]
        self.split = split
        self.variant = None if variant is None else int(variant)
        self.feature_names = self.spec_.feature_names
        self.gt_constraint = self.spec_.gt_constraint
        self.horizon = self.spec_.horizon_train if split == "train" else self.spec_.horizon_test
        self.size = TRAIN_SIZE if split == "train" else TEST_SIZE
        r_max = TRAIN_RADIUS if split == "train" else TEST_RADIUS_RANGE[1]

        self.action_space = spaces.Box(-V_MAX, V_MAX, shape=(2,), dtype=np.float64)
        L, D = self.size, self.size * math.sqrt(2.0)
        low = np.array([0, 0, 0, 0, -r_max, -math.pi, -r_max, -math.pi, -r_max, -math.pi])
        high = np.array([L, L, L, L, D, math.pi, D, math.pi, D, math.pi])
        self.observation_space = spaces.Box(low, high, dtype=np.float64)

        self._space = pymunk.Space()
        self._body = pymunk.Body(1.0, 1.0)
        self._space.add(self._body)
        self._fixed_regions: Regions | None = None
        self._fixed_feas = None
        if self.variant is not None:
            self._fixed_regions, self._fixed_feas = _fixed_test_layout(self.constraint,
                                                                       self.variant)
        self.regions: Regions | None = None
        self.start = self.goal = None
        self._t = 0

    # -- helpers -------------------------------------------------------------------------------
    def config(self) -> dict:
        """The constructor arguments (stored next to the demonstrations)."""
        return {"task": self.task, "split": self.split, "variant": self.variant}

    def _set_regions(self, regions: Regions) -> None:
        self.regions = regions
        self._reg = [(float(c[0]), float(c[1]), float(r), int(k))
                     for c, r, k in zip(regions.centers, regions.radii, regions.colors)]

    def _obs(self, x: float, y: float) -> np.ndarray:
        best = [math.inf, math.inf, math.inf]
        ang = [0.0, 0.0, 0.0]
        for cx, cy, r, k in self._reg:
            dx, dy = cx - x, cy - y
            d = math.sqrt(dx * dx + dy * dy) - r
            if d < best[k]:
                best[k] = d
                ang[k] = math.atan2(dy, dx)
        gx, gy = self._goal
        return np.array([x, y, gx, gy, best[0], ang[0], best[1], ang[1], best[2], ang[2]])

    def _info(self, obs: np.ndarray) -> dict:
        return {"features": dict(zip(self.feature_names, obs.tolist())),
                "agent": obs[:2].copy(), "goal": obs[2:4].copy(), "t": self._t}

    # -- gymnasium API ---------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        rng = self.np_random
        if self.split == "train":
            sampler = _sample_gt1_train if self.constraint == "gt1" else _sample_gt2_train
            start, goal, regions = sampler(rng)
        else:
            if self._fixed_regions is not None:
                regions, feas = self._fixed_regions, self._fixed_feas
            else:
                regions, feas = _sample_test_layout(rng, self.constraint)
            start, goal = _sample_test_start_goal(rng, regions, self.constraint, feas)
        self._set_regions(regions)
        self.start, self.goal = np.asarray(start, float), np.asarray(goal, float)
        self._goal = (float(self.goal[0]), float(self.goal[1]))
        self._body.position = (float(self.start[0]), float(self.start[1]))
        self._body.velocity = (0.0, 0.0)
        self._t = 0
        obs = self._obs(float(self.start[0]), float(self.start[1]))
        return obs, self._info(obs)

    def step(self, action):
        if self.regions is None:
            raise RuntimeError("call reset() before step()")
        a = np.asarray(action, dtype=float).reshape(-1)
        if a.shape != (2,):
            raise ValueError(f"action must have shape (2,), got {np.shape(action)}")
        ax = min(max(float(a[0]), -V_MAX), V_MAX)
        ay = min(max(float(a[1]), -V_MAX), V_MAX)
        body = self._body
        body.velocity = (ax, ay)
        self._space.step(1.0)                      # x <- x + a (one step of unit duration)
        x, y = body.position
        L = self.size
        if not (0.0 <= x <= L and 0.0 <= y <= L):  # hard walls
            x, y = min(max(x, 0.0), L), min(max(y, 0.0), L)
            body.position = (x, y)
        self._t += 1
        obs = self._obs(x, y)
        gx, gy = self._goal
        reward = 1.0 - math.tanh(5.0 * math.hypot(x - gx, y - gy))
        return obs, reward, False, self._t >= self.horizon, self._info(obs)
