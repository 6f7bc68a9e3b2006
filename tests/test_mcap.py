"""MCAP copies read back with the mcap library's own reader."""

from __future__ import annotations

import json

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from mcap.reader import NonSeekingReader, make_reader

from pipeline import mcap_io
from pipeline.ingested import trial_frames as read_trial_frames


def _read_all(path):
    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        summary = reader.get_summary()
        messages = [
            (ch.topic, m.log_time, json.loads(m.data)) for _, ch, m in reader.iter_messages()
        ]
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
    return summary, messages, metadata


def test_trial_mcap_has_one_message_per_sample(sample_ingest):
    trials = pq.read_table(sample_ingest / "trials.parquet").to_pylist()
    row = next(r for r in trials if r["participant"] == "sub_01" and r["trial"] == 25)
    summary, messages, metadata = _read_all(sample_ingest / "mcap" / "sub_01" / "T025.mcap")
    topics = {c.topic for c in summary.channels.values()}
    assert topics == {
        "/hand",
        "/wrist",
        "/elbow",
        "/shoulder",
        "/target",
        "/obstacle_short",
        "/obstacle_med",
        "/obstacle_long",
        "/obstacle_short_1",
        "/obstacle_med_1",
        "/obstacle_long_1",
    }
    per_topic = {t: [m for m in messages if m[0] == t] for t in topics}
    assert len(per_topic["/hand"]) == row["n_samples"] == 665
    for t in topics:
        assert len(per_topic[t]) in (row["n_samples"], row["n_samples"] - 1)
    assert summary.statistics.message_count == len(messages)
    # Time order and the values of the frames table, digit for digit.
    times = [m[1] for m in messages]
    assert times == sorted(times)
    frames = read_trial_frames(sample_ingest, "sub_01", 25)
    hand = per_topic["/hand"]
    assert hand[10][2]["position"]["x"] == frames.column("hand_pos_x")[10].as_py()
    assert hand[10][2]["rotation_euler_deg"]["z"] == frames.column("hand_rot_z")[10].as_py()
    assert hand[10][2]["time"] == frames.column("time")[10].as_py()
    assert hand[10][1] == round(frames.column("time")[10].as_py() * 1e9)
    assert metadata["trial"]["participant"] == "sub_01" and metadata["trial"]["trial"] == "25"
    grid = json.loads(metadata["scene"]["grid_objects_layout"])
    assert grid[0]["object"] == "Target"
    assert len(json.loads(metadata["interaction_log"]["events"])) == 48


def test_every_ok_trial_has_an_mcap_and_counts_reconcile(sample_ingest):
    report = json.loads((sample_ingest / "report.json").read_text())
    files = sorted((sample_ingest / "mcap").glob("*/*.mcap"))
    assert len(files) == report["trials_ok"] == report["mcap_files"]
    with open(files[-1], "rb") as f:  # linear read, no index
        n = sum(1 for _ in NonSeekingReader(f, validate_crcs=True).iter_messages())
    assert n > 0


def test_writer_round_trip_uncompressed(tmp_path):
    text = [pa.array(["1.5", "1.6"])] + [pa.array(["-0.25", "8.7E-08"])] * 6
    track = mcap_io.Track(
        "/a", mcap_io.seconds_to_ns(np.array([1.5, 1.6])), mcap_io.pose_payloads(text)
    )
    path = tmp_path / "a.mcap"
    assert mcap_io.write_mcap(path, [track], {"m": {"k": "v"}}, compression="") == 2
    summary, messages, metadata = _read_all(path)
    assert [m[1] for m in messages] == [1_500_000_000, 1_600_000_000]
    assert messages[1][2]["position"] == {"x": 8.7e-08, "y": 8.7e-08, "z": 8.7e-08}
    assert metadata == {"m": {"k": "v"}}
    assert summary.statistics.channel_message_counts == {1: 2}
