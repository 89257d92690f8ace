"""Robustness speed: ours vs rtamt's discrete-time offline monitor, and vs a numpy floor.

For each ground-truth formula of Table I, on N = 1000 random trajectories of the task's
state dimension with T = 50, prints

- our time per trajectory (one batched call over all N), on the raw (N, T, k) array and on
  ``prepare_states`` of it (validated and made time-major once, as mining does: the raw call
  pays a strided copy of each feature it reads, which the floor below does not count; the
  line under each row gives the time of those copies alone, into preallocated arrays),
- rtamt's time per trajectory on the same data (a subset, one monitor call per trajectory),
- their ratios, and whether the raw-input ratio meets the target of at least 2000x (ours,
  rtamt and the copies are timed in ROUNDS interleaved rounds, so a change of load on the
  shared machine hits them alike; the best round of each counts),
- our time against a floor: as many elementwise numpy min/max passes over an (N, T) array as
  the formula has nodes (target: within 4x),

then the batched-parameter form (M = 256 threshold vectors at once, N = 1000 and N = 20
trajectories: mining evaluates few demonstrations against many thresholds) against the floor
at that size and against a Python loop of ``with_params`` calls.

Run: ``.venv/bin/python benchmarks/robustness.py`` (``make bench`` runs it, benchmarks/ORDER).
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
import rtamt

sys.path.insert(0, str(Path(__file__).parent))
from _timing import best_time  # noqa: E402

from ilcl_lite.logic import prepare_states, robustness, to_stl, to_text  # noqa: E402
from ilcl_lite.task_specs import TASKS  # noqa: E402

N, T, M = 1000, 50, 256
N_RTAMT = 20
TARGET = 2000        # x rtamt per trajectory, on raw (N, T, k) input
ROUNDS = 7
# Repository paths read that other benchmark scripts write, and paths written (benchmarks/ORDER).
NEEDS: list[str] = []
WRITES: list[str] = []


def rtamt_monitor(phi, k: int):
    spec = rtamt.StlDiscreteTimeOfflineSpecification()
    for i in range(k):
        spec.declare_var(f"s{i}", "float")
    spec.spec = to_stl(phi)
    spec.parse()
    return spec


def rtamt_robustness(spec, trajectories: np.ndarray) -> np.ndarray:
    out = []
    time = list(range(trajectories.shape[1]))
    for trajectory in trajectories:
        data = {"time": time}
        data.update({f"s{i}": trajectory[:, i].tolist() for i in range(trajectory.shape[1])})
        out.append(spec.evaluate(data)[0][1])
    return np.array(out)


def floor_time(n_nodes: int, shape: tuple[int, ...]) -> float:
    """``n_nodes`` elementwise numpy min/max passes over arrays of ``shape``."""
    rng = np.random.default_rng(1)
    a, b = rng.random(shape), rng.random(shape)

    def passes():
        for i in range(n_nodes):
            (np.minimum if i % 2 else np.maximum)(a, b)

    return best_time(passes, repeats=7)


def interleaved_best(fns: dict[str, Callable[[], object]], rounds: int = ROUNDS,
                     repeats: dict[str, int] | None = None) -> dict[str, float]:
    """Best wall time (s) of each callable over ``rounds`` rounds that each run every callable in
    turn (``repeats[name]`` times, default 1), so the ratios compare like with like."""
    best = dict.fromkeys(fns, float("inf"))
    for _ in range(rounds):
        for name, fn in fns.items():
            elapsed = best_time(fn, repeats=(repeats or {}).get(name, 1))
            best[name] = min(best[name], elapsed)
    return best


def random_trajectories(spec, rng) -> np.ndarray:
    states = rng.uniform(0.0, 1.0, size=(N, T, spec.state_dim))
    if spec.name == "peg":
        states[..., 8] *= 60.0       # peg angle in degrees
    if spec.name == "wiping":
        states[..., 8] *= 3.0        # contact force around the 1.6 threshold
    return states


def main() -> None:
    rng = np.random.default_rng(0)
    print(f"robustness, N={N} trajectories, T={T}; rtamt on {N_RTAMT} of them; "
          f"target: raw input at least {TARGET}x faster than rtamt per trajectory")
    print(f"{'task':15s} {'|phi|':>5s} {'raw/traj':>10s} {'prep/traj':>10s} {'rtamt/traj':>11s} "
          f"{'x rtamt':>8s} {'x rtamt':>8s} {'target':>7s} {'floor/traj':>10s} {'/floor':>7s} "
          f"{'/floor':>7s}")
    print(f"{'':15s} {'':5s} {'':>10s} {'':>10s} {'':>11s} {'raw':>8s} {'prep':>8s} "
          f"{f'{TARGET}x':>7s} {'':>10s} {'raw':>7s} {'prep':>7s}")
    met = []
    for spec in TASKS.values():
        phi = spec.gt_formula()
        states = random_trajectories(spec, rng)
        prepared = prepare_states(states)
        monitor = rtamt_monitor(phi, spec.state_dim)
        subset = states[:N_RTAMT]
        expected = rtamt_robustness(monitor, subset)
        np.testing.assert_allclose(robustness(phi, subset), expected, atol=1e-9)
        columns = sorted({atom.index for atom in phi.atoms})
        copies = np.empty((len(columns), T, N))

        def copy_columns():
            for copy, column in zip(copies, columns):
                np.copyto(copy, states[:, :, column].T)

        best = interleaved_best({"raw": lambda: robustness(phi, states),
                                 "prep": lambda: robustness(phi, prepared),
                                 "copy": copy_columns,
                                 "rtamt": lambda: rtamt_robustness(monitor, subset)},
                                repeats={"raw": 3, "prep": 3, "copy": 3})
        raw, prep, theirs = best["raw"] / N, best["prep"] / N, best["rtamt"] / N_RTAMT
        floor = floor_time(phi.size, (T, N)) / N
        ok = theirs / raw >= TARGET
        met.append((spec.name, ok))
        print(f"{spec.name:15s} {phi.size:5d} {raw * 1e6:8.3f}us {prep * 1e6:8.3f}us "
              f"{theirs * 1e6:9.1f}us {theirs / raw:7.0f}x {theirs / prep:7.0f}x "
              f"{'met' if ok else 'MISSED':>7s} "
              f"{floor * 1e6:8.3f}us {raw / floor:6.2f}x {prep / floor:6.2f}x")
        print(f"{'':15s} {to_text(phi, spec.feature_names)}")
        print(f"{'':15s} copying its {len(columns)} features time-major alone: "
              f"{best['copy'] / N * 1e6:.3f}us/traj (the {TARGET}x budget: "
              f"{theirs / TARGET * 1e6:.3f}us/traj)")
    missed = [name for name, ok in met if not ok]
    print(f"raw input >= {TARGET}x rtamt: met on {len(met) - len(missed)} of {len(met)} tasks"
          + (f" (missed: {', '.join(missed)})" if missed else ""))

    for n in (N, 20):
        print(f"\nbatched parameters, M={M} threshold vectors x N={n} trajectories, T={T} "
              "(prepared states)")
        print(f"{'task':15s} {'ours/(M*traj)':>14s} {'loop/(M*traj)':>14s} {'x loop':>7s} "
              f"{'/floor':>7s}")
        for spec in TASKS.values():
            phi = spec.gt_formula()
            states = prepare_states(random_trajectories(spec, rng)[:n])
            params = phi.params[None] + rng.normal(scale=0.05, size=(M, phi.n_params))
            ours = best_time(lambda: robustness(phi, states, params=params), repeats=3) / (M * n)
            loop = best_time(lambda: [robustness(phi.with_params(p), states) for p in params],
                             repeats=2) / (M * n)
            floor = floor_time(phi.size, (T, M, n)) / (M * n)
            print(f"{spec.name:15s} {ours * 1e9:12.2f}ns {loop * 1e9:12.2f}ns "
                  f"{loop / ours:6.2f}x {ours / floor:6.2f}x")


if __name__ == "__main__":
    main()
