"""Robot scenes as data: a table, obstacles in two rows, a target, a start pose.

MuJoCo world frame: x to the robot's right, y away from the robot (the dataset's Unity z),
z up; metres, radians, kilograms. A scene is plain data (`to_dict` / `from_dict`,
JSON-friendly) made by seeded generators on the VR table's sizes, with the objects scaled to
the robot: the VR objects' sizes times `ROBOT_SCALE`, the Jaco's closed hand (10.5 cm wide)
over a person's (about 8.5 cm). With it, 78 of the first 100 Generalisation I scenes have a
corridor for the robot's hand and the rest need an obstacle moved.

- Generalisation I: the VR trials' two-row structure (three boxes a row) with the table and
  object sizes varied; start and target aligned on the table's centre line.
- Generalisation II: 5, 7 or 9 boxes and cylinders in two jittered rows, the start sampled
  along the front edge with a random end-effector heading, the target off the centre line.

Each scene records the widest hand that can travel from the start to the target between the
obstacles (`corridor_width`) and whether the robot's hand fits (`corridor`).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from pipeline.dataset import OBSTACLE_HEIGHT
from pipeline.deploy import corridor as corridor_geometry
from pipeline.params import CONDITIONS

ROBOT_SCALE = 1.25  # robot hand width / human hand width (10.5 cm / ~8.5 cm)
OBJECT_HEIGHT = OBSTACLE_HEIGHT  # m, as in the VR trials
OBSTACLE_FRICTION = 0.3  # sliding, the lineage's scenes (docs/robot.md)
OBSTACLE_MASS = (0.5, 1.0)  # kg, drawn per obstacle (the lineage: 1 kg)
TARGET_RADIUS, TARGET_HEIGHT = 0.031, 0.106  # m, the VR can (0.025 x 0.085) x ROBOT_SCALE
TARGET_MASS = 0.35  # kg, a full drinks can
TARGET_FRICTION = 0.3  # sliding, as the obstacles
GRASP_HEIGHT = 0.07  # m above the table top: the gripper's pinch site while reaching
CLEARANCE = 0.01  # m, minimum free space between neighbours in a row and to the edge
# The Jaco hand closed, across its fingers (measured from its meshes, tests/test_deploy_world)
HAND_WIDTH = 0.105  # m
CORRIDOR_MARGIN = 0.01  # m each side: a corridor must be HAND_WIDTH + 2 margins wide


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
    mass: float = 1.0
    friction: float = OBSTACLE_FRICTION


@dataclasses.dataclass(frozen=True)
class RobotScene:
    """One robot trial.

    Attributes:
        table_width, table_depth: table top extent [m]; its front edge is at y = 0 and its
            centre line at x = 0; table_height: top surface height [m].
        rows: the two row depths [m] (y).
        target_x, target_y: the target can's centre [m].
        start_x, start_y, start_yaw: the end-effector's start position above the table's front
            edge [m] and heading about z [rad] (0: pointing along +y).
        corridor_width: the widest disc that travels from the start to the target between the
            obstacles [m] (`corridor.corridor_width`); corridor: whether the robot's closed
            hand (HAND_WIDTH plus CORRIDOR_MARGIN each side) fits through it.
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
    corridor_width: float = float("nan")
    corridor: bool = False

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

    def with_corridor(self) -> RobotScene:
        """This scene with `corridor_width` and `corridor` measured."""
        width = corridor_geometry.corridor_width(
            self.obstacle_rects(),
            np.array([o.shape == "cylinder" for o in self.obstacles], bool),
            (self.table_width, self.table_depth),
            (self.start_x, self.start_y),
            (self.target_x, self.target_y),
        )
        width = round(float(width), 4)
        return dataclasses.replace(
            self, corridor_width=width, corridor=bool(width >= HAND_WIDTH + 2 * CORRIDOR_MARGIN)
        )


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


def _mass(rng) -> float:
    return round(float(rng.uniform(*OBSTACLE_MASS)), 3)


def generalisation_one(rng: np.random.Generator, index: int) -> RobotScene:
    """A VR-like two-row scene, table and object sizes varied, start and target aligned."""
    s = ROBOT_SCALE
    width = float(rng.uniform(0.64, 0.84))  # the VR table: 0.74
    depth = float(rng.uniform(0.52, 0.68))  # the VR table: 0.60
    rows = (round(0.41 * depth, 4), round(0.675 * depth, 4))  # 0.245 and 0.405 of 0.60
    obstacles = []
    for r, y in enumerate(rows):
        scale = rng.uniform(0.8, 1.2) * s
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
                    float(0.05 * s * rng.uniform(0.9, 1.2)),
                    mass=_mass(rng),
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
    ).with_corridor()


def generalisation_two(rng: np.random.Generator, index: int, n_objects: int) -> RobotScene:
    """`n_objects` boxes and cylinders in two jittered rows; start on the front edge with a
    random heading; target off the centre line."""
    s = ROBOT_SCALE
    width, depth = 0.74, 0.60
    rows = (0.245, 0.405)
    counts = (n_objects // 2, n_objects - n_objects // 2)
    obstacles = []
    for r, (y, count) in enumerate(zip(rows, counts, strict=True)):
        widths = rng.choice([0.05, 0.07, 0.10], count) * s
        xs = _place_row(rng, widths, -width / 2 + 0.02, width / 2 - 0.02)
        for k, (x, w) in enumerate(zip(xs, widths, strict=True)):
            shape = str(rng.choice(["box", "cylinder"]))
            d = float(w) if shape == "cylinder" else 0.05 * s
            obstacles.append(
                Obstacle(
                    f"row{r + 1}_{k}",
                    shape,
                    float(x),
                    float(y + rng.uniform(-0.015, 0.015)),
                    float(w),
                    d,
                    mass=_mass(rng),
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
    ).with_corridor()


def make_scene(condition: str, seed: int, index: int) -> RobotScene:
    """Scene `index` of a condition (CONDITIONS); its own generator, so subsets are prefixes."""
    rng = np.random.default_rng([seed, CONDITIONS.index(condition), index])
    if condition == "generalisation_1":
        return generalisation_one(rng, index)
    return generalisation_two(rng, index, int(condition.rsplit("_", 1)[1]))
