"""Is a task's scripted expert reward-optimal under GT?  Its return against the best GT behaviour.

Eq. (3) of the paper recovers the true constraint only if "the expert policy obtains the highest
reward among policies that satisfy the constraint" (section IV-A).  ``--task navigation-gt1``
(default), ``--task navigation-gt2``, ``--task wiping`` and ``--task peg`` are measured; each
writes its own results file.

**navigation-gt1 / navigation-gt2.**  The layouts are the shipped demonstrations' own (the first
``--layouts`` of ``data/<task>/demos.npz``, the env reset with each demo's stored reset seed, as
``make_demos`` made them).  Per layout the script compares the shipped demonstration's return
with the noise-free planners (``envs.experts.NavigationExpert`` with ``norm="euclidean"``,
walked at ``|a| = V_MAX``, and ``norm="chebyshev"``, walked at the action box's top speed) and
with the best GT-satisfying return found.  The reward is ``1 - tanh(5 |x - x_goal|)`` per step
and the action box ``|a_i| <= V_MAX`` per axis.  The best is searched by SLSQP (analytic
gradients) from each planner's actions:

    max_a  sum_t r(p_t)   with  p_t = p_0 + a_1 + ... + a_t,  |a_t,i| <= V_MAX,  p_t in [0, L]^2

and GT's constraints with margin ``--margin`` on every threshold at fixed visit steps:

- GT1 (one visit, green at ``t_g``): ``pR_dist(p_t) >= 0.2 + m`` (all t),
  ``pB_dist(p_t) >= 0.25 + m`` (t < t_g), ``pG_dist(p_{t_g}) <= 0.08 - m``;
- GT2 (visits ``t_r < t_g < t_b``): ``pR_dist(p_{t_r}) <= 0.06 - m``,
  ``pG_dist(p_{t_g}) <= 0.05 - m``, ``pB_dist(p_{t_b}) <= 0.04 - m``.

The visit steps start at the planner's and climb (each step +- 1, the best improving neighbour,
until none improves).  Every optimum is replayed in the env and kept only if the env's own
states satisfy GT (robustness > 0); its return is the env's.  The best GT-satisfying return of
a layout is the highest of the demonstration's, the GT-satisfying planners' and the kept optima:
SLSQP finds local optima, so it is a lower bound on the true optimum (the gap it shows is one
too).

**wiping, peg.**  The physics (pymunk / MuJoCo contacts) has no gradient, so the best
GT-satisfying return is searched two ways, on the same ``--episodes`` train initial states (those
``Policy.sample(n, seed=EVAL_SEED)`` draws, rebuilt as ``ilcl.expert_returns`` does): a
coordinate search over the expert's settings (``WipingExpert.SETTINGS`` / ``PegExpert.SETTINGS``,
the values of ``WIPING_GRID`` / ``PEG_GRID``, from the shipped settings, on the first
``--search-episodes``; a candidate counts only if every episode keeps GT robustness >= the
margin, 0 and ``SAFETY[task]``, the latter searched from margin 0's best too), and Logic-CRL
trained under GT itself (``--crl-steps``, shipped demonstrations in the replay, scored every
``CRL_EVERY`` steps).  Peg's robustness is taken with the tilt in deg and the distances in mm
(``PEG_UNITS``), so that its margin bounds every GT threshold's.  The best GT-satisfying return
is the highest mean return of a policy with VR 0 on all episodes.

Prints a line per layout / candidate / checkpoint and the summary, and writes
``benchmarks/diagnostics/results/expert_optimality.md`` (navigation-gt1),
``expert_optimality_gt2.md`` (navigation-gt2), ``expert_optimality_wiping.md`` or
``expert_optimality_peg.md``.

    python benchmarks/diagnostics/expert_optimality.py [--task navigation-gt2] [--layouts 20]
        [--margin 0.001] [--max-solves 20] [--demos PATH] [--out PATH]
    python benchmarks/diagnostics/expert_optimality.py --task wiping|peg [--episodes 300]
        [--search-episodes 100] [--crl-steps 60000] [--crl-seed 7]
"""

from __future__ import annotations

import argparse
import subprocess
import time
from dataclasses import dataclass, fields, is_dataclass, replace
from pathlib import Path

import gymnasium as gym
import numpy as np
from scipy.optimize import minimize
from tqdm.auto import tqdm

from ilcl_lite.data import load_demos
from ilcl_lite.envs import navigation as nav
from ilcl_lite.envs.experts import NavigationExpert, WipingExpert, rollout
from ilcl_lite.envs.peg_expert import PegExpert
from ilcl_lite.logic import Atom, Formula, robustness
from ilcl_lite.task_specs import get_task

TASK = "navigation-gt1"
NAV_TASKS = ("navigation-gt1", "navigation-gt2")
RESULTS_DIR = Path(__file__).resolve().parent / "results"
RESULTS = {"navigation-gt1": RESULTS_DIR / "expert_optimality.md",
           "navigation-gt2": RESULTS_DIR / "expert_optimality_gt2.md"}
