"""Success detection: what a final state says about a run, on the objects' true poses.

- `success`, the paper's: the target's centre within the pre-grasp region of the pinch site
  (`world.PREGRASP_RADIUS` horizontally, `world.PREGRASP_HEIGHT` vertically) and no object
  off the table.
- `strict_success`: the paper's success, and none of the VR task's own failures:
  no other object inside the pre-grasp region or between the fingers (TargetObstacleCollision),
  no obstacle toppled and the target upright (KnockedOverObstacle), no object driven over the
  table's edge (HitBoundary: the VR table had screens; this one has none, so its boundary is
  the edge itself).
- `clean_success` (the headline): strict success, and along the whole run the robot never
  touched the table or the floor (the lineage's static collision) and never pushed an object
  with `FORCE_LIMIT` or more (the lineage's force threshold, where its cost starts to price a
  contact).

Objects are tested with their geometry at its final pose (MuJoCo's `mj_geomDistance` against
the zones of `world`), so a toppled box lying between the fingers is found.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

from pipeline.deploy import world
from pipeline.deploy.problem import Problem

TOPPLE_TILT = np.pi / 4  # rad: an object leaning more than this has fallen over
DROP_MARGIN = 0.05  # m: an object this far below the table top has fallen off
NEAR_HAND = 0.03  # m: an obstacle this close to the space between the fingers is "at the hand"
FORCE_LIMIT = 60.0  # N: the lineage's high-force threshold (hitl_trajopt prices 50 x F above it)
SUCCESS, STRICT, CLEAN = 1, 2, 4  # the verdicts as bits of one flag (histories, records)


@dataclasses.dataclass(frozen=True)
class Outcome:
    """The verdict on one final state.

    Attributes:
        error_horizontal_m, error_vertical_m: pinch site to the target's centre [m].
        dropped: objects (obstacles and target) off the table; boundary: objects hanging over
            its edge, not fallen; toppled: obstacles leaning over TOPPLE_TILT; intruders:
            obstacles inside the pre-grasp region or between the fingers; near_hand:
            obstacles within NEAR_HAND of the space between the fingers.
        fixed_contact: the robot touched the table or the floor at some step of the run;
        max_force_n: the largest net contact force of the robot on one object [N] over the
            run (both 0 / False for a final state judged alone).
    """

    in_region: bool
    error_horizontal_m: float
    error_vertical_m: float
    dropped: int
    boundary: int
    toppled: int
    target_toppled: bool
    intruders: int
    near_hand: int
    pinch: tuple[float, float, float]  # the pinch site [m]
    fixed_contact: bool = False
    max_force_n: float = 0.0

    @property
    def success(self) -> bool:
        return self.in_region and self.dropped == 0

    @property
    def strict_success(self) -> bool:
        return (
            self.success
            and self.intruders == 0
            and self.toppled == 0
            and not self.target_toppled
            and self.boundary == 0
        )

    @property
    def clean_success(self) -> bool:
        return self.strict_success and not self.fixed_contact and self.max_force_n < FORCE_LIMIT

    @property
    def flags(self) -> int:
        """The three verdicts as bits (SUCCESS | STRICT | CLEAN)."""
        return SUCCESS * self.success + STRICT * self.strict_success + CLEAN * self.clean_success


def upright(quats: np.ndarray) -> np.ndarray:
    """cos of the tilt of each body's z axis from world z, for quaternions (..., 4) wxyz."""
    return 1 - 2 * (quats[..., 1] ** 2 + quats[..., 2] ** 2)


def off_table(problem: Problem, positions: np.ndarray) -> np.ndarray:
    """(..., n + 1) bool: an object's centre (..., n + 1, 3) off the table top's extent or
    fallen below it."""
    s = problem.scene
    return (
        (positions[..., 2] < s.table_height - DROP_MARGIN)
        | (np.abs(positions[..., 0]) > s.table_width / 2)
        | (positions[..., 1] < 0)
        | (positions[..., 1] > s.table_depth)
    )


def _world_half_extent(problem: Problem, data: mujoco.MjData) -> np.ndarray:
    """(n + 1, 2) planar half extents [m] of every object's bounding box at its pose."""
    rot = data.geom_xmat[problem.object_geoms].reshape(-1, 3, 3)
    return np.einsum("nij,nj->ni", np.abs(rot), problem.object_half)[:, :2]


def _overlapping(problem: Problem, data: mujoco.MjData, zone: int, margin: float) -> np.ndarray:
    """(n,) bool: obstacle geoms within `margin` [m] of the `zone` geom (negative: inside)."""
    return np.array(
        [
            mujoco.mj_geomDistance(problem.model, data, zone, int(g), margin + 0.01, None) < margin
            for g in problem.obstacle_geoms
        ],
        bool,
    )


def contact_forces(problem: Problem, sensors: np.ndarray) -> np.ndarray:
    """(..., n + 1) the robot's net contact force [N] on each obstacle and the target, from
    sensor data (..., nsensordata)."""
    return np.linalg.norm(sensors[..., problem.force_adr], axis=-1)


def fixed_contacts(problem: Problem, sensors: np.ndarray) -> np.ndarray:
    """(...,) bool: the robot touches the table or the floor, from sensor data
    (..., nsensordata)."""
    return (sensors[..., problem.fixed_adr] > 0).any(axis=-1)


def assess(
    problem: Problem, qpos: np.ndarray, fixed_contact: bool = False, max_force_n: float = 0.0
) -> Outcome:
    """The Outcome of a final state `qpos` (nq,), with what the run did on its way
    (`fixed_contact`, `max_force_n` [N])."""
    m, d = problem.model, problem.scratch
    d.qpos[:] = qpos
    mujoco.mj_kinematics(m, d)
    pinch = d.site_xpos[problem.site].copy()
    d.mocap_pos[problem.pregrasp_mocap] = pinch
    d.mocap_quat[problem.pregrasp_mocap] = (1, 0, 0, 0)
    mujoco.mj_kinematics(m, d)
    positions = problem.object_positions(qpos)
    gap = pinch - positions[-1]
    horizontal, vertical = float(np.hypot(gap[0], gap[1])), float(abs(gap[2]))
    fallen = off_table(problem, positions)
    s = problem.scene
    half = _world_half_extent(problem, d)
    over = (
        (np.abs(positions[:, 0]) + half[:, 0] > s.table_width / 2)
        | (positions[:, 1] - half[:, 1] < 0)
        | (positions[:, 1] + half[:, 1] > s.table_depth)
    ) & ~fallen
    tilt_ok = upright(problem.object_quats(qpos)) >= np.cos(TOPPLE_TILT)
    inside = _overlapping(problem, d, problem.grasp_zone, 0.0) | _overlapping(
        problem, d, problem.pregrasp_zone, 0.0
    )
    near = _overlapping(problem, d, problem.grasp_zone, NEAR_HAND)
    return Outcome(
        in_region=horizontal <= world.PREGRASP_RADIUS and vertical <= world.PREGRASP_HEIGHT,
        error_horizontal_m=horizontal,
        error_vertical_m=vertical,
        dropped=int(fallen.sum()),
        boundary=int(over.sum()),
        toppled=int((~tilt_ok[:-1]).sum()),
        target_toppled=bool(~tilt_ok[-1]),
        intruders=int(inside.sum()),
        near_hand=int(near.sum()),
        pinch=tuple(float(v) for v in pinch),
        fixed_contact=bool(fixed_contact),
        max_force_n=float(max_force_n),
    )
