"""A dataset delivered in parts (`data.source` a list): read as one, trial_results rows of a
participant in several parts united, a trial in two parts accepted only when identical."""

from __future__ import annotations

import shutil
import zipfile

import pyarrow.parquet as pq
import pytest
from conftest import DATASET_DIR, copy_trials

from pipeline.cli import main
from pipeline.ingest.run import run
from pipeline.params import IngestParams

PART = DATASET_DIR / "hlp-vr-unstructured-part.zip"


@pytest.fixture(scope="module")
def part():
    if not PART.exists():
        pytest.skip(f"{PART} is absent")
    return PART


def test_the_sample_and_the_unstructured_part_read_as_one(sample_zip, part, tmp_path):
    report = run(IngestParams(workers=2), [sample_zip, part], tmp_path / "ingested", quiet=True)
    trials = pq.read_table(tmp_path / "ingested" / "trials.parquet").to_pandas()
    with zipfile.ZipFile(part) as zf:
        unstructured = sum(
            1 for n in zf.namelist() if n.count("/") == 3 and n.endswith("/") and "/T1" in n
        )
    assert report["trials_found"] == 110 + 360 == len(trials)
    assert report["sources"] == [sample_zip.name, part.name]  # every part read is named
    assert (trials["status"] == "ok").all()
    # sub_01 is in both parts: its sample trials and its 30 unstructured ones, one table.
    sub01 = trials[trials["participant"] == "sub_01"]
    assert set(sub01["block"]) == {"practice", "structured", "unstructured"}
    assert (sub01["block"] == "unstructured").sum() == 30
    assert unstructured in (0, 360)  # folder entries are optional in zips


def test_the_same_trial_in_two_parts(small_tree, tmp_path, capsys):
    twin = tmp_path / "twin" / "dataset"
    shutil.copytree(small_tree, twin)
    out = tmp_path / "ingested"
    args = ["ingest", "--source", str(small_tree), "--source", str(twin), "--out", str(out)]
    assert main([*args, "--quiet"]) == 0  # identical in both: read once
    assert pq.read_table(out / "trials.parquet").num_rows == 3
    movement = twin / "sub_01" / "T011" / "movement" / "HandTracker_movement_T011.csv"
    movement.write_text(movement.read_text().replace("0.", "0.0", 1))
    assert main([*args, "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "HandTracker_movement_T011.csv differs between the parts" in err
    results = twin / "sub_01" / "trial_results.csv"
    movement.write_bytes((small_tree / movement.relative_to(twin)).read_bytes())
    lines = results.read_text().splitlines()
    lines[1] = lines[1] + "0"  # a different value in the last field
    results.write_text("\n".join(lines) + "\n")
    assert main([*args, "--quiet"]) == 2
    assert "trial_num" in capsys.readouterr().err


def test_parts_unite_trial_results(sample_zip, tmp_path):
    a = copy_trials(sample_zip, tmp_path / "a", "sub_01", [10, 11])
    b = copy_trials(sample_zip, tmp_path / "b", "sub_01", [11, 12])
    report = run(IngestParams(workers=1), [a, b], tmp_path / "ingested", quiet=True)
    trials = pq.read_table(tmp_path / "ingested" / "trials.parquet").to_pandas()
    assert sorted(trials["trial"]) == [10, 11, 12] and report["trials_quarantined"] == 0
