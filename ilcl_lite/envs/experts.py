"""Scripted experts, the unconstrained (greedy) policies, and a rollout helper.

A policy here is an object with ``reset(env)`` (called right after ``env.reset``; it may read
the scene from ``env.unwrapped``) and ``__call__(obs) -> action``.

Navigation expert (``NavigationExpert``), a planner:

- GT1 ("always keep 0.2 from red, keep 0.25 from blue until within 0.08 of green"): for every
  green disc, a shortest path (visibility graph, ``planning.shortest_path``) from the start to
  that green avoiding red discs inflated to ``r + 0.2 + margin`` and blue discs inflated to
  ``r + 0.25 + margin``, cut where it first comes within ``0.08 - margin`` of the green edge;
  then a shortest path from there to the goal avoiding only the red zones. The green with the
  shortest total is taken.
- GT2 ("touch red, then green, then blue"): the red -> green -> blue choice (one disc of each
  colour) with the shortest straight tour start -> red -> green -> blue -> goal, each leg cut
  where it first comes within ``threshold - margin`` of the next disc's edge (thresholds 0.06,
  0.05, 0.04 of Table I).
- The path is walked at the top speed ``V_MAX`` (``|a| = V_MAX``) with a stop exactly at every
  leg end; the policy tracks these positions in closed loop (``action = target - position``)
  and then holds the goal. ``margin = 0.02`` is the GT robustness the plan keeps.
- ``norm="chebyshev"`` instead plans with Chebyshev lengths ``max(|dx|, |dy|)`` and walks at
  the top speed of the action box ``|a_i| <= V_MAX`` per axis: the fastest path over the
  planner's graph. The shipped demonstrations use the Euclidean planner, which is up to 8.5%
  below the best GT return (``benchmarks/diagnostics/expert_optimality.py``); Eq. (3) then asks
  the constraint to reject the faster GT-satisfying policies a learner finds.
- The demonstrating expert (``make_expert(task, rng)``, what ``data/`` holds) varies per
  episode: each colour's margin is drawn from ``U(0.005, 0.05)`` and every action gets
  Gaussian noise of std 0.01.  A noise-free planner would reach every waypoint at exactly the
  same distance, and GA-TL-Mining would then separate learners by that style (a band
  ``pG_dist > 0.0595`` that every demo ends at) instead of by the constraint.

Wiping expert (``WipingExpert``), a state machine on the observation (+ its phase):

1. ``fly``: velocity-tracking PD with gravity compensation to 0.1 m above A (no contact);
2. ``descend``: vertical descent at 0.2 m/s above A until contact (``f_c > 0.05``);
3. ``press``: push down, hold ``Ax = 0`` until ``f_c > 1.6`` for two consecutive steps;
4. ``wipe``: roll to B at up to 0.6 m/s while regulating the contact force to 2.1 N, then
   hold at B, pressing, to the end. The push is along the ground normal with feed-forward of
   gravity and of the centripetal term ``m v^2 kappa`` plus integral action on the measured
   ``f_c``. On a curved (test) ground the expert reads the surface from the env (it is a
   scripted expert, privileged), slows down to keep ``m v^2 kappa_max <= 0.3 N`` and aims at
   2.3 N.

The fly phase keeps clear of the highest bump of the ground until it is above A.

This satisfies the GT with margin: zero force until just above A, the force jumps above 1.6
while ``|Ax| < 0.02`` and stays above it to the end of the episode (the ``G`` of Table I's
formula runs to the end of the trace, so the roller keeps wiping at B).

Unconstrained policies (``make_unconstrained``) are the experts' goal-seeking parts with the
constraint ignored: navigation heads straight to the goal at top speed; wiping lands where it
starts and rolls to B pressing (skipping the flight to A).

Peg-in-shallow-hole: ``PegExpert`` (tilt, corner onto the hole, pivot, insert) and
``PegStraightInsertion`` live in ``ilcl_lite.envs.peg_expert``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import navigation as nav
from . import wiping as wip
from .planning import check_norm, path_length, resample_path, shortest_path

__all__ = ["NavigationExpert", "NavigationGreedy", "WipingExpert", "WipingGreedy",
           "make_expert", "make_unconstrained", "rollout", "Trajectory"]

MARGIN = 0.02
DEMO_MARGIN_RANGE = (0.005, 0.05)
"""Per-colour GT margins of the demonstrating navigation expert, drawn per episode."""
DEMO_ACTION_NOISE = 0.01
"""Std of the demonstrating navigation expert's action noise (``V_MAX`` = 0.15)."""


