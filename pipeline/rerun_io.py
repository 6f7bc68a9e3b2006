"""All rerun calls of the pipeline: recordings a person opens to inspect trials.

Frames: the data are in Unity's left-handed frame (x right, y up, z away from the
participant). Rerun shows them in a right-handed, z-up frame made by swapping y and z:
display (x, y, z) = Unity (x, z, y). `to_display` is the one place that converts; a yaw of
Unity's rot_y degrees (clockwise seen from above) becomes a rotation of -rot_y about display z.

Timelines: `trial_time` (seconds since the trial's first sample; the default), `vr_time`
(VR session time, seconds) and `frame` (sample index).
"""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Iterable
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from pipeline.atomic import atomic_file
from pipeline.dataset import BODIES

APP_ID = "hlp"
ARM_JOINTS = ("shoulder", "elbow", "wrist", "hand")
COLORS = {
    "table": (150, 120, 90, 255),
    "boundary": (170, 200, 230, 90),
    "start": (80, 200, 80, 255),
    "end": (200, 80, 80, 255),
    "obstacle": (230, 140, 40, 255),
    "target": (60, 120, 230, 255),
    "arm": (240, 240, 240, 255),
    "hand_path": (250, 220, 60, 255),
    "gap": (120, 200, 255, 50),
    "gap_chosen": (60, 230, 90, 150),
    "row": (200, 200, 200, 255),
    "keypoint": (255, 60, 200, 255),
}


def to_display(xyz_unity: np.ndarray) -> np.ndarray:
    """Unity (x, y, z) positions [m], shape (..., 3) -> display (x, z, y)."""
    xyz = np.asarray(xyz_unity, dtype=np.float64)
    return xyz[..., [0, 2, 1]]


def extent_to_display(width: float, height: float, depth: float) -> tuple[float, float, float]:
    """Unity extents (width along x, height along y, depth along z) -> display sizes."""
    return (width, depth, height)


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


def save_recording(path: str | Path, blueprint: rrb.Blueprint, log) -> None:
    """Write a recording atomically: `log(rec)` logs into a stream saved at `path`."""
    path = Path(path)
    with atomic_file(path) as tmp:
        rec = rr.RecordingStream(APP_ID, recording_id=f"hlp-{path.stem}")
        rec.save(tmp, default_blueprint=blueprint)
        log(rec)
        rec.flush()
        rec.disconnect()


def _indexes(time: np.ndarray, present: np.ndarray | None = None) -> list[rr.TimeColumn]:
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


def _log_trial(rec: rr.RecordingStream, trial: TrialTracks) -> None:
    root = f"trials/{trial.name}"
    rec.log(root, rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    rec.log(f"{root}/info", rr.TextDocument(trial.info, media_type="text/markdown"), static=True)
    obstacles = []
    for row in trial.layout:
        kind = row["kind"]
        if row["object"] in ("TableTop",):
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
                    labels=[name],
                ),
                static=True,
            )
        elif kind == "obstacle":
            obstacles.append(row)
    indexes = _indexes(trial.time)
    for row in obstacles:
        key = BODIES[row["object"]]
        positions = trial.bodies[key]
        present = ~np.isnan(positions).any(axis=1)
        n = int(present.sum())
        size = extent_to_display(row["width"], row["height"], row["depth"])
        yaw = -np.radians(np.nan_to_num(trial.yaw_deg[key][present]))
        rec.send_columns(
            f"{root}/obstacles/{row['object']}",
            indexes=_indexes(trial.time, present),
            columns=rr.Boxes3D.columns(
                centers=to_display(positions[present]),
                half_sizes=np.tile(np.asarray(size) / 2, (n, 1)),
                rotation_axis_angles=[rr.RotationAxisAngle(axis=(0, 0, 1), radians=a) for a in yaw],
                colors=np.tile(COLORS["obstacle"], (n, 1)),
                labels=[row["object"].removeprefix("FailOnTouchObstacle")] * n,
            ),
        )
    target = next((r for r in trial.layout if r["kind"] == "target"), None)
    if target is not None and "target" in trial.bodies:
        pos = trial.bodies["target"]
        present = ~np.isnan(pos).any(axis=1)
        n = int(present.sum())
        rec.send_columns(
            f"{root}/target",
            indexes=_indexes(trial.time, present),
            columns=rr.Cylinders3D.columns(
                centers=to_display(pos[present]),
                lengths=np.full(n, target["height"]),
                radii=np.full(n, target["width"] / 2),
                colors=np.tile(COLORS["target"], (n, 1)),
            ),
        )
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


