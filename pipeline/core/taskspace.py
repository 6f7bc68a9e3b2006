"""The qualitative task-space model (docs/algorithm.md §1.3, §4, §6): rows, gaps, walls and
the features of each decision learner, pure numpy.

Coordinates: planar (x, y) = Unity (x, z) in metres; angles in radians.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from pipeline.core import exact
from pipeline.core import geometry as g

TABLE_C = np.array([0.0, -0.05, 0.74, 0.60])  # hard-coded table, C format
TABLE_WIDTH = 0.74
DIAG_T = float(np.hypot(0.74, 0.60))  # 0.9526279, the table diagonal
OBJECT_DEPTH = 0.05
HAND_WIDTH = 0.05
TARGET_SIZE = 0.05  # hard-coded target width and depth
ROW_BREAK = 0.04  # m: obstacle depths further apart than this are in different rows
# Virtual walls, BL format: the table extended outward by OBJECT_DEPTH (§1.3).
WALLS_BL = {
    "top": np.array([-0.42, 0.25, 0.84, 0.05]),
    "left": np.array([-0.42, -0.35, 0.05, 0.60]),
    "right": np.array([0.37, -0.35, 0.05, 0.60]),
    "bottom": np.array([-0.42, -0.40, 0.84, 0.05]),
}
TABLE_LEFT = float(TABLE_C[0] - TABLE_C[2] / 2)  # -0.37
TABLE_RIGHT = float(TABLE_C[0] + TABLE_C[2] / 2)  # +0.37


@dataclasses.dataclass(frozen=True)
class Scene:
    """A two-row scene (§4), planar coordinates.

    Attributes:
        obstacles_c: (n, 4) C rectangles; in a recorded scene file order, rows 1 / 2 being
            indices 0-2 / 3-5.
        names: the obstacles' names.
        target_c: (4,) C rectangle of the target (size fixed at 0.05 x 0.05).
        start: (2,) start position.
        row_y: (2,) row depths, near row first.
        gaps_bl: (m, 4) gap rectangles, row 1 left to right, then row 2 (8 in a recorded
            scene: gaps 1-4 and 5-8).
        obstacle_row, gap_row: (n,), (m,) row (0 or 1) of each obstacle and gap.
    """

    obstacles_c: np.ndarray
    names: tuple[str, ...]
    target_c: np.ndarray
    start: np.ndarray
    row_y: np.ndarray
    gaps_bl: np.ndarray
    obstacle_row: np.ndarray
    gap_row: np.ndarray

    @property
    def obstacles_bl(self) -> np.ndarray:
        return g.c_to_bl(self.obstacles_c)

    @property
    def target_bl(self) -> np.ndarray:
        return g.c_to_bl(self.target_c)

    @property
    def gap_centres(self) -> np.ndarray:
        return g.bl_centre(self.gaps_bl)


class SceneError(ValueError):
    """The layout is not a two-row scene of three obstacles per row."""


def row_depths(obstacles_c: np.ndarray) -> np.ndarray:
    """Sorted unique y of the obstacle centres (§4.1)."""
    return np.unique(np.asarray(obstacles_c)[:, 1])


def find_gaps(
    in_row: np.ndarray, row_y: float, left: float = TABLE_LEFT, right: float = TABLE_RIGHT
) -> np.ndarray:
    """Gap rectangles (BL) of one row's obstacles (§4.2): between the table edges and the
    obstacle edges, OBJECT_DEPTH deep, centred on the row depth."""
    in_row = np.asarray(in_row)
    edges = np.sort(
        np.concatenate([in_row[:, 0] - in_row[:, 2] / 2, in_row[:, 0] + in_row[:, 2] / 2])
    )
    # [table_left, e1], [e2, e3], ..., [e_last, table_right] for sorted edges e1 <= e2 ...
    starts = np.concatenate([[left], edges[1::2]])
    ends = np.concatenate([edges[0::2], [right]])
    gaps = np.zeros((len(starts), 4))
    gaps[:, 0] = starts
    gaps[:, 1] = row_y - OBJECT_DEPTH / 2
    gaps[:, 2] = ends - starts
    gaps[:, 3] = OBJECT_DEPTH
    return gaps


def _check_no_overlap(row_c: np.ndarray, names, row: int) -> None:
    """SceneError naming two obstacles of a row whose x-intervals overlap."""
    order = np.argsort(row_c[:, 0] - row_c[:, 2] / 2)
    left = row_c[order, 0] - row_c[order, 2] / 2
    right = row_c[order, 0] + row_c[order, 2] / 2
    if (right[:-1] > left[1:]).any():
        i = int(np.argmax(right[:-1] > left[1:]))
        a, b = names[order[i]], names[order[i + 1]]
        raise SceneError(f"obstacles overlap in row {row + 1}: {a} and {b}")


def make_scene(obstacles_c, names, target_xy, start) -> Scene:
    """Build the two-row scene; raise SceneError if it is not 2 rows x 3 obstacles."""
    obstacles_c = np.asarray(obstacles_c, dtype=np.float64).reshape(-1, 4)
    rows = row_depths(obstacles_c)
    if len(obstacles_c) != 6 or len(rows) != 2:
        raise SceneError(
            f"expected 6 obstacles in 2 rows, found {len(obstacles_c)} in {len(rows)} rows"
        )
    for k, y in enumerate(rows):
        idx = np.flatnonzero(obstacles_c[:, 1] == y)
        if not np.array_equal(idx, np.arange(3 * k, 3 * k + 3)):
            raise SceneError(f"row {k + 1} (y={y}) does not hold obstacles {3 * k + 1}-{3 * k + 3}")
    for k in range(2):
        _check_no_overlap(obstacles_c[3 * k : 3 * k + 3], names[3 * k : 3 * k + 3], k)
    gaps = np.vstack([find_gaps(obstacles_c[obstacles_c[:, 1] == y], y) for y in rows])
    if len(gaps) != 8 or (gaps[:, 2] <= 0).any():
        raise SceneError("the rows do not give 4 gaps of positive width each")
    target_c = np.array([target_xy[0], target_xy[1], TARGET_SIZE, TARGET_SIZE])
    return Scene(
        obstacles_c,
        tuple(names),
        target_c,
        np.asarray(start, float),
        rows,
        gaps,
        np.repeat([0, 1], 3),
        np.repeat([0, 1], 4),
    )


def planning_scene(
    obstacles_c,
    names,
    target_xy,
    start,
    row_y=None,
    left: float = TABLE_LEFT,
    right: float = TABLE_RIGHT,
) -> Scene:
    """A two-row scene with any number of obstacles per row (none too), for the planner.

    Without `row_y`, rows are found by splitting the obstacle depths at their largest jump
    (jittered rows work) and a row's depth is the mean of its obstacles'. With `row_y`, each
    obstacle belongs to the nearest row; a row without obstacles is one gap, edge to edge.
    Raises SceneError if there are not two rows or obstacles of a row overlap.
    """
    obstacles_c = np.asarray(obstacles_c, dtype=np.float64).reshape(-1, 4)
    if row_y is None:
        ys = np.sort(obstacles_c[:, 1])
        if len(ys) < 2 or np.diff(ys).max() <= 0:
            raise SceneError("the obstacles do not form two rows (give row depths)")
        breaks = np.flatnonzero(np.diff(ys) > ROW_BREAK)
        if len(breaks) > 1:
            depths = [float(np.mean(c)) for c in np.split(ys, breaks + 1)]
            raise SceneError(
                f"the obstacles lie in {len(depths)} rows (depths "
                f"{', '.join(f'{d:.3f}' for d in depths)} m); the planner plans two"
            )
        cut = ys[int(np.argmax(np.diff(ys)))]
        obstacle_row = (obstacles_c[:, 1] > cut).astype(int)
        row_y = np.array([obstacles_c[obstacle_row == r, 1].mean() for r in (0, 1)])
    else:
        row_y = np.sort(np.asarray(row_y, dtype=np.float64))
        if row_y.shape != (2,) or row_y[0] == row_y[1]:
            raise SceneError(f"row depths must be two distinct values, got {row_y.tolist()}")
        obstacle_row = np.argmin(np.abs(obstacles_c[:, 1:2] - row_y[None, :]), axis=1)
    gaps, gap_row = [], []
    for r in (0, 1):
        row = obstacles_c[obstacle_row == r]
        _check_no_overlap(row, [n for n, k in zip(names, obstacle_row, strict=True) if k == r], r)
        row_gaps = find_gaps(row, row_y[r], left, right)
        row_gaps = row_gaps[row_gaps[:, 2] > 0]
        gaps.append(row_gaps)
        gap_row += [r] * len(row_gaps)
    target_c = np.array([target_xy[0], target_xy[1], TARGET_SIZE, TARGET_SIZE])
    return Scene(
        obstacles_c,
        tuple(names),
        target_c,
        np.asarray(start, float),
        row_y,
        np.vstack(gaps),
        np.asarray(obstacle_row),
        np.asarray(gap_row),
    )


def walls_bl(names=("top", "left", "right", "bottom")) -> np.ndarray:
    return np.vstack([WALLS_BL[n] for n in names])


# ---- features (§6) ------------------------------------------------------------------------


def _polar_features(centres: np.ndarray, start: np.ndarray, target: np.ndarray):
    d_s = np.linalg.norm(centres - start, axis=1) / DIAG_T
    d_t = np.linalg.norm(centres - target, axis=1) / DIAG_T
    th_s = np.arctan2(centres[:, 1] - start[1], centres[:, 0] - start[0])
    th_t = np.arctan2(centres[:, 1] - target[1], centres[:, 0] - target[0])
    return d_s, d_t, th_s, th_t


GAP_FEATURES = ("d_start", "d_target", "size", "theta_start", "theta_target")
OBJECT_FEATURES = (*GAP_FEATURES, "free_mean", "target_overlap")


def gap_features(scene: Scene, hand: np.ndarray | None = None) -> np.ndarray:
    """Cg features of the 8 gaps (§6.1), shape (8, 5); `hand` defaults to the start."""
    hand = scene.start if hand is None else hand
    c = scene.gap_centres
    d_s, d_t, th_s, th_t = _polar_features(c, hand, scene.target_c[:2])
    size = np.sqrt(scene.gaps_bl[:, 2] ** 2 + OBJECT_DEPTH**2) / DIAG_T
    return np.column_stack([d_s, d_t, size, th_s, th_t])


def object_features(scene: Scene, hand: np.ndarray | None = None) -> np.ndarray:
    """Co features of the 6 obstacles (§6.2), shape (6, 7), reference column order."""
    hand = scene.start if hand is None else hand
    c = scene.obstacles_c[:, :2]
    d_s, d_t, th_s, th_t = _polar_features(c, hand, scene.target_c[:2])
    size = np.hypot(scene.obstacles_c[:, 2], scene.obstacles_c[:, 3]) / DIAG_T
    occ = np.vstack([scene.obstacles_bl, walls_bl()])
    free = g.free_fractions(scene.obstacles_bl, occ).mean(axis=-1)
    bl, t = scene.obstacles_bl, scene.target_bl
    overlap = g.ovl(bl[:, 0], bl[:, 0] + bl[:, 2], t[0], t[0] + t[2]) / DIAG_T
    return np.column_stack([d_s, d_t, size, th_s, th_t, free, overlap])


def direction_free(scene: Scene, index: int, test_time: bool = False) -> np.ndarray:
    """Cd free-space features of obstacle `index` (§6.3; at test time §8 step 3, Q11)."""
    if test_time:
        occ = np.vstack([scene.target_bl, scene.obstacles_bl, walls_bl(("top", "left", "right"))])
    else:
        occ = np.vstack([scene.obstacles_bl, walls_bl()])
    return g.free_fractions(scene.obstacles_bl[index], occ)


def gaps_c(scene: Scene) -> np.ndarray:
    """Gaps as C rectangles (centre, width, depth)."""
    return np.column_stack([g.bl_centre(scene.gaps_bl), scene.gaps_bl[:, 2:]])


def row_elements(scene: Scene, row: int) -> np.ndarray:
    """Elements of a row for the path classifier (§6.4): its gaps then its obstacles, C."""
    return np.vstack(
        [gaps_c(scene)[scene.gap_row == row], scene.obstacles_c[scene.obstacle_row == row]]
    )


PATH_FEATURES = ("dist", "orient", "collision", "overlap")


def path_occluders(scene: Scene, walls_as_bl: bool) -> np.ndarray:
    """Occluders of path and arm collision, C format: 6 obstacles + top, left, right walls.

    The reference passes the walls' BL values where C is expected (Q24); `walls_as_bl`
    converts them properly.
    """
    walls = walls_bl(("top", "left", "right"))
    walls_c = np.column_stack([g.bl_centre(walls), walls[:, 2:]]) if walls_as_bl else walls
    return np.vstack([scene.obstacles_c, walls_c])


def path_features(
    scene: Scene,
    first: np.ndarray,
    second: np.ndarray,
    first_is_object: np.ndarray,
    second_is_object: np.ndarray,
    normaliser: float,
    walls_as_bl: bool = False,
    perpendicular: bool = False,
    exact_removal: bool = False,
) -> np.ndarray:
    """Cc features of every (first, second) element pair (§6.4), shape (n1, n2, 4).

    Args:
        first, second: C rectangles of row-1 and row-2 candidates.
        first_is_object, second_is_object: which of them are obstacles (they are removed
            from the occluders of their own segments).
        normaliser: of dist and overlap: 0.74 in training, DIAG_T at test time (Q40).
    """
    occ = path_occluders(scene, walls_as_bl)
    s, t = scene.start, scene.target_c[:2]
    slope_st = (t[0] - s[0]) / (t[1] - s[1])
    first, second = np.asarray(first, float), np.asarray(second, float)
    n1, n2 = len(first), len(second)
    e1 = np.repeat(first, n2, axis=0)  # pairs, first-row element outer
    e2 = np.tile(second, (n1, 1))
    keep = np.ones((n1 * n2, len(occ)), bool)
    for elems, is_obj in (
        (e1, np.repeat(first_is_object, n2)),
        (e2, np.tile(second_is_object, n1)),
    ):
        keep &= ~(g.same_rect(occ, elems, exact_removal) & is_obj[:, None])
    dx, dy = e2[:, 0] - e1[:, 0], e2[:, 1] - e1[:, 1]
    coll = g.lso_batch(
        e1[:, :2],
        e2[:, :2],
        HAND_WIDTH / 2,
        HAND_WIDTH / 2,
        occ,
        None,
        flip=False,
        include=keep,
        heading=exact.heading(dx, dy),
        perpendicular=perpendicular,
    )
    lo, hi = np.minimum(e1[:, 0], e2[:, 0]), np.maximum(e1[:, 0], e2[:, 0])
    overlap = g.ovl(lo, hi, t[0] - TARGET_SIZE, t[0] + TARGET_SIZE)
    out = np.column_stack([np.abs(dx) / normaliser, dx / dy - slope_st, coll, overlap / normaliser])
    return out.reshape(n1, n2, 4)
