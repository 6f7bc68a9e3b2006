"""The segment stage on the sample: tables against their schemas, counts that reconcile,
the rerun recording read back, and bad data rejected with a reason, never a crash."""

from __future__ import annotations

import json
import shutil

import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq
import pytest

from pipeline import rerun_io, schemas
from pipeline.cli import main
from pipeline.params import SegmentParams
from pipeline.segment.run import run


def test_tables_validate_and_reconcile(sample_ingest, sample_segment):
    trials = pq.read_table(sample_ingest / "trials.parquet")
    demos_expected = trials.filter(
        pc.and_(pc.equal(trials["block"], "structured"), pc.equal(trials["outcome"], "Success"))
    ).num_rows
    report = json.loads((sample_segment / "report.json").read_text())
    assert report["demos"] == demos_expected == 82
    for mode in ("reference", "corrected"):
        tables = {
            n: pq.read_table(sample_segment / mode / f"{n}.parquet") for n in schemas.SEGMENT_TABLES
        }
        for name, table in tables.items():
            schemas.validate(table, schemas.SEGMENT_TABLES[name], name)
        demos = tables["demos"]
        r = report["modes"][mode]
        assert demos.num_rows == 82 == r["segmented"] + r["rejected"]
        seg = demos.filter(pc.equal(demos["status"], "segmented"))
        assert tables["examples_path"].num_rows == 49 * seg.num_rows
        assert pc.sum(tables["examples_path"]["label"]).as_py() == seg.num_rows
        assert tables["keypoints"].num_rows == pc.sum(seg["n_keypoints"]).as_py()
        assert tables["examples_arm"].num_rows == tables["keypoints"].num_rows - seg.num_rows
        both = seg.filter(pc.equal(seg["interaction"], "[1 1]")).num_rows
        none = seg.filter(pc.equal(seg["interaction"], "[0 0]")).num_rows
        assert tables["examples_gap"].num_rows == 8 * (seg.num_rows - both)
        assert tables["examples_object"].num_rows == 6 * (seg.num_rows - none)
        assert (
            tables["examples_direction"].num_rows
            == pc.sum(pc.list_value_length(seg["moved_objects"])).as_py()
        )


def test_worked_example_rows_in_the_tables(sample_segment):
    demos = pq.read_table(sample_segment / "reference" / "demos.parquet").to_pylist()
    t025 = next(d for d in demos if d["participant"] == "sub_01" and d["trial"] == 25)
    assert t025["interaction"] == "[1 1]"
    assert (t025["row1_object"], t025["row1_direction"]) == ("FailOnTouchObstacleLong", "FF")
    assert (t025["row2_object"], t025["row2_direction"]) == ("FailOnTouchObstacleLong-1", "LL")
    assert (t025["path_i"], t025["path_j"]) == (7, 5)
    t012 = next(d for d in demos if d["participant"] == "sub_01" and d["trial"] == 12)
    assert (t012["row1_kind"], t012["row1_gap"], t012["row2_gap"]) == ("gap", 4, 7)
    kp = pq.read_table(sample_segment / "reference" / "keypoints.parquet").to_pylist()
    t012_kp = [k for k in kp if k["participant"] == "sub_01" and k["trial"] == 12]
    assert [k["element"] for k in t012_kp] == ["", "gap 4", "gap 7", "Target"]


def test_segment_recording_read_back(sample_segment):
    summary = rerun_io.summarize(sample_segment.parent / "segment.rrd")
    root = "trials/sub_01_T012"
    gaps = sorted(k for k in summary if k.startswith(f"{root}/gaps/"))
    assert len(gaps) == 8
    assert summary[f"{root}/keypoints"]["static"]
    assert summary[f"{root}/decisions"]["static"]
    assert summary[f"{root}/angles/theta_sh"]["rows"] == 371
    assert summary[f"{root}/angles/theta_el"]["rows"] == 371
    assert summary[f"{root}/arm/joints"]["rows"] == 371
    assert len([k for k in summary if k.startswith(f"{root}/obstacles/")]) == 6
    assert {k.split("/")[1] for k in summary if k.startswith("trials/")} == {
        "sub_01_T025",
        "sub_01_T012",
        "sub_01_T011",
        "sub_02_T020",
    }


def test_view_saves_one_demo_and_names_valid_choices(sample_ingest, tmp_path, capsys):
    out = tmp_path / "v.rrd"
    assert main(["view", "sub_01", "T025", "--in", str(sample_ingest), "--save", str(out)]) == 0
    summary = rerun_io.summarize(out)
    assert "trials/sub_01_T025/keypoints" in summary
    assert main(["view", "sub_31", "25", "--in", str(sample_ingest), "--save", str(out)]) == 2
    err = capsys.readouterr().err
    assert "participant 'sub_31' has no demos; found: sub_01, sub_02" in err
    assert main(["view", "sub_01", "4", "--in", str(sample_ingest), "--save", str(out)]) == 2
    assert "not a success of the structured block" in capsys.readouterr().err


