"""Robot scenes as data: a table with screens, obstacles in two rows, a target, a start pose.

MuJoCo world frame: x to the robot's right, y away from the robot (the dataset's Unity z),
z up; metres, radians. A scene is plain data (`to_dict` / `from_dict`, JSON-friendly) made by
seeded generators:

- Generalisation I: the VR trials' two-row structure (three obstacles a row) with the table
  and object sizes varied; start and target aligned on the table's centre line.
- Generalisation II: 5, 7 or 9 boxes and cylinders in two jittered rows, the start sampled
  along the front edge with a random end-effector heading, the target off the centre line.
"""

from __future__ import annotations

import dataclasses

import numpy as np

OBJECT_HEIGHT = 0.12  # m, as in the VR trials
TARGET_RADIUS, TARGET_HEIGHT = 0.025, 0.085  # m, the VR can
GRASP_HEIGHT = 0.07  # m above the table top: the gripper's pinch site while reaching
SCREEN_THICKNESS, SCREEN_HEIGHT = 0.02, 0.13  # m
CLEARANCE = 0.01  # m, minimum free space between neighbours in a row


@dataclasses.dataclass(frozen=True)
class Obstacle:
    """A free-moving obstacle standing on the table.

    Attributes:
        shape: 'box' (width along x, depth along y) or 'cylinder' (width = depth = diameter).
        x, y: centre [m]; width, depth, height [m]; mass [kg]; friction (sliding, MuJoCo).
    """

    name: str
    shape: str
    x: float
    y: float
    width: float
    depth: float
    height: float = OBJECT_HEIGHT
    mass: float = 0.2
    friction: float = 0.6


@dataclasses.dataclass(frozen=True)
class RobotScene:
    """One robot trial.

    Attributes:
        table_width, table_depth: table top extent [m]; its front edge is at y = 0 and its
            centre line at x = 0; table_height: top surface height [m].
        rows: the two row depths [m] (y).
        target_x, target_y: the target cylinder's centre [m].
        start_x, start_y, start_yaw: the end-effector's start position above the table's front
            edge [m] and heading about z [rad] (0: pointing along +y).
    """

    name: str
    condition: str
    table_width: float
    table_depth: float
    table_height: float
    rows: tuple[float, float]
    obstacles: tuple[Obstacle, ...]
    target_x: float
    target_y: float
    start_x: float
    start_y: float
    start_yaw: float

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["rows"] = list(self.rows)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> RobotScene:
        d = dict(d)
        d["rows"] = tuple(d["rows"])
        d["obstacles"] = tuple(Obstacle(**o) for o in d["obstacles"])
        return cls(**d)

    def obstacle_rects(self) -> np.ndarray:
        """(n, 4) C rectangles (x, y, width, depth) of the obstacles' footprints [m]."""
        return np.array([[o.x, o.y, o.width, o.depth] for o in self.obstacles]).reshape(-1, 4)


def _place_row(rng, widths: np.ndarray, left: float, right: float):
    """x centres of obstacles of the given widths, left to right, non-overlapping, inside
    [left, right] with CLEARANCE between neighbours and to the edges."""
    free = (right - left) - widths.sum() - CLEARANCE * (len(widths) + 1)
    if free < 0:
        raise ValueError(f"{len(widths)} obstacles ({widths.sum():.2f} m) do not fit the row")
    cuts = np.sort(rng.uniform(0.0, free, len(widths)))
    gaps = np.diff(np.concatenate([[0.0], cuts]))
    xs, x = [], left + CLEARANCE
    for w, g in zip(widths, gaps, strict=True):
        x += g
        xs.append(x + w / 2)
        x += w + CLEARANCE
    return np.array(xs)


def generalisation_one(rng: np.random.Generator, index: int) -> RobotScene:
    """A VR-like two-row scene, table and object sizes varied, start and target aligned."""
    width = float(rng.uniform(0.64, 0.84))
    depth = float(rng.uniform(0.52, 0.68))
    rows = (round(0.41 * depth, 4), round(0.675 * depth, 4))  # 0.245 and 0.405 of 0.60
    obstacles = []
    for r, y in enumerate(rows):
        scale = rng.uniform(0.8, 1.2)
        widths = rng.permutation(np.array([0.05, 0.10, 0.15]) * scale)
        xs = _place_row(rng, widths, -width / 2 + 0.02, width / 2 - 0.02)
        for k, (x, w) in enumerate(zip(xs, widths, strict=True)):
            obstacles.append(
                Obstacle(
                    f"row{r + 1}_{k}",
                    "box",
                    float(x),
                    float(y),
                    float(w),
                    float(0.05 * rng.uniform(0.9, 1.2)),
                )
            )
    return RobotScene(
        name=f"gen1_{index:03d}",
        condition="generalisation_1",
        table_width=width,
        table_depth=depth,
        table_height=0.73,
        rows=rows,
        obstacles=tuple(obstacles),
        target_x=0.0,
        target_y=round(0.875 * depth, 4),
        start_x=0.0,
        start_y=0.0,
        start_yaw=0.0,
    )


def generalisation_two(rng: np.random.Generator, index: int, n_objects: int) -> RobotScene:
    """`n_objects` boxes and cylinders in two jittered rows; start on the front edge with a
    random heading; target off the centre line."""
    width, depth = 0.74, 0.60
    rows = (0.245, 0.405)
    counts = (n_objects // 2, n_objects - n_objects // 2)
    obstacles = []
    for r, (y, count) in enumerate(zip(rows, counts, strict=True)):
        widths = rng.choice([0.05, 0.07, 0.10], count)
        xs = _place_row(rng, widths, -width / 2 + 0.02, width / 2 - 0.02)
        for k, (x, w) in enumerate(zip(xs, widths, strict=True)):
            shape = str(rng.choice(["box", "cylinder"]))
            d = float(w) if shape == "cylinder" else 0.05
            obstacles.append(
                Obstacle(
                    f"row{r + 1}_{k}",
                    shape,
                    float(x),
                    float(y + rng.uniform(-0.015, 0.015)),
                    float(w),
                    d,
                )
            )
    return RobotScene(
        name=f"gen2_{n_objects}_{index:03d}",
        condition=f"generalisation_2_{n_objects}",
        table_width=width,
        table_depth=depth,
        table_height=0.73,
        rows=rows,
        obstacles=tuple(obstacles),
        target_x=float(rng.uniform(-0.2, 0.2)),
        target_y=float(rng.uniform(0.5, 0.55)),
        start_x=float(rng.uniform(-0.25, 0.25)),
        start_y=0.0,
        start_yaw=float(rng.uniform(-np.pi / 4, np.pi / 4)),
    )
