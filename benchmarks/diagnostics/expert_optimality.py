"""Is the Navigation-GT1 expert reward-optimal under GT?  Its return against the best GT path.

Eq. (3) of the paper recovers the true constraint only if "the expert policy obtains the highest
reward among policies that satisfy the constraint" (section IV-A).  The shipped expert
(``envs.experts.NavigationExpert``) is a shortest-path planner walked at ``|a| = V_MAX``; the
reward is ``1 - tanh(5 |x - x_goal|)`` per step and the action box is ``|a_i| <= V_MAX`` per
axis.  For each of ``--layouts`` train layouts (reset seeds 0, 1, ...) this script compares the
return of the noise-free planner, and of the box-speed planner (``norm="chebyshev"``: fastest
path, walked at the box's top speed), with the best return of an action sequence that satisfies
GT1 with the planner's own margin (``experts.MARGIN`` on every threshold):

    max_a  sum_t r(p_t)   with  p_t = p_0 + a_1 + ... + a_t,  |a_t,i| <= V_MAX,  p_t in [0, L]^2,
           pR_dist(p_t) >= 0.2 + m (all t),  pB_dist(p_t) >= 0.25 + m (t < t_g),
           pG_dist(p_{t_g}) <= 0.08 - m,

solved by SLSQP (analytic gradients) from each planner's actions for every green step ``t_g``
within ``WINDOW`` steps of the planner's, the best kept (a local optimum: the gap it finds is a
lower bound).  A second optimum, from the planner alone, adds its speed limit ``|a_t| <= V_MAX``
(so the gap splits into speed and route).  Every optimum is replayed in the env and kept only
if the env's own states satisfy GT (robustness > 0); its return is the env's.

Prints a line per layout and the means, and writes
``benchmarks/diagnostics/results/expert_optimality.md``.

    python benchmarks/diagnostics/expert_optimality.py [--layouts 20]
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import numpy as np
from scipy.optimize import minimize
from tqdm.auto import tqdm

from ilcl_lite.envs import navigation as nav
from ilcl_lite.envs.experts import MARGIN, NavigationExpert, rollout
from ilcl_lite.logic import robustness
from ilcl_lite.task_specs import get_task

TASK = "navigation-gt1"
RESULTS = Path(__file__).resolve().parent / "results" / "expert_optimality.md"
PG_DIST = get_task(TASK).feature_names.index("pG_dist")
GT = get_task(TASK).gt_formula()
WINDOW = 3
"""Green steps tried: the planner's +- WINDOW (each is one SLSQP solve of ~50 variables)."""
# Repository paths read that other benchmark scripts write, and paths written (benchmarks/ORDER).
NEEDS: list[str] = []
WRITES: list[str] = ["benchmarks/diagnostics/results/expert_optimality.md"]


@dataclass
class Layout:
    """One train layout of GT1: start, goal (2,), disc centres (2,) and radii, size, horizon."""

    start: np.ndarray
    goal: np.ndarray
    red: tuple[np.ndarray, float]
    green: tuple[np.ndarray, float]
    blue: tuple[np.ndarray, float]
    size: float
    horizon: int

    @classmethod
    def of(cls, env) -> "Layout":
        e = env.unwrapped
        (rc,), (rr,) = e.regions.of(nav.RED)
        (gc,), (gr,) = e.regions.of(nav.GREEN)
        (bc,), (br,) = e.regions.of(nav.BLUE)
        return cls(np.asarray(e.start, float), np.asarray(e.goal, float), (rc, float(rr)),
                   (gc, float(gr)), (bc, float(br)), float(e.size), int(e.horizon))


def positions(layout: Layout, a: np.ndarray) -> np.ndarray:
    """Positions p_1..p_T (T, 2) of actions a (T, 2) from the start (walls not applied)."""
    return layout.start + np.cumsum(a.reshape(-1, 2), axis=0)


def _return_and_grad(layout: Layout, z: np.ndarray) -> tuple[float, np.ndarray]:
    """sum_t 1 - tanh(5 |p_t - goal|) and its gradient in the flat actions z (2T,)."""
    diff = positions(layout, z) - layout.goal
    dist = np.maximum(np.linalg.norm(diff, axis=1), 1e-12)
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


