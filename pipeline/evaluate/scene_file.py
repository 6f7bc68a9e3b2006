"""`hlp plan scene.json`: the documented scene format (docs/scene-format.md) to a plan."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from pipeline.core import arm
from pipeline.core import taskspace as ts
from pipeline.core.modes import quirks
from pipeline.core.planner import Plan, plan
from pipeline.errors import HlpError
from pipeline.train.adapter import TrainedModels

# A typical right-handed arm (means over the dataset's first samples), used when the scene
# file gives none.
DEFAULT_ARM = {"l_se": 0.18, "l_eh": 0.24, "shoulder": [0.14, -0.57], "elbow": [0.10, -0.44]}


def read_scene(path: str | Path) -> tuple[ts.Scene, arm.ArmLengths, np.ndarray, dict]:
    """Parse a scene file; HlpError naming the field at fault."""
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise HlpError(f"scene file {path} does not exist") from None
    except json.JSONDecodeError as exc:
        raise HlpError(f"{path}: not JSON ({exc})") from None
    try:
        obstacles = [[o["x"], o["z"], o["width"], o["depth"]] for o in data["obstacles"]]
        names = [o.get("name", f"obstacle_{k}") for k, o in enumerate(data["obstacles"])]
        target = (data["target"]["x"], data["target"]["z"])
        start = (data["start"]["x"], data["start"]["z"])
        table = data.get("table", {})
        scene = ts.planning_scene(
            obstacles,
            names,
            target,
            start,
            data.get("rows"),
            table.get("left", ts.TABLE_LEFT),
            table.get("right", ts.TABLE_RIGHT),
        )
        a = {**DEFAULT_ARM, **data.get("arm", {})}
        shoulder, elbow = np.array(a["shoulder"], float), np.array(a["elbow"], float)
    except KeyError as exc:
        raise HlpError(f"{path}: missing field {exc}") from None
    except (TypeError, ValueError) as exc:
        raise HlpError(f"{path}: {exc}") from None
    lengths = arm.ArmLengths(float(a["l_se"]), float(a["l_eh"]))
    _, config, joints = arm.start_state(scene.start, shoulder, elbow, lengths)
    return scene, lengths, config, joints


def plan_to_dict(p: Plan) -> dict:
    return {
        "decisions": list(p.decisions),
        "elements": [
            {"kind": e.kind, "index": e.index, "rect_c": e.rect_c.tolist()} for e in p.elements
        ],
        "keypoints": [
            {
                "action": s.action,
                "label": s.label,
                "to": s.end_c[:2].tolist(),
                "direction": s.direction,
                "moved_to": s.moved_to,
                "theta_sh": float(s.config[0]),
                "theta_el": float(s.config[1]),
                "joints": {k: v.tolist() for k, v in s.joints.items()},
            }
            for s in p.steps
        ],
        "collision": p.collision,
        "candidate_paths": p.candidate_paths,
    }


def plan_scene_file(path, models_dir, mode: str) -> dict:
    scene, lengths, config, joints = read_scene(path)
    try:
        q = quirks(mode)
    except ValueError as exc:
        raise HlpError(str(exc)) from None
    try:
        result = plan(scene, TrainedModels(models_dir), lengths, config, joints, q)
    except ts.SceneError as exc:
        raise HlpError(f"{path}: {exc}") from None
    return plan_to_dict(result)
