"""The learned path selector: the choice rule, candidate features, nested inner groups, a
case where the right selection is known, and the select stage on the sample feeding Table I."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from pipeline.cli import main
from pipeline.core import planner, selection
from pipeline.core import rows as rw
from pipeline.core import taskspace as ts
from pipeline.core.modes import quirks
from pipeline.learning import selector as S
from pipeline.params import EvaluateParams, SelectParams, TrainParams
from tests.helpers import GOOD_SCENE as GOOD
from tests.helpers import SMALL_TRAIN


class _Linear:
    """Scores an element by one of its features."""

    wide = True

    def __init__(self, feature, sign=1.0):
        self.k, self.sign = selection.FEATURES.index(feature), sign

    def score(self, features):
        return self.sign * np.asarray(features)[:, self.k]


def test_choose_each_rows_best_element_or_the_best_paper_path():
    f = [np.zeros((3, len(selection.FEATURES))), np.zeros((2, len(selection.FEATURES)))]
    k = selection.FEATURES.index("score")
    f[0][:, k] = [0.2, 0.9, 0.9]  # a tie: the first wins
    f[1][:, k] = [0.5, 0.1]
    chooser = _Linear("score")
    assert selection.choose(f, chooser) == (1, 0)
    # among given paths: the one whose rows score highest in sum
    assert selection.choose(f, chooser, [(0, 0), (2, 1), (0, 1)]) == (2, 1)


def _two_row_scene():
    # row 1: obstacles at x = -0.2, 0.0 (on the start-target line), 0.2; row 2: none on it
    obstacles = [[-0.2, -0.105, 0.1, 0.05], [0.0, -0.105, 0.1, 0.05], [0.2, -0.105, 0.1, 0.05]]
    obstacles += [[-0.25, 0.055, 0.1, 0.05], [-0.1, 0.055, 0.1, 0.05], [0.2, 0.055, 0.1, 0.05]]
    names = [f"o{k}" for k in range(6)]
    return ts.planning_scene(obstacles, names, (0.0, 0.175), (0.0, -0.25))


def test_row_features_known_answer():
    scene = _two_row_scene()
    model = rw.TwoRows(scene, quirks("corrected"))
    gaps = model.gaps_c
    learned = planner.Learned(
        np.array([0, 1, 0, 0, 0, 0, 1, 0]), np.linspace(-1, 0.4, 8),
        np.array([0, 1, 0, 0, 0, 0]), np.array([-0.5, 0.7, -0.2, -1.0, -0.8, -0.3]),
        model.gap_features(), model.object_features(),
    )  # fmt: skip
    rows = [
        [planner.Element("gap", 1, gaps[1]), planner.Element("object", 1, scene.obstacles_c[1])],
        [planner.Element("gap", 6, gaps[6])],
    ]
    f = selection.row_features(model, learned, rows)
    assert [x.shape for x in f] == [(2, len(selection.FEATURES)), (1, len(selection.FEATURES))]
    obj = dict(zip(selection.FEATURES, f[0][1], strict=True))  # the obstacle on the line
    assert obj["object"] == 1 and obj["score"] == 0.7 and obj["accepted"] == 1
    assert obj["best_object"] == 0.7 and obj["margin"] == 0.0
    assert obj["line"] == 1 and obj["line_blocked"] == 1 and obj["line_room"] == 0
    assert obj["detour"] == 0 and obj["width"] == pytest.approx(0.1)
    assert obj["first"] == 1 and obj["last"] == 0
    assert obj["offset"] == pytest.approx(0.0) and obj["rank"] == 0
    assert obj["free"] == model.object_features()[1, 5]
    assert obj["d_start"] == model.object_features()[1, 0]
    assert obj["row_gaps"] == 4 and obj["row_obstacles"] == 3
    gap = dict(zip(selection.FEATURES, f[0][0], strict=True))  # gap 2: between o0 and o1
    assert gap["object"] == 0 and gap["line"] == 0 and gap["margin"] < 0
    assert gap["detour"] == pytest.approx(0.05 + 0.025)  # to the gap's far edge minus a hand
    assert gap["d_start"] == model.gap_features()[1, 0] and gap["free"] == 0
    second = dict(zip(selection.FEATURES, f[1][0], strict=True))
    assert second["last"] == 1 and second["first"] == 0 and second["line"] == 1


def test_a_learned_selection_plans_each_rows_best_element():
    """A selector that prefers the straight-line rule's element plans the line rule."""
    from tests.helpers import RuleModels
    from tests.helpers import plan_two_rows as _plan

    scene = _two_row_scene()
    p = _plan(scene, RuleModels(), selector=_Linear("line"))
    assert [(e.kind, e.index) for e in p.elements] == rw.line_plan(
        rw.TwoRows(scene, quirks("corrected"))
    )
    assert [s.action for s in p.steps][-1] == "target"
    assert p.options.rows[0] and len(p.options.rows[0]) == 7  # every element of the row
    q = _plan(scene, RuleModels(), selector=_Linear("line", -1.0))
    assert q.elements != p.elements


