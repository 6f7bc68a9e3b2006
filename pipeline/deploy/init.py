"""Initial control sequences for the optimiser: the straight line (STO) and the HLP plan.

Both turn end-effector waypoints into robot configurations by IK and join consecutive
configurations by straight lines in configuration space, each segment as one control point
(constant joint velocities) long enough to respect every actuator's velocity limit.

Frames: the planner works in the dataset's frame, whose table front edge is at y = -0.35 m;
robot scenes put it at y = 0. `to_planner` and `from_planner` convert, in one place.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from pipeline.core import arm
from pipeline.core import taskspace as ts
from pipeline.core.modes import Quirks
from pipeline.core.planner import Models, plan
from pipeline.deploy import ik, world
from pipeline.deploy.scenes import TARGET_HEIGHT, RobotScene
from pipeline.deploy.sto import Problem

FRONT_EDGE_VR = -0.35  # m, the VR table's front edge (y) in the dataset's frame
MIN_SEGMENT = 0.25  # s
SPEED_FRACTION = 0.8  # of each actuator's velocity limit
HUMAN_ARM = arm.ArmLengths(0.18, 0.24)  # typical lengths, for the planner's arm estimates


@dataclasses.dataclass(frozen=True)
class Initial:
    """An initial control sequence and how long it took to make."""

    points: np.ndarray  # (segments, 9) robot velocities per segment
    steps: np.ndarray  # (segments,) simulation steps per segment
    waypoints: np.ndarray  # (segments, 3) end-effector targets [m, world]
    labels: list[str]
    seconds: float
    ik_converged: bool


def to_planner(scene: RobotScene) -> ts.Scene:
    """The robot scene in the planner's frame (rows as given, any number per row)."""
    dy = FRONT_EDGE_VR
    return ts.planning_scene(
        [[o.x, o.y + dy, o.width, o.depth] for o in scene.obstacles],
        [o.name for o in scene.obstacles],
        (scene.target_x, scene.target_y + dy),
        (scene.start_x, scene.start_y + dy),
        row_y=[r + dy for r in scene.rows],
        left=-scene.table_width / 2,
        right=scene.table_width / 2,
    )


def from_planner(xy: np.ndarray, scene: RobotScene) -> np.ndarray:
    """A planar planner point -> the end-effector waypoint (x, y, z) [m] at grasp height."""
    return np.array([xy[0], xy[1] - FRONT_EDGE_VR, scene.table_height + TARGET_HEIGHT / 2])


def _sequence(problem: Problem, waypoints: np.ndarray, labels, t0: float) -> Initial:
    q = world.HOME.copy()
    configs, converged = [], True
    for w in waypoints:
        result = ik.solve(problem.model, problem.data, w, q0=q)
        converged &= result.converged
        q = result.qpos
        configs.append(q)
    deltas = np.diff(np.vstack([world.HOME, configs]), axis=0)
    vmax = SPEED_FRACTION * np.minimum(np.abs(problem.ctrl_lo), np.abs(problem.ctrl_hi))
    durations = np.maximum(MIN_SEGMENT, np.max(np.abs(deltas) / vmax, axis=1))
    steps = np.maximum(1, np.round(durations / world.TIMESTEP).astype(int))
    points = deltas / (steps * world.TIMESTEP)[:, None]
    return Initial(
        points,
        steps,
        np.asarray(waypoints),
        list(labels),
        time.perf_counter() - t0,
        bool(converged),
    )


def straight_line(problem: Problem, segments: int = 6) -> Initial:
    """STO's initialisation: the end-effector straight from its start to the target."""
    t0 = time.perf_counter()
    s = problem.scene
    start = np.array([s.start_x, s.start_y, s.table_height + TARGET_HEIGHT / 2])
    goal = np.array([s.target_x, s.target_y, start[2]])
    waypoints = [start + (goal - start) * (k + 1) / segments for k in range(segments)]
    return _sequence(problem, np.array(waypoints), [f"line {k + 1}" for k in range(segments)], t0)


def hlp(problem: Problem, models: Models, quirks: Quirks) -> Initial:
    """HLP's initialisation: the plan's keypoints (gap, object approach, expected new
    location, target) as end-effector waypoints."""
    t0 = time.perf_counter()
    scene = to_planner(problem.scene)
    start = scene.start
    # A typical right arm of the dataset, relative to the start [m].
    offsets = {
        "neck": (-0.14, -0.32),
        "shoulder": (0.14, -0.32),
        "elbow": (0.10, -0.19),
        "hand": (0.0, 0.0),
    }
    joints = {name: start + np.array(offset) for name, offset in offsets.items()}
    config = arm.configuration(joints["hand"], joints["elbow"], joints["shoulder"], joints["neck"])
    result = plan(scene, models, HUMAN_ARM, config, joints, quirks)
    waypoints = np.array([from_planner(step.end_c[:2], problem.scene) for step in result.steps])
    return _sequence(problem, waypoints, [s.label for s in result.steps], t0)
