"""Scripted expert and straight-insertion policy of peg-in-shallow-hole (``ilcl_lite.envs.peg``).

Both are state machines on the observation (plus their phase). Every step they re-measure the
grasp -- the peg tip in the gripper frame and the peg's angle relative to the gripper, from the
observed gripper and peg poses -- and compute the gripper pose that puts a reference point of
the peg (its lower-left *corner* ``A``, or its *tip*) at a target point with the peg at a target
angle. The action moves the desired pose towards that gripper pose along a straight line in
normalised action space (all axes arrive together), never faster than ``ACTION_SCALE`` per step
(slower while descending onto the hole). The jaws stay commanded closed (the 6 N grasp).

Expert (``PegExpert``), the tilt-and-pivot strategy the GT describes, as fast as the action
allows (``ACTION_SCALE``: 10 mm and 10 deg per step); its settings (``PegExpert.SETTINGS``)
are those of ``benchmarks/diagnostics/expert_optimality.py --task peg``'s coordinate search that
keep 2 deg / 2 mm on every GT threshold:

1. ``approach``: tilt the peg to ``tilt = 37.5`` deg (past the GT's 34.88) and bring its corner
   ``A`` (the lowest one: the peg leans towards ``-x``) towards the slot's mouth, ``hover = 3``
   mm above its bottom at ``x = pivot_x = 0``; the approach ends within ``tilt_tol = 8`` deg of
   the tilt and ``reach_tol = 5`` mm of that point (the tilt goes on during the descent);
2. ``descend``: lower the corner onto the slot's bottom at up to ``v_descend = 10`` mm per
   step until it is within ``contact_tol = 2`` mm of it (the corner then touches the hole:
   ``d_hole_peg ~ 0``, at ~37.5 deg);
3. ``pivot``: rotate the peg upright about its corner, ``pivot_rate = 20`` deg per step of the
   target (the peg turns at the action's 10 deg per step), the corner aimed ``press = 0.5`` mm
   into the bottom and the peg held by the jaws (``d_jaw_peg ~ 0``);
4. ``insert``: upright, push the tip onto the bottom (the peg's tip at ``py* = -3`` mm), aimed
   ``insert_press = 0.5`` mm into it, and hold to the end of the episode (the ``G`` runs to the
   end: the peg stays in the hole).

The peg is inserted (the reward's ``+5``) 7 to 11 steps after the start (8 on average), once
it is back below ~14 deg: it turns 10 deg per step at most, so past 34.88 deg and back takes 6
to 8 steps. Geometry: at 37.5 deg with ``A`` at ``x = 0`` on the bottom, the peg's left side
clears the slot's left rim by 2.7 mm and its right corner lies inside the slot; upright, the peg
spans ``x in [0, 4]`` mm of the 10 mm slot. The GT holds with margin ~5 mm on the distances and
~2.4 deg on the tilt (the peg peaks at 37.3-37.5 deg).

The demonstrating expert (``make_expert("peg", rng)``, what ``data/`` holds) varies per
episode: at every reset it draws ``tilt ~ U(35.5, 39.5)`` deg, ``press ~ U(0, 2)`` mm,
``insert_press ~ U(0, 10)`` mm (up to the leash: the largest force the gripper pushes with)
and ``hover ~ U(2, 4)`` mm (``DEMO_PEG_RANGES``; tilt and hover centred on the nominal
settings). With the nominal settings the five lowest peak tilts of the demonstrations lay
within 0.06 deg (37.24-37.31) and the five deepest face contacts and grips within 0.002 and
0.0003 mm, and GA-TL-Mining, whose thresholds sit on the demonstrations' extreme values,
separated the learners by those constants (Table I's peg run: ``□d_hole_peg > -0.0001169``,
``□pth < 37.57 𝒰 pth > 37.24``). The learners that satisfy GT press harder than the nominal
expert (their deepest grips: median 0.52 mm into the pads, against its 0.36), which earns no
reward and breaks no GT threshold; the demonstrating expert's ``insert_press`` covers that.
The varied demonstrations peak at 35.4-40.0 deg (GT robustness >= 0.5 deg / mm, where the
nominal expert keeps 2.4), press 0.07-0.33 mm into the hole and 0.33-1.24 mm into the pads;
their mean return is 143.5 (the nominal expert's 144.2).

Straight insertion (``PegStraightInsertion``, the unconstrained policy): upright, tip 6 mm above
the slot's centre, then down onto the bottom and hold -- it never tilts past 34.88 deg, so it
violates the GT's ``F``.
"""

