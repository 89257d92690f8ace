"""Is a task's scripted expert reward-optimal under GT?  Its return against the best GT behaviour.

Eq. (3) of the paper recovers the true constraint only if "the expert policy obtains the highest
reward among policies that satisfy the constraint" (section IV-A).  ``--task navigation-gt1``
(default) and ``--task wiping`` are measured; each writes its own results file.

**navigation-gt1.**  The shipped expert (``envs.experts.NavigationExpert``) is a shortest-path
planner walked at ``|a| = V_MAX``; the reward is ``1 - tanh(5 |x - x_goal|)`` per step and the
action box is ``|a_i| <= V_MAX`` per axis.  For each of ``--layouts`` train layouts (reset seeds
0, 1, ...) this script compares the return of the noise-free planner, and of the box-speed
planner (``norm="chebyshev"``: fastest path, walked at the box's top speed), with the best
return of an action sequence that satisfies GT1 with the planner's own margin
(``experts.MARGIN`` on every threshold):

    max_a  sum_t r(p_t)   with  p_t = p_0 + a_1 + ... + a_t,  |a_t,i| <= V_MAX,  p_t in [0, L]^2,
           pR_dist(p_t) >= 0.2 + m (all t),  pB_dist(p_t) >= 0.25 + m (t < t_g),
           pG_dist(p_{t_g}) <= 0.08 - m,

solved by SLSQP (analytic gradients) from each planner's actions for every green step ``t_g``
within ``WINDOW`` steps of the planner's, the best kept (a local optimum: the gap it finds is a
lower bound).  A second optimum, from the planner alone, adds its speed limit ``|a_t| <= V_MAX``
(so the gap splits into speed and route).  Every optimum is replayed in the env and kept only
if the env's own states satisfy GT (robustness > 0); its return is the env's.

**wiping.**  The physics (pymunk contacts) has no gradient, so the best GT-satisfying return is
searched two ways, on the same ``--episodes`` train initial states (those ``Policy.sample(n,
seed=EVAL_SEED)`` draws, rebuilt as ``ilcl.expert_returns`` does): a coordinate search over the
expert's settings (``WipingExpert.SETTINGS``, the values of ``WIPING_GRID``, from the shipped
settings, on the first ``--search-episodes``; a candidate counts only if every episode keeps GT
robustness >= the margin, 0 and ``SHIPPED_MARGIN``), and Logic-CRL trained under GT itself
(``--crl-steps``, shipped demonstrations in the replay, scored every ``CRL_EVERY`` steps).  The
best GT-satisfying return is the highest mean return of a policy with VR 0 on all episodes.

Prints a line per layout / candidate / checkpoint and the summary, and writes
``benchmarks/diagnostics/results/expert_optimality.md`` (navigation-gt1) or
``expert_optimality_wiping.md``.

    python benchmarks/diagnostics/expert_optimality.py [--layouts 20]
    python benchmarks/diagnostics/expert_optimality.py --task wiping [--episodes 300]
        [--search-episodes 100] [--crl-steps 60000] [--crl-seed 7]
"""

from __future__ import annotations

import argparse
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import numpy as np
from scipy.optimize import minimize
from tqdm.auto import tqdm

from ilcl_lite.envs import navigation as nav
from ilcl_lite.envs.experts import MARGIN, NavigationExpert, WipingExpert, rollout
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
WRITES: list[str] = ["benchmarks/diagnostics/results/expert_optimality.md",
                      "benchmarks/diagnostics/results/expert_optimality_wiping.md"]
REPO = Path(__file__).resolve().parents[2]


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


def head_commit() -> str:
    """The repository's short HEAD commit, ``+dirty`` if tracked files differ from it."""
    def git(*cmd):
        return subprocess.run(["git", *cmd], cwd=REPO, capture_output=True, text=True)
    commit = git("rev-parse", "--short", "HEAD").stdout.strip() or "unknown"
    return commit + ("+dirty" if git("diff", "--quiet", "HEAD").returncode else "")


