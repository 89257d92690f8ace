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
  colour) with the shortest straight tour start -> red -> green -> blue -> goal through one
  waypoint on each disc's reach circle (``threshold - margin`` from its edge, thresholds 0.06,
  0.05, 0.04 of Table I), the waypoints placed for the fewest steps (``_touch_tour``: every
  stop at a waypoint wastes the rest of a step, so the legs are fitted to whole steps; on the
  first three demonstration layouts this raised the box-speed planner's return 5.5%, to
  2.5-4.0% below the best GT return found there).
- The path is walked at the top speed ``V_MAX`` (``|a| = V_MAX``) with a stop exactly at every
  leg end (GT2 with ``norm="chebyshev"``: ``_box_walk``, the same stops, each step as near the
  goal as the box and the next stop allow); the policy tracks these positions in closed loop
  (``action = target - position``) and then holds the goal. ``margin = 0.02`` is the GT
  robustness the plan keeps.
- ``norm="chebyshev"`` instead plans with Chebyshev lengths ``max(|dx|, |dy|)`` and walks at
  the top speed of the action box ``|a_i| <= V_MAX`` per axis (0.212 diagonally): the fastest
  path over the planner's graph.  The demonstrating expert uses it (``DEMO_NORM``): Eq. (3)
  takes the expert as the best GT-satisfying behaviour, and the Euclidean planner's
  demonstrations were 14-15% below the box-speed one's (and further below the best GT return
  found, ``benchmarks/diagnostics/expert_optimality.py``), so Eq. (6) would cut faster
  GT-satisfying learners for their speed.
- The demonstrating expert (``make_expert(task, rng)``, what ``data/`` holds) varies per
  episode: each colour's margin is drawn from ``U(0.005, 0.03)`` and every action on the way
  to the goal gets Gaussian noise of std 0.005; it holds the goal still.  A noise-free planner
  would reach every waypoint at exactly the same distance, and GA-TL-Mining would then
  separate learners by that style (a band ``pG_dist > 0.0595`` that every demo ends at)
  instead of by the constraint.  Holding still and the noise, half of what it was, keep the
  demonstrations near the best GT return: the reward's peak at the goal is a cone, so noise
  there costs ``5 |noise|`` per held step, and with std 0.01 on every step the box-speed
  demonstrations fell 8-9% below the noise-free planner.  The margins were ``U(0.005, 0.05)``:
  on GT2 every 0.01 of margin at a visit can cost a whole step, and the demonstrations were
  8% below the best GT return found on the first five layouts (3.4% with the new range).

