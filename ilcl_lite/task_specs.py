"""The benchmark tasks of the paper (section V-A, Table I) as plain data.

One record per task name used everywhere (CLI, data folders, loaders): the state feature names
the formulas use, the ground-truth constraint exactly as Table I writes it, the horizons of the
train and test splits and the number of shipped demonstrations.  This module imports nothing
heavy, so the logic notebooks and benchmarks can use the GT formulas without the simulators.

Feature names follow the paper's symbols: ``pR_dist`` is p^R_dist, ``Ax`` is ^A x^Agt,
``pth`` is ^{Sigma_h} theta^peg (in degrees, as Table I writes its thresholds).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Mapping

__all__ = ["TaskSpec", "TASKS", "REGISTERED", "get_task", "is_paper_task", "task_names"]


@dataclass(frozen=True)
class TaskSpec:
    """A task: names, GT constraint and sizes.  The paper's four (section V-A, Table I) are in
    :data:`TASKS`; ``ilcl_lite.register_task(TaskSpec(...))`` adds one of your own (a gymnasium
    env, its feature names, demonstrations you pass to ``learn``; GT and test envs optional)."""

    name: str
    """Task name used by the CLI, the data folders, the loaders and the run folders."""
    env_id: str
    """Registered gymnasium id (``"module:Id"`` imports ``module`` first, as ``gym.make``)."""
    feature_names: tuple[str, ...]
    """Name of every state dimension, in state-vector order (what the formulas read)."""
    horizon_train: int
    """Episode length T of the train split (the demonstrations' setting)."""
    gt_constraint: str | None = None
    """Ground-truth pTLTL constraint (Table I for the paper's tasks), in our text syntax; None
    for a task without one (no GT-based VR / TR then)."""
    horizon_test: int | None = None
    """Episode length T of the test split (None: ``horizon_train``)."""
    n_demos: int = 0
    """Number of expert demonstrations the paper trains on (0: a registered task's own)."""
    features: Callable[[Any], Any] | None = field(default=None, compare=False)
    """Registered tasks: observation -> features (k,) in ``feature_names`` order (None: the
    observation is the feature vector)."""
    env_kwargs: Mapping = field(default_factory=dict, hash=False)
    """Registered tasks: ``gym.make(env_id, **env_kwargs)`` for the train split."""
    test_envs: tuple = field(default=(), hash=False)
    """Registered tasks: the test environments, each a gymnasium id or ``(id, kwargs)``
    (``variant=v`` is the v-th; ``register_task`` stores them as ``(id, dict)`` pairs)."""

    @property
    def state_dim(self) -> int:
        return len(self.feature_names)

    @property
    def has_gt(self) -> bool:
        return self.gt_constraint is not None

    @property
    def make_id(self) -> str:
        """The gymnasium id the agents make (``split=`` / ``variant=`` kwargs): ``env_id`` for
        the paper's tasks, the wrapper ``register_task`` registers for yours (features, fixed
        horizon, train / test environments)."""
        return self.env_id if is_paper_task(self.name) else f"ilcl_lite/task-{self.name}-v0"

    def gt_formula(self):
        """The GT constraint parsed with this task's feature names."""
        from .logic import parse
        if self.gt_constraint is None:
            raise ValueError(f"task {self.name!r} has no ground-truth constraint "
                             f"(TaskSpec.gt_constraint is None)")
        return parse(self.gt_constraint, names=self.feature_names)

    @property
    def gt_features(self) -> tuple[int, ...]:
        """Sorted state indices the GT constraint reads: the features every method receives
        for the constraint (the paper's rule, section V-B)."""
        return tuple(sorted({a.index for a in self.gt_formula().atoms}))


_NAVIGATION_FEATURES = (
    "x_agt", "y_agt", "x_goal", "y_goal",
    "pR_dist", "pR_ang", "pG_dist", "pG_ang", "pB_dist", "pB_ang",
)

TASKS: dict[str, TaskSpec] = {
    spec.name: spec
    for spec in (
        TaskSpec(
            name="navigation-gt1",
            env_id="ilcl_lite/Navigation-GT1-v0",
            feature_names=_NAVIGATION_FEATURES,
            # always avoid red, and avoid blue until reaching green
            gt_constraint="G pR_dist > 0.2 & (pB_dist > 0.25 U pG_dist < 0.08)",
            horizon_train=25, horizon_test=50, n_demos=20,
        ),
        TaskSpec(
            name="navigation-gt2",
            env_id="ilcl_lite/Navigation-GT2-v0",
            feature_names=_NAVIGATION_FEATURES,
            # visit red, green and blue in that order
            gt_constraint="F (pR_dist < 0.06 & F (pG_dist < 0.05 & F pB_dist < 0.04))",
            horizon_train=25, horizon_test=50, n_demos=20,
        ),
        TaskSpec(
            name="wiping",
            env_id="ilcl_lite/Wiping-v0",
            feature_names=("Ax", "Ay", "Bx", "By", "vx", "vy", "w", "d_g", "f_c"),
            # no contact until A, then keep contact force above 1.6 (released at A)
            gt_constraint="f_c < 0.05 U (G f_c > 1.6 R (Ax > -0.1 & Ax < 0.1))",
            horizon_train=50, horizon_test=50, n_demos=100,
        ),
        TaskSpec(
            name="peg",
            env_id="ilcl_lite/PegInShallowHole-v0",
            feature_names=(
                "gx", "gy", "gth", "gvx", "gvy", "gvth",
                "px", "py", "pth", "pvx", "pvy", "pvth",
                "gx_des", "gy_des", "gth_des",
                "d_jaw", "vd_jaw", "d_jaw_des",
                "d_hole_peg", "d_jaw_peg", "cos_th_h", "sin_th_h",
            ),
            # tilt past 34.88 deg, keep peg-jaw contact until upright, keep peg-hole contact
            gt_constraint=("F (pth > 34.88 & (pth < 4.217 R d_jaw_peg < 0.0053)"
                           " & G d_hole_peg < 0.0072)"),
            horizon_train=30, horizon_test=60, n_demos=100,
        ),
    )
}


REGISTERED: dict[str, TaskSpec] = {}
"""The tasks ``ilcl_lite.register_task`` added in this process (name -> TaskSpec)."""


def is_paper_task(name: str) -> bool:
    """True for the four tasks of the paper (:data:`TASKS`)."""
    return name in TASKS


def task_names() -> list[str]:
    """The paper's task names, then the registered ones."""
    return [*TASKS, *REGISTERED]


def get_task(task: str | TaskSpec) -> TaskSpec:
    """The TaskSpec of a task name (the paper's ``navigation-gt1``, ``navigation-gt2``,
    ``wiping``, ``peg``, or one ``register_task`` added); a TaskSpec is returned as is (one of
    your own must be registered first), so every function taking ``task`` accepts either."""
    if isinstance(task, TaskSpec):
        if not is_paper_task(task.name) and REGISTERED.get(task.name) != task:
            raise ValueError(f"task {task.name!r} is not registered: call "
                             f"ilcl_lite.register_task(spec) first")
        return REGISTERED.get(task.name, task)
    try:
        return TASKS[task] if task in TASKS else REGISTERED[task]
    except (KeyError, TypeError):
        raise ValueError(f"unknown task {task!r}; known tasks: {', '.join(task_names())} "
                         f"(ilcl_lite.register_task adds your own)") from None
