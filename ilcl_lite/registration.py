"""The gymnasium ids of the tasks and their registration; imports only gymnasium and task_specs.

``import ilcl_lite`` registers the ids (the env classes are entry-point strings, so pymunk, MuJoCo
and torch load only when an env is made).  Gymnasium 1.x has no plugin entry points: without an
import of ``ilcl_lite``, name the module in the id, ``gymnasium.make("ilcl_lite:<id>")``.
"""

from __future__ import annotations

import gymnasium as gym

from .task_specs import get_task

__all__ = ["ENV_ENTRY_POINTS", "register_envs", "make_task_env"]

ENV_ENTRY_POINTS = {
    "ilcl_lite/Navigation-GT1-v0": ("ilcl_lite.envs.navigation:NavigationEnv",
                                    {"task": "navigation-gt1"}),
    "ilcl_lite/Navigation-GT2-v0": ("ilcl_lite.envs.navigation:NavigationEnv",
                                    {"task": "navigation-gt2"}),
    "ilcl_lite/Wiping-v0": ("ilcl_lite.envs.wiping:WipingEnv", {}),
    "ilcl_lite/PegInShallowHole-v0": ("ilcl_lite.envs.peg:PegInShallowHoleEnv", {}),
}
"""id -> (entry point ``module:class``, constructor kwargs); each env also takes ``split=``."""


def register_envs() -> None:
    """Register every task id with gymnasium (does nothing for ids already registered)."""
    for env_id, (entry_point, kwargs) in ENV_ENTRY_POINTS.items():
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point=entry_point, kwargs=dict(kwargs),
                         disable_env_checker=False)


def make_task_env(task: str, split: str = "train", **kwargs) -> gym.Env:
    """``gymnasium.make`` for a task name (``navigation-gt1``, ``navigation-gt2``, ``wiping``,
    ``peg``)."""
    spec = get_task(task)
    if spec.env_id not in ENV_ENTRY_POINTS:
        raise ValueError(f"task {task!r} has no environment in ilcl_lite.envs yet ({spec.env_id})")
    register_envs()
    return gym.make(spec.env_id, split=split, **kwargs)