Wiping expert (``WipingExpert``), a state machine on the observation (+ its phase), tuned to
be reward-optimal under GT (Eq. (3) takes the expert as the best GT-satisfying behaviour; the
reward pays 1 inside ``|Bx| < 0.1`` and ``2 - 0.2 f_c^2`` for contact, so time to B and a force
just above GT's 1.6 are what the return rewards):

1. ``fly``: velocity tracking with gravity compensation towards a touch-down point
   ``land_offset`` past A (towards B), braking at ``a_fly`` in each axis to land at
   ``v_land``; a cone of slope 1 above the touch-down window (``land_tol``) keeps it off the
   ground until it is above A's window (no contact before A);
2. ``press``: from the first contact push down until ``f_c > 1.6``;
3. ``wipe``: roll towards a stop ``stop_offset`` short of B (inside B's window) at up to
   ``v_wipe``, braking at ``a_wipe``, while regulating the normal force to ``f_target``, then
   hold there, pressing, to the end. The push is along the ground normal with feed-forward of
   gravity and of the centripetal term ``m v^2 kappa`` plus integral action on the normal part
   of the measured ``f_c`` (a rolling disc pushed with ``f_t`` needs friction ``f_t / 3``,
   which ``f_c`` counts too). On a curved (test) ground the expert reads the surface from the
   env (it is a scripted expert, privileged), slows down to keep ``m v^2 kappa_max <= 0.3 N``,
   brakes at most at ``a_curved`` and adds ``curved_margin`` to the force.

The settings are the best of a coordinate search over them that keeps GT robustness >= 0.02 on
the train demonstrations' initial states (``benchmarks/diagnostics/expert_optimality.py --task
wiping``, which also compares them with Logic-CRL trained under GT). This satisfies the GT with
margin: zero force until above A's window, the force above 1.6 from inside it to the end of the
episode (the ``G`` of Table I's formula runs to the end of the trace, so the roller keeps
pressing at B).

The demonstrating wiping expert (``make_expert("wiping", rng)``, what ``data/`` holds) varies
per episode like the navigation one: at every reset it draws the wiping force ``f_target`` from
``U(1.68, 1.82)`` and the touch-down point ``land_offset`` from ``U(0.035, 0.045)``
(``DEMO_WIPING_RANGES``, both centred on the nominal settings; the touch-down range is narrow
because a touch-down further from A's centre leaves the window before the force settles: with
``U(0.02, 0.06)`` the demonstrations' GT robustness fell to 0.006, with this range it stays
above 0.02, the nominal expert's margin).  With the nominal settings every
demonstration ended holding ``f_c = 1.7500`` to four decimals, and at expert margin 0
GA-TL-Mining separated the learners by a 0.001-wide force band around it
(``□◇(f_c < 1.75 ∧ f_c > 1.749)``) that no policy holds, so Logic-CRL found no satisfying
trajectory, the learner set stopped growing and the game stalled (in Table I's wiping run,
``benchmarks/results/table1.md``: seed 0 from round 4, seed 2 from round 2).

Unconstrained policies (``make_unconstrained``) are the experts' goal-seeking parts with the
constraint ignored: navigation heads straight to the goal at top speed; wiping lands straight
below where it starts and rolls to B pressing (skipping the flight to A).

Peg-in-shallow-hole: ``PegExpert`` (tilt, corner onto the hole, pivot, insert) and
``PegStraightInsertion`` live in ``ilcl_lite.envs.peg_expert``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import navigation as nav
from . import wiping as wip
from .planning import check_norm, path_length, resample_path, shortest_path
from .scripted import ScriptedSettings

__all__ = ["NavigationExpert", "NavigationGreedy", "WipingExpert", "WipingGreedy",
           "make_expert", "make_unconstrained", "rollout", "Trajectory", "DEMO_WIPING_RANGES"]

MARGIN = 0.02
DEMO_MARGIN_RANGE = (0.005, 0.03)
"""Per-colour GT margins of the demonstrating navigation expert, drawn per episode."""
DEMO_ACTION_NOISE = 0.005
"""Std of the demonstrating navigation expert's action noise (``V_MAX`` = 0.15)."""
DEMO_NORM = "chebyshev"
"""Path length the demonstrating navigation expert minimises: the box-speed planner."""
DEMO_WIPING_RANGES = {"f_target": (1.68, 1.82), "land_offset": (0.035, 0.045)}
"""Settings of the demonstrating wiping expert drawn per episode, ``U(low, high)`` each."""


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


_TOUR_ANGLES = 2 * np.pi * np.arange(128) / 128


def _touch_tour(start, goal, centres, reach, norm: str, step: float) -> list[np.ndarray]:
    """Straight legs (each (2, 2)) start -> w_1 -> ... -> w_n -> goal, each ``w_i`` one of 128
    points of the circle of radius ``reach[i]`` around ``centres[i]`` (n, 2), the choice
    (dynamic programming, exact over those points) that takes the fewest steps at ``step``
    per step (every waypoint leg takes ``ceil(length / step)`` steps, the last leg
    ``length / step``), ties broken by the shorter tour."""
    ring = np.stack([np.cos(_TOUR_ANGLES), np.sin(_TOUR_ANGLES)], axis=1)
    circles = [np.asarray(c, dtype=float) + r * ring for c, r in zip(centres, reach)]
    start, goal = np.asarray(start, dtype=float), np.asarray(goal, dtype=float)

    def cost(a, b, last=False):                      # (..., 2) pairs; written out: bit-for-bit
        d = b - a
        if norm == "chebyshev":
            length = np.maximum(np.abs(d[..., 0]), np.abs(d[..., 1]))
        else:
            length = np.sqrt(d[..., 0] * d[..., 0] + d[..., 1] * d[..., 1])
        steps = length / step if last else np.ceil(length / step - 1e-9)
        return steps + 1e-3 * length

    best, back = cost(start[None], circles[0]), []
    for prev, nxt in zip(circles[:-1], circles[1:]):
        total = best[:, None] + cost(prev[:, None], nxt[None])         # (from, to)
        back.append(np.argmin(total, axis=0))
        best = total[back[-1], np.arange(len(nxt))]
    j = int(np.argmin(best + cost(circles[-1], goal[None], last=True)))
    idx = [j]
    for bk in back[::-1]:
        idx.append(int(bk[idx[-1]]))
    way = [start, *(c[i] for c, i in zip(circles, idx[::-1])), goal]
    return [np.stack([p, q]) for p, q in zip(way[:-1], way[1:])]


def _box_walk(legs: list[np.ndarray], step: float) -> np.ndarray:
    """Positions (n, 2) of a walk in the box ``|a_i| <= step`` through the end points of
    ``legs`` (each (P, 2); the last ends at the goal): every waypoint is reached exactly in the
    ``ceil(Chebyshev length / step)`` steps of its leg, the goal as fast as the box allows, and
    each step goes to the point closest to the goal among those that keep the next waypoint in
    time (the rectangle ``|p - p_prev|_inf <= step``, ``|p - w|_inf <= k step``, k steps left):
    same visit times as ``resample_path``, nearer the goal (which the reward pays for)."""
    goal = legs[-1][-1]
    out, pos = [], legs[0][0]

    def towards(lo0, hi0, lo1, hi1):                 # the goal clipped to the rectangle
        return np.array([min(max(goal[i], max(lo0[i], lo1[i])), min(hi0[i], hi1[i]))
                         for i in range(2)])

    for leg in legs[:-1]:
        w = leg[-1]
        d = w - pos
        k = int(np.ceil(max(abs(d[0]), abs(d[1])) / step - 1e-9))
        for left in range(k - 1, 0, -1):
            pos = towards(pos - step, pos + step, w - left * step, w + left * step)
            out.append(pos)
        pos = w
        out.append(pos)
    for _ in range(10_000):                          # then straight for the goal at box speed
        if pos[0] == goal[0] and pos[1] == goal[1]:
            break
        pos = np.minimum(np.maximum(goal, pos - step), pos + step)
        out.append(pos)
    return np.array(out)


class NavigationExpert:
    """The planner described in the module docstring.

    ``margin`` is the kept GT robustness.  With ``rng`` the expert varies from episode to
    episode like a human demonstrator (the shipped demonstrations, see ``make_expert``): at
    every ``reset`` each colour's margin is drawn from ``U(margin_range)`` and every action of
    the plan gets Gaussian noise of std ``action_noise`` (then the ``V_MAX`` clip; none once it
    holds the goal).  Without ``rng`` it plans
    with ``margin`` for every colour and acts noise-free.  ``norm`` (``planning.NORMS``) is the
    length the plan minimises and walks at ``V_MAX`` per step: ``"euclidean"`` (the default)
    moves at ``|a| = V_MAX``, ``"chebyshev"`` (the shipped demonstrations, ``make_expert``) at
    the action box's top speed.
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
                        centres = (rc[i], gc[j], bc[k])
                        reach = np.array([rr[i] + thr[nav.RED] - self.margins[nav.RED],
                                          gr[j] + thr[nav.GREEN] - self.margins[nav.GREEN],
                                          br[k] + thr[nav.BLUE] - self.margins[nav.BLUE]])
                        cand = _touch_tour(start, goal, centres, reach, self.norm, nav.V_MAX)
                        total = sum(path_length(leg, self.norm) for leg in cand)
                        if total < best:
                            best, legs = total, cand
        self.legs = legs or []
        if legs and e.constraint != "gt1" and self.norm == "chebyshev":
            self.plan = _box_walk(self.legs, nav.V_MAX)
        else:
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
        if self.rng is not None and self.action_noise > 0 and t < len(self.plan):
            action = action + self.rng.normal(0.0, self.action_noise, size=2)   # still at goal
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


class WipingExpert(ScriptedSettings):
    """The three-phase state machine described in the module docstring.

    Keyword arguments override the settings (the class attributes named in ``SETTINGS``);
    ``skip_to_contact`` lands straight below the start instead of at A (``WipingGreedy``).
    With ``rng`` the expert varies from episode to episode (the shipped demonstrations, see
    ``make_expert``): every ``reset`` draws the settings named in ``ranges`` (default
    ``DEMO_WIPING_RANGES``) from ``U(low, high)``; without it every episode uses the settings
    (``ilcl_lite.envs.scripted``).
    """

    v_fly = 1.0           # flight speed limit per axis [m/s]
    a_fly = 0.75          # braking the flight plans with [m/s^2] (the box leaves 1 upwards)
    v_land = 0.15         # vertical touch-down speed [m/s]
    land_offset = 0.04    # touch-down point past A, towards B [m]
    land_tol = 0.08       # half-width of the touch-down window the cone leaves open [m]
    v_wipe = 1.2          # wiping speed limit [m/s]
    a_wipe = 1.2          # braking the roll plans with [m/s^2] (a rolling disc gets 4/3)
    stop_offset = 0.04    # stop this short of B (|Bx| < 0.1 pays in full) [m]
    f_target = 1.75       # normal force kept while wiping [N] (GT: f_c > 1.6)
    curved_margin = 0.55  # extra force on a curved (test) ground [N]
    a_curved = 0.4        # braking cap on a curved ground [m/s^2]
    SETTINGS = ("v_fly", "a_fly", "v_land", "land_offset", "land_tol", "v_wipe", "a_wipe",
                "stop_offset", "f_target", "curved_margin", "a_curved")
    DEMO_RANGES = DEMO_WIPING_RANGES

    def __init__(self, skip_to_contact: bool = False,
                 rng: np.random.Generator | int | None = None,
                 ranges: dict[str, tuple[float, float]] | None = None, **settings):
        super().__init__(rng=rng, ranges=ranges, **settings)
        self.skip_to_contact = skip_to_contact

    def check(self, name: str, value) -> float:
        value = super().check(name, value)
        if value < 0:
            raise ValueError(f"WipingExpert {name} must be finite and >= 0, got {value}")
        return value

    def reset(self, env) -> None:
        self.draw_settings()
        e = env.unwrapped
        # slow down on a curved (test) ground so that the centripetal term m v^2 kappa stays
        # below 0.3 N: kappa_max = A (2 pi f)^2 for y = A sin(2 pi f x)
        f = getattr(e, "frequency", 0.0) or 0.0
        kappa = wip.AMPLITUDE * (2 * np.pi * f) ** 2
        self.v_max_wipe = (min(self.v_wipe, float(np.sqrt(0.3 / kappa))) if kappa > 0
                           else self.v_wipe)
        self.a_max_wipe = min(self.a_wipe, self.a_curved) if kappa > 0 else self.a_wipe
        # more force margin on a curved ground (polyline vertices make the force ripple)
        self.f_ref = self.f_target + (self.curved_margin if kappa > 0 else 0.0)
        self.phase = "fly"
        self.trim = 0.0
        self.f_t = 0.0                              # tangential force of the last wipe step
        self._xa, self._xb = e.A[0], e.B[0]
        toward_b = 1.0 if self._xb >= self._xa else -1.0
        self._x_land = None if self.skip_to_contact else self._xa + toward_b * self.land_offset
        self._x_stop = self._xb - toward_b * self.stop_offset
        w = 2 * np.pi * f
        self._slope = lambda x: (wip.AMPLITUDE * w * np.cos(w * x),
                                 -wip.AMPLITUDE * w * w * np.sin(w * x))

    @staticmethod
    def _approach(e: float, v_max: float, a: float, gain: float = 4.0) -> float:
        """Velocity reference towards a point ``e`` away: at most ``v_max``, braking at ``a``
        (``sqrt(2 a |e|)``), proportional (``gain |e|``) at the end."""
        return float(np.sign(e) * min(v_max, np.sqrt(2.0 * a * abs(e)), gain * abs(e)))

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        ax, ay, bx, by, vx, vy, w, dg, fc = obs
        mg = wip.MASS * wip.GRAVITY
        x = self._xa + ax
        if self._x_land is None:                    # skip_to_contact: land below the start
            self._x_land = x
        if self.phase == "fly" and fc > 0.05:
            self.phase = "press"
        if self.phase == "fly":
            ex = self._x_land - x
            gap = dg - max(0.0, abs(ex) - self.land_tol)       # height above the cone
            vy_ref = (-min(self.v_fly, float(np.sqrt(self.v_land ** 2 + 2 * self.a_fly * gap)))
                      if gap >= 0 else min(self.v_fly, -4.0 * gap))
            f = np.array([8.0 * (self._approach(ex, self.v_fly, self.a_fly) - vx),
                          mg + 8.0 * (vy_ref - vy)])
            return np.clip(f, -wip.F_MAX, wip.F_MAX)
        if self.phase == "press":
            if fc > 1.6:
                self.phase = "wipe"
            else:
                hold = 8.0 * (np.clip(3.0 * (self._x_land - x), -0.3, 0.3) - vx)
                return np.clip(np.array([hold, mg - self.f_ref]), -wip.F_MAX, wip.F_MAX)
        # wipe / hold near B: push along the ground normal, feed forward gravity and the
        # centripetal term of the curved ground, and correct the rest with integral action
        hp, hpp = self._slope(x)
        c = 1.0 / np.sqrt(1.0 + hp * hp)
        tx, ty = c, c * hp                                   # unit tangent
        nx, ny = -ty, tx                                     # unit upward normal
        v_t = vx * tx + vy * ty
        kappa = hpp * c ** 3
        normal = float(np.sqrt(max(fc * fc - (self.f_t / 3.0) ** 2, 0.0)))
        self.trim = float(np.clip(self.trim + 0.3 * (self.f_ref - normal), -1.0, 1.0))
        push = self.f_ref - mg * ny - wip.MASS * v_t * v_t * kappa + self.trim
        v_ref = self._approach((self._x_stop - x) / tx, self.v_max_wipe, self.a_max_wipe)
        f_t = 8.0 * (v_ref - v_t) + mg * ty
        f = np.clip(np.array([f_t * tx - push * nx, f_t * ty - push * ny]), -wip.F_MAX, wip.F_MAX)
        self.f_t = float(f[0] * tx + f[1] * ty - mg * ty)
        return f


class WipingGreedy(WipingExpert):
    """Lands straight below the start and rolls to B pressing: the wiping without A."""

    def __init__(self, **settings):
        super().__init__(skip_to_contact=True, **settings)


def make_expert(task: str, rng: np.random.Generator | int | None = None):
    """The scripted expert policy of a task name.

    The navigation expert is the box-speed planner (``norm=DEMO_NORM``); ``rng`` makes the
    navigation and wiping experts vary per episode (navigation: margins and action noise, see
    ``NavigationExpert``; wiping: force and touch-down point, ``DEMO_WIPING_RANGES``; peg:
    tilt, presses and hover, ``peg_expert.DEMO_PEG_RANGES``), as the shipped demonstrations do.
    """
    if task in ("navigation-gt1", "navigation-gt2"):
        return NavigationExpert(rng=rng, norm=DEMO_NORM)
    if task == "wiping":
        return WipingExpert(rng=rng)
    if task == "peg":
        from .peg_expert import PegExpert
        return PegExpert(rng=rng)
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
