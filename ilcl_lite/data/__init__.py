"""Shipped demonstrations: loading, validation and the deterministic ``.npz`` writer.

Files live in ``data/<task>/`` at the repository root; a wheel ships a copy of them as
``ilcl_lite/data/shipped/<task>/`` (setup.py), used when no checkout is around; ``$ILCL_LITE_DATA``
overrides both (see :func:`data_dir`):

- ``demos.npz`` -- the scripted expert's rollouts that satisfy the task's GT constraint
  (``n_demos`` of them, the paper's counts);
- ``unconstrained.npz`` -- rollouts of the expert's greedy goal-seeking policy with the
  constraint ignored (the first negatives for mining); not filtered, most violate GT.

Each file holds ``states`` (N, T+1, k) -- the state sequence the logic is evaluated on (reset
state plus one per step) --, ``actions`` (N, T, m), ``rewards`` (N, T), the reset ``seeds`` (N,),
the GT ``robustness`` (N,), and metadata: ``task``, ``env_id``, ``env_config`` (JSON of the
constructor arguments), ``feature_names``, ``gt_constraint``, ``kind``, ``base_seed``,
``n_attempts`` and ``acceptance_rate``. ``python -m ilcl_lite.data.make_demos --task ...``
regenerates them bit-for-bit.

Demonstrations of a task of your own (``ilcl_lite.register_task``) come from arrays:
``Demos.from_arrays(states, actions, rewards, task=name)`` (or ``Demos.from_npz(path, task=)``
for a ``.npz`` holding ``states``, ``actions``, ``rewards`` and optionally ``seeds``), checked
by :func:`check_demos`: shapes, finite values, the task's horizon, feature count and action
dimension, each refusal a ValueError naming the problem.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import zipfile
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..task_specs import get_task, is_paper_task

__all__ = ["Demos", "load_demos", "load_unconstrained", "data_dir", "demo_path", "save_npz",
           "check_demos"]

_KINDS = {"expert": "demos.npz", "unconstrained": "unconstrained.npz"}
_REPO = Path(__file__).resolve().parents[2]
_SHIPPED = Path(__file__).resolve().parent / "shipped"


def data_dir() -> Path:
    """The folder holding ``<task>/demos.npz``: ``$ILCL_LITE_DATA`` if set, else the repository's
    ``data/`` when the package runs from a checkout (or an editable install of one), else the copy
    an installed wheel carries in ``ilcl_lite/data/shipped/``."""
    env = os.environ.get("ILCL_LITE_DATA")
    if env:
        return Path(env)
    if (_REPO / "pyproject.toml").is_file() and (_REPO / "data").is_dir():
        return _REPO / "data"
    return _SHIPPED


def demo_path(task: str, kind: str = "expert") -> Path:
    """Path of a task's demonstration file (``kind`` is ``"expert"`` or ``"unconstrained"``)."""
    get_task(task)
    if kind not in _KINDS:
        raise ValueError(f"kind must be one of {sorted(_KINDS)}, got {kind!r}")
    return data_dir() / task / _KINDS[kind]


