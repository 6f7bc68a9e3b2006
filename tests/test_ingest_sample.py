"""The ingest stage on the real sample archive: counts, schemas, time base, zip == folder."""

from __future__ import annotations

import json
import zipfile

import numpy as np
import pyarrow.compute as pc
import pyarrow.parquet as pq
import pytest

from pipeline import schemas
from pipeline.ingest.run import run
from pipeline.ingested import trial_frames as read_trial_frames
from pipeline.params import IngestParams


def test_every_trial_accounted_for(sample_ingest):
    trials = pq.read_table(sample_ingest / "trials.parquet")
    report = json.loads((sample_ingest / "report.json").read_text())
    # 5 participants x 22 trials, as the data README says.
    assert trials.num_rows == 110 == report["trials_found"]
    assert report["trials_ok"] + report["trials_quarantined"] == report["trials_found"]
    assert set(trials.column("participant").to_pylist()) == {
        "sub_01",
        "sub_02",
        "sub_03",
        "sub_04",
        "sub_06",
    }
    assert report["by_block"] == {"practice": {"ok": 10}, "structured": {"ok": 100}}
    schemas.validate(trials, schemas.TRIALS, "trials")


def test_trial_metadata_from_results_and_participant_list(sample_ingest):
    trials = pq.read_table(sample_ingest / "trials.parquet").to_pylist()
    by_key = {(r["participant"], r["trial"]): r for r in trials}
    t025 = by_key[("sub_01", 25)]
    assert t025["block"] == "structured" and t025["outcome"] == "Success"
    assert t025["shared_trial"] is False and t025["handedness"] == "right"
    assert t025["n_samples"] == 665  # docs/algorithm.md §11.1
    assert t025["t_first"] == pytest.approx(352.6778)
    assert (t025["start_x"], t025["start_z"]) == (0.0, -0.25)
    assert (t025["target_x"], t025["target_z"]) == (0.0, 0.175)
    assert t025["n_obstacles"] == 6
    assert by_key[("sub_02", 25)]["handedness"] == "left"
    assert by_key[("sub_01", 4)]["block"] == "practice"
    assert by_key[("sub_01", 4)]["n_obstacles"] == 4


def test_frames_on_one_time_base(sample_ingest):
    trials = pq.read_table(sample_ingest / "trials.parquet")
    frames = pq.read_table(sample_ingest / "frames")
    schemas.validate(frames, schemas.FRAMES, "frames")
    assert frames.num_rows == pc.sum(trials["n_samples"]).as_py()
    t = read_trial_frames(sample_ingest, "sub_01", 25)
    assert t.num_rows == 665
    time = t.column("time").to_numpy()
    assert np.all(np.diff(time) > 0)
    assert np.array_equal(t.column("frame").to_numpy(), np.arange(665))
    # First sample of §11.1: shoulder (0.1379, -0.567), elbow (0.0944, -0.4383).
    assert t.column("shoulder_pos_x")[0].as_py() == 0.1379
    assert t.column("elbow_pos_z")[0].as_py() == -0.4383
    assert t.column("obstacle_long_pos_x")[0].as_py() == -0.0775
    # Practice trials have no third obstacle per row: those columns are null throughout.
    practice = read_trial_frames(sample_ingest, "sub_01", 4)
    absent = [
        c
        for c in (
            "obstacle_short_1",
            "obstacle_med_1",
            "obstacle_long_1",
            "obstacle_short",
            "obstacle_med",
            "obstacle_long",
        )
        if practice.column(f"{c}_pos_x").null_count == practice.num_rows
    ]
    assert len(absent) == 2


def test_short_object_files_keep_every_tracker_sample(sample_ingest):
    trials = pq.read_table(sample_ingest / "trials.parquet").to_pylist()
    short = [r for r in trials if r["n_short_object_files"]]
    assert short, "the sample has object files one row shorter than the trackers"
    r = short[0]
    t = read_trial_frames(sample_ingest, r["participant"], r["trial"])
    assert t.num_rows == r["n_samples"]
    last = t.slice(t.num_rows - 1).to_pylist()[0]
    nulls = [k for k, v in last.items() if k.endswith("_pos_x") and v is None]
    assert len(nulls) >= r["n_short_object_files"]
    assert last["hand_pos_x"] is not None


def test_repeated_frames_are_kept_and_flagged(sample_ingest):
    report = json.loads((sample_ingest / "report.json").read_text())
    frames = pq.read_table(sample_ingest / "frames", columns=["elbow_repeated", "elbow_pos_x"])
    assert report["repeated_tracker_samples"] > 0
    assert pc.sum(frames["elbow_repeated"]).as_py() > 0
    assert frames["elbow_pos_x"].null_count == 0


def test_tables_carry_units(sample_ingest):
    frames = pq.read_table(sample_ingest / "frames" / "sub_01.parquet")
    assert frames.schema.field("hand_pos_x").metadata[b"unit"] == b"m"
    assert frames.schema.field("hand_rot_y").metadata[b"unit"] == b"deg"
    assert frames.schema.field("time").metadata[b"unit"] == b"s"


def test_interactions_keep_empty_end_time_as_null(sample_ingest):
    log = pq.read_table(sample_ingest / "interactions.parquet")
    schemas.validate(log, schemas.INTERACTIONS, "interactions")
    rows = log.filter(
        pc.and_(pc.equal(log["participant"], "sub_01"), pc.equal(log["trial"], 25))
    ).to_pylist()
    assert len(rows) == 48
    target_pick = [
        r
        for r in rows
        if r["non_dominant_object"] == "Target" and r["interaction_type"] == "PickedUp"
    ]
    assert target_pick[0]["start_time"] == 359.2087 and target_pick[0]["end_time"] is None


def test_objects_layout(sample_ingest):
    objects = pq.read_table(sample_ingest / "objects.parquet")
    schemas.validate(objects, schemas.OBJECTS, "objects")
    rows = objects.filter(
        pc.and_(pc.equal(objects["participant"], "sub_01"), pc.equal(objects["trial"], 25))
    ).to_pylist()
    grid = [r for r in rows if r["layout"] == "grid"]
    assert [r["object"] for r in grid][:2] == ["Target", "FailOnTouchObstacleMed"]
    assert grid[1]["x"] == 0.2025 and grid[1]["z"] == -0.105
    assert {r["kind"] for r in rows} == {"target", "obstacle", "table", "start", "end", "boundary"}


def test_zip_and_folder_give_the_same_tables(sample_zip, tmp_path):
    with zipfile.ZipFile(sample_zip) as zf:
        members = [n for n in zf.namelist() if n.startswith(("dataset/sub_03/", "dataset/part"))]
        zf.extractall(tmp_path / "tree", members)
        sub_zip = tmp_path / "sub03.zip"
        with zipfile.ZipFile(sub_zip, "w") as out:
            for n in members:
                out.writestr(n, zf.read(n))
    a = run(IngestParams(workers=1), sub_zip, tmp_path / "a", quiet=True)
    b = run(IngestParams(workers=1), tmp_path / "tree", tmp_path / "b", quiet=True)
    named = {"source", "sources"}  # the zip's and the folder's own names
    assert {k: v for k, v in a.items() if k not in named} == {
        k: v for k, v in b.items() if k not in named
    }
    for name in (
        "trials.parquet",
        "objects.parquet",
        "interactions.parquet",
        "frames/sub_03.parquet",
    ):
        assert pq.read_table(tmp_path / "a" / name).equals(pq.read_table(tmp_path / "b" / name))
