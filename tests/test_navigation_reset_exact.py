"""The GT1 train reset's speed-ups are exact: the same layouts, bit for bit, and the same
feasibility answers as the whole-batch definition (``_first_valid`` + ``_GT1Feasibility``)."""

import numpy as np
import pytest

from ilcl_lite.envs import navigation as nav
from ilcl_lite.envs.navigation import BLUE, GREEN, RED, Regions, _GT1Feasibility


def _reference_gt1_train(rng):
    """The GT1 train sampler as first written: whole batches of 1024, every check on all."""
    r = nav.TRAIN_RADIUS
    red_zone, blue_zone = r + nav._GT1_RED, r + nav._GT1_BLUE
    leg = int(rng.integers(2))

    def near(a, b, width, n):
        d = b - a
        perp = np.stack([-d[:, 1], d[:, 0]], axis=1) / np.maximum(nav._norm(d), 1e-12)[:, None]
        return (a + rng.uniform(0, 1, (n, 1)) * d
                + rng.uniform(-width, width, (n, 1)) * perp)

    def draw(n):
        start = np.array([0.12, 0.12]) + rng.uniform(-0.06, 0.06, (n, 2))
        goal = np.array([0.86, 0.86]) + rng.uniform(-0.07, 0.07, (n, 2))
        green = rng.uniform(nav._LO, nav._HI, (n, 2))
        blue = near(start, green, blue_zone - nav._GT1_BIND, n)
        red = (near(start, green, red_zone - nav._GT1_BIND, n) if leg == 0
               else near(green, goal, red_zone - nav._GT1_BIND, n))
        return start, goal, red, green, blue

    def valid(start, goal, red, green, blue):
        lo, hi, m, norm = nav._LO, nav._HI, nav._MARGIN, nav._norm
        inside = np.all((red >= lo) & (red <= hi) & (blue >= lo) & (blue <= hi), axis=1)
        return (inside
                & (nav._seg_dist(green, start, goal) > r + nav._GT1_GREEN + m)
                & (norm(red - blue) > 2 * r + nav._GT1_GAP)
                & (norm(start - red) > red_zone + m)
                & (norm(start - blue) > blue_zone + m)
                & (norm(goal - red) > red_zone + m)
                & (norm(green - red) > red_zone + m)
                & (norm(green - blue) > blue_zone + 2 * m))

    def feasible(start, goal, red, green, blue):
        reg = Regions(np.stack([red, green, blue]), np.full(3, r), np.array([RED, GREEN, BLUE]))
        return bool(_GT1Feasibility(reg, nav.TRAIN_SIZE).feasible(start[None], goal[None])[0])

    start, goal, red, green, blue = nav._first_valid(rng, draw, valid, feasible, batch=1024)
    f = nav._d4(rng, nav.TRAIN_SIZE)
    regions = Regions(f(np.stack([red, green, blue])), np.full(3, r), np.array([RED, GREEN, BLUE]))
    return f(start), f(goal), regions


@pytest.mark.parametrize("seed", [0, 7])
def test_gt1_train_layouts_bit_for_bit(seed):
    ra, rb = np.random.default_rng(seed), np.random.default_rng(seed)
    for _ in range(60):
        a, b = _reference_gt1_train(ra), nav._sample_gt1_train(rb)
        for x, y in [(a[0], b[0]), (a[1], b[1]), (a[2].centers, b[2].centers),
                     (a[2].radii, b[2].radii), (a[2].colors, b[2].colors)]:
            assert x.dtype == y.dtype and x.shape == y.shape and x.tobytes() == y.tobytes()
    assert ra.bit_generator.state == rb.bit_generator.state     # the same draws consumed


def test_gt1_train_feasible_matches_grid_components():
    """Random layouts and start/goal pairs, feasible and not (every early exit taken)."""
    rng = np.random.default_rng(3)
    answers = []
    for _ in range(300):
        red, green, blue = rng.uniform(0.05, 0.95, (3, 2))
        start, goal = rng.uniform(0.0, 1.0, (2, 2))
        reg = Regions(np.stack([red, green, blue]), np.full(3, nav.TRAIN_RADIUS),
                      np.array([RED, GREEN, BLUE]))
        want = bool(_GT1Feasibility(reg, nav.TRAIN_SIZE).feasible(start[None], goal[None])[0])
        assert nav._gt1_train_feasible(start, goal, red, green, blue) is want
        answers.append(want)
    assert 0.2 < np.mean(answers) < 0.9                   # both answers exercised
