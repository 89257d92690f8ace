"""Scripted expert and straight-insertion policy of peg-in-shallow-hole (``ilcl_lite.envs.peg``).

Both are state machines on the observation (plus their phase). Every step they re-measure the
grasp -- the peg tip in the gripper frame and the peg's angle relative to the gripper, from the
observed gripper and peg poses -- and compute the gripper pose that puts a reference point of
the peg (its lower-left *corner* ``A``, or its *tip*) at a target point with the peg at a target
angle. The action moves the desired pose towards that gripper pose along a straight line in
normalised action space (all axes arrive together), never faster than ``ACTION_SCALE`` per step
(slower while descending onto the hole). The jaws stay commanded closed (the 6 N grasp).

Expert (``PegExpert``), the tilt-and-pivot strategy the GT describes:

1. ``approach``: tilt the peg to ``TILT = 45`` deg (past the GT's 34.88) and bring its corner
   ``A`` (the lowest one: the peg leans towards ``-x``) ``HOVER = 6`` mm above the slot's
   bottom at ``x = PIVOT_X = -0.5`` mm, i.e. 3 mm above the mouth;
2. ``descend``: lower the corner onto the slot's bottom at 3 mm per step (the corner is then
   in contact with the hole: ``d_hole_peg ~ 0``, still at 45 deg);
3. ``pivot``: rotate the peg upright about its corner, 7.5 deg per step, the corner held on the
   bottom (pressed ``PRESS = 0.2`` mm into it by the PD) and the peg held by the jaws
   (``d_jaw_peg ~ 0``);
4. ``insert``: upright, push the tip onto the bottom (the peg's tip at ``py* = -3`` mm) and
   hold to the end of the episode (the ``G`` runs to the end: the peg stays in the hole).

Geometry: at 45 deg with ``A`` at ``x = -0.5`` mm on the bottom, the peg's left side clears the
slot's left rim by 1.5 mm and its right corner lies inside the slot; upright, the peg spans
``x in [-0.5, 3.5]`` mm of the 10 mm slot. The GT holds with margin ~5 mm on the distances and
~10 deg on the tilt.

Straight insertion (``PegStraightInsertion``, the unconstrained policy): upright, tip 6 mm above
the slot's centre, then down onto the bottom and hold -- it never tilts past 34.88 deg, so it
violates the GT's ``F``.
"""

from __future__ import annotations

import math

import numpy as np

from . import peg as P

__all__ = ["PegExpert", "PegStraightInsertion"]


def _rot(th: float) -> np.ndarray:
    c, s = math.cos(th), math.sin(th)
    return np.array([[c, -s], [s, c]])


class _PegPolicy:
    """Shared machinery: grasp measurement, inverse placement, rate-limited desired-pose moves."""

    PRESS = 0.0002          # how far below the slot's bottom the reference point is aimed [m]
    V_DESCEND = 0.003       # descent rate onto the hole [m/step]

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


class PegExpert(_PegPolicy):
    """Tilt past the threshold, corner onto the hole, pivot upright in contact, insert."""

    TILT = 45.0             # peg angle of the approach [deg]
    PIVOT_X = -0.0005       # x of the corner on the slot's bottom [m]
    HOVER = 0.006           # corner height above the slot's bottom during the approach [m]
    PIVOT_RATE = 7.5        # [deg/step]
    CORNER = (-0.5 * P.PEG_WIDTH, 0.0)

    def reset(self, env) -> None:
        super().reset(env)
        self.phi = self.TILT

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        bottom = -P.HOLE_DEPTH
        a_xy = self.point(obs, self.CORNER)
        if self.phase == "approach":
            tgt = (self.PIVOT_X, bottom + self.HOVER)
            if (abs(obs[8] - self.TILT) < 2.0 and np.hypot(*(a_xy - tgt)) < 0.001):
                self.phase = "descend"
            else:
                return self._move(obs, self._gripper_for(obs, self.TILT, tgt, self.CORNER))
        if self.phase == "descend":
            if a_xy[1] < bottom + 0.0004:
                self.phase = "pivot"
            else:
                tgt = (self.PIVOT_X, bottom - self.PRESS)
                return self._move(obs, self._gripper_for(obs, self.TILT, tgt, self.CORNER),
                                  limit=self.V_DESCEND / P.ACTION_SCALE[1])
        if self.phase == "pivot":
            self.phi = max(self.phi - self.PIVOT_RATE, 0.0)
            if self.phi == 0.0:
                self.phase = "insert"
            tgt = (self.PIVOT_X, bottom - self.PRESS)
            return self._move(obs, self._gripper_for(obs, self.phi, tgt, self.CORNER))
        tgt = (self.PIVOT_X + 0.5 * P.PEG_WIDTH, bottom - self.PRESS)
        return self._move(obs, self._gripper_for(obs, 0.0, tgt, (0.0, 0.0)))


class PegStraightInsertion(_PegPolicy):
    """Upright above the slot's centre, straight down, hold: the insertion without the tilt."""

    HOVER = 0.009           # tip height above the slot's bottom during the approach [m]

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