@dataclass(frozen=True)
class Demos:
    """A set of rollouts of one task (see the module docstring for the fields)."""

    task: str
    kind: str
    states: np.ndarray
    """(N, T+1, k) float64: the state sequences the formulas are evaluated on."""
    actions: np.ndarray
    """(N, T, m) float64."""
    rewards: np.ndarray
    """(N, T) float64: reward of each step."""
    seeds: np.ndarray
    """(N,) int64: the ``env.reset(seed=)`` of each rollout."""
    robustness: np.ndarray
    """(N,) float64: GT robustness of each rollout (> 0 iff GT is satisfied)."""
    env_config: dict = field(default_factory=dict)
    acceptance_rate: float = float("nan")
    n_attempts: int = 0
    base_seed: int = 0

    def __len__(self) -> int:
        return len(self.states)

    @property
    def horizon(self) -> int:
        return self.actions.shape[1]

    @property
    def returns(self) -> np.ndarray:
        """(N,) episode rewards."""
        return self.rewards.sum(axis=1)

    def fingerprint(self) -> str:
        """SHA-256 (16 hex digits) of the states and actions: runs record which demos they used."""
        h = hashlib.sha256(np.ascontiguousarray(self.states).tobytes())
        h.update(np.ascontiguousarray(self.actions).tobytes())
        return h.hexdigest()[:16]

    @classmethod
    def from_arrays(cls, states, actions, rewards, *, task=None, seeds=None) -> "Demos":
        """Demonstrations of your own: states (N, T+1, k), actions (N, T, m), rewards (N, T);
        ``seeds`` (N,): the ``env.reset(seed=)`` of each (optional; -1 where unknown).

        Checked for shapes and finite values, and with ``task`` (a name or TaskSpec) against it
        (:func:`check_demos`: horizon, feature count, action dimension); the GT robustness is
        computed when the task has a GT (NaN otherwise).  A ValueError names the problem.
        """
        arrays = {}
        for name, x, ndim in (("states", states, 3), ("actions", actions, 3),
                              ("rewards", rewards, 2)):
            try:
                a = np.asarray(x, dtype=np.float64)
            except (TypeError, ValueError) as e:
                raise ValueError(f"demos: {name} is not a numeric array ({e})") from None
            if a.ndim != ndim:
                want = {"states": "(N, T+1, k)", "actions": "(N, T, m)", "rewards": "(N, T)"}
                raise ValueError(f"demos: {name} must be {want[name]}, got shape {a.shape}")
            bad = ~np.isfinite(a)
            if bad.any():
                i = tuple(int(j) for j in np.argwhere(bad)[0])
                raise ValueError(f"demos: {name} has {int(bad.sum())} NaN/inf value(s), the "
                                 f"first at index {i} (trajectory {i[0]})")
            arrays[name] = a
        s_, a_, r_ = arrays["states"], arrays["actions"], arrays["rewards"]
        n = len(s_)
        if n == 0:
            raise ValueError("demos: no trajectories (N = 0)")
        if len(a_) != n or len(r_) != n:
            raise ValueError(f"demos: {n} state sequences but {len(a_)} action and {len(r_)} "
                             f"reward sequences")
        T = a_.shape[1]
        if s_.shape[1] != T + 1 or r_.shape[1] != T:
            raise ValueError(f"demos: states {s_.shape} must have T+1 steps for actions "
                             f"{a_.shape} and rewards {r_.shape} of T = {T} steps")
        if seeds is None:
            sd = np.full(n, -1, dtype=np.int64)
        else:
            sd = np.asarray(seeds)
            if sd.shape != (n,) or not np.issubdtype(sd.dtype, np.integer):
                raise ValueError(f"demos: seeds must be ({n},) ints, got {sd.dtype} {sd.shape}")
            sd = sd.astype(np.int64)
        name = "" if task is None else get_task(task).name
        demos = cls(task=name, kind="expert", states=s_, actions=a_, rewards=r_, seeds=sd,
                    robustness=np.full(n, np.nan))
        return demos if task is None else check_demos(task, demos)

    @classmethod
    def from_npz(cls, path, *, task=None) -> "Demos":
        """:meth:`from_arrays` of a ``.npz`` holding ``states``, ``actions``, ``rewards`` (and
        optionally ``seeds``)."""
        path = Path(path)
        try:
            with np.load(path, allow_pickle=False) as z:
                d = {k: z[k] for k in z.files}
        except (OSError, ValueError, zipfile.BadZipFile, zlib.error, EOFError) as e:
            raise ValueError(f"cannot read demonstrations from {path} "
                             f"({type(e).__name__}: {e})") from None
        missing = {"states", "actions", "rewards"} - set(d)
        if missing:
            raise ValueError(f"{path}: no {', '.join(sorted(missing))} array (a demos file "
                             f"holds states (N, T+1, k), actions (N, T, m), rewards (N, T))")
        try:
            return cls.from_arrays(d["states"], d["actions"], d["rewards"], task=task,
                                   seeds=d.get("seeds"))
        except ValueError as e:
            raise ValueError(f"{path}: {e}") from None

    def to_arrays(self) -> dict[str, np.ndarray]:
        spec = get_task(self.task)
        return {
            "states": self.states, "actions": self.actions, "rewards": self.rewards,
            "seeds": self.seeds, "robustness": self.robustness,
            "task": np.array(self.task), "kind": np.array(self.kind),
            "env_id": np.array(spec.env_id),
            "env_config": np.array(json.dumps(self.env_config, sort_keys=True)),
            "feature_names": np.array(spec.feature_names),
            "gt_constraint": np.array(spec.gt_constraint or ""),
            "base_seed": np.array(self.base_seed, dtype=np.int64),
            "n_attempts": np.array(self.n_attempts, dtype=np.int64),
            "acceptance_rate": np.array(self.acceptance_rate, dtype=np.float64),
        }


