"""Draw a DFA with matplotlib (no graphviz): states in layers by distance from q0.

Choices pinned here: a state's layer is its longest distance from the initial state (left to
right) over the edges that are not self-loops nor enter the sink, states of a layer are spread
vertically, the sink sits below (states go on a circle when those edges have a cycle);
accepting states have a double circle, the rejecting sink is grey, the initial state gets an
incoming arrow.  Edge labels are the guards of ``DFA.edges`` (a false literal written with its
non-strict complement, ``x ≥ c``) and are wrapped at ``wrap`` characters; self-loops are drawn
above their state (below for the sink).
"""

from __future__ import annotations

import textwrap

import numpy as np

__all__ = ["draw_dfa", "dfa_layout"]


def dfa_layout(dfa) -> np.ndarray:
    """(n_states, 2) positions: x = layer, y spread within a layer, the sink below.

    The layer of a state is its longest distance from q0 over edges that are not self-loops and
    do not enter the sink; when those edges form a cycle the states go on a circle instead.
    """
    succ: dict[int, set[int]] = {q: set() for q in range(dfa.n_states)}
    for q, r, _ in dfa.edges(ascii=True):
        if q != r and r != dfa.sink:
            succ[q].add(r)
    bfs = {dfa.initial: 0}
    queue = [dfa.initial]
    for q in queue:
        for r in sorted(succ[q]):
            if r not in bfs:
                bfs[r] = bfs[q] + 1
                queue.append(r)
    layer = dict(bfs)
    for _ in range(dfa.n_states):                       # Bellman-Ford longest paths
        changed = False
        for q in list(layer):
            for r in succ[q]:
                if layer.get(r, -1) < layer[q] + 1:
                    layer[r] = layer[q] + 1
                    changed = True
        if not changed:
            break
    else:
        return _circle_layout(dfa)                      # a cycle: states on a circle
    pos = np.zeros((dfa.n_states, 2))
    by_layer: dict[int, list[int]] = {}
    last = max(layer.values(), default=0)
    for q in range(dfa.n_states):
        if q != dfa.sink or q == dfa.initial:
            by_layer.setdefault(layer.get(q, last + 1), []).append(q)
    for x, members in by_layer.items():
        for j, q in enumerate(members):
            pos[q] = (2.4 * x, 1.8 * (j - (len(members) - 1) / 2))
    if dfa.sink is not None and dfa.sink != dfa.initial:
        others = [q for q in range(dfa.n_states) if q != dfa.sink]
        pos[dfa.sink] = (pos[others, 0].mean(), pos[others, 1].min() - 2.2)
    return pos


def _circle_layout(dfa) -> np.ndarray:
    others = [q for q in range(dfa.n_states) if q != dfa.sink or q == dfa.initial]
    radius = max(1.5, 0.55 * len(others))
    pos = np.zeros((dfa.n_states, 2))
    for j, q in enumerate(others):                      # q0 on the left, then clockwise
        angle = np.pi - 2 * np.pi * j / len(others)
        pos[q] = radius * np.array([np.cos(angle), np.sin(angle)])
    if dfa.sink is not None and dfa.sink != dfa.initial:
        pos[dfa.sink] = (0.0, -radius - 2.0)
    return pos


def draw_dfa(dfa, ax=None, names=None, *, title: str | None = None, wrap: int = 28,
             fontsize: float = 7.0, digits: int = 3):
    """Draw ``dfa`` on ``ax`` (a new figure when None) and return the axes."""
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle, FancyArrowPatch

    if ax is None:
        width = 2.2 * (dfa.n_states + 1)
        _, ax = plt.subplots(figsize=(min(max(width, 4.0), 14.0), 3.2 + 0.4 * dfa.n_states))
    pos = dfa_layout(dfa)
    r = 0.32
    for q, (x, y) in enumerate(pos):
        face = "#dddddd" if q == dfa.sink else ("#d8f0dc" if q in dfa.accepting else "white")
        ax.add_patch(Circle((x, y), r, facecolor=face, edgecolor="black", lw=1.2, zorder=3))
        if q in dfa.accepting:
            ax.add_patch(Circle((x, y), r * 0.82, fill=False, edgecolor="black", lw=1.0,
                                zorder=4))
        ax.text(x, y, f"q{q}", ha="center", va="center", fontsize=fontsize + 2, zorder=5)
    x0, y0 = pos[dfa.initial]
    ax.add_patch(FancyArrowPatch((x0 - 1.0, y0), (x0 - r, y0), arrowstyle="-|>",
                                 mutation_scale=12, lw=1.2, color="black"))
    ax.text(x0 - 1.0, y0 + 0.08, "start", fontsize=fontsize, ha="left", va="bottom")
    for q, target, guard in dfa.edges(names, digits=digits):
        label = "\n".join(textwrap.wrap(guard, wrap)) or guard
        if q == target:
            x, y = pos[q]
            up = 1.0 if q != dfa.sink else -1.0          # the sink (drawn lowest) loops below
            ax.add_patch(FancyArrowPatch((x - 0.15 * up, y + up * r * 0.95),
                                         (x + 0.15 * up, y + up * r * 0.95),
                                         connectionstyle="arc3,rad=-1.6", arrowstyle="-|>",
                                         mutation_scale=10, lw=1.0, color="#444444"))
            ax.text(x, y + up * (r + 0.42), label, ha="center",
                    va="bottom" if up > 0 else "top", fontsize=fontsize, color="#222222")
            continue
        (xa, ya), (xb, yb) = pos[q], pos[target]
        d = np.array([xb - xa, yb - ya])
        u = d / np.linalg.norm(d)
        start, end = np.array([xa, ya]) + r * u, np.array([xb, yb]) - r * u
        # longer edges bow more; forward edges bow below the row, backward ones above
        rad = 0.15 + 0.12 * max(0.0, np.linalg.norm(d) / 2.4 - 1.0)
        ax.add_patch(FancyArrowPatch(tuple(start), tuple(end),
                                     connectionstyle=f"arc3,rad={rad:.3f}",
                                     arrowstyle="-|>", mutation_scale=12, lw=1.0,
                                     color="#444444"))
        dx, dy = end - start
        mid = (start + end) / 2 + rad / 2 * np.array([dy, -dx])     # the Bezier midpoint
        ax.text(mid[0], mid[1], label, ha="center", va="center", fontsize=fontsize,
                color="#222222", bbox=dict(boxstyle="round,pad=0.15", fc="white", ec="none",
                                           alpha=0.8), zorder=6)
    xs, ys = pos[:, 0], pos[:, 1]
    ax.set_xlim(xs.min() - 1.2, xs.max() + 1.2)
    ax.set_ylim(ys.min() - 1.0 - 0.3 * (xs.max() - xs.min()) / 2.4, ys.max() + 1.6)
    ax.set_aspect("equal")
    ax.axis("off")
    if title:
        ax.set_title(title, fontsize=fontsize + 3)
    return ax
