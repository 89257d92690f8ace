"""The rounds figure of ILCL (viz.game.plot_rounds)."""

import warnings

import matplotlib.pyplot as plt
import numpy as np
import pytest

from ilcl_lite.logic import parse, pretty
from ilcl_lite.viz.game import plot_rounds

HISTORY = [{"round": k, "fitness": f, "VR": vr, "REW": 0.9, "action_error": e}
           for k, (f, vr, e) in enumerate([(None, 100.0, 0.05), (1.0, 90.0, 0.04),
                                           (0.9, 15.0, 0.03)])]


def test_every_glyph_of_a_unicode_formula_title_is_drawn():
    title = pretty(parse("G a > 0.2 & (b > 0.25 U c < 0.08) & (a < 1 R F X !(b > 2))",
                         names=["a", "b", "c"]), ["a", "b", "c"])
    assert "𝒰" in title and "ℛ" in title
    with warnings.catch_warnings():
        warnings.filterwarnings("error", message=".*missing from font.*")
        fig = plot_rounds(HISTORY, selected=2, title=title)
        fig.canvas.draw()
    plt.close(fig)


def test_one_panel_per_quantity_and_the_selected_round_marked():
    fig = plot_rounds(HISTORY, selected=2)
    assert len(fig.axes) == 4
    vr = fig.axes[1]
    np.testing.assert_array_equal(vr.lines[0].get_ydata(), [100.0, 90.0, 15.0])
    np.testing.assert_array_equal(vr.lines[1].get_xdata(), [2])       # the ring on Eq. (13)'s pick
    assert np.isnan(fig.axes[0].lines[0].get_ydata()[0])              # pi_1 has no fitness
    plt.close(fig)
    with pytest.raises(ValueError, match="history is empty"):
        plot_rounds([])