def _cut_at_disc(path: np.ndarray, center: np.ndarray, radius: float) -> np.ndarray:
    """The polyline up to its first point within ``radius`` of ``center`` (whole path if never)."""
    for i in range(len(path) - 1):
        p, q = path[i], path[i + 1]
        d = q - p
        w = p - center
        # written out, not ``d @ d``: a BLAS dot's rounding depends on the CPU's kernel, and
        # the shipped demonstrations must regenerate bit-for-bit on any machine
        a = d[0] * d[0] + d[1] * d[1]
        b = 2 * (w[0] * d[0] + w[1] * d[1])
        c = w[0] * w[0] + w[1] * w[1] - radius ** 2
        if c <= 0:
            return path[: i + 1]
        disc = b * b - 4 * a * c
        if a > 0 and disc >= 0:
            u = (-b - np.sqrt(disc)) / (2 * a)
            if 0 <= u <= 1:
                return np.concatenate([path[: i + 1], (p + u * d)[None]])
    return path


class NavigationExpert:
    """The planner described in the module docstring.

    ``margin`` is the kept GT robustness.  With ``rng`` the expert varies from episode to
    episode like a human demonstrator (the shipped demonstrations, see ``make_expert``): at
    every ``reset`` each colour's margin is drawn from ``U(margin_range)`` and every action gets
    Gaussian noise of std ``action_noise`` (then the ``V_MAX`` clip).  Without ``rng`` it plans
    with ``margin`` for every colour and acts noise-free.  ``norm`` (``planning.NORMS``) is the
    length the plan minimises and walks at ``V_MAX`` per step: ``"euclidean"`` (the shipped
    demonstrations) moves at ``|a| = V_MAX``, ``"chebyshev"`` at the action box's top speed.
    """

    def __init__(self, margin: float = MARGIN, rng: np.random.Generator | int | None = None,
                 margin_range: tuple[float, float] = DEMO_MARGIN_RANGE,
                 action_noise: float = DEMO_ACTION_NOISE, norm: str = "euclidean"):
        self.norm = check_norm(norm)
        lo, hi = margin_range
        if not 0 < lo <= hi:
            raise ValueError(f"margin_range must satisfy 0 < low <= high, got {margin_range}")
        if action_noise < 0:
            raise ValueError(f"action_noise must be >= 0, got {action_noise}")
        self.margin = margin
        self.rng = None if rng is None else np.random.default_rng(rng)
        self.margin_range = (float(lo), float(hi))
        self.action_noise = float(action_noise)
        self.margins = {c: margin for c in (nav.RED, nav.GREEN, nav.BLUE)}
        self.plan: np.ndarray | None = None
        self.legs: list[np.ndarray] = []

    def reset(self, env) -> None:
        e = env.unwrapped
        start, goal, reg = e.start, e.goal, e.regions
        if self.rng is not None:
            self.margins = {c: float(self.rng.uniform(*self.margin_range))
                            for c in (nav.RED, nav.GREEN, nav.BLUE)}
        mr, mg, mb = (self.margins[c] for c in (nav.RED, nav.GREEN, nav.BLUE))
        lo, hi = 0.0, e.size
        legs = None
        if e.constraint == "gt1":
            rc, rr = reg.of(nav.RED)
            bc, br = reg.of(nav.BLUE)
            gc, gr = reg.of(nav.GREEN)
            zone1_c = np.concatenate([rc, bc])
            zone1_r = np.concatenate([rr + 0.2 + mr, br + 0.25 + mb])
            best = np.inf
            ring = np.stack([np.cos(np.arange(16) * np.pi / 8),
                             np.sin(np.arange(16) * np.pi / 8)], 1)
            for c, r in zip(gc, gr):
                # aim at the centre, or (centre inside a zone) at points of the reach disc
                for tgt in np.concatenate([c[None], c + (r + 0.08 - mg - 1e-3) * ring]):
                    p1 = shortest_path(start, tgt, zone1_c, zone1_r, lo=lo, hi=hi, norm=self.norm)
                    if p1 is not None:
                        break
                if p1 is None:
                    continue
                p1 = _cut_at_disc(p1, c, r + 0.08 - mg)
                p2 = shortest_path(p1[-1], goal, rc, rr + 0.2 + mr, lo=lo, hi=hi, norm=self.norm)
                if p2 is None:
                    continue
                total = path_length(p1, self.norm) + path_length(p2, self.norm)
                if total < best:
                    best, legs = total, [p1, p2]
        else:
            thr = {nav.RED: 0.06, nav.GREEN: 0.05, nav.BLUE: 0.04}
            best = np.inf
            rc, rr = reg.of(nav.RED)
            gc, gr = reg.of(nav.GREEN)
            bc, br = reg.of(nav.BLUE)
            for i in range(len(rc)):
                for j in range(len(gc)):
                    for k in range(len(bc)):
                        pos, cand = start, []
                        for c, r, col in ((rc[i], rr[i], nav.RED), (gc[j], gr[j], nav.GREEN),
                                          (bc[k], br[k], nav.BLUE)):
                            leg = _cut_at_disc(np.stack([pos, c]), c,
                                               r + thr[col] - self.margins[col])
                            cand.append(leg)
                            pos = leg[-1]
                        cand.append(np.stack([pos, goal]))
                        total = sum(path_length(leg, self.norm) for leg in cand)
                        if total < best:
                            best, legs = total, cand
        self.legs = legs or []
        self.plan = resample_path(self.legs, nav.V_MAX, self.norm) if legs else None
        self._t = 0

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        pos = obs[:2]
        t = self._t
        self._t += 1
        if self.plan is None:                        # no plan: behave greedily
            return NavigationGreedy.step_towards(pos, obs[2:4])
        target = self.plan[t] if t < len(self.plan) else obs[2:4]
        action = target - pos
        if self.rng is not None and self.action_noise > 0:
            action = action + self.rng.normal(0.0, self.action_noise, size=2)
        return np.clip(action, -nav.V_MAX, nav.V_MAX)