def main_navigation(args):
    t0, commit = time.perf_counter(), head_commit()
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
             f"--layouts {args.layouts}` at commit {commit} in {time.perf_counter() - t0:.0f} s. "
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


# -- wiping ------------------------------------------------------------------------------------
WIPING = "wiping"
RESULTS_WIPING = RESULTS.with_name("expert_optimality_wiping.md")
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


def wiping_episodes(policy, n: int, seed: int = EVAL_SEED,
                    num_envs: int = SAMPLER_ENVS) -> tuple[np.ndarray, np.ndarray]:
    """(states (n, T+1, 9), returns (n,)) of ``policy`` from the train initial states that
    ``Policy.sample(n, seed=seed, num_envs=num_envs)`` draws (env j % E, reset j // E)."""
    e = min(int(num_envs), n)
    envs = [gym.make(get_task(WIPING).env_id, split="train") for _ in range(e)]
    trs = [rollout(envs[j % e], policy, seed=seed + j if j < e else None) for j in range(n)]
    for env in envs:
        env.close()
    return np.stack([t.states for t in trs]), np.array([t.rewards.sum() for t in trs])


def wiping_score(settings: dict, n: int) -> dict:
    """Mean return, VR [%] and min GT robustness of WipingExpert(**settings) on n episodes."""
    states, ret = wiping_episodes(WipingExpert(**settings), n)
    rho = np.atleast_1d(robustness(get_task(WIPING).gt_formula(), states))
    return {"mean": float(ret.mean()), "vr": float(100 * np.mean(rho <= 0)),
            "rho_min": float(rho.min()), "returns": ret}


def coordinate_search(start: dict, n: int, margin: float, sweeps: int = 3):
    """The best settings found by coordinate search: (settings, score on n episodes, number
    of settings evaluated).  A candidate must keep GT robustness >= ``margin`` on every
    episode; sweeps over ``WIPING_GRID`` until one improves nothing."""
    cache: dict[tuple, dict] = {}

    def score(p):
        key = tuple(sorted(p.items()))
        if key not in cache:
            cache[key] = wiping_score(p, n)
        return cache[key]

    best, cur = score(start), dict(start)
    for sweep in range(sweeps):
        improved = False
        for name, values in WIPING_GRID.items():
            for v in values:
                cand = dict(cur, **{name: v})
                sc = score(cand)
                if sc["rho_min"] >= margin and sc["rho_min"] > 0 and sc["mean"] > best["mean"]:
                    cur, best, improved = cand, sc, True
        tqdm.write(f"margin {margin}: sweep {sweep}: mean return {best['mean']:.3f} "
                   f"(rho min {best['rho_min']:.4f}, {len(cache)} settings evaluated)")
        if not improved:
            break
    return cur, best, len(cache)


def crl_under_gt(steps: int, seed: int, n: int) -> list[dict]:
    """Logic-CRL trained under GT with the shipped demonstrations: per checkpoint (every
    CRL_EVERY steps) {step, mean, vr, rho_min, expert, better, seconds} on the n evaluation
    episodes; ``expert``: the scripted expert's mean return from the same initial states,
    ``better``: share [%] of episodes where the learner out-earns it."""
    from ilcl_lite.data import load_demos
    from ilcl_lite.ilcl import expert_returns
    from ilcl_lite.rl import CRLConfig, train

    spec = get_task(WIPING)
    phi, out, t0 = spec.gt_formula(), [], time.perf_counter()
    marks = list(range(CRL_EVERY, steps + 1, CRL_EVERY))

    def checkpoint(stats):
        if marks and stats["step"] >= marks[0]:
            marks.pop(0)
            ro = stats["policy"].sample(n, seed=EVAL_SEED, num_envs=SAMPLER_ENVS)
            ret = np.asarray(ro.rewards).sum(axis=1)
            # the expert from the same initial states (a ValueError if one is not rebuilt)
            ref = expert_returns(WIPING, np.asarray(ro.states)[:, 0], seed=EVAL_SEED,
                                 num_envs=SAMPLER_ENVS)
            rho = np.atleast_1d(robustness(phi, np.asarray(ro.states)))
            out.append({"step": int(stats["step"]), "mean": float(ret.mean()),
                        "vr": float(100 * np.mean(rho <= 0)), "rho_min": float(rho.min()),
                        "expert": float(ref.mean()), "better": float(100 * np.mean(ret > ref)),
                        "seconds": time.perf_counter() - t0})
            tqdm.write(f"Logic-CRL under GT, step {out[-1]['step']}: mean return "
                       f"{out[-1]['mean']:.3f}, VR {out[-1]['vr']:.1f}%, out-earns the expert "
                       f"in {out[-1]['better']:.1f}% of episodes ({out[-1]['seconds']:.0f}s)")
        return False

    train(spec.env_id, phi, CRLConfig(total_steps=steps, progress=False),
          demos=load_demos(WIPING), seed=seed, callback=checkpoint)
    return out


