"""Inverse kinematics of the mobile Jaco: an end-effector pose to base and arm joints.

Damped least squares on the pinch site's position and orientation error, over the base
(x, y, yaw) and the six arm joints, with joint limits respected. Works on a scratch copy of
the physics state (kinematics only), so it never disturbs a simulation.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

from pipeline.deploy.world import EE_SITE, ROBOT_JOINTS

BASE_WEIGHT = 3.0  # a base joint's motion against an arm joint's, in the weighted IK


@dataclasses.dataclass(frozen=True)
class IkResult:
    qpos: np.ndarray  # (9,) base x [m], y [m], yaw [rad], arm joints [rad]
    position_error: float  # m
    orientation_error: float  # rad
    iterations: int
    converged: bool


def robot_qpos_indices(model: mujoco.MjModel) -> tuple[np.ndarray, np.ndarray]:
    """qpos and dof addresses of ROBOT_JOINTS (all are 1-dof joints)."""
    ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in ROBOT_JOINTS]
    return model.jnt_qposadr[ids], model.jnt_dofadr[ids]


def grasp_rotation(yaw: float, pitch: float = 0.0) -> np.ndarray:
    """The pinch site's rotation (3, 3) for a side grasp of an upright cylinder.

    The fingers point along the heading `yaw` [rad] (0: +y, positive turns towards -x),
    tilted `pitch` [rad] below the horizontal, and close horizontally. (At HOME the site's
    z axis runs along the fingers and its x axis along their closing direction.)
    """
    c, s = np.cos(yaw), np.sin(yaw)
    forward, up = np.array([-s, c, 0.0]), np.array([0.0, 0.0, 1.0])
    fingers = np.cos(pitch) * forward - np.sin(pitch) * up
    return np.column_stack([(-c, -s, 0.0), np.cross(fingers, (-c, -s, 0.0)), fingers])


def heading(dx: float, dy: float) -> float:
    """The heading [rad] of a planar direction (dx, dy), in `grasp_rotation`'s convention."""
    return float(np.arctan2(-dx, dy))


def site_pose(model: mujoco.MjModel, data: mujoco.MjData, site: str = EE_SITE):
    """(position (3,), rotation (3, 3)) of a site after forward kinematics."""
    sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, site)
    return data.site_xpos[sid].copy(), data.site_xmat[sid].reshape(3, 3).copy()


def _orientation_error(target: np.ndarray, current: np.ndarray) -> np.ndarray:
    """Axis-angle vector (world frame) rotating `current` onto `target`."""
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, (target @ current.T).ravel())
    err = np.zeros(3)
    mujoco.mju_quat2Vel(err, quat, 1.0)
    return err


def solve(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    position,
    rotation=None,
    q0: np.ndarray | None = None,
    iterations: int = 500,
    damping: float = 1e-2,
    tol_position: float = 1e-3,
    tol_orientation: float = 1e-2,
    base_weight: float = BASE_WEIGHT,
) -> IkResult:
    """Joints that put the end-effector at `position` [m] (and `rotation` (3, 3) if given).

    Weighted damped least squares: a base joint's motion costs `base_weight` times an arm
    joint's, so the arm reaches and the base follows only as far as it must, as a mobile
    manipulator's operator would drive it.

    Args:
        data: a state whose free bodies (objects) are left as they are; only the robot's
            joints are changed, on a copy.
        q0: start configuration (default: the robot's joints in `data`).
    """
    scratch = mujoco.MjData(model)
    scratch.qpos[:] = data.qpos
    qadr, dadr = robot_qpos_indices(model)
    if q0 is not None:
        scratch.qpos[qadr] = q0
    ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in ROBOT_JOINTS]
    limited = model.jnt_limited[ids].astype(bool)
    lo, hi = model.jnt_range[ids, 0], model.jnt_range[ids, 1]
    sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, EE_SITE)
    inv_weight = np.where(np.arange(len(ids)) < 3, 1.0 / base_weight, 1.0)
    jacp, jacr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
    target = np.asarray(position, float)
    err_p, err_r = np.inf, 0.0
    for it in range(1, iterations + 1):
        mujoco.mj_kinematics(model, scratch)
        mujoco.mj_comPos(model, scratch)
        p, r = site_pose(model, scratch)
        e = [target - p]
        if rotation is not None:
            e.append(_orientation_error(np.asarray(rotation, float), r))
        e = np.concatenate(e)
        err_p = float(np.linalg.norm(e[:3]))
        err_r = float(np.linalg.norm(e[3:])) if rotation is not None else 0.0
        if err_p < tol_position and err_r < tol_orientation:
            return IkResult(scratch.qpos[qadr].copy(), err_p, err_r, it, True)
        mujoco.mj_jacSite(model, scratch, jacp, jacr, sid)
        jac = jacp[:, dadr] if rotation is None else np.vstack([jacp, jacr])[:, dadr]
        jw = jac * inv_weight  # J W^-1
        dq = inv_weight * (jac.T @ np.linalg.solve(jw @ jac.T + damping**2 * np.eye(len(e)), e))
        dq *= min(1.0, 0.2 / max(np.abs(dq).max(), 1e-12))  # at most 0.2 per step
        q = scratch.qpos[qadr] + dq
        q[limited] = np.clip(q[limited], lo[limited], hi[limited])
        scratch.qpos[qadr] = q
    return IkResult(scratch.qpos[qadr].copy(), err_p, err_r, iterations, False)
