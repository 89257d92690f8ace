"""Figures of the two-player game: fitness, violation, reward and Eq. (13) error per round."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

__all__ = ["plot_rounds", "FORMULA_FONTS"]

FORMULA_FONTS = ["DejaVu Sans", "STIXGeneral"]
"""Font fallback for the unicode form of formulas (``logic.pretty``); both ship with matplotlib."""


def plot_rounds(history: list[dict], selected: int | None = None, title: str | None = None):
    """One panel per quantity of ``ILCLResult.history`` (round 0 is the reward-only policy);
    the selected round (Eq. 13) is marked.  Returns the figure."""
    if not history:
        raise ValueError("history is empty")
    k = np.array([h["round"] for h in history])
    panels = (("fitness", "Eq. (6) fitness of phi_k"), ("VR", "VR under GT [%]"),
              ("REW", "REW (expert = 1)"), ("action_error", "Eq. (13) action error"))
    fig, axes = plt.subplots(1, len(panels), figsize=(3.3 * len(panels), 2.8))
    for ax, (key, label) in zip(axes, panels):
        y = np.array([np.nan if h[key] is None else h[key] for h in history], dtype=float)
        ax.plot(k, y, "o-", color="C0")
        if selected is not None:
            ax.plot(k[selected], y[selected], "o", ms=11, mfc="none", mec="C3", mew=2)
        ax.set_title(label, fontsize=9)
        ax.set_xlabel("round")
        ax.set_xticks(k)
    if title:                       # DejaVu Sans lacks the until sign 𝒰 (U+1D4B0); STIX has it
        fig.suptitle(title, fontsize=10, fontfamily=FORMULA_FONTS)
    fig.tight_layout()
    return fig
