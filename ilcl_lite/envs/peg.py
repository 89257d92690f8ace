"""Peg-in-shallow-hole (paper section V-A 3): a planar gripper inserts a thin peg into a
tilted hole.

MuJoCo model: ``ilcl_lite/envs/assets/peg_in_shallow_hole.xml`` (shipped as package data).
Choices the paper leaves open, pinned here (and tested in ``tests/test_peg.py``):

- Units: m, kg, s. Angles are radians inside MuJoCo; every angular *feature* of the state
  (``gth, gvth, pth, pvth, gth_des``) is in degrees (deg/s), converted once in ``_obs``, so the
  formulas read as Table I writes them (``pth > 34.88``). ``cos_th_h, sin_th_h`` are of the
  tilt in radians, as usual. The action is normalised to ``[-1, 1]^4`` (see below).
- Hole frame Sigma_h: origin at the centre of the slot's mouth, ``x`` along the hole surface,
  ``y`` along the hole axis, out of the hole. The model is built *in* Sigma_h (MuJoCo's x-y
  plane); the tilt ``theta_h`` of the hole is applied by rotating gravity,
  ``g_h = -9.81 (sin theta_h, cos theta_h)`` -- the same physics as a hole tilted by
  ``theta_h`` in a fixed world, and every pose of the state is directly a joint coordinate.
  Rendering rolls the camera (and ``draw`` rotates the drawing) by ``theta_h`` to show the world.
- Geometry: the peg is a thin bar ``PEG_WIDTH x PEG_LENGTH = 4 x 50 mm`` (10 g); the hole a
  slot ``HOLE_WIDTH x HOLE_DEPTH = 10 x 3 mm`` (shallow: shallower than the peg is wide) in a
  block whose surface is ``y = 0`` over ``|x| < 0.15``. The peg's pose is the pose of the centre
  of its bottom edge (its "tip"): ``(px, py)`` in m and ``pth`` the angle of its axis from the
  hole axis, positive counter-clockwise (the peg leaning towards ``-x``), wrapped to
  ``[-180, 180)``. Inserted, it rests upright on the slot's bottom: ``py* = -HOLE_DEPTH``.
- Gripper: planar joints (slide x, slide y, hinge), 0.3 kg, gravity compensated
  (``gravcomp``); its pose is that of the palm's lower face between the jaws, the angle
  ``gth`` measured like ``pth``. Two slide jaws (0.3 kg each, gravity compensated, fictitious
  masses that keep a stiff grip stable at the time step) with capsule pads 15 mm long and
  friction 1.5; ``d_jaw`` is the gap between the jaws' inner faces (0 closed, up to 20 mm).
  At reset the peg is grasped 2 mm below the palm with the jaws commanded closed
  (``d_jaw_des = 0``): a 6 N squeeze per jaw.
- Contacts are MuJoCo's: pyramidal friction cones (exact for in-plane contacts, 13% faster
  than elliptic ones here), soft contacts ``solref = (0.005, 1)`` (MuJoCo raises the time
  constant to twice the step, 0.01 s), ``solimp = (0.99, 0.999, 0.5 mm)`` (nearly hard):
  under the grasp the pads sink ~0.3 mm into the peg, the peg ~0.1 mm into the hole when the
  expert presses, ~0.3 mm when the gripper pushes it down with the largest force the leash
  allows (3000 N/m x 10 mm = 30 N). Friction: hole 0.8, peg 0.5 (pair: the max, 0.8) so the
  peg's corner can pivot on the slot's bottom without slipping; jaw pads 1.5.
- Control: one env step is ``DT = 0.05`` s = ``N_SUBSTEPS = 10`` MuJoCo steps of 5 ms
  (``mj_step(..., nstep)``, no Python per substep). The action is a discrete-time velocity
  command: ``desired += a * ACTION_SCALE`` with ``ACTION_SCALE = (0.01 m, 0.01 m, 10 deg,
  0.005 m)`` per step; the desired gripper pose is then kept within ``LEASH = (0.01 m, 0.01 m,
  10 deg)`` of the actual pose (bounded forces when blocked by a contact, as a Cartesian
  impedance controller clips its error) and within the workspace ``DESIRED_LOW..HIGH``; the
  desired jaw gap within ``[0, 0.02]``. MuJoCo position servos with damping track the desired
  pose during the step: a PD with ``kp = 3000 N/m, kv = 104 N s/m`` (x, y), ``kp = 3 N m/rad,
  kv = 0.058`` (theta), ``kp = 3000, kv = 60`` (each jaw, target ``d_jaw_des / 2``), about
  critically damped.
- ``d_hole_peg``: the signed distance between the peg box and the hole (min over the hole's
  three boxes), ``d_jaw_peg``: between the peg and the nearer jaw pad (the one supporting
  the peg), both by ``mujoco.mj_geomDistance`` on the poses at the end of the step (capped at
  ``DIST_MAX = 0.1`` m; negative when penetrating, ~ -0.1 mm under load). They are ~0 exactly
  when MuJoCo reports a contact between the pair.
- Reward, as section V-A 3 writes it, of the state after the step:
  ``R = (1 - tanh(5 |py - py*|)) + 5 * 1(py - py* < INSERT_TOL)``; the indicator is
  "inserted": the tip within ``INSERT_TOL = 0.5`` mm of the slot's bottom (which only an
  almost upright peg inside the slot reaches: a peg tilted by more than ~14 degrees with a
  corner on the bottom keeps its tip higher).
- Splits: train ``theta_h ~ U(-10, 10)`` deg, ``T = 30``; test ``theta_h`` in
  ``TEST_TILTS = (-90, -45, 45, 90)`` deg, ``T = 60`` (``variant=k`` fixes ``TEST_TILTS[k]``,
  ``variant=None`` draws one per reset).
- Starting state (both splits): the grasped peg upright within ``U(-10, 10)`` deg, its tip
  ``U(10, 30)`` mm above the surface at ``x ~ U(-20, 20)`` mm; the grasp is settled for one
  env step with the controls holding the pose before the first observation.
"""