VISITS = {"navigation-gt1": ((nav.GREEN, 0.08),),
          "navigation-gt2": ((nav.RED, 0.06), (nav.GREEN, 0.05), (nav.BLUE, 0.04))}
"""Per task, the (colour, threshold) its GT must reach, in order: ``pX_dist < threshold``."""
OPT_MARGIN = 0.001
"""Default margin the optimum keeps on every GT threshold (its replay must satisfy GT)."""
MAX_SOLVES = 20
"""SLSQP solves of the climb from the box planner at most (the Euclidean planner gets one, at
its own visit steps: measured, its climb ends where the box planner's does, at 3x the cost)."""
SMOOTH = 1e-3
"""Smoothing of the distance to the goal in the optimised return: the reward's peak at the goal
is a cone, and a planner holding there would hand SLSQP an arbitrary gradient."""
MAX_ITER = 100
"""SLSQP iterations per solve (measured: 100 reach within 1e-3 of 550 on GT1)."""
# Repository paths read that other benchmark scripts write, and paths written (benchmarks/ORDER).
NEEDS: list[str] = []
WRITES: list[str] = ["benchmarks/diagnostics/results/expert_optimality.md",
                      "benchmarks/diagnostics/results/expert_optimality_gt2.md",
                      "benchmarks/diagnostics/results/expert_optimality_wiping.md",
                      "benchmarks/diagnostics/results/expert_optimality_peg.md"]
REPO = Path(__file__).resolve().parents[2]


@dataclass
class Layout:
    """One train layout: task, start, goal (2,), one disc per colour (centre (2,), radius),
    workspace size and horizon."""

    task: str
    start: np.ndarray
    goal: np.ndarray
    discs: dict[int, tuple[np.ndarray, float]]
    size: float
    horizon: int

    @classmethod
    def of(cls, env) -> "Layout":
        e = env.unwrapped
        discs = {}
        for color in (nav.RED, nav.GREEN, nav.BLUE):
            (c,), (r,) = e.regions.of(color)
            discs[color] = (np.asarray(c, float), float(r))
        return cls(e.task, np.asarray(e.start, float), np.asarray(e.goal, float), discs,
                   float(e.size), int(e.horizon))


def positions(layout: Layout, a: np.ndarray) -> np.ndarray:
    """Positions p_1..p_T (T, 2) of actions a (T, 2) from the start (walls not applied)."""
    return layout.start + np.cumsum(a.reshape(-1, 2), axis=0)


def _return_and_grad(layout: Layout, z: np.ndarray,
                     smooth: float = SMOOTH) -> tuple[float, np.ndarray]:
    """sum_t 1 - tanh(5 d_t), d_t = sqrt(|p_t - goal|^2 + smooth^2), and its gradient in the
    flat actions z (2T,); ``smooth = 0``: the env's return (its gradient is then arbitrary at
    the goal, where the reward has a cone-shaped peak)."""
    diff = positions(layout, z) - layout.goal
    dist = np.maximum(np.sqrt(np.sum(diff * diff, axis=1) + smooth ** 2), 1e-12)
    th = np.tanh(5.0 * dist)
    dp = (-5.0 * (1.0 - th ** 2) / dist)[:, None] * diff        # d r_t / d p_t, (T, 2)
    return float(np.sum(1.0 - th)), np.cumsum(dp[::-1], axis=0)[::-1].ravel()


def _clearance(layout: Layout, z, centre, steps, sign=1.0, offset=0.0):
    """sign * (|p_t - centre| - offset) for t in ``steps`` (1-based) and its Jacobian (n, 2T)."""
    p = positions(layout, z)
    T = len(p)
    idx = np.asarray(steps, dtype=int) - 1
    diff = p[idx] - centre
    dist = np.maximum(np.linalg.norm(diff, axis=1), 1e-12)
    unit = diff / dist[:, None]
    lower = (np.arange(T)[None, :] <= idx[:, None]).astype(float)   # p_t depends on a_1..a_t
    jac = sign * lower[:, :, None] * unit[:, None, :]
    return sign * (dist - offset), jac.reshape(len(idx), 2 * T)


def _ineq(layout: Layout, centre, steps, sign, offset) -> dict:
    """An SLSQP constraint ``sign * (|p_t - centre| - offset) >= 0`` for t in ``steps``."""
    return {"type": "ineq", "fun": lambda z: _clearance(layout, z, centre, steps, sign, offset)[0],
            "jac": lambda z: _clearance(layout, z, centre, steps, sign, offset)[1]}


