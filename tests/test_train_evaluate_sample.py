"""Smoke run of train and evaluate on the sample: files, cards, Table I, recordings."""

from __future__ import annotations

import json

import pyarrow.parquet as pq
import pytest

from pipeline import rerun_io, schemas
from pipeline.cli import main
from pipeline.evaluate.run import run as evaluate
from pipeline.learning.learners import MODELS
from pipeline.params import EvaluateParams
from pipeline.splits import fold_participants
from pipeline.train.run import TABLES
from pipeline.train.view import save_recording


def test_models_and_cards(sample_models):
    splits = pq.read_table(sample_models / "splits.parquet")
    for mode in ("reference", "corrected"):
        for k in (0, 1):
            folder = sample_models / mode / f"fold_{k}"
            for name in MODELS:
                card = json.loads((folder / f"{name}.json").read_text())
                assert card["training_participants"] == fold_participants(splits, k, "train")
                assert len(card["validation"]) == 2 and 0 <= card["chosen_split"] < 2
    gap = json.loads((sample_models / "reference" / "fold_0" / "gap.json").read_text())
    assert gap["features"] == ["d_start", "d_target", "size", "theta_start", "theta_target"]
    assert gap["validation"][0]["total"] > 0.8


def test_evaluate_writes_table1(sample_ingest, sample_segment, sample_models, tmp_path):
    report = evaluate(
        sample_ingest,
        sample_segment,
        sample_models,
        tmp_path / "evaluated",
        tmp_path / "reports",
        ("reference", "corrected"),
        EvaluateParams(workers=2),
        quiet=True,
    )
    table = pq.read_table(tmp_path / "evaluated" / "trials.parquet")
    schemas.validate(table, schemas.EVAL_TRIALS, "evaluated trials")
    s = set(table.column("s_hlp").to_pylist())
    assert s <= {0.0, 0.25, 0.5, 0.75, 1.0}
    for mode in ("reference", "corrected"):
        t1 = report["modes"][mode]["table1"]
        assert set(t1) == {"cg_accuracy", "co_accuracy", "s_hlp", "i_d", "i_e"}
        assert 0 <= t1["s_hlp"]["mean"] <= 1
    assert json.loads((tmp_path / "reports" / "table1.json").read_text())["paper"]["s_hlp"] == {
        "mean": 0.70,
        "std": 0.011,
    }
    md = (tmp_path / "reports" / "table1.md").read_text()
    assert "| s_HLP | 0.70 ± 0.011 |" in md and "Human ceiling" in md
    for png in ("s_hlp_by_participant.png", "confusion_reference.png"):
        assert (tmp_path / "reports" / png).stat().st_size > 1000


def test_recordings_read_back(sample_ingest, sample_segment, sample_models, tmp_path):
    save_recording(
        tmp_path / "train.rrd", sample_models, sample_segment, ("reference", "corrected"), TABLES
    )
    summary = rerun_io.summarize(tmp_path / "train.rrd")
    # One view per learner: each metric's mean over the folds, the headline's lowest and
    # highest fold beside it; RMSEs and row counts on their own axes.
    for line in ("mean", "lowest", "highest"):
        assert summary[f"train/reference/gap/accuracy/total/{line}"]["rows"] == 2  # 2 MC splits
        assert f"train/reference/arm_sh/rmse/rmse/{line}" in summary
    assert "train/reference/gap/accuracy/positive/mean" in summary
    assert "train/reference/gap/accuracy/positive/lowest" not in summary
    assert "rows/gap/reference/fold_0" in summary
    assert "features/reference/path/collision/class_1" in summary
    from pipeline.evaluate.view import save_recording as save_plans

    names = save_plans(
        tmp_path / "evaluate.rrd", sample_ingest, sample_segment, sample_models, "reference", 2
    )
    summary = rerun_io.summarize(tmp_path / "evaluate.rrd")
    assert len(names) == 2
    root = f"plans/{names[0]}/scene"
    assert summary[f"{root}/plan/arm"]["rows"] >= 3  # one arm per planned step
    assert summary[f"{root}/human/path"]["static"]


def test_plan_command_prints_a_plan(sample_models, tmp_path, capsys):
    scene = {
        "obstacles": [
            {"name": "Short", "x": -0.2675, "z": -0.105, "width": 0.05, "depth": 0.05},
            {"name": "Long", "x": -0.0775, "z": -0.105, "width": 0.15, "depth": 0.05},
            {"name": "Med", "x": 0.2025, "z": -0.105, "width": 0.10, "depth": 0.05},
            {"name": "Long-1", "x": -0.0575, "z": 0.055, "width": 0.15, "depth": 0.05},
            {"name": "Short-1", "x": 0.1525, "z": 0.055, "width": 0.05, "depth": 0.05},
        ],
        "target": {"x": 0.0, "z": 0.175},
        "start": {"x": 0.0, "z": -0.25},
    }
    path = tmp_path / "scene.json"
    path.write_text(json.dumps(scene))
    assert main(["plan", str(path), "--models", str(sample_models / "reference" / "fold_0")]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out["decisions"]) <= {"gap", "object"}
    assert out["keypoints"][-1]["label"] == "Target"
    path.write_text(json.dumps({"obstacles": []}))
    assert main(["plan", str(path), "--models", str(sample_models / "reference" / "fold_0")]) == 2
    assert "missing field 'target'" in capsys.readouterr().err


@pytest.mark.parametrize(
    "args, words",
    [
        (["train", "--in", "nowhere", "--out", "{tmp}/x"], "--in nowhere does not exist"),
        (["evaluate", "--models", "nowhere", "--out", "{tmp}/e"], "does not exist; run `hlp"),
    ],
)
def test_missing_inputs_exit_with_one_line(tmp_path, capsys, monkeypatch, args, words):
    monkeypatch.chdir(tmp_path)  # no data/ here: the default input folders are missing too
    assert main([a.format(tmp=tmp_path) for a in args]) == 2
    assert words in capsys.readouterr().err