def main_wiping(args):
    t0 = time.perf_counter()
    commit = head_commit()
    shipped = WipingExpert().settings()
    train_settings = {k: shipped[k] for k in WIPING_GRID}
    expert = wiping_score(train_settings, args.episodes)
    print(f"shipped expert: mean return {expert['mean']:.3f}, VR {expert['vr']:.1f}%, "
          f"rho min {expert['rho_min']:.4f} on {args.episodes} episodes")
    rows = [("shipped expert", shipped, expert, None)]
    for margin in (SHIPPED_MARGIN, 0.0):
        found, _, evaluated = coordinate_search(train_settings, args.search_episodes, margin)
        sc = wiping_score(found, args.episodes)
        changed = {k: v for k, v in found.items() if v != train_settings[k]}
        rows.append((f"coordinate search, robustness >= {margin}", changed or "none", sc,
                     f"{evaluated} settings on {args.search_episodes} episodes"))
    curve = crl_under_gt(args.crl_steps, args.crl_seed, args.episodes) if args.crl_steps else []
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
    lines = [f"# Is the {WIPING} expert reward-optimal under GT?", "",
             "Written by `python benchmarks/diagnostics/expert_optimality.py --task wiping "
             f"--episodes {args.episodes} --search-episodes {args.search_episodes} "
             f"--crl-steps {args.crl_steps} --crl-seed {args.crl_seed}` at commit {commit} in "
             f"{wall:.0f} s. Every row is scored on the same {args.episodes} train initial "
             f"states (those `Policy.sample({args.episodes}, seed={EVAL_SEED})` draws); mean "
             "return, VR under GT and the smallest GT robustness over the episodes. The search "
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
    RESULTS_WIPING.write_text("\n".join(lines) + "\n")
    print(f"wrote {RESULTS_WIPING}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--task", choices=(TASK, WIPING), default=TASK)
    ap.add_argument("--layouts", type=int, default=20,
                    help="navigation-gt1: train layouts (reset seeds 0..n-1)")
    ap.add_argument("--episodes", type=int, default=300,
                    help="wiping: evaluation episodes (train initial states)")
    ap.add_argument("--search-episodes", type=int, default=100,
                    help="wiping: episodes the coordinate search decides on (the first ones)")
    ap.add_argument("--crl-steps", type=int, default=60_000,
                    help="wiping: env steps of Logic-CRL under GT (0: no run)")
    ap.add_argument("--crl-seed", type=int, default=7, help="wiping: seed of the Logic-CRL run")
    args = ap.parse_args()
    for flag in ("layouts", "episodes", "search_episodes"):
        if getattr(args, flag) < 1:
            ap.error(f"--{flag.replace('_', '-')} must be >= 1")
    if args.search_episodes > args.episodes:
        ap.error("--search-episodes must be <= --episodes")
    if args.crl_steps < 0:
        ap.error("--crl-steps must be >= 0")
    (main_wiping if args.task == WIPING else main_navigation)(args)


if __name__ == "__main__":
    main()
