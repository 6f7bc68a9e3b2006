"""Initial control sequences for the optimiser: the straight line (STO's), the HLP plan, and
the scene's free corridor (the geometric opponent: no learning, where there is no corridor
the straight line).

Each turns end-effector waypoints (planar position and heading, at grasp height) into robot
configurations by IK and joins consecutive configurations by straight lines in configuration
space, one control point (constant joint velocities) per segment, each segment long enough
for the hand to move at `HAND_SPEED` and every joint within `SPEED_FRACTION` of its velocity
limit. Every sequence ends with the same approach: to `APPROACH` before the target, then to
the pre-grasp point, the hand opening on the way (problem.Problem.controls).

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
from pipeline.deploy import corridor, ik, world
from pipeline.deploy.problem import Problem
from pipeline.deploy.scenes import CORRIDOR_MARGIN, GRASP_HEIGHT, HAND_WIDTH, RobotScene

FRONT_EDGE_VR = -0.35  # m, the VR table's front edge (y) in the dataset's frame
MAX_HEADING = np.radians(75)  # the hand's heading stays within this of straight ahead
# The hand reaches down at this angle (its fingers below the horizontal), as a person's does:
# then only its first 17 cm are below the obstacles' top (a horizontal hand and wrist lie
# below it for 40 cm and sweep the rows).
REACH_PITCH = 0.8  # rad
GRASP_PITCH = 0.0  # rad, the hand level at the pre-grasp pose (a pitched hand pushes the can)
HAND_SPEED = 0.25  # m/s, the hand's speed along a segment (a Jaco moves at up to 0.2-0.3 m/s)
SPEED_FRACTION = 0.5  # of each actuator's velocity limit (deploy.speed_fraction: the pilot's A/B)
MIN_SEGMENT = 0.25  # s
APPROACH = 0.08  # m before the target: where the hand starts opening
ENTRY = 0.04  # m in front of a row's obstacles: where the hand lines up with a gap or a push
PUSH_CLEARANCE = 0.015  # m between the hand and the face it pushes, before pushing
PUSH_EDGE = 0.01  # m, a pushed obstacle stays this far inside the table's edge
MIN_GAP = HAND_WIDTH + 2 * CORRIDOR_MARGIN  # m, narrower gaps are closed to the robot


@dataclasses.dataclass(frozen=True)
class Initial:
    """An initial control sequence and how long it took to make."""

    points: np.ndarray  # (segments, 9) robot velocities per segment
    steps: np.ndarray  # (segments,) simulation steps per segment
    waypoints: np.ndarray  # (segments, 3) end-effector targets [m, world]
    labels: list[str]
    seconds: float
    ik_converged: bool


@dataclasses.dataclass(frozen=True)
class Waypoint:
    """An end-effector target: planar position [m, world], heading [rad] (None: towards the
    target), label, pitch [rad] (None: REACH_PITCH)."""

    xy: np.ndarray
    label: str
    heading: float | None = None
    pitch: float | None = None


def start_position(scene: RobotScene) -> np.ndarray:
    """The end-effector's start position (x, y, z) [m]."""
    return np.array([scene.start_x, scene.start_y, scene.table_height + GRASP_HEIGHT])


def start_problem(scene: RobotScene) -> tuple[Problem, ik.IkResult]:
    """The scene's optimisation problem, the robot at the IK solution of the start pose
    (position and heading), found from HOME, its hand closed."""
    phys = world.physics(scene)
    rotation = ik.grasp_rotation(scene.start_yaw, REACH_PITCH)
    result = ik.solve(phys.model.ptr, phys.data.ptr, start_position(scene), rotation, world.HOME)
    world.set_robot(phys, result.qpos)
    return Problem(scene, phys), result


def target_xy(scene: RobotScene) -> np.ndarray:
    return np.array([scene.target_x, scene.target_y])


def with_approach(scene: RobotScene, waypoints: list[Waypoint]) -> list[Waypoint]:
    """`waypoints` then the common ending: the hand heads from the last waypoint towards the
    target (within MAX_HEADING), lines up `APPROACH` before it along that heading and moves
    in along its fingers to the pre-grasp point (opening on the way)."""
    target = target_xy(scene)
    last = waypoints[-1].xy if waypoints else np.array([scene.start_x, scene.start_y])
    yaw = float(np.clip(ik.heading(*(target - last)), -MAX_HEADING, MAX_HEADING))
    along = np.array([-np.sin(yaw), np.cos(yaw)])
    return [
        *waypoints,
        Waypoint(target - along * APPROACH, "approach", yaw),
        Waypoint(target, "target", yaw, GRASP_PITCH),
    ]


