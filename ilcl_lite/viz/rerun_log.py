"""Log a batch of trajectories to a rerun ``.rrd`` recording (open it with ``rerun FILE.rrd``).

``log_trajectories(path, states, phi)`` writes, for each trajectory ``i`` of an (N, T, k) batch:

    trajectories/{i}/position         Points2D over the ``step`` timeline (the agent now)
    trajectories/{i}/path             LineStrips2D, static (the whole path)
    trajectories/{i}/dfa_state        Scalars over ``step``: the DFA state after reading s_t
    trajectories/{i}/robustness/{j}   Scalars over ``step``: robustness of subformula j at t
    trajectories/{i}/robustness_prefix  Scalars over ``step``: rho(s_0..s_t, phi), the verdict
                                      if the episode ended at t (``prefix_robustness``)
    formula                           TextDocument, static: phi, its subformulas, the DFA
                                      states, and each trajectory's robustness

and, when given (one entry per trajectory):

    trajectories/{i}/regions          Points2D, static: coloured discs (``regions``: objects with
                                      ``centers`` (m, 2), ``radii`` (m,), ``colors`` (m,) in
                                      RED/GREEN/BLUE, e.g. a navigation scene's ``Regions``)
    trajectories/{i}/scene            LineStrips2D, static (``scene_lines``: a list of (P, 2))
    trajectories/{i}/{name}           Scalars over ``step`` (``scalars``: name -> (N, T))
    trajectories/{i}/image            Image over ``step`` (``images``: (N, T, H, W, 3) uint8)
    trajectories/{i}/outline          LineStrips2D over ``step`` (``step_lines``: for each
                                      trajectory, for each step, a list of (P, 2) polylines)

Choices pinned here:

- Time: the integer sequence timeline ``step`` with ``t = 0 .. T-1`` for state ``s_t``.  The DFA
  track at ``t`` is ``run(states)[t + 1]``, the state after reading ``s_t`` -- what
  ``ProductEnv`` reports after reset (t = 0) and after each step.
- Subformulas are numbered in pre-order (``subformula_traces``); the series name (legend) is
  the subformula's text.  Non-finite robustness (``true``, ``false``, ``X`` at the last step)
  is logged as NaN, which rerun draws as a gap.
- Colours: a trajectory that satisfies phi is green, one that violates it red (grey without
  phi).  ``positions`` selects the two state dimensions drawn as x, y; ``xy`` (N, T, 2) draws
  other coordinates instead (e.g. world positions of relative features).
- Data is sent column-wise (``send_columns``): one call per entity, not per time step.
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

from ..logic import Formula, prefix_robustness, pretty, robustness, subformula_traces, to_dfa

__all__ = ["log_trajectories", "SATISFIED_COLOR", "VIOLATED_COLOR", "REGION_COLORS"]

SATISFIED_COLOR = (46, 160, 67)
VIOLATED_COLOR = (214, 39, 40)
NEUTRAL_COLOR = (120, 120, 120)
REGION_COLORS = ((220, 50, 50), (40, 170, 60), (40, 90, 220))      # RED, GREEN, BLUE


def _per_trajectory(value, n: int, what: str) -> list:
    if value is None:
        return [None] * n
    value = list(value)
    if len(value) != n:
        raise ValueError(f"{what} needs one entry per trajectory ({n}), got {len(value)}")
    return value


def _as_batch(states) -> np.ndarray:
    array = np.asarray(states)
    if array.dtype == object or not (np.issubdtype(array.dtype, np.floating)
                                     or np.issubdtype(array.dtype, np.integer)):
        raise TypeError(f"states must be a real numeric array, got dtype {array.dtype}")
    if array.ndim == 2:
        array = array[None]
    if array.ndim != 3 or array.shape[1] < 1:
        raise ValueError(f"states must have shape (T, k) or (N, T, k) with T >= 1, got "
                         f"{np.shape(states)}")
    return array.astype(np.float64, copy=False)


def log_trajectories(path, states, phi: Formula | None = None, *,
                     positions: tuple[int, int] = (0, 1),
                     names: Sequence[str] | None = None,
                     application_id: str = "ilcl_lite",
                     recording_id: str | None = None,
                     radius: float = 0.01,
                     xy=None, regions=None, scene_lines=None,
                     scalars: dict | None = None, images=None, step_lines=None) -> Path:
    """Write ``states`` (T, k) or (N, T, k) to the rerun recording ``path`` and return it.

    With ``phi``: the DFA state track, one robustness track per subformula, the prefix
    robustness and the satisfied/violated colouring.  ``names`` are the feature names used to
    print formulas.  ``xy``, ``regions``, ``scene_lines``, ``scalars``, ``images`` and
    ``step_lines`` add the scene and extra tracks of the module docstring.
    """
    import rerun as rr

    batch = _as_batch(states)
    n, t, k = batch.shape
    if len(positions) != 2 or not all(0 <= int(p) < k for p in positions):
        raise ValueError(f"positions must be two state indices in [0, {k}), got {positions}")
    if phi is not None and not isinstance(phi, Formula):
        raise TypeError(f"phi must be a Formula, got {type(phi).__name__}")
    if xy is None:
        xy = batch[:, :, [int(positions[0]), int(positions[1])]]
    else:
        xy = np.asarray(xy, dtype=np.float64)
        xy = xy[None] if xy.ndim == 2 else xy
        if xy.shape != (n, t, 2):
            raise ValueError(f"xy must have shape {(n, t, 2)}, got {xy.shape}")
    regions = _per_trajectory(regions, n, "regions")
    scene_lines = _per_trajectory(scene_lines, n, "scene_lines")
    step_lines = _per_trajectory(step_lines, n, "step_lines")
    tracks = {}
    for name, values in (scalars or {}).items():
        values = np.asarray(values, dtype=np.float64)
        values = values[None] if values.ndim == 1 else values
        if values.shape != (n, t):
            raise ValueError(f"scalars[{name!r}] must have shape {(n, t)}, got {values.shape}")
        tracks[str(name)] = values
    if images is not None:
        images = np.asarray(images)
        if images.ndim == 4:
            images = images[None]
        if images.ndim != 5 or images.shape[:2] != (n, t) or images.shape[-1] not in (3, 4):
            raise ValueError(f"images must have shape ({n}, {t}, H, W, 3), got {images.shape}")
    for i, lines in enumerate(step_lines):
        if lines is not None and len(lines) != t:
            raise ValueError(f"step_lines[{i}] needs one entry per step ({t}), got {len(lines)}")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)

    rec = rr.RecordingStream(application_id, recording_id=recording_id)
    rec.save(path)
    steps = [rr.TimeColumn("step", sequence=np.arange(t))]

    if phi is not None:
        dfa = to_dfa(phi)
        q = dfa.run(batch)[:, 1:]                                       # after reading s_t
        rho = np.atleast_1d(robustness(phi, batch))
        sub = subformula_traces(phi, batch)                             # [(node, (N, T))]
        prefix = np.atleast_2d(prefix_robustness(phi, batch))           # (N, T)
        colors = [SATISFIED_COLOR if r > 0 else VIOLATED_COLOR for r in rho]
    else:
        colors = [NEUTRAL_COLOR] * n

    for i in range(n):
        base = f"trajectories/{i}"
        rec.send_columns(f"{base}/position", indexes=steps,
                         columns=rr.Points2D.columns(positions=xy[i], radii=np.full(t, radius),
                                                     colors=np.tile(colors[i], (t, 1))))
        rec.log(f"{base}/path", rr.LineStrips2D([xy[i]], colors=[colors[i]]), static=True)
        if regions[i] is not None:
            reg = regions[i]
            rec.log(f"{base}/regions", rr.Points2D(
                np.asarray(reg.centers), radii=np.asarray(reg.radii),
                colors=[REGION_COLORS[int(c)] for c in np.asarray(reg.colors)]), static=True)
        if scene_lines[i] is not None:
            rec.log(f"{base}/scene", rr.LineStrips2D([np.asarray(p) for p in scene_lines[i]]),
                    static=True)
        for name, values in tracks.items():
            rec.log(f"{base}/{name}", rr.SeriesLines(names=name), static=True)
            rec.send_columns(f"{base}/{name}", indexes=steps,
                             columns=rr.Scalars.columns(scalars=values[i]))
        if images is not None or step_lines[i] is not None:
            for step in range(t):
                rec.set_time("step", sequence=step)
                if images is not None:
                    rec.log(f"{base}/image", rr.Image(images[i, step]))
                if step_lines[i] is not None:
                    rec.log(f"{base}/outline",
                            rr.LineStrips2D([np.asarray(p) for p in step_lines[i][step]]))
        if phi is None:
            continue
        values = np.where(np.isfinite(prefix[i]), prefix[i], np.nan)
        rec.log(f"{base}/robustness_prefix", rr.SeriesLines(names="prefix robustness"),
                static=True)
        rec.send_columns(f"{base}/robustness_prefix", indexes=steps,
                         columns=rr.Scalars.columns(scalars=values))
        rec.log(f"{base}/dfa_state", rr.SeriesLines(names="DFA state"), static=True)
        rec.send_columns(f"{base}/dfa_state", indexes=steps,
                         columns=rr.Scalars.columns(scalars=q[i].astype(np.float64)))
        for j, (node, trace) in enumerate(sub):
            values = np.where(np.isfinite(trace[i]), trace[i], np.nan)
            entity = f"{base}/robustness/{j}"
            rec.log(entity, rr.SeriesLines(names=pretty(node, names)), static=True)
            rec.send_columns(entity, indexes=steps, columns=rr.Scalars.columns(scalars=values))

    if phi is not None:
        lines = [f"# {pretty(phi, names)}", "", "## Subformulas (pre-order)"]
        lines += [f"{j}. {pretty(node, names)}" for j, (node, _) in enumerate(sub)]
        lines += ["", f"## DFA: {dfa.n_states} states, accepting {sorted(dfa.accepting)}, "
                      f"sink {dfa.sink}"]
        lines += [f"- q{s}: {dfa.describe(s, names)}" for s in range(dfa.n_states)]
        lines += ["", "## Trajectories"]
        lines += [f"- {i}: robustness {rho[i]:.4g} ({'satisfied' if rho[i] > 0 else 'violated'})"
                  for i in range(n)]
        rec.log("formula", rr.TextDocument("\n".join(lines), media_type=rr.MediaType.MARKDOWN),
                static=True)
    rec.flush()
    rec.disconnect()
    return path
