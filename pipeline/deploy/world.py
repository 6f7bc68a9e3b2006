"""The MuJoCo world of a robot scene, composed with dm_control's MJCF tools.

A table without screens (objects can fall off any edge), the obstacles and the target as free
bodies with mass, friction and free-joint damping, and dm_control's Kinova Jaco arm with its
three-finger hand on an omnidirectional base (slide x, slide y, hinge yaw). Every joint has a
velocity actuator with a force limit: the base's below what it takes to shove a heavy
object, the arm's the Jaco's own (30.5 / 6.8 N m). The arm's bodies are gravity-compensated
as a real arm's controller does. Implicit-fast integration (an explicit integrator with stiff
velocity actuators diverged here, docs/robot.md).

Sensors that the optimiser's cost and the outcome read along a trajectory: the net contact
force of the robot on each obstacle and on the target, and whether the robot touches a fixed
part (the table, the floor). Two geoms that never collide mark the grasp: `grasp_zone`, the
space between the open fingers (fixed to the hand), and `pregrasp_zone`, the pre-grasp
region (a vertical cylinder on a mocap body that the outcome check moves to the pinch site).
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "disable")  # no rendering; avoids glfw looking for X11

import mujoco
import numpy as np
from dm_control import mjcf
from dm_control.entities.manipulators import kinova

from pipeline.deploy.scenes import (
    TARGET_FRICTION,
    TARGET_HEIGHT,
    TARGET_MASS,
    TARGET_RADIUS,
    RobotScene,
)

TIMESTEP = 0.005  # s
# MuJoCo's sleeping: a tree at rest (an obstacle standing on the table) is skipped by
# collision and the solver until something awake touches it. About 2x fewer CPU seconds a
# step, the strict outcomes of the straight line unchanged on 30 scenes (docs/decisions.md).
SLEEP = True
BASE_HEIGHT = 0.85  # m, the arm's mount: 12 cm above the table top, its shoulder 39 cm
BASE_RADIUS = 0.2  # m
BASE_TOP = 0.62  # m: the base body rolls under the table top; a column carries the mount
COLUMN_RADIUS = 0.06  # m
BASE_REACH_X = 0.1  # m, the base's sideways travel (its body clears the table's front legs)
BASE_CLEARANCE = 0.02  # m, the base body's gap above the floor
TABLE_TOP = 0.04  # m, the table top's thickness; four legs of LEG x LEG carry it
LEG = 0.04  # m
BASE_OFFSET = 0.35  # m, the base stands this far in front of the table's front edge
BASE_SPEED = 0.25  # m/s, the base's velocity range (a Ridgeback's top speed is 1.1 m/s)
BASE_YAW_RATE = 0.5  # rad/s
BASE_FORCE = 150.0  # N per slide: pushes a few kilograms, not 1,000 kg (2,900 N at mu 0.3)
BASE_TORQUE = 50.0  # N m about z
TABLE_FRICTION = 0.3  # sliding; MuJoCo takes the larger of two geoms' frictions
FREE_DAMPING = 0.5  # the obstacles' and target's free-joint damping (the lineage's scenes)
FINGER_CLOSE = 5.0  # rad/s, the finger actuators' command that closes (negative opens)
FINGER_CLOSED = 1.35  # rad, the finger joints' closed limit
BASE_JOINTS = ("base_x", "base_y", "base_yaw")
ARM_JOINTS = tuple(f"jaco_arm/joint_{k}" for k in range(1, 7))
FINGER_JOINTS = tuple(f"jaco_arm/jaco_hand/finger_{k}" for k in range(1, 4))
ROBOT_JOINTS = (*BASE_JOINTS, *ARM_JOINTS)
EE_SITE = "jaco_arm/jaco_hand/pinchsite"  # the gripper's grasp point
GRASP_ZONE = "jaco_arm/jaco_hand/grasp_zone"
PREGRASP_ZONE = "pregrasp_zone"
PREGRASP_BODY = "pregrasp"
# Base at its origin, arm upright (joints 2 and 3 must lie in [0.82, 5.46] and [0.33, 5.95]).
HOME = np.array([0.0, 0.0, 0.0, 0.0, np.pi, np.pi, 0.0, 0.0, 0.0])
# The success region (the paper's pre-grasp region): target centre to pinch site.
PREGRASP_RADIUS = 0.04  # m, horizontal
PREGRASP_HEIGHT = 0.05  # m, vertical
# The space between the open fingers in the pinch site's frame (x across the fingers, y up
# in a side grasp, z along them), from the hand's meshes: fingertips at x = +-0.062 m when
# open, the fingers' bases 7.8 cm behind the pinch site.
GRASP_ZONE_HALF = (0.05, 0.025, 0.035)  # m
GRASP_ZONE_CENTRE_Z = -0.035  # m, behind the pinch site towards the palm
COLOURS = {
    "table": (0.6, 0.45, 0.3, 1),
    "obstacle": (0.9, 0.55, 0.15, 1),
    "target": (0.25, 0.45, 0.9, 1),
}


def build(scene: RobotScene) -> mjcf.RootElement:
    """The MJCF model of `scene` (table front edge at y = 0, robot base in front of it)."""
    root = mjcf.RootElement(model=scene.name)
    root.option.timestep = TIMESTEP
    root.option.integrator = "implicitfast"
    root.worldbody.add("light", pos=[0, 0.3, 2.0], dir=[0, 0, -1])
    root.worldbody.add("geom", name="floor", type="plane", size=[3, 3, 0.1])
    w, d, h = scene.table_width, scene.table_depth, scene.table_height
    table = root.worldbody.add("body", name="table", pos=[0, d / 2, 0])
    table.add(
        "geom",
        name="table_top",
        type="box",
        size=[w / 2, d / 2, TABLE_TOP / 2],
        pos=[0, 0, h - TABLE_TOP / 2],
        rgba=COLOURS["table"],
        friction=[TABLE_FRICTION, 0.005, 0.0001],
    )
    for k, (sx, sy) in enumerate(((-1, -1), (1, -1), (-1, 1), (1, 1))):
        table.add(
            "geom",
            name=f"table_leg_{k}",
            type="box",
            size=[LEG / 2, LEG / 2, (h - TABLE_TOP) / 2],
            pos=[sx * (w - LEG) / 2, sy * (d - LEG) / 2, (h - TABLE_TOP) / 2],
            rgba=COLOURS["table"],
        )
    for o in scene.obstacles:
        body = root.worldbody.add("body", name=o.name, pos=[o.x, o.y, h + o.height / 2])
        body.add("joint", name=f"{o.name}_free", type="free", damping=FREE_DAMPING)
        shape = (
            {"type": "cylinder", "size": [o.width / 2, o.height / 2]}
            if o.shape == "cylinder"
            else {"type": "box", "size": [o.width / 2, o.depth / 2, o.height / 2]}
        )
        body.add(
            "geom",
            name=f"{o.name}_geom",
            mass=o.mass,
            friction=[o.friction, 0.005, 0.0001],
            rgba=COLOURS["obstacle"],
            **shape,
        )
    target = root.worldbody.add(
        "body", name="target", pos=[scene.target_x, scene.target_y, h + TARGET_HEIGHT / 2]
    )
    target.add("joint", name="target_free", type="free", damping=FREE_DAMPING)
    target.add(
        "geom",
        name="target_geom",
        type="cylinder",
        size=[TARGET_RADIUS, TARGET_HEIGHT / 2],
        mass=TARGET_MASS,
        friction=[TARGET_FRICTION, 0.005, 0.0001],
        rgba=COLOURS["target"],
    )
    zone = root.worldbody.add("body", name=PREGRASP_BODY, mocap=True, pos=[0, 0, -1])
    zone.add(
        "geom",
        name=PREGRASP_ZONE,
        type="cylinder",
        size=[PREGRASP_RADIUS, PREGRASP_HEIGHT],
        contype=0,
        conaffinity=0,
        group=5,
        rgba=(0, 1, 0, 0.1),
    )
    _robot(root)
    _sensors(root, scene)
    return root


def _robot(root: mjcf.RootElement) -> None:
    base = root.worldbody.add("body", name="base", pos=[0, -BASE_OFFSET, 0])
    limits = {"base_x": (BASE_SPEED, BASE_FORCE), "base_y": (BASE_SPEED, BASE_FORCE)}
    limits["base_yaw"] = (BASE_YAW_RATE, BASE_TORQUE)
    # The base stays clear of the table's legs, its column behind the table's front edge.
    ranges = {
        "base_x": {"range": [-BASE_REACH_X, BASE_REACH_X], "limited": True},
        "base_y": {"range": [-0.3, BASE_OFFSET - COLUMN_RADIUS - 0.02], "limited": True},
    }
    for name, kind, axis in (
        ("base_x", "slide", [1, 0, 0]),
        ("base_y", "slide", [0, 1, 0]),
        ("base_yaw", "hinge", [0, 0, 1]),
    ):
        speed, force = limits[name]
        base.add("joint", name=name, type=kind, axis=axis, armature=1, **ranges.get(name, {}))
        root.actuator.add(
            "velocity",
            name=f"{name}_vel",
            joint=name,
            kv=2000,
            ctrlrange=[-speed, speed],
            ctrllimited=True,
            forcerange=[-force, force],
            forcelimited=True,
        )
    # The body clears the floor (the slides stand for the omnidirectional wheels) and rolls
    # under the table top; the column that carries the arm stops at the table's edge.
    base.add(
        "geom",
        name="base_geom",
        type="cylinder",
        size=[BASE_RADIUS, (BASE_TOP - BASE_CLEARANCE) / 2],
        pos=[0, 0, (BASE_TOP + BASE_CLEARANCE) / 2],
        mass=30,
        rgba=(0.3, 0.3, 0.3, 1),
    )
    base.add(
        "geom",
        name="base_column",
        type="cylinder",
        size=[COLUMN_RADIUS, (BASE_HEIGHT - BASE_TOP) / 2],
        pos=[0, 0, (BASE_HEIGHT + BASE_TOP) / 2],
        mass=5,
        rgba=(0.3, 0.3, 0.3, 1),
    )
    mount = base.add("site", name="arm_mount", pos=[0, 0, BASE_HEIGHT])
    arm, hand = kinova.JacoArm(), kinova.JacoHand()
    for part in (arm, hand):  # the arm's controller compensates gravity, as real arms do
        for body in part.mjcf_model.find_all("body"):
            body.set_attributes(gravcomp=1)
    _grasp_zone(hand)
    arm.attach(hand)
    mount.attach(arm.mjcf_model)


def _grasp_zone(hand) -> None:
    """The space between the open fingers, a box fixed in the pinch site's frame."""
    site = hand.mjcf_model.find("site", "pinchsite")
    rotation = np.zeros(9)
    mujoco.mju_quat2Mat(rotation, np.asarray(site.quat, float))
    offset = rotation.reshape(3, 3) @ np.array([0.0, 0.0, GRASP_ZONE_CENTRE_Z])
    site.parent.add(
        "geom",
        name="grasp_zone",
        type="box",
        size=list(GRASP_ZONE_HALF),
        pos=list(np.asarray(site.pos, float) + offset),
        quat=list(site.quat),
        contype=0,
        conaffinity=0,
        mass=0,
        group=5,
        rgba=(0, 1, 0, 0.1),
    )