def sequence(
    problem: Problem, waypoints: list[Waypoint], t0: float, speed_fraction: float = SPEED_FRACTION
) -> Initial:
    """IK at every waypoint (each from the previous solution), joined by straight lines in
    configuration space, every joint within `speed_fraction` of its velocity limit (the
    optimiser's velocity headroom is its inverse)."""
    s = problem.scene
    target = target_xy(s)
    q, configs, converged = problem.robot_q0, [], True
    previous = start_position(s)
    z = s.table_height + GRASP_HEIGHT
    points3 = []
    for w in waypoints:
        d = target - w.xy
        if w.heading is not None:
            yaw = w.heading
        else:  # towards the target, or along the last move once at it
            d = d if np.hypot(*d) >= 0.05 else w.xy - previous[:2]
            yaw = ik.heading(*d)
        yaw = float(np.clip(yaw, -MAX_HEADING, MAX_HEADING))
        position = np.array([w.xy[0], w.xy[1], z])
        rotation = ik.grasp_rotation(yaw, REACH_PITCH if w.pitch is None else w.pitch)
        result = ik.solve(problem.model, problem.data, position, rotation, q0=q)
        converged &= result.converged
        q = result.qpos
        configs.append(q)
        points3.append(position)
        previous = position
    deltas = np.diff(np.vstack([problem.robot_q0, configs]), axis=0)
    travel = np.linalg.norm(np.diff(np.vstack([start_position(s), points3]), axis=0), axis=1)
    vmax = speed_fraction * np.minimum(np.abs(problem.ctrl_lo), np.abs(problem.ctrl_hi))
    durations = np.maximum.reduce(
        [
            np.full(len(deltas), MIN_SEGMENT),
            np.max(np.abs(deltas) / vmax, axis=1),
            travel / HAND_SPEED,
        ]
    )
    steps = np.maximum(1, np.ceil(durations / world.TIMESTEP - 1e-9).astype(int))
    return Initial(
        points=deltas / (steps * world.TIMESTEP)[:, None],
        steps=steps,
        waypoints=np.array(points3),
        labels=[w.label for w in waypoints],
        seconds=time.perf_counter() - t0,
        ik_converged=bool(converged),
    )


def straight_line(
    problem: Problem, segments: int = 6, speed_fraction: float = SPEED_FRACTION
) -> Initial:
    """STO's initialisation (the paper's): the end-effector straight from its start to the
    target, in `segments` equal parts up to the approach point."""
    t0 = time.perf_counter()
    s = problem.scene
    start, target = np.array([s.start_x, s.start_y]), target_xy(s)
    d = target - start
    end = target - d / np.hypot(*d) * APPROACH
    line = [
        Waypoint(start + (end - start) * (k + 1) / segments, f"line {k + 1}")
        for k in range(segments)
    ]
    return sequence(problem, with_approach(s, line), t0, speed_fraction)


def free_corridor(problem: Problem, speed_fraction: float = SPEED_FRACTION) -> Initial | None:
    """Through the scene's widest free corridor (corridor.corridor_path for the closed hand
    plus its margins), heading along each move; None if the scene has no corridor."""
    t0 = time.perf_counter()
    s = problem.scene
    path = corridor.corridor_path(
        s.obstacle_rects(),
        np.array([o.shape == "cylinder" for o in s.obstacles], bool),
        (s.table_width, s.table_depth),
        (s.start_x, s.start_y),
        (s.target_x, s.target_y),
        MIN_GAP / 2,
    )
    if path is None:
        return None
    inner = path[1:-1]
    moves = np.diff(path, axis=0)
    way = [Waypoint(p, f"corridor {k + 1}", ik.heading(*moves[k])) for k, p in enumerate(inner)]
    return sequence(problem, with_approach(s, way), t0, speed_fraction)


def corridor_or_line(problem: Problem, speed_fraction: float = SPEED_FRACTION) -> Initial:
    """The `corridor` method's initialisation: the free corridor, or the straight line in a
    scene that has none."""
    return free_corridor(problem, speed_fraction) or straight_line(
        problem, speed_fraction=speed_fraction
    )


# ---- HLP ------------------------------------------------------------------------------------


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


def _row_of(scene: RobotScene, y: float) -> int:
    return int(np.argmin(np.abs(np.asarray(scene.rows) - y)))


def _row_front(scene: RobotScene, row: int) -> float:
    """y [m] `ENTRY` in front of the nearest face of the row's obstacles."""
    faces = [o.y - o.depth / 2 for o in scene.obstacles if _row_of(scene, o.y) == row]
    return (min(faces) if faces else scene.rows[row]) - ENTRY


