"""logs/evaluate.rrd: test trials with the human's path and keypoints beside the plan."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow.compute as pc
import pyarrow.parquet as pq

from pipeline import rerun_io
from pipeline.core.modes import quirks
from pipeline.core.planner import plan
from pipeline.evaluate.planning import human_of, segmented_demos, start_state
from pipeline.train.adapter import TrainedModels
from pipeline.train.splits import fold_participants


def save_recording(path, ingest_dir, seg_dir, models_dir, mode: str, count: int) -> list[str]:
    """The first `count` segmented demos of fold 0's test participants, planned in `mode`."""
    ingest_dir, seg_dir, models_dir = Path(ingest_dir), Path(seg_dir), Path(models_dir)
    splits = pq.read_table(models_dir / "splits.parquet")
    models = TrainedModels(models_dir / mode / "fold_0")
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
            result = plan(scene, models, lengths, config, joints, q)
            human = human_of(row, scene)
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
                    f"**{p} T{demo.trial:03d}** ({mode}, fold 0 models)"
                    + (" mirrored" if mirror else ""),
                    "",
                    *(
                        f"- row {r + 1}: human {human.decisions[r]} {human.elements[r] + 1}, "
                        f"plan {result.decisions[r]} {result.elements[r].index + 1}"
                        for r in (0, 1)
                    ),
                    f"- candidate paths: {result.candidate_paths}, "
                    f"collision {result.collision:.4f}",
                ]
            )
            views.append(
                rerun_io.PlanView(
                    name=f"{p}_T{demo.trial:03d}",
                    obstacles_c=scene.obstacles_c,
                    obstacle_labels=[n.removeprefix("FailOnTouchObstacle") for n in scene.names],
                    gaps_bl=scene.gaps_bl,
                    target_c=scene.target_c,
                    hand_path=demo.inp.hand[: row["goal"] + 1],
                    human_keypoints=np.array([[k["hand_x"], k["hand_z"]] for k in kp]),
                    human_labels=[
                        k["element"]
                        if k["kind"] == "gap"
                        else f"{k['kind']} {k['element']}".strip()
                        for k in kp
                    ],
                    plan_keypoints=np.array([s.end_c[:2] for s in result.steps]),
                    plan_labels=[f"plan: {s.label}" for s in result.steps],
                    plan_arms=np.array(
                        [
                            [s.joints[j] for j in ("neck", "shoulder", "elbow", "hand")]
                            for s in result.steps
                        ]
                    ),
                    text=text,
                )
            )
    rerun_io.save_plans(path, views)
    return [v.name for v in views]
