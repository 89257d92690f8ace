"""benchmarks/baselines.py keeps its runs apart: a run of other settings or demos is refused."""

import dataclasses
import json
import types
from pathlib import Path

import pytest

from ilcl_lite.data import load_demos

TASK = "navigation-gt1"


@pytest.fixture(scope="module")
def bench(load_benchmark):
    return load_benchmark("baselines", "baselines_benchmark")


def _identity(**kw):
    identity = {"method": "icrl", "task": TASK, "budget": "quick", "seed": 0, "config": None,
                "n_eval": 10, "demos": load_demos(TASK).fingerprint()}
    return identity | kw


def _write_run(folder: Path, identity: dict, variants: int) -> None:
    folder.mkdir(parents=True)
    train = {"VR": 50.0, "REW": 0.5, "TR": 0.1, "n": 10}
    (folder / "run.json").write_text(json.dumps({"identity": identity, "train": train,
                                                 "learn_s": 1.0}))
    (folder / "transfer").mkdir()
    for v in range(variants):
        rec = {"VR": 10.0 * v, "REW": 0.2, "TR": 0.0, "n": 10, "seed": 0, "seconds": 2.0}
        (folder / "transfer" / f"test_{v}.json").write_text(json.dumps(rec))


def test_fingerprint_names_the_demonstrations():
    demos = load_demos(TASK)
    assert demos.fingerprint() == load_demos(TASK).fingerprint()
    assert len(demos.fingerprint()) == 16
    actions = demos.actions.copy()
    actions[0, 0, 0] += 1e-9
    assert dataclasses.replace(demos, actions=actions).fingerprint() != demos.fingerprint()


def test_finished_run_gives_its_row_and_other_demos_are_refused(bench, tmp_path):
    args = types.SimpleNamespace(variants=2, n_eval=10)
    folder = tmp_path / "run"
    _write_run(folder, _identity(), variants=3)
    row = bench.run_once(folder, _identity(), None, args)        # --collect: learn nothing
    assert row["train_vr"] == 50.0 and row["test_vr"] == pytest.approx(5.0)
    assert row["transfer_s"] == pytest.approx(4.0)               # only the first 2 envs count
    other = tmp_path / "other"                                   # learned from other demos
    _write_run(other, _identity(demos="0123456789abcdef"), variants=2)
    with pytest.raises(ValueError, match=r"demos: '0123456789abcdef' there"):
        bench.run_once(other, _identity(), None, args)
    with pytest.raises(ValueError, match=r"seed: 0 there, 1 now"):
        bench.run_once(folder, _identity(seed=1), None, args)
    # an unfinished run (1 of 2 environments) is no row under --collect
    partial = tmp_path / "partial"
    _write_run(partial, _identity(), variants=1)
    assert bench.run_once(partial, _identity(), None, args) is None
