"""Feature curves with their thresholds, and the wiping and peg scenes (matplotlib).

Every threshold drawn here is read from the formula it belongs to
(``ilcl_lite.logic.atom_thresholds``), never typed: a figure of Table I's peg constraint draws
34.88 deg because ``phi`` says so.

- ``draw_thresholds(ax, phi, feature, names)``, ``draw_feature_curves(phi, states, ...)``:
  features over time with their thresholds, and the prefix robustness;
- ``wiping_layout``, ``draw_wiping``, ``draw_wiping_signals``: the wiping scene (ground, A, B,
  A's window of the GT release) and its force / position signals;
- ``can_render``, ``draw_peg``, ``draw_peg_replay``, ``peg_recording``: the peg scene (MuJoCo
  image or planar outline) and a replay's frames for ``log_trajectories``;
- ``recording_scene(task, seeds, states)``: the scene keywords of ``log_trajectories`` for a
  navigation or wiping batch.
"""

from __future__ import annotations

from typing import Callable, Sequence

import gymnasium as gym
import matplotlib.pyplot as plt
import numpy as np

from ..logic import Formula, atom_thresholds, prefix_robustness
from ..task_specs import get_task

__all__ = ["draw_thresholds", "draw_feature_curves",
           "wiping_layout", "draw_wiping", "draw_wiping_signals", "can_render", "draw_peg",
           "draw_peg_replay", "peg_recording", "recording_scene"]

THRESHOLD_STYLES = (("r", "--"), ("orange", ":"), ("purple", "-."), ("brown", "--"))
MARKER_RADIUS = 0.02          # drawn size of A and B in a wiping recording (not a threshold)
PEG_SCALARS = {"pth_deg": ("pth", 1.0), "d_hole_peg_mm": ("d_hole_peg", 1e3),
               "d_jaw_peg_mm": ("d_jaw_peg", 1e3)}


def draw_thresholds(ax, phi: Formula, feature: str, names: Sequence[str] | None = None, *,
                    scale: float = 1.0, unit: str = "", lw: float = 1.0) -> list:
    """A horizontal line on ``ax`` at each threshold ``phi`` puts on ``feature`` (times
    ``scale``), labelled ``feature op theta unit``; returns the lines (a ValueError when
    ``phi`` has no atom on ``feature``)."""
    pairs = atom_thresholds(phi, names).get(feature)
    if not pairs:
        raise ValueError(f"phi has no atom on feature {feature!r}")
    lines = []
    for k, (op, theta) in enumerate(pairs):
        color, ls = THRESHOLD_STYLES[k % len(THRESHOLD_STYLES)]
        label = f"{feature} {op} {theta * scale:.4g}" + (f" {unit}" if unit else "")
        lines.append(ax.axhline(theta * scale, color=color, ls=ls, lw=lw, label=label))
    return lines


def draw_feature_curves(phi: Formula, states: Sequence, labels: Sequence[str],
                        features: Sequence[str], names: Sequence[str], *,
                        scale: dict | None = None, unit: dict | None = None,
                        ylim: dict | None = None, title: str | None = None):
    """One panel per feature of ``features`` over t for each trajectory of ``states`` (a list of
    (T+1, k)), with ``phi``'s thresholds on it, and a last panel with the prefix robustness of
    each; the first trajectory is drawn black, the others grey.  ``scale``, ``unit``, ``ylim``:
    per feature.  Returns the figure."""
    states = [np.asarray(s, dtype=float) for s in states]
    if not states or len(states) != len(labels):
        raise ValueError(f"need one label per trajectory, got {len(states)} trajectories and "
                         f"{len(labels)} labels")
    names = list(names)
    for s in states:
        if s.ndim != 2 or s.shape[1] != len(names):
            raise ValueError(f"each trajectory must be (T+1, {len(names)}), got {s.shape}")
    missing = [f for f in features if f not in names]
    if missing:
        raise ValueError(f"features {missing} are not in names")
    scale, unit, ylim = scale or {}, unit or {}, ylim or {}
    fig, axes = plt.subplots(1, len(features) + 1, figsize=(4.25 * (len(features) + 1), 3.2))
    for j, (s, lab) in enumerate(zip(states, labels)):
        style = {"color": "k"} if j == 0 else {"color": "0.5"}
        t = np.arange(s.shape[0])
        for ax, f in zip(axes, features):
            ax.plot(t, scale.get(f, 1.0) * s[:, names.index(f)], ".-", label=lab, **style)
        axes[-1].plot(t, prefix_robustness(phi, s), ".-", label=lab, **style)
    for ax, f in zip(axes, features):
        if f in atom_thresholds(phi, names):
            draw_thresholds(ax, phi, f, names, scale=scale.get(f, 1.0), unit=unit.get(f, ""))
        ax.set_ylabel(f"{f}{f' [{unit[f]}]' if f in unit else ''}")
        if f in ylim:
            ax.set_ylim(*ylim[f])
    axes[-1].axhline(0, color="r", lw=0.8)
    axes[-1].set_ylabel("robustness of s_0..s_t")
    for ax in axes:
        ax.set_xlabel("t")
        ax.legend(fontsize=7)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