class NavigationGreedy:
    """Straight to the goal at top speed, constraints ignored."""

    @staticmethod
    def step_towards(pos, target) -> np.ndarray:
        d = np.asarray(target, float) - pos
        n = float(np.hypot(*d))
        if n > nav.V_MAX:
            d = d * (nav.V_MAX / n)
        return np.clip(d, -nav.V_MAX, nav.V_MAX)

    def reset(self, env) -> None:
        pass

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        return self.step_towards(obs[:2], obs[2:4])


class WipingExpert:
    """The four-phase state machine described in the module docstring."""

    hover = 0.10          # height of the roller's bottom above A before descending [m]
    v_fly = 0.8           # flight speed limit [m/s]
    v_descend = 0.2       # descent speed [m/s]
    v_wipe = 0.6          # wiping speed limit [m/s]
    f_target = 2.1        # contact force kept while wiping [N]

    def __init__(self, skip_to_contact: bool = False):
        self.skip_to_contact = skip_to_contact

    def reset(self, env) -> None:
        # slow down on a curved (test) ground so that the centripetal term m v^2 kappa stays
        # below 0.3 N: kappa_max = A (2 pi f)^2 for y = A sin(2 pi f x)
        f = getattr(env.unwrapped, "frequency", 0.0) or 0.0
        kappa = wip.AMPLITUDE * (2 * np.pi * f) ** 2
        self.v_max_wipe = (min(self.v_wipe, float(np.sqrt(0.3 / kappa))) if kappa > 0
                           else self.v_wipe)
        # more force margin on a curved ground (polyline vertices make the force ripple)
        self.f_ref = self.f_target + (0.2 if kappa > 0 else 0.0)
        self.phase = "descend" if self.skip_to_contact else "fly"
        self.push = self.f_ref - wip.MASS * wip.GRAVITY
        self.trim = 0.0
        self.n_above = 0
        e = env.unwrapped
        self._xa, self._ya = e.A
        self._h_max = wip.AMPLITUDE if f > 0 else 0.0
        w = 2 * np.pi * f
        self._slope = lambda x: (wip.AMPLITUDE * w * np.cos(w * x),
                                 -wip.AMPLITUDE * w * w * np.sin(w * x))

    @staticmethod
    def _track(v_ref, v, gain=8.0):
        """Velocity tracking force."""
        return gain * (v_ref - v)

    def _hold_x(self, ax, vx):
        """Horizontal force that holds x at A (the greedy policy only stops moving)."""
        return self._track(0.0 if self.skip_to_contact else np.clip(-3.0 * ax, -0.3, 0.3), vx)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        ax, ay, bx, by, vx, vy, w, dg, fc = obs
        mg = wip.MASS * wip.GRAVITY
        if self.phase == "fly":
            # fly above the highest bump first, then settle hover m above A
            ex = -ax
            clear = 0.0 if abs(ex) < 0.05 else max(0.0, self._h_max - self._ya)
            ey = wip.ROLLER_RADIUS + self.hover + clear - ay
            vx_ref = np.clip(3.0 * ex, -self.v_fly, self.v_fly)
            vy_ref = np.clip(3.0 * ey, -self.v_fly, self.v_fly)
            f = np.array([self._track(vx_ref, vx), mg + self._track(vy_ref, vy)])
            if abs(ex) < 0.01 and abs(ey) < 0.02 and abs(vx) < 0.05 and abs(vy) < 0.05:
                self.phase = "descend"
            return np.clip(f, -wip.F_MAX, wip.F_MAX)
        if self.phase == "descend":
            f = np.array([self._hold_x(ax, vx), mg + self._track(-self.v_descend, vy)])
            if fc > 0.05:
                self.phase = "press"
            else:
                return np.clip(f, -wip.F_MAX, wip.F_MAX)
        if self.phase == "press":
            self.n_above = self.n_above + 1 if fc > 1.6 else 0
            if self.n_above >= 2:
                self.phase = "wipe"
            else:
                return np.clip(np.array([self._hold_x(ax, vx), -self.push]), -wip.F_MAX, wip.F_MAX)
        # wipe / hold at B: push along the ground normal, feed forward gravity and the
        # centripetal term of the curved ground, and correct the rest with integral action
        x = self._xa + ax
        hp, hpp = self._slope(x)
        c = 1.0 / np.sqrt(1.0 + hp * hp)
        tx, ty = c, c * hp                                   # unit tangent
        nx, ny = -ty, tx                                     # unit upward normal
        v_t = vx * tx + vy * ty
        kappa = hpp * c ** 3
        self.trim = float(np.clip(self.trim + 0.3 * (self.f_ref - fc), -1.0, 1.0))
        push = self.f_ref - mg * ny - wip.MASS * v_t * v_t * kappa + self.trim
        vx_ref = np.clip(-3.0 * bx, -self.v_max_wipe, self.v_max_wipe) / tx
        f_t = self._track(vx_ref, v_t) + mg * ty
        f = np.array([f_t * tx - push * nx, f_t * ty - push * ny])
        return np.clip(f, -wip.F_MAX, wip.F_MAX)


