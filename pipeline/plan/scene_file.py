"""`hlp plan scene.json`: the documented scene format (docs/scene-format.md) to a plan.

The two-row modes (reference, corrected) plan the lab's two rows; the general mode plans
any layout, its rows found from the obstacles (`rows` of the file is not used there).

The file is validated at the boundary (pydantic): UTF-8 JSON without NaN or Infinity,
known keys only (the valid ones are listed), finite numbers of the right types within
BOUND of the table's centre, sizes of at least MIN_SIZE, human arm lengths (ARM_LENGTHS),
ordered table edges, every object, the target and the start on the table. Every problem is
an HlpError naming the file and the field (exit status 2).
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path
from typing import Annotated

import numpy as np
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    StrictFloat,
    StrictInt,
    StrictStr,
    ValidationError,
    model_validator,
)

from pipeline.core import arm
from pipeline.core import layout as lay
from pipeline.core import taskspace as ts
from pipeline.core.modes import quirks
from pipeline.core.planner import Plan, plan
from pipeline.errors import HlpError
from pipeline.learning.selector import FILE as SELECTOR_FILE
from pipeline.learning.selector import LearnedSelector
from pipeline.models import TrainedModels

BOUND = 2.0  # m: every coordinate and size of a scene lies within this of the table's centre
MIN_SIZE = 0.001  # m: an obstacle's width and depth (a box of less has no area to plan)
ARM_LENGTHS = (0.05, 1.0)  # m: a human upper arm or forearm
Number = Annotated[StrictFloat | StrictInt, Field(ge=-BOUND, le=BOUND, allow_inf_nan=False)]
Size = Annotated[StrictFloat | StrictInt, Field(ge=MIN_SIZE, le=BOUND, allow_inf_nan=False)]
Length = Annotated[
    StrictFloat | StrictInt, Field(ge=ARM_LENGTHS[0], le=ARM_LENGTHS[1], allow_inf_nan=False)
]
TABLE_FRONT = float(ts.TABLE_C[1] - ts.TABLE_C[3] / 2)  # -0.35: the table's near edge (z)
TABLE_BACK = float(ts.TABLE_C[1] + ts.TABLE_C[3] / 2)  # +0.25
START_REACH = 0.1  # m: the start may lie this far in front of the table's near edge


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Point(_Strict):
    x: Number
    z: Number


class ObstacleField(Point):
    name: StrictStr | None = None
    width: Size
    depth: Size


class TableField(_Strict):
    left: Number = ts.TABLE_LEFT
    right: Number = ts.TABLE_RIGHT

    @model_validator(mode="after")
    def _ordered(self):
        if not self.left < self.right:
            raise ValueError(f"left ({self.left}) must be less than right ({self.right})")
        return self


class ArmField(_Strict):
    l_se: Length = arm.TYPICAL_LENGTHS.l_se
    l_eh: Length = arm.TYPICAL_LENGTHS.l_eh
    shoulder: tuple[Number, Number] = (0.14, -0.57)
    elbow: tuple[Number, Number] = (0.10, -0.44)


class SceneFile(_Strict):
    """A planar scene file (docs/scene-format.md)."""

    obstacles: list[ObstacleField]
    target: Point
    start: Point
    rows: Annotated[list[Number], Field(min_length=2, max_length=2)] | None = None
    table: TableField = TableField()
    arm: ArmField = ArmField()

    @model_validator(mode="after")
    def _on_the_table(self):
        left, right = self.table.left, self.table.right
        for k, o in enumerate(self.obstacles):
            if o.x - o.width / 2 < left or o.x + o.width / 2 > right:
                raise ValueError(
                    f"obstacles[{k}] spans x {_m(o.x - o.width / 2)}..{_m(o.x + o.width / 2)}, "
                    f"off the table (x {left}..{right})"
                )
            if o.z - o.depth / 2 < TABLE_FRONT or o.z + o.depth / 2 > TABLE_BACK:
                raise ValueError(
                    f"obstacles[{k}] spans z {_m(o.z - o.depth / 2)}..{_m(o.z + o.depth / 2)}, "
                    f"off the table (z {TABLE_FRONT}..{TABLE_BACK})"
                )
        if not (left <= self.target.x <= right and TABLE_FRONT <= self.target.z <= TABLE_BACK):
            raise ValueError(f"target ({self.target.x}, {self.target.z}) is off the table")
        if not (left <= self.start.x <= right) or not (
            TABLE_FRONT - START_REACH <= self.start.z <= TABLE_BACK
        ):
            raise ValueError(f"start ({self.start.x}, {self.start.z}) is off the table")
        names = [o.name for o in self.obstacles if o.name is not None]
        if len(set(names)) < len(names):
            raise ValueError(f"obstacle names repeat: {sorted(names)}")
        return self


def _m(value: float) -> str:
    """A length [m] for a message: mm resolution, or 3 digits when it is far off any table."""
    return f"{value:.3f}" if abs(value) < 1e3 else f"{value:.3g}"


def _reject_constant(token: str):
    raise ValueError(f"{token} is not a JSON number")


def _message(exc: ValidationError) -> str:
    problems = []
    for err in exc.errors():
        where = "".join(f"[{p}]" if isinstance(p, int) else f".{p}" for p in err["loc"])
        where = where.lstrip(".") or "the scene"
        if err["type"] == "extra_forbidden":
            problems.append(f"unknown field '{where}'")
        elif err["type"] == "missing":
            problems.append(f"missing field '{where}'")
        else:
            shown = err.get("input")
            got = "" if isinstance(shown, dict | list) else f", got {shown!r}"
            problems.append(f"{where}: {err['msg'].removeprefix('Value error, ')}{got}")
    fields = sorted(SceneFile.model_fields)
    hint = f" (valid fields: {fields})" if any("unknown" in p for p in problems) else ""
    return "; ".join(problems) + hint


class _DuplicateKey(ValueError):
    def __init__(self, key: str):
        super().__init__(key)
        self.key = key


def _unique_keys(pairs: list[tuple[str, object]]) -> dict:
    """A JSON object, refused (_DuplicateKey) when it gives a key twice."""
    seen: dict = {}
    for key, value in pairs:
        if key in seen:
            raise _DuplicateKey(key)
        seen[key] = value
    return seen


def _duplicate_line(text: str, key: str) -> int:
    """The line where `key` is given a second time within one JSON object (0 if not found)."""
    objects: list[set[str]] = []
    token = re.compile(r'"(?:[^"\\]|\\.)*"\s*:?|[{}]')
    for m in token.finditer(text):
        t = m.group()
        if t == "{":
            objects.append(set())
        elif t == "}":
            if objects:
                objects.pop()
        elif t.endswith(":") and objects:
            name = json.loads(t[:-1].rstrip())
            if name == key and name in objects[-1]:
                return text.count("\n", 0, m.start()) + 1
            objects[-1].add(name)
    return 0


def load_scene_file(path: str | Path) -> SceneFile:
    """The validated contents of a scene file; HlpError naming the file and field."""
    path = Path(path)
    if path.is_dir():
        raise HlpError(f"scene file {path} is a folder, expected a JSON file")
    try:
        text = path.read_bytes().decode("utf-8")
    except FileNotFoundError:
        raise HlpError(f"scene file {path} does not exist") from None
    except UnicodeDecodeError as exc:
        raise HlpError(f"{path}: not UTF-8 text (byte {exc.start})") from None
    except OSError as exc:
        raise HlpError(f"{path}: cannot be read ({exc.strerror})") from None
    try:
        data = json.loads(text, parse_constant=_reject_constant, object_pairs_hook=_unique_keys)
    except json.JSONDecodeError as exc:
        raise HlpError(f"{path}: not JSON ({exc})") from None
    except _DuplicateKey as exc:
        line = _duplicate_line(text, exc.key)
        raise HlpError(
            f"{path}:{line}: key '{exc.key}' given twice in one object; give each key once"
        ) from None
    except ValueError as exc:
        raise HlpError(f"{path}: {exc}") from None
    if not isinstance(data, dict):
        raise HlpError(f"{path}: expected a JSON object, got {type(data).__name__}")
    try:
        return SceneFile.model_validate(data)
    except ValidationError as exc:
        raise HlpError(f"{path}: {_message(exc)}") from None


def _arm(f: SceneFile, start) -> tuple[arm.ArmLengths, np.ndarray, dict]:
    lengths = arm.ArmLengths(float(f.arm.l_se), float(f.arm.l_eh))
    _, config, joints = arm.start_state(start, f.arm.shoulder, f.arm.elbow, lengths)
    return lengths, config, joints


def read_layout(path: str | Path) -> tuple[lay.Layout, arm.ArmLengths, np.ndarray, dict]:
    """A scene file as the general planner's inputs: (layout, arm lengths, start
    configuration, start joints); any obstacles, rows found from them."""
    f = load_scene_file(path)
    left, right = float(f.table.left), float(f.table.right)
    table_c = np.array([(left + right) / 2, ts.TABLE_C[1], right - left, ts.TABLE_C[3]])
    scene = lay.layout(
        [[o.x, o.z, o.width, o.depth] for o in f.obstacles],
        [o.name or f"obstacle_{k}" for k, o in enumerate(f.obstacles)],
        (f.target.x, f.target.z),
        (f.start.x, f.start.z),
        table_c,
    )
    return scene, *_arm(f, scene.start)


def read_scene(path: str | Path) -> tuple[ts.Scene, arm.ArmLengths, np.ndarray, dict]:
    """A scene file as the two-row planner's inputs: (scene, arm lengths, start
    configuration, start joints)."""
    f = load_scene_file(path)
    try:
        scene = ts.planning_scene(
            [[o.x, o.z, o.width, o.depth] for o in f.obstacles],
            [o.name or f"obstacle_{k}" for k, o in enumerate(f.obstacles)],
            (f.target.x, f.target.z),
            (f.start.x, f.start.z),
            f.rows,
            f.table.left,
            f.table.right,
        )
    except ts.SceneError as exc:
        raise HlpError(f"{path}: {exc}; `--mode general` plans any layout") from None
    return scene, *_arm(f, scene.start)


def _keypoints(p: Plan) -> list[dict]:
    return [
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
    ]


def plan_to_dict(p: Plan) -> dict:
    return {
        "decisions": list(p.decisions),
        "elements": [
            {"kind": e.kind, "index": e.index, "rect_c": e.rect_c.tolist()} for e in p.elements
        ],
        "keypoints": _keypoints(p),
        "collision": None if math.isnan(p.collision) else p.collision,
        "candidate_paths": p.candidate_paths,
    }


def layout_plan_to_dict(scene: lay.Layout, p: Plan) -> dict:
    """The general plan: the found rows, per row the decision and element, the obstacles
    moved, the out-of-distribution flag and rows, the keypoints."""
    rows = [
        {
            "depth": float(scene.row_v[r]),
            "obstacles": [scene.names[i] for i in scene.row_elements(r)[1]],
            "gaps": len(scene.row_elements(r)[0]),
        }
        for r in range(scene.rows)
    ]
    return {
        "rows": rows,
        "decisions": list(p.decisions),
        "elements": [
            {
                "row": r,
                "kind": e.kind,
                "index": e.index,
                "name": scene.names[e.index] if e.kind == "object" else f"gap {e.index + 1}",
                "rect_c": e.rect_c.tolist(),
            }
            for r, e in enumerate(p.elements)
        ],
        "moved": [scene.names[i] for i in p.moved],
        "out_of_distribution": bool(p.ood_rows),
        "ood_rows": [int(r) for r in p.ood_rows],
        "keypoints": _keypoints(p),
        "collision": None if math.isnan(p.collision) else p.collision,
        "candidate_paths": p.candidate_paths,
    }


def _finite(value) -> bool:
    if isinstance(value, float):
        return math.isfinite(value)
    if isinstance(value, dict):
        return all(_finite(v) for v in value.values())
    if isinstance(value, list | tuple):
        return all(_finite(v) for v in value)
    return True


def plan_scene_file(path, models_dir, mode: str, selector_dir=None) -> dict:
    """The plan of a scene file as a JSON-ready dict (finite numbers only); with
    `selector_dir` (a fold's selector folder) the learned selection's."""
    try:
        q = quirks(mode)
    except ValueError as exc:
        raise HlpError(str(exc)) from None
    models = TrainedModels(models_dir, mode)
    selector = None
    if selector_dir is not None:
        if not (Path(selector_dir) / SELECTOR_FILE).is_file():
            raise HlpError(f"{selector_dir}: no {SELECTOR_FILE} here; run `hlp select` first")
        selector = LearnedSelector(selector_dir, mode)
        selector.check_pairs_with(models)
    if q.general_layout:
        scene, lengths, config, joints = read_layout(path)
        p = plan(scene, models, lengths, config, joints, q, selector=selector)
        result = layout_plan_to_dict(scene, p)
    else:
        scene, lengths, config, joints = read_scene(path)
        result = plan_to_dict(plan(scene, models, lengths, config, joints, q, selector=selector))
    result["selection"] = "least collision (paper)" if selector is None else "learned"
    if not _finite(result):
        raise HlpError(f"{path}: the plan holds a non-finite number (a degenerate scene?)")
    return result


def main(args) -> int:
    """`hlp` plan: its options are declared in `pipeline/stages.py`."""
    print(
        json.dumps(
            plan_scene_file(
                args.scene, args.models or f"models/{args.mode}/fold_0", args.mode, args.selector
            ),
            indent=2,
            allow_nan=False,
        )
    )
    return 0