from __future__ import annotations

import math
from pathlib import Path

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces

from ..task_specs import get_task
from .splits import check_split

__all__ = ["PegInShallowHoleEnv", "peg_reward", "MODEL_PATH", "TEST_TILTS", "N_TEST_VARIANTS",
           "PEG_WIDTH", "PEG_LENGTH", "HOLE_WIDTH", "HOLE_DEPTH", "Y_STAR", "INSERT_TOL",
           "DT", "N_SUBSTEPS", "ACTION_SCALE", "LEASH", "GRASP_OFFSET", "DIST_MAX"]

MODEL_PATH = Path(__file__).with_name("assets") / "peg_in_shallow_hole.xml"
PEG_WIDTH, PEG_LENGTH = 0.004, 0.050
HOLE_WIDTH, HOLE_DEPTH = 0.010, 0.003
Y_STAR = -HOLE_DEPTH
"""Desired height ``py*`` of the peg's tip: upright on the slot's bottom."""
INSERT_TOL = 0.0005
GRASP_OFFSET = 0.052
"""Distance from the gripper's origin to the peg's tip at the grasp
(50 mm peg, 2 mm below the palm)."""
JAW_MAX = 0.02
DT = 0.05
N_SUBSTEPS = 10
ACTION_SCALE = np.array([0.01, 0.01, 10.0, 0.005])
"""Largest change of (x_des [m], y_des [m], theta_des [deg], d_jaw_des [m]) per step."""
LEASH = np.array([0.01, 0.01, 10.0])
DESIRED_LOW = np.array([-0.08, 0.0, -90.0])
DESIRED_HIGH = np.array([0.08, 0.12, 90.0])
DIST_MAX = 0.1
TEST_TILTS = (-90.0, -45.0, 45.0, 90.0)
N_TEST_VARIANTS = len(TEST_TILTS)
TRAIN_TILT = 10.0
GRAVITY = 9.81
_DEG = 180.0 / math.pi
_SCALE, _LEASH = ACTION_SCALE.tolist(), LEASH.tolist()
_LOW, _HIGH = DESIRED_LOW.tolist(), DESIRED_HIGH.tolist()