class WipingGreedy(WipingExpert):
    """Lands straight below the start and rolls to B pressing: the wiping without A."""

    def __init__(self):
        super().__init__(skip_to_contact=True)


def make_expert(task: str, rng: np.random.Generator | int | None = None):
    """The scripted expert policy of a task name.

    ``rng`` makes the navigation expert vary per episode (margins and action noise, see
    ``NavigationExpert``), as the shipped demonstrations do; the other experts ignore it.
    """
    if task in ("navigation-gt1", "navigation-gt2"):
        return NavigationExpert(rng=rng)
    if task == "wiping":
        return WipingExpert()
    if task == "peg":
        from .peg_expert import PegExpert
        return PegExpert()
    raise ValueError(f"no scripted expert for task {task!r} "
                     "(known: navigation-gt1, navigation-gt2, wiping, peg)")


def make_unconstrained(task: str):
    """The expert's greedy goal-seeking policy with the constraint ignored."""
    if task in ("navigation-gt1", "navigation-gt2"):
        return NavigationGreedy()
    if task == "wiping":
        return WipingGreedy()
    if task == "peg":
        from .peg_expert import PegStraightInsertion
        return PegStraightInsertion()
    raise ValueError(f"no unconstrained policy for task {task!r} "
                     "(known: navigation-gt1, navigation-gt2, wiping, peg)")


@dataclass(frozen=True)
class Trajectory:
    """One episode: ``states`` (T+1, k), ``actions`` (T, m), ``rewards`` (T,), reset ``seed``."""

    states: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    seed: int | None


def rollout(env, policy, seed: int | None = None) -> Trajectory:
    """Run ``policy`` for one full episode of ``env`` from ``env.reset(seed=seed)``."""
    obs, _ = env.reset(seed=seed)
    policy.reset(env)
    states, actions, rewards = [obs], [], []
    while True:
        a = np.asarray(policy(obs), dtype=float)
        obs, r, terminated, truncated, _ = env.step(a)
        states.append(obs)
        actions.append(np.clip(a, env.action_space.low, env.action_space.high))
        rewards.append(r)
        if terminated or truncated:
            break
    return Trajectory(np.array(states), np.array(actions), np.array(rewards, dtype=float), seed)
