"""The rerun base: saving a recording, reading one back, and
the scene of a recorded trial that the ingest, segment and evaluate views draw on.

Each stage keeps its own view beside it (`<stage>/view.py`).

Frames: rerun shows the data in the display frame of `pipeline.display` (right-handed, z up:
display (x, y, z) = Unity (x, z, y)); a yaw of Unity's rot_y degrees (clockwise seen from
above) becomes a rotation of -rot_y about display z.

Timelines: `trial_time` (seconds since the trial's first sample; the default), `vr_time`
(VR session time, seconds) and `frame` (sample index).
"""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from pipeline.atomic import atomic_file
from pipeline.dataset import BODIES, display_name
from pipeline.display import COLORS, extent_to_display, to_display

APP_ID = "hlp"
ARM_JOINTS = ("shoulder", "elbow", "wrist", "hand")


@dataclasses.dataclass(frozen=True)
class TrialTracks:
    """What a trial recording needs.

    Attributes:
        name: entity-safe trial name, e.g. 'sub_01_T025'.
        time: VR time [s], shape (n,).
        bodies: body key -> positions (n, 3) [m, Unity] (NaN where absent) for the arm
            joints, the target and each obstacle.
        yaw_deg: body key -> Unity rot_y [deg], shape (n,), for objects.
        layout: rows of the grid and scene layouts (object, kind, x, y, z, width, height,
            depth).
        info: lines of text shown beside the scene.
    """

    name: str
    time: np.ndarray
    bodies: dict[str, np.ndarray]
    yaw_deg: dict[str, np.ndarray]
    layout: list[dict]
    info: str
    arm_joints: tuple[str, ...] = ARM_JOINTS


def blueprint(tabs: list, timeline: str | None = None) -> rrb.Blueprint:
    """Every recording's layout: its tabs filling the window (the blueprint and selection
    panels folded away, a click opens them), the time panel on `timeline`."""
    panels = [rrb.BlueprintPanel(state="collapsed"), rrb.SelectionPanel(state="collapsed")]
    if timeline is not None:
        panels.append(rrb.TimePanel(timeline=timeline, state="collapsed"))
    return rrb.Blueprint(rrb.Tabs(*tabs), *panels)


def save_recording(path: str | Path, blueprint: rrb.Blueprint, log) -> None:
    """Write a recording atomically: `log(rec)` logs into a stream saved at `path`."""
    path = Path(path)
    with atomic_file(path) as tmp:
        rec = rr.RecordingStream(APP_ID, recording_id=f"hlp-{path.stem}")
        rec.save(tmp, default_blueprint=blueprint)
        log(rec)
        rec.flush()
        rec.disconnect()


def trial_indexes(time: np.ndarray, present: np.ndarray | None = None) -> list[rr.TimeColumn]:
    """The three timelines of a track, restricted to the samples where `present`."""
    time = np.asarray(time, dtype=np.float64)
    t0 = time[0] if len(time) else 0.0
    frame = np.arange(len(time))
    if present is not None:
        time, frame = time[present], frame[present]
    return [
        rr.TimeColumn("trial_time", duration=time - t0),
        rr.TimeColumn("vr_time", duration=time),
        rr.TimeColumn("frame", sequence=frame),
    ]