@dataclasses.dataclass(frozen=True)
class DemoOverlay:
    """The segmentation drawn over a trial.

    Attributes:
        gaps: (8, 6) gap boxes as Unity (x, y, z) centre and (width, height, depth) [m].
        chosen_gaps: gap ids (1-8) the human went through.
        rows: ((label, y, z), ...) row lines across the table at height y, depth z [m].
        keypoints: ((label, Unity xyz [m], sample), ...).
        decisions: markdown text, the decision per row.
        angles: (n, 2) shoulder and elbow angle per sample [rad].
    """

    gaps: np.ndarray
    chosen_gaps: tuple[int, ...]
    rows: tuple[tuple[str, float, float], ...]
    keypoints: tuple[tuple[str, np.ndarray, int], ...]
    decisions: str
    angles: np.ndarray


def _log_overlay(rec: rr.RecordingStream, trial: TrialTracks, overlay: DemoOverlay) -> None:
    root = f"trials/{trial.name}"
    for k, box in enumerate(overlay.gaps, start=1):
        chosen = k in overlay.chosen_gaps
        rec.log(
            f"{root}/gaps/gap_{k}",
            rr.Boxes3D(
                centers=[to_display(box[:3])],
                sizes=[extent_to_display(*box[3:])],
                colors=[COLORS["gap_chosen"] if chosen else COLORS["gap"]],
                fill_mode="solid",
                labels=[f"gap {k}" + (" (chosen)" if chosen else "")],
            ),
            static=True,
        )
    x0, x1 = -0.37, 0.37
    for label, y, z in overlay.rows:
        rec.log(
            f"{root}/rows/{label.replace(' ', '_')}",
            rr.LineStrips3D(
                [to_display([[x0, y, z], [x1, y, z]])], colors=[COLORS["row"]], labels=[label]
            ),
            static=True,
        )
    rec.log(
        f"{root}/keypoints",
        rr.Points3D(
            to_display(np.array([p for _, p, _ in overlay.keypoints])),
            labels=[label for label, _, _ in overlay.keypoints],
            colors=[COLORS["keypoint"]] * len(overlay.keypoints),
            radii=[0.01] * len(overlay.keypoints),
        ),
        static=True,
    )
    rec.log(
        f"{root}/decisions",
        rr.TextDocument(overlay.decisions, media_type="text/markdown"),
        static=True,
    )
    indexes = _indexes(trial.time)
    for j, name in enumerate(("theta_sh", "theta_el")):
        rec.send_columns(
            f"{root}/angles/{name}",
            indexes=indexes,
            columns=rr.Scalars.columns(scalars=overlay.angles[:, j]),
        )


def save_demos(path: str | Path, demos: list[tuple[TrialTracks, DemoOverlay]]) -> None:
    """Write one .rrd of segmented demos (scene, arm, gaps, keypoints, decisions, angles)."""
    save_recording(path, _demo_blueprint([t for t, _ in demos]), lambda rec: _log_demos(rec, demos))


def show_demos(demos: list[tuple[TrialTracks, DemoOverlay]]) -> None:
    """Open the rerun viewer on segmented demos (needs a display)."""
    rec = rr.RecordingStream(APP_ID, recording_id="hlp-view")
    rec.spawn(default_blueprint=_demo_blueprint([t for t, _ in demos]))
    _log_demos(rec, demos)
    rec.flush()


def _log_demos(rec, demos) -> None:
    for trial, overlay in demos:
        _log_trial(rec, trial)
        _log_overlay(rec, trial, overlay)


def _demo_blueprint(trials: Iterable[TrialTracks]) -> rrb.Blueprint:
    views = [
        rrb.Horizontal(
            _scene_view(t),
            rrb.Vertical(
                rrb.TextDocumentView(origin=f"trials/{t.name}/decisions", name="decisions"),
                rrb.TimeSeriesView(origin=f"trials/{t.name}/angles", name="arm angles [rad]"),
                row_shares=[1, 1],
            ),
            column_shares=[3, 2],
            name=t.name,
        )
        for t in trials
    ]
    return rrb.Blueprint(
        rrb.Tabs(*views), rrb.TimePanel(timeline="trial_time"), collapse_panels=False
    )


