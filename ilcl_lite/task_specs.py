"""The benchmark tasks of the paper (section V-A, Table I) as plain data.

One record per task name used everywhere (CLI, data folders, loaders): the state feature names
the formulas use, the ground-truth constraint exactly as Table I writes it, the horizons of the
train and test splits and the number of shipped demonstrations.  This module imports nothing
heavy, so the logic notebooks and benchmarks can use the GT formulas without the simulators.

Feature names follow the paper's symbols: ``pR_dist`` is p^R_dist, ``Ax`` is ^A x^Agt,
``pth`` is ^{Sigma_h} theta^peg (in degrees, as Table I writes its thresholds).
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["TaskSpec", "TASKS", "get_task"]


@dataclass(frozen=True)
class TaskSpec:
    """A benchmark task: names, GT constraint (Table I) and sizes (section V-A)."""

    name: str
    """Task name used by the CLI, the data folders and the loaders."""
    env_id: str
    """Registered gymnasium id."""
    feature_names: tuple[str, ...]
    """Name of every state dimension, in state-vector order."""
    gt_constraint: str
    """Ground-truth pTLTL constraint of Table I, in our text syntax."""
    horizon_train: int
    """Episode length T of the train split (the demonstrations' setting)."""
    horizon_test: int
    """Episode length T of the test split (novel environments)."""
    n_demos: int
    """Number of expert demonstrations the paper trains on."""

    @property
    def state_dim(self) -> int:
        return len(self.feature_names)

    def gt_formula(self):
        """The GT constraint parsed with this task's feature names."""
        from .logic import parse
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


def get_task(task: str | TaskSpec) -> TaskSpec:
    """The TaskSpec of a task name (``navigation-gt1``, ``navigation-gt2``, ``wiping``, ``peg``);
    a TaskSpec is returned as is, so every function taking ``task`` accepts either."""
    if isinstance(task, TaskSpec):
        return task
    try:
        return TASKS[task]
    except (KeyError, TypeError):
        raise ValueError(f"unknown task {task!r}; known tasks: {', '.join(TASKS)}") from None
