"""`hlp segment` on damaged or reordered ingest outputs: the same answer whatever the order
of the frames, one line and exit status 2 for what it cannot trust, nothing written."""

from __future__ import annotations

import shutil

import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq
import pytest

from pipeline.cli import main


@pytest.fixture()
def ingest_copy(sample_ingest, tmp_path):
    dest = tmp_path / "ingested"
    shutil.copytree(sample_ingest, dest)
    return dest


def _segment(inp, out, *extra) -> list[str]:
    if "--params" not in extra:
        extra = ("--workers", "1", *extra)
    return ["segment", "--in", str(inp), "--out", str(out), "--quiet", *extra]


def _tables(folder):
    return {p.name: pq.read_table(p) for p in sorted((folder / "reference").glob("*.parquet"))}


def test_shuffled_frames_give_the_same_tables(ingest_copy, sample_segment, tmp_path):
    path = ingest_copy / "frames" / "sub_01.parquet"
    frames = pq.read_table(path)
    order = pa.array(list(reversed(range(frames.num_rows))))
    pq.write_table(frames.take(order), path)
    assert main(_segment(ingest_copy, tmp_path / "out")) == 0
    again, before = _tables(tmp_path / "out"), _tables(sample_segment)
    assert again.keys() == before.keys()
    for name in before:
        assert again[name].equals(before[name]), name


def _refused(capsys, args, *words) -> None:
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    for w in words:
        assert w in err, err


def test_a_duplicated_trial_row_is_refused(ingest_copy, tmp_path, capsys):
    path = ingest_copy / "trials.parquet"
    trials = pq.read_table(path)
    pq.write_table(pa.concat_tables([trials, trials.slice(5, 1)]), path)
    _refused(capsys, _segment(ingest_copy, tmp_path / "out"), "trials.parquet", "duplicated")
    assert not (tmp_path / "out").exists()


def test_a_duplicated_frame_is_refused(ingest_copy, sample_segment, tmp_path, capsys):
    demos = pq.read_table(sample_segment / "reference" / "demos.parquet").to_pylist()
    trial = next(d["trial"] for d in demos if d["participant"] == "sub_02")
    path = ingest_copy / "frames" / "sub_02.parquet"
    frames = pq.read_table(path)
    one = frames.filter(pc.equal(frames["trial"], trial)).slice(10, 1)
    pq.write_table(pa.concat_tables([frames, one]), path)
    _refused(
        capsys, _segment(ingest_copy, tmp_path / "out"), "sub_02.parquet", "appears more than once"
    )


def test_a_table_of_the_wrong_schema_is_refused(ingest_copy, tmp_path, capsys):
    path = ingest_copy / "objects.parquet"
    objects = pq.read_table(path)
    i = objects.schema.get_field_index("x")
    pq.write_table(objects.set_column(i, "x", pc.cast(objects["x"], pa.string())), path)
    _refused(capsys, _segment(ingest_copy, tmp_path / "out"), "objects.parquet", "column 'x'")


@pytest.mark.parametrize(
    ("change", "words"),
    [
        (
            lambda t: t.drop_columns(["elbow_pos_z"]),
            ("sub_02.parquet", "missing column 'elbow_pos_z'"),
        ),
        (
            lambda t: t.set_column(
                t.schema.get_field_index("hand_pos_x"),
                "hand_pos_x",
                pc.cast(t["hand_pos_x"], pa.string()),
            ),
            ("sub_02.parquet", "column 'hand_pos_x'"),
        ),
    ],
)
def test_frames_without_a_track_column_are_refused(ingest_copy, tmp_path, capsys, change, words):
    """The frames are read column by column (only the planar tracks): a track column
    missing or of the wrong type is still named."""
    path = ingest_copy / "frames" / "sub_02.parquet"
    pq.write_table(change(pq.read_table(path)), path)
    _refused(capsys, _segment(ingest_copy, tmp_path / "out"), *words)
    assert not (tmp_path / "out").exists()


def test_a_file_that_is_not_parquet_is_refused(ingest_copy, tmp_path, capsys):
    (ingest_copy / "interactions.parquet").write_bytes(b"PAR1 not really")
    _refused(capsys, _segment(ingest_copy, tmp_path / "out"), "interactions.parquet", "Parquet")


def test_a_missing_frames_file_is_refused(ingest_copy, tmp_path, capsys):
    (ingest_copy / "frames" / "sub_03.parquet").unlink()
    _refused(capsys, _segment(ingest_copy, tmp_path / "out"), "sub_03.parquet", "does not exist")


def test_not_an_ingest_output(tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    _refused(capsys, _segment(tmp_path / "empty", tmp_path / "out"), "is an empty folder")
    (tmp_path / "empty" / "notes.txt").write_text("not an ingest output")
    words = "is not a stage output (no .hlp-output.json); expected the output of `hlp ingest`"
    _refused(capsys, _segment(tmp_path / "empty", tmp_path / "out"), words)


def test_the_ingest_folder_is_not_an_out(ingest_copy, capsys):
    before = sorted(p.name for p in ingest_copy.iterdir())
    _refused(capsys, _segment(ingest_copy, ingest_copy), "is, holds or lies in the input")
    assert sorted(p.name for p in ingest_copy.iterdir()) == before


@pytest.mark.parametrize(
    "text, words",
    [
        ("segment:\n  modes: [fixed]\n", "modes.0"),
        ("segment:\n  workers: two\n", "workers: input should be a valid integer"),
        ("segment:\n  rerun_demos: [sub_1/T25]\n", "rerun_demos.0"),
        ("segment:\n  modes: [corrected]\n  rerun_mode: reference\n", "rerun_mode"),
        ("segment: [1, 2]\n", "must be a mapping"),
    ],
)
def test_bad_params(ingest_copy, tmp_path, capsys, text, words):
    (tmp_path / "params.yaml").write_text(text)
    args = _segment(ingest_copy, tmp_path / "out", "--params", str(tmp_path / "params.yaml"))
    _refused(capsys, args, words)


def test_a_missing_params_file_is_an_error(ingest_copy, tmp_path, capsys):
    args = _segment(ingest_copy, tmp_path / "out", "--params", str(tmp_path / "none.yaml"))
    _refused(capsys, args, "none.yaml does not exist")