def _constraints(layout: Layout, t_green: int, speed_limit: bool) -> list[dict]:
    """SLSQP inequality constraints (>= 0) of GT1 with margin MARGIN, green reached at t_green."""
    T, m = layout.horizon, MARGIN
    (rc, rr), (gc, gr), (bc, br) = layout.red, layout.green, layout.blue
    steps = np.arange(1, T + 1)
    tri = np.kron(np.tril(np.ones((T, T))), np.eye(2))              # d p / d z, (2T, 2T)
    cons = [
        {"type": "ineq", "fun": lambda z: _clearance(layout, z, rc, steps, offset=rr + 0.2 + m)[0],
         "jac": lambda z: _clearance(layout, z, rc, steps, offset=rr + 0.2 + m)[1]},
        {"type": "ineq", "fun": lambda z: _clearance(layout, z, gc, [t_green], -1.0,
                                                     gr + 0.08 - m)[0],
         "jac": lambda z: _clearance(layout, z, gc, [t_green], -1.0, gr + 0.08 - m)[1]},
        {"type": "ineq", "fun": lambda z: np.r_[positions(layout, z).ravel(),
                                                layout.size - positions(layout, z).ravel()],
         "jac": lambda z: np.vstack([tri, -tri])},
    ]
    if t_green > 1:                                # blue before green (p_0 is the start)
        before = np.arange(1, t_green)
        cons.append({"type": "ineq",
                     "fun": lambda z: _clearance(layout, z, bc, before, offset=br + 0.25 + m)[0],
                     "jac": lambda z: _clearance(layout, z, bc, before, offset=br + 0.25 + m)[1]})
    if speed_limit:
        v2, pairs = nav.V_MAX ** 2, np.kron(np.eye(T), np.ones((1, 2)))   # row t: a_t's entries
        cons.append({"type": "ineq", "fun": lambda z: v2 - np.sum(z.reshape(-1, 2) ** 2, axis=1),
                     "jac": lambda z: -2.0 * pairs * z.reshape(1, -1)})
    return cons


def best_gt_actions(layout: Layout, init: np.ndarray, green_steps, speed_limit: bool = False):
    """The highest-return GT1 action sequence found: (actions (T, 2), t_green, converged) with
    actions None if no solve converged.

    SLSQP from ``init`` (T, 2) for every green step in ``green_steps``; only converged optima
    count (the caller replays them in the env); ``converged``: how many solves did."""
    T = layout.horizon
    bounds = [(-nav.V_MAX, nav.V_MAX)] * (2 * T)
    best, best_ret, converged = (None, None), -np.inf, 0
    for t_green in green_steps:
        res = minimize(lambda z: tuple(-x for x in _return_and_grad(layout, z)),
                       np.clip(init, -nav.V_MAX, nav.V_MAX).ravel(), jac=True, method="SLSQP",
                       bounds=bounds, constraints=_constraints(layout, t_green, speed_limit),
                       options={"maxiter": 1000, "ftol": 1e-10})
        converged += bool(res.success)
        if res.success and -res.fun > best_ret:
            best, best_ret = (res.x.reshape(T, 2), t_green), -res.fun
    return (*best, converged)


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
    return float(robustness(GT, np.asarray(tr.states)[None])[0]), float(np.sum(tr.rewards))


