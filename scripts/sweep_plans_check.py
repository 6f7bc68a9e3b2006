"""HLP's initial plan for every scene of a sweep condition, made by this checkout's code and
models, against the plan the sweep's records hold (its waypoint labels and positions): the
check that a sweep run on an earlier commit reports what the current planner would plan.

    python3 scripts/sweep_plans_check.py CACHE SCENES_JSON [MODELS_FOLD]

CACHE: the sweep's results cache (data/deploy_cache of its checkout); SCENES_JSON: a
condition's scenes.json (data/full/<condition>/scenes.json); MODELS_FOLD: default
models/corrected/fold_0. Prints each scene whose plan differs and the counts.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from pipeline.core.modes import quirks
from pipeline.deploy import init
from pipeline.deploy.scenes import RobotScene
from pipeline.models import TrainedModels

# The design's speed fraction (every initial sequence's joints at most this share of their
# velocity limits): waypoints do not depend on it, the control sequence does.
SPEED = json.loads((Path(__file__).parents[1] / "reports/full/design.json").read_text())[
    "speed_fraction"
]


def main(cache: str, scenes_json: str, fold: str = "models/corrected/fold_0") -> int:
    recorded = {}
    for path in Path(cache).glob("*.json"):
        record = json.loads(path.read_text())
        row = record.get("row")
        if row and row["method"] == "hlp" and row["check"] is None and row["seed"] == 0:
            recorded[row["scene_name"]] = record
    models = TrainedModels(fold, "corrected")
    same = other = missing = 0
    for d in json.loads(Path(scenes_json).read_text()):
        scene = RobotScene.from_dict(d)
        record = recorded.get(scene.name)
        if record is None:
            missing += 1
            continue
        problem, _ = init.start_problem(scene)
        now = init.hlp(problem, models, quirks("corrected"), SPEED)
        labels = " > ".join(now.labels)
        if labels == record["row"]["plan"] and np.array_equal(
            np.asarray(now.waypoints), np.asarray(record["waypoints"])
        ):
            same += 1
        else:
            other += 1
            print(f"{scene.name}: now {labels}\n  the sweep's {record['row']['plan']}")
    print(f"{same} scenes plan the same, {other} another, {missing} without a record")
    return 1 if other else 0


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:]))