# -- wiping ----------------------------------------------------------------------------------
def _wiping_env(split: str, variant: int | None):
    kw = {"split": split, **({} if variant is None else {"variant": variant})}
    return gym.make(get_task("wiping").env_id, **kw)


def wiping_layout(seed: int, *, split: str = "train", variant: int | None = None):
    """``(A (2,), B (2,), ground (P, 2))`` of the wiping env reset with ``seed``."""
    env = _wiping_env(split, variant)
    env.reset(seed=int(seed))
    u = env.unwrapped
    out = np.array(u.A, dtype=float), np.array(u.B, dtype=float), u.ground_polyline()
    env.close()
    return out


def _window(phi: Formula | None) -> tuple[float, float] | None:
    """The interval ``lo < Ax < hi`` of the wiping GT's release (None without both atoms)."""
    if phi is None:
        return None
    names = get_task("wiping").feature_names
    pairs = dict(atom_thresholds(phi, names).get("Ax", []))
    return (pairs[">"], pairs["<"]) if {"<", ">"} <= set(pairs) else None


def _wiping_batch(seeds, states) -> np.ndarray:
    states = np.asarray(states, dtype=float)
    states = states[None] if states.ndim == 2 else states
    k = len(get_task("wiping").feature_names)
    if states.ndim != 3 or states.shape[2] != k:
        raise ValueError(f"states must be (N, T+1, {k}), got {states.shape}")
    if len(seeds) != len(states):
        raise ValueError(f"need one seed per trajectory, got {len(seeds)} seeds and "
                         f"{len(states)} trajectories")
    return states


def draw_wiping(ax, seeds: Sequence[int], states, *, phi: Formula | None = None,
                split: str = "train", variant: int | None = None, title: str | None = None):
    """The ground, and for each trajectory of ``states`` (N, T+1, 9) (reset seed ``seeds[i]``)
    the roller centre's path in world coordinates with its A (green) and B (red); with ``phi``
    the window ``lo < Ax < hi`` its release asks for, as a green band around each A."""
    states = _wiping_batch(seeds, states)
    window = _window(phi)
    for i, (seed, s) in enumerate(zip(seeds, states)):
        a, b, ground = wiping_layout(seed, split=split, variant=variant)
        if i == 0:
            ax.plot(ground[:, 0], ground[:, 1], color="saddlebrown", lw=2, label="ground")
        xy = s[:, :2] + a
        ax.plot(xy[:, 0], xy[:, 1], ".-", lw=1, ms=3)
        if window is not None:
            ax.axvspan(a[0] + window[0], a[0] + window[1], color="tab:green", alpha=0.08,
                       label=f"{window[0]:g} < Ax < {window[1]:g}" if i == 0 else None)
        ax.plot(*a, "o", color="tab:green", ms=8, label="A" if i == 0 else None)
        ax.plot(*b, "o", color="tab:red", ms=8, label="B" if i == 0 else None)
    ax.set_ylim(-0.05, 0.6)
    ax.set_title(title or f"{len(states)} trajectories (roller centre); A green, B red",
                 fontsize=9)
    return ax


