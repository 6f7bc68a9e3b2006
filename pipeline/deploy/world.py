"""The MuJoCo world of a robot scene, composed with dm_control's MJCF tools.

A table with side and back screens, the obstacles and the target as free bodies with mass
and friction, and dm_control's Kinova Jaco arm with its three-finger hand mounted on an
omnidirectional base (slide x, slide y, hinge yaw), every joint actuated by a velocity
actuator, the arm's bodies gravity-compensated as a real arm's controller does. Implicit-fast
integration at 5 ms (an explicit integrator with stiff velocity actuators diverged here,
sto-notes.md).
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "disable")  # no rendering; avoids glfw looking for X11

import numpy as np
from dm_control import mjcf
from dm_control.entities.manipulators import kinova

from pipeline.deploy.scenes import (
    SCREEN_HEIGHT,
    SCREEN_THICKNESS,
    TARGET_HEIGHT,
    TARGET_RADIUS,
    RobotScene,
)

TIMESTEP = 0.005  # s
BASE_HEIGHT = 0.55  # m, the arm's mount above the floor (its shoulder clears the table top)
BASE_RADIUS = 0.2  # m
BASE_CLEARANCE = 0.02  # m, the base body's gap above the floor
BASE_OFFSET = 0.35  # m, the base stands this far in front of the table's front edge
BASE_JOINTS = ("base_x", "base_y", "base_yaw")
ARM_JOINTS = tuple(f"jaco_arm/joint_{k}" for k in range(1, 7))
ROBOT_JOINTS = (*BASE_JOINTS, *ARM_JOINTS)
EE_SITE = "jaco_arm/jaco_hand/pinchsite"  # the gripper's grasp point
# Base at its origin, arm upright (joints 2 and 3 must lie in [0.82, 5.46] and [0.33, 5.95]).
HOME = np.array([0.0, 0.0, 0.0, 0.0, np.pi, np.pi, 0.0, 0.0, 0.0])
COLOURS = {
    "table": (0.6, 0.45, 0.3, 1),
    "screen": (0.7, 0.8, 0.9, 0.3),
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
    _table(root, scene)
    for o in scene.obstacles:
        body = root.worldbody.add(
            "body", name=o.name, pos=[o.x, o.y, scene.table_height + o.height / 2]
        )
        body.add("freejoint", name=f"{o.name}_free")
        if o.shape == "cylinder":
            body.add(
                "geom",
                name=f"{o.name}_geom",
                type="cylinder",
                size=[o.width / 2, o.height / 2],
                mass=o.mass,
                friction=[o.friction, 0.005, 0.0001],
                rgba=COLOURS["obstacle"],
            )
        else:
            body.add(
                "geom",
                name=f"{o.name}_geom",
                type="box",
                size=[o.width / 2, o.depth / 2, o.height / 2],
                mass=o.mass,
                friction=[o.friction, 0.005, 0.0001],
                rgba=COLOURS["obstacle"],
            )
    target = root.worldbody.add(
        "body",
        name="target",
        pos=[scene.target_x, scene.target_y, scene.table_height + TARGET_HEIGHT / 2],
    )
    target.add("freejoint", name="target_free")
    target.add(
        "geom",
        name="target_geom",
        type="cylinder",
        size=[TARGET_RADIUS, TARGET_HEIGHT / 2],
        mass=0.15,
        rgba=COLOURS["target"],
    )
    _robot(root)
    return root


def _table(root: mjcf.RootElement, scene: RobotScene) -> None:
    w, d, h = scene.table_width, scene.table_depth, scene.table_height
    table = root.worldbody.add("body", name="table", pos=[0, d / 2, h / 2])
    table.add(
        "geom",
        name="table_top",
        type="box",
        size=[w / 2, d / 2, h / 2],
        rgba=COLOURS["table"],
        friction=[0.5, 0.005, 0.0001],
    )
    t, sh = SCREEN_THICKNESS / 2, SCREEN_HEIGHT / 2
    for name, pos, size in (
        ("screen_left", [-w / 2 + t, d / 2, h + sh], [t, d / 2, sh]),
        ("screen_right", [w / 2 - t, d / 2, h + sh], [t, d / 2, sh]),
        ("screen_back", [0, d - t, h + sh], [w / 2, t, sh]),
    ):
        root.worldbody.add(
            "geom", name=name, type="box", pos=pos, size=size, rgba=COLOURS["screen"]
        )


def _robot(root: mjcf.RootElement) -> None:
    base = root.worldbody.add("body", name="base", pos=[0, -BASE_OFFSET, 0])
    for name, kind, axis in (
        ("base_x", "slide", [1, 0, 0]),
        ("base_y", "slide", [0, 1, 0]),
        ("base_yaw", "hinge", [0, 0, 1]),
    ):
        base.add("joint", name=name, type=kind, axis=axis, armature=1)
        root.actuator.add(
            "velocity", name=f"{name}_vel", joint=name, kv=2000, ctrlrange=[-1, 1], ctrllimited=True
        )
    # The body clears the floor: the slides stand for the omnidirectional wheels.
    base.add(
        "geom",
        name="base_geom",
        type="cylinder",
        size=[BASE_RADIUS, (BASE_HEIGHT - BASE_CLEARANCE) / 2],
        pos=[0, 0, (BASE_HEIGHT + BASE_CLEARANCE) / 2],
        mass=30,
        rgba=(0.3, 0.3, 0.3, 1),
    )
    mount = base.add("site", name="arm_mount", pos=[0, 0, BASE_HEIGHT])
    arm, hand = kinova.JacoArm(), kinova.JacoHand()
    for part in (arm, hand):  # the arm's controller compensates gravity, as real arms do
        for body in part.mjcf_model.find_all("body"):
            body.set_attributes(gravcomp=1)
    arm.attach(hand)
    mount.attach(arm.mjcf_model)


def physics(scene: RobotScene) -> mjcf.Physics:
    """A ready-to-step physics of the scene, the robot at HOME."""
    phys = mjcf.Physics.from_mjcf_model(build(scene))
    set_robot(phys, HOME)
    return phys


def set_robot(phys: mjcf.Physics, qpos: np.ndarray) -> None:
    """Put the robot's joints (ROBOT_JOINTS order) at `qpos`, at rest."""
    for name, value in zip(ROBOT_JOINTS, qpos, strict=True):
        phys.named.data.qpos[name] = value
        phys.named.data.qvel[name] = 0.0
    phys.forward()


def object_positions(phys: mjcf.Physics, scene: RobotScene) -> dict[str, np.ndarray]:
    """World position (3,) of every obstacle and the target [m]."""
    names = [o.name for o in scene.obstacles] + ["target"]
    return {n: np.array(phys.named.data.xpos[n]) for n in names}