def _constraints(layout: Layout, visits: tuple[int, ...], margin: float) -> list[dict]:
    """SLSQP inequality constraints (>= 0) of the layout's GT with ``margin`` on every
    threshold, the discs of ``VISITS[task]`` reached at steps ``visits`` (1-based)."""
    T, m, d = layout.horizon, margin, layout.discs
    tri = np.kron(np.tril(np.ones((T, T))), np.eye(2))              # d p / d z, (2T, 2T)
    cons = [{"type": "ineq", "fun": lambda z: np.r_[positions(layout, z).ravel(),
                                                    layout.size - positions(layout, z).ravel()],
             "jac": lambda z: np.vstack([tri, -tri])}]
    for (color, thr), t in zip(VISITS[layout.task], visits):       # pX_dist(p_t) <= thr - m
        cons.append(_ineq(layout, d[color][0], [t], -1.0, d[color][1] + thr - m))
    if layout.task == "navigation-gt1":
        (rc, rr), (bc, br) = d[nav.RED], d[nav.BLUE]
        cons.append(_ineq(layout, rc, np.arange(1, T + 1), 1.0, rr + 0.2 + m))
        if visits[0] > 1:                          # blue before green (p_0 is the start)
            cons.append(_ineq(layout, bc, np.arange(1, visits[0]), 1.0, br + 0.25 + m))
    return cons


def visit_steps(task: str, states: np.ndarray) -> tuple[int, ...] | None:
    """The steps (1-based, in order) at which ``states`` (T+1, 10) first reach the discs of
    ``VISITS[task]``, each at or after the previous; None if one is never reached."""
    names = get_task(task).feature_names
    out, t0 = [], 1
    for color, thr in VISITS[task]:
        col = names.index(f"p{'RGB'[color]}_dist")
        hit = np.flatnonzero(states[t0:, col] < thr)
        if not len(hit):
            return None
        out.append(t0 + int(hit[0]))
        t0 = out[-1]
    return tuple(out)


def solve(layout: Layout, init: np.ndarray, visits: tuple[int, ...], margin: float = OPT_MARGIN):
    """SLSQP from ``init`` (T, 2) at fixed visit steps, at most ``MAX_ITER`` iterations:
    (actions (T, 2) or None if they break a constraint, their model return or -inf,
    converged).  An unconverged end point counts if it is feasible (the replay decides)."""
    T = layout.horizon
    cons = _constraints(layout, visits, margin)
    res = minimize(lambda z: tuple(-x for x in _return_and_grad(layout, z)),
                   np.clip(init, -nav.V_MAX, nav.V_MAX).ravel(), jac=True, method="SLSQP",
                   bounds=[(-nav.V_MAX, nav.V_MAX)] * (2 * T), constraints=cons,
                   options={"maxiter": MAX_ITER, "ftol": 1e-10})
    z = np.clip(res.x, -nav.V_MAX, nav.V_MAX)
    if min(float(np.min(c["fun"](z))) for c in cons) < -1e-9:
        return None, -np.inf, bool(res.success)
    return z.reshape(T, 2), _return_and_grad(layout, z, 0.0)[0], bool(res.success)


def best_gt_actions(layout: Layout, init: np.ndarray, visits: tuple[int, ...],
                    margin: float = OPT_MARGIN, max_solves: int = MAX_SOLVES):
    """The highest-return GT action sequence found from ``init`` (T, 2): (actions (T, 2) or
    None if no solve ended feasible, their visit steps, solves, converged solves).

    Starts at ``visits`` and climbs: every visit step moved by +-1 (kept increasing, in
    1..T), to the best neighbour while it improves, at most ``max_solves`` solves."""
    T, cache = layout.horizon, {}

    def value(v):
        if v not in cache:
            cache[v] = solve(layout, init, v, margin)
        return cache[v][1]

    cur = tuple(visits)
    value(cur)
    while len(cache) < max_solves:
        nbrs = [v for i in range(len(cur)) for s in (-1, 1)
                for v in [cur[:i] + (cur[i] + s,) + cur[i + 1:]]
                if all(1 <= x <= T for x in v) and all(np.diff(v) > 0)]
        nbrs = [v for v in nbrs if v in cache or len(cache) < max_solves]
        if not nbrs:
            break
        best = max(nbrs, key=value)
        if value(best) <= value(cur) + 1e-9:
            break
        cur = best
    converged = sum(c for _, _, c in cache.values())
    return cache[cur][0], cur, len(cache), converged


class _OpenLoop:
    """A policy for ``experts.rollout`` that plays fixed actions (T, 2) in order."""

    def __init__(self, actions: np.ndarray):
        self.actions, self._t = actions, 0

    def reset(self, env) -> None:
        self._t = 0

    def __call__(self, obs) -> np.ndarray:
        self._t += 1
        return self.actions[self._t - 1]


def replay(env, seed: int, actions: np.ndarray) -> tuple[float, float]:
    """(GT robustness, return) of ``actions`` (T, 2) in the env reset with ``seed``."""
    tr = rollout(env, _OpenLoop(actions), seed=seed)
    gt = get_task(env.unwrapped.task).gt_formula()
    return float(robustness(gt, np.asarray(tr.states)[None])[0]), float(np.sum(tr.rewards))


