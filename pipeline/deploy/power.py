"""Checks that the robot evaluator can tell planners apart (the `power` section of
reports/robot.json, and tests).

- `detection_cases`: success detection on hand-set final states whose verdict is known.
- the immovable line (`immovable`, `on_line`; the check `immovable_line` of tasks.py): with
  the obstacles on the straight line made immovable, the straight line must never succeed
  (it can only succeed by pushing through).
- the free corridor (the check `free_corridor` of tasks.py): the corridor's sequence, not
  optimised, must reach strict success in more than CORRIDOR_MIN of the scenes that have one.
- The floor, the straight line without optimisation on Generalisation I, comes from the
  sweep's `line` runs: at most FLOOR_MAX strict successes.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

from pipeline.deploy import ik, init, outcome, world
from pipeline.deploy.problem import Problem
from pipeline.deploy.scenes import HAND_WIDTH, Obstacle, RobotScene

IMMOVABLE_MASS = 1000.0  # kg: 2,900 N to slide at mu 0.3, beyond the base's 150 N
FLOOR_MAX = 0.30  # the straight line may reach strict success in at most this share (Gen I)
CORRIDOR_MIN = 0.5  # a free corridor must give strict success in more than this share


def _quat_about(axis, angle: float) -> np.ndarray:
    q = np.zeros(4)
    mujoco.mju_axisAngle2Quat(q, np.asarray(axis, float), angle)
    return q


def grasp_state(problem: Problem) -> np.ndarray:
    """A final qpos with the open hand at the pre-grasp pose of the upright target."""
    s = problem.scene
    q = problem.qpos0.copy()
    target = q[problem.target_qadr : problem.target_qadr + 3]
    pinch = target.copy()
    pinch[2] = s.table_height + init.GRASP_HEIGHT
    yaw = ik.heading(s.target_x - s.start_x, s.target_y - s.start_y)
    reach = ik.solve(problem.model, problem.data, pinch, ik.grasp_rotation(yaw))
    q[problem.robot_qadr] = reach.qpos
    m = problem.model
    for name in world.FINGER_JOINTS:  # open
        j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
        q[m.jnt_qposadr[j]] = m.jnt_range[j, 0]
    return q


def detection_scene() -> RobotScene:
    """The VR table, the target on its centre line and one box far to its side: a scene
    where each hand-set state below has one known verdict."""
    box = Obstacle("box", "box", 0.25, 0.2, 0.1, 0.06)
    return RobotScene(
        name="detection",
        condition="power",
        table_width=0.74,
        table_depth=0.6,
        table_height=0.73,
        rows=(0.245, 0.405),
        obstacles=(box,),
        target_x=0.0,
        target_y=0.5,
        start_x=0.0,
        start_y=0.0,
        start_yaw=0.0,
    )


def detection_cases() -> list[dict]:
    """Hand-set final states of `detection_scene` and the verdicts they must get: (case,
    expected and observed success and strict success)."""
    problem, _ = init.start_problem(detection_scene())
    s = problem.scene
    base = grasp_state(problem)
    a, t = problem.obstacle_qadr[0], problem.target_qadr
    o = s.obstacles[0]
    lying = _quat_about([1, 0, 0], np.pi / 2)
    cases = {}
    cases["target in the open hand, all upright"] = (base, True, True)
    home = problem.qpos0.copy()
    cases["robot at its start"] = (home, False, False)
    q = base.copy()
    q[a + 2] = s.table_height + o.depth / 2
    q[a + 3 : a + 7] = lying
    cases["an obstacle toppled where it stood"] = (q, True, False)
    q = base.copy()
    problem.scratch.qpos[:] = base
    mujoco.mj_kinematics(problem.model, problem.scratch)
    zone = problem.scratch.geom_xpos[problem.grasp_zone].copy()
    q[a : a + 3] = [zone[0], zone[1], s.table_height + o.depth / 2]
    q[a + 3 : a + 7] = lying
    cases["a toppled obstacle between the fingers"] = (q, True, False)
    q = base.copy()
    q[a] = s.table_width / 2 - 0.5 * o.width / 2
    cases["an obstacle over the table's edge"] = (q, True, False)
    q = base.copy()
    q[a : a + 3] = [s.table_width / 2 + 0.2, 0.3, 0.1]
    cases["an obstacle fallen off the table"] = (q, False, False)
    q = base.copy()
    q[t + 2] = s.table_height + 0.031
    q[t + 3 : t + 7] = _quat_about([1, 0, 0], np.pi / 2)
    cases["the target knocked over in the hand"] = (q, True, False)
    out = []
    for name, (qpos, want, want_strict) in cases.items():
        verdict = outcome.assess(problem, qpos)
        out.append(
            {
                "case": name,
                "success_expected": want,
                "success": verdict.success,
                "strict_expected": want_strict,
                "strict_success": verdict.strict_success,
                "intruders": verdict.intruders,
                "toppled": verdict.toppled,
                "boundary": verdict.boundary,
                "dropped": verdict.dropped,
                "target_toppled": verdict.target_toppled,
            }
        )
    return out


def on_line(scene: RobotScene) -> np.ndarray:
    """(n,) bool: obstacles whose footprint meets the hand's band (HAND_WIDTH wide) along
    the straight line from the start to the target."""
    a = np.array([scene.start_x, scene.start_y])
    b = np.array([scene.target_x, scene.target_y])
    d = (b - a) / np.hypot(*(b - a))
    out = []
    for o in scene.obstacles:
        corners = np.array(
            [[o.x + sx * o.width / 2, o.y + sy * o.depth / 2] for sx in (-1, 1) for sy in (-1, 1)]
        )
        along = (corners - a) @ d
        across = (corners - a) @ np.array([-d[1], d[0]])
        hits = (across.max() >= -HAND_WIDTH / 2) and (across.min() <= HAND_WIDTH / 2)
        out.append(bool(hits and along.max() >= 0 and along.min() <= np.hypot(*(b - a))))
    return np.array(out, bool)


def immovable(scene: RobotScene, which: np.ndarray) -> RobotScene:
    """The scene with the obstacles `which` made immovable (IMMOVABLE_MASS)."""
    obstacles = tuple(
        dataclasses.replace(o, mass=IMMOVABLE_MASS) if w else o
        for o, w in zip(scene.obstacles, which, strict=True)
    )
    return dataclasses.replace(scene, obstacles=obstacles)
