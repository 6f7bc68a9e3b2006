"""The ingest stage on the full shared archive: every trial accounted for (data README facts)."""

from __future__ import annotations

import json
from collections import Counter

import pyarrow.compute as pc
import pyarrow.parquet as pq


def test_full_archive_counts(full_ingest):
    report = json.loads((full_ingest / "report.json").read_text())
    trials = pq.read_table(full_ingest / "trials.parquet").to_pylist()
    # 24 participants x 99 trials (9 practice + 90 structured), README of the data.
    assert report["trials_found"] == len(trials) == 2376
    assert report["participants"] == 24
    assert report["participants_listed_without_data"] == ["sub_05", "sub_10"]
    per_block = Counter((r["participant"], r["block"]) for r in trials)
    assert set(per_block.values()) == {9, 90}
    assert report["structured_success_ok"] == 1805
    structured = [r for r in trials if r["block"] == "structured"]
    assert sum(r["shared_trial"] for r in structured) == 30 * 24
    assert {r["handedness"] for r in trials if r["participant"] in ("sub_02", "sub_20")} == {"left"}
    assert report["trials_ok"] + report["trials_quarantined"] == 2376


def test_full_archive_reconciles(full_ingest):
    report = json.loads((full_ingest / "report.json").read_text())
    trials = pq.read_table(full_ingest / "trials.parquet")
    ok = trials.filter(pc.equal(trials["status"], "ok"))
    frames = pq.ParquetDataset(full_ingest / "frames")
    n_frames = sum(f.metadata.num_rows for f in frames.fragments)
    assert n_frames == pc.sum(ok["n_samples"]).as_py() == report["frames_written"]
    assert len(list((full_ingest / "mcap").glob("*/*.mcap"))) == ok.num_rows
    # Every movement row of an ok trial is a transform written or a sample held between two
    # equal ones (rows of quarantined trials are neither).
    carried = report["mcap_transforms"] + report["mcap_samples_held"]
    assert carried <= report["samples_read"]
    if report["trials_quarantined"] == 0:
        assert carried == report["samples_read"]
    assert pc.min(ok["n_samples"]).as_py() >= 70
