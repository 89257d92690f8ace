"""The ``split`` / ``variant`` constructor arguments every task shares.

``split="train"`` is the demonstrations' setting, ``split="test"`` the paper's novel
environments; ``variant=k`` fixes the k-th novel test environment (test split only).
"""

from __future__ import annotations

import numpy as np

__all__ = ["check_split"]


def check_split(split: str, variant: int | None, n_variants: int) -> None:
    """Raise ValueError unless ``split`` is 'train'/'test' and ``variant`` is None or a test
    variant index in [0, n_variants)."""
    if split not in ("train", "test"):
        raise ValueError(f"split must be 'train' or 'test', got {split!r}")
    if variant is not None:
        if split != "test":
            raise ValueError("variant selects a novel test environment; use it with split='test'")
        if not (isinstance(variant, (int, np.integer)) and 0 <= variant < n_variants):
            raise ValueError(
                f"variant must be None or an int in [0, {n_variants}), got {variant!r}")