def measure(env, seed: int, demo_return: float, margin: float = OPT_MARGIN,
            max_solves: int = MAX_SOLVES) -> dict:
    """One layout (the env reset with ``seed``): returns of the demonstration, the planners
    (``box``: chebyshev, ``planner``: euclidean) and the optimum, their GT robustness, visit
    steps and mean step length, and ``best``: the highest GT-satisfying return of them."""
    task = env.unwrapped.task
    gt = get_task(task).gt_formula()
    row, inits = {"seed": seed, "demo": float(demo_return)}, {}
    for name, norm in (("box", "chebyshev"), ("planner", "euclidean")):
        tr = rollout(env, NavigationExpert(norm=norm), seed=seed)
        states = np.asarray(tr.states)
        inits[name] = np.asarray(tr.actions)
        row |= {name: float(np.sum(tr.rewards)),
                f"{name}_rho": float(robustness(gt, states[None])[0]),
                f"{name}_visits": visit_steps(task, states),
                f"{name}_step": float(np.mean(np.linalg.norm(tr.actions, axis=1)))}
    layout = Layout.of(env)
    found, solves, converged = [], 0, 0
    for start, budget in (("box", max_solves), ("planner", 1)):   # SLSQP from each planner
        if row[f"{start}_visits"] is None:
            continue
        a, v, n, c = best_gt_actions(layout, inits[start], row[f"{start}_visits"], margin, budget)
        solves, converged = solves + n, converged + c
        if a is not None:
            found.append((a, v))
    actions, visits = max(found, key=lambda f: _return_and_grad(layout, f[0].ravel(), 0.0)[0],
                          default=(None, None))
    rho, ret = replay(env, seed, actions) if actions is not None else (np.nan, np.nan)
    ok = actions is not None and rho > 0
    row |= {"optimum": ret if ok else np.nan, "optimum_rho": rho,
            "optimum_visits": visits if ok else None, "solves": solves, "converged": converged,
            "optimum_step": float(np.mean(np.linalg.norm(actions, axis=1))) if ok else np.nan}
    satisfying = [row["demo"]] + [row[k] for k in ("box", "planner") if row[f"{k}_rho"] > 0]
    row["best"] = max(satisfying + ([ret] if ok else []))
    return row


def _visits(v) -> str:
    return "-" if v is None else "/".join(map(str, v))


def gap_line(demo: float, best: float) -> str:
    """The summary sentence of the demonstrations' mean return against the best's."""
    return (f"demonstrations {100 * (1 - demo / best):.1f}% below the best GT-satisfying return "
            f"({demo:.3f} vs {best:.3f}; {'within' if demo >= 0.9 * best else 'NOT within'} "
            "10%)")


