"""logs/evaluate.rrd: test trials with the human's path and keypoints beside the plan."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pyarrow.compute as pc
import pyarrow.parquet as pq
import rerun as rr
import rerun.blueprint as rrb

from pipeline import rerun_io
from pipeline.core import taskspace as ts
from pipeline.core.modes import quirks
from pipeline.core.planner import plan
from pipeline.dataset import display_name
from pipeline.learning.selector import LearnedSelector
from pipeline.models import TrainedModels
from pipeline.segmented import human_of, segmented_demos, start_state
from pipeline.splits import fold_participants


def save_recording(
    path, ingest_dir, seg_dir, models_dir, mode: str, count: int, selectors_dir=None
) -> list[str]:
    """The first `count` segmented demos of fold 0's test participants, planned in `mode`
    with fold 0's learned selection when `selectors_dir` holds it (else the paper's rule)."""
    ingest_dir, seg_dir, models_dir = Path(ingest_dir), Path(seg_dir), Path(models_dir)
    splits = pq.read_table(models_dir / "splits.parquet")
    models = TrainedModels(models_dir / mode / "fold_0", mode)
    selector = None
    if selectors_dir is not None and (Path(selectors_dir) / mode / "fold_0").is_dir():
        selector = LearnedSelector(Path(selectors_dir) / mode / "fold_0", mode, 0)
        selector.check_pairs_with(models)
    selection = "learned selection" if selector is not None else "least collision (the paper's)"
    q = quirks(mode)
    keypoints = pq.read_table(seg_dir / mode / "keypoints.parquet")
    views = []
    for p in fold_participants(splits, 0, "test"):
        if len(views) >= count:
            break
        for demo, row in segmented_demos(ingest_dir, seg_dir, mode, p, count - len(views)):
            mirror = row["mirrored"]
            scene = demo.inp.scene
            lengths, config, joints = start_state(demo.inp, row)
            result = plan(scene, models, lengths, config, joints, q, selector=selector)
            human = human_of(row, scene)
            names = [display_name(n) for n in scene.names]

            def element(kind: str, index: int, names=names) -> str:
                return f"gap {index + 1}" if kind == "gap" else names[index]

            kp = [
                k
                for k in keypoints.filter(
                    pc.and_(
                        pc.equal(keypoints["participant"], p),
                        pc.equal(keypoints["trial"], demo.trial),
                    )
                ).to_pylist()
                if k["k"] > 0
            ]
            text = "\n".join(
                [
                    f"**{p} T{demo.trial:03d}** ({mode} mode, fold 0's models, {selection})"
                    + (", mirrored (a left-hander)" if mirror else ""),
                    "",
                    "| row | the person | the plan |",
                    "|---|---|---|",
                    *(
                        f"| {r + 1} | {element(human.decisions[r], human.elements[r])} | "
                        f"{element(result.decisions[r], result.elements[r].index)} |"
                        for r in (0, 1)
                    ),
                    "",
                    f"Candidate paths {result.candidate_paths}; the plan's arm collision "
                    f"{result.collision:.4f}. Yellow: the person's hand and keypoints; magenta: "
                    "the plan's keypoints; white: the arm at each plan step (`plan_step`).",
                ]
            )
            views.append(
                PlanView(
                    name=f"{p}_T{demo.trial:03d}",
                    obstacles_c=scene.obstacles_c,
                    obstacle_labels=names,
                    gaps_bl=scene.gaps_bl,
                    target_c=scene.target_c,
                    hand_path=demo.inp.hand[: row["goal"] + 1],
                    human_keypoints=np.array([[k["hand_x"], k["hand_z"]] for k in kp]),
                    human_labels=[_keypoint_label(k) for k in kp],
                    plan_keypoints=np.array([s.end_c[:2] for s in result.steps]),
                    plan_labels=[
                        f"plan {k + 1}: {display_name(s.label)}" for k, s in enumerate(result.steps)
                    ],
                    plan_arms=np.array(
                        [
                            [s.joints[j] for j in ("neck", "shoulder", "elbow", "hand")]
                            for s in result.steps
                        ]
                    ),
                    text=text,
                )
            )
    save_plans(path, views)
    return [v.name for v in views]


def _keypoint_label(k: dict) -> str:
    """'gap 3', 'approach Long-1', 'end of move Med' (the obstacles' short names)."""
    if k["kind"] == "gap":
        return k["element"]
    return f"{k['kind'].replace('_', ' ')} {display_name(k['element'] or '')}".strip()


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

    rerun_io.save_recording(path, rerun_io.blueprint(tabs, "plan_step"), log)


def _flip(xz: np.ndarray) -> np.ndarray:
    """Planar (x, z) -> 2D view coordinates (rerun's 2D y points down, so z is negated)."""
    return np.asarray(xz, dtype=np.float64) * np.array([1.0, -1.0])


def _boxes(rects_c: np.ndarray, **kwargs) -> rr.Boxes2D:
    rects_c = np.asarray(rects_c, dtype=np.float64).reshape(-1, 4)
    return rr.Boxes2D(centers=_flip(rects_c[:, :2]), sizes=rects_c[:, 2:], **kwargs)


def _log_plan(rec: rr.RecordingStream, v: PlanView) -> None:
    """One trial: the table, obstacles, gaps and target, then the human and the plan."""
    root = f"plans/{v.name}/scene"
    x, y, w, d = ts.TABLE_C
    table = np.array([[x - w / 2, y - d / 2], [x + w / 2, y - d / 2], [x + w / 2, y + d / 2]])
    table = np.vstack([table, [[x - w / 2, y + d / 2], [x - w / 2, y - d / 2]]])
    rec.log(
        f"{root}/table",
        rr.LineStrips2D([_flip(table)], colors=[rerun_io.COLORS["table"]]),
        static=True,
    )
    rec.log(
        f"{root}/obstacles",
        _boxes(
            v.obstacles_c,
            labels=v.obstacle_labels,
            colors=[rerun_io.COLORS["obstacle"]] * len(v.obstacles_c),
        ),
        static=True,
    )
    gaps_c = np.column_stack([v.gaps_bl[:, :2] + v.gaps_bl[:, 2:] / 2, v.gaps_bl[:, 2:]])
    rec.log(
        f"{root}/gaps",
        _boxes(
            gaps_c,
            labels=[f"gap {k + 1}" for k in range(len(gaps_c))],
            colors=[rerun_io.COLORS["gap"]] * len(gaps_c),
        ),
        static=True,
    )
    rec.log(
        f"{root}/target",
        _boxes(v.target_c, colors=[rerun_io.COLORS["target"]], labels=["Target"]),
        static=True,
    )
    _log_human(rec, root, v)
    _log_planned(rec, root, v)


def _log_path(rec, line_path: str, points_path: str, line, points, labels, colour) -> None:
    """A path as a line strip and its labelled keypoints (display frame), static."""
    rec.log(line_path, rr.LineStrips2D([_flip(line)], colors=[colour]), static=True)
    rec.log(
        points_path,
        rr.Points2D(_flip(points), labels=labels, colors=[colour] * len(labels), radii=0.008),
        static=True,
    )


def _log_human(rec: rr.RecordingStream, root: str, v: PlanView) -> None:
    _log_path(
        rec,
        f"{root}/human/path",
        f"{root}/human/keypoints",
        v.hand_path,
        v.human_keypoints,
        v.human_labels,
        rerun_io.COLORS["hand_path"],
    )


def _log_planned(rec: rr.RecordingStream, root: str, v: PlanView) -> None:
    _log_path(
        rec,
        f"{root}/plan/keypoints",
        f"{root}/plan/labels",
        np.vstack([v.hand_path[:1], v.plan_keypoints]),
        v.plan_keypoints,
        v.plan_labels,
        rerun_io.COLORS["keypoint"],
    )
    steps = np.arange(len(v.plan_arms))
    rec.send_columns(
        f"{root}/plan/arm",
        indexes=[rr.TimeColumn("plan_step", sequence=steps)],
        columns=rr.LineStrips2D.columns(
            strips=[_flip(a) for a in v.plan_arms],
            colors=np.tile(rerun_io.COLORS["arm"], (len(steps), 1)),
        ),
    )
    rec.log(
        f"plans/{v.name}/decisions",
        rr.TextDocument(v.text, media_type="text/markdown"),
        static=True,
    )
