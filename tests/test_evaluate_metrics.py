"""Table I's aggregation on hand-built per-trial frames: known answers, the reference's
pooling over folds (Q29) against the paper's per-fold metric, the split by scene kind and
each participant's style."""

from __future__ import annotations

import pandas as pd
import pytest

from pipeline.evaluate.table1 import aggregate, by_scene_kind, fold_metrics, participant_style


def _trials() -> pd.DataFrame:
    # Three trials: D = (1, 1), (1, 0), (0, 1); E = (1, 0), (1, 0), (0, 0).
    return pd.DataFrame(
        {
            "fold": [0, 0, 1],
            "gap_correct": [7, 6, 8],
            "gaps": [8, 8, 8],
            "object_correct": [5, 6, 3],
            "objects": [6, 6, 6],
            "d1": [1, 1, 0],
            "d2": [1, 0, 1],
            "e1": [1, 1, 0],
            "e2": [0, 0, 0],
            "s_hlp": [0.75, 0.5, 0.25],
            "interaction": ["[1 1]", "[1 0]", "[0 0]"],
            "config_count": [2, 1, 0],
            "config_sq_error_sh": [0.02, 0.01, 0.0],
            "config_sq_error_el": [0.08, 0.01, 0.0],
        }
    )


def test_aggregate_of_a_hand_built_frame():
    m = aggregate(_trials())
    assert m["cg_accuracy"] == pytest.approx(21 / 24)  # correct gap labels over all gaps
    assert m["co_accuracy"] == pytest.approx(14 / 18)
    assert m["s_hlp"] == pytest.approx(0.5)
    assert m["i_d"] == pytest.approx((2 / 3 + 2 / 3) / 2)  # mean of the two rows' D
    assert m["i_e"] == pytest.approx((2 / 3 + 0) / 2)
    assert m["cg_accuracy_without_both_object_rows"] == pytest.approx(14 / 16)
    assert m["trials"] == 3
    assert m["config_rmse_sh"] == pytest.approx((0.03 / 3) ** 0.5)  # over 3 configurations
    assert m["config_rmse_el"] == pytest.approx((0.09 / 3) ** 0.5)


def test_reference_pools_folds_and_corrected_does_not():
    df = _trials()
    reference = fold_metrics(df, "reference", 2)
    corrected = fold_metrics(df, "corrected", 2)
    assert reference[0]["s_hlp"] == corrected[0]["s_hlp"] == pytest.approx(0.625)
    assert reference[1]["s_hlp"] == pytest.approx(0.5)  # folds 0..1 pooled (Q29)
    assert corrected[1]["s_hlp"] == pytest.approx(0.25)  # fold 1 alone


def _with_people(df: pd.DataFrame) -> pd.DataFrame:
    return df.assign(
        mode="corrected",
        participant=["sub_01", "sub_01", "sub_02"],
        trial=[25, 60, 25],
        human_row1=["object", "gap", "gap"],
        human_row2=["object", "object", "gap"],
        plan_row1=["object", "object", "gap"],
        plan_row2=["gap", "object", "object"],
    )


def test_split_by_scene_kind_and_participant_style():
    df = _with_people(_trials())
    trials = pd.DataFrame(
        {
            "participant": ["sub_01", "sub_01", "sub_02"],
            "trial": [25, 60, 25],
            "shared_trial": [True, False, True],
        }
    )
    kinds = by_scene_kind(df, trials, "corrected", 2)
    assert kinds["shared"]["trials"] == 2 and kinds["not_shared"]["trials"] == 1
    # shared: trial 0 in fold 0 (0.75), trial 2 in fold 1 (0.25); the other scene: fold 0 only
    assert kinds["shared"]["s_hlp"]["mean"] == pytest.approx(0.5)
    assert kinds["not_shared"]["s_hlp"] == {"mean": pytest.approx(0.5), "std": 0.0}
    style = participant_style(df).set_index("participant")
    assert style.loc["sub_01", "object_rate"] == pytest.approx(3 / 4)
    assert style.loc["sub_02", "object_rate"] == 0.0
    assert style.loc["sub_01", "plan_object_rate"] == pytest.approx(3 / 4)
    assert style.loc["sub_02", "plan_object_rate"] == pytest.approx(1 / 2)
    assert style.loc["sub_01", "s_hlp"] == pytest.approx(0.625)
    assert style.loc["sub_01", "trials"] == 2
