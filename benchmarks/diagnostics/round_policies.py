"""Where the round policies of a Navigation-GT1 ILCL run go after green.

Table I's paper-budget run (``benchmarks/results/table1.md``) mines formulas of Table I's shape
by rounds 4-5, yet the policies under them score REW 0.17-0.54, and Logic-CRL under GT itself
stays near REW 0.2 (``benchmarks/results/crl_navigation.md``).  This diagnostic samples every
round policy of a run folder (default: the run shipped in ``ilcl_lite/data/cached/``) on
``--n`` deterministic train-split episodes, one env per episode, so episode i is the layout of
reset seed ``--seed + i``, and measures, per round:

- GT VR, and the share of episodes that reach green (``pG_dist < 0.08``);
- among the GT-satisfying episodes: the share that *stall*, i.e. end more than ``STALL`` from
  the goal; of the stalled, the share that end against the workspace wall (within ``WALL``);
- *red in the way*: the share of episodes whose straight segment from the point where green is
  first reached to the goal passes within 0.2 of red's edge (GT's red ring). It is given for
  the stalled GT-satisfying episodes and for all GT-satisfying episodes that reach green, so the
  two can be compared.

It also draws 6 episodes of the lowest-VR round (``round_policies.png``: DFA state coloured,
GT's rings dashed).  Writes ``benchmarks/diagnostics/results/round_policies.md`` and ``.png``.

    python benchmarks/diagnostics/round_policies.py [--run FOLDER] [--n 300] [--seed 10000]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import gymnasium as gym
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ilcl_lite.course import cached_dir  # noqa: E402
from ilcl_lite.harness import git_commit  # noqa: E402
from ilcl_lite.logic import pretty, robustness  # noqa: E402
from ilcl_lite.rl.sac_lagrangian import Policy  # noqa: E402
from ilcl_lite.task_specs import get_task  # noqa: E402
from ilcl_lite.viz import draw_navigation  # noqa: E402
from ilcl_lite.viz.navigation import gt_rings  # noqa: E402

TASK = "navigation-gt1"
RESULTS = Path(__file__).resolve().parent / "results" / "round_policies.md"
STALL = 0.15
"""An episode stalls if it ends farther than this from the goal (the goal's reward 1 -
tanh(5 d) is 0.36 there)."""
WALL = 0.01
"""An end point this close to the workspace boundary is against the wall."""
RED, GREEN = 0, 1
"""Colour indices of the regions (``Regions.colors``, ``gt_rings``)."""
# Repository paths read that other benchmark scripts write, and paths written (benchmarks/ORDER).
NEEDS: list[str] = []
WRITES: list[str] = ["benchmarks/diagnostics/results/round_policies.md",
                     "benchmarks/diagnostics/results/round_policies.png"]


def segment_distance(p, a, b) -> float:
    """Distance of the point ``p`` (2,) to the segment ``a``-``b`` (2,) each."""
    ab = b - a
    t = np.clip(np.dot(p - a, ab) / max(float(np.dot(ab, ab)), 1e-12), 0.0, 1.0)
    return float(np.hypot(*(a + t * ab - p)))


def red_in_the_way(env, states: np.ndarray, green: np.ndarray, seed: int) -> np.ndarray:
    """(N,) bool: the straight segment from where episode i first reaches green (``green``
    (N, T+1) bool) to its goal passes within GT's red ring of a red disc's edge (False when
    green is never reached); episode i's layout is that of ``env`` reset with ``seed + i``."""
    ring = gt_rings(TASK)[RED]
    out = np.zeros(len(states), dtype=bool)
    for i, s in enumerate(states):
        if green[i].any():
            env.reset(seed=seed + i)
            reg = env.unwrapped.regions
            start, goal = s[green[i].argmax(), :2], s[0, 2:4]
            out[i] = any(k == RED and segment_distance(c, start, goal) < r + ring
                         for c, r, k in zip(reg.centers, reg.radii, reg.colors))
    return out


def _share(mask: np.ndarray, of: np.ndarray) -> float:
    """The share of ``mask`` among the episodes ``of`` (NaN when there are none)."""
    return float(mask[of].mean()) if of.any() else float("nan")


