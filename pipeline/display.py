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


def display_quaternions(euler_deg_unity: np.ndarray) -> np.ndarray:
    """Unity Euler angles (rot_x, rot_y, rot_z) [deg], shape (n, 3) -> display-frame
    orientations as unit quaternions (x, y, z, w), shape (n, 4), with w >= 0.

    The Hamilton product Qz(-rot_y) Qx(-rot_x) Qy(-rot_z) of the three one-axis quaternions,
    written out without the terms that are exact zeros."""
    half = -np.radians(np.asarray(euler_deg_unity, dtype=np.float64)) / 2
    sx, sz, sy = np.sin(half).T  # about display x (rot_x), z (rot_y), y (rot_z)
    cx, cz, cy = np.cos(half).T
    rx, ry, rz, rw = cz * sx, sz * sx, sz * cx, cz * cx  # Qz Qx
    q = np.empty((len(half), 4))
    q[:, 0] = rx * cy - rz * sy
    q[:, 1] = rw * sy + ry * cy
    q[:, 2] = rx * sy + rz * cy
    q[:, 3] = rw * cy - ry * sy
    return np.where(q[:, 3:] < 0, -q, q)