def test_one_prepared_scene_serves_both_selections():
    """A plan from a shared `prepare` equals the plan made alone, for the paper's rule and
    a learned selection; one prepared with other settings is refused."""
    from tests.helpers import RuleModels
    from tests.helpers import plan_two_rows as _plan

    scene = _two_row_scene()
    models, q = RuleModels(), quirks("corrected")
    prepared = planner.prepare(scene, models, q)
    for selector in (None, _Linear("line"), _Linear("line", -1.0)):
        alone = _plan(scene, models, selector=selector)
        shared = _plan(scene, models, selector=selector, prepared=prepared)
        assert shared.elements == alone.elements and shared.candidates == alone.candidates
        assert [s.end_c.tolist() for s in shared.steps] == [s.end_c.tolist() for s in alone.steps]
        assert np.array_equal(shared.path_collisions, alone.path_collisions, equal_nan=True)
    with pytest.raises(ValueError, match="prepared with other"):
        _plan(scene, models, prepared=prepared, min_gap_width=0.1)
    with pytest.raises(ValueError, match="prepared with other"):
        _plan(scene, models, q=quirks("reference"), prepared=prepared)


def test_inner_groups_partition_the_training_participants():
    people = [f"sub_{k:02d}" for k in range(1, 20)]
    groups = S.inner_groups(people, 3, seed=1, fold=2)
    assert len(groups) == 3 and sorted(p for g in groups for p in g) == people
    assert [len(g) for g in groups] == [7, 6, 6]
    assert groups == S.inner_groups(people, 3, seed=1, fold=2)
    assert groups != S.inner_groups(people, 3, seed=1, fold=3)


def test_validation_learns_a_known_preference_and_beats_the_rules():
    """People always go through the gap of a row; the Cg/Co scores and the collision are
    noise. A selector fitted on other groups must find that; the paper's rule not."""
    rng = np.random.default_rng(0)
    elements, paths = [], []
    for t in range(300):
        key = {"participant": f"sub_{t % 6:02d}", "trial": t}
        for r in range(2):
            for i, is_object in enumerate(rng.permutation([0, 1])):
                elements.append(
                    {
                        **key,
                        "group": t % 3,
                        "row": r,
                        "element": i,
                        "paper": True,
                        **{name: rng.normal() for name in selection.FEATURES},
                        "object": float(is_object),
                        "line": float(i == 0),
                        "agreement": 0.0 if is_object else 1.0,
                    }
                )
        for k, path in enumerate([(0, 0), (1, 1), (0, 1)]):
            collision = rng.normal()
            paths += [
                {**key, "path": k, "row": r, "element": i, "collision": collision}
                for r, i in enumerate(path)
            ]
    elements, paths = pd.DataFrame(elements), pd.DataFrame(paths)
    option, scores = S.choose(elements, paths, SelectParams(alphas=(1.0,)))
    rules = S.rules(elements, paths)
    assert rules["oracle_every_path"] == 1.0 and scores[option.name] == 1.0
    assert rules["least_collision"] < 0.9 and rules["line"] < 0.9


