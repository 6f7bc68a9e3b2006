"""The learned path selector: the choice rule, candidate features, nested inner groups, a
case where the right selection is known, and the select stage on the sample feeding Table I."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from pipeline.core import selection
from pipeline.core.planner import Element
from pipeline.params import SelectParams, TrainParams
from pipeline.train import selector as S
from tests.conftest import SMALL_TRAIN


class _Fixed:
    def __init__(self, scores):
        self.scores = np.asarray(scores, float)

    def score(self, features):
        return self.scores


def test_choose_least_collision_without_a_selector_and_the_best_score_with_one():
    collisions = [0.3, 0.1, 0.2]
    features = np.zeros((3, len(selection.FEATURES)))
    assert selection.choose(features, collisions, None) == 1
    assert selection.choose(features, collisions, _Fixed([0.2, 0.5, 0.9])) == 2
    assert selection.choose(features, collisions, _Fixed([0.9, 0.1, 0.9])) == 2  # tie: collision
    assert selection.choose(features[:1], [0.0], _Fixed([0.1])) == 0


def test_candidate_features_known_answer():
    gap = Element("gap", 1, np.array([0.1, -0.105, 0.08, 0.05]))
    obj = Element("object", 0, np.array([-0.2, 0.055, 0.15, 0.05]))
    f = selection.candidate_features(
        [(gap, obj), (gap, gap)],
        gap_scores=np.array([-1.0, 0.5, 0.2]),
        obj_scores=np.array([0.7, -0.3]),
        gap_row=np.array([0, 0, 1]),
        obstacle_row=np.array([1, 0]),
        path_scores=np.array([0.4, -0.2]),
        collisions=[0.5, 0.2],
        start_x=0.0,
    )
    row = dict(zip(selection.FEATURES, f[0], strict=True))
    assert row["object_1"] == 0 and row["object_2"] == 1
    assert row["score_1"] == 0.5 and row["score_2"] == 0.7
    assert row["score_gap_1"] == 0.5 and row["score_object_1"] == -0.3
    assert row["score_gap_2"] == 0.2 and row["score_object_2"] == 0.7
    assert row["path_score"] == 0.4 and row["collision"] == 0.5
    assert row["collision_over_min"] == pytest.approx(0.3) and row["candidates"] == 2
    assert row["offset_1"] == pytest.approx(0.1) and row["offset_2"] == pytest.approx(0.2)
    assert row["width_1"] == 0.08 and row["width_2"] == 0.15


def test_inner_groups_partition_the_training_participants():
    people = [f"sub_{k:02d}" for k in range(1, 20)]
    groups = S.inner_groups(people, 3, seed=1, fold=2)
    assert len(groups) == 3 and sorted(p for g in groups for p in g) == people
    assert [len(g) for g in groups] == [7, 6, 6]
    assert groups == S.inner_groups(people, 3, seed=1, fold=2)
    assert groups != S.inner_groups(people, 3, seed=1, fold=3)


def test_validation_learns_a_known_preference_and_beats_the_rules():
    """People always take the candidate whose first element is a gap; collision and Cc
    scores are noise. The selector fitted on other groups must find that; the rules not."""
    rng = np.random.default_rng(0)
    rows = []
    for t in range(300):
        for k, first_object in enumerate(rng.permutation([0, 1])):
            rows.append(
                {
                    "participant": f"sub_{t % 6:02d}",
                    "trial": t,
                    "group": t % 3,
                    "candidate": k,
                    **{name: rng.normal() for name in selection.FEATURES},
                    "object_1": float(first_object),
                    "s_hlp": 1.0 if first_object == 0 else 0.25,
                }
            )
    v = S.validate(pd.DataFrame(rows), alpha=1.0)
    assert v["s_hlp_oracle"] == 1.0
    assert v["s_hlp_learned"] == 1.0
    assert v["s_hlp_least_collision"] < 0.8 and v["s_hlp_first_candidate"] < 0.8


def test_select_stage_on_the_sample_and_table1_with_both_selections(
    sample_ingest, sample_segment, sample_models, tmp_path
):
    from pipeline.evaluate.run import run as evaluate
    from pipeline.select.run import run as select

    out = tmp_path / "selectors"
    params = SelectParams(inner_groups=2, workers=2)
    train = TrainParams(**{**SMALL_TRAIN, "mc_splits": 1})
    report = select(params, train, sample_ingest, sample_segment, sample_models, out, quiet=True)
    card = json.loads((out / "corrected" / "fold_0" / "selector.json").read_text())
    assert card["learner"] == "selector" and card["features"] == list(S.FEATURES)
    training = set(card["training_participants"])
    splits = pd.read_parquet(sample_models / "splits.parquet")
    test = set(splits[(splits["fold"] == 0) & (splits["role"] == "test")]["participant"])
    assert training and not training & test  # no test participant in its data
    v = report["modes"]["corrected"]["fold_0"]
    assert v["trials"] > 0 and 0 <= v["s_hlp_learned"] <= v["s_hlp_oracle"] <= 1
    rows = pd.read_parquet(out / "corrected" / "fold_0" / "candidates.parquet")
    assert set(rows["participant"]) == training
    # The planner's numpy scoring is the saved pipeline's prediction.
    selector = S.LearnedSelector(out / "corrected" / "fold_0", "corrected")
    x = rows[list(S.FEATURES)].to_numpy(float)
    np.testing.assert_allclose(selector.score(x), selector._model.predict(x), atol=1e-12)
    evaluated = tmp_path / "evaluated"
    result = evaluate(
        sample_ingest,
        sample_segment,
        sample_models,
        evaluated,
        tmp_path / "reports",
        ("reference", "corrected"),
        quiet=True,
        selectors_dir=out,
    )
    corrected = result["modes"]["corrected"]
    assert 0 <= corrected["learned_selection"]["s_hlp"]["mean"] <= 1
    assert "learned_selection" not in result["modes"]["reference"]  # no selector for it
    trials = pd.read_parquet(evaluated / "trials.parquet")
    hlp = trials[(trials["mode"] == "corrected") & (trials["method"] == "hlp")]
    learned = trials[(trials["mode"] == "corrected") & (trials["method"] == "hlp_learned")]
    assert len(hlp) == len(learned) > 0
    # the same learners: only the choice among the same candidates differs
    assert (hlp["gap_correct"].to_numpy() == learned["gap_correct"].to_numpy()).all()
    md = (tmp_path / "reports" / "table1.md").read_text()
    assert "| corrected | learned |" in md
    cal = json.loads((tmp_path / "reports" / "calibration_corrected.json").read_text())
    # The sample's people have too few demos for k up to 40: all counted as left out.
    assert cal["participants"] == cal["participants_left_out"] > 0
    assert (tmp_path / "reports" / "calibration_corrected.png").stat().st_size > 0


def test_learning_curve_on_the_sample(sample_ingest, sample_segment, sample_models, tmp_path):
    from pipeline.params import CurveParams
    from pipeline.select.curve import run as curve

    train = TrainParams(**{**SMALL_TRAIN, "mc_splits": 1})
    report = curve(
        CurveParams(sizes=(3, 5), draws=2),
        train,
        SelectParams(inner_groups=3),
        sample_ingest,
        sample_segment,
        sample_models,
        tmp_path / "curve",
        tmp_path / "reports",
        quiet=True,
    )
    assert report["skipped_sizes"] == [5]  # a fold has 4 training participants
    points = pd.read_parquet(tmp_path / "curve" / "points.parquet")
    assert sorted(points["selection"].unique()) == ["learned", "least collision"]
    assert len(points) == 4 and points["s_hlp"].between(0, 1).all()
    splits = pd.read_parquet(sample_models / "splits.parquet")
    for _, p in points.iterrows():  # each draw trains on 3 of its fold's training participants
        mine = splits[(splits["fold"] == p["fold"]) & (splits["role"] == "test")]
        test = set(mine["participant"])
        people = set(p["training_participants"].split(","))
        assert len(people) == 3 and not people & test
        assert p["trials"] > 0
    csv = pd.read_csv(tmp_path / "reports" / "learning_curve.csv")
    assert list(csv.columns) == ["size", "draw", "learned", "least_collision"]
    assert (tmp_path / "reports" / "learning_curve.png").stat().st_size > 0
