"""A trial's tables from its parsed files (`participant.py` parses them): its frames
columns on the hand tracker's time base, its layout rows, its interaction-log rows and its
MCAP metadata. A fault raises the trial's `TrialFault` (the trial is quarantined)."""

from __future__ import annotations

import dataclasses
import json

import numpy as np

from pipeline.dataset import (
    ARM_PARTS,
    BODIES,
    INTERACTION_TYPES,
    OBJECTS,
    POSE_FIELDS,
    SCENE_ITEMS,
    TARGET,
    TRACKERS,
    TRIAL_KEYS,
)
from pipeline.ingest.csvfast import CsvFile, ParsedBatch
from pipeline.ingest.faults import TrialFault


class _PoseArrays:
    """Numeric views of the parsed movement batch: time (n,) and pose (n, 6) float64."""

    def __init__(self, batch: ParsedBatch):
        self.text = batch.table.combine_chunks()
        self.time = batch.values["time"]
        self.pose = np.column_stack([batch.values[n] for n in POSE_FIELDS])


@dataclasses.dataclass
class TrialFiles:
    """The split CSV files of one trial (bodies not yet parsed)."""

    trial: int
    tracks: dict[str, CsvFile]  # source stem (HandTracker, Target, ...) -> file
    grid: CsvFile
    scene: CsvFile
    log: CsvFile


def _track_columns(tf: TrialFiles, parts: dict, pose: _PoseArrays) -> dict[str, np.ndarray]:
    """The trial's frames columns (wide, one row per tracker sample; NaN where an object file
    has no row)."""
    t_start, n = parts["HandTracker"]
    time = pose.time[t_start : t_start + n]
    step = np.diff(time)
    if (step <= 0).any():
        i = int(np.argmax(step <= 0))
        raise TrialFault(
            "time_order",
            f"{tf.tracks['HandTracker'].member} line {i + 3}: time {float(time[i + 1])} does not "
            f"increase from {float(time[i])} (line {i + 2})",
        )
    columns: dict[str, np.ndarray] = {"frame": np.arange(n, dtype=np.int32), "time": time}
    for stem, key in BODIES.items():
        part = parts.get(stem)
        block = np.full((n, 6), np.nan)
        if part is not None:
            start, m = part
            member = tf.tracks[stem].member
            allowed = (n,) if stem in TRACKERS else (n, n - 1)
            if m not in allowed:
                raise TrialFault(
                    "time_base",
                    f"{member}: {m} rows, HandTracker has {n}"
                    + ("" if stem in TRACKERS else f" (an object file may have {n - 1})"),
                )
            own_time = pose.time[start : start + m]
            if not np.array_equal(own_time, time[:m]):
                i = int(np.argmax(own_time != time[:m]))
                raise TrialFault(
                    "time_base",
                    f"{member} line {i + 2}: time {float(own_time[i])} differs from HandTracker's "
                    f"{float(time[i])}",
                )
            block[:m] = pose.pose[start : start + m]
        for j, field in enumerate(POSE_FIELDS):
            columns[f"{key}_{field}"] = block[:, j]
        if stem in TRACKERS:
            repeated = np.zeros(n, dtype=bool)
            repeated[1:] = (block[1:] == block[:-1]).all(axis=1)
            columns[f"{key}_repeated"] = repeated
    return columns


def _layout_rows(tf: TrialFiles, grid: list[dict], scene: list[dict]):
    """Check the layout rows and tag them with layout, row_index and kind."""
    names = [r["object"] for r in grid]
    for i, r in enumerate(grid):
        if r["object"] not in OBJECTS:
            raise TrialFault(
                "unknown_object",
                f"{tf.grid.member} line {i + 2}: unknown object '{r['object']}'; "
                f"known: {sorted(OBJECTS)}",
            )
        r.update(layout="grid", row_index=i, kind="target" if r["object"] == TARGET else "obstacle")
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise TrialFault("bad_csv", f"{tf.grid.member}: object(s) {dup} listed more than once")
    if TARGET not in names:
        raise TrialFault("bad_csv", f"{tf.grid.member}: no '{TARGET}' row")
    for i, r in enumerate(scene):
        if r["object"] not in SCENE_ITEMS:
            raise TrialFault(
                "unknown_object",
                f"{tf.scene.member} line {i + 2}: unknown scene item '{r['object']}'; "
                f"known: {sorted(SCENE_ITEMS)}",
            )
        r.update(layout="scene", row_index=i, kind=SCENE_ITEMS[r["object"]])
    moving = {s for s in tf.tracks if s in OBJECTS}
    for name in sorted(set(names) - moving):
        raise TrialFault(
            "missing_file",
            f"{tf.grid.member} lists '{name}' but its movement file is missing",
        )
    for name in sorted(moving - set(names)):
        raise TrialFault(
            "unknown_object",
            f"{tf.tracks[name].member}: object '{name}' is not in {tf.grid.member}",
        )
    return grid, scene


def _rows(rows: list[dict], part: tuple[int, int]) -> list[dict]:
    start, n = part
    return rows[start : start + n]


def _log_rows(tf: TrialFiles, events: list[dict]) -> list[dict]:
    """Check the interaction log rows and number them."""
    for i, e in enumerate(events):
        where = f"{tf.log.member} line {i + 2}"
        if e["interaction_type"] not in INTERACTION_TYPES:
            raise TrialFault(
                "unknown_object",
                f"{where}: interaction_type '{e['interaction_type']}' is not one of "
                f"{sorted(INTERACTION_TYPES)}",
            )
        if e["non_dominant_object"] not in OBJECTS:
            raise TrialFault(
                "unknown_object", f"{where}: unknown object '{e['non_dominant_object']}'"
            )
        if e["dominant_object"] not in OBJECTS and e["dominant_object"] not in ARM_PARTS:
            raise TrialFault(
                "unknown_object", f"{where}: unknown dominant_object '{e['dominant_object']}'"
            )
        e["event"] = i
    return events


def _mcap_metadata(row: dict, grid: list[dict], scene: list[dict], events: list[dict]):
    keys = (*TRIAL_KEYS, "t_first", "duration")
    layout_keys = ("object", "x", "y", "z", "width", "height", "depth")
    return {
        "trial": {k: "" if row[k] is None else str(row[k]) for k in keys},
        "scene": {
            "grid_objects_layout": json.dumps([{k: r[k] for k in layout_keys} for r in grid]),
            "scene_layout": json.dumps([{k: r[k] for k in layout_keys} for r in scene]),
            "frame": "Unity: x right, y up, z away from the participant; metres, degrees",
        },
        "interaction_log": {
            "events": json.dumps(
                [
                    {
                        k: e[k]
                        for k in (
                            "start_time",
                            "end_time",
                            "dominant_object",
                            "non_dominant_object",
                            "interaction_type",
                        )
                    }
                    for e in events
                ]
            )
        },
    }