def _scene_view(t: TrialTracks) -> rrb.Spatial3DView:
    return rrb.Spatial3DView(
        origin=f"trials/{t.name}",
        name=t.name,
        eye_controls=rrb.EyeControls3D(
            position=(0.0, -0.75, 1.75), look_target=(0.0, 0.0, 0.73), eye_up=(0, 0, 1)
        ),
    )


def _blueprint(trials: Iterable[TrialTracks]) -> rrb.Blueprint:
    views = [
        rrb.Horizontal(
            _scene_view(t),
            rrb.TextDocumentView(origin=f"trials/{t.name}/info", name="info"),
            column_shares=[4, 1],
            name=t.name,
        )
        for t in trials
    ]
    return rrb.Blueprint(
        rrb.Tabs(*views), rrb.TimePanel(timeline="trial_time"), collapse_panels=False
    )


def save_trials(path: str | Path, trials: list[TrialTracks]) -> None:
    """Write one .rrd recording holding every trial, atomically."""

    def log(rec):
        for trial in trials:
            _log_trial(rec, trial)

    save_recording(path, _blueprint(trials), log)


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


# ---- train: what the learners learned -------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class LearnerScores:
    """Validation scores of one learner's Monte-Carlo splits in one mode and fold."""

    mode: str
    learner: str
    fold: int
    scores: list[dict]  # per split: metric -> value
    chosen: int


@dataclasses.dataclass(frozen=True)
class FeatureHistogram:
    """A feature's distribution per class: shared bin edges and counts per class."""

    mode: str
    learner: str
    feature: str
    edges: np.ndarray
    counts: dict[str, np.ndarray]


def save_training(
    path: str | Path, scores: list[LearnerScores], histograms: list[FeatureHistogram]
) -> None:
    """logs/train.rrd: validation scores per split (timeline `mc_split`, the chosen split
    marked) and per-class feature histograms (bar charts over the bin centres)."""
    blueprint = rrb.Blueprint(
        rrb.Tabs(
            rrb.TimeSeriesView(origin="train", name="validation scores"),
            rrb.BarChartView(origin="features", name="feature distributions"),
        ),
        collapse_panels=False,
    )
    save_recording(path, blueprint, lambda rec: _log_training(rec, scores, histograms))


def _log_training(rec, scores: list[LearnerScores], histograms: list[FeatureHistogram]):
    for s in scores:
        root = f"train/{s.mode}/{s.learner}/fold_{s.fold}"
        metrics = [k for k, v in s.scores[0].items() if isinstance(v, float)]
        for metric in metrics:
            values = np.array([split[metric] for split in s.scores], dtype=np.float64)
            rec.send_columns(
                f"{root}/{metric}",
                indexes=[rr.TimeColumn("mc_split", sequence=np.arange(len(values)))],
                columns=rr.Scalars.columns(scalars=values),
            )
        rec.log(
            f"{root}/chosen",
            rr.TextDocument(
                f"chosen split {s.chosen}: "
                + ", ".join(f"{k} {s.scores[s.chosen][k]:.4f}" for k in metrics)
            ),
            static=True,
        )
    for h in histograms:
        centres = (h.edges[:-1] + h.edges[1:]) / 2
        for label, counts in h.counts.items():
            rec.log(
                f"features/{h.mode}/{h.learner}/{h.feature}/class_{label}",
                rr.BarChart(counts.astype(np.float64), abscissa=centres),
                static=True,
            )


# ---- evaluate: the human beside the plan ----------------------------------------------------


@dataclasses.dataclass(frozen=True)
class PlanView:
    """One test trial: the scene, the human's path and keypoints, the plan and its arm.

    Planar (x, z) [m] in the dataset's frame; drawn in 2D with z up.
    """

    name: str
    obstacles_c: np.ndarray
    obstacle_labels: list[str]
    gaps_bl: np.ndarray
    target_c: np.ndarray
    hand_path: np.ndarray
    human_keypoints: np.ndarray
    human_labels: list[str]
    plan_keypoints: np.ndarray
    plan_labels: list[str]
    plan_arms: np.ndarray  # (steps, 4, 2): neck, shoulder, elbow, hand per step
    text: str


