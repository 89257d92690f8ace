"""ilcl_lite.viz.scenes and draw_regions: the figures' artists at the formula's thresholds, the
recording keywords, and ValueErrors on bad input."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import gymnasium as gym  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.patches import Circle, Polygon  # noqa: E402

from ilcl_lite.data import load_demos  # noqa: E402
from ilcl_lite.envs.navigation import BLUE, GREEN, RED, Regions  # noqa: E402
from ilcl_lite.logic import atom_thresholds, threshold  # noqa: E402
from ilcl_lite.task_specs import get_task  # noqa: E402
from ilcl_lite.viz import (can_render, draw_feature_curves, draw_peg, draw_peg_replay,  # noqa: E402
                           draw_regions, draw_thresholds, draw_wiping, draw_wiping_signals,
                           gt_rings, peg_recording, recording_scene, wiping_layout)


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


def _lines_at(ax):
    """The y values of the horizontal lines (axhline) on ax."""
    return sorted(float(line.get_ydata()[0]) for line in ax.get_lines()
                  if len(set(line.get_ydata())) == 1 and list(line.get_xdata()) == [0, 1])


def test_draw_thresholds_draws_one_line_per_threshold():
    spec = get_task("peg")
    phi = spec.gt_formula()
    fig, ax = plt.subplots()
    lines = draw_thresholds(ax, phi, "pth", spec.feature_names)
    assert len(lines) == 2 and _lines_at(ax) == sorted(a.threshold for a in phi.atoms
                                                         if a.index == 8)
    ax2 = fig.add_subplot(2, 1, 2)
    draw_thresholds(ax2, phi, "d_hole_peg", spec.feature_names, scale=1e3, unit="mm")
    jaw = threshold(phi, "d_hole_peg", "<", spec.feature_names)
    np.testing.assert_allclose(_lines_at(ax2), [1e3 * jaw])
    assert ax2.get_lines()[0].get_label().endswith(" mm")
    with pytest.raises(ValueError, match="no atom on feature 'gx'"):
        draw_thresholds(ax, phi, "gx", spec.feature_names)


def test_draw_feature_curves_panels_thresholds_and_errors():
    spec = get_task("peg")
    phi = spec.gt_formula()
    demos = load_demos("peg")
    features = ("pth", "d_hole_peg", "d_jaw_peg")
    fig = draw_feature_curves(phi, [demos.states[0], demos.states[1]], ["a", "b"], features,
                              spec.feature_names, scale={"d_jaw_peg": 1e3}, title="t")
    axes = fig.axes
    assert len(axes) == len(features) + 1
    np.testing.assert_allclose(_lines_at(axes[2]),
                               [1e3 * threshold(phi, "d_jaw_peg", "<", spec.feature_names)])
    assert _lines_at(axes[-1]) == [0.0]                             # prefix robustness panel
    assert len([ln for ln in axes[0].get_lines() if ln.get_label() in ("a", "b")]) == 2
    with pytest.raises(ValueError, match="one label per trajectory"):
        draw_feature_curves(phi, [demos.states[0]], ["a", "b"], features, spec.feature_names)
    with pytest.raises(ValueError, match="not in names"):
        draw_feature_curves(phi, [demos.states[0]], ["a"], ("nope",), spec.feature_names)
    with pytest.raises(ValueError, match=r"\(T\+1, 22\)"):
        draw_feature_curves(phi, [demos.states[0][:, :3]], ["a"], features, spec.feature_names)


def test_draw_regions_draws_discs_and_the_gt_rings():
    regions = Regions(centers=np.array([[0.5, 0.5], [0.2, 0.8], [0.4, 0.2]]),
                      radii=np.array([0.05, 0.06, 0.07]), colors=np.array([RED, GREEN, BLUE]))
    fig, ax = plt.subplots()
    draw_regions(ax, regions, "navigation-gt1")
    circles = [p for p in ax.patches if isinstance(p, Circle)]
    filled = sorted(c.get_radius() for c in circles if c.get_fill())
    rings = sorted(c.get_radius() for c in circles if not c.get_fill())
    np.testing.assert_allclose(filled, regions.radii)
    phi = get_task("navigation-gt1").gt_formula()
    want = {RED: threshold(phi, "pR_dist", ">", get_task("navigation-gt1").feature_names)}
    assert gt_rings("navigation-gt1")[RED] == want[RED]
    np.testing.assert_allclose(rings, sorted(regions.radii[k] + r
                                             for k, r in gt_rings("navigation-gt1").items()))
    fig, ax = plt.subplots()
    draw_regions(ax, regions)                                       # no task: no rings
    assert all(p.get_fill() for p in ax.patches)
    with pytest.raises(ValueError, match="colors must be RED, GREEN or BLUE"):
        draw_regions(ax, Regions(regions.centers, regions.radii, np.array([0, 1, 5])))
    with pytest.raises(ValueError, match=r"centers \(m, 2\)"):
        draw_regions(ax, Regions(regions.centers[:, :1], regions.radii, regions.colors))


def test_wiping_layout_scene_and_signals():
    spec = get_task("wiping")
    phi = spec.gt_formula()
    demos = load_demos("wiping")
    a, b, ground = wiping_layout(int(demos.seeds[0]))
    assert a.shape == b.shape == (2,) and ground.ndim == 2 and ground.shape[1] == 2
    fig, ax = plt.subplots()
    draw_wiping(ax, demos.seeds[:2], demos.states[:2], phi=phi)
    # the ground, two paths, two A and two B markers
    assert len(ax.get_lines()) == 1 + 2 + 2 + 2
    lo = threshold(phi, "Ax", ">", spec.feature_names)
    hi = threshold(phi, "Ax", "<", spec.feature_names)
    spans = list(ax.patches)                                        # axvspan: A's window
    assert len(spans) == 2
    xs = (spans[0].get_xy()[:, 0] if isinstance(spans[0], Polygon)
          else [spans[0].get_x(), spans[0].get_x() + spans[0].get_width()])
    np.testing.assert_allclose([min(xs), max(xs)], [a[0] + lo, a[0] + hi])
    fig, ax = plt.subplots()
    ax_fc, twin = draw_wiping_signals(ax, [demos.states[0], demos.states[1]], ["a", "b"], phi)
    force = sorted(t for op, t in atom_thresholds(phi, spec.feature_names)["f_c"])
    np.testing.assert_allclose(_lines_at(ax_fc), force)
    np.testing.assert_allclose(_lines_at(twin), [lo, hi])
    with pytest.raises(ValueError, match="one seed per trajectory"):
        draw_wiping(ax, demos.seeds[:1], demos.states[:2])
    with pytest.raises(ValueError, match="one label per trajectory"):
        draw_wiping_signals(ax, [demos.states[0]], [], phi)


def test_recording_scene_for_navigation_and_wiping():
    nav = load_demos("navigation-gt1")
    kw = recording_scene("navigation-gt1", nav.seeds[:2], nav.states[:2])
    assert set(kw) == {"regions"} and len(kw["regions"]) == 2
    env = gym.make(get_task("navigation-gt1").env_id)
    env.reset(seed=int(nav.seeds[1]))
    np.testing.assert_array_equal(kw["regions"][1].centers, env.unwrapped.regions.centers)
    wip = load_demos("wiping")
    kw = recording_scene("wiping", wip.seeds[:2], wip.states[:2])
    a, _, ground = wiping_layout(int(wip.seeds[0]))
    np.testing.assert_allclose(kw["xy"][0], wip.states[0][:, :2] + a)
    np.testing.assert_array_equal(kw["scene_lines"][0][0], ground)
    window = kw["scene_lines"][0][1][:, 0] - a[0]
    phi, names = get_task("wiping").gt_formula(), get_task("wiping").feature_names
    np.testing.assert_allclose(window, [threshold(phi, "Ax", ">", names),
                                        threshold(phi, "Ax", "<", names)])
    np.testing.assert_array_equal(kw["scalars"]["f_c"], wip.states[:2, :, names.index("f_c")])
    with pytest.raises(ValueError, match="one seed per trajectory"):
        recording_scene("wiping", wip.seeds[:1], wip.states[:2])
    with pytest.raises(ValueError, match="knows navigation and wiping"):
        recording_scene("peg", [0], np.zeros((1, 3, 22)))
    with pytest.raises(ValueError, match=r"\(N, T\+1, 9\)"):
        recording_scene("wiping", [0], np.zeros((1, 3, 4)))


def test_peg_drawing_replay_and_recording_keywords():
    spec = get_task("peg")
    demos = load_demos("peg")
    no_render = gym.make(spec.env_id, split="train")           # no render_mode: no image
    ok, why = can_render(no_render)
    assert ok is False and "render_mode" in why
    no_render.close()
    env = gym.make(spec.env_id, split="train")
    fig, ax = plt.subplots()
    env.reset(seed=0)
    draw_peg(ax, env, "x")
    assert ax.get_title() == "x" and len(ax.patches) > 3            # the planar outline
    actions = demos.actions[0][:6]
    fig, axes = plt.subplots(1, 2)
    states = draw_peg_replay(axes, env, int(demos.seeds[0]), actions, [0, 6])
    np.testing.assert_array_equal(states, demos.states[0][:7])      # the replay is exact
    assert axes[1].get_title().startswith("t=6")
    with pytest.raises(ValueError, match="one axis per time"):
        draw_peg_replay(axes, env, 0, actions, [0])
    with pytest.raises(ValueError, match=r"times must lie in \[0, 6\]"):
        draw_peg_replay(axes, env, 0, actions, [0, 7])
    states, kw = peg_recording(env, int(demos.seeds[0]), [actions, actions[::-1]])
    names = spec.feature_names
    assert states.shape == (2, 7, len(names)) and kw["images"] is None
    assert kw["positions"] == (names.index("px"), names.index("py"))
    np.testing.assert_allclose(kw["scalars"]["d_jaw_peg_mm"],
                               1e3 * states[:, :, names.index("d_jaw_peg")])
    assert len(kw["step_lines"]) == 2 and len(kw["step_lines"][0]) == 7
    with pytest.raises(ValueError, match="equal shape"):
        peg_recording(env, 0, [actions, actions[:3]])
    env.close()
