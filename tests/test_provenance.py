"""Provenance at every boundary: cards carry their files' hashes, mode, fold, training
participants and inputs; a stage refuses a folder whose cards do not match its files, that
trained on the participants it tests, or an input folder that is missing or empty."""

from __future__ import annotations

import json
import shutil

import pyarrow.parquet as pq
import pytest
import yaml

from pipeline import store
from pipeline.cli import main
from pipeline.learning.learners import MODELS
from pipeline.models import TrainedModels
from pipeline.splits import fold_participants, read_splits
from tests.helpers import SMALL_TRAIN, small_params


def _refused(capsys, args, *words) -> str:
    assert main(args) == 2, args
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    for w in words:
        assert w in err, err
    return err


def _evaluate(ingest, seg, models, tmp_path, *extra):
    return [
        "evaluate",
        *("--ingest", str(ingest), "--segmented", str(seg), "--models", str(models)),
        *("--out", str(tmp_path / "evaluated"), "--reports", str(tmp_path / "reports")),
        "--quiet",
        *("--params", small_params(tmp_path)),
        *extra,
    ]


def test_every_card_records_its_file_and_provenance(sample_models, sample_segment):
    splits, folds = read_splits(sample_models)
    for mode_dir in (p for p in sample_models.iterdir() if p.is_dir()):
        for k in range(folds):
            for name in MODELS:
                path = mode_dir / f"fold_{k}" / f"{name}.skops"
                card = store.card(path)
                assert card["sha256"] == store.sha256(path)
                assert card["mode"] == mode_dir.name and card["fold"] == k
                assert card["training_participants"] == fold_participants(splits, k, "train")
                inputs = card["inputs"]
                assert inputs and all(
                    store.sha256(sample_segment / mode_dir.name / f) == h for f, h in inputs.items()
                )
                assert {"numpy", "scikit-learn", "python"} <= set(card["versions"])


def test_swapped_fold_folders_are_refused(
    sample_ingest, sample_segment, sample_models, tmp_path, capsys
):
    models = tmp_path / "models"
    shutil.copytree(sample_models, models)
    a, b = models / "corrected" / "fold_0", models / "corrected" / "fold_1"
    a.rename(tmp_path / "swap")
    b.rename(a)
    (tmp_path / "swap").rename(b)
    args = _evaluate(sample_ingest, sample_segment, models, tmp_path)
    _refused(capsys, args, "fold_0", "its card says fold 1")
    assert not (tmp_path / "evaluated").exists()


def test_models_that_saw_the_test_participants_are_refused(sample_models):
    splits, _ = read_splits(sample_models)
    tested = fold_participants(splits, 1, "test")
    folder = sample_models / "corrected" / "fold_0"
    seen = set(store.card(folder / "gap.skops")["training_participants"])
    assert set(tested) & seen, "the sample's folds must overlap for this check"
    with pytest.raises(Exception, match="whom this run tests"):
        TrainedModels(folder, "corrected", unseen=tested)
    TrainedModels(folder, "corrected", 0, fold_participants(splits, 0, "test"))


def test_a_model_copied_from_another_fold_is_refused(sample_models, tmp_path):
    folder = tmp_path / "fold_0"
    shutil.copytree(sample_models / "corrected" / "fold_0", folder)
    shutil.copy(sample_models / "corrected" / "fold_1" / "object.skops", folder / "object.skops")
    with pytest.raises(Exception, match=r"not those its card object\.json"):
        TrainedModels(folder, "corrected", 0)


def test_a_card_without_a_hash_is_refused(sample_models, tmp_path):
    folder = tmp_path / "fold_0"
    shutil.copytree(sample_models / "corrected" / "fold_0", folder)
    card = json.loads((folder / "gap.json").read_text())
    del card["sha256"]
    (folder / "gap.json").write_text(json.dumps(card))
    with pytest.raises(Exception, match="records no sha256"):
        TrainedModels(folder, "corrected")


