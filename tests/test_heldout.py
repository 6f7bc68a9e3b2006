"""The scene-held-out protocol: folds over scenes and people together, ceilings with known
answers, and a stage that leaks neither a test trial's scene nor its person."""

from __future__ import annotations

import json

import pandas as pd
import pytest

from pipeline.heldout import protocol
from pipeline.learning.fold import fold_fits
from pipeline.params import HeldoutParams, SelectParams, TrainParams
from tests.helpers import SMALL_TRAIN

GAP, OBJ = "gap", "object"


def test_folds_partition_people_and_scenes_together_a_scene_with_its_mirror():
    people = [f"sub_{k:02d}" for k in range(1, 25)]
    key = ((("Long-1", 100, 50), ("Short", -60, 200)), (0, 175), (0, -250))
    keys = {"right": key, "left": protocol.mirror_key(key), "alone": ((), (10, 175), (0, -250))}
    keys |= {f"scene_{k}": ((("Short", k, 0),), (0, 175), (0, -250)) for k in range(1, 18)}
    classes = protocol.scene_classes(keys)
    assert ("left", "right") in classes and ("alone",) in classes and len(classes) == 19
    folds = protocol.folds(people, classes, 5, seed=1)
    assert sorted(p for f in folds for p in f.participants) == people
    assert sorted(s for f in folds for s in f.scenes) == sorted(keys)
    assert any({"left", "right"} <= set(f.scenes) for f in folds)  # held out together
    assert protocol.folds(people, classes, 5, seed=1) == folds  # seeded
    assert protocol.folds(people, classes, 5, seed=2) != folds
    with pytest.raises(ValueError, match="folds"):
        protocol.folds(people[:3], classes, 5, seed=1)


def test_ceilings_on_a_known_scene():
    a = ((GAP, 1), (OBJ, 2))
    b = ((GAP, 1), (OBJ, 3))
    c = ((OBJ, 0), (OBJ, 2))
    people = {"p": a, "q": a, "r": b, "s": c}
    assert protocol.agreement(a, a) == 1.0 and protocol.agreement(a, b) == 0.75
    assert protocol.agreement(a, c) == 0.5  # row 1: another decision; row 2: the same
    assert protocol.majority([a, b, c]) == ((GAP, 1), (OBJ, 2))
    r = protocol.ceiling("p", people)
    assert r["loo_majority"] == 1.0 and r["others"] == 3
    assert r["pairwise"] == pytest.approx((1.0 + 0.75 + 0.5) / 3)
    assert protocol.best_plan(list(people.values())) == a
    assert protocol.ceiling("p", {"p": a}) is None  # nobody else did it


def test_the_stage_leaks_neither_the_scene_nor_the_person(sample_ingest, sample_segment, tmp_path):
    from pipeline.heldout.run import run

    train = TrainParams(**{**SMALL_TRAIN, "mc_splits": 1})
    select = SelectParams(modes=("corrected",), inner_groups=2)
    out, reports = tmp_path / "heldout", tmp_path / "reports"
    result = run(HeldoutParams(folds=2), train, select, sample_ingest, sample_segment, out,
                 reports, quiet=True)  # fmt: skip
    folds = json.loads((out / "folds.json").read_text())
    trials = pd.read_parquet(out / "trials.parquet")
    examples = pd.read_parquet(sample_segment / "corrected" / "examples_gap.parquet")
    names = pd.read_parquet(sample_ingest / "trials.parquet")[
        ["participant", "trial", "trial_name"]
    ]
    left_out = 0
    for f in folds:
        k, people, scenes = f["fold"], set(f["participants"]), set(f["scenes"])
        mine = trials[trials["fold"] == k]
        assert set(mine["participant"]) <= people and set(mine["scene"]) <= scenes
        for card in (out / "models" / "corrected" / f"fold_{k}").glob("*.json"):
            trained = set(json.loads(card.read_text())["training_participants"])
            assert not trained & people, card  # no test person
        rows = pd.read_parquet(out / "selectors" / "corrected" / f"fold_{k}" / "candidates.parquet")
        rows = rows.merge(names, on=["participant", "trial"])
        assert not set(rows["participant"]) & people  # the selector: no test person
        assert not set(rows["trial_name"]) & scenes  # and nobody's demo of a held-out scene
        # The learners' examples: the held-out scenes' demos are really left out.
        held = frozenset(
            (r.participant, int(r.trial)) for r in names.itertuples() if r.trial_name in scenes
        )
        trained = list(f["training_participants"])
        theirs = examples[examples["participant"].isin(trained)]
        pairs = zip(theirs["participant"], theirs["trial"].astype(int), strict=True)
        kept = theirs[[pair not in held for pair in pairs]]
        fits = fold_fits(sample_segment, "corrected", k, trained, train, held, (1,))
        assert len(next(x for x in fits if x.name == "gap").y) == len(kept)
        left_out += len(theirs) - len(kept)
    assert left_out > 0  # the sample's shared scenes were left out somewhere
    assert set(trials["method"]) >= {"hlp", "hlp_learned", "line", "random"}
    others = trials["others"].notna()
    assert trials.loc[others, ["loo_majority", "pairwise", "best_plan"]].notna().all().all()
    # The sample's test people did held-out scenes nobody else did: counted, not scored.
    tested = trials.drop_duplicates(["participant", "trial"])
    assert result["trials"] + result["trials_without_others"] == len(tested) > 0
    assert result["trials_without_others"] == int((~tested["others"].notna()).sum())
    assert (reports / "scene_heldout.md").read_text().startswith("# Scenes nobody in training")
    for pair in result["mirror_pairs"]:  # a scene and its mirror image are held out together
        assert any(set(pair) <= set(f["scenes"]) for f in folds)
