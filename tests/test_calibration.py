"""Calibration to a new person (pipeline/core/calibration.py, pipeline/evaluate/calibration.py):
known answers on synthetic candidates."""

from __future__ import annotations

import numpy as np
import pandas as pd

from pipeline.core import calibration as C
from pipeline.evaluate import calibration as E


def _person(trials: int, likes_objects: bool, rng) -> pd.DataFrame:
    """Two candidates a trial: a gap path the selector prefers by 0.1-0.3 and a path that
    moves one obstacle; the person takes the obstacle path when `likes_objects`."""
    rows = []
    for t in range(trials):
        margin = rng.uniform(0.1, 0.3)
        for c, (objects, score) in enumerate(((0, 0.5 + margin), (1, 0.5))):
            took = (objects == 1) == likes_objects
            rows.append(
                {
                    "fold": 0,
                    "participant": "p",
                    "trial": t,
                    "candidate": c,
                    "score": score,
                    "objects": objects,
                    "s_hlp": 1.0 if took else 0.0,
                }
            )
    return pd.DataFrame(rows)


def _arrays(df):
    return E._arrays(df.sort_values(["trial", "candidate"]))


def test_a_person_who_moves_obstacles_gets_a_positive_bias():
    df = _person(30, True, np.random.default_rng(0))
    assert C.score_with_bias(*_arrays(df), 0.0).mean() == 0.0  # the selector alone misses all
    bias = C.fit_bias(*_arrays(df.iloc[:10]))
    assert 0.3 <= bias <= 1.0
    assert C.score_with_bias(*_arrays(df), bias).mean() == 1.0


def test_a_person_like_the_selector_keeps_no_bias_and_no_calibration_is_zero():
    df = _person(30, False, np.random.default_rng(1))
    assert C.fit_bias(*_arrays(df)) == 0.0  # no bias does better than none
    assert C.fit_bias(*_arrays(df.iloc[:0])) == 0.0


def test_the_curve_scores_the_same_trials_for_every_k():
    rng = np.random.default_rng(2)
    df = pd.concat(
        [
            _person(50, True, rng).assign(participant="a"),
            _person(50, False, rng).assign(participant="b"),
        ]
    )
    rows = E.curve(df, ks=(0, 1, 5, 20), draws=3, seed=0)
    assert set(rows["scored"]) == {30}
    by_k = rows.groupby("k")["s_hlp"].mean()
    assert by_k[0] == 0.5  # a is always missed, b always matched
    assert by_k[20] == 1.0 and by_k[5] == 1.0
    rep = E.report(df, rows, "corrected", ks=(0, 1, 5, 20), draws=3)
    assert rep["participants"] == 2 and rep["participants_left_out"] == 0
    assert rep["s_hlp_mean"][0] == 0.5