def test_a_card_without_its_training_participants_is_refused(sample_models, tmp_path):
    folder = tmp_path / "fold_0"
    shutil.copytree(sample_models / "corrected" / "fold_0", folder)
    card = json.loads((folder / "path.json").read_text())
    del card["training_participants"]
    (folder / "path.json").write_text(json.dumps(card))
    with pytest.raises(Exception, match="does not list its training_participants"):
        TrainedModels(folder, "corrected", 0)


def test_a_folder_mixing_two_folds_learners_is_refused(sample_models, tmp_path):
    folder = tmp_path / "fold_0"
    shutil.copytree(sample_models / "corrected" / "fold_0", folder)
    for suffix in (".skops", ".json"):  # the file and its own card: each pair is sound
        shutil.copy(sample_models / "corrected" / "fold_1" / f"direction{suffix}", folder)
    with pytest.raises(Exception, match=r"mixes two trainings: direction\.skops has fold 1"):
        TrainedModels(folder, "corrected")


def test_segment_tables_changed_after_training_are_refused(
    sample_ingest, sample_segment, sample_models, tmp_path, capsys
):
    seg = tmp_path / "segmented"
    shutil.copytree(sample_segment, seg)
    table = seg / "corrected" / "examples_gap.parquet"
    rows = pq.read_table(table)
    pq.write_table(rows.slice(1), table)  # one example fewer than the models learned from
    args = _evaluate(sample_ingest, seg, sample_models, tmp_path)
    _refused(capsys, args, "examples_gap.parquet", "changed after training")
    assert not (tmp_path / "evaluated").exists()


@pytest.mark.parametrize(
    "train, words",
    [({"seed": 2}, "train seed 1, but the params say seed 2"), ({"folds": 3}, "folds 2")],
)
def test_params_other_than_the_models_were_trained_with_are_refused(
    sample_ingest, sample_segment, sample_models, tmp_path, capsys, train, words
):
    params = tmp_path / "other.yaml"
    params.write_text(yaml.safe_dump({"train": {**SMALL_TRAIN, **train}}))
    args = _evaluate(sample_ingest, sample_segment, sample_models, tmp_path)
    args += ["--params", str(params)]
    _refused(capsys, args, words)
    assert not (tmp_path / "evaluated").exists() and not (tmp_path / "reports").exists()


@pytest.mark.parametrize("how", ["missing", "empty", "other stage"])
def test_input_folders_are_checked(
    sample_ingest, sample_segment, sample_models, tmp_path, capsys, how
):
    folder = tmp_path / "selectors"
    if how == "empty":
        folder.mkdir()
    elif how == "other stage":
        folder = sample_models
    args = _evaluate(
        sample_ingest, sample_segment, sample_models, tmp_path, "--selectors", str(folder)
    )
    words = {"missing": "does not exist", "empty": "is an empty folder",
             "other stage": "is an output of `hlp train`"}[how]  # fmt: skip
    _refused(capsys, args, "--selectors", words)


@pytest.mark.parametrize(
    "command",
    [
        ["segment", "--in", "{x}", "--out", "{out}"],
        ["train", "--in", "{x}", "--out", "{out}"],
        ["select", "--ingest", "{x}", "--out", "{out}"],
        ["curve", "--models", "{x}", "--out", "{out}"],
        ["evaluate", "--segmented", "{x}", "--out", "{out}"],
        ["view", "sub_01", "25", "--in", "{x}"],
    ],
)
def test_every_input_option_refuses_a_missing_folder(tmp_path, capsys, monkeypatch, command):
    monkeypatch.chdir(tmp_path)  # the defaults (data/ingested, ...) do not exist here either
    args = [a.format(x=tmp_path / "nowhere", out=tmp_path / "out") for a in command]
    _refused(capsys, args, "does not exist; run `hlp")
    assert not (tmp_path / "out").exists()