def test_view_general_mode_draws_the_found_rows_of_a_practice_trial(sample_ingest, tmp_path):
    out = tmp_path / "v.rrd"
    args = ["view", "sub_01", "T004", "--in", str(sample_ingest), "--mode", "general"]
    assert main([*args, "--save", str(out)]) == 0
    summary = rerun_io.summarize(out)
    rows = sorted(k for k in summary if k.startswith("trials/sub_01_T004/rows/"))
    assert rows == ["trials/sub_01_T004/rows/row_1", "trials/sub_01_T004/rows/row_2"]
    assert "trials/sub_01_T004/keypoints" in summary


def _broken_copy(sample_ingest, tmp_path, edit_objects=None, edit_frames=None):
    """A copy of the sample ingest output with sub_01's data edited."""
    dest = tmp_path / "ingested"
    shutil.copytree(sample_ingest, dest, ignore=shutil.ignore_patterns("mcap"))
    if edit_objects:
        objects = pq.read_table(dest / "objects.parquet").to_pylist()
        pq.write_table(
            pa.Table.from_pylist(edit_objects(objects), schemas.OBJECTS), dest / "objects.parquet"
        )
    if edit_frames:
        frames = pq.read_table(dest / "frames" / "sub_01.parquet")
        pq.write_table(edit_frames(frames), dest / "frames" / "sub_01.parquet")
    return dest


def _demo(out, trial, mode="reference"):
    demos = pq.read_table(out / mode / "demos.parquet").to_pylist()
    return next(d for d in demos if d["participant"] == "sub_01" and d["trial"] == trial)


def _is(row, trial, field, value):
    return row["participant"] == "sub_01" and row["trial"] == trial and row[field] == value


@pytest.mark.parametrize(
    "name, edit_objects, code, words",
    [
        (
            "row without obstacle",
            lambda rows: [r for r in rows if not _is(r, 12, "object", "FailOnTouchObstacleMed-1")],
            "bad_scene",
            "expected 6 obstacles in 2 rows",
        ),
        (
            "overlapping obstacles",
            lambda rows: [
                {**r, "x": -0.1275} if _is(r, 12, "object", "FailOnTouchObstacleShort-1") else r
                for r in rows
            ],
            "bad_scene",
            "obstacles overlap",
        ),
        (
            "unstructured layout",
            lambda rows: [
                {**r, "z": 0.02 * r["row_index"]}
                if r["participant"] == "sub_01" and r["trial"] == 12 and r["kind"] == "obstacle"
                else r
                for r in rows
            ],
            "layout_check",
            "not -0.105",
        ),
    ],
)
def test_bad_scenes_are_rejected(sample_ingest, tmp_path, name, edit_objects, code, words):
    src = _broken_copy(sample_ingest, tmp_path, edit_objects=edit_objects)
    run(SegmentParams(workers=1), src, tmp_path / "seg", quiet=True)
    row = _demo(tmp_path / "seg", 12)
    assert (row["status"], row["reason_code"]) == ("rejected", code), name
    assert words in row["reason"]
    assert _demo(tmp_path / "seg", 25)["status"] == "segmented"  # the others are untouched


def test_unstructured_layout_without_two_rows(sample_ingest, tmp_path):
    """Random depths for every obstacle, first row at -0.105 kept: no two rows."""

    def edit(rows):
        out = []
        for r in rows:
            if (
                r["participant"] == "sub_01"
                and r["trial"] == 12
                and r["kind"] == "obstacle"
                and r["object"].endswith("-1")
            ):
                r = {**r, "z": 0.03 * r["row_index"]}
            out.append(r)
        return out

    src = _broken_copy(sample_ingest, tmp_path, edit_objects=edit)
    run(SegmentParams(workers=1), src, tmp_path / "seg", quiet=True)
    row = _demo(tmp_path / "seg", 12)
    assert (row["status"], row["reason_code"]) == ("rejected", "bad_scene")
    assert "in 4 rows" in row["reason"]


def test_too_short_tracks_are_rejected(sample_ingest, tmp_path):
    def edit(frames):
        t = frames.column("trial").to_numpy()
        f = frames.column("frame").to_numpy()
        return frames.filter(pa.array((t != 12) | (f < 2)))

    src = _broken_copy(sample_ingest, tmp_path, edit_frames=edit)
    run(SegmentParams(workers=1), src, tmp_path / "seg", quiet=True)
    row = _demo(tmp_path / "seg", 12)
    assert (row["status"], row["reason_code"]) == ("rejected", "short_track")
    assert "2 samples" in row["reason"]


def test_segment_needs_an_ingest_output(tmp_path, capsys):
    (tmp_path / "i").mkdir()
    (tmp_path / "i" / "trials.parquet").write_bytes(b"")
    assert main(["segment", "--in", str(tmp_path / "i"), "--out", str(tmp_path / "o")]) == 2
    assert "expected the output of `hlp ingest`" in capsys.readouterr().err
