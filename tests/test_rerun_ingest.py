"""The ingest rerun recording read back: entity paths and row counts."""

from __future__ import annotations

import numpy as np

from pipeline import rerun_io
from pipeline.ingested import trial_frames as read_trial_frames


def test_recording_holds_scene_obstacles_target_and_arm(sample_ingest):
    summary = rerun_io.summarize(sample_ingest.parent / "ingest.rrd")
    root = "trials/sub_01_T025"
    n = read_trial_frames(sample_ingest, "sub_01", 25).num_rows
    assert summary[f"{root}/arm/joints"]["rows"] == n == 665
    assert summary[f"{root}/arm/links"]["rows"] == n
    assert "vr_time" in summary[f"{root}/arm/joints"]["timelines"]
    assert summary[f"{root}/target"]["rows"] >= n - 1
    obstacles = [k for k in summary if k.startswith(f"{root}/obstacles/")]
    assert len(obstacles) == 6
    assert all(summary[k]["rows"] in (n, n - 1) for k in obstacles)
    for item in ("table", "LeftBoundary", "RightBoundary", "BackBoundary", "StartPoint"):
        assert summary[f"{root}/scene/{item}"]["static"]
    # The default selection of params is logged where the sample holds it.
    logged = {k.split("/")[1] for k in summary if k.startswith("trials/")}
    assert logged == {"sub_01_T025", "sub_01_T012", "sub_02_T011", "sub_03_T004"}


def test_display_frame_swaps_y_and_z():
    unity = np.array([[0.1, 0.77, -0.25]])
    assert rerun_io.to_display(unity).tolist() == [[0.1, -0.25, 0.77]]
