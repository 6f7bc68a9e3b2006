"""The display frame and colours that every viewer (rerun, Foxglove) draws the trials in.

The data are in Unity's left-handed frame (x right, y up, z away from the participant).
The viewers show them in a right-handed, z-up frame made by swapping y and z:
display (x, y, z) = Unity (x, z, y). This module is the one place that converts positions,
extents and rotations. Quaternions here are (x, y, z, w), the order rerun and Foxglove use.

Rotations: a Unity Euler triple (rot_x, rot_y, rot_z) [deg] turns about z, then x, then y
of the fixed frame (Unity's `Transform.eulerAngles`): R = Ry(rot_y) Rx(rot_x) Rz(rot_z).
Conjugating by the swap P turns a rotation by a about a Unity axis into one by -a about the
swapped axis, so in the display frame R = Rz(-rot_y) Rx(-rot_x) Ry(-rot_z). A yaw of rot_y
degrees (clockwise seen from above) becomes a turn of -rot_y about display z.
"""

from __future__ import annotations

import numpy as np

COLORS = {
    "table": (150, 120, 90, 255),
    "boundary": (170, 200, 230, 90),
    "start": (80, 200, 80, 255),
    "end": (200, 80, 80, 255),
    "obstacle": (230, 140, 40, 255),
    "target": (60, 120, 230, 255),
    "arm": (240, 240, 240, 255),
    "hand_path": (250, 220, 60, 255),
    "gap": (120, 200, 255, 50),
    "gap_chosen": (60, 230, 90, 150),
    "row": (200, 200, 200, 255),
    "keypoint": (255, 60, 200, 255),
}


def to_display(xyz_unity: np.ndarray) -> np.ndarray:
    """Unity (x, y, z) positions [m], shape (..., 3) -> display (x, z, y)."""
    xyz = np.asarray(xyz_unity, dtype=np.float64)
    return xyz[..., [0, 2, 1]]


def extent_to_display(width: float, height: float, depth: float) -> tuple[float, float, float]:
    """Unity extents (width along x, height along y, depth along z) -> display sizes."""
    return (width, depth, height)


def _axis_quaternions(axis: int, angle_rad: np.ndarray) -> np.ndarray:
    q = np.zeros((*angle_rad.shape, 4))
    q[..., axis] = np.sin(angle_rad / 2)
    q[..., 3] = np.cos(angle_rad / 2)
    return q


def quaternion_product(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Hamilton product p q of (x, y, z, w) quaternions, shape (..., 4)."""
    px, py, pz, pw = np.moveaxis(p, -1, 0)
    qx, qy, qz, qw = np.moveaxis(q, -1, 0)
    return np.stack(
        [
            pw * qx + px * qw + py * qz - pz * qy,
            pw * qy - px * qz + py * qw + pz * qx,
            pw * qz + px * qy - py * qx + pz * qw,
            pw * qw - px * qx - py * qy - pz * qz,
        ],
        axis=-1,
    )


def display_quaternions(euler_deg_unity: np.ndarray) -> np.ndarray:
    """Unity Euler angles (rot_x, rot_y, rot_z) [deg], shape (n, 3) -> display-frame
    orientations as unit quaternions (x, y, z, w), shape (n, 4), with w >= 0."""
    a = -np.radians(np.asarray(euler_deg_unity, dtype=np.float64))
    q = quaternion_product(
        quaternion_product(_axis_quaternions(2, a[:, 1]), _axis_quaternions(0, a[:, 0])),
        _axis_quaternions(1, a[:, 2]),
    )
    return np.where(q[:, 3:] < 0, -q, q)
