"""Shortest collision-free paths among discs (the navigation experts' planner).

A visibility-graph planner: the free space is a square workspace minus a set of (inflated)
discs; the nodes are the start, the target and ``n_per_disc`` points on a slightly larger circle
around every disc (radius ``R / cos(pi / n)``, so the chord between two neighbouring nodes stays
outside the disc); an edge joins two nodes when the segment between them keeps a distance of at
least ``R_i`` from every disc centre ``c_i``. Dijkstra (scipy) over that graph gives a
near-shortest path (exact up to the polygonal approximation of the discs).

Lengths are Euclidean or, with ``norm="chebyshev"``, ``max(|dx|, |dy|)``: the time an agent
whose action box is ``|a_i| <= v`` per axis needs for a segment is its Chebyshev length over
``v``, so the Chebyshev-shortest path over the same graph is a (near-)fastest one for it.

All functions are pure, vectorised over the node pairs, and deterministic.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

__all__ = ["segment_disc_clearance", "shortest_path", "path_length", "resample_path", "NORMS",
           "check_norm"]

NORMS = ("euclidean", "chebyshev")


def check_norm(norm: str) -> str:
    """``norm`` if it is one of ``NORMS``; a ValueError naming them otherwise."""
    if norm not in NORMS:
        raise ValueError(f"norm must be one of {NORMS}, got {norm!r}")
    return norm


def _segment_lengths(d: np.ndarray, norm: str) -> np.ndarray:
    """Lengths (M,) of the segment vectors d (M, 2) in ``norm``."""
    if check_norm(norm) == "euclidean":
        return np.linalg.norm(d, axis=1)
    return np.abs(d).max(axis=1)


def segment_disc_clearance(p: np.ndarray, q: np.ndarray, centers: np.ndarray) -> np.ndarray:
    """Distance from every disc centre to every segment ``p[j] -> q[j]``.

    p, q: (M, 2) float; centers: (K, 2) float. Returns (M, K).
    """
    d = q - p                                             # (M, 2)
    dd = np.einsum("md,md->m", d, d)                      # (M,)
    w = centers[None, :, :] - p[:, None, :]               # (M, K, 2)
    u = np.einsum("mkd,md->mk", w, d) / np.maximum(dd, 1e-300)[:, None]
    u = np.clip(u, 0.0, 1.0)
    closest = p[:, None, :] + u[..., None] * d[:, None, :]
    return np.linalg.norm(centers[None, :, :] - closest, axis=-1)


def shortest_path(start, target, centers, radii, *, lo: float = 0.0, hi: float = 1.0,
                  n_per_disc: int = 40, norm: str = "euclidean") -> np.ndarray | None:
    """A shortest polyline from ``start`` to ``target`` avoiding the open discs.

    start, target: (2,) float; centers: (K, 2); radii: (K,) clearance radii (the path keeps
    ``|x - c_i| >= radii[i]`` everywhere); the path stays inside ``[lo, hi]^2``; ``norm`` is
    the length minimised (``NORMS``; the clearance is always Euclidean).
    Returns the waypoints (P, 2) including start and target, or None when no path exists
    (start or target inside a disc, or the target unreachable).
    """
    check_norm(norm)
    start = np.asarray(start, dtype=float)
    target = np.asarray(target, dtype=float)
    centers = np.asarray(centers, dtype=float).reshape(-1, 2)
    radii = np.asarray(radii, dtype=float).reshape(-1)
    if len(centers) == 0:
        return np.stack([start, target])
    for pt in (start, target):
        if np.any(np.linalg.norm(centers - pt, axis=1) < radii):
            return None
    direct = segment_disc_clearance(start[None], target[None], centers)[0]
    if np.all(direct >= radii):
        return np.stack([start, target])
    ang = 2 * np.pi * np.arange(n_per_disc) / n_per_disc
    ring = np.stack([np.cos(ang), np.sin(ang)], axis=1)
    rr = radii / np.cos(np.pi / n_per_disc) * (1 + 1e-9)
    ring_pts = (centers[:, None, :] + rr[:, None, None] * ring[None]).reshape(-1, 2)
    inside = np.any(np.linalg.norm(ring_pts[:, None, :] - centers[None], axis=-1) < radii, axis=1)
    inside |= np.any((ring_pts < lo) | (ring_pts > hi), axis=1)
    nodes = np.concatenate([start[None], target[None], ring_pts[~inside]])
    m = len(nodes)
    iu, ju = np.triu_indices(m, k=1)
    clear = segment_disc_clearance(nodes[iu], nodes[ju], centers)
    ok = np.all(clear >= radii[None, :] * (1 - 1e-12), axis=1)
    iu, ju = iu[ok], ju[ok]
    w = _segment_lengths(nodes[iu] - nodes[ju], norm)
    graph = csr_matrix((np.concatenate([w, w]),
                        (np.concatenate([iu, ju]), np.concatenate([ju, iu]))), shape=(m, m))
    dist, pred = dijkstra(graph, indices=0, return_predecessors=True)
    if not np.isfinite(dist[1]):
        return None
    path = [1]
    while path[-1] != 0:
        path.append(int(pred[path[-1]]))
    return nodes[path[::-1]]


def path_length(path: np.ndarray, norm: str = "euclidean") -> float:
    """Total length of a polyline (P, 2) in ``norm`` (``NORMS``)."""
    return float(np.sum(_segment_lengths(np.diff(path, axis=0), norm)))


def resample_path(legs: list[np.ndarray], step: float, norm: str = "euclidean") -> np.ndarray:
    """Positions visited by an agent moving at most ``step`` per time step along ``legs``.

    Each leg is a polyline (P_i, 2); the agent walks along it covering ``step`` of ``norm``
    length per time step (``"chebyshev"``: every step's displacement has ``|d_i| <= step`` per
    axis, the top speed of a per-axis action box) and stops exactly at the end of every leg
    (one possibly shorter step), so every leg's end point is a visited position.
    Returns (n, 2): the visited positions after the start, in order.
    """
    out = []
    for leg in legs:
        seg = np.diff(leg, axis=0)
        seg_len = _segment_lengths(seg, norm)
        cum = np.concatenate([[0.0], np.cumsum(seg_len)])
        total = cum[-1]
        if total <= 0:
            continue
        n = int(np.ceil(total / step - 1e-9))
        s = np.minimum(np.arange(1, n + 1) * step, total)
        idx = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(seg) - 1)
        frac = (s - cum[idx]) / np.maximum(seg_len[idx], 1e-300)
        pts = leg[idx] + frac[:, None] * seg[idx]
        pts[-1] = leg[-1]
        out.append(pts)
    return np.concatenate(out) if out else np.zeros((0, 2))