def check_demos(task, demos: "Demos") -> "Demos":
    """``demos`` checked against ``task``: horizon ``horizon_train``, ``len(feature_names)``
    state features, the env's action dimension; returns them named after the task, with the GT
    robustness (N,) when the task has a GT.  A ValueError names the mismatch."""
    from dataclasses import replace

    spec = get_task(task)
    n, t1, k = demos.states.shape
    if demos.horizon != spec.horizon_train:
        raise ValueError(f"demos: horizon T = {demos.horizon} (actions {demos.actions.shape}) "
                         f"but task {spec.name!r} has horizon_train = {spec.horizon_train}")
    if k != spec.state_dim:
        raise ValueError(f"demos: states have {k} features but task {spec.name!r} names "
                         f"{spec.state_dim} ({', '.join(spec.feature_names)})")
    from ..registration import make_task_env
    env = make_task_env(spec.name, split="train")
    m = env.action_space.shape[0]
    env.close()
    if demos.actions.shape[2] != m:
        raise ValueError(f"demos: actions have dimension {demos.actions.shape[2]} but the env "
                         f"of task {spec.name!r} takes {m}")
    if demos.task not in ("", spec.name):
        raise ValueError(f"demos of task {demos.task!r} given for task {spec.name!r}")
    rho = demos.robustness
    if spec.has_gt and np.isnan(rho).any():
        from ..logic import robustness
        rho = np.atleast_1d(robustness(spec.gt_formula(), demos.states)).astype(np.float64)
    return replace(demos, task=spec.name, robustness=rho)


def save_npz(path: str | os.PathLike, arrays: dict[str, np.ndarray]) -> None:
    """``np.savez_compressed`` with fixed zip timestamps, so equal arrays give equal bytes."""
    from numpy.lib import format as npformat

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, mode="w", compression=zipfile.ZIP_DEFLATED) as zf:
        for name in sorted(arrays):
            info = zipfile.ZipInfo(name + ".npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            with zf.open(info, "w", force_zip64=True) as f:
                npformat.write_array(f, np.asanyarray(arrays[name]), allow_pickle=False)
    path.write_bytes(buf.getvalue())


def _load(task: str, kind: str, path) -> Demos:
    spec = get_task(task)
    if path is None and not is_paper_task(spec.name):
        raise ValueError(f"task {spec.name!r} is a task of your own: it has no shipped {kind} "
                         f"rollouts; pass demos=Demos.from_arrays(...) to learn (the methods "
                         f"that run on such a task: ilcl, ilcl-delay)")
    path = Path(path) if path is not None else demo_path(task, kind)
    if not path.exists():
        raise ValueError(f"no {kind} rollouts for task {task!r} at {path}; "
                         f"run `python -m ilcl_lite.data.make_demos --task {task}`")
    try:
        with np.load(path, allow_pickle=False) as z:
            d = {k: z[k] for k in z.files}
    except (zipfile.BadZipFile, zlib.error, EOFError, ValueError, OSError) as e:
        raise ValueError(f"cannot read {kind} rollouts of task {task!r} from {path} "
                         f"({type(e).__name__}: {e}): the file is damaged or truncated; "
                         f"regenerate it with `python -m ilcl_lite.data.make_demos --task {task}`"
                         ) from e
    missing = {"states", "actions", "rewards", "seeds", "robustness", "task", "env_config"} - set(d)
    if missing:
        raise ValueError(f"{path} is not an ilcl_lite demo file: missing {sorted(missing)}")
    if str(d["task"]) != task:
        raise ValueError(f"{path} holds rollouts of task {str(d['task'])!r}, not {task!r}")
    if "feature_names" in d and tuple(d["feature_names"].tolist()) != spec.feature_names:
        raise ValueError(f"{path}: feature names {tuple(d['feature_names'].tolist())} do not match "
                         f"task {task!r} {spec.feature_names}")
    config = json.loads(str(d["env_config"]))
    from ..envs import make_task_env     # the env fixes the expected shapes
    variant = config.get("variant")
    env = make_task_env(task, split=config.get("split", "train"),
                        **({"variant": variant} if variant is not None else {}))
    T = env.unwrapped.horizon
    k = env.observation_space.shape[0]
    m = env.action_space.shape[0]
    env.close()
    states, actions, rewards = d["states"], d["actions"], d["rewards"]
    n = len(states)
    expect = {"states": (n, T + 1, k), "actions": (n, T, m), "rewards": (n, T),
              "seeds": (n,), "robustness": (n,)}
    for name, shape in expect.items():
        if d[name].shape != shape:
            raise ValueError(f"{path}: {name} has shape {d[name].shape} but the {task!r} env "
                             f"(T={T}, state dim {k}, action dim {m}) needs {shape}")
    return Demos(task=task, kind=kind, states=states.astype(np.float64),
                 actions=actions.astype(np.float64), rewards=rewards.astype(np.float64),
                 seeds=d["seeds"].astype(np.int64),
                 robustness=d["robustness"].astype(np.float64), env_config=config,
                 acceptance_rate=float(d.get("acceptance_rate", np.nan)),
                 n_attempts=int(d.get("n_attempts", 0)), base_seed=int(d.get("base_seed", 0)))


def load_demos(task: str, path: str | os.PathLike | None = None) -> Demos:
    """The shipped expert demonstrations of ``task`` (validated against its env)."""
    return _load(task, "expert", path)


def load_unconstrained(task: str, path: str | os.PathLike | None = None) -> Demos:
    """The shipped unconstrained (greedy, constraint-ignoring) rollouts of ``task``."""
    return _load(task, "unconstrained", path)
