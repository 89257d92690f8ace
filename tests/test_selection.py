"""Selection: Eq. (13) (expert-action error) is the rule a user gets; Table I's protocol, the
lowest-VR constraint over all rounds and seeds, is ``oracle_selection`` ("oracle (Table I)")."""

import json

import numpy as np
import pytest

from ilcl_lite.ilcl import (ORACLE_LABEL, ILCLConfig, ILCLResult, Round, _result,
                            oracle_selection)
from ilcl_lite.logic import parse
from ilcl_lite.metrics import Metrics
from ilcl_lite.task_specs import get_task

SPEC = get_task("navigation-gt1")


def rec(k, formula, vr, rew, tr=0.0, n=1000):
    return {"round": k, "formula": formula, "VR": vr, "REW": rew, "TR": tr, "n": n}


HISTORIES = {
    0: [rec(0, "true", 100.0, 1.2, 0.3), rec(1, "F pG_dist < 0.08", 20.0, 0.9, 0.1),
        rec(2, "G pR_dist > 0.2", 5.0, 0.80, 0.01), rec(3, "G pB_dist > 0.25", 5.0, 0.85, 0.02)],
    1: [rec(0, "true", 100.0, 1.1, 0.3), rec(1, "pB_dist > 0.25 U pG_dist < 0.08", 3.0, 0.7),
        rec(2, "G pR_dist > 0.3", 40.0, 0.95)],
}


def test_the_lowest_vr_round_of_all_seeds_is_chosen():
    c = oracle_selection(HISTORIES)
    assert (c.seed, c.round, c.formula) == (1, 1, "pB_dist > 0.25 U pG_dist < 0.08")
    assert c.metrics == Metrics(3.0, 0.7, 0.0, 1000)
    seed, k, formula, _ = c
    assert (seed, k) == (1, 1)


def test_ties_go_to_higher_rew_then_lower_tr_then_the_earlier_seed_and_round():
    assert oracle_selection({0: HISTORIES[0]}).round == 3                   # 5.0 / 0.85 wins
    same = [rec(0, "true", 100.0, 1.0), rec(1, "G pR_dist > 0.2", 5.0, 0.8, 0.02),
            rec(2, "G pR_dist > 0.3", 5.0, 0.8, 0.01)]
    assert oracle_selection({4: same}).round == 2                           # lower TR
    twin = {3: same, 2: same}
    assert (oracle_selection(twin).seed, oracle_selection(twin).round) == (2, 2)


def test_results_and_sequences_of_results_are_accepted():
    results = [ILCLResult("ilcl", SPEC.name, seed, "paper", None, history=h)
               for seed, h in HISTORIES.items()]
    assert oracle_selection(results) == oracle_selection(HISTORIES)
    assert oracle_selection(results[0]).round == 3
    assert oracle_selection({s: r for s, r in zip(HISTORIES, results)}).seed == 1


def test_bad_histories_are_named():
    with pytest.raises(ValueError, match="no rounds"):
        oracle_selection({0: []})
    with pytest.raises(ValueError, match="needs round, formula, VR"):
        oracle_selection({0: [{"round": 0, "formula": "true", "VR": 1.0}]})
    with pytest.raises(ValueError, match="NaN"):
        oracle_selection({0: [rec(0, "true", float("nan"), 1.0)]})
    r = ILCLResult("ilcl", SPEC.name, 0, "paper", None, history=HISTORIES[0])
    with pytest.raises(ValueError, match="two results of seed 0"):
        oracle_selection([r, r])
    with pytest.raises(ValueError, match="sequence of them"):
        oracle_selection([HISTORIES[0]])


def test_eq13_stays_the_selected_constraint_and_the_oracle_is_reported_beside_it():
    """Round 1 has the lowest action error (Eq. 13), round 2 the lowest VR (oracle)."""
    specs = [("true", 100.0, 0.05), ("F pG_dist < 0.08", 30.0, 0.01),
             ("G pR_dist > 0.2", 2.0, 0.03)]
    rounds = [Round(k=k, formula=parse(f, names=SPEC.feature_names), fitness=np.nan,
                    policy=None, metrics=Metrics(vr, 0.9, 0.0, 1000), action_error=err,
                    n_learner_total=10 * (k + 1), seconds=1.0)
              for k, (f, vr, err) in enumerate(specs)]
    result = _result("ilcl", SPEC, 0, "paper", ILCLConfig(), rounds, 3.0)
    assert result.selected == 1 and result.constraint == "F pG_dist < 0.08"
    assert result.oracle.round == 2 and result.oracle.formula == "G pR_dist > 0.2"
    d = json.loads(json.dumps(result.to_json(), default=float))
    assert d["selected_round"] == 1 and d["formula"] == "F pG_dist < 0.08"
    assert d["oracle"]["label"] == ORACLE_LABEL == "oracle (Table I)"
    assert (d["oracle"]["round"], d["oracle"]["train"]["VR"]) == (2, 2.0)
    assert parse(d["oracle"]["formula"], names=SPEC.feature_names) == rounds[2].formula
    assert [h["n"] for h in d["history"]] == [1000] * 3