def save_plans(path: str | Path, views: list[PlanView]) -> None:
    """logs/evaluate.rrd: per trial, the human's path and keypoints beside the planned
    keypoints and the estimated arm per step (timeline `plan_step`), decisions as text."""
    tabs = [
        rrb.Horizontal(
            rrb.Spatial2DView(origin=f"plans/{v.name}/scene", name=v.name),
            rrb.TextDocumentView(origin=f"plans/{v.name}/decisions"),
            column_shares=[3, 1],
            name=v.name,
        )
        for v in views
    ]

    def log(rec):
        for v in views:
            _log_plan(rec, v)

    save_recording(path, rrb.Blueprint(rrb.Tabs(*tabs), collapse_panels=False), log)


def _flip(xz: np.ndarray) -> np.ndarray:
    """Planar (x, z) -> 2D view coordinates (rerun's 2D y points down, so z is negated)."""
    return np.asarray(xz, dtype=np.float64) * np.array([1.0, -1.0])


def _boxes(rects_c: np.ndarray, **kwargs) -> rr.Boxes2D:
    rects_c = np.asarray(rects_c, dtype=np.float64).reshape(-1, 4)
    return rr.Boxes2D(centers=_flip(rects_c[:, :2]), sizes=rects_c[:, 2:], **kwargs)


def _log_plan(rec: rr.RecordingStream, v: PlanView) -> None:
    root = f"plans/{v.name}/scene"
    table = np.array([[-0.37, -0.35], [0.37, -0.35], [0.37, 0.25], [-0.37, 0.25], [-0.37, -0.35]])
    rec.log(f"{root}/table", rr.LineStrips2D([_flip(table)], colors=[COLORS["table"]]), static=True)
    rec.log(
        f"{root}/obstacles",
        _boxes(
            v.obstacles_c,
            labels=v.obstacle_labels,
            colors=[COLORS["obstacle"]] * len(v.obstacles_c),
        ),
        static=True,
    )
    gaps_c = np.column_stack([v.gaps_bl[:, :2] + v.gaps_bl[:, 2:] / 2, v.gaps_bl[:, 2:]])
    rec.log(
        f"{root}/gaps",
        _boxes(
            gaps_c,
            labels=[f"gap {k + 1}" for k in range(len(gaps_c))],
            colors=[COLORS["gap"]] * len(gaps_c),
        ),
        static=True,
    )
    rec.log(
        f"{root}/target",
        _boxes(v.target_c, colors=[COLORS["target"]], labels=["Target"]),
        static=True,
    )
    rec.log(
        f"{root}/human/path",
        rr.LineStrips2D([_flip(v.hand_path)], colors=[COLORS["hand_path"]]),
        static=True,
    )
    rec.log(
        f"{root}/human/keypoints",
        rr.Points2D(
            _flip(v.human_keypoints),
            labels=v.human_labels,
            colors=[COLORS["hand_path"]] * len(v.human_labels),
            radii=0.008,
        ),
        static=True,
    )
    start = v.hand_path[:1]
    rec.log(
        f"{root}/plan/keypoints",
        rr.LineStrips2D([_flip(np.vstack([start, v.plan_keypoints]))], colors=[COLORS["keypoint"]]),
        static=True,
    )
    rec.log(
        f"{root}/plan/labels",
        rr.Points2D(
            _flip(v.plan_keypoints),
            labels=v.plan_labels,
            colors=[COLORS["keypoint"]] * len(v.plan_labels),
            radii=0.008,
        ),
        static=True,
    )
    steps = np.arange(len(v.plan_arms))
    rec.send_columns(
        f"{root}/plan/arm",
        indexes=[rr.TimeColumn("plan_step", sequence=steps)],
        columns=rr.LineStrips2D.columns(
            strips=[_flip(a) for a in v.plan_arms], colors=np.tile(COLORS["arm"], (len(steps), 1))
        ),
    )
    rec.log(
        f"plans/{v.name}/decisions",
        rr.TextDocument(v.text, media_type="text/markdown"),
        static=True,
    )