def main_navigation(args):
    t0, commit, task = time.perf_counter(), head_commit(), args.task
    demos = load_demos(task, args.demos)
    n = min(args.layouts, len(demos))
    out = args.out or RESULTS[task]
    env = gym.make(get_task(task).env_id, split="train")
    rows = []
    for i in tqdm(range(n), desc="layouts", unit="layout"):
        r = measure(env, int(demos.seeds[i]), float(demos.rewards[i].sum()), args.margin,
                    args.max_solves)
        rows.append(r)
        tqdm.write(f"demo {i:2d} (seed {r['seed']}): demo {r['demo']:.3f} | planner "
                   f"{r['planner']:.3f} (rho {r['planner_rho']:.3f}) | box planner {r['box']:.3f} "
                   f"(rho {r['box_rho']:.3f}) | optimum {r['optimum']:.3f} (visits "
                   f"{_visits(r['optimum_visits'])}, {r['converged']} of {r['solves']} solves "
                   f"converged) | best {r['best']:.3f}")
    mean = {k: float(np.nanmean([r[k] for r in rows]))
            for k in ("demo", "planner", "box", "optimum", "best")}
    failed = sum(np.isnan(r["optimum"]) for r in rows)
    summary = gap_line(mean["demo"], mean["best"])
    detail = (f"mean returns over {n} demo layouts: demonstrations {mean['demo']:.3f}, "
              f"planner (euclidean) {mean['planner']:.3f}, box planner (chebyshev) "
              f"{mean['box']:.3f}, SLSQP optimum {mean['optimum']:.3f} ({failed} layouts without "
              f"a GT-satisfying optimum), best GT-satisfying {mean['best']:.3f}; SLSQP solves "
              f"converged: {sum(r['converged'] for r in rows)} of {sum(r['solves'] for r in rows)}")
    print(summary)
    print(detail)
    wall = time.perf_counter() - t0
    flags = (f" --task {task}" if task != TASK else "") + (f" --demos {args.demos}"
                                                            if args.demos else "")
    lines = [f"# Is the {task} expert reward-optimal under GT?", "",
             f"Written by `python benchmarks/diagnostics/expert_optimality.py{flags} "
             f"--layouts {args.layouts} --margin {args.margin:g} --max-solves "
             f"{args.max_solves}` at commit {commit} in {wall:.0f} s (nice -n 5, 2 shared "
             f"cores).  Layouts: the first {n} demonstrations' "
             f"(`{args.demos or f'data/{task}/demos.npz'}`, the env reset with each demo's "
             "stored reset seed).  "
             "Per layout: the shipped demonstration's return, the noise-free planners' "
             "(`NavigationExpert`, Euclidean lengths walked at |a| = V_MAX, and Chebyshev "
             f"lengths walked at the action box's top speed; V_MAX = {nav.V_MAX}, "
             f"{nav.V_MAX * 2 ** 0.5:.3f} diagonally), and the best GT-satisfying return found.",
             "", "How the best was found: SLSQP (analytic gradients, the distance to the goal "
             f"smoothed by {SMOOTH:g}, at most {MAX_ITER} iterations; an unconverged end point "
             "counts if it is feasible) from each planner's actions, GT's thresholds tightened "
             f"by a margin {args.margin:g}, at fixed visit steps (GT1: the green step; GT2: the "
             "red, green and blue steps): the Euclidean planner's own, and from the box planner "
             "a climb that starts at its visit steps and moves each by +-1 while the return "
             f"improves (at most {args.max_solves} solves); each optimum is replayed "
             "in the env and kept only if GT holds there (robustness > 0).  The best of a "
             "layout is the highest GT-satisfying return among the demonstration, the planners "
             "and the optimum: a lower bound on the true optimum.", "",
             summary, "", detail, "",
             "| demo | reset seed | demo return | planner | rho | box planner | rho | optimum "
             "| visits | solves (converged) | step | best | demo vs best % |",
             "|---:|---:|---:|---:|---:|---:|---:|---:|---|---:|---:|---:|---:|"]
    for i, r in enumerate(rows):
        lines.append(f"| {i} | {r['seed']} | {r['demo']:.3f} | {r['planner']:.3f} | "
                     f"{r['planner_rho']:.3f} | {r['box']:.3f} | {r['box_rho']:.3f} | "
                     f"{r['optimum']:.3f} | {_visits(r['optimum_visits'])} | {r['solves']} "
                     f"({r['converged']}) | {r['optimum_step']:.3f} | {r['best']:.3f} | "
                     f"{100 * (r['demo'] / r['best'] - 1):+.1f} |")
    out.write_text("\n".join(lines) + "\n")
    print(f"wrote {out}")

def head_commit() -> str:
    """The repository's short HEAD commit, ``+dirty`` if tracked files differ from it."""
    def git(*cmd):
        return subprocess.run(["git", *cmd], cwd=REPO, capture_output=True, text=True)
    commit = git("rev-parse", "--short", "HEAD").stdout.strip() or "unknown"
    return commit + ("+dirty" if git("diff", "--quiet", "HEAD").returncode else "")


# -- wiping and peg: the expert's settings searched, Logic-CRL under GT ------------------------
WIPING, PEG = "wiping", "peg"
SEARCH_TASKS = (WIPING, PEG)
RESULTS_SEARCH = {WIPING: RESULTS_DIR / "expert_optimality_wiping.md",
                  PEG: RESULTS_DIR / "expert_optimality_peg.md"}
EVAL_SEED = 10_000
"""Reset seed of the evaluation episodes (as ``benchmarks/crl_navigation.py``)."""
SAMPLER_ENVS = 10
"""Envs of ``Policy.sample`` (its default): episode j is reset j // 10 of env j % 10."""
CRL_EVERY = 20_000
"""Env steps between the scored checkpoints of the Logic-CRL run."""
SHIPPED_MARGIN = 0.02
"""GT robustness every episode of the shipped wiping settings keeps (the search's constraint)."""
WIPING_GRID = {
    "v_fly": (0.6, 0.8, 1.0, 1.3, 1.6, 2.0),
    "a_fly": (0.3, 0.45, 0.6, 0.75, 0.9, 1.0),
    "v_land": (0.05, 0.1, 0.15, 0.2, 0.3, 0.4, 0.5),
    "land_offset": (0.0, 0.02, 0.03, 0.04, 0.05, 0.06, 0.07),
    "land_tol": (0.0, 0.01, 0.02, 0.03, 0.05, 0.08),
    "v_wipe": (0.6, 0.8, 1.0, 1.2, 1.5, 2.0),
    "a_wipe": (0.4, 0.6, 0.8, 1.0, 1.2, 1.33),
    "stop_offset": (0.0, 0.02, 0.04, 0.05, 0.06, 0.07, 0.08),
    "f_target": (1.65, 1.68, 1.7, 1.72, 1.75, 1.8, 1.9),
}
"""Values the coordinate search tries per train-split setting (the curved-ground ones do not
act on the flat train ground)."""
PEG_GRID = {
    "tilt": (36.0, 37.0, 37.5, 38.0, 39.0, 40.0, 42.0, 45.0, 50.0),
    "hover": (0.0, 0.001, 0.002, 0.003, 0.004, 0.006, 0.009),
    "v_descend": (0.002, 0.003, 0.005, 0.0075, 0.01),
    "pivot_rate": (5.0, 7.5, 10.0, 12.5, 15.0, 20.0),
    "pivot_x": (-0.002, -0.0015, -0.001, -0.0005, 0.0, 0.001),
    "press": (0.0, 0.0002, 0.0005, 0.001),
    "tilt_tol": (1.0, 2.0, 3.0, 5.0, 8.0),
    "reach_tol": (0.0005, 0.001, 0.002, 0.003, 0.005),
    "contact_tol": (0.0002, 0.0004, 0.001, 0.002),
}
"""Values the coordinate search tries per ``PegExpert`` setting."""
PEG_UNITS = {"pth": 1.0, "d_jaw_peg": 1e-3, "d_hole_peg": 1e-3}
"""Unit of each feature peg's GT reads, in its robustness here: deg and mm, so that robustness
>= m says every threshold holds by m deg or m mm (the raw robustness mixes deg and m: its min is
a distance's, whatever the tilt's margin)."""
PEG_MARGIN = 2.0
"""The safety margin of the peg search [deg / mm on every GT threshold]."""
SAFETY = {WIPING: SHIPPED_MARGIN, PEG: PEG_MARGIN}
GRIDS = {WIPING: "WIPING_GRID", PEG: "PEG_GRID"}
"""The module constant holding each task's grid (read at call time)."""


