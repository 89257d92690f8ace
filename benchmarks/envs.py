"""Environment speed: env steps per second, single-threaded, against gymnasium's Pendulum-v1.

For every task and split, full episodes (reset + ``horizon`` steps, resets included in the
time) with uniformly random actions drawn beforehand, through ``gymnasium.make`` (the wrappers
a user gets). Prints steps/s (target: at least 5000 for the pymunk tasks, 2000 for the MuJoCo
peg-in-shallow-hole, 10 MuJoCo substeps per step), and the ratio to ``Pendulum-v1`` (a
numpy classic-control env, the named peer) measured the same way in the same process, plus
the expert policy's rollout rate (what ``make_demos`` pays, planner included).

Run: ``.venv/bin/python benchmarks/envs.py`` (``make bench`` runs it, benchmarks/ORDER).
"""

from __future__ import annotations

import sys
from pathlib import Path

import gymnasium as gym
import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from _timing import best_time  # noqa: E402

from ilcl_lite.envs import make_expert, rollout  # noqa: E402
from ilcl_lite.task_specs import get_task  # noqa: E402

N_STEPS = 5000
TASKS = ("navigation-gt1", "navigation-gt2", "wiping", "peg")
TARGETS = {"peg": 2000}
"""Steps/s targets other than 5000 (the MuJoCo task: Logic-CRL needs tens of thousands of steps)."""
# Repository paths read that other benchmark scripts write, and paths written (benchmarks/ORDER).
NEEDS: list[str] = []
WRITES: list[str] = []


def steps_per_second(env, horizon: int) -> float:
    rng = np.random.default_rng(0)
    acts = rng.uniform(env.action_space.low, env.action_space.high,
                       (N_STEPS, *env.action_space.shape)).astype(env.action_space.dtype)

    def run():
        env.reset(seed=0)
        t = 0
        for i in range(N_STEPS):
            env.step(acts[i])
            t += 1
            if t == horizon:
                env.reset()
                t = 0
    return N_STEPS / best_time(run, repeats=3)


def expert_steps_per_second(task: str, n_episodes: int = 20) -> float:
    env = gym.make(get_task(task).env_id, split="train")
    policy = make_expert(task)
    T = env.unwrapped.horizon

    def run():
        for s in range(n_episodes):
            rollout(env, policy, s)
    return n_episodes * T / best_time(run, repeats=2)


def main() -> None:
    peer = steps_per_second(gym.make("Pendulum-v1"), 200)
    print(f"peer  Pendulum-v1 (gymnasium classic control): {peer:9.0f} steps/s")
    print(f"{'env':34s} {'split':5s} {'steps/s':>9s} {'vs peer':>8s} {'target':>7s}")
    for task in TASKS:
        spec = get_task(task)
        for split in ("train", "test"):
            env = gym.make(spec.env_id, split=split)
            sps = steps_per_second(env, env.unwrapped.horizon)
            target = TARGETS.get(task, 5000)
            print(f"{spec.env_id:34s} {split:5s} {sps:9.0f} {sps / peer:8.2f}x "
                  f"{'ok' if sps >= target else 'SLOW':>4s}>={target}")
    for task in TASKS:
        print(f"expert rollouts {task:18s} train {expert_steps_per_second(task):9.0f} steps/s")


if __name__ == "__main__":
    main()
