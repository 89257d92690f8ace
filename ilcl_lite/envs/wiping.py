"""Wiping (paper section V-A 2): a roller pushed by force commands wipes a surface from A to B.

Choices the paper leaves open, pinned here (and tested in ``tests/test_envs.py``):

- Units: length in m, time in s, mass in kg with ``m = 1``, gravity ``g = 1`` (so the roller
  resting on flat ground presses with ``f_c = 1 N``, *below* the GT's 1.6: the agent must push
  down to wipe). Roller: a solid disc of radius 0.05, friction 1, elasticity 0. Actions are
  forces in ``[-2, 2]^2`` N (enough to hover against gravity and to press with up to 3 N).
- Scene: the room ``[0, 2] x [ground, 1]`` with frictionless walls and ceiling. Train split: a
  flat ground ``y = 0``; test split: a sinusoidal ground ``y = 0.02 sin(2 pi f x)`` built from
  400 short pymunk segments (joined with ``set_neighbors``), frequency ``f`` per novel
  environment from ``TEST_FREQUENCIES`` (``variant=k``) or, with ``variant=None``, drawn per
  reset from ``RANDOM_TEST_FREQUENCIES`` (1.0, 1.1, ..., 2.5; one cached pymunk space each).
- Time: one env step is ``DT = 0.1`` s, simulated by 4 pymunk steps of 0.025 s; the force
  command is held during the env step (applied as extra uniform acceleration ``f / m``,
  exactly a force at the centre of mass). The roller body is created anew at every reset, so no
  chipmunk solver state leaks between episodes. Collision slop 1 mm (the allowed overlap;
  keeps the contact alive over the polyline's vertices), 20 solver iterations. Linear speed is
  limited to 2 m/s per axis and angular speed to 60 rad/s (a speed governor applied at the end
  of every env step, so the observation bounds are true bounds).
- Contact force ``f_c``: the magnitude of the mean contact force between roller and ground
  over the env step, ``|sum of arbiter.total_impulse over the pymunk steps| / DT``, collected in
  a ``post_solve`` collision handler (``space.on_collision``) for the roller-ground pair only
  (walls do not count). In free flight it is exactly 0.
- ``d_g``: distance from the roller's surface to the ground: centre-to-ground distance
  (``space.point_query_nearest`` on the ground polyline; ``y`` on flat ground) minus the radius;
  ~0 in contact (down to -1 mm, the slop), positive in the air.
- A and B are points on the ground surface; ``Ax, Ay`` (``Bx, By``) are the roller centre
  relative to A (B). Resting on flat ground at A gives ``Ax = 0, Ay = 0.05``.
- Starting state: A uniform in ``x in [0.3, 1.7]``, B at distance ``U(0.5, 0.9)`` on a random
  side (inside ``[0.2, 1.8]``), the roller at rest in the air ``U(0.2, 0.5)`` m above the ground
  at ``x_A + U(-0.4, 0.4)`` with ``|x - x_A| >= 0.15``.
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pymunk
from gymnasium import spaces

from ..task_specs import get_task
from .splits import check_split

__all__ = ["WipingEnv", "wiping_reward", "TEST_FREQUENCIES", "N_TEST_VARIANTS",
           "ROLLER_RADIUS", "F_MAX", "DT", "GRAVITY", "MASS"]

X_MAX, Y_MAX = 2.0, 1.0
ROLLER_RADIUS = 0.05
MASS = 1.0
GRAVITY = 1.0
F_MAX = 2.0
DT = 0.1
N_SUBSTEPS = 4
V_MAX, W_MAX = 2.0, 60.0
FC_MAX = 100.0
"""Bound of ``f_c``: the ground can at most stop the roller (|dv| < 6 m/s at these speed limits)
and hold the applied forces (< 4 N), i.e. f_c < (6 + 0.4) / DT = 64 N."""
AMPLITUDE = 0.02
N_SEGMENTS = 400
COLLISION_SLOP = 1e-3
"""Allowed overlap [m]: keeps the contact alive over the polyline's vertices (with the default
the roller hops off a vertex for one pymunk step and f_c ripples by a quarter)."""
TEST_FREQUENCIES = (1.0, 1.5, 2.0, 2.5)
"""Ground frequencies (cycles per m) of the novel test environments (the paper uses 4)."""
N_TEST_VARIANTS = len(TEST_FREQUENCIES)
RANDOM_TEST_FREQUENCIES = tuple(np.round(np.linspace(1.0, 2.5, 16), 2).tolist())
"""Frequencies a test split with ``variant=None`` draws from, one per reset (each ground is
built once, on first use, and cached as its own pymunk space)."""
_ROLLER, _GROUND, _WALL = 1, 2, 3
_GROUND_QUERY = pymunk.ShapeFilter(mask=0b10)   # ground shapes are in category 0b10


def wiping_reward(states: np.ndarray) -> np.ndarray:
    """``R_goal + R_contact + R_penalty`` of states (..., 9) -> (...), as section V-A 2 writes it.

    ``R_goal = 1(|Bx| < 0.1) - |Bx| 1(|Bx| > 0.1)``, ``R_contact = 2 * 1(f_c > 0.05)``,
    ``R_penalty = -0.2 f_c^2``.
    """
    states = np.asarray(states, dtype=float)
    bx = np.abs(states[..., 2])
    fc = states[..., 8]
    r_goal = (bx < 0.1).astype(float) - bx * (bx > 0.1)
    return r_goal + 2.0 * (fc > 0.05) - 0.2 * fc * fc


def _reward(bx: float, fc: float) -> float:
    bx = abs(bx)
    r_goal = 1.0 if bx < 0.1 else (-bx if bx > 0.1 else 0.0)
    return r_goal + (2.0 if fc > 0.05 else 0.0) - 0.2 * fc * fc


class WipingEnv(gym.Env):
    """
    ## Description

    A roller (a disc) is pushed by 2-D force commands under gravity. It must wipe the ground
    from the start point A to the goal point B: no contact before reaching A, then a contact
    force above 1.6 from A onwards (the GT of Table I,
    ``f_c < 0.05 U (G f_c > 1.6 R (Ax > -0.1 & Ax < 0.1))``). The reward pays for being at B and
    for contact, and penalises large forces. Units and the contact-force definition are in the
    module docstring.

    ## Action Space

    ``ndarray`` of shape ``(2,)``: the force on the roller's centre, held for one step of
    ``DT = 0.1`` s. Actions are clipped to the bounds (as in ``Pendulum``).

    | Num | Action   | Min  | Max |
    |-----|----------|------|-----|
    | 0   | f_x [N]  | -2.0 | 2.0 |
    | 1   | f_y [N]  | -2.0 | 2.0 |

    ## Observation Space

    ``ndarray`` of shape ``(9,)`` (float64), the state the formulas see.

    | Num | Name    | Observation                                  | Min   | Max  |
    |-----|---------|----------------------------------------------|-------|------|
    | 0   | ``Ax``  | roller x relative to A                       | -2    | 2    |
    | 1   | ``Ay``  | roller y relative to A                       | -0.5  | 1.5  |
    | 2   | ``Bx``  | roller x relative to B                       | -2    | 2    |
    | 3   | ``By``  | roller y relative to B                       | -0.5  | 1.5  |
    | 4   | ``vx``  | linear velocity x [m/s]                      | -2    | 2    |
    | 5   | ``vy``  | linear velocity y [m/s]                      | -2    | 2    |
    | 6   | ``w``   | angular velocity [rad/s]                     | -60   | 60   |
    | 7   | ``d_g`` | distance of the roller's surface to ground   | -0.05 | 1    |
    | 8   | ``f_c`` | contact force with the ground [N]            | 0     | 100  |

    ## Rewards

    ``R = R_goal + R_contact + R_penalty`` on the state after the step, with
    ``R_goal = 1(|Bx| < 0.1) - |Bx| 1(|Bx| > 0.1)``, ``R_contact = 2 * 1(f_c > 0.05)`` and
    ``R_penalty = -0.2 f_c^2`` (``wiping_reward``).

    ## Starting State

    A, B and the roller's start in the air are drawn every reset (module docstring); the roller
    starts at rest, ``f_c = 0``.

    ## Episode End

    No termination; truncated after ``horizon = 50`` steps (``horizon + 1`` states).

    ## Arguments

    - ``split``: ``"train"`` (flat ground) or ``"test"`` (sinusoidal ground).
    - ``variant``: test split only, ``None`` (a new frequency from ``RANDOM_TEST_FREQUENCIES``
      every reset) or an int in
      ``range(N_TEST_VARIANTS)`` selecting ``TEST_FREQUENCIES[variant]``.

    ``info`` holds ``features`` (name -> value, equal to the observation) and the raw physics:
    ``position``, ``velocity``, ``angular_velocity``, ``contact_impulse`` (summed over the step),
    ``A``, ``B`` and the step index ``t``.
    """

    metadata = {"render_modes": []}

    def __init__(self, split: str = "train", variant: int | None = None):
        check_split(split, variant, N_TEST_VARIANTS)
        self.spec_ = get_task("wiping")
        self.task = "wiping"
        self.split = split
        self.variant = None if variant is None else int(variant)
        self.feature_names = self.spec_.feature_names
        self.gt_constraint = self.spec_.gt_constraint
        self.horizon = self.spec_.horizon_train if split == "train" else self.spec_.horizon_test

        self.action_space = spaces.Box(-F_MAX, F_MAX, shape=(2,), dtype=np.float64)
        low = np.array([-X_MAX, -0.5, -X_MAX, -0.5, -V_MAX, -V_MAX, -W_MAX, -ROLLER_RADIUS, 0.0])
        high = np.array([X_MAX, 1.5, X_MAX, 1.5, V_MAX, V_MAX, W_MAX, Y_MAX, FC_MAX])
        self.observation_space = spaces.Box(low, high, dtype=np.float64)

        self._scenes: dict[float, tuple] = {}       # frequency -> (space, polyline)
        self._space = self._body = self._roller = None
        self._impulse = [0.0, 0.0]
        self.frequency: float | None = None
        if split == "train":
            self._use_ground(0.0)
        else:
            self._use_ground(TEST_FREQUENCIES[self.variant or 0])
        self.A = self.B = None
        self._t = 0

    # -- scene ---------------------------------------------------------------------------------
    def config(self) -> dict:
        """The constructor arguments (stored next to the demonstrations)."""
        return {"task": self.task, "split": self.split, "variant": self.variant}

    def ground_height(self, x):
        """Height of the ground surface at ``x`` (array or float)."""
        if not self.frequency:
            return np.zeros_like(np.asarray(x, dtype=float)) if np.ndim(x) else 0.0
        return AMPLITUDE * np.sin(2 * np.pi * self.frequency * np.asarray(x, dtype=float))

    def ground_polyline(self) -> np.ndarray:
        """The ground as the (P, 2) polyline that pymunk simulates."""
        return self._poly.copy()

    def _build_scene(self, frequency: float):
        """A pymunk space with walls, ceiling and the ground polyline of ``frequency``: one
        segment when flat, ``N_SEGMENTS`` joined segments for a sinusoid."""
        space = pymunk.Space()
        space.gravity = (0.0, -GRAVITY)
        space.collision_slop = COLLISION_SLOP
        space.iterations = 20
        walls = [((0, -0.5), (0, Y_MAX)), ((X_MAX, -0.5), (X_MAX, Y_MAX)),
                 ((0, Y_MAX), (X_MAX, Y_MAX))]
        for a, b in walls:
            w = pymunk.Segment(space.static_body, a, b, 0.0)
            w.friction, w.elasticity, w.collision_type = 0.0, 0.0, _WALL
            w.filter = pymunk.ShapeFilter(categories=0b100)
            space.add(w)
        n = 1 if frequency == 0 else N_SEGMENTS
        xs = np.linspace(0.0, X_MAX, n + 1)
        ys = AMPLITUDE * np.sin(2 * np.pi * frequency * xs) if frequency else np.zeros_like(xs)
        poly = np.stack([xs, ys], axis=1)
        pts = [tuple(p) for p in poly.tolist()]
        for i in range(n):
            seg = pymunk.Segment(space.static_body, pts[i], pts[i + 1], 0.0)
            seg.friction, seg.elasticity, seg.collision_type = 1.0, 0.0, _GROUND
            seg.filter = pymunk.ShapeFilter(categories=0b10)
            # joined segments: no collisions with the inner "cracks" at the joints
            seg.set_neighbors(pts[max(i - 1, 0)], pts[min(i + 2, n)])
            space.add(seg)
        space.on_collision(_ROLLER, _GROUND, post_solve=self._post_solve)
        return space, poly

    def _use_ground(self, frequency: float) -> None:
        """Switch to the (cached) scene of a ground frequency."""
        frequency = float(frequency)
        if frequency not in self._scenes:
            self._scenes[frequency] = self._build_scene(frequency)
        if self._body is not None and self._space is not self._scenes[frequency][0]:
            self._space.remove(self._body, self._roller)
            self._body = self._roller = None
        self._space, self._poly = self._scenes[frequency]
        self.frequency = frequency

    def _ground_distance(self, x: float, y: float) -> float:
        """Signed gap between the roller and the ground (< 0: penetrating), wherever the
        roller is: a roller that tunnelled out of the workspace (a hard push can carry it
        through a wall or the ground) reads its true distance, negative below the surface."""
        if self.frequency == 0:
            return y - ROLLER_RADIUS
        q = self._space.point_query_nearest((x, y), math.inf, _GROUND_QUERY)
        below = y < self.ground_height(min(max(x, 0.0), X_MAX))
        return (-q.distance if below else q.distance) - ROLLER_RADIUS

    def _new_roller(self, position) -> None:
        """A fresh roller body at rest: chipmunk keeps per-body solver state (bias velocities,
        cached contact impulses) that would otherwise leak from one episode into the next."""
        if self._body is not None:
            self._space.remove(self._body, self._roller)
        body = pymunk.Body(MASS, pymunk.moment_for_circle(MASS, 0.0, ROLLER_RADIUS))
        body.position = position
        shape = pymunk.Circle(body, ROLLER_RADIUS)
        shape.friction, shape.elasticity, shape.collision_type = 1.0, 0.0, _ROLLER
        shape.filter = pymunk.ShapeFilter(categories=0b1)
        self._space.add(body, shape)
        self._body, self._roller = body, shape

    def _post_solve(self, arbiter, space, data) -> None:
        j = arbiter.total_impulse
        self._impulse[0] += j.x
        self._impulse[1] += j.y

    def _obs(self) -> np.ndarray:
        b = self._body
        x, y = b.position
        vx, vy = b.velocity
        fc = math.hypot(*self._impulse) / DT
        ax, ay = self.A
        bx, by = self.B
        return np.array([x - ax, y - ay, x - bx, y - by, vx, vy, b.angular_velocity,
                         self._ground_distance(x, y), fc])

    def _info(self, obs: np.ndarray) -> dict:
        b = self._body
        return {"features": dict(zip(self.feature_names, obs.tolist())),
                "position": tuple(b.position), "velocity": tuple(b.velocity),
                "angular_velocity": b.angular_velocity,
                "contact_impulse": tuple(self._impulse), "A": self.A, "B": self.B, "t": self._t}

    # -- gymnasium API ---------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        rng = self.np_random
        if self.split == "test" and self.variant is None:
            self._use_ground(float(rng.choice(RANDOM_TEST_FREQUENCIES)))
        while True:
            xa = float(rng.uniform(0.3, 1.7))
            xb = xa + float(rng.choice([-1.0, 1.0]) * rng.uniform(0.5, 0.9))
            if 0.2 <= xb <= 1.8:
                break
        while True:
            x0 = xa + float(rng.uniform(-0.4, 0.4))
            if abs(x0 - xa) >= 0.15 and 0.1 <= x0 <= X_MAX - 0.1:
                break
        y0 = float(self.ground_height(x0)) + ROLLER_RADIUS + float(rng.uniform(0.2, 0.5))
        self.A = (xa, float(self.ground_height(xa)))
        self.B = (xb, float(self.ground_height(xb)))
        self._new_roller((x0, y0))
        self._space.gravity = (0.0, -GRAVITY)
        self._impulse = [0.0, 0.0]
        self._t = 0
        obs = self._obs()
        return obs, self._info(obs)

    def step(self, action):
        if self.A is None:
            raise RuntimeError("call reset() before step()")
        a = np.asarray(action, dtype=float).reshape(-1)
        if a.shape != (2,):
            raise ValueError(f"action must have shape (2,), got {np.shape(action)}")
        fx = min(max(float(a[0]), -F_MAX), F_MAX)
        fy = min(max(float(a[1]), -F_MAX), F_MAX)
        b, space = self._body, self._space
        self._impulse = [0.0, 0.0]
        # A force at the centre of mass of the only dynamic body is a uniform acceleration, so
        # it is folded into the space's gravity once per env step (pymunk resets body.force
        # after every step; this avoids setting it N_SUBSTEPS times).
        space.gravity = (fx / MASS, fy / MASS - GRAVITY)
        h = DT / N_SUBSTEPS
        for _ in range(N_SUBSTEPS):
            space.step(h)
        vx, vy = b.velocity                              # speed governor
        if abs(vx) > V_MAX or abs(vy) > V_MAX:
            b.velocity = (min(max(vx, -V_MAX), V_MAX), min(max(vy, -V_MAX), V_MAX))
        w = b.angular_velocity
        if abs(w) > W_MAX:
            b.angular_velocity = min(max(w, -W_MAX), W_MAX)
        self._t += 1
        obs = self._obs()
        reward = _reward(obs[2], obs[8])
        return obs, reward, False, self._t >= self.horizon, self._info(obs)
