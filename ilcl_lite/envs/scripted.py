"""Named, checked settings of a scripted expert, optionally drawn anew every episode.

``WipingExpert`` and ``PegExpert`` are state machines tuned by a handful of settings (class
attributes named in ``SETTINGS``). Keyword arguments override them; with ``rng`` every
``reset`` draws the settings named in ``ranges`` (default: the class's ``DEMO_RANGES``) from
``U(low, high)``, which is how the shipped demonstrations vary from episode to episode.
"""

from __future__ import annotations

import numpy as np

__all__ = ["ScriptedSettings"]


class ScriptedSettings:
    """Base of a scripted expert's settings: ``SETTINGS`` (names), ``DEMO_RANGES`` (per-episode
    ranges of the demonstrating expert) and ``check(name, value)`` (a ValueError naming the
    problem, or the value as a float)."""

    SETTINGS: tuple[str, ...] = ()
    DEMO_RANGES: dict[str, tuple[float, float]] = {}

    def __init__(self, rng: np.random.Generator | int | None = None,
                 ranges: dict[str, tuple[float, float]] | None = None, **settings):
        name = type(self).__name__
        ranges = self.DEMO_RANGES if ranges is None else ranges
        unknown = sorted((set(settings) | set(ranges)) - set(self.SETTINGS))
        if unknown:
            raise ValueError(f"unknown {name} settings {unknown}; known: {self.SETTINGS}")
        for key, value in settings.items():
            setattr(self, key, self.check(key, value))
        self.ranges: dict[str, tuple[float, float]] = {}
        for key, (lo, hi) in ranges.items():
            lo, hi = self.check(key, lo), self.check(key, hi)
            if not lo <= hi:
                raise ValueError(f"{name} range of {key} must satisfy low <= high, "
                                 f"got {(lo, hi)}")
            self.ranges[key] = (lo, hi)
        self.rng = None if rng is None else np.random.default_rng(rng)

    def check(self, name: str, value) -> float:
        """``value`` as a float if it is a valid ``name`` setting, else a ValueError."""
        value = float(value)
        if not np.isfinite(value):
            raise ValueError(f"{type(self).__name__} {name} must be finite, got {value}")
        return value

    def settings(self) -> dict[str, float]:
        """The current settings by name."""
        return {name: float(getattr(self, name)) for name in self.SETTINGS}

    def draw_settings(self) -> None:
        """With ``rng``: draw every setting named in ``ranges`` from its ``U(low, high)``."""
        if self.rng is not None:
            for name, (lo, hi) in self.ranges.items():
                setattr(self, name, float(self.rng.uniform(lo, hi)))
