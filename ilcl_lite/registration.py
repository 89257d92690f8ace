"""The gymnasium ids of the tasks and their registration; imports only gymnasium, numpy and
task_specs.

``import ilcl_lite`` registers the ids (the env classes are entry-point strings, so pymunk, MuJoCo
and torch load only when an env is made).  Gymnasium 1.x has no plugin entry points: without an
import of ``ilcl_lite``, name the module in the id, ``gymnasium.make("ilcl_lite:<id>")``.

:func:`register_task` makes a task of your own known to ``learn``, ``score`` and the CLI: it
checks the spec (a ValueError naming the field), stores it in ``task_specs.REGISTERED`` and
registers the wrapper id ``TaskSpec.make_id`` the agents make: :class:`TaskEnv`, your env with
the observation mapped to the features, a fixed horizon (``horizon_train``; ``horizon_test`` in
a test environment) and ``split=`` / ``variant=`` picking the train env or a test env.
"""

from __future__ import annotations

import re
from dataclasses import replace

import gymnasium as gym
import numpy as np

from .task_specs import REGISTERED, TaskSpec, get_task, is_paper_task

__all__ = ["ENV_ENTRY_POINTS", "register_envs", "make_task_env", "register_task",
           "unregister_task", "TaskEnv"]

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
    ``peg``, or one :func:`register_task` added)."""
    spec = get_task(task)
    if not is_paper_task(spec.name):
        return gym.make(spec.make_id, split=split, **kwargs)
    if spec.env_id not in ENV_ENTRY_POINTS:
        raise ValueError(f"task {task!r} has no environment in ilcl_lite.envs yet ({spec.env_id})")
    register_envs()
    return gym.make(spec.env_id, split=split, **kwargs)


# --------------------------------------------------------------------------------------------
class TaskEnv(gym.Env):
    """A registered task's environment as the agents need it (the env of ``TaskSpec.make_id``).

    Wraps ``gym.make(env_id, **kwargs)`` of the train env (``split="train"``) or of test env
    ``variant`` (``split="test"``): observations are the features (k,) float64 (``features`` of
    the observation, or the observation itself), every episode lasts exactly ``horizon`` steps
    (truncated at ``horizon``; an inner env that terminates earlier raises a ValueError, the
    agents here need fixed-horizon episodes).
    """

    metadata = {"render_modes": []}

    def __init__(self, task: str, split: str = "train", variant: int | None = None):
        spec = get_task(task)
        if split not in ("train", "test"):
            raise ValueError(f"split must be 'train' or 'test', got {split!r}")
        if split == "train":
            if variant is not None:
                raise ValueError("variant picks a test environment: pass split='test'")
            env_id, kwargs, self.horizon = spec.env_id, dict(spec.env_kwargs), spec.horizon_train
        else:
            n = len(spec.test_envs)
            v = 0 if variant is None else int(variant)
            if not 0 <= v < n:
                raise ValueError(f"task {spec.name!r} has {n} test environments "
                                 f"(TaskSpec.test_envs); variant {variant} is not one")
            env_id, kwargs = spec.test_envs[v]
            self.horizon = spec.horizon_test or spec.horizon_train
        self.spec_task = spec
        self.inner = gym.make(env_id, **kwargs)
        self.action_space = self.inner.action_space
        k = spec.state_dim
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (k,), np.float64)
        self._t = 0

    def _features(self, obs) -> np.ndarray:
        spec = self.spec_task
        x = np.asarray(obs if spec.features is None else spec.features(obs), dtype=np.float64)
        if x.shape != (spec.state_dim,):
            what = "features(observation)" if spec.features is not None else "the observation"
            raise ValueError(f"task {spec.name!r}: {what} has shape {x.shape} but "
                             f"feature_names names {spec.state_dim} features")
        return x

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        obs, info = self.inner.reset(seed=seed, options=options)
        self._t = 0
        return self._features(obs), info

    def step(self, action):
        obs, r, terminated, truncated, info = self.inner.step(action)
        self._t += 1
        if (terminated or truncated) and self._t < self.horizon:
            raise ValueError(f"task {self.spec_task.name!r}: the env ended at step {self._t} "
                             f"of horizon {self.horizon}; ILCL needs fixed-horizon episodes "
                             f"(make the env run {self.horizon} steps, or lower the horizon)")
        return self._features(obs), float(r), False, self._t >= self.horizon, info

    def close(self):
        self.inner.close()


_NAME = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.]*(-[A-Za-z0-9_.]+)*$")


def _entry(task: str, split: str = "train", variant: int | None = None) -> TaskEnv:
    return TaskEnv(task, split=split, variant=variant)


def _normalised(spec: TaskSpec) -> TaskSpec:
    """``spec`` with tuples for names and test envs, every field checked (ValueError naming
    it)."""
    if not isinstance(spec, TaskSpec):
        raise ValueError(f"register_task takes a TaskSpec, got {type(spec).__name__}")
    if not isinstance(spec.name, str) or not _NAME.match(spec.name) or \
            spec.name.lower().endswith(tuple(f"-v{i}" for i in range(10))):
        raise ValueError(f"TaskSpec.name must be letters, digits, '_', '.' and '-' (no '-vN' "
                         f"suffix), got {spec.name!r}")
    if is_paper_task(spec.name):
        raise ValueError(f"TaskSpec.name {spec.name!r} is one of the paper's tasks; pick another")
    if not isinstance(spec.env_id, str) or not spec.env_id:
        raise ValueError(f"TaskSpec.env_id must be a gymnasium id, got {spec.env_id!r}")
    if isinstance(spec.feature_names, str):
        raise ValueError("TaskSpec.feature_names must be a sequence of names, not one string")
    names = tuple(spec.feature_names)
    if not names or not all(isinstance(n, str) and n.isidentifier() for n in names):
        raise ValueError(f"TaskSpec.feature_names must be non-empty identifiers, got {names}")
    if len(set(names)) != len(names):
        raise ValueError(f"TaskSpec.feature_names has duplicates: {names}")
    for field_name in ("horizon_train", "horizon_test"):
        h = getattr(spec, field_name)
        if h is None and field_name == "horizon_test":
            continue
        if isinstance(h, bool) or not isinstance(h, (int, np.integer)) or h < 1:
            raise ValueError(f"TaskSpec.{field_name} must be an int >= 1, got {h!r}")
    if spec.features is not None and not callable(spec.features):
        raise ValueError(f"TaskSpec.features must be a function observation -> features, got "
                         f"{type(spec.features).__name__}")
    if not isinstance(spec.env_kwargs, dict):
        raise ValueError(f"TaskSpec.env_kwargs must be a dict, got {spec.env_kwargs!r}")
    tests = []
    for i, t in enumerate(spec.test_envs):
        if isinstance(t, str):
            t = (t, {})
        if not (isinstance(t, tuple) and len(t) == 2 and isinstance(t[0], str)
                and isinstance(t[1], dict)):
            raise ValueError(f"TaskSpec.test_envs[{i}] must be a gymnasium id or (id, kwargs), "
                             f"got {t!r}")
        tests.append((t[0], dict(t[1])))
    if spec.gt_constraint is not None:
        from .logic import parse
        if not isinstance(spec.gt_constraint, str):
            raise ValueError(f"TaskSpec.gt_constraint must be formula text or None, got "
                             f"{spec.gt_constraint!r}")
        try:
            parse(spec.gt_constraint, names=names)
        except ValueError as e:
            raise ValueError(f"TaskSpec.gt_constraint {spec.gt_constraint!r}: {e}") from None
    return replace(spec, feature_names=names, test_envs=tuple(tests),
                   env_kwargs=dict(spec.env_kwargs), horizon_train=int(spec.horizon_train))


def _check_env(spec: TaskSpec, split: str, variant: int | None) -> None:
    """One episode of random actions (seed 0) of a split: the env makes, its action space is a
    bounded 1-D Box, the features have the named size, it runs the whole horizon."""
    where = "env_id" if split == "train" else f"test_envs[{variant}]"
    try:
        env = TaskEnv(spec.name, split=split, variant=variant)
    except gym.error.Error as e:
        raise ValueError(f"TaskSpec.{where}: gymnasium cannot make it ({e})") from None
    try:
        space = env.action_space
        if not isinstance(space, gym.spaces.Box) or len(space.shape) != 1 or \
                not (np.isfinite(space.low).all() and np.isfinite(space.high).all()):
            raise ValueError(f"TaskSpec.{where}: the agents need a bounded 1-D Box action "
                             f"space, the env has {space}")
        declared = getattr(env.inner.unwrapped, "horizon", None)
        if declared is not None and int(declared) != env.horizon:
            name = "horizon_train" if split == "train" else "horizon_test"
            raise ValueError(f"TaskSpec.{name} = {env.horizon} but the env's horizon is "
                             f"{int(declared)}")
        space.seed(0)
        env.reset(seed=0)
        for _ in range(env.horizon):
            env.step(space.sample())
    except ValueError as e:
        msg = str(e)
        raise ValueError(msg if msg.startswith("TaskSpec.") else f"TaskSpec.{where}: {msg}") \
            from None
    finally:
        env.close()


def register_task(spec: TaskSpec, replace: bool = False) -> TaskSpec:
    """Make a task of your own known to ``learn``, ``score`` and the CLI; returns the stored
    (normalised) spec.

    The spec is checked field by field (a ValueError naming the field): a name that is not the
    paper's, a gymnasium ``env_id`` with a bounded 1-D Box action space whose observation (or
    ``features(observation)``) has ``len(feature_names)`` entries and that runs
    ``horizon_train`` steps without terminating (one episode of random actions, seed 0, is
    played), a ``gt_constraint`` that parses with the feature names, the ``test_envs``.  A
    name already registered raises unless ``replace=True`` (then the new spec replaces it, for
    the notebook cell you run twice).
    """
    spec = _normalised(spec)
    if spec.name in REGISTERED and not replace:
        raise ValueError(f"task {spec.name!r} is already registered; pass replace=True to "
                         f"replace it")
    old = REGISTERED.get(spec.name)
    REGISTERED[spec.name] = spec
    if spec.make_id in gym.registry:
        del gym.registry[spec.make_id]
    gym.register(id=spec.make_id, entry_point=_entry, kwargs={"task": spec.name},
                 disable_env_checker=True)
    try:
        _check_env(spec, "train", None)
        for v in range(len(spec.test_envs)):
            _check_env(spec, "test", v)
    except BaseException:
        if old is None:
            unregister_task(spec.name)
        else:
            REGISTERED[spec.name] = old
        raise
    return spec


def unregister_task(name: str) -> None:
    """Forget a task :func:`register_task` added (and its wrapper id)."""
    spec = REGISTERED.pop(name, None)
    if spec is None:
        raise ValueError(f"task {name!r} is not registered")
    if spec.make_id in gym.registry:
        del gym.registry[spec.make_id]