def test_select_stage_on_the_sample_and_table1_with_both_selections(
    sample_ingest, sample_segment, sample_models, tmp_path, capsys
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
    # provenance: the file's hash, the candidate tables it was fitted on
    assert card["sha256"] == S.store.sha256(out / "corrected" / "fold_0" / S.FILE)
    assert set(card["inputs"]) == {S.ELEMENTS, S.PAPER_PATHS} and card["fold"] == 0
    v = report["modes"]["corrected"]["fold_0"]
    assert v["trials"] > 0 and 0 <= v["s_hlp_chosen"] <= v["s_hlp_oracle_every_path"] <= 1
    assert card["choice"]["name"] in v["s_hlp_by_option"]
    rows = pd.read_parquet(out / "corrected" / "fold_0" / "candidates.parquet")
    assert set(rows["participant"]) == training
    # each inner group's rows were planned by learners that never saw it
    for g, held in enumerate(card["inner_groups"]):
        assert set(rows.loc[rows["group"] == g, "participant"]) == set(held)
    paper = pd.read_parquet(out / "corrected" / "fold_0" / S.PAPER_PATHS)
    assert set(paper["participant"]) == training
    # The planner's numpy scoring of both model kinds is the saved model's prediction.
    x = rows[list(S.FEATURES)].to_numpy(float)
    for option in (S.Option("all", "ridge", 10.0), S.Option("learners", "boosted")):
        model = S.fit(rows, option)
        folder = tmp_path / "one" / option.family
        S.store.save(model, folder / S.FILE, {**card, "choice": {**card["choice"],
                     "features": option.features, "family": option.family,
                     "alpha": option.alpha, "candidates": option.candidates}})  # fmt: skip
        selector = S.LearnedSelector(folder, "corrected")
        expected = model.predict(x[:, [S.FEATURES.index(c) for c in option.columns()]])
        np.testing.assert_allclose(selector.predict_rows(x), expected, atol=1e-10)
    evaluated = tmp_path / "evaluated"
    result = evaluate(
        sample_ingest,
        sample_segment,
        sample_models,
        evaluated,
        tmp_path / "reports",
        ("reference", "corrected"),
        EvaluateParams(),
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
    for method in ("hlp", "hlp_learned", "line", "random", "hlp_oracle"):
        assert f"| corrected | {method} |" in md
    # every method is scored on the same trials, the oracles never below the selections
    mine = trials[trials["mode"] == "corrected"]
    by = mine.pivot_table("s_hlp", ["fold", "participant", "trial"], "method")
    assert (by["hlp_oracle"] >= by["hlp"] - 1e-12).all()
    assert (by["hlp_oracle_options"] >= by["hlp_learned"] - 1e-12).all()
    baselines = json.loads((tmp_path / "reports" / "baselines.json").read_text())
    assert {r["method"] for r in baselines["rows"]} >= {"hlp", "hlp_learned", "line"}
    assert (tmp_path / "reports" / "baselines.png").stat().st_size > 0
    # `hlp plan --selector` plans a scene file with the learned selection
    scene = tmp_path / "scene.json"
    scene.write_text(json.dumps(GOOD))
    argv = ["plan", str(scene), "--mode", "corrected", "--models"]
    argv += [str(sample_models / "corrected" / "fold_0"), "--selector"]
    assert main([*argv, str(out / "corrected" / "fold_0")]) == 0
    assert json.loads(capsys.readouterr().out)["selection"] == "learned"
    assert main([*argv, str(tmp_path)]) == 2  # no selector there
    assert "hlp select" in capsys.readouterr().err
    assert main([*argv, str(out / "corrected" / "fold_1")]) == 2  # another fold's selector
    assert "was chosen for fold 1" in capsys.readouterr().err
    cal = json.loads((tmp_path / "reports" / "calibration_corrected.json").read_text())
    # The sample's people have too few demos for k up to 40: all counted as left out.
    assert cal["participants"] == cal["participants_left_out"] > 0
    assert (tmp_path / "reports" / "calibration_corrected.png").stat().st_size > 0

    # A learning-curve point of a whole fold is that fold: its learners and selector, planned
    # (not trained again), so it scores what evaluate scores.
    from pipeline.curve.run import run as curve
    from pipeline.params import CurveParams

    args = (sample_ingest, sample_segment, sample_models, tmp_path / "curve", tmp_path / "r")
    curve(CurveParams(sizes=(4,), draws=2), train, params, *args, True, out)
    points = pd.read_parquet(tmp_path / "curve" / "points.parquet")
    assert len(points) == 4 and sorted(points["fold"].unique()) == [0, 1]
    names = {"least collision": "hlp", "learned": "hlp_learned"}
    for _, p in points.iterrows():
        mine = trials[(trials["fold"] == p["fold"]) & (trials["method"] == names[p["selection"]])]
        mine = mine[mine["mode"] == "corrected"]
        assert p["trials"] == len(mine) and p["s_hlp"] == pytest.approx(mine["s_hlp"].mean())


def test_learning_curve_on_the_sample(sample_ingest, sample_segment, sample_models, tmp_path):
    from pipeline.curve.run import run as curve
    from pipeline.params import CurveParams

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
