"""PID Lagrangian vs dual gradient ascent for Logic-CRL's multiplier, chosen by measurement.

The same agent (``CRLConfig()`` defaults, the navigation test budget of
``tests/test_crl_navigation.py``: 40k env steps) on Navigation-GT1 under the GT constraint,
three seeds per multiplier update.  Printed per run: VR / REW / TR of 200 deterministic episodes,
and the behaviour of lambda over the rollout batches -- its peak, its final value, how often its
direction of change flips (oscillation) and the share of batches whose violation rate exceeds
the d the multiplier enforces.  The means decide ``CRLConfig.lagrangian``'s default.

    python benchmarks/diagnostics/lagrange.py [--steps 40000] [--seeds 0 1 2] [--kinds pid gradient]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from ilcl_lite.data import load_demos
from ilcl_lite.harness import lower_rewards
from ilcl_lite.metrics import evaluate
from ilcl_lite.rl import CRLConfig, train
from ilcl_lite.task_specs import get_task

TASK = "navigation-gt1"
# Repository paths read that other benchmark scripts write, and paths written (benchmarks/ORDER).
NEEDS: list[str] = []
WRITES: list[str] = []


def lambda_stats(lam: np.ndarray) -> dict:
    """Peak, final value and direction flips of a multiplier trace (one value per batch)."""
    dl = np.diff(lam)
    moving = np.sign(dl[np.abs(dl) > 1e-9])
    return {"peak": float(lam.max()), "final": float(lam[-1]),
            "flips": int(np.sum(moving[1:] != moving[:-1]))}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--steps", type=int, default=40_000)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--kinds", nargs="+", default=["pid", "gradient"])
    args = ap.parse_args()
    spec = get_task(TASK)
    phi, demos = spec.gt_formula(), load_demos(TASK)
    print(f"Logic-CRL on {TASK}, {args.steps} env steps, defaults except the multiplier update")
    print(f"{'update':9s} {'seed':>4s} {'VR%':>6s} {'REW':>6s} {'TR':>7s} {'lam peak':>8s} "
          f"{'final':>6s} {'flips':>5s} {'batches VR>0':>12s} {'train s':>7s}")
    rows = {k: [] for k in args.kinds}
    for seed in args.seeds:
        for kind in args.kinds:                       # interleaved: load changes hit both
            t0 = time.perf_counter()
            pol = train(spec.env_id, phi, CRLConfig(total_steps=args.steps, lagrangian=kind,
                                                    progress=False), demos=demos, seed=seed)
            wall = time.perf_counter() - t0
            ro = pol.sample(200, seed=10_000)
            m = evaluate(phi, ro.states, ro.rewards, demos.rewards, lower_rewards(TASK))
            st = lambda_stats(np.asarray(pol.history["lambda"]))
            late = np.asarray(pol.history["vr"])[len(pol.history["vr"]) // 2:]
            viol = float(np.mean(late > 0))
            rows[kind].append((m.vr, m.rew, m.tr, st["flips"], viol))
            print(f"{kind:9s} {seed:4d} {m.vr:6.1f} {m.rew:6.3f} {m.tr:7.4f} {st['peak']:8.3f} "
                  f"{st['final']:6.3f} {st['flips']:5d} {100 * viol:11.0f}% {wall:7.0f}",
                  flush=True)
    print("means over seeds (batches VR>0: share of the second half's rollout batches with a "
          "violation):")
    for kind, r in rows.items():
        a = np.array(r)
        print(f"  {kind:9s} VR {a[:, 0].mean():5.1f}%  REW {a[:, 1].mean():.3f}  "
              f"TR {a[:, 2].mean():.4f}  flips {a[:, 3].mean():.1f}  "
              f"batches VR>0 {100 * a[:, 4].mean():.0f}%  (VR max {a[:, 0].max():.1f}%)")


if __name__ == "__main__":
    main()
