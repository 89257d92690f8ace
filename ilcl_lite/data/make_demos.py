"""Regenerate the shipped demonstrations: ``python -m ilcl_lite.data.make_demos --task TASK``.

For each task the scripted expert (``ilcl_lite.envs.experts``; the navigation expert, the
box-speed planner, varies its margins and acts with noise drawn from
``np.random.default_rng([base_seed, 2])``) is rolled out
on the train split from reset seeds drawn from ``np.random.default_rng([base_seed, 0])``; a
rollout is kept only if it satisfies the GT constraint (robustness > 0, float64) until
``n_demos`` are kept (the paper's
counts: 20 per navigation constraint, 100 for wiping and for peg-in-shallow-hole, task ``peg``,
whose unconstrained policy is the straight insertion). The acceptance rate is stored. The
unconstrained rollouts (``N_UNCONSTRAINED`` per task, seeds from ``[base_seed, 1]``) are kept
as they come. Everything is deterministic and the files are written with fixed zip timestamps,
so a rerun reproduces them bit-for-bit (``--check`` verifies that without writing).
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

import numpy as np
from tqdm.auto import tqdm

from ..envs import make_expert, make_task_env, make_unconstrained, rollout
from ..task_specs import get_task
from . import Demos, data_dir, save_npz

__all__ = ["generate", "BASE_SEEDS", "N_UNCONSTRAINED", "TASKS_WITH_DEMOS", "main"]

logger = logging.getLogger(__name__)

TASKS_WITH_DEMOS = ("navigation-gt1", "navigation-gt2", "wiping", "peg")
BASE_SEEDS = {"navigation-gt1": 1001, "navigation-gt2": 1002, "wiping": 1003, "peg": 1004}
N_UNCONSTRAINED = 20
MAX_ATTEMPTS_FACTOR = 20


def generate(task: str, kind: str = "expert", n: int | None = None, base_seed: int | None = None,
             progress: bool = False) -> Demos:
    """Roll out the expert (``kind="expert"``, GT-filtered) or the unconstrained policy."""
    from ..logic import robustness

    if task not in TASKS_WITH_DEMOS:
        raise ValueError(f"no demonstration generator for task {task!r} "
                         f"(known: {', '.join(TASKS_WITH_DEMOS)})")
    if kind not in ("expert", "unconstrained"):
        raise ValueError(f"kind must be 'expert' or 'unconstrained', got {kind!r}")
    spec = get_task(task)
    phi = spec.gt_formula()
    n = (spec.n_demos if kind == "expert" else N_UNCONSTRAINED) if n is None else int(n)
    base_seed = BASE_SEEDS[task] if base_seed is None else int(base_seed)
    env = make_task_env(task, split="train")
    policy = (make_expert(task, rng=np.random.default_rng([base_seed, 2])) if kind == "expert"
              else make_unconstrained(task))
    max_attempts = n * MAX_ATTEMPTS_FACTOR if kind == "expert" else n
    seeds = np.random.default_rng([base_seed, 0 if kind == "expert" else 1]).integers(
        0, 2**31 - 1, size=max_attempts)
    kept, attempts = [], 0
    bar = tqdm(total=n, desc=f"{task} {kind}", disable=not progress)
    for seed in seeds:
        if len(kept) == n:
            break
        attempts += 1
        tr = rollout(env, policy, int(seed))
        rho = float(robustness(phi, tr.states))
        if kind == "unconstrained" or rho > 0:
            kept.append((tr, rho))
            bar.update(1)
    bar.close()
    if len(kept) < n:
        raise RuntimeError(
            f"{task}: only {len(kept)} of {attempts} expert rollouts satisfy GT; wanted {n}")
    demos = Demos(
        task=task, kind=kind,
        states=np.stack([t.states for t, _ in kept]),
        actions=np.stack([t.actions for t, _ in kept]),
        rewards=np.stack([t.rewards for t, _ in kept]),
        seeds=np.array([t.seed for t, _ in kept], dtype=np.int64),
        robustness=np.array([r for _, r in kept]), env_config=env.unwrapped.config(),
        acceptance_rate=len(kept) / attempts, n_attempts=attempts, base_seed=base_seed,
    )
    env.close()
    return demos


def _write(demos: Demos, out: Path, check: bool) -> bool:
    path = out / demos.task / ("demos.npz" if demos.kind == "expert" else "unconstrained.npz")
    tmp = path.with_suffix(".npz.tmp")
    save_npz(tmp, demos.to_arrays())
    new = tmp.read_bytes()
    if check:
        tmp.unlink()
        same = path.exists() and path.read_bytes() == new
        logger.info("%s: %s", path, "identical" if same else "DIFFERS")
        return same
    tmp.replace(path)
    logger.info("wrote %s", path)
    return True


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m ilcl_lite.data.make_demos",
                                 description=__doc__.split("\n")[0])
    ap.add_argument("--task", action="append", choices=TASKS_WITH_DEMOS,
                    help="task to regenerate (repeatable); default: all")
    ap.add_argument("--out", type=Path, default=None,
                    help="data folder (default: the repository's data/)")
    ap.add_argument("--check", action="store_true",
                    help="regenerate in memory and compare with the files")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    out = args.out or data_dir()
    ok = True
    for task in args.task or TASKS_WITH_DEMOS:
        for kind in ("expert", "unconstrained"):
            d = generate(task, kind, progress=True)
            viol = float(np.mean(d.robustness <= 0))
            logger.info("%s %s: %d rollouts, acceptance %.3f (%d attempts), GT-violating %.2f, "
                        "mean return %.3f", task, kind, len(d), d.acceptance_rate, d.n_attempts,
                        viol, d.returns.mean())
            ok &= _write(d, out, args.check)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
