"""Helpers and data the tests share (a test module never imports another)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pipeline.core import arm
from pipeline.core.modes import quirks
from pipeline.core.planner import plan

CORRECTED = quirks("corrected")

# The train stage's params on the 5-participant sample: 4/1 splits, 2 folds, small caps.
SMALL_TRAIN = dict(
    train_participants=4,
    folds=2,
    mc_splits=2,
    path_max_rows={"reference": 3000, "corrected": 3000, "general": 3000},
    gp_active_set=200,
    workers=2,
)


def small_params(folder) -> str:
    """A params file whose train section is SMALL_TRAIN's (the sample models' settings),
    for the stages that check the models against it; its path."""
    import yaml

    path = Path(folder) / "small_params.yaml"
    path.write_text(yaml.safe_dump({"train": SMALL_TRAIN}))
    return str(path)


GOOD_SCENE = {  # a valid two-row scene file of `hlp plan`
    "obstacles": [
        {"name": "Med", "x": 0.2025, "z": -0.105, "width": 0.10, "depth": 0.05},
        {"name": "Long", "x": -0.15, "z": -0.105, "width": 0.15, "depth": 0.05},
        {"name": "Long-1", "x": -0.0575, "z": 0.055, "width": 0.15, "depth": 0.05},
    ],
    "target": {"x": 0.0, "z": 0.175},
    "start": {"x": 0.0, "z": -0.25},
    "rows": [-0.105, 0.055],
}


class RuleModels:
    """Mirror-symmetric stand-ins: the widest gaps, no object accepted (the forced object
    candidate of each row is the one farthest from the start), the shortest clear path."""

    def gaps(self, f):
        size = f[:, 2]
        return (size > 0.15).astype(int), size

    def objects(self, f):
        return np.zeros(len(f), int), f[:, 0]

    def paths(self, f):
        score = -f[:, 0] - 10 * f[:, 2]
        return (score == score.max()).astype(int), score

    def direction(self, free, hand_dir, target_dir):
        return "FL" if hand_dir in ("FL", "LL", "BL") else "FR"

    def arm(self, config, dist, direction):
        return np.asarray(config) + np.array([0.01, -0.01])


def plan_two_rows(scene, models=None, q=CORRECTED, **options):
    """Plan a two-row scene with a typical right arm (RuleModels unless `models`)."""
    lengths = arm.ArmLengths(0.185, 0.238)
    joints = {
        "neck": np.array([0.0, -0.567]),
        "shoulder": np.array([0.138, -0.567]),
        "elbow": np.array([0.094, -0.438]),
        "hand": scene.start,
    }
    config = arm.configuration(joints["hand"], joints["elbow"], joints["shoulder"], joints["neck"])
    return plan(scene, models or RuleModels(), lengths, config, joints, q, **options)


def load_demo(ingest_dir: Path, participant: str, trial: int, mirror: bool = False):
    """The segment stage's input of one demo, built from an ingest output."""
    import pyarrow.compute as pc

    from pipeline.demos import demo_trials, participant_demos

    demos = demo_trials(ingest_dir)
    rows = demos.filter(
        pc.and_(pc.equal(demos["participant"], participant), pc.equal(demos["trial"], trial))
    ).to_pylist()
    (demo,) = participant_demos(ingest_dir, participant, rows, mirror)
    return demo
