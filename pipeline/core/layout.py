"""The generalised task-space model: any tabletop layout, rows found from the objects.

The paper's model has two rows at fixed depths and a start and target on the table's centre
line. Here (the `general` mode):

- **The reach frame.** Positions are measured from the start along the start-to-target line
  (`v`, forward) and across it (`u`, to the right): a scene shifted or turned on the table
  looks the same. The learners' task-relative features (distances and angles to the start
  and the target, the lateral overlap with the target, a path's lateral run) are computed in
  the *canonical frame*: the reach frame placed where the VR trials put it, the start at
  (0, -0.25) and the target straight ahead. Body-relative quantities stay in the world
  (body) frame, where the person faced: the free space around an obstacle in the eight
  direction blocks, the direction an obstacle was moved, the arm's motion.
- **Rows** are found by clustering the obstacles that lie between the start and the target
  along `v`: an obstacle joins the current row when its depth is within `ROW_BAND` of the
  row's and its `u`-extent overlaps none of the row's obstacles; else it opens the next row.
  Any number of rows from one up; obstacles behind the start or past the target are in none.
- **Gaps** of a row lie between its obstacles' `u`-extents and the table's edges along the
  row's line, as in the paper.

Pure numpy; planar (x, y) = Unity (x, z), metres, radians.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from pipeline.core import exact
from pipeline.core import geometry as g
from pipeline.core import taskspace as ts
from pipeline.core.exact import dot2

ROW_BAND = 0.05  # m: obstacles whose depths differ by less than this may share a row
VR_START = np.array([0.0, -0.25])  # the canonical frame's start (the VR trials')
REACH_MARGIN = 0.0  # m: obstacles whose extent reaches this far past the target still count


@dataclasses.dataclass(frozen=True)
class Reach:
    """The start-to-target frame: origin `start`, unit vectors `u` (right) and `v` (forward)."""

    start: np.ndarray
    u: np.ndarray
    v: np.ndarray
    length: float  # m, start to target

    def to_reach(self, xy: np.ndarray) -> np.ndarray:
        """World points (..., 2) -> (u, v) (..., 2)."""
        d = np.asarray(xy, float) - self.start
        return np.stack([dot2(d, self.u), dot2(d, self.v)], axis=-1)

    def to_world(self, uv: np.ndarray) -> np.ndarray:
        uv = np.asarray(uv, float)
        return self.start + uv[..., :1] * self.u + uv[..., 1:2] * self.v

    def canonical(self, xy: np.ndarray) -> np.ndarray:
        """World points -> the canonical frame (the start at VR_START, the target ahead)."""
        return VR_START + self.to_reach(xy)

    def half_extents(self, rects_c: np.ndarray) -> np.ndarray:
        """(n, 2) half extents along u and v of world-axis rectangles (C format)."""
        w, d = rects_c[:, 2:3] / 2, rects_c[:, 3:4] / 2
        return np.hstack(
            [
                np.abs(self.u[0]) * w + np.abs(self.u[1]) * d,
                np.abs(self.v[0]) * w + np.abs(self.v[1]) * d,
            ]
        )


def reach_frame(start, target) -> Reach:
    s, t = np.asarray(start, float), np.asarray(target, float)
    d = t - s
    length = float(np.hypot(*d))
    v = d / length if length > 1e-9 else np.array([0.0, 1.0])
    return Reach(s, np.array([v[1], -v[0]]), v, length)


@dataclasses.dataclass(frozen=True)
class Layout:
    """A scene in the generalised model.

    Attributes:
        obstacles_c: (n, 4) world C rectangles; names (n,).
        target, start: (2,) world positions.
        reach: the start-to-target frame.
        row_of: (n,) row index of each obstacle (0 nearest the start), -1 for none.
        row_v: (N,) each row's depth along the reach [m].
        gaps_c: (m, 4) gaps: world centre, width (along u) and depth; gap_row (m,);
            gap_u: (m, 2) the gap's u-interval.
        table_c: the table (C rectangle, world).
    """

    obstacles_c: np.ndarray
    names: tuple[str, ...]
    target: np.ndarray
    start: np.ndarray
    reach: Reach
    row_of: np.ndarray
    row_v: np.ndarray
    gaps_c: np.ndarray
    gap_row: np.ndarray
    gap_u: np.ndarray
    table_c: np.ndarray

    @property
    def rows(self) -> int:
        return len(self.row_v)

    @property
    def obstacles_bl(self) -> np.ndarray:
        return g.c_to_bl(self.obstacles_c)

    @property
    def target_c(self) -> np.ndarray:
        return np.array([*self.target, ts.TARGET_SIZE, ts.TARGET_SIZE])

    @property
    def target_bl(self) -> np.ndarray:
        return g.c_to_bl(self.target_c)

    def obstacle_u(self) -> np.ndarray:
        """(n, 2) u-intervals of the obstacles."""
        uv = self.reach.to_reach(self.obstacles_c[:, :2])
        half = self.reach.half_extents(self.obstacles_c)
        return np.column_stack([uv[:, 0] - half[:, 0], uv[:, 0] + half[:, 0]])

    def row_elements(self, row: int) -> tuple[np.ndarray, np.ndarray]:
        """(gap indices, obstacle indices) of a row."""
        return np.flatnonzero(self.gap_row == row), np.flatnonzero(self.row_of == row)


def find_rows(obstacles_c: np.ndarray, reach: Reach) -> tuple[np.ndarray, np.ndarray]:
    """(row_of (n,), row_v (N,)): rows along the reach (module docstring)."""
    obstacles_c = np.asarray(obstacles_c, float).reshape(-1, 4)
    n = len(obstacles_c)
    row_of = np.full(n, -1)
    if n == 0:
        return row_of, np.zeros(0)
    uv = reach.to_reach(obstacles_c[:, :2])
    half = reach.half_extents(obstacles_c)
    between = (uv[:, 1] + half[:, 1] > -REACH_MARGIN) & (
        uv[:, 1] - half[:, 1] < reach.length + REACH_MARGIN
    )
    rows: list[list[int]] = []
    for k in sorted(np.flatnonzero(between), key=lambda i: (uv[i, 1], uv[i, 0])):
        if rows:
            row = rows[-1]
            depth = np.mean(uv[row, 1])
            lo, hi = uv[k, 0] - half[k, 0], uv[k, 0] + half[k, 0]
            clear = all(hi <= uv[j, 0] - half[j, 0] or lo >= uv[j, 0] + half[j, 0] for j in row)
            if abs(uv[k, 1] - depth) < ROW_BAND and clear:
                row.append(k)
                continue
        rows.append([k])
    for r, members in enumerate(rows):
        row_of[members] = r
    return row_of, np.array([float(np.mean(uv[m, 1])) for m in rows])


def _table_span(reach: Reach, depth: float, table_c: np.ndarray) -> tuple[float, float]:
    """The u-interval where the line at `depth` along the reach crosses the table."""
    x0, x1 = table_c[0] - table_c[2] / 2, table_c[0] + table_c[2] / 2
    y0, y1 = table_c[1] - table_c[3] / 2, table_c[1] + table_c[3] / 2
    p = reach.start + depth * reach.v
    lo, hi = -np.inf, np.inf
    for c, dc, a, b in ((p[0], reach.u[0], x0, x1), (p[1], reach.u[1], y0, y1)):
        if abs(dc) < 1e-12:
            if not a <= c <= b:
                return 0.0, 0.0
            continue
        t0, t1 = sorted(((a - c) / dc, (b - c) / dc))
        lo, hi = max(lo, t0), min(hi, t1)
    return (float(lo), float(hi)) if hi > lo else (0.0, 0.0)


def layout(obstacles_c, names, target, start, table_c=ts.TABLE_C) -> Layout:
    """The generalised scene of any layout (module docstring)."""
    obstacles_c = np.asarray(obstacles_c, float).reshape(-1, 4)
    table_c = np.asarray(table_c, float)
    reach = reach_frame(start, target)
    row_of, row_v = find_rows(obstacles_c, reach)
    uv = reach.to_reach(obstacles_c[:, :2]) if len(obstacles_c) else np.zeros((0, 2))
    half = reach.half_extents(obstacles_c) if len(obstacles_c) else np.zeros((0, 2))
    gaps, gap_row, gap_u = [], [], []
    for r, depth in enumerate(row_v):
        lo, hi = _table_span(reach, depth, table_c)
        members = np.flatnonzero(row_of == r)
        order = members[np.argsort(uv[members, 0])]
        edges = [lo]
        for k in order:
            edges += [uv[k, 0] - half[k, 0], uv[k, 0] + half[k, 0]]
        edges.append(hi)
        for a, b in zip(edges[0::2], edges[1::2], strict=True):
            a, b = max(a, lo), min(b, hi)
            if b - a <= 1e-9:
                continue
            centre = reach.to_world(np.array([(a + b) / 2, depth]))
            gaps.append([centre[0], centre[1], b - a, ts.OBJECT_DEPTH])
            gap_row.append(r)
            gap_u.append([a, b])
    return Layout(
        obstacles_c=obstacles_c,
        names=tuple(names),
        target=np.asarray(target, float),
        start=np.asarray(start, float),
        reach=reach,
        row_of=row_of,
        row_v=row_v,
        gaps_c=np.array(gaps).reshape(-1, 4),
        gap_row=np.array(gap_row, int),
        gap_u=np.array(gap_u).reshape(-1, 2),
        table_c=table_c,
    )


# ---- features (the paper's §6, measured as the module docstring says) -------------------------


def _polar(scene: Layout, centres: np.ndarray, hand: np.ndarray) -> tuple:
    c = scene.reach.canonical(centres)
    h = scene.reach.canonical(hand)
    t = scene.reach.canonical(scene.target)
    return (
        np.linalg.norm(c - h, axis=1) / ts.DIAG_T,
        np.linalg.norm(c - t, axis=1) / ts.DIAG_T,
        np.arctan2(c[:, 1] - h[1], c[:, 0] - h[0]),
        np.arctan2(c[:, 1] - t[1], c[:, 0] - t[0]),
    )


def gap_features(scene: Layout, hand=None) -> np.ndarray:
    """Cg features (m, 5) of every gap (`ts.GAP_FEATURES`)."""
    hand = scene.start if hand is None else np.asarray(hand, float)
    if not len(scene.gaps_c):
        return np.zeros((0, 5))
    d_s, d_t, th_s, th_t = _polar(scene, scene.gaps_c[:, :2], hand)
    size = np.sqrt(scene.gaps_c[:, 2] ** 2 + ts.OBJECT_DEPTH**2) / ts.DIAG_T
    return np.column_stack([d_s, d_t, size, th_s, th_t])


def _occluders_bl(scene: Layout) -> np.ndarray:
    """Obstacles and the table's four walls (the table extended outward by OBJECT_DEPTH)."""
    x, y, w, d = scene.table_c
    e = ts.OBJECT_DEPTH
    walls = np.array(
        [
            [x - w / 2 - e, y + d / 2, w + 2 * e, e],  # far
            [x - w / 2 - e, y - d / 2, e, d],  # left
            [x + w / 2, y - d / 2, e, d],  # right
            [x - w / 2 - e, y - d / 2 - e, w + 2 * e, e],  # near
        ]
    )
    return np.vstack([scene.obstacles_bl, walls])