def draw_wiping_signals(ax, states: Sequence, labels: Sequence[str], phi: Formula):
    """The contact force ``f_c`` of each trajectory (a list of (T+1, 9); the first black, the
    others grey) with ``phi``'s force thresholds, and on a twin axis (green) the position
    ``Ax`` relative to A with ``phi``'s window on it.  Returns ``(ax, twin)``."""
    names = list(get_task("wiping").feature_names)
    states = [np.asarray(s, dtype=float) for s in states]
    if not states or len(states) != len(labels):
        raise ValueError(f"need one label per trajectory, got {len(states)} trajectories and "
                         f"{len(labels)} labels")
    for s in states:
        if s.ndim != 2 or s.shape[1] != len(names):
            raise ValueError(f"each trajectory must be (T+1, {len(names)}), got {s.shape}")
    fc, ax_i = names.index("f_c"), names.index("Ax")
    twin = ax.twinx()
    for j, (s, lab) in enumerate(zip(states, labels)):
        t = np.arange(s.shape[0])
        ax.plot(t, s[:, fc], ".-", color="k" if j == 0 else "0.5", label=lab)
        twin.plot(t, s[:, ax_i], color="tab:green", lw=0.8, ls="-" if j == 0 else ":")
    draw_thresholds(ax, phi, "f_c", names, unit="N")
    for line in draw_thresholds(twin, phi, "Ax", names, lw=0.8):
        line.set_color("tab:green")
    twin.set_ylabel("Ax (green; solid: first trajectory)", color="tab:green")
    ax.set_xlabel("t")
    ax.set_ylabel("contact force f_c [N]")
    ax.legend(fontsize=7, loc="center right")
    return ax, twin


# -- peg-in-shallow-hole ---------------------------------------------------------------------
def can_render(env) -> tuple[bool, str]:
    """Whether ``env`` (made with ``render_mode="rgb_array"``) renders a non-blank offscreen
    image after ``reset(seed=0)``, and why not (``""`` when it does)."""
    try:
        env.reset(seed=0)
        ok = bool(np.asarray(env.render()).std() > 0)
        return ok, "" if ok else "a blank image"
    except Exception as exc:  # no EGL / OSMesa: the caller falls back to matplotlib
        return False, f"{type(exc).__name__}: {exc}"


def draw_peg(ax, env, title: str | None = None, *, render: bool = False):
    """The peg scene of ``env`` now: its MuJoCo image with ``render``, else the planar outline
    (``env.unwrapped.draw``); titled ``title`` or the hole's tilt.  Returns ``ax``."""
    if render:
        ax.imshow(env.render())
        ax.set_xticks([])
        ax.set_yticks([])
    else:
        env.unwrapped.draw(ax, title=False)
    ax.set_title(title or f"theta_h = {env.unwrapped.theta_h:+.0f} deg", fontsize=9)
    return ax


def _peg_title(t: int, obs: np.ndarray) -> str:
    idx = get_task("peg").feature_names.index("pth")
    return f"t={t}  pth={obs[idx]:.0f}"


def draw_peg_replay(axes, env, seed: int, actions, times: Sequence[int], *,
                    render: bool = False,
                    title: Callable[[int, np.ndarray], str] | None = None) -> np.ndarray:
    """Replay ``actions`` (T, 4) from ``env.reset(seed=seed)`` and draw the scene at each step
    of ``times`` (0..T, one per axis of ``axes``), titled ``title(t, obs)``; returns the
    states (T+1, k)."""
    actions = np.asarray(actions, dtype=float)
    times = [int(t) for t in times]
    axes = list(np.ravel(axes))
    if actions.ndim != 2:
        raise ValueError(f"actions must be (T, action_dim), got {actions.shape}")
    if len(axes) != len(times):
        raise ValueError(f"need one axis per time, got {len(axes)} axes and {len(times)} times")
    if any(t < 0 or t > len(actions) for t in times):
        raise ValueError(f"times must lie in [0, {len(actions)}], got {times}")
    title = title or _peg_title
    obs, _ = env.reset(seed=int(seed))
    states = [obs]
    for t in range(len(actions) + 1):
        for ax, when in zip(axes, times):
            if when == t:
                draw_peg(ax, env, title(t, obs), render=render)
        if t < len(actions):
            obs, *_ = env.step(actions[t])
            states.append(obs)
    return np.array(states)


