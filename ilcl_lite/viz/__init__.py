"""Figures and recordings: DFA drawings (matplotlib) and rerun logging of trajectories.

Submodules are imported on first use, so ``import ilcl_lite.viz`` pulls in neither matplotlib
nor rerun:

- ``draw_dfa(dfa, ax=None, names=None)``, ``dfa_layout(dfa)`` -- module ``automaton``;
- ``log_trajectories(path, states, phi)`` -- module ``rerun_log`` (a ``.rrd`` file to open
  with ``rerun``);
- ``draw_navigation(ax, task, scene_seed, states)``, ``draw_regions(ax, regions, task)``,
  ``gt_rings(task)`` -- module ``navigation``;
- ``draw_thresholds``, ``draw_feature_curves`` (thresholds read by ``ilcl_lite.logic``),
  the wiping scene (``wiping_layout``, ``draw_wiping``, ``draw_wiping_signals``), the peg scene
  (``can_render``, ``draw_peg``, ``draw_peg_replay``, ``peg_recording``) and
  ``recording_scene(task, seeds, states)`` -- module ``scenes``;
- ``plot_rounds(history)`` -- module ``game`` (ILCL's rounds).
"""

from __future__ import annotations

import importlib

_SCENES = ("draw_thresholds", "draw_feature_curves",
           "wiping_layout", "draw_wiping", "draw_wiping_signals", "can_render", "draw_peg",
           "draw_peg_replay", "peg_recording", "recording_scene")

__all__ = ["draw_dfa", "dfa_layout", "log_trajectories", "draw_navigation", "draw_regions",
           "gt_rings", "plot_rounds", *_SCENES]

_WHERE = {"draw_dfa": "automaton", "dfa_layout": "automaton", "log_trajectories": "rerun_log",
          "draw_navigation": "navigation", "draw_regions": "navigation",
          "gt_rings": "navigation", "plot_rounds": "game", **{n: "scenes" for n in _SCENES}}


def __getattr__(name: str):
    if name in _WHERE:
        return getattr(importlib.import_module(f".{_WHERE[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(list(globals()) + __all__)