def round_row(policy: Policy, n: int, seed: int) -> dict:
    """The measurements of one round policy (see the module docstring)."""
    spec = get_task(TASK)
    ro = policy.sample(n, seed=seed, num_envs=n)
    S = ro.states
    ok = np.atleast_1d(robustness(spec.gt_formula(), S)) > 0
    green = S[:, :, spec.feature_names.index("pG_dist")] < gt_rings(TASK)[GREEN]
    reached = green.any(1)
    d_end = np.hypot(S[:, -1, 0] - S[:, -1, 2], S[:, -1, 1] - S[:, -1, 3])
    stalled = ok & (d_end > STALL)
    env = gym.make(spec.env_id)
    xy = S[:, -1, :2]
    wall = np.minimum(xy, env.unwrapped.size - xy).min(1) < WALL
    way = red_in_the_way(env, S, green, seed)
    env.close()
    return {"vr": 100.0 * float(1 - ok.mean()), "green": float(reached.mean()),
            "stalled": _share(stalled, ok), "wall": _share(wall, stalled),
            "way_stalled": _share(way, stalled), "way_ok": _share(way, ok & reached),
            "d_end": float(np.median(d_end[ok])) if ok.any() else float("nan"),
            "ret_ok": float(ro.rewards[ok].sum(1).mean()) if ok.any() else float("nan"),
            "states": S, "q": ro.q}


def _f(x, d=2) -> str:
    return "–" if x != x else f"{x:.{d}f}"


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--run", help="an ILCL run folder of navigation-gt1 (default: the cached run)")
    ap.add_argument("--n", type=int, default=300, help="episodes per round policy")
    ap.add_argument("--seed", type=int, default=10_000, help="reset seed of episode 0")
    args = ap.parse_args(argv)
    run = Path(args.run) if args.run else cached_dir(TASK)
    rounds = sorted(run.glob("round_*/policy.pt"), key=lambda p: int(p.parent.name[6:]))
    if not rounds:
        ap.error(f"--run: {run} holds no round_<k>/policy.pt")
    if args.n < 1:
        ap.error(f"--n must be >= 1, got {args.n}")
    t0 = time.perf_counter()
    names = get_task(TASK).feature_names
    rows = []
    for path in rounds:
        pol = Policy.load(path)
        r = round_row(pol, args.n, args.seed)
        r["k"], r["formula"] = int(path.parent.name[6:]), pretty(pol.phi, names)
        rows.append(r)
        print(f"round {r['k']}: VR {r['vr']:.1f}% green {r['green']:.2f} stalled {_f(r['stalled'])}"
              f" (wall {_f(r['wall'])}, red in the way {_f(r['way_stalled'])} vs "
              f"{_f(r['way_ok'])} of all GT-ok)  {r['formula']}", flush=True)
    best = min(rows, key=lambda r: r["vr"])
    fig, axes = plt.subplots(1, 6, figsize=(15, 2.9))
    for i, ax in enumerate(axes):
        draw_navigation(ax, TASK, args.seed + i, best["states"][i], q=best["q"][i],
                        title=f"round {best['k']}, episode {i}")
    command = "python benchmarks/diagnostics/round_policies.py " + " ".join(
        sys.argv[1:] if argv is None else argv)
    fig.tight_layout()
    fig.savefig(RESULTS.with_suffix(".png"), dpi=80,
                metadata={"Description": f"written by {command.strip()}"})
    source = "the cached run (`ilcl_lite/data/cached/navigation-gt1/`)" if not args.run \
        else f"`{args.run}`"
    lines = [
        "# Where the round policies of a Navigation-GT1 ILCL run go after green", "",
        f"Written by `{command.strip()}` at commit {git_commit()} in "
        f"{time.perf_counter() - t0:.0f} s; the round policies of {source}, {args.n} "
        f"deterministic train-split episodes each (layouts of reset seeds {args.seed}..). "
        f"*stalled*: GT-satisfying episodes ending more than {STALL} from the goal; *wall*: of "
        f"those, ending within {WALL} of the workspace boundary; *red in the way*: the straight "
        f"segment from where green is first reached to the goal passes within "
        f"{gt_rings(TASK)[RED]:g} of "
        f"red's edge, among the stalled and among all GT-satisfying episodes that reach green.",
        "", "| round | formula | GT VR % | reach green | GT-ok: stalled | stalled: at wall | "
        "stalled: red in the way | GT-ok: red in the way | GT-ok: median end distance | "
        "GT-ok: return |", "|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        lines.append(f"| {r['k']} | `{r['formula']}` | {r['vr']:.1f} | {r['green']:.2f} | "
                     f"{_f(r['stalled'])} | {_f(r['wall'])} | {_f(r['way_stalled'])} | "
                     f"{_f(r['way_ok'])} | {_f(r['d_end'], 3)} | {_f(r['ret_ok'], 1)} |")
    lines += ["", f"`round_policies.png`: episodes 0-5 of round {best['k']} (the lowest GT VR)."]
    RESULTS.write_text("\n".join(lines) + "\n")
    print(f"wrote {RESULTS} and {RESULTS.with_suffix('.png')}")


if __name__ == "__main__":
    main()