def _room(scene: RobotScene, k: int, side: int) -> float:
    """Free space [m] beside obstacle k on `side` (-1 left, +1 right) within its row: to the
    nearest neighbour's face or to the table's edge (less PUSH_EDGE)."""
    o = scene.obstacles[k]
    face = o.x + side * o.width / 2
    limit = scene.table_width / 2 - PUSH_EDGE
    room = limit - side * face
    for j, n in enumerate(scene.obstacles):
        if j == k or abs(n.y - o.y) > (n.depth + o.depth) / 2:
            continue
        gap = side * ((n.x - side * n.width / 2) - face)
        if gap >= 0:
            room = min(room, gap)
    return room


def push(scene: RobotScene, k: int, block: str) -> tuple[int, float]:
    """How the robot pushes obstacle k, which the plan moves to Cd's `block`: (side -1 left /
    +1 right, distance [m]).

    Sideways, so the obstacle leaves the hand's passage where it stood and is not driven
    towards the target: to Cd's side when the block has one (L, R), else away from the
    start-target line. The distance would clear the passage (the obstacle's near face a
    hand's half width plus a margin past its old centre) but stops short of the neighbour
    or the table's edge on that side: a robot that pushes one obstacle into the next jams
    them. The other side is taken when the hand fits beside the obstacle only there, or
    when it has the room to clear the passage and the chosen side has not.
    """
    o = scene.obstacles[k]
    line_x = scene.start_x + (scene.target_x - scene.start_x) * (o.y - scene.start_y) / (
        scene.target_y - scene.start_y
    )
    if "L" in block or "R" in block:
        side = -1 if "L" in block else 1
    else:
        side = 1 if o.x >= line_x else -1
    need = o.width / 2 + HAND_WIDTH / 2 + CORRIDOR_MARGIN

    def distance(s: int) -> float:
        return float(np.clip(_room(scene, k, s) - CORRIDOR_MARGIN, 0.0, need))

    def score(s: int) -> tuple[bool, bool, float]:
        fits_hand = _room(scene, k, -s) >= HAND_WIDTH + PUSH_CLEARANCE
        return fits_hand, distance(s) >= need, distance(s)

    if score(-side) > score(side):
        side = -side
    return side, distance(side)


def opening(scene: RobotScene, k: int, side: int, distance: float) -> float:
    """x [m] of the middle of the opening that pushing obstacle k by `distance` to `side`
    leaves in its row: between its new near face and the neighbour (or the table's edge)
    on the other side."""
    o = scene.obstacles[k]
    near = o.x + side * (distance - o.width / 2)
    far = o.x - side * (o.width / 2 + _room(scene, k, -side))
    return (near + far) / 2


def plan_waypoints(result, scene: RobotScene) -> list[Waypoint]:
    """The plan's keypoints as end-effector waypoints, across the rows heading straight
    ahead (+y).

    A gap: lined up `ENTRY` in front of the row, then its centre. A moved obstacle (`push`):
    lined up in front of its side face, beside the face (PUSH_CLEARANCE off it), pushed
    sideways by the push distance, then through the opening it left. Then the common
    approach to the target.
    """
    names = [o.name for o in scene.obstacles]
    way: list[Waypoint] = []
    for step in result.steps:
        if step.action == "gap":
            x, y = step.end_c[0], step.end_c[1] - FRONT_EDGE_VR
            front = _row_front(scene, _row_of(scene, y))
            way += [
                Waypoint(np.array([x, front]), f"{step.label} entry", 0.0),
                Waypoint(np.array([x, y]), step.label, 0.0),
            ]
        elif step.action == "object":
            k = names.index(step.label)
            o = scene.obstacles[k]
            side, distance = push(scene, k, step.moved_to)
            x = o.x - side * (o.width / 2 + PUSH_CLEARANCE + HAND_WIDTH / 2)
            front = _row_front(scene, _row_of(scene, o.y))
            way += [
                Waypoint(np.array([x, front]), f"push {o.name} entry", 0.0),
                Waypoint(np.array([x, o.y]), f"push {o.name} ({step.moved_to})", 0.0),
                Waypoint(np.array([x + side * distance, o.y]), "pushed", 0.0),
                Waypoint(np.array([opening(scene, k, side, distance), o.y]), "through", 0.0),
            ]
    return with_approach(scene, way)


def hlp(
    problem: Problem, models: Models, quirks: Quirks, speed_fraction: float = SPEED_FRACTION
) -> Initial:
    """HLP's initialisation: the trained planner's plan (gaps narrower than the robot's hand
    closed; a typical arm of the dataset stands in for a person's), its keypoints as
    waypoints (`plan_waypoints`)."""
    t0 = time.perf_counter()
    scene = to_planner(problem.scene)
    lengths, config, joints = arm.typical_start_state(scene.start)
    result = plan(scene, models, lengths, config, joints, quirks, min_gap_width=MIN_GAP)
    return sequence(problem, plan_waypoints(result, problem.scene), t0, speed_fraction)