def measure(env, seed: int) -> dict:
    """Planners and optima of one layout: returns, robustness, green steps, mean step length."""
    row, inits = {"seed": seed}, {}
    for name, norm in (("box", "chebyshev"), ("planner", "euclidean")):
        tr = rollout(env, NavigationExpert(norm=norm), seed=seed)
        states = np.asarray(tr.states)
        inits[name] = np.asarray(tr.actions)
        row |= {name: float(np.sum(tr.rewards)),
                f"{name}_rho": float(robustness(GT, states[None])[0]),
                f"{name}_green": int(np.argmax(states[:, PG_DIST] < 0.08)),
                f"{name}_step": float(np.mean(np.linalg.norm(tr.actions, axis=1)))}
    layout = Layout.of(env)
    for name, limit, starts in (("optimum", False, ("planner", "box")),
                                ("optimum_speed", True, ("planner",))):
        solves = []
        for start in starts:                      # SLSQP from each planner (a local search)
            g = row[f"{start}_green"]
            steps = range(max(1, g - WINDOW), min(layout.horizon, g + WINDOW + 1))
            solves.append(best_gt_actions(layout, inits[start], steps, limit))
        converged = sum(c for _, _, c in solves)
        found = [(a, t) for a, t, _ in solves if a is not None]
        actions, t_green = max(found, key=lambda f: _return_and_grad(layout, f[0].ravel())[0],
                               default=(None, None))
        rho, ret = replay(env, seed, actions) if actions is not None else (np.nan, np.nan)
        ok = actions is not None and rho > 0
        row |= {name: ret if ok else np.nan, f"{name}_rho": rho,
                f"{name}_green": t_green if ok else -1, f"{name}_converged": converged,
                f"{name}_step": float(np.mean(np.linalg.norm(actions, axis=1))) if ok else np.nan}
    return row


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--layouts", type=int, default=20, help="train layouts (reset seeds 0..n-1)")
    args = ap.parse_args()
    env = gym.make(get_task(TASK).env_id, split="train")
    rows = []
    for seed in tqdm(range(args.layouts), desc="layouts", unit="layout"):
        r = measure(env, seed)
        rows.append(r)
        tqdm.write(f"layout {seed:2d}: planner {r['planner']:.3f} (rho {r['planner_rho']:.3f}, "
                   f"green at {r['planner_green']}) | GT optimum {r['optimum']:.3f} "
                   f"({100 * (r['optimum'] / r['planner'] - 1):+.1f}%, green at "
                   f"{r['optimum_green']}) | box planner {r['box']:.3f} "
                   f"({100 * (r['box'] / r['planner'] - 1):+.1f}%) | at |a| <= V_MAX "
                   f"{r['optimum_speed']:.3f} "
                   f"({100 * (r['optimum_speed'] / r['planner'] - 1):+.1f}%); solves converged "
                   f"{r['optimum_converged']} of {4 * WINDOW + 2} / "
                   f"{r['optimum_speed_converged']} of {2 * WINDOW + 1}")
    gain = np.array([r["optimum"] / r["planner"] - 1 for r in rows]) * 100
    gain_speed = np.array([r["optimum_speed"] / r["planner"] - 1 for r in rows]) * 100
    gain_box = np.array([r["box"] / r["planner"] - 1 for r in rows]) * 100
    box_gap = np.array([r["optimum"] / r["box"] - 1 for r in rows]) * 100
    failed = int(np.sum(np.isnan(gain)) + np.sum(np.isnan(gain_speed)))
    summary = (f"mean return gain of the best GT path over the planner: {np.nanmean(gain):+.1f}% "
               f"(min {np.nanmin(gain):+.1f}%, max {np.nanmax(gain):+.1f}%); the box-speed "
               f"planner gains {np.mean(gain_box):+.1f}% (max {np.max(gain_box):+.1f}%) and is "
               f"{np.nanmean(box_gap):+.1f}% (max {np.nanmax(box_gap):+.1f}%) below the "
               f"optimum; at the planner's "
               f"speed limit |a| <= V_MAX: {np.nanmean(gain_speed):+.1f}% over {len(rows)} "
               f"layouts ({failed} optimisations without a GT-satisfying replay; SLSQP solves "
               f"converged: {sum(r['optimum_converged'] for r in rows)} of "
               f"{len(rows) * (4 * WINDOW + 2)} and "
               f"{sum(r['optimum_speed_converged'] for r in rows)} of "
               f"{len(rows) * (2 * WINDOW + 1)})")
    print(summary)
    lines = [f"# Is the {TASK} expert reward-optimal under GT?", "",
             "Written by `python benchmarks/diagnostics/expert_optimality.py "
             f"--layouts {args.layouts}`. "
             "Returns of the noise-free planner expert, of the box-speed planner "
             "(Chebyshev lengths, walked at the action box's top speed) and of the best "
             f"GT1-satisfying action sequence SLSQP finds from either (margin {MARGIN} on every "
             "threshold, as the planner; replayed in the env), per train layout (reset seed). "
             "Step: mean |a| per step "
             f"(V_MAX = {nav.V_MAX}; the box allows {nav.V_MAX * 2 ** 0.5:.3f} diagonally), "
             "holding at the goal included; converged: SLSQP solves (of "
             f"{2 * WINDOW + 1} green steps per start) that converged.",
             "", summary, "",
             "| layout | planner return | green step | step | GT optimum | gain % | green step "
             "| step | converged | box planner | gain % | green step | optimum at V_MAX | gain % "
             "| converged |",
             "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r, g, gs, gb in zip(rows, gain, gain_speed, gain_box):
        lines.append(f"| {r['seed']} | {r['planner']:.3f} | {r['planner_green']} | "
                     f"{r['planner_step']:.3f} | {r['optimum']:.3f} | {g:+.1f} | "
                     f"{r['optimum_green']} | {r['optimum_step']:.3f} | {r['optimum_converged']} | "
                     f"{r['box']:.3f} | {gb:+.1f} | {r['box_green']} | "
                     f"{r['optimum_speed']:.3f} | {gs:+.1f} | {r['optimum_speed_converged']} |")
    RESULTS.write_text("\n".join(lines) + "\n")
    print(f"wrote {RESULTS}")


if __name__ == "__main__":
    main()