def object_features(scene: Layout, hand=None) -> np.ndarray:
    """Co features (n, 7) of every obstacle (`ts.OBJECT_FEATURES`)."""
    hand = scene.start if hand is None else np.asarray(hand, float)
    if not len(scene.obstacles_c):
        return np.zeros((0, 7))
    d_s, d_t, th_s, th_t = _polar(scene, scene.obstacles_c[:, :2], hand)
    size = np.hypot(scene.obstacles_c[:, 2], scene.obstacles_c[:, 3]) / ts.DIAG_T
    occ = _occluders_bl(scene)
    free = g.free_fractions(scene.obstacles_bl, occ).mean(axis=-1)
    ou = scene.obstacle_u()
    t_u = scene.reach.to_reach(scene.target)[0]
    overlap = g.ovl(ou[:, 0], ou[:, 1], t_u - ts.TARGET_SIZE / 2, t_u + ts.TARGET_SIZE / 2)
    return np.column_stack([d_s, d_t, size, th_s, th_t, free, overlap / ts.DIAG_T])


def direction_free(scene: Layout, index: int | None = None) -> np.ndarray:
    """Cd's free fractions (8,) of obstacle `index`, (n, 8) of every obstacle if None (the
    target and the other obstacles occlude, and the walls)."""
    occ = np.vstack([scene.target_bl, _occluders_bl(scene)])
    rects = scene.obstacles_bl if index is None else scene.obstacles_bl[index]
    return g.free_fractions(rects, occ)