def _sensors(root: mjcf.RootElement, scene: RobotScene) -> None:
    """Contact sensors (see `sensor_addresses`): the robot's net contact force on every
    obstacle and on the target (3 values each, world frame [N]), and its contacts with the
    fixed parts, the table and the floor (1 value each)."""
    for name in [o.name for o in scene.obstacles] + ["target"]:
        root.sensor.add(
            "contact",
            name=f"force_{name}",
            subtree1="base",
            body2=name,
            data="force",
            reduce="netforce",
            num=1,
        )
    root.sensor.add(
        "contact", name="robot_table", subtree1="base", body2="table", data="found", num=1
    )
    root.sensor.add(
        "contact", name="robot_floor", subtree1="base", geom2="floor", data="found", num=1
    )


def sensor_addresses(model: mujoco.MjModel, scene: RobotScene) -> tuple[np.ndarray, np.ndarray]:
    """Where `_sensors`' values sit in `sensordata`: (objects (n + 1, 3), obstacles then the
    target, each row its 3 force components; the fixed parts' contact counts (2,), the table
    then the floor)."""

    def adr(name: str) -> int:
        return int(model.sensor_adr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, name)])

    names = [o.name for o in scene.obstacles] + ["target"]
    forces = np.array([adr(f"force_{n}") + np.arange(3) for n in names])
    return forces, np.array([adr("robot_table"), adr("robot_floor")])