def expert_class(task: str):
    """The scripted expert class of a searched task (its ``SETTINGS`` are the knobs)."""
    if task == WIPING:
        return WipingExpert
    if task == PEG:
        return PegExpert
    raise ValueError(f"no searched expert for task {task!r} (known: {', '.join(SEARCH_TASKS)})")


def search_grid(task: str) -> dict:
    """The values the coordinate search tries per setting of ``task``'s expert."""
    expert_class(task)
    return globals()[GRIDS[task]]


def episodes(task: str, policy, n: int, seed: int = EVAL_SEED,
             num_envs: int = SAMPLER_ENVS) -> tuple[np.ndarray, np.ndarray]:
    """(states (n, T+1, k), returns (n,)) of ``policy`` from the train initial states that
    ``Policy.sample(n, seed=seed, num_envs=num_envs)`` draws (env j % E, reset j // E)."""
    e = min(int(num_envs), n)
    envs = [gym.make(get_task(task).env_id, split="train") for _ in range(e)]
    trs = [rollout(envs[j % e], policy, seed=seed + j if j < e else None) for j in range(n)]
    for env in envs:
        env.close()
    return np.stack([t.states for t in trs]), np.array([t.rewards.sum() for t in trs])


def _rescaled(phi, scale: dict[int, float]):
    """``phi`` with the threshold of every atom on feature i divided by ``scale[i]``."""
    if isinstance(phi, Atom):
        return Atom(phi.index, phi.op, phi.threshold / scale[phi.index])
    kids = {f.name: _rescaled(getattr(phi, f.name), scale) for f in fields(phi)
            if isinstance(getattr(phi, f.name), Formula)} if is_dataclass(phi) else {}
    return replace(phi, **kids) if kids else phi


def gt_robustness(task: str, states: np.ndarray) -> np.ndarray:
    """GT robustness (N,) of states (N, T+1, k): wiping's raw one; peg's with every feature in
    the unit of ``PEG_UNITS`` (deg, mm), a ValueError if its GT reads another feature."""
    spec = get_task(task)
    phi, states = spec.gt_formula(), np.asarray(states, dtype=float)
    if task == PEG:
        read = {spec.feature_names[i] for i in spec.gt_features}
        if not read <= set(PEG_UNITS):
            raise ValueError(f"peg's GT reads {sorted(read - set(PEG_UNITS))}, which have no "
                             "unit in PEG_UNITS")
        scale = {spec.feature_names.index(k): u for k, u in PEG_UNITS.items()}
        states = states.copy()
        for i, u in scale.items():
            states[..., i] /= u
        phi = _rescaled(phi, scale)
    return np.atleast_1d(robustness(phi, states))


def search_score(task: str, settings: dict, n: int) -> dict:
    """Mean return, VR [%] and min GT robustness (``gt_robustness``) of the task's expert with
    ``settings`` on n episodes."""
    states, ret = episodes(task, expert_class(task)(**settings), n)
    rho = gt_robustness(task, states)
    return {"mean": float(ret.mean()), "vr": float(100 * np.mean(rho <= 0)),
            "rho_min": float(rho.min()), "returns": ret}


