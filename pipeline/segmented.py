"""The segment output as later stages read it: each segmented demo of the structured block
with its planner inputs (scene, arm start state) and what the person did (`Human`)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow.compute as pc

from pipeline import schemas, tables
from pipeline.core import arm
from pipeline.core import metric as M
from pipeline.core.modes import quirks
from pipeline.demos import demo_trials, participant_demos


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
