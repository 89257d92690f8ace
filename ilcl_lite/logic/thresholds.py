"""A formula's thresholds per feature: what a figure draws and a check compares against.

- ``atom_thresholds(phi, names)``: feature name -> the ``(op, theta)`` pairs of ``phi``'s atoms;
- ``threshold(phi, feature, op, names)``: the one threshold of ``feature op theta`` in ``phi``.
"""

from __future__ import annotations

from typing import Sequence

from .syntax import Formula

__all__ = ["atom_thresholds", "threshold"]


def _names(phi: Formula, names: Sequence[str] | None) -> list[str]:
    if not isinstance(phi, Formula):
        raise TypeError(f"phi must be a Formula, got {type(phi).__name__}")
    top = max((a.index for a in phi.atoms), default=-1)
    if names is None:
        return [f"s{i}" for i in range(top + 1)]
    names = list(names)
    if top >= len(names):
        raise ValueError(f"phi uses feature s{top} but names has {len(names)} entries")
    return names


def atom_thresholds(phi: Formula, names: Sequence[str] | None = None
                    ) -> dict[str, list[tuple[str, float]]]:
    """Feature name -> the ``(op, threshold)`` pairs of ``phi``'s atoms on it, in pre-order
    (a repeated atom once); ``names`` default ``s0, s1, ...``."""
    names = _names(phi, names)
    out: dict[str, list[tuple[str, float]]] = {}
    for atom in phi.atoms:
        pair = (atom.op, float(atom.threshold))
        entry = out.setdefault(names[atom.index], [])
        if pair not in entry:
            entry.append(pair)
    return out


def threshold(phi: Formula, feature: str, op: str, names: Sequence[str] | None = None) -> float:
    """The threshold of ``phi``'s atom ``feature op theta`` (op ``'<'`` or ``'>'``); a
    ValueError when ``phi`` has none or several different ones."""
    if op not in ("<", ">"):
        raise ValueError(f"op must be '<' or '>', got {op!r}")
    found = [t for o, t in atom_thresholds(phi, names).get(feature, []) if o == op]
    if len(found) != 1:
        raise ValueError(f"phi has {len(found)} atoms '{feature} {op} theta' "
                         f"({found}); threshold needs exactly one")
    return found[0]