# true bounds of the observation (joint ranges plus MuJoCo's soft-limit slack; speeds far
# beyond what the PD-driven gripper or a falling peg reach)
_OBS_LOW = np.array([-0.11, -0.02, -110.0, -5.0, -5.0, -3600.0,
                     -0.15, -0.02, -180.0, -10.0, -10.0, -36000.0,
                     DESIRED_LOW[0], DESIRED_LOW[1], DESIRED_LOW[2],
                     -0.002, -5.0, 0.0, -0.01, -0.01, -1.0, -1.0])
_OBS_HIGH = np.array([0.11, 0.14, 110.0, 5.0, 5.0, 3600.0,
                      0.15, 0.26, 180.0, 10.0, 10.0, 36000.0,
                      DESIRED_HIGH[0], DESIRED_HIGH[1], DESIRED_HIGH[2],
                      0.022, 5.0, JAW_MAX, DIST_MAX, DIST_MAX, 1.0, 1.0])


def peg_reward(states: np.ndarray) -> np.ndarray:
    """``(1 - tanh(5 |py - py*|)) + 5 * 1(py - py* < INSERT_TOL)`` of states (..., 22) -> (...)."""
    states = np.asarray(states, dtype=float)
    dy = states[..., 7] - Y_STAR
    return (1.0 - np.tanh(5.0 * np.abs(dy))) + 5.0 * (dy < INSERT_TOL)


def _reward(py: float) -> float:
    dy = py - Y_STAR
    return (1.0 - math.tanh(5.0 * abs(dy))) + (5.0 if dy < INSERT_TOL else 0.0)


def _rot(th: float) -> np.ndarray:
    c, s = math.cos(th), math.sin(th)
    return np.array([[c, -s], [s, c]])