def physics(scene: RobotScene) -> mjcf.Physics:
    """A ready-to-step physics of the scene, the robot at HOME with its hand closed, with
    MuJoCo's sleeping on (`SLEEP`)."""
    phys = mjcf.Physics.from_mjcf_model(build(scene))
    if SLEEP:
        phys.model.ptr.opt.enableflags |= int(mujoco.mjtEnableBit.mjENBL_SLEEP)
    set_robot(phys, HOME)
    return phys


def set_robot(phys: mjcf.Physics, qpos: np.ndarray) -> None:
    """Put the robot's joints (ROBOT_JOINTS order) at `qpos`, at rest, the hand closed."""
    for name, value in zip(ROBOT_JOINTS, qpos, strict=True):
        phys.named.data.qpos[name] = value
        phys.named.data.qvel[name] = 0.0
    for name in FINGER_JOINTS:
        phys.named.data.qpos[name] = FINGER_CLOSED
        phys.named.data.qvel[name] = 0.0
    phys.forward()


def object_positions(phys: mjcf.Physics, scene: RobotScene) -> dict[str, np.ndarray]:
    """World position (3,) of every obstacle and the target [m]."""
    names = [o.name for o in scene.obstacles] + ["target"]
    return {n: np.array(phys.named.data.xpos[n]) for n in names}