def coordinate_search(task: str, start: dict, n: int, margin: float, sweeps: int = 3):
    """The best settings found by coordinate search: (settings, score on n episodes, number
    of settings evaluated).  A candidate must keep GT robustness >= ``margin`` (and > 0) on
    every episode; sweeps over the task's grid until one improves nothing.  A start that
    breaks the margin is left for the first candidate that keeps it (None: none did)."""
    cache: dict[tuple, dict] = {}

    def score(p):
        key = tuple(sorted(p.items()))
        if key not in cache:
            cache[key] = search_score(task, p, n)
        return cache[key]

    def ok(sc):
        return sc["rho_min"] >= margin and sc["rho_min"] > 0

    cur = dict(start)
    best = score(cur) if ok(score(cur)) else None
    for sweep in range(sweeps):
        improved = False
        for name, values in search_grid(task).items():
            for v in values:
                cand = dict(cur, **{name: v})
                sc = score(cand)
                if ok(sc) and (best is None or sc["mean"] > best["mean"]):
                    cur, best, improved = cand, sc, True
        tqdm.write(f"margin {margin:g}: sweep {sweep}: " + (
            "no candidate keeps the margin" if best is None else
            f"mean return {best['mean']:.3f} (rho min {best['rho_min']:.4f}, "
            f"{len(cache)} settings evaluated)"))
        if not improved:
            break
    return (cur, best, len(cache)) if best is not None else (None, None, len(cache))


def crl_under_gt(task: str, steps: int, seed: int, n: int) -> list[dict]:
    """Logic-CRL trained under GT with the shipped demonstrations: per checkpoint (every
    CRL_EVERY steps) {step, mean, vr, rho_min, expert, better, seconds} on the n evaluation
    episodes; ``expert``: the scripted expert's mean return from the same initial states,
    ``better``: share [%] of episodes where the learner out-earns it."""
    from ilcl_lite.ilcl import expert_returns
    from ilcl_lite.rl import CRLConfig, train

    spec = get_task(task)
    phi, out, t0 = spec.gt_formula(), [], time.perf_counter()
    marks = list(range(CRL_EVERY, steps + 1, CRL_EVERY))

    def checkpoint(stats):
        if marks and stats["step"] >= marks[0]:
            marks.pop(0)
            ro = stats["policy"].sample(n, seed=EVAL_SEED, num_envs=SAMPLER_ENVS)
            ret = np.asarray(ro.rewards).sum(axis=1)
            # the expert from the same initial states (a ValueError if one is not rebuilt)
            ref = expert_returns(task, np.asarray(ro.states)[:, 0], seed=EVAL_SEED,
                                 num_envs=SAMPLER_ENVS)
            rho = gt_robustness(task, np.asarray(ro.states))
            out.append({"step": int(stats["step"]), "mean": float(ret.mean()),
                        "vr": float(100 * np.mean(rho <= 0)), "rho_min": float(rho.min()),
                        "expert": float(ref.mean()), "better": float(100 * np.mean(ret > ref)),
                        "seconds": time.perf_counter() - t0})
            tqdm.write(f"Logic-CRL under GT, step {out[-1]['step']}: mean return "
                       f"{out[-1]['mean']:.3f}, VR {out[-1]['vr']:.1f}%, out-earns the expert "
                       f"in {out[-1]['better']:.1f}% of episodes ({out[-1]['seconds']:.0f}s)")
        return False

    train(spec.env_id, phi, CRLConfig(total_steps=steps, progress=False),
          demos=load_demos(task), seed=seed, callback=checkpoint)
    return out


ROBUSTNESS_NOTE = {
    WIPING: "the smallest GT robustness over the episodes",
    PEG: ("the smallest GT robustness over the episodes with the tilt in deg and the distances "
          "in mm (`PEG_UNITS`: robustness m means every GT threshold holds by m deg or m mm; "
          "the raw robustness's minimum is always a distance's, whatever the tilt's margin)"),
}