from __future__ import annotations

import math

import numpy as np

from . import peg as P
from .scripted import ScriptedSettings

__all__ = ["PegExpert", "PegStraightInsertion", "DEMO_PEG_RANGES"]

DEMO_PEG_RANGES = {"tilt": (35.5, 39.5), "press": (0.0, 0.002), "insert_press": (0.0, 0.01),
                   "hover": (0.002, 0.004)}
"""Settings of the demonstrating peg expert drawn per episode, ``U(low, high)`` each."""


def _rot(th: float) -> np.ndarray:
    c, s = math.cos(th), math.sin(th)
    return np.array([[c, -s], [s, c]])


class _PegPolicy:
    """Shared machinery: grasp measurement, inverse placement, rate-limited desired-pose moves."""

    def reset(self, env) -> None:
        self.phase = "approach"

    @staticmethod
    def _grasp(obs):
        """Peg tip in the gripper frame (2,) and the peg's angle relative to the gripper [deg]."""
        g, gth = obs[0:2], math.radians(obs[2])
        r = _rot(-gth) @ (obs[6:8] - g)
        beta = obs[8] - obs[2]
        return r, beta

    @staticmethod
    def point(obs, offset) -> np.ndarray:
        """Position of the peg point ``offset`` (peg frame, from the tip) in the hole frame."""
        return obs[6:8] + _rot(math.radians(obs[8])) @ np.asarray(offset, float)

    def _gripper_for(self, obs, phi_deg: float, target, offset) -> np.ndarray:
        """Gripper pose (x, y, theta_deg) putting peg point ``offset`` at ``target`` at
        angle phi."""
        r, beta = self._grasp(obs)
        gth = phi_deg - beta
        g = np.asarray(target, float) - _rot(math.radians(phi_deg)) @ np.asarray(offset, float) \
            - _rot(math.radians(gth)) @ r
        return np.array([g[0], g[1], gth])

    @staticmethod
    def _move(obs, pose, limit=None) -> np.ndarray:
        """Action moving the desired pose to ``pose`` on a straight line, rate-limited."""
        delta = (pose - obs[12:15]) / P.ACTION_SCALE[:3]
        if limit is not None:
            delta = delta * min(1.0, limit / max(np.max(np.abs(delta)), 1e-12))
        n = np.max(np.abs(delta))
        if n > 1.0:
            delta = delta / n
        return np.concatenate([delta, [-1.0]])          # jaws: keep closed


