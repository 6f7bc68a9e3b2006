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
from pipeline.deploy.scenes import GRASP_HEIGHT, RobotScene
from pipeline.deploy.sto import Problem

FRONT_EDGE_VR = -0.35  # m, the VR table's front edge (y) in the dataset's frame
MAX_HEADING = np.radians(75)  # the hand's heading stays within this of straight ahead
HAND_CLEARANCE = 0.03  # m, hand to an obstacle's face before pushing it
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


def start_position(scene: RobotScene) -> np.ndarray:
    """The end-effector's start position (x, y, z) [m]."""
    return np.array([scene.start_x, scene.start_y, scene.table_height + GRASP_HEIGHT])


def start_problem(scene: RobotScene) -> tuple[Problem, ik.IkResult]:
    """The scene's optimisation problem, the robot at the IK solution of the start pose
    (position and heading), found from HOME."""
    phys = world.physics(scene)
    rotation = ik.grasp_rotation(scene.start_yaw)
    result = ik.solve(phys.model.ptr, phys.data.ptr, start_position(scene), rotation, world.HOME)
    world.set_robot(phys, result.qpos)
    return Problem(scene, phys), result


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
    return np.array([xy[0], xy[1] - FRONT_EDGE_VR, scene.table_height + GRASP_HEIGHT])


def headings(waypoints: np.ndarray, target: np.ndarray, previous: np.ndarray) -> np.ndarray:
    """The hand's heading at each waypoint [rad]: towards the target, or for a waypoint within
    5 cm of it along the last approach; within MAX_HEADING of straight ahead."""
    out = []
    for w in waypoints:
        d = target[:2] - w[:2]
        if np.hypot(*d) < 0.05:
            d = w[:2] - previous[:2]
        out.append(float(np.clip(ik.heading(*d), -MAX_HEADING, MAX_HEADING)))
        previous = w
    return np.array(out)


def push_direction(block: str) -> np.ndarray:
    """The robot's planar push (unit vector) for Cd's block: the block's sideways part, and
    forward when the block points forward or has no sideways part. A hand reaching from the
    front pushes; it cannot pull an obstacle towards the robot (docs/decisions.md)."""
    lateral = -1.0 if "L" in block else 1.0 if "R" in block else 0.0
    forward = 1.0 if ("F" in block or lateral == 0.0) else 0.0
    return np.array([lateral, forward]) / np.hypot(lateral, forward)


def plan_waypoints(result, scene: RobotScene) -> tuple[np.ndarray, list[str]]:
    """The plan's keypoints as end-effector waypoints (n, 3) [m, world] and their labels.

    A gap or the target is reached at its centre. An obstacle the plan moves is pushed:
    the hand goes to the obstacle's face opposite `push_direction`, HAND_CLEARANCE off it,
    then pushes it as far as the plan's expected new location lies from the obstacle.
    """
    points, labels = [], []
    for step in result.steps:
        if step.action == "object":
            centre, (w, d) = step.end_c[:2], step.end_c[2:]
            push = push_direction(step.moved_to)
            reach = 0.5 * (abs(push[0]) * w + abs(push[1]) * d) + HAND_CLEARANCE
            contact = centre - push * reach
            points.append(contact)
            labels.append(f"push {step.label} ({step.moved_to})")
        elif step.action == "new_location":
            points.append(contact + push * np.hypot(*(step.end_c[:2] - step.start_c[:2])))
            labels.append("new location")
        else:
            points.append(step.end_c[:2])
            labels.append(step.label)
    return np.array([from_planner(p, scene) for p in points]), labels


def _sequence(problem: Problem, waypoints: np.ndarray, labels, t0: float) -> Initial:
    q0 = problem.robot_q0
    s = problem.scene
    yaws = headings(waypoints, np.array([s.target_x, s.target_y]), start_position(s))
    q, configs, converged = q0, [], True
    for w, yaw in zip(waypoints, yaws, strict=True):
        result = ik.solve(problem.model, problem.data, w, ik.grasp_rotation(yaw), q0=q)
        converged &= result.converged
        q = result.qpos
        configs.append(q)
    deltas = np.diff(np.vstack([q0, configs]), axis=0)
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
    start = start_position(s)
    goal = np.array([s.target_x, s.target_y, start[2]])
    waypoints = [start + (goal - start) * (k + 1) / segments for k in range(segments)]
    return _sequence(problem, np.array(waypoints), [f"line {k + 1}" for k in range(segments)], t0)


def hlp(problem: Problem, models: Models, quirks: Quirks) -> Initial:
    """HLP's initialisation: the plan's keypoints (gaps, pushes of the obstacles it moves,
    the target) as end-effector waypoints (`plan_waypoints`)."""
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
    waypoints, labels = plan_waypoints(result, problem.scene)
    return _sequence(problem, waypoints, labels, t0)
