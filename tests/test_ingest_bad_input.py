"""Bad input never crashes the stage nor loses a good trial; each fault names file and line.

Every case starts from a copy of real files (sub_01 trials 10, 11, 12) and breaks one thing.
"""

from __future__ import annotations

import zipfile
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from pipeline.cli import main
from pipeline.ingest.run import run
from pipeline.params import IngestParams

MOVE = "sub_01/T011/movement"


def _ingest(tree: Path, out: Path) -> tuple[dict, dict[int, dict]]:
    report = run(IngestParams(workers=1), tree, out, quiet=True)
    rows = pq.read_table(out / "trials.parquet").to_pylist()
    assert report["trials_found"] == report["trials_ok"] + report["trials_quarantined"]
    return report, {r["trial"]: r for r in rows}


def _only_t011_quarantined(rows: dict[int, dict], code: str) -> str:
    assert rows[10]["status"] == "ok" and rows[12]["status"] == "ok"
    assert rows[11]["status"] == "quarantined"
    assert rows[11]["reason_code"] == code
    return rows[11]["reason"]


def _edit_line(path: Path, line: int, old: str, new: str) -> None:
    lines = path.read_text().splitlines(keepends=True)
    assert old in lines[line - 1]
    lines[line - 1] = lines[line - 1].replace(old, new, 1)
    path.write_text("".join(lines))


def test_clean_copy_is_all_ok(small_tree, tmp_path):
    report, rows = _ingest(small_tree, tmp_path / "out")
    assert [r["status"] for r in rows.values()] == ["ok"] * 3
    assert report["mcap_files"] == 3


def test_missing_tracker_file(small_tree, tmp_path):
    (small_tree / MOVE / "ElbowTracker_movement_T011.csv").unlink()
    _, rows = _ingest(small_tree, tmp_path / "out")
    reason = _only_t011_quarantined(rows, "missing_file")
    assert "ElbowTracker_movement_T011.csv is missing" in reason
    assert not (tmp_path / "out" / "mcap" / "sub_01" / "T011.mcap").exists()
    frames = pq.read_table(tmp_path / "out" / "frames")
    assert set(frames.column("trial").to_pylist()) == {10, 12}