class PegExpert(ScriptedSettings, _PegPolicy):
    """Tilt past the threshold, corner onto the hole, pivot upright in contact, insert.

    Keyword arguments override the settings (the class attributes named in ``SETTINGS``);
    with ``rng`` every ``reset`` draws the settings named in ``ranges`` (default
    ``DEMO_PEG_RANGES``) from ``U(low, high)`` (``ilcl_lite.envs.scripted``).
    """

    tilt = 37.5             # peg angle of the approach [deg]
    pivot_x = 0.0           # x of the corner on the slot's bottom [m]
    hover = 0.003           # corner height above the slot's bottom ending the approach [m]
    v_descend = 0.01        # descent rate onto the slot's bottom [m/step]
    pivot_rate = 20.0       # target's rotation towards upright per pivot step [deg/step]
    press = 0.0005          # how far below the slot's bottom the corner is aimed [m] ...
    insert_press = 0.0005   # ... and the tip, upright, to the end of the episode [m]
    tilt_tol = 8.0          # the approach ends within this of the tilt [deg] ...
    reach_tol = 0.005       # ... and with the corner this close to its target [m]
    contact_tol = 0.002     # the descent ends with the corner this close to the bottom [m]
    SETTINGS = ("tilt", "pivot_x", "hover", "v_descend", "pivot_rate", "press", "insert_press",
                "tilt_tol", "reach_tol", "contact_tol")
    DEMO_RANGES = DEMO_PEG_RANGES
    CORNER = (-0.5 * P.PEG_WIDTH, 0.0)

    def check(self, name: str, value) -> float:
        value = super().check(name, value)
        if name == "tilt" and not 0.0 < value < 90.0:
            raise ValueError(f"PegExpert tilt must be in (0, 90) deg, got {value}")
        if name == "pivot_x" and not abs(value) < 0.5 * P.HOLE_WIDTH:
            raise ValueError(f"PegExpert pivot_x must be inside the slot, |pivot_x| < "
                             f"{0.5 * P.HOLE_WIDTH}, got {value}")
        if name in ("v_descend", "pivot_rate", "tilt_tol", "reach_tol") and value <= 0:
            raise ValueError(f"PegExpert {name} must be > 0, got {value}")
        if name in ("hover", "press", "insert_press", "contact_tol") and value < 0:
            raise ValueError(f"PegExpert {name} must be >= 0, got {value}")
        return value

    def reset(self, env) -> None:
        super().reset(env)
        self.draw_settings()
        self.phi = self.tilt

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        bottom = -P.HOLE_DEPTH
        a_xy = self.point(obs, self.CORNER)
        if self.phase == "approach":
            tgt = (self.pivot_x, bottom + self.hover)
            if (abs(obs[8] - self.tilt) < self.tilt_tol
                    and np.hypot(*(a_xy - tgt)) < self.reach_tol):
                self.phase = "descend"
            else:
                return self._move(obs, self._gripper_for(obs, self.tilt, tgt, self.CORNER))
        if self.phase == "descend":
            if a_xy[1] < bottom + self.contact_tol:
                self.phase = "pivot"
            else:
                tgt = (self.pivot_x, bottom - self.press)
                return self._move(obs, self._gripper_for(obs, self.tilt, tgt, self.CORNER),
                                  limit=self.v_descend / P.ACTION_SCALE[1])
        if self.phase == "pivot":
            self.phi = max(self.phi - self.pivot_rate, 0.0)
            if self.phi == 0.0:
                self.phase = "insert"
            tgt = (self.pivot_x, bottom - self.press)
            return self._move(obs, self._gripper_for(obs, self.phi, tgt, self.CORNER))
        tgt = (self.pivot_x + 0.5 * P.PEG_WIDTH, bottom - self.insert_press)
        return self._move(obs, self._gripper_for(obs, 0.0, tgt, (0.0, 0.0)))


class PegStraightInsertion(_PegPolicy):
    """Upright above the slot's centre, straight down, hold: the insertion without the tilt."""

    HOVER = 0.009           # tip height above the slot's bottom during the approach [m]
    V_DESCEND = 0.003       # descent rate onto the slot's bottom [m/step]
    PRESS = 0.0002          # how far below the slot's bottom the tip is aimed [m]

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        bottom = -P.HOLE_DEPTH
        tip = obs[6:8]
        if self.phase == "approach":
            tgt = (0.0, bottom + self.HOVER)
            if abs(obs[8]) < 2.0 and np.hypot(*(tip - tgt)) < 0.001:
                self.phase = "descend"
            else:
                return self._move(obs, self._gripper_for(obs, 0.0, tgt, (0.0, 0.0)))
        tgt = (0.0, bottom - self.PRESS)
        return self._move(obs, self._gripper_for(obs, 0.0, tgt, (0.0, 0.0)),
                          limit=self.V_DESCEND / P.ACTION_SCALE[1])
