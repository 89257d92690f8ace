"""ilcl_lite.logic.atom_thresholds and threshold: a formula's atoms per feature."""

import pytest

from ilcl_lite.logic import atom_thresholds, parse, threshold
from ilcl_lite.task_specs import get_task


def test_atom_thresholds_and_threshold_are_the_formulas_atoms():
    for task in ("peg", "wiping", "navigation-gt1", "navigation-gt2"):
        spec = get_task(task)
        phi = spec.gt_formula()
        table = atom_thresholds(phi, spec.feature_names)
        got = sorted((f, op, t) for f, pairs in table.items() for op, t in pairs)
        want = sorted({(spec.feature_names[a.index], a.op, a.threshold) for a in phi.atoms})
        assert got == want
        for a in phi.atoms:
            assert threshold(phi, spec.feature_names[a.index], a.op, spec.feature_names) \
                == a.threshold
    phi = parse("s0 < 0.5 U (s0 > 0.8 & s1 < 0.3 & F s1 < 0.3)")
    assert atom_thresholds(phi) == {"s0": [("<", 0.5), (">", 0.8)], "s1": [("<", 0.3)]}
    assert atom_thresholds(phi, ["x", "y"])["y"] == [("<", 0.3)]   # a repeated atom once


def test_threshold_rejects_missing_ambiguous_and_bad_input():
    phi = parse("s0 < 0.5 & F s0 < 0.7")
    with pytest.raises(ValueError, match="2 atoms"):
        threshold(phi, "s0", "<")
    with pytest.raises(ValueError, match="0 atoms"):
        threshold(phi, "s0", ">")
    with pytest.raises(ValueError, match="op must be"):
        threshold(phi, "s0", "<=")
    with pytest.raises(ValueError, match="names has 1 entries"):
        atom_thresholds(parse("s3 < 1"), ["x"])
    with pytest.raises(TypeError, match="Formula"):
        atom_thresholds("s0 < 1")
