"""Plan every segmented demo of a fold's test participants and score it against the human."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pyarrow.compute as pc

from pipeline import schemas, tables
from pipeline.core import arm
from pipeline.core import metric as M
from pipeline.core.modes import quirks
from pipeline.core.planner import plan
from pipeline.demos import demo_trials, participant_demos
from pipeline.train.adapter import TrainedModels


def human_of(row: dict, scene) -> M.Human:
    """The human's decisions and ground-truth flags from a demos.parquet row."""
    flags = np.array(row["gap_flags_go"], dtype=int)
    decisions, elements = [], []
    for r in (1, 2):
        kind = row[f"row{r}_kind"]
        decisions.append(kind)
        if kind == "gap":
            elements.append(int(row[f"row{r}_gap"]) - 1)
        else:
            elements.append(scene.names.index(row[f"row{r}_object"]))
            flags[scene.gap_row == r - 1] = 0
    moved = np.array([int(n in row["moved_objects"]) for n in scene.names])
    return M.Human(tuple(decisions), tuple(elements), flags, moved)


def start_state(inp, row: dict):
    """Arm lengths, start configuration and start joints of a demo (§8 inputs)."""
    lengths = arm.ArmLengths(row["l_se"], row["l_eh"])
    _, config, joints = arm.start_state(inp.hand[0], inp.shoulder[0], inp.elbow[0], lengths)
    return lengths, config, {**joints, "hand": inp.scene.start}


def segmented_demos(ingest_dir, seg_dir, mode: str, participant: str, limit: int | None = None):
    """(Demo, demos.parquet row) of a participant's demos segmented in `mode`, in trial
    order, inputs mirrored where the mode mirrors left-handers."""
    demos = tables.read(
        Path(seg_dir) / mode / "demos.parquet",
        schemas.DEMOS,
        filters=[("participant", "=", participant)],
    )
    rows = {r["trial"]: r for r in demos.to_pylist() if r["status"] == "segmented"}
    trials = demo_trials(Path(ingest_dir))
    picked = [
        r
        for r in trials.filter(pc.equal(trials["participant"], participant)).to_pylist()
        if r["trial"] in rows
    ][:limit]
    mirror = bool(quirks(mode).mirror_left_handed and picked and picked[0]["handedness"] == "left")
    for demo in participant_demos(Path(ingest_dir), participant, picked, mirror):
        yield demo, rows[demo.trial]


def evaluate_fold(
    ingest_dir: str, seg_dir: str, models_dir: str, mode: str, fold: int, participants: list[str]
) -> list[dict]:
    """Per-trial results of one mode and fold."""
    q = quirks(mode)
    models = TrainedModels(Path(models_dir) / mode / f"fold_{fold}", mode)
    keypoints = tables.read(Path(seg_dir) / mode / "keypoints.parquet", schemas.KEYPOINTS)
    out = []
    for p in participants:
        kp = keypoints.filter(pc.equal(keypoints["participant"], p)).to_pylist()
        for demo, row in segmented_demos(ingest_dir, seg_dir, mode, p):
            scene = demo.inp.scene
            lengths, config, joints = start_state(demo.inp, row)
            t0 = time.perf_counter()
            result = plan(scene, models, lengths, config, joints, q)
            seconds = time.perf_counter() - t0
            human = human_of(row, scene)
            chosen = tuple(e.index for e in result.elements)
            paper = M.score_elements(human, result.decisions, chosen)
            ref = M.score_reference(
                human,
                result.decisions,
                result.gap_labels,
                result.object_labels,
                scene.gap_row,
                scene.obstacle_row,
            )
            used = paper if q.paper_metric else ref
            human_cfg = np.array(
                [
                    [k["theta_sh"], k["theta_el"]]
                    for k in kp
                    if k["trial"] == demo.trial and k["k"] > 0
                ]
            )
            plan_cfg = np.array([s.config for s in result.steps])
            match = result.decisions == human.decisions and len(plan_cfg) == len(human_cfg)
            out.append(
                {
                    "participant": p,
                    "trial": demo.trial,
                    "mode": mode,
                    "block": "structured",
                    "method": "hlp",
                    "rows": 2,
                    "fold": fold,
                    "interaction": row["interaction"],
                    "human_row1": human.decisions[0],
                    "human_row2": human.decisions[1],
                    "plan_row1": result.decisions[0],
                    "plan_row2": result.decisions[1],
                    "human_element1": human.elements[0],
                    "human_element2": human.elements[1],
                    "plan_element1": chosen[0],
                    "plan_element2": chosen[1],
                    "d1": used.d[0],
                    "d2": used.d[1],
                    "e1": used.e[0],
                    "e2": used.e[1],
                    "s_hlp": used.s_hlp,
                    "s_hlp_reference": ref.s_hlp,
                    "s_hlp_paper": paper.s_hlp,
                    "e1_paper": paper.e[0],
                    "e2_paper": paper.e[1],
                    "e1_reference": ref.e[0],
                    "e2_reference": ref.e[1],
                    "gap_correct": int((result.gap_labels == human.gap_flags).sum()),
                    "gaps": len(human.gap_flags),
                    "object_correct": int((result.object_labels == human.object_flags).sum()),
                    "objects": len(human.object_flags),
                    "config_sq_error_sh": float(((plan_cfg - human_cfg)[:, 0] ** 2).sum())
                    if match
                    else None,
                    "config_sq_error_el": float(((plan_cfg - human_cfg)[:, 1] ** 2).sum())
                    if match
                    else None,
                    "config_count": len(human_cfg) if match else 0,
                    "candidate_paths": result.candidate_paths,
                    "collision": result.collision,
                    "plan_seconds": seconds,
                }
            )
    return out
