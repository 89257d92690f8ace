"""rerun logging: the .rrd is written, non-empty, and reads back with the logged entities and
the DFA-state track equal to ``dfa.run`` (after reading each state)."""

from __future__ import annotations

import numpy as np
import pytest

from ilcl_lite.logic import subformula_traces, to_dfa
from ilcl_lite.task_specs import get_task

rr = pytest.importorskip("rerun")


def trajectories(n: int = 3, t: int = 12) -> np.ndarray:
    """Navigation-layout states (N, T, 10): x, y move right; features vary with t."""
    rng = np.random.default_rng(0)
    states = rng.uniform(0.3, 0.6, size=(n, t, 10))
    states[:, :, 0] = np.linspace(0, 1, t)
    states[:, :, 1] = 0.5
    states[1, 5, 4] = 0.1                          # trajectory 1 touches red: violates GT1
    states[:, 6:, 6] = 0.0                         # everyone reaches green at t = 6
    return states


def read_back(path):
    reader = rr.chunk.RrdReader(path)
    assert len(reader.recordings()) == 1
    return list(reader.stream())


def test_log_trajectories_roundtrip(tmp_path):
    from ilcl_lite.viz.rerun_log import log_trajectories

    spec = get_task("navigation-gt1")
    phi = spec.gt_formula()
    states = trajectories()
    path = log_trajectories(tmp_path / "runs" / "nav.rrd", states, phi, names=spec.feature_names)
    assert path.exists() and path.stat().st_size > 1000
    chunks = read_back(path)
    entities = {str(c.entity_path) for c in chunks}
    n_sub = len(subformula_traces(phi, states))
    for i in range(states.shape[0]):
        assert {f"/trajectories/{i}/position", f"/trajectories/{i}/path",
                f"/trajectories/{i}/dfa_state"} <= entities
        assert {f"/trajectories/{i}/robustness/{j}" for j in range(n_sub)} <= entities
    assert "/formula" in entities
    q = to_dfa(phi).run(states)[:, 1:]
    for i in range(states.shape[0]):
        track = [c for c in chunks if str(c.entity_path) == f"/trajectories/{i}/dfa_state"
                 and not c.is_static]
        assert len(track) == 1 and track[0].num_rows == states.shape[1]
        batch = track[0].to_record_batch()
        values = np.array([v[0] for v in batch.column("Scalars:scalars").to_pylist()])
        np.testing.assert_array_equal(values, q[i])


def test_log_without_formula_and_errors(tmp_path):
    from ilcl_lite.viz import log_trajectories

    path = log_trajectories(tmp_path / "plain.rrd", trajectories()[0])        # one (T, k) trace
    entities = {str(c.entity_path) for c in read_back(path)}
    assert "/trajectories/0/position" in entities and "/trajectories/0/dfa_state" not in entities
    with pytest.raises(ValueError, match="shape"):
        log_trajectories(tmp_path / "bad.rrd", np.zeros(5))
    with pytest.raises(ValueError, match="positions"):
        log_trajectories(tmp_path / "bad.rrd", np.zeros((2, 3)), positions=(0, 7))
    with pytest.raises(TypeError, match="Formula"):
        log_trajectories(tmp_path / "bad.rrd", np.zeros((2, 3)), "G s0 < 1")