def peg_recording(env, seed: int, actions: Sequence, *, render: bool = False):
    """Replay each action sequence of ``actions`` (N sequences of (T, 4)) from
    ``env.reset(seed=seed)``; returns the states (N, T+1, k) and the keywords of
    ``log_trajectories`` for them: the peg's position, its angle and both contact distances
    (``PEG_SCALARS``, mm) and per step the image (``render``) or the planar outlines (mm)."""
    actions = [np.asarray(a, dtype=float) for a in actions]
    if not actions or any(a.ndim != 2 or len(a) != len(actions[0]) for a in actions):
        raise ValueError(f"actions must be N >= 1 sequences of equal shape (T, action_dim), "
                         f"got {[a.shape for a in actions]}")
    names = list(get_task("peg").feature_names)
    states, images, outlines = [], [], []
    for acts in actions:
        obs, _ = env.reset(seed=int(seed))
        st, im, ol = [obs], [], []
        for t in range(len(acts) + 1):
            if render:
                im.append(env.render())
            else:
                ol.append([1e3 * np.vstack([p, p[:1]]) for _, p in env.unwrapped.geometry()])
            if t < len(acts):
                obs, *_ = env.step(acts[t])
                st.append(obs)
        states.append(np.array(st))
        images.append(im)
        outlines.append(ol)
    states = np.stack(states)
    kwargs = {"positions": (names.index("px"), names.index("py")),
              "scalars": {k: s * states[:, :, names.index(f)]
                          for k, (f, s) in PEG_SCALARS.items()},
              "images": np.array(images) if render else None,
              "step_lines": None if render else outlines}
    return states, kwargs


# -- recordings ------------------------------------------------------------------------------
def recording_scene(task: str, seeds: Sequence[int], states, *, split: str = "train",
                    variant: int | None = None) -> dict:
    """The scene keywords of ``log_trajectories`` for ``states`` (N, T+1, k) of ``task`` reset
    with ``seeds`` (one per trajectory): a navigation scene's ``regions``; for wiping, A and B
    as discs, the ground and A's window (the GT release's ``Ax`` interval) as ``scene_lines``,
    world ``xy`` (N, T+1, 2), the force ``f_c`` as a scalar track and a roller-sized
    ``radius``."""
    from ..envs.navigation import GREEN, RED, Regions
    from ..envs.wiping import ROLLER_RADIUS

    spec = get_task(task)
    states = np.asarray(states, dtype=float)
    if states.ndim != 3 or states.shape[2] != spec.state_dim:
        raise ValueError(f"states must be (N, T+1, {spec.state_dim}), got {states.shape}")
    if len(seeds) != len(states):
        raise ValueError(f"need one seed per trajectory, got {len(seeds)} seeds and "
                         f"{len(states)} trajectories")
    if task.startswith("navigation"):
        kw = {"split": split, **({} if variant is None else {"variant": variant})}
        env = gym.make(spec.env_id, **kw)
        regions = []
        for seed in seeds:
            env.reset(seed=int(seed))
            regions.append(env.unwrapped.regions)
        env.close()
        return {"regions": regions}
    if task != "wiping":
        raise ValueError(f"recording_scene knows navigation and wiping, got {task!r}")
    lo, hi = _window(spec.gt_formula()) or (0.0, 0.0)
    regions, lines, xy = [], [], []
    for seed, s in zip(seeds, states):
        a, b, ground = wiping_layout(seed, split=split, variant=variant)
        regions.append(Regions(centers=np.array([a, b]),
                               radii=np.array([MARKER_RADIUS, MARKER_RADIUS]),
                               colors=np.array([GREEN, RED])))
        lines.append([ground, np.array([[a[0] + lo, a[1]], [a[0] + hi, a[1]]])])
        xy.append(s[:, :2] + a)
    return {"regions": regions, "scene_lines": lines, "xy": np.stack(xy),
            "scalars": {"f_c": states[:, :, spec.feature_names.index("f_c")]},
            "radius": ROLLER_RADIUS}
