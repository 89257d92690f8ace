"""What the notebooks used to re-implement and now call: ``logic.prefix_robustness``, the scene
and extra tracks of ``viz.log_trajectories``, and ``viz.draw_navigation``'s labelled path."""

from __future__ import annotations

import numpy as np
import pytest

from ilcl_lite.envs.navigation import BLUE, GREEN, RED, Regions
from ilcl_lite.logic import parse, prefix_robustness, robustness
from ilcl_lite.task_specs import get_task

rr = pytest.importorskip("rerun")


def test_prefix_robustness_is_the_robustness_of_every_prefix():
    rng = np.random.default_rng(1)
    states = rng.uniform(0.0, 1.0, size=(4, 9, 2))
    phi = parse("s0 > 0.2 U s1 < 0.3")
    got = prefix_robustness(phi, states)
    assert got.shape == (4, 9)
    want = np.array([[robustness(phi, s[: t + 1]) for t in range(9)] for s in states])
    np.testing.assert_array_equal(got, want)
    np.testing.assert_array_equal(got[:, -1], robustness(phi, states))
    np.testing.assert_array_equal(prefix_robustness(phi, states[2]), want[2])     # (T, k) -> (T,)
    # F s0 > 0.9 can only become true and stay true: its prefix robustness never decreases
    assert (np.diff(prefix_robustness(parse("F s0 > 0.9"), states), axis=1) >= 0).all()
    with pytest.raises(ValueError, match="shape"):
        prefix_robustness(phi, np.zeros(5))


def _chunks(path):
    reader = rr.chunk.RrdReader(path)
    return list(reader.stream())


def _values(chunks, entity):
    track = [c for c in chunks if str(c.entity_path) == entity and not c.is_static]
    assert len(track) == 1, entity
    return np.array([v[0] for v in track[0].to_record_batch().column("Scalars:scalars")
                     .to_pylist()], dtype=float)


def test_scene_prefix_and_extra_tracks(tmp_path):
    from ilcl_lite.viz import log_trajectories

    spec = get_task("navigation-gt1")
    phi = spec.gt_formula()
    rng = np.random.default_rng(0)
    states = rng.uniform(0.0, 0.6, size=(2, 7, 10))
    regions = [Regions(centers=np.array([[0.2, 0.3], [0.5, 0.5], [0.8, 0.1]]),
                       radii=np.array([0.05, 0.05, 0.05]), colors=np.array([RED, GREEN, BLUE]))] * 2
    force = rng.uniform(0, 2, size=(2, 7))
    images = rng.integers(0, 255, size=(2, 7, 4, 5, 3), dtype=np.uint8)
    outline = [[[np.array([[0, 0], [1, t]])] for t in range(7)]] * 2
    path = log_trajectories(tmp_path / "scene.rrd", states, phi, regions=regions,
                            scene_lines=[[np.array([[0, 0], [1, 1]])]] * 2,
                            scalars={"f_c": force}, images=images, step_lines=outline,
                            xy=states[:, :, :2] + 1.0)
    chunks = _chunks(path)
    entities = {str(c.entity_path) for c in chunks}
    for i in range(2):
        assert {f"/trajectories/{i}/{e}" for e in ("regions", "scene", "f_c", "image", "outline",
                                                  "robustness_prefix")} <= entities
        np.testing.assert_allclose(_values(chunks, f"/trajectories/{i}/f_c"), force[i])
        np.testing.assert_allclose(_values(chunks, f"/trajectories/{i}/robustness_prefix"),
                                   np.where(np.isfinite(p := prefix_robustness(phi, states[i])),
                                            p, np.nan))


def test_log_trajectories_rejects_mismatched_extras(tmp_path):
    from ilcl_lite.viz import log_trajectories

    states = np.zeros((2, 5, 3))
    with pytest.raises(ValueError, match="regions needs one entry per trajectory"):
        log_trajectories(tmp_path / "a.rrd", states, regions=[None])
    with pytest.raises(ValueError, match=r"scalars\['x'\] must have shape"):
        log_trajectories(tmp_path / "a.rrd", states, scalars={"x": np.zeros((2, 4))})
    with pytest.raises(ValueError, match="xy must have shape"):
        log_trajectories(tmp_path / "a.rrd", states, xy=np.zeros((2, 5, 3)))
    with pytest.raises(ValueError, match="images must have shape"):
        log_trajectories(tmp_path / "a.rrd", states, images=np.zeros((2, 4, 3, 3, 3), np.uint8))
    with pytest.raises(ValueError, match="step_lines"):
        log_trajectories(tmp_path / "a.rrd", states, step_lines=[[[]] * 4, None])


def test_draw_navigation_labels_the_path_and_draws_the_gt_rings():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ilcl_lite.viz import draw_navigation
    from ilcl_lite.viz.navigation import gt_rings

    assert gt_rings("navigation-gt1") == {RED: 0.2, BLUE: 0.25, GREEN: 0.08}
    assert gt_rings("navigation-gt2") == {RED: 0.06, GREEN: 0.05, BLUE: 0.04}
    fig, ax = plt.subplots()
    states = np.tile(np.linspace(0.1, 0.9, 10)[:, None], (1, 10))
    draw_navigation(ax, "navigation-gt1", 3, states, label="demo")
    assert [line.get_label() for line in ax.lines if line.get_label() == "demo"] == ["demo"]
    dashed = [p for p in ax.patches if p.get_linestyle() == "--"]
    assert len(dashed) == 3                     # one GT ring per region of the train layout
    plt.close(fig)