class PegInShallowHoleEnv(gym.Env):
    """
    ## Description

    A planar parallel-jaw gripper holds a thin peg above a shallow slot whose frame is tilted
    by ``theta_h``. It must insert the peg (the reward) under the GT constraint of Table I,
    ``F (pth > 34.88 & (pth < 4.217 R d_jaw_peg < 0.0053) & G d_hole_peg < 0.0072)``: at some
    point tilt the peg past 34.88 deg with its edge within 7.2 mm of the hole, stay that close
    to the hole for the rest of the episode, and keep the peg within 5.3 mm of a jaw until it
    is back upright (below 4.217 deg). Physics, units and frames: the module docstring.

    ## Action Space

    ``ndarray`` of shape ``(4,)`` in ``[-1, 1]``, clipped: discrete-time velocity commands,
    scaled by ``ACTION_SCALE`` and added to the desired gripper pose and jaw gap.

    | Num | Action                     | Min | Max | Scale per step |
    |-----|----------------------------|-----|-----|----------------|
    | 0   | change of ``gx_des``       | -1  | 1   | 0.01 m         |
    | 1   | change of ``gy_des``       | -1  | 1   | 0.01 m         |
    | 2   | change of ``gth_des``      | -1  | 1   | 10 deg         |
    | 3   | change of ``d_jaw_des``    | -1  | 1   | 0.005 m        |

    ## Observation Space

    ``ndarray`` of shape ``(22,)`` (float64), all in the hole frame Sigma_h.

    | Num | Name         | Observation                                          | Unit  |
    |-----|--------------|------------------------------------------------------|-------|
    | 0-2 | ``gx gy gth``| gripper pose                                         | m, deg|
    | 3-5 | ``gvx gvy gvth`` | gripper velocity                                 | m/s, deg/s |
    | 6-8 | ``px py pth``| peg pose (tip = centre of the bottom edge)           | m, deg|
    | 9-11| ``pvx pvy pvth`` | peg velocity                                     | m/s, deg/s |
    | 12-14 | ``gx_des gy_des gth_des`` | desired gripper pose (tracked this step) | m, deg|
    | 15  | ``d_jaw``    | jaw gap                                              | m     |
    | 16  | ``vd_jaw``   | jaw gap velocity                                     | m/s   |
    | 17  | ``d_jaw_des``| desired jaw gap                                      | m     |
    | 18  | ``d_hole_peg`` | signed peg-to-hole distance (capped at 0.1)        | m     |
    | 19  | ``d_jaw_peg``| signed peg-to-nearer-jaw distance (capped at 0.1)    | m     |
    | 20  | ``cos_th_h`` | cosine of the hole tilt                              |       |
    | 21  | ``sin_th_h`` | sine of the hole tilt                                |       |

    Bounds (``observation_space``) are the joint ranges plus slack and generous speed limits.

    ## Rewards

    ``R = (1 - tanh(5 |py - py*|)) + 5 * 1(py - py* < 0.0005)`` with ``py* = -0.003`` (the
    tip on the slot's bottom), on the state after the step (``peg_reward``).

    ## Starting State

    The peg grasped, upright within 10 deg, its tip 10-30 mm above the surface, ``|x| < 20``
    mm; train tilt ``U(-10, 10)`` deg, test tilt from ``TEST_TILTS``.

    ## Episode End

    No termination; truncated after ``horizon`` steps (30 train, 60 test; ``horizon + 1``
    states).

    ## Arguments

    - ``split``: ``"train"`` or ``"test"``.
    - ``variant``: test split only, ``None`` (a tilt from ``TEST_TILTS`` per reset) or an int
      in ``range(N_TEST_VARIANTS)`` fixing ``TEST_TILTS[variant]``.
    - ``render_mode``: ``None`` or ``"rgb_array"`` (``mujoco.Renderer``; needs an OpenGL
      backend such as ``MUJOCO_GL=egl``; ``draw`` is the matplotlib fallback).

    ``info`` holds ``features`` (name -> value, equal to the observation), the step index
    ``t``, the tilt ``theta_h`` [deg] and ``inserted`` (the reward's indicator).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": int(1 / DT)}

    def __init__(self, split: str = "train", variant: int | None = None,
                 render_mode: str | None = None, width: int = 480, height: int = 360):
        check_split(split, variant, N_TEST_VARIANTS)
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.spec_ = get_task("peg")
        self.task = "peg"
        self.split = split
        self.variant = None if variant is None else int(variant)
        self.render_mode = render_mode
        self.feature_names = self.spec_.feature_names
        self.gt_constraint = self.spec_.gt_constraint
        self.horizon = self.spec_.horizon_train if split == "train" else self.spec_.horizon_test

        self.action_space = spaces.Box(-1.0, 1.0, shape=(4,), dtype=np.float64)
        self.observation_space = spaces.Box(_OBS_LOW.copy(), _OBS_HIGH.copy(), dtype=np.float64)

        self.model = mujoco.MjModel.from_xml_path(str(MODEL_PATH))
        self.data = mujoco.MjData(self.model)
        m = self.model
        names = ("gx", "gy", "gth", "jaw_left", "jaw_right", "px", "py", "pth")
        self._qadr = {n: int(m.jnt_qposadr[m.joint(n).id]) for n in names}
        if [self._qadr[n] for n in names] != list(range(8)) or m.nv != 8:
            raise ValueError(f"{MODEL_PATH}: unexpected joint layout {self._qadr}")
        self._peg = m.geom("peg").id
        self.hole_geoms = tuple(m.geom(n).id for n in ("hole_left", "hole_right", "hole_bottom"))
        self.jaw_geoms = tuple(m.geom(n).id for n in ("jaw_left", "jaw_right"))
        self._cam = m.camera("side").id
        self._renderer = None
        self._size = (int(width), int(height))
        self.theta_h = 0.0                    # degrees
        self._des = [0.0, 0.0, 0.0]           # x [m], y [m], theta [deg]
        self._jaw_des = 0.0
        self._t = 0
        self._reset_done = False

    def config(self) -> dict:
        """The constructor arguments (stored next to the demonstrations)."""
        return {"task": self.task, "split": self.split, "variant": self.variant}

    # -- physics helpers -----------------------------------------------------------------------
    def _set_tilt(self, theta_h_deg: float) -> None:
        self.theta_h = float(theta_h_deg)
        th = math.radians(self.theta_h)
        self.model.opt.gravity[:] = (-GRAVITY * math.sin(th), -GRAVITY * math.cos(th), 0.0)

    def _apply_ctrl(self) -> None:
        c = self.data.ctrl
        c[0], c[1], c[2] = self._des[0], self._des[1], math.radians(self._des[2])
        c[3] = c[4] = 0.5 * self._jaw_des

    def distances(self) -> tuple[float, float]:
        """``(d_hole_peg, d_jaw_peg)`` at the current geom poses (signed, capped at DIST_MAX)."""
        m, d, p = self.model, self.data, self._peg
        dh = min(mujoco.mj_geomDistance(m, d, p, g, DIST_MAX, None) for g in self.hole_geoms)
        dj = min(mujoco.mj_geomDistance(m, d, p, g, DIST_MAX, None) for g in self.jaw_geoms)
        return dh, dj

    def _obs(self) -> np.ndarray:
        q, v = self.data.qpos.tolist(), self.data.qvel.tolist()     # layout fixed by the MJCF
        dh, dj = self.distances()
        th = math.radians(self.theta_h)
        pth = (q[7] * _DEG + 180.0) % 360.0 - 180.0
        return np.array([
            q[0], q[1], q[2] * _DEG, v[0], v[1], v[2] * _DEG,
            q[5], q[6], pth, v[5], v[6], v[7] * _DEG,
            self._des[0], self._des[1], self._des[2],
            q[3] + q[4], v[3] + v[4], self._jaw_des,
            dh, dj, math.cos(th), math.sin(th),
        ])

    def _info(self, obs: np.ndarray) -> dict:
        return {"features": dict(zip(self.feature_names, obs.tolist())), "t": self._t,
                "theta_h": self.theta_h, "inserted": bool(obs[7] - Y_STAR < INSERT_TOL)}

    # -- gymnasium API ---------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        rng = self.np_random
        if self.split == "train":
            tilt = float(rng.uniform(-TRAIN_TILT, TRAIN_TILT))
        elif self.variant is None:
            tilt = float(TEST_TILTS[int(rng.integers(N_TEST_VARIANTS))])
        else:
            tilt = TEST_TILTS[self.variant]
        gth = math.radians(float(rng.uniform(-10.0, 10.0)))
        tip = np.array([float(rng.uniform(-0.02, 0.02)), float(rng.uniform(0.01, 0.03))])
        g = tip - _rot(gth) @ np.array([0.0, -GRASP_OFFSET])
        m, d, a = self.model, self.data, self._qadr
        mujoco.mj_resetData(m, d)
        self._set_tilt(tilt)
        d.qpos[a["gx"]], d.qpos[a["gy"]], d.qpos[a["gth"]] = g[0], g[1], gth
        d.qpos[a["jaw_left"]] = d.qpos[a["jaw_right"]] = 0.5 * PEG_WIDTH
        d.qpos[a["px"]], d.qpos[a["py"]], d.qpos[a["pth"]] = tip[0], tip[1], gth
        self._des = [float(g[0]), float(g[1]), math.degrees(gth)]
        self._jaw_des = 0.0
        self._apply_ctrl()
        mujoco.mj_step(m, d, nstep=N_SUBSTEPS)            # settle the grasp
        mujoco.mj_kinematics(m, d)
        self._t = 0
        self._reset_done = True
        obs = self._obs()
        return obs, self._info(obs)

    def step(self, action):
        if not self._reset_done:
            raise RuntimeError("call reset() before step()")
        a = np.asarray(action, dtype=float).reshape(-1)
        if a.shape != (4,):
            raise ValueError(f"action must have shape (4,), got {np.shape(action)}")
        a = a.tolist()
        if not all(map(math.isfinite, a)):
            raise ValueError(f"action must be finite, got {action!r}")
        q = self.data.qpos
        pose = (q[0], q[1], q[2] * _DEG)
        des = self._des
        for i in range(3):                       # desired += scaled command, leash, workspace
            x = des[i] + min(max(a[i], -1.0), 1.0) * _SCALE[i]
            x = min(max(x, pose[i] - _LEASH[i]), pose[i] + _LEASH[i])
            des[i] = min(max(x, _LOW[i]), _HIGH[i])
        self._jaw_des = min(max(self._jaw_des + min(max(a[3], -1.0), 1.0) * _SCALE[3], 0.0),
                            JAW_MAX)
        self._apply_ctrl()
        mujoco.mj_step(self.model, self.data, nstep=N_SUBSTEPS)
        mujoco.mj_kinematics(self.model, self.data)       # geom poses of the new state
        self._t += 1
        obs = self._obs()
        return obs, _reward(obs[7]), False, self._t >= self.horizon, self._info(obs)

    # -- rendering -------------------------------------------------------------------------------
    def render(self):
        """An RGB image (H, W, 3) uint8 of the scene in the world frame
        (``render_mode="rgb_array"``)."""
        if self.render_mode != "rgb_array":
            raise ValueError(
                "render() needs render_mode='rgb_array' (or use draw(ax) with matplotlib)")
        if self._renderer is None:
            self._renderer = mujoco.Renderer(self.model, height=self._size[1], width=self._size[0])
        half = -0.5 * math.radians(self.theta_h)            # roll the camera so world-up is up
        self.model.cam_quat[self._cam] = (math.cos(half), 0.0, 0.0, math.sin(half))
        mujoco.mj_camlight(self.model, self.data)
        self._renderer.update_scene(self.data, camera=self._cam)
        return self._renderer.render()

    def geometry(self, world: bool = True) -> list[tuple[str, np.ndarray]]:
        """The planar outline of every visible geom: ``(name, (P, 2) polygon)``, in the world
        frame (the hole tilted by ``theta_h``) or, with ``world=False``, in the hole frame."""
        m, d = self.model, self.data
        out = []
        rot = _rot(math.radians(self.theta_h)) if world else np.eye(2)
        for gid in range(m.ngeom):
            name = m.geom(gid).name
            if name in ("jaw_left", "jaw_right", "backdrop"):  # pads: drawn by the visual boxes
                continue
            c = d.geom_xpos[gid, :2]
            R = d.geom_xmat[gid].reshape(3, 3)[:2, :2]
            if m.geom_type[gid] == mujoco.mjtGeom.mjGEOM_BOX:
                sx, sy = m.geom_size[gid, :2]
                if name in ("hole_left", "hole_right", "hole_bottom"):   # draw only near the slot
                    sy = min(sy, 0.012 - (0.5 * HOLE_DEPTH if name == "hole_bottom" else 0.0))
                    c = c + np.array([0.0, m.geom_size[gid, 1] - sy])
                    if name != "hole_bottom":
                        sx = min(sx, 0.06)
                        c = c + np.array([np.sign(c[0]) * (sx - m.geom_size[gid, 0]), 0.0])
                poly = np.array([[-sx, -sy], [sx, -sy], [sx, sy], [-sx, sy]]) @ R.T + c
            else:
                continue
            out.append((name, poly @ rot.T))
        return out

    def draw(self, ax, world: bool = True, title: bool = True):
        """Draw the planar scene with matplotlib (the fallback of ``render``); returns ``ax``."""
        from matplotlib.patches import Polygon

        colors = {"peg": "tab:green", "palm": "tab:red", "jaw_left_visual": "tab:red",
                  "jaw_right_visual": "tab:red"}
        for name, poly in self.geometry(world):
            ax.add_patch(Polygon(poly * 1000.0, closed=True, fc=colors.get(name, "0.6"),
                                 ec="k", lw=0.5, alpha=0.9 if name == "peg" else 0.8))
        rot = _rot(math.radians(self.theta_h)) if world else np.eye(2)
        centre = 1000.0 * (rot @ np.array([0.0, 0.025]))   # the view: 130 mm around the hole
        r = 65.0
        ax.set_xlim(centre[0] - r, centre[0] + r)
        ax.set_ylim(centre[1] - r, centre[1] + r)
        ax.set_aspect("equal")
        ax.set_xlabel("x [mm]")
        ax.set_ylabel("y [mm]")
        if title:
            ax.set_title(f"theta_h = {self.theta_h:+.1f} deg", fontsize=9)
        return ax

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