def log_trial(rec: rr.RecordingStream, trial: TrialTracks) -> None:
    """Draw a recorded trial: table, walls, start, moving obstacles, target, the arm."""
    root = f"trials/{trial.name}"
    rec.log(root, rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    rec.log(f"{root}/info", rr.TextDocument(trial.info, media_type="text/markdown"), static=True)
    _log_layout(rec, root, trial.layout)
    _log_objects(rec, root, trial)
    _log_arm(rec, root, trial)


def _log_layout(rec: rr.RecordingStream, root: str, layout: list[dict]) -> None:
    """The static scene: table top, walls, start and end markers."""
    for row in layout:
        kind = row["kind"]
        if row["object"] == "TableTop":
            height = max(row["height"], 0.005)
            centre = to_display([row["x"], row["y"] - height / 2, row["z"]])
            size = extent_to_display(row["width"], height, row["depth"])
            rec.log(
                f"{root}/scene/table",
                rr.Boxes3D(
                    centers=[centre], sizes=[size], colors=[COLORS["table"]], fill_mode="solid"
                ),
                static=True,
            )
        elif kind in ("boundary", "start", "end"):
            name = row["object"]
            rec.log(
                f"{root}/scene/{name}",
                rr.Boxes3D(
                    centers=[to_display([row["x"], row["y"], row["z"]])],
                    sizes=[extent_to_display(row["width"], row["height"], row["depth"])],
                    colors=[COLORS[kind]],
                    fill_mode="solid" if kind != "boundary" else "majorwireframe",
                    # the walls unlabelled (they frame the table); start and end named
                    labels=None if kind == "boundary" else [kind],
                ),
                static=True,
            )


def _log_objects(rec: rr.RecordingStream, root: str, trial: TrialTracks) -> None:
    """The obstacles (boxes turning about the vertical) and the target over time."""
    for row in (r for r in trial.layout if r["kind"] == "obstacle"):
        key = BODIES[row["object"]]
        positions = trial.bodies[key]
        present = ~np.isnan(positions).any(axis=1)
        n = int(present.sum())
        size = extent_to_display(row["width"], row["height"], row["depth"])
        yaw = -np.radians(np.nan_to_num(trial.yaw_deg[key][present]))
        rec.send_columns(
            f"{root}/obstacles/{row['object']}",
            indexes=trial_indexes(trial.time, present),
            columns=rr.Boxes3D.columns(
                centers=to_display(positions[present]),
                half_sizes=np.tile(np.asarray(size) / 2, (n, 1)),
                rotation_axis_angles=[rr.RotationAxisAngle(axis=(0, 0, 1), radians=a) for a in yaw],
                colors=np.tile(COLORS["obstacle"], (n, 1)),
                labels=[display_name(row["object"])] * n,
            ),
        )
    target = next((r for r in trial.layout if r["kind"] == "target"), None)
    if target is not None and "target" in trial.bodies:
        pos = trial.bodies["target"]
        present = ~np.isnan(pos).any(axis=1)
        n = int(present.sum())
        rec.send_columns(
            f"{root}/target",
            indexes=trial_indexes(trial.time, present),
            columns=rr.Cylinders3D.columns(
                centers=to_display(pos[present]),
                lengths=np.full(n, target["height"]),
                radii=np.full(n, target["width"] / 2),
                colors=np.tile(COLORS["target"], (n, 1)),
            ),
        )


def _log_arm(rec: rr.RecordingStream, root: str, trial: TrialTracks) -> None:
    """The arm's joints and links over time, and the hand's whole path."""
    indexes = trial_indexes(trial.time)
    names = trial.arm_joints
    joints = np.stack([to_display(trial.bodies[j]) for j in names], axis=1)  # (n, joints, 3)
    n = len(trial.time)
    rec.send_columns(
        f"{root}/arm/joints",
        indexes=indexes,
        columns=rr.Points3D.columns(
            positions=joints.reshape(-1, 3),
            radii=np.full(n * len(names), 0.012),
            labels=list(names) * n,
        ).partition([len(names)] * n),
    )
    rec.send_columns(
        f"{root}/arm/links",
        indexes=indexes,
        columns=rr.LineStrips3D.columns(strips=list(joints), colors=np.tile(COLORS["arm"], (n, 1))),
    )
    rec.log(
        f"{root}/hand_path",
        rr.LineStrips3D(
            [to_display(trial.bodies["hand"])], colors=[COLORS["hand_path"]], radii=[0.002]
        ),
        static=True,
    )


def scene_view(t: TrialTracks) -> rrb.Spatial3DView:
    """The 3D view of a trial: the camera above and behind the participant's shoulder,
    close enough that the table (0.74 x 0.60 m) fills the view."""
    return rrb.Spatial3DView(
        origin=f"trials/{t.name}",
        name=t.name,
        eye_controls=rrb.EyeControls3D(**EYE),
    )


# Display frame (x right, y away from the participant, z up) [m]: 0.55 m behind the table's
# centre and 0.5 m above it, looking at its centre.
EYE = {"position": (0.0, -0.62, 1.22), "look_target": (0.0, -0.05, 0.72), "eye_up": (0, 0, 1)}


_SUMMARY_LINE = re.compile(
    r"^(?P<entity>\S+) rows=(?P<rows>\d+) static=(?P<static>True|False) "
    r"timelines=\[(?P<timelines>[^\]]*)\] cols=\[(?P<cols>[^\]]*)\]$"
)


def summarize(path: str | Path) -> dict[str, dict]:
    """Read a recording back: entity path -> {rows, static, timelines, columns}."""
    store = rr.chunk.RrdReader(str(path)).store()
    out = {}
    for line in store.summary().splitlines():
        m = _SUMMARY_LINE.match(line.strip())
        if not m:
            continue
        split = lambda s: [x.strip().strip("'") for x in s.split(",") if x.strip()]  # noqa: E731
        out[m["entity"].lstrip("/")] = {
            "rows": int(m["rows"]),
            "static": m["static"] == "True",
            "timelines": split(m["timelines"]),
            "columns": split(m["cols"]),
        }
    return out
