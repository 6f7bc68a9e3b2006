"""A robot scene as an optimisation problem: its MuJoCo model, start state, the addresses
that the cost and the outcome read, and the controls of a sequence of control points.

A control sequence is piecewise constant: (points, 9) velocities of the base (x, y, yaw)
and the six arm joints, each held for its number of simulation steps. The hand is closed
while travelling and opens during the last control point (the approach to the target), as
in the lineage's optimisers, then the robot stands still for `SETTLE` seconds before the
final state is read.
"""

from __future__ import annotations

import mujoco
import numpy as np

from pipeline.deploy import ik, world
from pipeline.deploy.scenes import TARGET_HEIGHT, TARGET_RADIUS, RobotScene

SETTLE = 0.2  # s of zero velocity after the last control point, before the final state


def _id(model: mujoco.MjModel, kind: mujoco.mjtObj, name: str) -> int:
    return mujoco.mj_name2id(model, kind, name)


class Problem:
    """A scene's model, its start state and the addresses of what is read from a state."""

    def __init__(self, scene: RobotScene, phys=None):
        self.scene = scene
        self.phys = phys or world.physics(scene)
        self.model = m = self.phys.model.ptr
        self.data = self.phys.data.ptr
        act = mujoco.mjtObj.mjOBJ_ACTUATOR
        self.robot_act = np.array(
            [_id(m, act, n) for n in (*(f"{j}_vel" for j in world.BASE_JOINTS), *world.ARM_JOINTS)]
        )
        self.finger_act = np.array([_id(m, act, n) for n in world.FINGER_JOINTS])
        self.ctrl_lo = m.actuator_ctrlrange[self.robot_act, 0]
        self.ctrl_hi = m.actuator_ctrlrange[self.robot_act, 1]
        names = [o.name for o in scene.obstacles]
        joint, body, geom = (
            mujoco.mjtObj.mjOBJ_JOINT,
            mujoco.mjtObj.mjOBJ_BODY,
            mujoco.mjtObj.mjOBJ_GEOM,
        )
        self.obstacle_qadr = np.array(
            [m.jnt_qposadr[_id(m, joint, f"{n}_free")] for n in names], dtype=int
        )
        self.target_qadr = int(m.jnt_qposadr[_id(m, joint, "target_free")])
        self.object_qadr = np.append(self.obstacle_qadr, self.target_qadr)  # obstacles, target
        self.obstacle_geoms = np.array([_id(m, geom, f"{n}_geom") for n in names], dtype=int)
        self.object_geoms = np.append(self.obstacle_geoms, _id(m, geom, "target_geom"))
        # Footprint half sizes (x, y, z) of every object standing upright [m].
        self.object_half = np.array(
            [[o.width / 2, o.depth / 2, o.height / 2] for o in scene.obstacles]
            + [[TARGET_RADIUS, TARGET_RADIUS, TARGET_HEIGHT / 2]]
        )
        self.site = _id(m, mujoco.mjtObj.mjOBJ_SITE, world.EE_SITE)
        self.grasp_zone = _id(m, geom, world.GRASP_ZONE)
        self.pregrasp_zone = _id(m, geom, world.PREGRASP_ZONE)
        self.pregrasp_mocap = int(m.body_mocapid[_id(m, body, world.PREGRASP_BODY)])
        self.force_adr, self.fixed_adr = world.sensor_addresses(m, scene)
        base = _id(m, body, "base")
        self.robot_geom = m.body_rootid[m.geom_bodyid] == base
        self.spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
        self.state0 = np.zeros(mujoco.mj_stateSize(m, self.spec))
        mujoco.mj_getState(m, self.data, self.state0, self.spec)
        self.scratch = mujoco.MjData(m)
        self.robot_qadr, _ = ik.robot_qpos_indices(m)
        self.qpos0 = self.qpos(self.state0).copy()
        self.robot_q0 = self.qpos0[self.robot_qadr]

    @property
    def settle_steps(self) -> int:
        return round(SETTLE / world.TIMESTEP)

    def qpos(self, states: np.ndarray) -> np.ndarray:
        """qpos from full-physics states (..., nstate): time is first, then qpos."""
        return states[..., 1 : 1 + self.model.nq]

    def controls(self, points: np.ndarray, steps: np.ndarray) -> np.ndarray:
        """(K, points, 9) robot velocities, held for `steps` (points,) simulation steps each
        -> (K, nstep, nu) controls: the hand closing until the last point, then opening."""
        points = np.clip(points, self.ctrl_lo, self.ctrl_hi)
        steps = np.asarray(steps, int)
        moving = int(steps.sum())
        ctrl = np.zeros((len(points), moving + self.settle_steps, self.model.nu))
        ctrl[:, :moving, self.robot_act] = np.repeat(points, steps, axis=1)
        opening = moving - int(steps[-1])
        ctrl[:, :opening, self.finger_act] = world.FINGER_CLOSE
        ctrl[:, opening:, self.finger_act] = -world.FINGER_CLOSE
        return ctrl

    def pinch(self, qpos: np.ndarray) -> np.ndarray:
        """Pinch-site positions (n, 3) of qpos rows (n, nq), by forward kinematics."""
        out = np.zeros((len(qpos), 3))
        for k, q in enumerate(qpos):
            self.scratch.qpos[:] = q
            mujoco.mj_kinematics(self.model, self.scratch)
            out[k] = self.scratch.site_xpos[self.site]
        return out

    def object_positions(self, qpos: np.ndarray) -> np.ndarray:
        """(..., n + 1, 3) positions of the obstacles and the target from qpos (..., nq)."""
        return qpos[..., self.object_qadr[:, None] + np.arange(3)]

    def object_quats(self, qpos: np.ndarray) -> np.ndarray:
        """(..., n + 1, 4) orientations (w, x, y, z) of the obstacles and the target."""
        return qpos[..., self.object_qadr[:, None] + np.arange(3, 7)]