def path_occluders(scene: Layout) -> np.ndarray:
    """Occluders of path and arm collision (C): the obstacles and the far, left, right walls."""
    walls = _occluders_bl(scene)[len(scene.obstacles_c) : -1]
    return np.vstack([scene.obstacles_c, np.column_stack([g.bl_centre(walls), walls[:, 2:]])])


def path_features(
    scene: Layout,
    first: np.ndarray,
    second: np.ndarray,
    first_obstacle: np.ndarray,
    second_obstacle: np.ndarray,
) -> np.ndarray:
    """Cc features (n1, n2, 4) of every pair of elements of two consecutive rows
    (`ts.PATH_FEATURES`): the lateral run |du|, du/dv, the line-sampling overlap of the
    segment with the other occluders (world frame, a hand-wide band), and the segment's
    lateral overlap with the target. `first_obstacle`, `second_obstacle`: (n,) the obstacle
    index of each element, -1 for a gap."""
    occ = path_occluders(scene)
    first, second = np.asarray(first, float), np.asarray(second, float)
    n1, n2 = len(first), len(second)
    e1, e2 = np.repeat(first, n2, axis=0), np.tile(second, (n1, 1))
    keep = np.ones((n1 * n2, len(occ)), bool)
    for obstacle in (np.repeat(first_obstacle, n2), np.tile(second_obstacle, n1)):
        hit = obstacle >= 0
        keep[np.flatnonzero(hit), obstacle[hit]] = False
    a, b = scene.reach.to_reach(e1[:, :2]), scene.reach.to_reach(e2[:, :2])
    du, dv = b[:, 0] - a[:, 0], b[:, 1] - a[:, 1]
    dx, dy = e2[:, 0] - e1[:, 0], e2[:, 1] - e1[:, 1]
    coll = g.lso_batch(
        e1[:, :2],
        e2[:, :2],
        ts.HAND_WIDTH / 2,
        ts.HAND_WIDTH / 2,
        occ,
        None,
        flip=False,
        include=keep,
        heading=exact.heading(dx, dy),
        perpendicular=True,
    )
    t_u = scene.reach.to_reach(scene.target)[0]
    lo, hi = np.minimum(a[:, 0], b[:, 0]), np.maximum(a[:, 0], b[:, 0])
    overlap = g.ovl(lo, hi, t_u - ts.TARGET_SIZE, t_u + ts.TARGET_SIZE)
    orient = du / np.where(np.abs(dv) < 1e-6, 1e-6, dv)
    out = np.column_stack([np.abs(du) / ts.TABLE_WIDTH, orient, coll, overlap / ts.TABLE_WIDTH])
    return out.reshape(n1, n2, 4)


def row_candidates(scene: Layout, row: int) -> tuple[np.ndarray, np.ndarray]:
    """(C rectangles, obstacle index or -1) of a row's elements: its gaps, then its obstacles."""
    gaps, obstacles = scene.row_elements(row)
    rects = np.vstack([scene.gaps_c[gaps], scene.obstacles_c[obstacles]]).reshape(-1, 4)
    return rects, np.concatenate([np.full(len(gaps), -1), obstacles]).astype(int)
