"""Table I's aggregation on hand-built per-trial frames: known answers, and the reference's
pooling over folds (Q29) against the paper's per-fold metric."""

from __future__ import annotations

import pandas as pd
import pytest

from pipeline.evaluate.run import aggregate, fold_metrics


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