def test_truncated_csv(small_tree, tmp_path):
    path = small_tree / MOVE / "HandTracker_movement_T011.csv"
    raw = path.read_bytes()
    path.write_bytes(raw[: len(raw) // 2 - 7])  # cut in the middle of a line
    _, rows = _ingest(small_tree, tmp_path / "out")
    reason = _only_t011_quarantined(rows, "bad_csv")
    assert "HandTracker_movement_T011.csv line" in reason and "expected 7" in reason


def test_empty_csv(small_tree, tmp_path):
    (small_tree / MOVE / "ShoulderTracker_movement_T011.csv").write_bytes(b"")
    _, rows = _ingest(small_tree, tmp_path / "out")
    assert "ShoulderTracker_movement_T011.csv: empty file" in _only_t011_quarantined(
        rows, "bad_csv"
    )


def test_header_only_csv(small_tree, tmp_path):
    path = small_tree / MOVE / "WristTracker_movement_T011.csv"
    path.write_text(path.read_text().splitlines()[0] + "\n")
    _, rows = _ingest(small_tree, tmp_path / "out")
    assert "no data rows" in _only_t011_quarantined(rows, "bad_csv")


def test_non_numeric_value(small_tree, tmp_path):
    path = small_tree / MOVE / "FailOnTouchObstacleMed_movement_T011.csv"
    lines = path.read_text().splitlines()
    fields = lines[99].split(",")
    fields[3] = "abc"
    lines[99] = ",".join(fields)
    path.write_text("\n".join(lines) + "\n")
    _, rows = _ingest(small_tree, tmp_path / "out")
    reason = _only_t011_quarantined(rows, "bad_value")
    assert "FailOnTouchObstacleMed_movement_T011.csv line 100" in reason
    assert "'pos_z' = 'abc' is not a number" in reason


def test_nan_value(small_tree, tmp_path):
    path = small_tree / MOVE / "HandTracker_movement_T011.csv"
    lines = path.read_text().splitlines()
    fields = lines[41].split(",")
    fields[1] = "NaN"
    lines[41] = ",".join(fields)
    path.write_text("\n".join(lines) + "\n")
    _, rows = _ingest(small_tree, tmp_path / "out")
    reason = _only_t011_quarantined(rows, "bad_value")
    assert "line 42" in reason and "'pos_x' = 'NaN' is not finite" in reason


def test_time_going_backwards(small_tree, tmp_path):
    path = small_tree / MOVE / "HandTracker_movement_T011.csv"
    lines = path.read_text().splitlines()
    fields = lines[50].split(",")
    fields[0] = str(float(lines[48].split(",")[0]) - 0.5)
    lines[50] = ",".join(fields)
    path.write_text("\n".join(lines) + "\n")
    _, rows = _ingest(small_tree, tmp_path / "out")
    reason = _only_t011_quarantined(rows, "time_order")
    assert "HandTracker_movement_T011.csv line 51" in reason and "does not increase" in reason


def test_tracks_off_the_time_base(small_tree, tmp_path):
    path = small_tree / MOVE / "ElbowTracker_movement_T011.csv"
    lines = path.read_text().splitlines()
    path.write_text("\n".join(lines[:-5]) + "\n")  # five rows short
    _, rows = _ingest(small_tree, tmp_path / "out")
    assert "ElbowTracker_movement_T011.csv" in _only_t011_quarantined(rows, "time_base")


def test_unknown_object_in_layout(small_tree, tmp_path):
    path = small_tree / "sub_01/T011/scene/grid_objects_layout_T011.csv"
    _edit_line(path, 3, "FailOnTouchObstacle", "FailOnTouchGiant")
    _, rows = _ingest(small_tree, tmp_path / "out")
    reason = _only_t011_quarantined(rows, "unknown_object")
    assert "grid_objects_layout_T011.csv line 3: unknown object 'FailOnTouchGiant" in reason


def test_unknown_object_movement_file(small_tree, tmp_path):
    src = small_tree / MOVE / "FailOnTouchObstacleMed_movement_T011.csv"
    (small_tree / MOVE / "Teapot_movement_T011.csv").write_bytes(src.read_bytes())
    _, rows = _ingest(small_tree, tmp_path / "out")
    assert "unknown object 'Teapot'" in _only_t011_quarantined(rows, "unknown_object")


def test_unknown_interaction_type(small_tree, tmp_path):
    path = small_tree / MOVE / "interaction_log_T011.csv"
    _edit_line(path, 2, path.read_text().splitlines()[1].rsplit(",", 1)[1], "Kicked")
    _, rows = _ingest(small_tree, tmp_path / "out")
    reason = _only_t011_quarantined(rows, "unknown_object")
    assert "interaction_log_T011.csv line 2: interaction_type 'Kicked'" in reason


def test_folder_absent_from_trial_results(small_tree, tmp_path):
    results = small_tree / "sub_01" / "trial_results.csv"
    lines = results.read_text().splitlines()
    results.write_text("\n".join(x for x in lines if ",11,2," not in x) + "\n")
    _, rows = _ingest(small_tree, tmp_path / "out")
    reason = _only_t011_quarantined(rows, "not_in_results")
    assert "sub_01/T011: folder present but no row in sub_01/trial_results.csv" == reason


def test_trial_results_row_without_folder(small_tree, tmp_path):
    import shutil

    shutil.rmtree(small_tree / "sub_01" / "T011")
    report, rows = _ingest(small_tree, tmp_path / "out")
    reason = _only_t011_quarantined(rows, "no_folder")
    assert "trial 11 has no folder sub_01/T011" in reason
    assert rows[11]["outcome"] is not None  # what trial_results says is kept
    assert report["quarantined_by_reason"] == {"no_folder": 1}


def test_unknown_participant(small_tree, tmp_path):
    import shutil

    shutil.copytree(small_tree / "sub_01", small_tree / "sub_99")
    report, _ = _ingest(small_tree, tmp_path / "out")
    assert report["quarantined_by_reason"] == {"unknown_participant": 3}


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda p: p / "nope.zip", "does not exist"),
        (
            lambda p: (p / "fake.zip").write_text("not a zip") and p / "fake.zip",
            "neither a folder nor a zip",
        ),
        (lambda p: (p / "empty").mkdir() or p / "empty", "holds no dataset"),
    ],
)
def test_unusable_source_exits_with_one_line(tmp_path, capsys, make, message):
    source = make(tmp_path)
    code = main(["ingest", "--source", str(source), "--out", str(tmp_path / "out"), "--quiet"])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert err.count("\n") == 0 and err.startswith("hlp ingest:") and message in err
    assert not (tmp_path / "out").exists()


def test_zip_without_dataset(tmp_path, capsys):
    path = tmp_path / "empty.zip"
    with zipfile.ZipFile(path, "w") as zf:
        zf.writestr("hello.txt", "hi")
    assert main(["ingest", "--source", str(path), "--out", str(tmp_path / "o")]) == 2
    assert "holds no dataset" in capsys.readouterr().err


def test_bad_params_key_exits_with_one_line(small_tree, tmp_path, capsys):
    params = tmp_path / "params.yaml"
    params.write_text("ingest:\n  wrokers: 2\n")
    code = main(
        [
            "ingest",
            "--source",
            str(small_tree),
            "--out",
            str(tmp_path / "o"),
            "--params",
            str(params),
        ]
    )
    assert code == 2
    assert "unknown key 'wrokers'; valid keys:" in capsys.readouterr().err