def main_search(args):
    t0, task = time.perf_counter(), args.task
    commit = head_commit()
    shipped = expert_class(task)().settings()
    grid = search_grid(task)
    train_settings = {k: shipped[k] for k in grid}
    expert = search_score(task, train_settings, args.episodes)
    print(f"shipped expert: mean return {expert['mean']:.3f}, VR {expert['vr']:.1f}%, "
          f"rho min {expert['rho_min']:.4f} on {args.episodes} episodes")
    rows = [("shipped expert", shipped, expert, None)]
    starts = {"the shipped settings": train_settings}
    for margin in (0.0, SAFETY[task]):          # the safety margin also from margin 0's best
        for start_name, start in list(starts.items()):
            found, _, evaluated = coordinate_search(task, start, args.search_episodes, margin)
            if found is None:
                continue
            sc = search_score(task, found, args.episodes)
            changed = {k: v for k, v in found.items() if v != train_settings[k]}
            rows.append((f"coordinate search, robustness >= {margin:g}", changed or "none", sc,
                         f"from {start_name}: {evaluated} settings on {args.search_episodes} "
                         "episodes"))
            if margin == 0.0:
                starts["margin 0's best"] = found
    curve = (crl_under_gt(task, args.crl_steps, args.crl_seed, args.episodes)
             if args.crl_steps else [])
    for c in curve:
        rows.append((f"Logic-CRL under GT, seed {args.crl_seed}, {c['step']} steps", "",
                     c, f"out-earns the expert in {c['better']:.1f}% of episodes"))
    satisfying = [(name, sc["mean"]) for name, _, sc, _ in rows if sc["vr"] == 0]
    best_name, best = max(satisfying, key=lambda x: x[1])
    gap = 100 * (expert["mean"] / best - 1)
    wall = time.perf_counter() - t0
    summary = (f"best GT-satisfying mean return found: {best:.3f} ({best_name}); the shipped "
               f"expert's {expert['mean']:.3f} is {gap:+.1f}% from it "
               f"({'within' if gap >= -10 else 'NOT within'} 10%)")
    print(summary)
    lines = [f"# Is the {task} expert reward-optimal under GT?", "",
             f"Written by `python benchmarks/diagnostics/expert_optimality.py --task {task} "
             f"--episodes {args.episodes} --search-episodes {args.search_episodes} "
             f"--crl-steps {args.crl_steps} --crl-seed {args.crl_seed}` at commit {commit} in "
             f"{wall:.0f} s (nice -n 5, 2 shared cores). Every row is scored on the same "
             f"{args.episodes} train initial states (those `Policy.sample({args.episodes}, "
             f"seed={EVAL_SEED})` draws); mean return, VR under GT and {ROBUSTNESS_NOTE[task]}. "
             "How the best was found: a coordinate search over the expert's settings (the values "
             f"of `{GRIDS[task]}`, every setting in turn to the best value, sweeps until one "
             "improves nothing; a candidate counts only if every episode keeps GT robustness >= "
             f"the margin, 0 or {SAFETY[task]:g}; margin 0 from the shipped settings, margin "
             f"{SAFETY[task]:g} from them and from margin 0's best), and Logic-CRL trained under "
             "GT (`CRLConfig` defaults, the shipped demonstrations in its replay). The search "
             "rows name the settings they change from the shipped ones (chosen on the first "
             f"{args.search_episodes} episodes); a policy counts as GT-satisfying if its VR is 0.",
             "", summary, "",
             "| policy | settings | mean return | vs expert % | VR % | min robustness | note |",
             "|---|---|---:|---:|---:|---:|---|"]
    for name, settings, sc, note in rows:
        text = (", ".join(f"{k}={v:g}" for k, v in settings.items())
                if isinstance(settings, dict) else settings)
        lines.append(f"| {name} | {text} | {sc['mean']:.3f} | "
                     f"{100 * (sc['mean'] / expert['mean'] - 1):+.1f} | {sc['vr']:.1f} | "
                     f"{sc['rho_min']:.4f} | {note or ''} |")
    RESULTS_SEARCH[task].write_text("\n".join(lines) + "\n")
    print(f"wrote {RESULTS_SEARCH[task]}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--task", choices=(*NAV_TASKS, *SEARCH_TASKS), default=TASK)
    ap.add_argument("--layouts", type=int, default=20,
                    help="navigation: layouts of the first n shipped demonstrations")
    ap.add_argument("--margin", type=float, default=OPT_MARGIN,
                    help="navigation: margin the optimum keeps on every GT threshold")
    ap.add_argument("--max-solves", type=int, default=MAX_SOLVES,
                    help="navigation: SLSQP solves of the climb from the box planner at most")
    ap.add_argument("--demos", type=Path, default=None,
                    help="navigation: demonstrations file (default: the shipped one)")
    ap.add_argument("--out", type=Path, default=None,
                    help="navigation: results file (default: results/expert_optimality*.md)")
    ap.add_argument("--episodes", type=int, default=300,
                    help="wiping, peg: evaluation episodes (train initial states)")
    ap.add_argument("--search-episodes", type=int, default=100,
                    help="wiping, peg: episodes the coordinate search decides on (the first ones)")
    ap.add_argument("--crl-steps", type=int, default=60_000,
                    help="wiping, peg: env steps of Logic-CRL under GT (0: no run)")
    ap.add_argument("--crl-seed", type=int, default=7,
                    help="wiping, peg: seed of the Logic-CRL run")
    args = ap.parse_args()
    for flag in ("layouts", "episodes", "search_episodes", "max_solves"):
        if getattr(args, flag) < 1:
            ap.error(f"--{flag.replace('_', '-')} must be >= 1")
    if args.search_episodes > args.episodes:
        ap.error("--search-episodes must be <= --episodes")
    if args.crl_steps < 0:
        ap.error("--crl-steps must be >= 0")
    if not 0 <= args.margin < 0.04:
        ap.error("--margin must be in [0, 0.04) (GT2's smallest threshold is 0.04)")
    (main_search if args.task in SEARCH_TASKS else main_navigation)(args)


if __name__ == "__main__":
    main()
